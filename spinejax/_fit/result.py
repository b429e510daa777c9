"""The typed results of a fit and of a coverage study, and the JSON they are written as."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from .._misc import to_document, write_mat_file
from .._units import si_label
from .optimise import DECREMENT_TOL
from .population import PopulationFit
from .problem import Problem, parameter_kind

# The verdicts a parameter can get (see fit/README.md, "What the verdicts mean").
IDENTIFIABLE = "identifiable"
PRACTICALLY_NON_IDENTIFIABLE = "practically non-identifiable"
STRUCTURALLY_NON_IDENTIFIABLE = "structurally non-identifiable"
AT_BOUND = "at a bound"
UNDETERMINED = "undetermined"
#: Every verdict a parameter can get.
VERDICTS = (
    IDENTIFIABLE,
    PRACTICALLY_NON_IDENTIFIABLE,
    STRUCTURALLY_NON_IDENTIFIABLE,
    AT_BOUND,
    UNDETERMINED,
)
#: Verdicts under which no standard error or interval is reported (they would mislead).
NO_INTERVAL = (STRUCTURALLY_NON_IDENTIFIABLE, AT_BOUND, UNDETERMINED)
#: What each verdict means, in the order they are tried (the first that applies); the
#: one text of ``spinejax fit --help`` and result.json's ``verdicts`` (fit/README.md says
#: the same at length).
VERDICT_RULES: dict[str, str] = {
    AT_BOUND: "the estimate sits at a bound of its range, or ran toward 0 or infinity in a "
    "fit that did not converge: the model cannot reach the data inside the parameter space; "
    "no standard error or interval",
    STRUCTURALLY_NON_IDENTIFIABLE: "a null direction of the Fisher matrix loads on it and "
    "its profile is flat: the data fix only a combination of parameters; no standard error "
    "or interval",
    UNDETERMINED: "the fit did not converge, or the profile is not smooth or found a better "
    "fit: no standard error or interval can be trusted",
    PRACTICALLY_NON_IDENTIFIABLE: "the profile stays below Delta chi2 = 3.84 on a side: "
    "a standard error, and an interval open on that side",
    IDENTIFIABLE: "the profile interval is closed on both sides (or, without profiles, the "
    "Wald interval): a standard error and the interval",
}


@dataclasses.dataclass(frozen=True)
class Profile:
    """The profile likelihood of one parameter.

    Fields: ``values`` [SI] the grid the parameter was held at (empty when profiles were
    skipped); ``delta_chi2`` chi^2 minus the best fit's at each (the others re-optimised);
    ``lower``, ``upper`` [SI] the 95 % interval, where Delta chi^2 reaches 3.84 on each
    side of the estimate, located to |sqrt(Delta chi^2) - 1.96| < 1e-4 (None: not reached
    out to a factor e^3 in z, or skipped); ``status`` per side ('closed', 'open', 'jump',
    'unresolved'; see ``locate_crossings``); ``note`` what makes the profile untrustworthy
    (a jump, a better fit found), '' when nothing."""

    values: tuple[float, ...] = ()
    delta_chi2: tuple[float, ...] = ()
    lower: float | None = None
    upper: float | None = None
    status: tuple[str, ...] = ()
    note: str = ""

    @property
    def interval(self) -> tuple[float | None, float | None]:
        """(lower, upper) [SI]."""
        return self.lower, self.upper


@dataclasses.dataclass(frozen=True)
class Verdict:
    """An identifiability verdict: ``label`` (one of ``VERDICTS``) and ``evidence``, the
    numbers it rests on, in words."""

    label: str
    evidence: str


@dataclasses.dataclass(frozen=True)
class ParameterFit:
    """What the fit says about one free parameter.

    Fields: ``name``; ``estimate`` [SI]; ``unit`` (its SI unit, '1' if dimensionless);
    ``standard_error`` [SI] (Gauss-Newton, by the delta method); ``wald_95`` [SI] the 95 %
    interval +-1.96 standard errors in the unconstrained space, mapped back; ``profile``
    (``Profile``); ``verdict`` (``Verdict``); ``shown``: (label, factor from SI) of the
    unit the campaign wrote the parameter in (tables and figures use it; MPa for a modulus
    given in SI); ``conditional``: the fit's model was rejected by its chi^2 test, so every
    interval is conditional on a model the data reject.

    Under a verdict in ``NO_INTERVAL`` (structurally non-identifiable, at a bound,
    undetermined) the standard error and both intervals are None: the numbers would
    mislead (the profile's grid and Delta chi^2 stay, as evidence)."""

    name: str
    estimate: float
    unit: str
    standard_error: float | None
    wald_95: tuple[float | None, float | None]
    profile: Profile
    verdict: Verdict
    shown: tuple[str, float] = ("", 1.0)
    conditional: bool = False

    def in_shown_unit(self) -> dict[str, Any]:
        """estimate, standard error and the intervals in the ``shown`` unit, with its label."""
        label, f = self.shown

        def conv(v):
            return None if v is None else v * f

        return dict(
            unit=label or "1",
            estimate=self.estimate * f,
            standard_error=conv(self.standard_error),
            wald_95=[conv(v) for v in self.wald_95],
            profile_95=[conv(self.profile.lower), conv(self.profile.upper)],
        )

    def to_json(self) -> dict[str, Any]:
        """The parameter's entry of result.json: SI values (``unit`` is the SI unit) and
        ``in_campaign_unit``, the same numbers in the campaign's unit."""
        return dict(
            estimate=self.estimate,
            unit=self.unit,
            standard_error=self.standard_error,
            wald_95=list(self.wald_95),
            profile_95=[self.profile.lower, self.profile.upper],
            profile_status=list(self.profile.status),
            verdict=self.verdict.label,
            evidence=self.verdict.evidence,
            conditional_on_rejected_model=self.conditional,
            in_campaign_unit=self.in_shown_unit(),
        )


def si_unit(name: str) -> str:
    """The SI unit of property ``name`` as result.json spells it ('Pa', 'm^2', '1', ...)."""
    return si_label(parameter_kind(name)) or "1"


@dataclasses.dataclass(frozen=True)
class FitResult:
    """The result of ``fit``.

    Fields: ``problem`` (the ``Problem`` fitted); ``z`` the best point in the unconstrained
    space, shape (k,); ``parameters``: name -> ``ParameterFit``, in the problem's order;
    ``correlation`` (k, k) of the Gauss-Newton covariance; ``chi2`` the objective at the
    best fit (data and priors); ``chi2_data`` its data part; ``dof`` = n_data - k;
    ``p_value`` of chi2_data on dof degrees of freedom (None when dof <= 0);
    ``consistent`` whether the data pass the test (p >= 0.01; for dof <= 0 whether the
    model matches them exactly); ``converged``: the best start ended with at most
    ``optimise.DECREMENT_TOL`` of chi^2 still to be gained (the Newton decrement) and no
    parameter at a bound; ``convergence`` the sentence that says so, or why not;
    ``decrement`` [chi^2 units] the decrement there; ``starts`` the number of starts;
    ``fisher_eigenvalues`` (k,) of J^T J in z, ascending;
    ``predictions``, ``data``, ``sigma`` [SI], shape (n_data,), in the data vector's order;
    ``warnings``: what a reader must know first, in words (a rejected model, observations
    the model cannot reproduce, data outside the theory's validity), in that order;
    ``outside_theory``: series id -> (points outside the moderate-rotation theory at the
    estimate, the first such time [s] or None); ``dropped``: series id -> points dropped
    by ``valid_only``; ``populations``: property -> ``PopulationFit`` for each
    per-specimen parameter with ``population`` (the lognormal over the specimens).

    The dict views ``estimate``, ``se``, ``wald95``, ``profile95``, ``profiles``,
    ``verdict`` and ``evidence`` are keyed by parameter name."""

    problem: Problem
    z: np.ndarray
    parameters: dict[str, ParameterFit]
    correlation: np.ndarray
    chi2: float
    chi2_data: float
    dof: int
    p_value: float | None
    consistent: bool | None
    converged: bool
    starts: int
    fisher_eigenvalues: np.ndarray
    predictions: np.ndarray
    data: np.ndarray
    sigma: np.ndarray
    warnings: tuple[str, ...] = ()
    outside_theory: dict[str, tuple[int, float | None]] = dataclasses.field(default_factory=dict)
    dropped: dict[str, int] = dataclasses.field(default_factory=dict)
    convergence: str = ""
    decrement: float = float("nan")
    populations: dict[str, PopulationFit] = dataclasses.field(default_factory=dict)

    def __repr__(self) -> str:
        # short: the estimates and the test, not the nested problem and arrays
        ests = []
        for n, p in self.parameters.items():
            se = "" if p.standard_error is None else f" +- {p.standard_error:.3g}"
            ests.append(f"{n}={p.estimate:.6g}{se} ({p.verdict.label})")
        p = "" if self.p_value is None else f", p={self.p_value:.3g}"
        state = "converged" if self.converged else "not converged"
        return (
            f"FitResult({', '.join(ests)}; chi2={self.chi2_data:.6g} on {self.dof} dof{p}, "
            f"{state}, {len(self.warnings)} warnings) [SI]"
        )

    @property
    def model_rejected(self) -> bool:
        """Whether the chi^2 test rejects the model (p < 0.01, or an exactly determined
        problem it cannot match)."""
        return self.consistent is False

    @property
    def estimate(self) -> dict[str, float]:
        """name -> estimate [SI]."""
        return {n: p.estimate for n, p in self.parameters.items()}

    @property
    def se(self) -> dict[str, float | None]:
        """name -> standard error [SI]."""
        return {n: p.standard_error for n, p in self.parameters.items()}

    @property
    def wald95(self) -> dict[str, tuple[float | None, float | None]]:
        """name -> Wald 95 % interval [SI]."""
        return {n: p.wald_95 for n, p in self.parameters.items()}

    @property
    def profile95(self) -> dict[str, tuple[float | None, float | None]]:
        """name -> profile 95 % interval [SI] (None for a side left open)."""
        return {n: p.profile.interval for n, p in self.parameters.items()}

    @property
    def profiles(self) -> dict[str, Profile]:
        """name -> ``Profile``."""
        return {n: p.profile for n, p in self.parameters.items()}

    @property
    def verdict(self) -> dict[str, str]:
        """name -> verdict label (one of ``VERDICTS``)."""
        return {n: p.verdict.label for n, p in self.parameters.items()}

    @property
    def evidence(self) -> dict[str, str]:
        """name -> the evidence of its verdict."""
        return {n: p.verdict.evidence for n, p in self.parameters.items()}

    def to_json(self) -> dict[str, Any]:
        """The fit part of result.json (``spinejax fit`` adds the campaign and settings)."""
        return dict(
            parameters={n: p.to_json() for n, p in self.parameters.items()},
            correlation=dict(
                names=self.problem.names, matrix=np.asarray(self.correlation).tolist()
            ),
            objective=self.chi2,
            chi2=self.chi2_data,
            dof=self.dof,
            p_value=self.p_value,
            consistent=self.consistent,
            converged=self.converged,
            convergence=dict(
                converged=self.converged,
                reason=self.convergence,
                decrement=_finite_or_none(self.decrement),
                tolerance=DECREMENT_TOL,
            ),
            verdicts=dict(VERDICT_RULES),
            multistart=self.starts,
            fisher_eigenvalues=np.asarray(self.fisher_eigenvalues).tolist(),
            n_data=self.problem.n_data,
            model_rejected=self.model_rejected,
            warnings=list(self.warnings),
            outside_theory={
                k: dict(points=n, first_time_s=t) for k, (n, t) in self.outside_theory.items()
            },
            dropped_outside_theory=dict(self.dropped),
            **self._specimens_json(),
        )

    def _specimens_json(self) -> dict[str, Any]:
        """result.json's view by specimen (nothing for a campaign without specimens): the
        shared parameters' names; per specimen its fixed properties [SI], its own
        parameters' entries (by property name) and its data ids; the populations."""
        prob = self.problem
        if not prob.specimens:
            return {}
        specimens = {}
        for sp in prob.specimens:
            own = [f for f in prob.free if f.specimen == sp.name]
            specimens[sp.name] = dict(
                properties={k: float(v) for k, v in sp.properties.items()},
                parameters={f.name: self.parameters[f.key].to_json() for f in own},
                series=[s.id for s in prob.series if s.specimen == sp.name],
                scalars=[d.id for d in prob.scalars if d.specimen == sp.name],
            )
        return dict(
            shared_parameters=[f.key for f in prob.free if not f.specimen],
            specimens=specimens,
            populations={n: p.to_json() for n, p in self.populations.items()},
        )


@dataclasses.dataclass(frozen=True)
class ParameterCoverage:
    """Coverage of one parameter's 95 % intervals: ``coverage`` the fraction of the
    counted draws whose Wald interval held the truth; ``mc_standard_error`` sqrt(p (1 - p)
    / n); ``mean_estimate`` [SI] over the draws' estimates; ``truth`` [SI];
    ``profile_coverage`` and ``profile_mc_standard_error`` the same for the
    profile-likelihood interval (None when not computed). Which draws count is the
    study's ``mode`` (``CoverageStudy``)."""

    coverage: float
    mc_standard_error: float
    mean_estimate: float
    truth: float
    profile_coverage: float | None = None
    profile_mc_standard_error: float | None = None


@dataclasses.dataclass(frozen=True)
class DrawFit:
    """What ``fit`` reported for one noise draw of a coverage study run as the fits run
    (``mode`` 'as-fit'): ``draw`` its index; ``converged`` and ``convergence`` (the
    sentence); ``chi2`` (data) and ``p_value``; per parameter name the ``estimate`` [SI],
    ``wald_95`` and ``profile_95`` [SI] as reported (None where the fit gives none) and
    the ``verdict``; ``not_reproduced`` how many warnings say an observation or channel is
    not reproduced; ``seconds`` the fit's wall time."""

    draw: int
    converged: bool
    convergence: str
    chi2: float
    p_value: float | None
    estimate: dict[str, float]
    wald_95: dict[str, tuple[float | None, float | None]]
    profile_95: dict[str, tuple[float | None, float | None]]
    verdict: dict[str, str]
    not_reproduced: int
    seconds: float = float("nan")

    @classmethod
    def from_result(cls, draw: int, res: FitResult, seconds: float = float("nan")) -> DrawFit:
        """The record of draw ``draw`` from its ``FitResult``."""
        return cls(
            draw=draw,
            converged=res.converged,
            convergence=res.convergence,
            chi2=res.chi2_data,
            p_value=res.p_value,
            estimate=res.estimate,
            wald_95=res.wald95,
            profile_95=res.profile95,
            verdict=res.verdict,
            not_reproduced=sum("is not reproduced" in w for w in res.warnings),
            seconds=seconds,
        )

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> DrawFit:
        """The inverse of ``dataclasses.asdict`` through JSON (intervals as pairs)."""
        d = dict(d)
        for key in ("wald_95", "profile_95"):
            d[key] = {n: (v[0], v[1]) for n, v in d[key].items()}
        d["seconds"] = float("nan") if d.get("seconds") is None else d["seconds"]
        return cls(**d)

    def covers(self, name: str, truth: float, kind: str) -> bool:
        """Whether the ``kind`` ('wald' or 'profile') interval of ``name`` holds ``truth``;
        False for an unconverged draw or a missing end (a miss, not a skipped draw)."""
        lo, hi = (self.wald_95 if kind == "wald" else self.profile_95)[name]
        return self.converged and lo is not None and hi is not None and lo <= truth <= hi


@dataclasses.dataclass(frozen=True)
class CoverageStudy:
    """The result of ``coverage_study``: ``n_draws`` noise draws, ``n_converged`` of them
    fitted to convergence, ``parameters``: name -> ``ParameterCoverage``; ``mode``:
    'truth-start' (each draw refitted by LM from the truth; only converged draws are
    counted) or 'as-fit' (each draw fitted as ``fit`` and ``spinejax fit`` do, from the
    campaign's starts; every draw is counted, an unconverged one or a missing interval
    as a miss); ``draws``: the ``DrawFit`` of each draw ('as-fit' only)."""

    n_draws: int
    n_converged: int
    parameters: dict[str, ParameterCoverage]
    mode: str = "truth-start"
    draws: tuple[DrawFit, ...] = ()

    @property
    def convergence_rate(self) -> float:
        """n_converged / n_draws."""
        return self.n_converged / self.n_draws

    @property
    def verdict_counts(self) -> dict[str, int]:
        """'as-fit': how many draws got each combination of verdicts ('E: identifiable,
        lam_bar: ...' -> count), and 'not converged' for the unconverged draws."""
        out: dict[str, int] = {}
        for d in self.draws:
            key = ", ".join(f"{n}: {v}" for n, v in d.verdict.items())
            key = key if d.converged else f"not converged; {key}"
            out[key] = out.get(key, 0) + 1
        return out

    def to_json(self) -> dict[str, Any]:
        """As a plain dict: n_draws, n_converged, convergence_rate, mode, parameters:
        {name: {coverage, ...}}, verdict_counts and draws ('as-fit')."""
        computed = {
            "convergence_rate": self.convergence_rate,
            "verdict_counts": self.verdict_counts,
        }
        return to_document(self, last=computed)


def _finite_or_none(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def _nan_if_none(v: float | None) -> float:
    return float("nan") if v is None else v


def write_fit_mat(path: str | Path, res: FitResult, doc: dict[str, Any]) -> None:
    """Write ``result.mat`` (MATLAB): ``summary``, the numbers of result.json (``doc``) as
    a struct (nested keys joined by '_'); ``names`` order of ``estimate_si``,
    ``standard_error_si`` (k, 1), ``correlation`` (k, k); ``data``, ``sigma``,
    ``predictions`` (n_data, 1) [SI] in the data vector's order; ``profile_<name>`` (n, 2)
    columns value [SI], Delta chi^2 for each profiled parameter."""
    names = list(res.parameters)
    arrays: dict[str, Any] = {
        "estimate_si": np.array([[res.parameters[n].estimate] for n in names]),
        "standard_error_si": np.array(
            [[_nan_if_none(res.parameters[n].standard_error)] for n in names], dtype=float
        ),
        "correlation": np.asarray(res.correlation, dtype=float),
        "data": np.asarray(res.data)[:, None],
        "sigma": np.asarray(res.sigma)[:, None],
        "predictions": np.asarray(res.predictions)[:, None],
    }
    for n in names:
        prof = res.parameters[n].profile
        if prof.values:
            arrays[f"profile_{n}"] = np.column_stack([prof.values, prof.delta_chi2])
    arrays["names"] = np.array(names, dtype=object)  # a cell array of strings
    write_mat_file(path, arrays, doc)
