"""The typed results of a fit and of a coverage study, and the JSON they are written as."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .._properties import PROPERTY_FIELDS
from .._units import si_label
from .problem import Problem

# The three verdicts a parameter can get (see fit/README.md, "What the verdicts mean").
IDENTIFIABLE = "identifiable"
PRACTICALLY_NON_IDENTIFIABLE = "practically non-identifiable"
STRUCTURALLY_NON_IDENTIFIABLE = "structurally non-identifiable"
VERDICTS = (IDENTIFIABLE, PRACTICALLY_NON_IDENTIFIABLE, STRUCTURALLY_NON_IDENTIFIABLE)


@dataclasses.dataclass(frozen=True)
class Profile:
    """The profile likelihood of one parameter.

    Fields: ``values`` [SI] the grid the parameter was held at (empty when profiles were
    skipped); ``delta_chi2`` chi^2 minus the best fit's at each (the others re-optimised);
    ``lower``, ``upper`` [SI] the 95 % interval, where Delta chi^2 first reaches 3.84 on
    each side of the estimate (None: not reached over the explored range, or skipped)."""

    values: tuple[float, ...] = ()
    delta_chi2: tuple[float, ...] = ()
    lower: float | None = None
    upper: float | None = None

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
    (``Profile``); ``verdict`` (``Verdict``)."""

    name: str
    estimate: float
    unit: str
    standard_error: float
    wald_95: tuple[float, float]
    profile: Profile
    verdict: Verdict

    def to_json(self) -> dict[str, Any]:
        """The parameter's entry of result.json."""
        return dict(
            estimate=self.estimate,
            unit=self.unit,
            standard_error=self.standard_error,
            wald_95=list(self.wald_95),
            profile_95=[self.profile.lower, self.profile.upper],
            verdict=self.verdict.label,
            evidence=self.verdict.evidence,
        )


def si_unit(name: str) -> str:
    """The SI unit of property ``name`` as result.json spells it ('Pa', 'm^2', '1', ...)."""
    return si_label(PROPERTY_FIELDS[name][0]) or "1"


@dataclasses.dataclass(frozen=True)
class FitResult:
    """The result of ``fit``.

    Fields: ``problem`` (the ``Problem`` fitted); ``z`` the best point in the unconstrained
    space, shape (k,); ``parameters``: name -> ``ParameterFit``, in the problem's order;
    ``correlation`` (k, k) of the Gauss-Newton covariance; ``chi2`` the objective at the
    best fit (data and priors); ``chi2_data`` its data part; ``dof`` = n_data - k;
    ``p_value`` of chi2_data on dof degrees of freedom (None when dof <= 0);
    ``consistent`` whether the data pass the test (p >= 0.01; for dof <= 0 whether the
    model matches them exactly); ``converged`` (a start converged to a stationary point);
    ``starts`` the number of starts; ``fisher_eigenvalues`` (k,) of J^T J in z, ascending;
    ``predictions``, ``data``, ``sigma`` [SI], shape (n_data,), in the data vector's order.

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

    @property
    def estimate(self) -> dict[str, float]:
        """name -> estimate [SI]."""
        return {n: p.estimate for n, p in self.parameters.items()}

    @property
    def se(self) -> dict[str, float]:
        """name -> standard error [SI]."""
        return {n: p.standard_error for n, p in self.parameters.items()}

    @property
    def wald95(self) -> dict[str, tuple[float, float]]:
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
            multistart=self.starts,
            fisher_eigenvalues=np.asarray(self.fisher_eigenvalues).tolist(),
            n_data=self.problem.n_data,
        )


@dataclasses.dataclass(frozen=True)
class ParameterCoverage:
    """Coverage of one parameter's 95 % interval: ``coverage`` the fraction of converged
    draws whose interval held the truth; ``mc_standard_error`` sqrt(p (1 - p) / n);
    ``mean_estimate`` [SI] over those draws; ``truth`` [SI]."""

    coverage: float
    mc_standard_error: float
    mean_estimate: float
    truth: float


@dataclasses.dataclass(frozen=True)
class CoverageStudy:
    """The result of ``coverage_study``: ``n_draws`` noise draws, ``n_converged`` of them
    fitted to convergence (only those are counted), ``parameters``: name ->
    ``ParameterCoverage``."""

    n_draws: int
    n_converged: int
    parameters: dict[str, ParameterCoverage]

    def to_json(self) -> dict[str, Any]:
        """As a plain dict: n_draws, n_converged, parameters: {name: {coverage, ...}}."""
        return dict(
            n_draws=self.n_draws,
            n_converged=self.n_converged,
            parameters={n: dataclasses.asdict(p) for n, p in self.parameters.items()},
        )
