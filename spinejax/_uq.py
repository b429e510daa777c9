"""Uncertainty quantification: specs, sampling, the sharded Monte Carlo engine, statistics.

A *spec* (TOML, see ``docs/uncertainty.md``) gives a distribution for some of the
properties (the rest fixed at the preset or at given values), the forcing (a pulse shape and
a G level, each fixed or uncertain), the outputs of interest and an optional failure criterion.

``load_spec`` parses and checks a spec (every error is a ``ValueError`` naming the field);
``run_mc`` draws the samples (seeded; plain or scrambled-Sobol), evaluates them chunk by
chunk on every device JAX sees (``jax.shard_map`` over the sample axis; inside, ``vmap`` on an
accelerator and ``lax.map``, one sample at a time, on a CPU) and
streams each chunk to a parquet file listed in ``manifest.json``, so a run that was stopped
resumes where it stopped. When every chunk is done it writes ``samples.parquet``,
``summary.json`` and the figures.

Failed solves (``ok`` false) and samples that leave the model's validity range are kept in the
sample table, counted in the summary by reason, and left out of the statistics (which are
taken over the successful samples, with the counts stated) - never silently dropped.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._properties import PROPERTY_ALIASES, PAPER_1970, PROPERTY_FIELDS
from ._units import G0, UnitError, display_unit, to_si
from ._units import si_label as unit_si

# ---------------------------------------------------------------------------------------------
# constants

FIELDS = tuple(PROPERTY_FIELDS)  # column order of the property matrix
EPS = 1e-12  # uniforms are kept in [EPS, 1 - EPS]; joint limits are checked at these quantiles
DEFAULT_QUANTILES = (0.01, 0.05, 0.5, 0.95, 0.99)
# validity limits of the theory, and the one-sample-at-a-time choice on CPUs
from ._solve import SLOPE_LIMIT, STRAIN_LIMIT, serial_is_faster  # noqa: E402

# Outputs of one sample: name -> (kind, description). Kinds: stress, force, length, time,
# dimensionless, G.
OUTPUTS: dict[str, tuple[str, str]] = {
    "peak_stress_total": ("stress", "peak of the maximum compressive fibre stress at mid-span"),
    "peak_stress_bending": ("stress", "peak of the bending part |M_b| d / I at mid-span"),
    "peak_stress_axial": ("stress", "peak of the axial part P / A at mid-span"),
    "bending_share": (
        "dimensionless",
        "bending share |sb| / (|sa| + |sb|) of the mid-span fibre stress at the time of its peak",
    ),
    "t_peak_stress": ("time", "time of the peak total fibre stress"),
    "peak_base_force": ("force", "peak axial force at the base (compression)"),
    "peak_head_force": ("force", "peak axial force at the head (compression)"),
    "min_head_force": ("force", "least head force (negative: tension)"),
    "peak_deflection": ("length", "peak mid-span deflection y - y0 (growth of the bow)"),
    "peak_slope": ("dimensionless", "peak of max |y'| over the column [rad]"),
    "peak_strain": ("dimensionless", "peak of max |axial strain| over the column"),
    "dri": ("G", "Dynamic Response Index of the sample's pulse (Stech-Payne)"),
}
DEFAULT_OUTPUTS = (
    "peak_stress_total",
    "bending_share",
    "peak_base_force",
    "peak_head_force",
    "peak_deflection",
    "dri",
)
LOAD_KINDS = {"stress": "pressure", "force": "force", "length": "length"}

class SpecError(ValueError):
    """A bad uncertainty spec; the message names the file and the field."""


# ---------------------------------------------------------------------------------------------
# distributions

_DIST_KEYS = {
    "normal": ({"mean", "sd"}, {"low", "high"}),
    "truncnormal": ({"mean", "sd"}, {"low", "high"}),
    "lognormal": (set(), set()),  # {median, gsd} or {mean, sd}: checked below
    "uniform": ({"low", "high"}, set()),
    "triangular": ({"low", "mode", "high"}, set()),
}
_DIST_ALIASES = {"truncated_normal": "truncnormal", "truncated-normal": "truncnormal",
                 "log-normal": "lognormal", "gaussian": "normal", "triang": "triangular"}


@dataclass(frozen=True)
class Dist:
    """A univariate distribution of one input, parameters in SI (or G for the G level)."""

    kind: str
    params: tuple[tuple[str, float], ...]

    @property
    def p(self) -> dict[str, float]:
        return dict(self.params)

    @functools.cached_property
    def frozen(self):
        from scipy import stats

        p = self.p
        if self.kind == "lognormal":
            return stats.lognorm(s=math.log(p["gsd"]), scale=p["median"])
        if self.kind == "uniform":
            return stats.uniform(loc=p["low"], scale=p["high"] - p["low"])
        if self.kind == "triangular":
            w = p["high"] - p["low"]
            return stats.triang(c=(p["mode"] - p["low"]) / w, loc=p["low"], scale=w)
        if self.kind == "normal":
            return stats.norm(loc=p["mean"], scale=p["sd"])
        if self.kind == "truncnormal":
            lo, hi = p.get("low", -math.inf), p.get("high", math.inf)
            return stats.truncnorm(
                a=(lo - p["mean"]) / p["sd"], b=(hi - p["mean"]) / p["sd"],
                loc=p["mean"], scale=p["sd"],
            )
        if self.kind == "fixed":
            return None
        raise AssertionError(self.kind)

    def ppf(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(self.frozen.ppf(u), dtype=float)

    def cdf(self, x):
        return self.frozen.cdf(x)

    def median(self) -> float:
        return float(self.ppf(np.asarray(0.5)))

    def support(self) -> tuple[float, float, bool, bool]:
        """(low, high, low attained, high attained) of the support."""
        p = self.p
        if self.kind == "lognormal":
            return 0.0, math.inf, False, False
        if self.kind == "normal":
            return -math.inf, math.inf, False, False
        if self.kind == "truncnormal":
            lo, hi = p.get("low", -math.inf), p.get("high", math.inf)
            return lo, hi, math.isfinite(lo), math.isfinite(hi)
        return p["low"], p["high"], True, True

    def describe(self, unit: str = "", factor: float = 1.0) -> str:
        def fmt(k, v):
            if k in ("gsd",):
                return f"{k}={v:g}"
            return f"{k}={v * factor:.6g}{(' ' + unit) if unit else ''}"

        return f"{self.kind}(" + ", ".join(fmt(k, v) for k, v in self.params) + ")"


# ---------------------------------------------------------------------------------------------
# the spec


@dataclass(frozen=True)
class ModelSettings:
    """Static solve options (one compile per distinct set)."""

    t_end: float = 0.040
    n_save: int = 401
    n_axial: int = 32
    n_bending: int = 32
    supports: str = "pinned"
    rtol: float = 1e-8
    atol: float = 1e-10
    max_steps: int = 100_000
    solver: str = "dopri8"
    peak_window: str = "full"
    dtype: str = "float64"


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
        return unit_si(self.kind)


@dataclass(frozen=True)
class Failure:
    output: str
    strength: float | None  # SI, when fixed (else the input "strength")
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
    model: ModelSettings
    units: str = "imperial"
    raw: dict = field(default_factory=dict, compare=False, repr=False)

    # ---- derived -----------------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        return [i.name for i in self.inputs]

    @property
    def dim(self) -> int:
        return len(self.inputs)

    @property
    def uses_mu(self) -> bool:
        return "mu" in self.fixed or "mu" in self.names

    @property
    def d_derived(self) -> bool:
        """d = sqrt(3) r per sample unless d is given (as Properties.create does)."""
        return "d" not in self.fixed and "d" not in self.names

    @functools.cached_property
    def pulse(self):
        """The nominal pulse (peak at the fixed or median G level)."""
        from ._forcing import parse_pulse

        gz = self.gz if self.gz is not None else self.input("gz").dist.median()
        p = parse_pulse(self.pulse_spec, gz)
        if "duration" in self.names:
            p = _scaled_pulse(p, p.amplitude, self.input("duration").dist.median()
                              / _pulse_end(p))
        return p

    def input(self, name: str) -> Input:
        for i in self.inputs:
            if i.name == name:
                return i
        raise KeyError(name)

    def nominal(self) -> dict[str, float]:
        """Every input at its median (the point of the local sensitivities)."""
        return {i.name: i.dist.median() for i in self.inputs}

    def replace_model(self, **changes) -> Spec:
        """A copy with some solve options changed (e.g. fewer modes for a quick look)."""
        for k in changes:
            if k not in {f.name for f in dataclasses.fields(ModelSettings)}:
                raise SpecError(f"model.{k}: unknown solve option")
        return dataclasses.replace(self, model=dataclasses.replace(self.model, **changes))

    def canonical(self) -> dict[str, Any]:
        """A JSON-able description; its hash identifies the spec for --resume."""
        return {
            "title": self.title,
            "fixed": self.fixed,
            "inputs": [
                {"name": i.name, "group": i.group, "kind": i.kind, "dist": i.dist.kind,
                 "params": dict(i.dist.params)}
                for i in self.inputs
            ],
            "correlation": None if self.correlation is None else self.correlation.tolist(),
            "pulse": self.pulse_spec,
            "gz": self.gz,
            "outputs": list(self.outputs),
            "failure": None if self.failure is None else dataclasses.asdict(self.failure),
            "model": dataclasses.asdict(self.model),
        }

    def digest(self) -> str:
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
            raise ValueError(f"expected uniforms of shape (n, {self.dim}), got {u.shape}")
        if correlated and self.correlation is not None:
            from scipy.stats import norm

            chol = np.linalg.cholesky(self.correlation)
            z = norm.ppf(np.clip(u, EPS, 1 - EPS)) @ chol.T
            u = norm.cdf(z)
        u = np.clip(u, EPS, 1 - EPS)
        if self.dim == 0:
            return np.zeros((u.shape[0], 0))
        return np.stack([inp.dist.ppf(u[:, k]) for k, inp in enumerate(self.inputs)], axis=1)

    def columns(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Inputs (n, D) -> property matrix (n, 10) in ``FIELDS`` order [SI], forcing matrix
        (n, 2) [amplitude m/s^2, time scale of the pulse] and the strength (n,) or None."""
        x = np.asarray(x, dtype=float)
        n = x.shape[0]
        vals: dict[str, np.ndarray] = {k: np.full(n, v) for k, v in self._base().items()}
        for k, inp in enumerate(self.inputs):
            if inp.group == "properties":
                vals[inp.name] = x[:, k]
        if self.uses_mu:
            vals["lam_bar"] = vals["M"] / (vals.pop("mu") * vals["A"] * vals["L"])
        if self.d_derived:
            vals["d"] = math.sqrt(3.0) * vals["r"]
        props = np.stack([vals[f] for f in FIELDS], axis=1)
        amp = (x[:, self.names.index("gz")] if "gz" in self.names
               else np.full(n, float(self.gz))) * G0
        if "duration" in self.names:  # the pulse's times scaled to the sampled duration
            scale = x[:, self.names.index("duration")] / _pulse_end(_nominal_shape(self))
        else:
            scale = np.ones(n)
        forcing = np.stack([amp, scale], axis=1)
        strength = None
        if self.failure is not None:
            strength = (x[:, self.names.index("strength")] if "strength" in self.names
                        else np.full(n, float(self.failure.strength)))
        return props, forcing, strength

    @functools.cached_property
    def _base_values(self) -> dict[str, float]:
        return self._compute_base()

    def _base(self) -> dict[str, float]:
        return dict(self._base_values)

    def _compute_base(self) -> dict[str, float]:
        """Fixed property values (preset + overrides) in SI, before the uncertain ones."""
        from ._properties import Properties

        base = {k: v for k, v in self.fixed.items()}
        q = dict(PAPER_1970)
        q.update(base)
        if "mu" in q:
            q.pop("lam_bar", None)
        for name in self.names:
            q.pop(name, None)
        # the uncertain ones at their medians, only to complete the preset's set
        med = {i.name: i.dist.median() for i in self.inputs if i.group == "properties"}
        props = Properties.paper_1970(**{**q, **med})
        out = props.as_dict()
        if self.uses_mu:
            out.pop("lam_bar")
            out["mu"] = float(props.mu)
        for name in med:
            out.pop(name, None)
        if self.d_derived:
            out.pop("d")
        return out

    def check_samples(self, props: np.ndarray) -> None:
        """Raise ``SpecError`` naming the field when any sample is non-physical (the spec's
        checks make this unreachable; kept as a last line before the solve)."""
        bad = ~np.isfinite(props).all(axis=1)
        col = dict(zip(FIELDS, props.T))
        checks = [(f, col[f] <= 0) for f in ("E", "A", "r", "L", "M", "lam_bar", "d")]
        checks += [("Y0", col["Y0"] < 0), ("Y0", math.pi * col["Y0"] / col["L"] > 0.5),
                   ("r", col["r"] >= col["L"])]
        checks += [(z, (col[z] < 0) | (col[z] >= 1)) for z in ("zeta_axial", "zeta_bending")]
        if bad.any():
            raise SpecError(f"{self.source}: {int(bad.sum())} samples have non-finite properties")
        for name, mask in checks:
            if mask.any():
                raise SpecError(
                    f"{self.source}: properties.{name}: {int(mask.sum())} of {len(mask)} samples "
                    "are outside the physical range; narrow or truncate the distribution"
                )


def sample_unit(n: int, d: int, *, seed: int = 0, sobol: bool = False) -> np.ndarray:
    """(n, d) uniforms in [EPS, 1 - EPS]; the same (n, d, seed, sobol) always gives the
    same array. Sobol: scrambled (Owen), first n points of the sequence; powers of 2 keep its
    balance properties."""
    if not (isinstance(n, int | np.integer) and n >= 2):
        raise ValueError(f"--n: got {n!r}, expected at least 2 samples")
    if d == 0:
        return np.zeros((n, 0))
    if sobol:
        import warnings

        from scipy.stats import qmc

        eng = qmc.Sobol(d, scramble=True, rng=np.random.default_rng(seed))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "n is not a power of 2": documented
            u = eng.random(n)
    else:
        u = np.random.default_rng(seed).random((n, d))
    return np.clip(u, EPS, 1 - EPS)


# ---------------------------------------------------------------------------------------------
# parsing


def _tomllib():
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]
    return tomllib


def load_spec(path: str | Path) -> Spec:
    """Read and check a spec file; ``SpecError`` (a ValueError) names the file and field."""
    p = Path(path)
    if not p.is_file():
        what = "is not a file" if p.exists() else "does not exist"
        raise SpecError(f"spec {str(path)!r}: the file {what}")
    tomllib = _tomllib()
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as e:
        raise SpecError(f"spec {str(path)!r}: invalid TOML ({e})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise SpecError(f"spec {str(path)!r}: cannot read it ({e})") from None
    return parse_spec(data, source=str(path))


def parse_spec(data: dict[str, Any] | str, source: str = "spec") -> Spec:
    """Check a spec given as a dict (the parsed TOML) or as TOML text."""
    if isinstance(data, str):
        tomllib = _tomllib()
        try:
            data = tomllib.loads(data)
        except tomllib.TOMLDecodeError as e:
            raise SpecError(f"{source}: invalid TOML ({e})") from None
    return _Parser(source).parse(data)


_NONNEG = {"Y0"}
_UNIT_INTERVAL = {"zeta_axial", "zeta_bending"}


def _domain(name: str) -> tuple[float, float, bool, bool, str]:
    """Physical range (low, high, low closed, high closed, text) of an input."""
    if name in _NONNEG:
        return 0.0, math.inf, True, False, f"{name} >= 0"
    if name in _UNIT_INTERVAL:
        return 0.0, 1.0, True, False, f"0 <= {name} < 1"
    return 0.0, math.inf, False, False, f"{name} > 0"


class _Parser:
    TOP = {"title", "outputs", "units", "model", "forcing", "properties", "correlation",
           "failure"}

    def __init__(self, source: str):
        self.source = source

    def err(self, where: str, msg: str) -> SpecError:
        return SpecError(f"{self.source}: {where}: {msg}")

    # ---- quantities --------------------------------------------------------------------
    def quantity(self, where: str, value: Any, kind: str) -> float:
        """A value in SI (G for kind 'G'); dimensional kinds need a unit."""
        if isinstance(value, bool) or not isinstance(value, str | int | float):
            raise self.err(where, f"expected a number or a string with a unit, got {value!r}")
        if kind == "G":
            if isinstance(value, str):
                try:
                    return float(value)
                except ValueError:
                    pass
                try:
                    return to_si(value, where, "acceleration") / G0
                except UnitError as e:
                    raise self.err(where, str(e).split(": ", 1)[-1]) from None
            return float(value)
        if kind != "dimensionless" and not isinstance(value, str):
            raise self.err(
                where, f"{value!r} needs a unit (a bare number is ambiguous), e.g. "
                f"\"{value} {_EXAMPLE_UNIT.get(kind, 'UNIT')}\""
            )
        try:
            v = to_si(value, where, kind)
        except UnitError as e:
            raise self.err(where, str(e).split(": ", 1)[-1]) from None
        if not math.isfinite(v):
            raise self.err(where, f"{value!r} is not finite")
        return v

    # ---- distributions -----------------------------------------------------------------
    def dist(self, where: str, name: str, table: dict, kind: str) -> Dist:
        if "dist" not in table:
            raise self.err(where, f"no 'dist' key; expected dist = one of {', '.join(_DIST_KEYS)}")
        kind_d = table["dist"]
        if not isinstance(kind_d, str):
            raise self.err(f"{where}.dist", f"expected a string, got {kind_d!r}")
        kind_d = _DIST_ALIASES.get(kind_d.lower(), kind_d.lower())
        if kind_d not in _DIST_KEYS:
            raise self.err(
                f"{where}.dist", f"unknown distribution {table['dist']!r}; expected one of "
                f"{', '.join(_DIST_KEYS)}"
            )
        keys = set(table) - {"dist"}
        if kind_d == "lognormal":
            if keys == {"median", "gsd"}:
                med = self.quantity(f"{where}.median", table["median"], kind)
                gsd = self._number(f"{where}.gsd", table["gsd"])
                if not gsd > 1:
                    raise self.err(
                        f"{where}.gsd", f"got {gsd:g}, expected a geometric standard deviation "
                        "> 1 (gsd = exp(sigma of ln x); 1 would be no spread)"
                    )
                if not med > 0:
                    raise self.err(f"{where}.median", f"got {med:g}, expected > 0")
                params = {"median": med, "gsd": gsd}
            elif keys == {"mean", "sd"}:
                mean = self.quantity(f"{where}.mean", table["mean"], kind)
                sd = self.quantity(f"{where}.sd", table["sd"], kind)
                self._positive_sd(f"{where}.sd", sd)
                if not mean > 0:
                    raise self.err(f"{where}.mean", f"got {mean:g}, expected > 0 for a lognormal")
                s2 = math.log1p((sd / mean) ** 2)
                params = {"median": mean * math.exp(-s2 / 2), "gsd": math.exp(math.sqrt(s2))}
            else:
                raise self.err(
                    where, f"lognormal takes median + gsd, or mean + sd; got {sorted(keys)}"
                )
            d = Dist("lognormal", tuple(params.items()))
        else:
            need, optional = _DIST_KEYS[kind_d]
            missing = need - keys
            extra = keys - need - optional
            if missing:
                raise self.err(where, f"{kind_d} needs {sorted(missing)} (got {sorted(keys)})")
            if extra:
                raise self.err(
                    where, f"{kind_d} does not take {sorted(extra)}; it takes "
                    f"{sorted(need | optional)}"
                )
            params = {k: self.quantity(f"{where}.{k}", table[k], kind) for k in sorted(keys)}
            if "sd" in params:
                self._positive_sd(f"{where}.sd", params["sd"])
            if kind_d == "normal" and ({"low", "high"} & keys):
                kind_d = "truncnormal"  # normal with bounds is the truncated normal
            lo, hi = params.get("low", -math.inf), params.get("high", math.inf)
            if not lo < hi:
                raise self.err(
                    where, f"low ({table.get('low')}) must be below high ({table.get('high')})"
                )
            if kind_d == "triangular" and not lo <= params["mode"] <= hi:
                raise self.err(f"{where}.mode", f"{table['mode']!r} is outside [low, high]")
            if kind_d == "truncnormal":
                from scipy.stats import norm

                mass = norm.cdf((hi - params["mean"]) / params["sd"]) - norm.cdf(
                    (lo - params["mean"]) / params["sd"])
                if not mass > 1e-12:
                    raise self.err(where, "[low, high] holds no probability of the normal")
            order = [k for k in ("mean", "sd", "low", "mode", "high") if k in params]
            d = Dist(kind_d, tuple((k, params[k]) for k in order))
        self._check_domain(where, name, d, kind)
        return d

    def _number(self, where, v) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.err(where, f"expected a number, got {v!r}")
        return float(v)

    def _positive_sd(self, where, sd):
        if not sd > 0:
            raise self.err(where, f"got {sd:g}, expected a positive standard deviation")

    def _check_domain(self, where: str, name: str, d: Dist, kind: str) -> None:
        lo, hi, lo_att, hi_att = d.support()
        dlo, dhi, dlo_c, dhi_c, text = _domain(name)
        unit = unit_si(kind)
        unit = f" {unit}" if unit and unit != "G" else ("" if unit != "G" else " G")
        if lo < dlo or (lo == dlo and lo_att and not dlo_c):
            hint = ("; use lognormal, or truncate it (low/high) inside the physical range"
                    if d.kind in ("normal", "truncnormal") else
                    "; move the lower bound inside the physical range")
            cut = "<" if dlo_c else "<="
            raise self.err(
                where, f"{d.kind} {'without truncation ' if d.kind == 'normal' else ''}puts "
                f"probability on {name} {cut} {dlo:g}{unit}, which is non-physical "
                f"(expected {text}){hint}"
            )
        if hi > dhi or (hi == dhi and hi_att and not dhi_c):
            raise self.err(
                where, f"{d.kind} puts probability on {name} >= {dhi:g}{unit}, which is "
                f"non-physical (expected {text}); truncate it (high) inside the range"
            )

    # ---- sections ----------------------------------------------------------------------
    def parse(self, data: dict[str, Any]) -> Spec:
        if not isinstance(data, dict):
            raise self.err("spec", "expected a TOML table")
        unknown = set(data) - self.TOP
        if unknown:
            raise self.err(
                ", ".join(sorted(unknown)),
                f"unknown section or key; expected {', '.join(sorted(self.TOP))}",
            )
        title = data.get("title", Path(self.source).stem)
        if not isinstance(title, str):
            raise self.err("title", f"expected a string, got {title!r}")
        units = data.get("units", "imperial")
        if units not in ("imperial", "si"):
            raise self.err("units", f"got {units!r}, expected 'imperial' or 'si'")
        model = self.model(self.table(data, "model"))
        fixed, inputs = self.properties(self.table(data, "properties"))
        pulse_spec, gz, f_inputs = self.forcing(self.table(data, "forcing"), model)
        inputs += f_inputs
        outputs = self.outputs(data.get("outputs", list(DEFAULT_OUTPUTS)))
        failure, s_inputs = self.failure(data.get("failure"))
        inputs += s_inputs
        if failure is not None and failure.output not in outputs:
            outputs = (*outputs, failure.output)
        corr = self.correlation(data.get("correlation"), [i.name for i in inputs])
        spec = Spec(
            title=title, source=self.source, fixed=fixed, inputs=tuple(inputs),
            correlation=corr, pulse_spec=pulse_spec, gz=gz, outputs=outputs,
            failure=failure, model=model, units=units, raw=data,
        )
        try:
            spec.pulse  # noqa: B018 - builds (and so checks) the nominal pulse
            spec._base()  # the preset with the fixed values and the medians: validated
        except SpecError:
            raise
        except ValueError as e:
            raise self.err("properties", str(e)) from None
        self.joint(spec)
        return spec

    def table(self, data, key) -> dict:
        v = data.get(key, {})
        if not isinstance(v, dict):
            raise self.err(key, f"expected a table [{key}], got {v!r}")
        return v

    def model(self, t: dict) -> ModelSettings:
        defaults = ModelSettings()
        allowed = {"t_end", "n_save", "n_axial", "n_bending", "supports", "rtol", "atol",
                   "max_steps", "solver", "peak_window", "dtype"}
        unknown = set(t) - allowed
        if unknown:
            raise self.err(
                f"model.{sorted(unknown)[0]}",
                f"unknown option; expected {', '.join(sorted(allowed))}",
            )
        kw: dict[str, Any] = {}
        if "t_end" in t:
            v = self.quantity("model.t_end", t["t_end"], "time")
            if not v > 0:
                raise self.err("model.t_end", f"got {t['t_end']!r}, expected a positive time")
            kw["t_end"] = v
        for k, lo in (("n_save", 2), ("n_axial", 1), ("n_bending", 1), ("max_steps", 1)):
            if k in t:
                v = t[k]
                if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                    raise self.err(f"model.{k}", f"got {v!r}, expected an integer >= {lo}")
                kw[k] = v
        for k in ("rtol", "atol"):
            if k in t:
                v = t[k]
                if isinstance(v, bool) or not isinstance(v, int | float) or not 0 < v < 1:
                    raise self.err(f"model.{k}", f"got {v!r}, expected a tolerance in (0, 1)")
                kw[k] = float(v)
        for k, choices in (("supports", ("pinned", "clamped")), ("peak_window", ("full", "valid")),
                           ("dtype", ("float64", "float32")),
                           ("solver", ("tsit5", "dopri5", "dopri8", "heun", "bosh3"))):
            if k in t:
                if t[k] not in choices:
                    raise self.err(f"model.{k}", f"got {t[k]!r}, expected one of {list(choices)}")
                kw[k] = t[k]
        return dataclasses.replace(defaults, **kw)

    def properties(self, t: dict) -> tuple[dict[str, float], list[Input]]:
        t = dict(t)
        preset = t.pop("preset", "paper-1970")
        if preset != "paper-1970":
            raise self.err("properties.preset", f"got {preset!r}, expected 'paper-1970'")
        names = {k: k for k in PROPERTY_FIELDS}
        names["mu"] = "mu"
        names.update(PROPERTY_ALIASES)
        fixed: dict[str, float] = {}
        inputs: list[Input] = []
        seen = set()
        for key, value in t.items():
            if key not in names:
                raise self.err(
                    f"properties.{key}", f"unknown property; expected one of "
                    f"{', '.join(sorted(set(names.values())))}"
                )
            name = names[key]
            if name in seen:
                raise self.err(f"properties.{key}", f"{name} is given twice")
            seen.add(name)
            kind = "density" if name == "mu" else PROPERTY_FIELDS[name][0]
            where = f"properties.{key}"
            if isinstance(value, dict):
                inputs.append(Input(name, "properties", kind, self.dist(where, name, value, kind)))
            else:
                v = self.quantity(where, value, kind)
                lo, hi, lo_c, hi_c, text = _domain(name)
                if not ((v > lo or (lo_c and v == lo)) and (v < hi or (hi_c and v == hi))):
                    raise self.err(where, f"got {value!r}, expected {text}")
                fixed[name] = v
        if "mu" in seen and "lam_bar" in seen:
            raise self.err("properties.mu", "give either lam_bar or mu, not both (one is derived)")
        if "mu" in seen:
            fixed.pop("lam_bar", None)
        return fixed, inputs

    def forcing(self, t: dict, model: ModelSettings):
        allowed = {"pulse", "gz", "duration"}
        unknown = set(t) - allowed
        if unknown:
            raise self.err(f"forcing.{sorted(unknown)[0]}",
                           f"unknown key; expected {sorted(allowed)}")
        pulse = t.get("pulse", "constant")
        if not isinstance(pulse, str):
            raise self.err("forcing.pulse", f"expected a string, got {pulse!r}")
        if pulse.strip().endswith(".csv") and not Path(pulse.strip()).is_absolute():
            beside = Path(self.source).parent / pulse.strip()  # relative to the spec file
            if beside.is_file():
                pulse = str(beside)
        inputs: list[Input] = []
        gz_v = t.get("gz", 20.0)
        if isinstance(gz_v, dict):
            inputs.append(Input("gz", "forcing", "G", self.dist("forcing.gz", "gz", gz_v, "G")))
            gz = None
        else:
            gz = self.quantity("forcing.gz", gz_v, "G")
            if not gz > 0:
                raise self.err("forcing.gz", f"got {gz_v!r}, expected a positive G level")
        try:
            from ._forcing import parse_pulse

            nominal = parse_pulse(pulse, 1.0)
        except FileNotFoundError as e:
            raise self.err("forcing.pulse", str(e)) from None
        except (ValueError, IndexError, OSError) as e:
            raise self.err("forcing.pulse", str(e)) from None
        if "duration" in t:
            if _pulse_end(nominal) is None:
                raise self.err(
                    "forcing.duration", f"the pulse {pulse!r} is sustained and has no duration; "
                    "use half-sine:MS, trapezoid:... or a CSV pulse"
                )
            dv = t["duration"]
            if isinstance(dv, dict):
                inputs.append(Input("duration", "forcing", "time",
                                    self.dist("forcing.duration", "duration", dv, "time")))
            else:
                raise self.err(
                    "forcing.duration", "expected a distribution table (a fixed duration goes in "
                    "the pulse string, e.g. half-sine:100)"
                )
        return pulse, gz, inputs

    def outputs(self, v) -> tuple[str, ...]:
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, list) or not v or not all(isinstance(s, str) for s in v):
            raise self.err("outputs", f"expected a list of output names, got {v!r}")
        for s in v:
            if s not in OUTPUTS:
                raise self.err("outputs", f"unknown output {s!r}; expected one of "
                               f"{', '.join(OUTPUTS)}")
        return tuple(dict.fromkeys(v))

    def failure(self, t) -> tuple[Failure | None, list[Input]]:
        if t is None:
            return None, []
        if not isinstance(t, dict):
            raise self.err("failure", f"expected a table [failure], got {t!r}")
        unknown = set(t) - {"output", "strength"}
        if unknown:
            raise self.err(f"failure.{sorted(unknown)[0]}",
                           "unknown key; expected output, strength")
        out = t.get("output", "peak_stress_total")
        if out not in OUTPUTS or OUTPUTS[out][0] not in LOAD_KINDS:
            loads = [k for k, (kind, _) in OUTPUTS.items() if kind in LOAD_KINDS]
            raise self.err("failure.output", f"got {out!r}, expected one of {', '.join(loads)}")
        if "strength" not in t:
            raise self.err("failure.strength", "missing: the value (or distribution) the output "
                           "is compared with")
        kind = LOAD_KINDS[OUTPUTS[out][0]]
        s = t["strength"]
        if isinstance(s, dict):
            d = self.dist("failure.strength", "strength", s, kind)
            return Failure(out, None, kind), [Input("strength", "failure", kind, d)]
        v = self.quantity("failure.strength", s, kind)
        if not v > 0:
            raise self.err("failure.strength", f"got {s!r}, expected a positive value")
        return Failure(out, v, kind), []

    def correlation(self, t, names: list[str]) -> np.ndarray | None:
        if t is None:
            return None
        if not isinstance(t, dict) or set(t) != {"names", "matrix"}:
            raise self.err("correlation", "expected a table with names = [...] and matrix = "
                           "[[...], ...]")
        cn, m = t["names"], t["matrix"]
        if not isinstance(cn, list) or not all(isinstance(s, str) for s in cn) or len(cn) < 2:
            raise self.err("correlation.names", f"expected a list of 2 or more names, got {cn!r}")
        alias = {**{k: k for k in names}, **{a: c for a, c in PROPERTY_ALIASES.items() if c in names}}
        for s in cn:
            if s not in alias:
                raise self.err(
                    "correlation.names", f"{s!r} is not an uncertain input; expected some of "
                    f"{', '.join(names)}"
                )
        cn = [alias[s] for s in cn]
        if len(set(cn)) != len(cn):
            raise self.err("correlation.names", "a name is repeated")
        try:
            mat = np.asarray(m, dtype=float)
        except (TypeError, ValueError):
            raise self.err("correlation.matrix", "expected a square table of numbers") from None
        k = len(cn)
        if mat.shape != (k, k):
            raise self.err("correlation.matrix", f"expected shape ({k}, {k}) for {k} names, got "
                           f"{mat.shape}")
        if not np.all(np.isfinite(mat)) or np.any(np.abs(mat) > 1):
            raise self.err("correlation.matrix", "entries must be finite and in [-1, 1]")
        if not np.allclose(np.diag(mat), 1.0, rtol=0, atol=1e-12):
            raise self.err("correlation.matrix", "the diagonal must be 1")
        if not np.allclose(mat, mat.T, rtol=0, atol=1e-12):
            raise self.err("correlation.matrix", "the matrix must be symmetric")
        try:
            np.linalg.cholesky(mat)
        except np.linalg.LinAlgError:
            raise self.err("correlation.matrix", "the matrix is not positive definite") from None
        full = np.eye(len(names))
        idx = [names.index(s) for s in cn]
        full[np.ix_(idx, idx)] = mat
        return full

    def joint(self, spec: Spec) -> None:
        """Limits that tie two properties: pi Y0 / L <= 0.5 and r < L, at the EPS quantiles."""

        base = spec._base()

        def rng(name):
            if name in spec.names:
                lo, hi = spec.input(name).dist.ppf(np.asarray([EPS, 1 - EPS]))
                return float(lo), float(hi), True
            return base[name], base[name], False

        y_lo, y_hi, y_unc = rng("Y0")
        l_lo, l_hi, l_unc = rng("L")
        r_lo, r_hi, r_unc = rng("r")
        if math.pi * y_hi / l_lo > 0.5:
            who = "properties.Y0" if y_unc or not l_unc else "properties.L"
            raise self.err(
                who, f"Y0 up to {y_hi / 0.0254:.4g} in with L down to {l_lo / 0.0254:.4g} in gives "
                f"an initial slope pi Y0/L = {math.pi * y_hi / l_lo:.3g} rad > 0.5 (outside the "
                "moderate-rotation theory); truncate or narrow the distribution"
            )
        if r_hi >= l_lo:
            raise self.err("properties.r", "the radius of gyration must stay well below L")


_EXAMPLE_UNIT = {"pressure": "psi", "length": "in", "area": "in**2", "mass": "kg",
                 "density": "kg/m**3", "time": "ms", "force": "lbf"}


# ---------------------------------------------------------------------------------------------
# pulses


def _pulse_end(pulse):
    from ._dri import pulse_end

    end = pulse_end(pulse)
    return None if end is None else float(end)


def _nominal_shape(spec: Spec):
    from ._forcing import parse_pulse

    return parse_pulse(spec.pulse_spec, 1.0)


def _scaled_pulse(pulse, amplitude, scale):
    """The pulse with peak ``amplitude`` [m/s^2] and its times multiplied by ``scale``."""
    from ._forcing import Constant, HalfSine, Tabulated, Trapezoid

    if isinstance(pulse, Constant):
        return Constant(amplitude=amplitude)
    if isinstance(pulse, HalfSine):
        return HalfSine(amplitude=amplitude, duration=pulse.duration * scale)
    if isinstance(pulse, Trapezoid):
        return Trapezoid(amplitude=amplitude, rise=pulse.rise * scale,
                         plateau=pulse.plateau * scale, fall=pulse.fall * scale)
    if isinstance(pulse, Tabulated):
        return Tabulated(amplitude=amplitude, times=pulse.times * scale, shape=pulse.shape,
                         source=pulse.source)
    raise TypeError(f"unsupported pulse {type(pulse).__name__}")


# ---------------------------------------------------------------------------------------------
# the engine: jit(shard_map(vmap or lax.map(solve))) over every device


def _reduce(resp, window: str):
    """Scalar outputs of one solve (JAX)."""
    import jax.numpy as jnp

    t = resp.t
    valid = resp.valid
    if window == "valid":
        w = jnp.cumprod(valid.astype(jnp.int32)) > 0
        w = w.at[0].set(True)
    else:
        w = jnp.ones_like(valid)
    neg = -jnp.inf

    def pk(x):
        return jnp.max(jnp.where(w, x, neg))

    st = resp.midspan_stress_total
    k = jnp.argmax(jnp.where(w, st, neg))
    invalid = ~valid
    any_inv = jnp.any(invalid)
    return dict(
        peak_stress_total=st[k],
        peak_stress_bending=pk(resp.midspan_stress_bending),
        peak_stress_axial=pk(resp.midspan_stress_axial),
        bending_share=jnp.abs(resp.midspan_stress_bending[k])
        / (jnp.abs(resp.midspan_stress_axial[k]) + jnp.abs(resp.midspan_stress_bending[k])),
        t_peak_stress=t[k],
        peak_base_force=pk(resp.base_force),
        peak_head_force=pk(resp.head_force),
        min_head_force=-pk(-resp.head_force),
        peak_deflection=pk(resp.midspan_deflection),
        peak_slope=pk(resp.max_slope),
        peak_strain=pk(resp.max_strain),
        ok=resp.ok,
        result=resp.result,
        num_steps=resp.num_steps,
        slope_exceeded=jnp.any(resp.max_slope > SLOPE_LIMIT),
        strain_exceeded=jnp.any(resp.max_strain > STRAIN_LIMIT),
        t_invalid=jnp.where(any_inv, t[jnp.argmax(invalid)], jnp.nan),
        window_end=jnp.max(jnp.where(w, t, neg)),
    )


def _one_sample(settings: ModelSettings, prow, frow, pulse):
    from ._properties import Properties
    from ._solve import simulate

    props = Properties(**{f: prow[i] for i, f in enumerate(FIELDS)})
    pu = _scaled_pulse(pulse, frow[0], frow[1])
    resp = simulate(
        props, pu, duration=settings.t_end, n_save=settings.n_save,
        n_axial=settings.n_axial, n_bending=settings.n_bending, supports=settings.supports,
        rtol=settings.rtol, atol=settings.atol, solver=settings.solver,
        max_steps=settings.max_steps, throw=False,
    )
    return _reduce(resp, settings.peak_window)


@functools.lru_cache(maxsize=32)
def _sharded(settings: ModelSettings, devices: tuple):
    import jax
    from jax.sharding import Mesh, PartitionSpec

    mesh = Mesh(np.asarray(devices, dtype=object), ("samples",))

    serial = serial_is_faster(devices)

    def local(P, F, pulse):
        if serial:  # one sample at a time per device on a CPU (see batch_chunk)
            return jax.lax.map(lambda pf: _one_sample(settings, pf[0], pf[1], pulse), (P, F))
        return jax.vmap(lambda p, f: _one_sample(settings, p, f, pulse))(P, F)

    fn = jax.shard_map(
        local, mesh=mesh,
        in_specs=(PartitionSpec("samples"), PartitionSpec("samples"), PartitionSpec()),
        out_specs=PartitionSpec("samples"),
        check_vma=False,  # diffrax's while loops; each device runs its own loop to its end
    )
    return jax.jit(fn), mesh


class Engine:
    """Evaluates batches of samples on every device JAX sees (or the ``devices`` given).

    The batch is padded to a multiple of the device count (and to ``pad_to``, so every
    chunk has one shape and compiles once) by repeating its last sample; the padding is cut
    off again. Multi-host (after ``jax.distributed.initialize()``): every process passes the
    same full batch, each device gets its slice, and the outputs are gathered to every
    process.
    """

    def __init__(self, settings: ModelSettings, devices=None):
        import jax

        self.settings = settings
        self.devices = tuple(jax.devices() if devices is None else devices)
        self.ndev = len(self.devices)
        self.fn, self.mesh = _sharded(settings, self.devices)

    def padded_size(self, b: int, pad_to: int | None = None) -> int:
        b = max(b, pad_to or 0)
        return -(-b // self.ndev) * self.ndev

    def __call__(self, props: np.ndarray, forcing: np.ndarray, pulse, *,
                 pad_to: int | None = None) -> dict[str, np.ndarray]:
        import jax
        import jax.numpy as jnp
        from jax.sharding import NamedSharding, PartitionSpec

        b = props.shape[0]
        bp = self.padded_size(b, pad_to)
        dt = np.float32 if self.settings.dtype == "float32" else np.float64
        P = np.concatenate([props, np.repeat(props[-1:], bp - b, axis=0)]).astype(dt)
        F = np.concatenate([forcing, np.repeat(forcing[-1:], bp - b, axis=0)]).astype(dt)
        sh = NamedSharding(self.mesh, PartitionSpec("samples"))
        Pg = jax.make_array_from_callback(P.shape, sh, lambda idx: P[idx])
        Fg = jax.make_array_from_callback(F.shape, sh, lambda idx: F[idx])
        pulse = jax.tree_util.tree_map(lambda v: jnp.asarray(v, dt), pulse)
        out = self.fn(Pg, Fg, pulse)
        if jax.process_count() > 1:
            from jax.experimental import multihost_utils

            out = multihost_utils.process_allgather(out, tiled=True)
        return {k: np.asarray(v)[:b] for k, v in out.items()}


@functools.lru_cache(maxsize=8)
def _dri_fn():
    import equinox as eqx
    import jax

    from ._dri import dri

    @eqx.filter_jit
    def f(pulse, amps, scales, t_end):
        return jax.vmap(lambda a, s: dri(_scaled_pulse(pulse, a, s), duration=t_end)[0])(
            amps, scales)

    return f


def dri_values(spec: Spec, forcing: np.ndarray) -> np.ndarray:
    """DRI [G] of each sample's pulse (one solve when the forcing is fixed)."""
    from ._dri import dri

    shape = _nominal_shape(spec)
    if not any(i.group == "forcing" for i in spec.inputs):
        pulse = _scaled_pulse(shape, forcing[0, 0], forcing[0, 1])
        return np.full(forcing.shape[0], float(dri(pulse, duration=spec.model.t_end)[0]))
    return np.asarray(_dri_fn()(shape, forcing[:, 0], forcing[:, 1], spec.model.t_end))


def evaluate(spec: Spec, x: np.ndarray, *, engine: Engine | None = None,
             pad_to: int | None = None) -> dict[str, np.ndarray]:
    """Inputs (n, D) -> every sample's outputs and diagnostics (numpy, SI; G for the DRI)."""
    engine = engine or Engine(spec.model)
    props, forcing, strength = spec.columns(x)
    spec.check_samples(props)
    out = engine(props, forcing, _nominal_shape(spec), pad_to=pad_to)
    out["dri"] = dri_values(spec, forcing)
    if spec.failure is not None:
        load = out[spec.failure.output]
        out["load_ratio"] = load / strength
        out["exceeds"] = load > strength
    for i, f in enumerate(FIELDS):
        out[f"prop_{f}"] = props[:, i]
    out["amplitude"] = forcing[:, 0]
    out["time_scale"] = forcing[:, 1]
    return out


def sample_table(spec: Spec, x: np.ndarray, out: dict[str, np.ndarray], start: int = 0):
    """A pandas DataFrame: sample index, the uncertain inputs (by name, SI / G), every
    property used (``prop_*``), the outputs and the diagnostics."""
    import pandas as pd

    n = x.shape[0]
    cols: dict[str, Any] = {"sample": np.arange(start, start + n, dtype=np.int64)}
    for k, name in enumerate(spec.names):
        cols[name] = x[:, k]
    for k in sorted(out, key=_column_order):
        cols[k] = out[k]
    df = pd.DataFrame(cols)
    for k in ("ok", "slope_exceeded", "strain_exceeded", "exceeds"):
        if k in df:
            df[k] = df[k].astype(bool)
    df["valid"] = df["ok"] & ~df["slope_exceeded"] & ~df["strain_exceeded"]
    for k in ("result", "num_steps"):
        df[k] = df[k].astype(np.int64)
    return df


def _column_order(k: str):
    order = list(OUTPUTS) + ["load_ratio", "exceeds", "ok", "result", "num_steps",
                             "slope_exceeded", "strain_exceeded", "t_invalid", "window_end"]
    return (order.index(k) if k in order else len(order), k)


# ---------------------------------------------------------------------------------------------
# statistics


def _z(conf: float) -> float:
    from scipy.stats import norm

    return float(norm.ppf(0.5 + conf / 2))


def wilson_interval(k: int, n: int, conf: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n."""
    if n <= 0:
        return (0.0, 1.0)
    z = _z(conf)
    p = k / n
    den = 1 + z**2 / n
    centre = (p + z**2 / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def quantile_ci(x_sorted: np.ndarray, p: float, conf: float = 0.95) -> tuple[float, float, bool]:
    """Distribution-free CI of the p-quantile from order statistics (binomial, normal
    approximation); the flag says a bound hit the sample's extreme."""
    n = len(x_sorted)
    z = _z(conf)
    half = z * math.sqrt(n * p * (1 - p))
    lo = int(math.floor(n * p - half)) - 1
    hi = int(math.ceil(n * p + half))
    clipped = lo < 0 or hi > n - 1
    lo, hi = max(lo, 0), min(hi, n - 1)
    return float(x_sorted[lo]), float(x_sorted[hi]), clipped


def describe(x: np.ndarray, quantiles=DEFAULT_QUANTILES, conf: float = 0.95) -> dict[str, Any]:
    """Mean, std and quantiles with their Monte Carlo standard errors and CIs.

    SE of the mean s/sqrt(n); of the std from the sample kurtosis,
    se(s^2) = sqrt((m4 - s^4 (n-3)/(n-1)) / n), se(s) = se(s^2) / (2 s); quantiles by
    linear interpolation, CIs from order statistics, se = CI width / (2 z). These are the
    i.i.d. formulas: conservative for Sobol (QMC) samples.
    """
    x = np.asarray(x, dtype=float)
    n = int(x.size)
    if n < 2:
        return {"n": n, "note": "fewer than 2 samples: no statistics"}
    xs = np.sort(x)
    mean = float(x.mean())
    sd = float(x.std(ddof=1))
    m4 = float(np.mean((x - mean) ** 4))
    var_se = math.sqrt(max(m4 - sd**4 * (n - 3) / (n - 1), 0.0) / n)
    z = _z(conf)
    qs = {}
    for p in quantiles:
        lo, hi, clipped = quantile_ci(xs, p, conf)
        qs[f"q{round(p * 100):02d}"] = {
            "p": p, "value": float(np.quantile(x, p)), "se": (hi - lo) / (2 * z),
            "ci": [lo, hi], **({"ci_clipped_at_sample_extreme": True} if clipped else {}),
        }
    return {
        "n": n,
        "mean": mean,
        "mean_se": sd / math.sqrt(n),
        "mean_ci": [mean - z * sd / math.sqrt(n), mean + z * sd / math.sqrt(n)],
        "std": sd,
        "std_se": var_se / (2 * sd) if sd > 0 else 0.0,
        "min": float(xs[0]),
        "max": float(xs[-1]),
        "quantiles": qs,
        "confidence": conf,
    }


def _scale_stats(st: dict[str, Any], factor: float) -> dict[str, Any]:
    if "mean" not in st:
        return st
    out = dict(st)
    for k in ("mean", "mean_se", "std", "std_se", "min", "max"):
        out[k] = st[k] * factor
    out["mean_ci"] = [v * factor for v in st["mean_ci"]]
    out["quantiles"] = {
        q: {**v, "value": v["value"] * factor, "se": v["se"] * factor,
            "ci": [c * factor for c in v["ci"]]}
        for q, v in st["quantiles"].items()
    }
    return out


def _failure_reasons(df) -> dict[str, int]:
    import diffrax as dfx

    names = {int(item._value): name for name, item in dfx.RESULTS._name_to_item.items()}
    bad = df[~df["ok"]]
    out: dict[str, int] = {}
    for code in bad["result"]:
        reason = "non_finite" if int(code) == 0 else names.get(int(code), f"diffrax_{code}")
        out[reason] = out.get(reason, 0) + 1
    return out


def summarize(spec: Spec, df, *, conf: float = 0.95, meta: dict | None = None) -> dict[str, Any]:
    """The content of summary.json for a finished sample table."""
    from . import __version__

    n = len(df)
    ok = df["ok"].to_numpy(bool)
    valid = df["valid"].to_numpy(bool)
    slope = df["slope_exceeded"].to_numpy(bool) & ok
    strain = df["strain_exceeded"].to_numpy(bool) & ok
    n_ok = int(ok.sum())
    counts = {
        "total": n,
        "ok": n_ok,
        "failed": n - n_ok,
        "failed_by_reason": _failure_reasons(df),
        "invalid": int((ok & ~valid).sum()),
        "invalid_by_reason": {
            "slope_only": int((slope & ~strain).sum()),
            "strain_only": int((strain & ~slope).sum()),
            "slope_and_strain": int((slope & strain).sum()),
        },
        "valid": int(valid.sum()),
        "limits": {"slope_rad": SLOPE_LIMIT, "strain": STRAIN_LIMIT},
        "note": (
            f"statistics are over the {n_ok} successful samples (ok); failed samples are "
            f"excluded and counted here. {int((ok & ~valid).sum())} of the successful samples "
            "left the model's validity range (slope or strain limit) within the window; "
            "'valid_only' repeats the statistics over the samples valid throughout."
        ),
    }
    if spec.model.peak_window == "valid":
        counts["note"] += (" Peaks are taken over each sample's valid part of the window "
                           "(peak_window = 'valid').")
    t_inv = df.loc[ok & ~valid, "t_invalid"].to_numpy(float)
    if t_inv.size >= 2:
        counts["t_invalid_ms"] = {k: v for k, v in _scale_stats(describe(t_inv, conf=conf),
                                                                1e3).items()}
    outputs = {}
    for name in spec.outputs:
        kind, desc = OUTPUTS[name]
        label, factor = display_unit(kind, spec.units)
        x = df[name].to_numpy(float)
        finite = np.isfinite(x)
        entry: dict[str, Any] = {
            "description": desc, "unit_si": unit_si(kind), "unit": label,
            "si_to_unit": factor,
        }
        sel = ok & finite
        st = describe(x[sel], conf=conf)
        entry["stats_si"] = st
        entry["stats"] = _scale_stats(st, factor)
        if int((ok & ~finite).sum()):
            entry["non_finite_among_ok"] = int((ok & ~finite).sum())
        sv = valid & finite
        entry["valid_only"] = (_scale_stats(describe(x[sv], conf=conf), factor)
                               if sv.sum() >= 2 else {"n": int(sv.sum()),
                                                      "note": "fewer than 2 valid samples"})
        outputs[name] = entry
    exceed = None
    if spec.failure is not None:
        e = df["exceeds"].to_numpy(bool)
        k = int((e & ok).sum())
        lo, hi = wilson_interval(k, n_ok, conf)
        kv = int((e & valid).sum())
        nv = int(valid.sum())
        lov, hiv = wilson_interval(kv, nv, conf)
        s_kind = spec.failure.kind
        label, factor = display_unit(_KIND_OF[s_kind], spec.units)
        if spec.failure.strength is not None:
            strength = {"fixed": spec.failure.strength * factor, "unit": label}
        else:
            d = spec.input("strength").dist
            strength = {"distribution": d.describe(label, factor), "median": d.median() * factor,
                        "unit": label}
        exceed = {
            "criterion": f"{spec.failure.output} > strength",
            "strength": strength,
            "k": k,
            "n": n_ok,
            "probability": k / n_ok if n_ok else None,
            "ci": [lo, hi],
            "confidence": conf,
            "method": "Wilson score interval",
            "valid_only": {"k": kv, "n": nv, "probability": kv / nv if nv else None,
                           "ci": [lov, hiv]},
        }
    return {
        "spinejax_version": __version__,
        "spec": {"source": spec.source, "title": spec.title, "sha256": spec.digest()},
        **(meta or {}),
        "units": spec.units,
        "inputs": _input_summary(spec, df, ok),
        "fixed_properties_si": spec.fixed,
        "pulse": spec.pulse_spec,
        "gz": spec.gz,
        "model": dataclasses.asdict(spec.model),
        "counts": counts,
        "outputs": outputs,
        "exceedance": exceed,
        "rank_correlations": rank_correlations(spec, df[ok]),
    }


_KIND_OF = {"pressure": "stress", "force": "force", "length": "length"}


def _input_kind_display(kind: str) -> str:
    return {"pressure": "stress"}.get(kind, kind)


def _input_summary(spec: Spec, df, ok) -> dict[str, Any]:
    out = {}
    for inp in spec.inputs:
        label, factor = display_unit(_input_kind_display(inp.kind), spec.units)
        x = df[inp.name].to_numpy(float)
        out[inp.name] = {
            "distribution": inp.dist.describe(label, factor),
            "distribution_si": inp.dist.describe(inp.unit_si),
            "median": inp.dist.median() * factor,
            "unit": label,
            "sample_mean": float(x.mean()) * factor,
            "sample_std": float(x.std(ddof=1)) * factor if len(x) > 1 else None,
        }
    return out


def rank_correlations(spec: Spec, df) -> dict[str, dict[str, float | None]]:
    """Spearman rank correlation of every output with every uncertain input (a cheap global
    ranking, from the Monte Carlo samples themselves)."""
    from scipy.stats import spearmanr

    out = {}
    for name in spec.outputs:
        y = df[name].to_numpy(float)
        row = {}
        for inp in spec.names:
            if inp == "strength":  # compared with the output, not an input of the model
                continue
            x = df[inp].to_numpy(float)
            good = np.isfinite(y)
            if good.sum() < 3 or np.ptp(x[good]) == 0 or np.ptp(y[good]) == 0:
                row[inp] = None
            else:
                row[inp] = float(spearmanr(x[good], y[good]).statistic)
        out[name] = row
    return out


# ---------------------------------------------------------------------------------------------
# output folder, manifest, resume


class _Stopped(Exception):
    pass


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _write_json(path: Path, data: dict) -> None:
    text = json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n"
    _write_atomic(path, text.encode())


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _write_parquet(path: Path, df) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    df.to_parquet(tmp, index=False)
    os.replace(tmp, path)


def _prepare_out(out_dir: Path, resume: bool, expect: dict) -> dict:
    """Open (or create) the run folder; returns the manifest (existing on --resume)."""
    from ._report import OutputError

    man_path = out_dir / "manifest.json"
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"--out {str(out_dir)!r} exists and is not a folder")
    here = Path.cwd().resolve()
    if out_dir.resolve() in (here, *here.parents):
        raise OutputError(f"--out {str(out_dir)!r} is the current folder or above it; "
                          "name a new folder")
    if man_path.exists():
        try:
            man = json.loads(man_path.read_text())
        except (OSError, ValueError) as e:
            raise OutputError(f"--out {str(out_dir)!r}: unreadable manifest.json ({e})") from None
        if not resume:
            raise OutputError(
                f"--out {str(out_dir)!r} already holds a Monte Carlo run "
                f"({len(man.get('chunks', {}))} of {man.get('n_chunks', '?')} chunks done); "
                "pass --resume to continue it, or choose a new folder"
            )
        for key, value in expect.items():
            if man.get(key) != value:
                what = {"spec_sha256": "spec", "sampler": "sampler (--sobol)",
                        "n_chunks": "--n / --chunk"}.get(key, f"--{key}")
                raise OutputError(
                    f"--resume: {str(out_dir)!r} was started with a different {what} "
                    f"({man.get(key)!r}, now {value!r}); rerun with the same settings or "
                    "choose a new folder"
                )
        return man
    if out_dir.exists() and any(out_dir.iterdir()):
        raise OutputError(
            f"--out {str(out_dir)!r} already holds files and no manifest.json; choose a new "
            "folder or empty it"
        )
    try:
        (out_dir / "chunks").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"--out {str(out_dir)!r}: cannot create it ({e.strerror or e})") from None
    man = {**expect, "chunks": {}, "complete": False}
    return man


def run_mc(
    spec: Spec,
    n: int,
    out_dir: str | Path,
    *,
    seed: int = 0,
    sobol: bool = False,
    chunk: int = 256,
    resume: bool = False,
    progress: bool = True,
    figures: bool = True,
    stop_after: int | None = None,
    devices=None,
    echo=None,
) -> dict[str, Any] | None:
    """Monte Carlo of ``spec`` with ``n`` samples into ``out_dir`` (see the module docstring).

    ``stop_after``: stop (return None) after that many chunks have been computed in this
    call, as if the run had been killed (a test hook). Returns the summary when complete.
    """
    import jax
    import pandas as pd

    if not (isinstance(n, int | np.integer) and not isinstance(n, bool) and n >= 2):
        raise ValueError(f"--n: got {n!r}, expected at least 2 samples")
    if not (isinstance(chunk, int) and chunk >= 1):
        raise ValueError(f"--chunk: got {chunk!r}, expected a positive integer")
    if spec.dim == 0:
        raise ValueError(
            f"{spec.source}: no uncertain inputs (no distribution in [properties], [forcing] or "
            "[failure]): nothing to sample; use spinejax simulate for one run"
        )
    out_dir = Path(out_dir)
    lead = jax.process_index() == 0
    n_chunks = -(-n // chunk)
    expect = {"spec_sha256": spec.digest(), "n": int(n), "seed": int(seed),
              "sampler": "sobol" if sobol else "random", "chunk": int(chunk),
              "n_chunks": n_chunks}
    man = _prepare_out(out_dir, resume, expect) if lead else {"chunks": {}}
    man.setdefault("spec", spec.canonical())
    man.setdefault("spec_source", spec.source)
    man.setdefault("columns_units", _column_units(spec))
    done = _done_chunks(out_dir, man, n_chunks)
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        mask = np.zeros(n_chunks, np.int32)
        mask[sorted(done)] = 1
        mask = np.asarray(multihost_utils.broadcast_one_to_all(mask))
        done = {int(i) for i in np.flatnonzero(mask)}
    u = spec.sample_unit(int(n), seed=seed, sobol=sobol)
    x = spec.transform(u)
    engine = Engine(spec.model, devices)
    t0 = time.time()
    computed = 0
    bar = _progress(n, sum(_rows(i, chunk, n)[1] - _rows(i, chunk, n)[0] for i in done),
                    progress and lead)
    try:
        for i in range(n_chunks):
            if i in done:
                continue
            if stop_after is not None and computed >= stop_after:
                return None
            a, b = _rows(i, chunk, n)
            tc = time.time()
            out = evaluate(spec, x[a:b], engine=engine, pad_to=chunk)
            df = sample_table(spec, x[a:b], out, start=a)
            if lead:
                name = f"chunks/chunk-{i:05d}.parquet"
                _write_parquet(out_dir / name, df)
                man["chunks"][str(i)] = {"rows": [a, b], "file": name,
                                         "seconds": round(time.time() - tc, 3)}
                man["devices"] = _device_info(engine)
                _write_json(out_dir / "manifest.json", man)
            computed += 1
            bar.update(b - a)
    finally:
        bar.close()
    if not lead:
        return None
    df = pd.concat([pd.read_parquet(out_dir / man["chunks"][str(i)]["file"])
                    for i in range(n_chunks)], ignore_index=True)
    meta = {
        "n": int(n), "seed": int(seed), "sampler": expect["sampler"], "chunk": int(chunk),
        "devices": _device_info(engine),
        "compute_seconds": {
            "this_call": round(time.time() - t0, 3),
            "all_chunks": round(sum(c["seconds"] for c in man["chunks"].values()), 3),
        },
    }
    summary = summarize(spec, df, meta=meta)
    _write_parquet(out_dir / "samples.parquet", df)
    _write_json(out_dir / "summary.json", summary)
    if figures:
        plot_all(spec, df, summary, out_dir)
    man["complete"] = True
    _write_json(out_dir / "manifest.json", man)
    if echo is not None:
        echo.write(format_summary(summary) + "\n")
    return summary


def _rows(i: int, chunk: int, n: int) -> tuple[int, int]:
    return i * chunk, min((i + 1) * chunk, n)


def _done_chunks(out_dir: Path, man: dict, n_chunks: int) -> set[int]:
    done = set()
    for key, c in list(man.get("chunks", {}).items()):
        if (out_dir / c["file"]).is_file() and int(key) < n_chunks:
            done.add(int(key))
        else:
            man["chunks"].pop(key)
    return done


def _device_info(engine: Engine) -> dict[str, Any]:
    import jax

    return {"count": engine.ndev, "platform": engine.devices[0].platform,
            "kind": engine.devices[0].device_kind, "processes": jax.process_count()}


def _column_units(spec: Spec) -> dict[str, str]:
    u = {"sample": "", **{i.name: i.unit_si for i in spec.inputs}}
    for f in FIELDS:
        kind = PROPERTY_FIELDS[f][0]
        u[f"prop_{f}"] = unit_si(_input_kind_display(kind)) if kind != "dimensionless" else ""
    u.update({k: unit_si(kind) for k, (kind, _) in OUTPUTS.items()})
    u.update({"amplitude": "m/s^2", "time_scale": "", "t_invalid": "s", "window_end": "s",
              "load_ratio": "", "t_peak_stress": "s"})
    return u


class _NoBar:
    def update(self, k):
        pass

    def close(self):
        pass


def _progress(total: int, initial: int, enabled: bool):
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="sample", file=sys.stderr,
                dynamic_ncols=True, desc="spinejax mc")


def format_summary(summary: dict[str, Any]) -> str:
    """A short table of the results for the terminal."""
    c = summary["counts"]
    lines = [
        f"{summary['spec']['title']}: {c['total']} samples ({summary.get('sampler', '')}), "
        f"{c['ok']} ok, {c['failed']} failed, {c['invalid']} outside validity",
        f"{'output':<22}{'unit':>6}{'mean':>12}{'5 %':>12}{'50 %':>12}{'95 %':>12}",
    ]
    for name, e in summary["outputs"].items():
        st = e["stats"]
        if "mean" not in st:
            lines.append(f"{name:<22}{e['unit']:>6}  (no statistics: n = {st['n']})")
            continue
        q = st["quantiles"]
        lines.append(
            f"{name:<22}{e['unit']:>6}{st['mean']:>12.5g}{q['q05']['value']:>12.5g}"
            f"{q['q50']['value']:>12.5g}{q['q95']['value']:>12.5g}"
        )
    ex = summary.get("exceedance")
    if ex:
        p = ex["probability"]
        lines.append(
            f"P({ex['criterion']}) = {p:.4g} (95 % CI {ex['ci'][0]:.4g} to {ex['ci'][1]:.4g}, "
            f"{ex['k']} of {ex['n']})" if p is not None else "P(exceed): no successful samples"
        )
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# figures (matplotlib's Agg canvas, no pyplot)


def _figure(nrows: int, ncols: int, size: tuple[float, float]):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def _label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def plot_all(spec: Spec, df, summary: dict[str, Any], out_dir: str | Path) -> list[Path]:
    """histograms.png, ecdf.png and scatter.png of a finished run; returns the paths."""
    out_dir = Path(out_dir)
    return [
        plot_histograms(spec, df, summary, out_dir / "histograms.png"),
        plot_ecdf(spec, df, summary, out_dir / "ecdf.png"),
        plot_scatter(spec, df, summary, out_dir / "scatter.png"),
    ]


def plot_histograms(spec, df, summary, path) -> Path:
    names = list(spec.outputs)
    ncols = min(3, len(names))
    nrows = -(-len(names) // ncols)
    fig, axes = _figure(nrows, ncols, (4.2 * ncols, 3.2 * nrows))
    ok = df["ok"].to_numpy(bool)
    valid = df["valid"].to_numpy(bool)
    for ax, name in zip(axes.flat, names):
        e = summary["outputs"][name]
        f = e["si_to_unit"]
        x = df[name].to_numpy(float) * f
        good = ok & np.isfinite(x)
        data = [x[good & valid], x[good & ~valid]]
        if good.sum() and np.ptp(x[good]) > 0:
            ax.hist(data, bins=min(50, max(10, int(np.sqrt(good.sum())))), stacked=True,
                    color=["tab:blue", "tab:orange"],
                    label=["valid throughout", "left validity range"])
        else:
            ax.axvline(x[good][0] if good.any() else 0.0, color="tab:blue")
        st = e["stats"]
        if "quantiles" in st:
            for q, ls in (("q05", ":"), ("q50", "--"), ("q95", ":")):
                ax.axvline(st["quantiles"][q]["value"], color="k", ls=ls, lw=1)
        ax.set_xlabel(_label(name, e["unit"]))
        ax.set_ylabel("samples")
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7)
    c = summary["counts"]
    fig.suptitle(f"{spec.title}: {c['ok']} of {c['total']} samples ok, {c['invalid']} left the "
                 "validity range (dashed: median, dotted: 5 % / 95 %)", fontsize=9)
    fig.savefig(path, dpi=110)
    return Path(path)


def plot_ecdf(spec, df, summary, path) -> Path:
    name = spec.failure.output if spec.failure is not None else spec.outputs[0]
    e = summary["outputs"][name]
    f = e["si_to_unit"]
    ok = df["ok"].to_numpy(bool)
    x = np.sort(df.loc[ok, name].to_numpy(float) * f)
    x = x[np.isfinite(x)]
    fig, axes = _figure(1, 1, (6.0, 4.0))
    ax = axes[0, 0]
    if x.size:
        ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=f"ECDF of {name}")
    ex = summary.get("exceedance")
    if spec.failure is not None and ex is not None:
        if spec.failure.strength is not None:
            ax.axvline(spec.failure.strength * f, color="tab:red", label="strength")
        else:
            s = np.sort(df.loc[ok, "strength"].to_numpy(float) * f)
            ax.step(s, np.arange(1, s.size + 1) / max(s.size, 1), where="post", color="tab:red",
                    label="ECDF of the strength")
        if ex["probability"] is not None:
            ax.set_title(f"P({ex['criterion']}) = {ex['probability']:.3g} "
                         f"(95 % CI {ex['ci'][0]:.3g} to {ex['ci'][1]:.3g})", fontsize=9)
    ax.set_xlabel(_label(name, e["unit"]))
    ax.set_ylabel("cumulative probability")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    return Path(path)


def plot_scatter(spec, df, summary, path, n_inputs: int = 3, n_outputs: int = 4) -> Path:
    rc = summary["rank_correlations"]
    outs = [o for o in spec.outputs if any(v is not None for v in rc[o].values())][:n_outputs]
    ok = df["ok"].to_numpy(bool)
    valid = df["valid"].to_numpy(bool)
    ncols = max(1, min(n_inputs, spec.dim))
    fig, axes = _figure(max(len(outs), 1), ncols, (3.6 * ncols, 2.9 * max(len(outs), 1)))
    if not outs:
        axes[0, 0].text(0.5, 0.5, "no output varies", ha="center", va="center")
    for r, name in enumerate(outs):
        e = summary["outputs"][name]
        y = df[name].to_numpy(float) * e["si_to_unit"]
        ranked = sorted((k for k, v in rc[name].items() if v is not None),
                        key=lambda k: -abs(rc[name][k]))[:ncols]
        for c in range(ncols):
            ax = axes[r, c]
            if c >= len(ranked):
                ax.set_visible(False)
                continue
            inp = spec.input(ranked[c])
            label, fx = display_unit(_input_kind_display(inp.kind), spec.units)
            xv = df[inp.name].to_numpy(float) * fx
            ax.scatter(xv[ok & valid], y[ok & valid], s=4, alpha=0.5, color="tab:blue")
            ax.scatter(xv[ok & ~valid], y[ok & ~valid], s=4, alpha=0.5, color="tab:orange")
            ax.set_xlabel(_label(inp.name, label))
            ax.set_ylabel(_label(name, e["unit"]), fontsize=8)
            ax.set_title(f"Spearman {rc[name][inp.name]:+.2f}", fontsize=8)
    fig.suptitle("outputs against the inputs they follow most (orange: left the validity "
                 "range)", fontsize=9)
    fig.savefig(path, dpi=110)
    return Path(path)


__all__ = [
    "OUTPUTS", "Spec", "SpecError", "Dist", "Engine", "ModelSettings", "load_spec",
    "parse_spec", "run_mc", "evaluate", "sample_table", "summarize", "describe",
    "wilson_interval", "sample_unit",
]
