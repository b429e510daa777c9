"""A parsed uncertainty spec: its inputs, fixed values, outputs, failure criterion and solve
settings, and the map from uniforms to the property and forcing matrices of the engine."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._errors import OptionError, SpecError
from .._inputs.forcing import Pulse
from .._inputs.properties import PAPER_1970, PROPERTY_FIELDS, Properties, check_properties
from .._inputs.pulses import parse_pulse
from .._solve.options import COMPONENT_OPTIONS, OPTION_NAMES, SolveOptions
from .._units import G0, as_si, display_unit, si_label
from .distributions import EPS, Dist, gaussian_copula, sample_unit
from .pulses import pulse_end_time, scaled_pulse, unit_pulse

FIELDS = tuple(PROPERTY_FIELDS)  # column order of the property matrix
DEFAULT_QUANTILES = (0.01, 0.05, 0.5, 0.95, 0.99)

#: Outputs of one Monte Carlo sample: name -> (kind, description). Kinds: stress, force,
#: length, time, dimensionless, G.
OUTPUTS: dict[str, tuple[str, str]] = {
    "peak_max_stress": (
        "stress",
        "peak of the largest compressive fibre stress over the whole column (either fibre)",
    ),
    "t_peak_max_stress": ("time", "time of the peak of the column's largest fibre stress"),
    "x_peak_max_stress": ("length", "where that peak is: distance from the base"),
    "peak_max_stress_anterior": (
        "stress",
        "peak compressive stress of the anterior (concave) fibre over the column",
    ),
    "peak_max_stress_posterior": (
        "stress",
        "peak compressive stress of the posterior (convex) fibre over the column",
    ),
    "peak_max_tensile_stress": (
        "stress",
        "peak tensile fibre stress over the column (tension > 0; < 0: none)",
    ),
    "peak_stress_total": ("stress", "peak of the maximum compressive fibre stress at mid-span"),
    "peak_stress_bending": ("stress", "peak of the bending part |M_b| d / I at mid-span"),
    "peak_stress_axial": ("stress", "peak of the axial part P / A at mid-span"),
    "bending_share": (
        "dimensionless",
        "bending share |sb| / (|sa| + |sb|) of the mid-span fibre stress at the time of its peak",
    ),
    "t_peak_stress": ("time", "time of the peak mid-span fibre stress"),
    "peak_base_force": ("force", "peak axial force at the base (compression)"),
    "peak_head_force": ("force", "peak axial force at the head (compression)"),
    "min_head_force": ("force", "least head force (negative: tension)"),
    "peak_deflection": ("length", "peak mid-span deflection y - y0 (growth of the bow)"),
    "peak_slope": ("dimensionless", "peak of max |y'| over the column [rad]"),
    "peak_strain": ("dimensionless", "peak of max |axial strain| over the column"),
    "dri": ("G", "Dynamic Response Index of the sample's pulse (Stech-Payne)"),
}
DEFAULT_OUTPUTS = (
    "peak_max_stress",
    "x_peak_max_stress",
    "peak_stress_total",
    "bending_share",
    "peak_base_force",
    "peak_head_force",
    "peak_deflection",
    "dri",
)
# Output kind -> unit kind of a strength compared with it.
LOAD_KINDS = {"stress": "pressure", "force": "force", "length": "length"}
#: The failure criterion's output when a spec names none: the column's largest stress.
DEFAULT_FAILURE_OUTPUT = "peak_max_stress"
PEAK_WINDOWS = ("full", "valid")
DTYPES = ("float64", "float32")
#: How the engine steps a device's samples: 'per-sample' (each its own adaptive step
#: sequence: a sample's result depends on nothing else in the run) or 'shared' (packs of up
#: to ``engine.SHARED_PACK`` samples as one system under one step-size controller: faster,
#: and each sample still meets the tolerance, but its steps, so its last digits, depend on
#: its pack-mates, i.e. on the chunk and the device count, and a pack that reaches
#: ``max_steps`` fails as a whole).
MC_STEPPINGS = ("per-sample", "shared")
#: The Monte Carlo settings beside the solve options, and the values each may take.
CHOICES = {"peak_window": PEAK_WINDOWS, "dtype": DTYPES, "stepping": MC_STEPPINGS}
# Solve options that summary.json lists only when a spec changes them from the default
# (so the files of specs that do not name them stay as they were).
_LISTED_IF_SET = (
    "n_quad",
    "n_tail",
    "seat",
    "viscoelastic",
    "restraint",
    "kinematics",
    "n_segments",
    "accuracy",
)


def display_kind(kind: str) -> str:
    """The display-unit kind of an input's unit kind (a modulus is shown as a stress)."""
    return {"pressure": "stress"}.get(kind, kind)


#: The accuracy of a Monte Carlo or sensitivity solve whose [model] table sets neither an
#: accuracy nor a mode count or tolerance: a target error of the headline peaks of 1e-3 of
#: the peak (SolveOptions(accuracy=...), the measured table). At N = 10,000 samples the
#: statistical error of an exceedance probability near 0.5 is 5e-3, and a bias of 1e-3 of
#: the peak moves it by ~1e-3 (for a peak's spread of 30 %): below the sampling error.
MC_ACCURACY = 1e-3


def _mc_options() -> SolveOptions:
    return SolveOptions(accuracy=MC_ACCURACY)


@dataclass(frozen=True)
class McSettings:
    """How every sample is solved: the solve options (one compile per distinct set; by
    default ``SolveOptions(accuracy=MC_ACCURACY)``), where its peaks are taken ('full'
    window or its 'valid' part), the dtype of the solve ('float64' or 'float32') and the
    engine's ``stepping`` (``MC_STEPPINGS``: 'per-sample', the default, or 'shared').
    Hashable: the engine's compile cache is keyed on it."""

    options: SolveOptions = field(default_factory=_mc_options)
    peak_window: str = "full"
    dtype: str = "float64"
    stepping: str = "per-sample"

    def __post_init__(self):
        for name, choices in CHOICES.items():
            if getattr(self, name) not in choices:
                raise OptionError(
                    f"{name}: got {getattr(self, name)!r}, expected one of {list(choices)}"
                )
        if self.stepping == "shared" and not self.options.kinematics.modal:
            raise OptionError(
                "stepping: got 'shared' with kinematics='exact', expected 'per-sample' (the "
                "batch-as-one-system path is the modal model's)"
            )

    @property
    def t_end(self) -> float:
        """The end of the solve window [s]."""
        return self.options.t_end

    def replace(self, **changes: Any) -> McSettings:
        """A copy with some settings changed: any ``SolveOptions`` field (``duration``;
        the older name ``t_end`` is read as it), ``peak_window``, ``dtype`` or
        ``stepping``. ``SpecError`` names a bad one."""
        own = {k: changes.pop(k) for k in CHOICES if k in changes}
        if "t_end" in changes:
            changes["duration"] = changes.pop("t_end")
        for k in changes:
            if k not in OPTION_NAMES:
                raise SpecError(f"model.{k}: unknown solve option")
        try:
            return dataclasses.replace(self, options=self.options.replace(**changes), **own)
        except OptionError as e:
            raise SpecError(f"model.{e}") from None

    def as_dict(self) -> dict[str, Any]:
        """The settings as written to summary.json and sensitivity.json (times in s)."""
        o = self.options
        out: dict[str, Any] = {
            "t_end": o.t_end,
            "n_save": o.n_save,
            "n_axial": o.n_axial,
            "n_bending": o.n_bending,
            "supports": o.supports,
            "rtol": o.rtol,
            "atol": o.atol,
            "max_steps": o.max_steps,
            "solver": o.solver,
            "peak_window": self.peak_window,
            "dtype": self.dtype,
        }
        default = SolveOptions()
        for k in _LISTED_IF_SET:
            field = {"viscoelastic": "material"}.get(k, k)  # the material by its old key
            if field in COMPONENT_OPTIONS:  # a component, by its name
                got = getattr(o, field).label
                if got != getattr(default, field).label:
                    out[k] = got
            elif getattr(o, k) != getattr(default, k):
                out[k] = getattr(o, k)
        if self.stepping != "per-sample":  # so a spec without it keeps its digest
            out["stepping"] = self.stepping
        if o.measured_error is not None:
            out["measured_error"] = o.measured_error
        return out


@dataclass(frozen=True)
class Input:
    """One uncertain input: a property, the G level ``gz``, the pulse ``duration`` or the
    failure ``strength``."""

    name: str
    group: str  # properties | forcing | failure
    kind: str  # unit kind: pressure, length, ..., dimensionless, G, time
    dist: Dist

    @property
    def unit_si(self) -> str:
        """Label of the input's SI unit ('G' for the G level, '' when dimensionless)."""
        return si_label(self.kind)

    def display_unit(self, units: str) -> tuple[str, float]:
        """(label, factor from SI) of the input in the ``units`` system ('si' | 'imperial')."""
        return display_unit(display_kind(self.kind), units)


@dataclass(frozen=True)
class Failure:
    """The failure criterion: ``output`` > strength (``strength`` in SI when fixed; None
    when it is the uncertain input 'strength'); ``kind`` is the strength's unit kind."""

    output: str
    strength: float | None
    kind: str


@dataclass(frozen=True)
class Spec:
    """A parsed, checked uncertainty spec. Build with ``load_spec`` or ``parse_spec``."""

    title: str
    source: str
    fixed: dict[str, float]  # properties fixed (SI; may hold "mu" instead of "lam_bar")
    inputs: tuple[Input, ...]
    correlation: np.ndarray | None  # (D, D) over inputs, or None (independent)
    pulse_spec: str
    gz: float | None  # fixed G level [G], or None when uncertain
    outputs: tuple[str, ...]
    failure: Failure | None
    model: McSettings
    units: str = "imperial"
    raw: dict = field(default_factory=dict, compare=False, repr=False)

    # ---- derived -----------------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        """Names of the uncertain inputs, in column order."""
        return [i.name for i in self.inputs]

    @property
    def dim(self) -> int:
        """Number of uncertain inputs D."""
        return len(self.inputs)

    @property
    def uses_mu(self) -> bool:
        return "mu" in self.fixed or "mu" in self.names

    @property
    def d_derived(self) -> bool:
        """d = sqrt(3) r per sample unless d is given (as Properties.create does)."""
        return "d" not in self.fixed and "d" not in self.names

    @property
    def options(self) -> SolveOptions:
        """The solve options of every sample."""
        return self.model.options

    @functools.cached_property
    def pulse(self) -> Pulse:
        """The nominal pulse (peak at the fixed or median G level)."""
        gz = self.gz if self.gz is not None else self.input("gz").dist.median()
        p = parse_pulse(self.pulse_spec, gz)
        if "duration" in self.names:
            end = pulse_end_time(p)
            assert end is not None  # the parser refuses a duration for a sustained pulse
            p = scaled_pulse(p, p.amplitude, self.input("duration").dist.median() / end)
        return p

    def longest_pulse(self) -> float | None:
        """The latest end [s] of any sample's pulse (None: a sustained pulse): the nominal
        pulse's end, or the top of the sampled ``duration``'s range (its 1 - EPS quantile)."""
        end = pulse_end_time(self.unit_pulse)
        if end is None:
            return None
        if "duration" in self.names:
            return float(self.input("duration").dist.ppf(np.asarray([1 - EPS]))[0])
        return end

    @property
    def window_note(self) -> str | None:
        """A note when the runs end before the longest pulse does (an explicit ``t_end``
        shorter than it), else None."""
        end = self.longest_pulse()
        if end is None or self.model.t_end >= end * (1 - 1e-9):
            return None
        return (
            f"the runs end at {self.model.t_end * 1e3:.4g} ms (model.duration), before the pulse "
            f"does (up to {end * 1e3:.4g} ms): the loading after the run's end is not simulated"
        )

    @functools.cached_property
    def unit_pulse(self) -> Pulse:
        """The pulse shape with a peak of 1 m/s^2 and its nominal times."""
        return unit_pulse(self.pulse_spec)

    def input(self, name: str) -> Input:
        for i in self.inputs:
            if i.name == name:
                return i
        raise KeyError(name)

    def nominal(self) -> dict[str, float]:
        """Every input at its median (the point of the local sensitivities)."""
        return {i.name: i.dist.median() for i in self.inputs}

    def median_strength(self) -> float:
        """The failure strength [SI]: fixed, or the median of its distribution."""
        assert self.failure is not None
        if self.failure.strength is not None:
            return self.failure.strength
        return self.input("strength").dist.median()

    def replace_model(self, **changes) -> Spec:
        """A copy with some solve settings changed (e.g. fewer modes for a quick look):
        ``SolveOptions`` fields (``duration``; ``t_end`` is read as it), ``peak_window``,
        ``dtype``, ``stepping``."""
        return dataclasses.replace(self, model=self.model.replace(**changes))

    def canonical(self) -> dict[str, Any]:
        """A JSON-able description; its hash identifies the spec for --resume."""
        return {
            "title": self.title,
            "fixed": self.fixed,
            "inputs": [
                {
                    "name": i.name,
                    "group": i.group,
                    "kind": i.kind,
                    "dist": i.dist.kind,
                    "params": dict(i.dist.params),
                }
                for i in self.inputs
            ],
            "correlation": None if self.correlation is None else self.correlation.tolist(),
            "pulse": self.pulse_spec,
            "gz": self.gz,
            "outputs": list(self.outputs),
            "failure": None if self.failure is None else dataclasses.asdict(self.failure),
            "model": self.model.as_dict(),
        }

    def digest(self) -> str:
        """sha256 of ``canonical()``."""
        text = json.dumps(self.canonical(), sort_keys=True, allow_nan=True)
        return hashlib.sha256(text.encode()).hexdigest()

    # ---- sampling ----------------------------------------------------------------------
    def sample_unit(self, n: int, seed: int = 0, sobol: bool = False) -> np.ndarray:
        """(n, D) uniforms in [EPS, 1-EPS]: seeded pseudo-random, or scrambled Sobol."""
        return sample_unit(n, self.dim, seed=seed, sobol=sobol)

    def transform(self, u: np.ndarray, *, correlated: bool = True) -> np.ndarray:
        """Uniforms (n, D) -> inputs (n, D) in SI (G for gz): the Gaussian copula (when the
        spec has a correlation) then each marginal's inverse CDF."""
        u = np.asarray(u, dtype=float)
        if u.ndim != 2 or u.shape[1] != self.dim:
            raise OptionError(f"expected uniforms of shape (n, {self.dim}), got {u.shape}")
        if correlated and self.correlation is not None:
            u = gaussian_copula(u, self.correlation)
        u = np.clip(u, EPS, 1 - EPS)
        if self.dim == 0:
            return np.zeros((u.shape[0], 0))
        return np.stack([inp.dist.ppf(u[:, k]) for k, inp in enumerate(self.inputs)], axis=1)

    def columns(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Inputs (n, D) -> property matrix (n, F) in ``FIELDS`` order [SI], forcing matrix
        (n, 2) [amplitude m/s^2, time scale of the pulse] and the strength (n,) or None."""
        x = np.asarray(x, dtype=float)
        n = x.shape[0]
        vals: dict[str, np.ndarray] = {k: np.full(n, v) for k, v in self.base_values().items()}
        for k, inp in enumerate(self.inputs):
            if inp.group == "properties":
                vals[inp.name] = x[:, k]
        if self.uses_mu:
            vals["lam_bar"] = vals["M"] / (vals.pop("mu") * vals["A"] * vals["L"])
        if self.d_derived:
            vals["d"] = math.sqrt(3.0) * vals["r"]
        props = np.stack([vals[f] for f in FIELDS], axis=1)
        if self.gz is None:
            gz = x[:, self.names.index("gz")]
        else:
            gz = np.full(n, float(self.gz))
        amp = gz * G0
        if "duration" in self.names:  # the pulse's times scaled to the sampled duration
            end = pulse_end_time(self.unit_pulse)
            assert end is not None
            scale = x[:, self.names.index("duration")] / end
        else:
            scale = np.ones(n)
        forcing = np.stack([amp, scale], axis=1)
        strength = None
        if self.failure is not None:
            strength = (
                x[:, self.names.index("strength")]
                if "strength" in self.names
                else np.full(n, float(self.median_strength()))
            )
        return props, forcing, strength

    @functools.cached_property
    def _base_values(self) -> dict[str, float]:
        base = dict(self.fixed)
        q: dict[str, Any] = dict(PAPER_1970)
        q.update(base)
        if "mu" in q:
            q.pop("lam_bar", None)
        for name in self.names:
            q.pop(name, None)
        # the uncertain ones at their medians, only to complete the preset's set
        med = {i.name: i.dist.median() for i in self.inputs if i.group == "properties"}
        props = Properties.paper_1970(**as_si({**q, **med}))
        out = props.as_dict()
        if self.uses_mu:
            out.pop("lam_bar")
            out["mu"] = float(props.mu)
        for name in med:
            out.pop(name, None)
        if self.d_derived:
            out.pop("d")
        return out

    def base_values(self) -> dict[str, float]:
        """Fixed property values (preset + overrides) in SI, before the uncertain ones
        (holds 'mu' instead of 'lam_bar' when the spec gives a density; no 'd' when d
        follows r). Validated: the preset with these values and the medians is physical."""
        return dict(self._base_values)

    def check_samples(self, props: np.ndarray) -> None:
        """Raise ``SpecError`` naming the field when any sample (a row of the (n, F)
        property matrix) is non-physical (``check_properties``: the spec's checks make this
        unreachable; kept as a last line before the solve)."""
        try:
            check_properties(
                dict(zip(FIELDS, np.asarray(props).T)),
                prefix=f"{self.source}: properties.",
                error=SpecError,
            )
        except SpecError as e:
            raise SpecError(f"{e}; narrow or truncate the distribution") from None
