"""Sobol indices: Saltelli's sampling scheme (matrices A, B and the D matrices AB_i, A with
column i from B) and Jansen's estimators

    S_i  = 1 - mean((f(B) - f(AB_i))^2) / (2 V)
    ST_i = mean((f(A) - f(AB_i))^2) / (2 V),     V = var([f(A), f(B)]),

with bootstrap confidence intervals (resampling the N base rows); Saltelli's 2010
first-order estimator (SALib's) is reported beside them as a cross-check. The estimators
are pure numpy (any model); ``sobol_analysis`` applies them to a spec's outputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._errors import OptionError
from .._misc import to_document
from .._uq import EPS, Engine, Spec, censoring_caveat, sample_unit
from .common import analysed_outputs, evaluate_design, require_independent


def saltelli_unit(n: int, d: int, *, seed: int = 0) -> np.ndarray:
    """Saltelli's sample in the unit cube, shape (n (d + 2), d), in SALib's order (for each
    base row j: A_j, AB_1j, ..., AB_dj, B_j). A and B are the two halves of one scrambled
    Sobol sequence of dimension 2d (n a power of 2 keeps its balance)."""
    base = sample_unit(n, 2 * d, seed=seed, sobol=True)
    a, b = base[:, :d], base[:, d:]
    out = np.empty((n, d + 2, d))
    out[:, 0] = a
    for i in range(d):
        out[:, i + 1] = a
        out[:, i + 1, i] = b[:, i]
    out[:, d + 1] = b
    return np.clip(out.reshape(n * (d + 2), d), EPS, 1 - EPS)


def split_saltelli(y: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """f values in the layout of ``saltelli_unit`` -> f(A) (n,), f(B) (n,), f(AB) (n, d)."""
    y = np.asarray(y, dtype=float).reshape(-1, d + 2)
    return y[:, 0], y[:, d + 1], y[:, 1 : d + 1]


def _indices(ya, yb, yab):
    """Jansen S1, ST and Saltelli-2010 S1 for stacked resamples: ya, yb (..., n), yab
    (..., n, d). Returns three (..., d) arrays (NaN where the variance is zero)."""
    v = np.var(np.concatenate([ya, yb], axis=-1), axis=-1)[..., None]
    with np.errstate(invalid="ignore", divide="ignore"):
        s1 = 1.0 - np.mean((yb[..., None] - yab) ** 2, axis=-2) / (2 * v)
        st = np.mean((ya[..., None] - yab) ** 2, axis=-2) / (2 * v)
        s1s = np.mean(yb[..., None] * (yab - ya[..., None]), axis=-2) / v
    bad = ~(v > 0) | ~np.isfinite(v)
    bad = np.broadcast_to(bad, s1.shape)
    return (np.where(bad, np.nan, s1), np.where(bad, np.nan, st), np.where(bad, np.nan, s1s))


@dataclass(frozen=True)
class SobolEstimates:
    """Sobol indices of one output over d inputs, each (d,): ``S1``, ``ST`` (Jansen) and
    ``S1_saltelli`` (Saltelli 2010), with percentile-bootstrap intervals ``*_ci`` (d, 2)
    and bootstrap standard deviations ``*_se`` (d,) (NaN without bootstrap); ``n`` base
    rows, ``n_boot`` resamples at confidence ``conf``."""

    S1: np.ndarray
    ST: np.ndarray
    S1_saltelli: np.ndarray
    S1_ci: np.ndarray
    ST_ci: np.ndarray
    S1_saltelli_ci: np.ndarray
    S1_se: np.ndarray
    ST_se: np.ndarray
    S1_saltelli_se: np.ndarray
    n: int
    n_boot: int
    conf: float


def sobol_indices(
    ya: np.ndarray,
    yb: np.ndarray,
    yab: np.ndarray,
    *,
    n_boot: int = 1000,
    conf: float = 0.95,
    seed: int = 0,
) -> SobolEstimates:
    """Sobol indices from f(A) (n,), f(B) (n,), f(AB) (n, d) (see the module docstring);
    Saltelli's estimator is taken on output centred by the mean of every evaluation, as
    SALib does."""
    ya, yb, yab = (np.asarray(v, dtype=float) for v in (ya, yb, yab))
    n, d = yab.shape
    if ya.shape != (n,) or yb.shape != (n,):
        raise OptionError(f"shapes: f(A) {ya.shape}, f(B) {yb.shape}, f(AB) {yab.shape}")
    if n < 2:
        raise OptionError(f"need at least 2 base samples, got {n}")
    mu = np.mean(np.concatenate([ya, yb, yab.ravel()]))
    ya, yb, yab = ya - mu, yb - mu, yab - mu  # centring: Saltelli 2010's estimator needs it
    point = dict(zip(("S1", "ST", "S1_saltelli"), _indices(ya, yb, yab)))
    ci = {k: np.full((d, 2), np.nan) for k in point}
    se = {k: np.full(d, np.nan) for k in point}
    if n_boot > 0:
        rng = np.random.default_rng(seed)
        boots: dict[str, list] = {k: [] for k in point}
        step = max(1, int(2e7 // max(n * (d + 2), 1)))  # bounded memory
        for k0 in range(0, n_boot, step):
            r = rng.integers(0, n, size=(min(step, n_boot - k0), n))
            for k, v in zip(point, _indices(ya[r], yb[r], yab[r])):
                boots[k].append(v)
        alpha = (1 - conf) / 2
        for k, parts in boots.items():
            v = np.concatenate(parts)
            ci[k] = np.stack(
                [np.nanquantile(v, alpha, axis=0), np.nanquantile(v, 1 - alpha, axis=0)], axis=1
            )
            se[k] = np.nanstd(v, axis=0, ddof=1)
    return SobolEstimates(
        **point,
        **{f"{k}_ci": v for k, v in ci.items()},
        **{f"{k}_se": v for k, v in se.items()},
        n=n,
        n_boot=n_boot,
        conf=conf,
    )


def ishigami(x: np.ndarray, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    """The Ishigami function of x (n, 3) in [-pi, pi]^3 (known indices: ``ishigami_indices``)."""
    x = np.asarray(x, dtype=float)
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices(a: float = 7.0, b: float = 0.1) -> dict[str, np.ndarray]:
    """Analytic first-order ('S1') and total ('ST') indices (3,) of the Ishigami function."""
    pi = math.pi
    v1 = 0.5 * (1 + b * pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return {"S1": np.array([v1, v2, 0.0]) / v, "ST": np.array([v1 + v13, v2, v13]) / v}


# ---- the model's analysis ------------------------------------------------------------------


@dataclass(frozen=True)
class SobolIndex:
    """One input's indices for one output (``*_ci``: (2,) bootstrap interval)."""

    S1: float
    S1_ci: np.ndarray
    S1_se: float
    ST: float
    ST_ci: np.ndarray
    ST_se: float
    S1_saltelli: float

    def to_json(self) -> dict[str, Any]:
        return to_document(self)


#: Largest bootstrap half-width of an ST that counts as resolved: the indices are shares of
#: the variance in [0, 1], and a half-width above 0.1 cannot tell apart two inputs whose
#: shares differ by 0.2 - the sample is too small to rank them (``sobol_caveats``).
MAX_CI_HALF_WIDTH = 0.1
#: Base rows below which a Sobol analysis without bootstrap is flagged (no CI to judge it):
#: the Jansen estimators' error is about 1/sqrt(n), 0.06 at 256.
MIN_BASE_ROWS_NO_BOOTSTRAP = 256


def sobol_caveats(indices: dict[str, SobolIndex], n: int, n_boot: int) -> list[str]:
    """Warnings on one output's indices: S1 > ST beyond the bootstrap CI (S1 above the
    upper end of ST's interval: impossible for the true indices, so the sample is too
    small), and a sample too small to resolve the indices (an ST half-width above
    ``MAX_CI_HALF_WIDTH``; without bootstrap, fewer than ``MIN_BASE_ROWS_NO_BOOTSTRAP``
    base rows)."""
    out = []
    if n_boot > 0:
        over = [k for k, i in indices.items() if i.S1 > i.ST_ci[1]]
        half = max((float(np.nanmax(np.diff(i.ST_ci))) / 2 for i in indices.values()), default=0.0)
        if over:
            out.append(
                f"S1 > ST beyond the bootstrap CI for {', '.join(over)} (impossible for the "
                f"true indices: a sampling error at n = {n}); increase --n"
            )
        if not half <= MAX_CI_HALF_WIDTH:
            out.append(
                f"n = {n} base rows is too small: ST bootstrap CI half-width up to {half:.2f} "
                f"(> {MAX_CI_HALF_WIDTH}); increase --n"
            )
    elif n < MIN_BASE_ROWS_NO_BOOTSTRAP:
        over = [k for k, i in indices.items() if i.S1 > i.ST]
        out.append(
            f"n = {n} base rows without bootstrap (< {MIN_BASE_ROWS_NO_BOOTSTRAP}): the "
            "indices' errors (about 1/sqrt(n)) are not estimated"
            + (f"; S1 > ST for {', '.join(over)}" if over else "")
        )
    return out


@dataclass(frozen=True)
class SobolOutput:
    """One output's Sobol analysis: ``indices`` by input (None when undefined, ``note``
    says why), inputs ranked by ST, the output's variance [SI^2], and ``warnings``
    (``sobol_caveats``: S1 > ST, too few samples)."""

    indices: dict[str, SobolIndex] | None = None
    ranking_by_ST: list[str] | None = None
    variance_si: float | None = None
    note: str | None = None
    warnings: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        doc = to_document(self)
        if self.indices is None:  # undefined: why, and the output's variance where known
            keep = {"note"} | ({"variance_si"} if self.variance_si is not None else set())
            return {k: v for k, v in doc.items() if k in keep}
        return {k: v for k, v in doc.items() if k != "note"}


@dataclass(frozen=True)
class SobolResult:
    """Sobol indices of every output of a spec (``sobol_analysis``).

    ``outputs``: ``SobolOutput`` by output name (the spec's outputs and ``load_ratio``);
    ``samples``: the evaluated design (pandas DataFrame with ``base`` and ``block``
    columns); ``run``: devices, seconds, spec and model when it came from
    ``run_sensitivity``. ``to_json()`` is the content of sensitivity.json."""

    n_base: int
    evaluations: int
    evaluations_total: int
    inputs: list[str]
    base_rows_used: int
    base_rows_dropped_failed: int
    base_rows_with_invalid_samples: int
    seed: int
    confidence: float
    bootstrap: int
    outputs: dict[str, SobolOutput]
    caveats: tuple[str, ...] = ()
    samples: Any = field(default=None, repr=False, compare=False, metadata={"json": False})
    run: dict[str, Any] = field(default_factory=dict, metadata={"json_flatten": True})

    method = "sobol"

    def to_json(self) -> dict[str, Any]:
        return to_document(
            self,
            first={
                "method": self.method,
                "estimators": "Jansen (S1, ST); Saltelli 2010 first order beside it (S1_saltelli)",
                "sampling": "Saltelli, A and B from one scrambled Sobol sequence of dimension 2d",
            },
        )


def _fill_strength_rows(spec: Spec, df, x, need, strength_block):
    """Insert the AB_strength rows: A's model outputs, their own strength and load ratio."""
    assert spec.failure is not None
    pos = np.cumsum(need) - 1  # row of df holding each evaluated row
    rows = np.flatnonzero(~need)
    src = pos.copy()
    src[rows] = pos[rows - strength_block]  # the A row of the same base row
    full = df.iloc[src].reset_index(drop=True)
    k = spec.names.index("strength")
    load = full.loc[rows, spec.failure.output].to_numpy(float)
    full.loc[rows, "strength"] = x[rows, k]
    full.loc[rows, "load_ratio"] = load / x[rows, k]
    full.loc[rows, "exceeds"] = load > x[rows, k]
    full["sample"] = np.arange(len(x))
    return full


def _output_indices(names: list[str], y: np.ndarray, n_boot, conf, seed) -> SobolOutput:
    d = len(names)
    if len(y) < 2:
        return SobolOutput(note="fewer than 2 usable base rows")
    ya, yb, yab = y[:, 0], y[:, d + 1], y[:, 1 : d + 1]
    var = float(np.var(np.concatenate([ya, yb])))
    flat = np.ptp(y) <= 1e-12 * np.max(np.abs(y)) if np.all(np.isfinite(y)) else True
    if flat:  # e.g. the DRI of a fixed pulse: the same number in every sample
        return SobolOutput(
            note="the output does not vary (or is not finite): indices undefined",
            variance_si=var,
        )
    s = sobol_indices(ya, yb, yab, n_boot=n_boot, conf=conf, seed=seed)
    entry = {
        inp: SobolIndex(
            S1=s.S1[i],
            S1_ci=s.S1_ci[i],
            S1_se=s.S1_se[i],
            ST=s.ST[i],
            ST_ci=s.ST_ci[i],
            ST_se=s.ST_se[i],
            S1_saltelli=s.S1_saltelli[i],
        )
        for i, inp in enumerate(names)
    }
    ranking = sorted(names, key=lambda k: -np.nan_to_num(entry[k].ST))
    warnings = tuple(sobol_caveats(entry, len(y), n_boot))
    return SobolOutput(indices=entry, ranking_by_ST=ranking, variance_si=var, warnings=warnings)


def sobol_analysis(
    spec: Spec,
    n: int = 256,
    *,
    seed: int = 0,
    n_boot: int = 1000,
    conf: float = 0.95,
    chunk: int = 256,
    progress: bool = False,
    engine: Engine | None = None,
) -> SobolResult:
    """Sobol indices of every output of ``spec`` from n (d + 2) model runs (n base rows).

    Base rows with any failed solve are left out of every estimator (counted in the
    result). Rows that differ from A only in the failure strength are not solved (they have
    A's model outputs)."""
    require_independent(spec, "sobol")
    if not (isinstance(n, int) and n >= 2):
        raise OptionError(f"--n: got {n!r}, expected at least 2 base samples")
    d = spec.dim
    x = spec.transform(saltelli_unit(n, d, seed=seed), correlated=False)
    blocks = np.tile(np.arange(d + 2), n)
    strength_block = (spec.names.index("strength") + 1) if "strength" in spec.names else None
    need = blocks != strength_block
    df = evaluate_design(spec, x[need], chunk=chunk, progress=progress, engine=engine)
    if strength_block is not None:
        df = _fill_strength_rows(spec, df, x, need, strength_block)
    df.insert(1, "base", np.repeat(np.arange(n), d + 2))
    df.insert(
        2,
        "block",
        [("A" if k == 0 else "B" if k == d + 1 else f"AB_{spec.names[k - 1]}") for k in blocks],
    )
    ok = df["ok"].to_numpy(bool).reshape(n, d + 2).all(axis=1)
    valid = df["valid"].to_numpy(bool).reshape(n, d + 2).all(axis=1)
    outputs = {
        name: _output_indices(
            spec.names, df[name].to_numpy(float).reshape(n, d + 2)[ok], n_boot, conf, seed
        )
        for name in analysed_outputs(spec)
    }
    return SobolResult(
        n_base=n,
        evaluations=int(need.sum()),
        evaluations_total=n * (d + 2),
        inputs=spec.names,
        base_rows_used=int(ok.sum()),
        base_rows_dropped_failed=int((~ok).sum()),
        base_rows_with_invalid_samples=int((ok & ~valid).sum()),
        seed=seed,
        confidence=conf,
        bootstrap=n_boot,
        outputs=outputs,
        samples=df,
        caveats=tuple(c for c in [censoring_caveat(df, spec.outputs)] if c),
    )
