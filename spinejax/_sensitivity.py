"""Sensitivity analysis of a spec's outputs: local (AD), Sobol (Saltelli/Jansen), Morris.

* ``local_sensitivity``: normalized sensitivities d ln(output) / d ln(input) at the nominal
  point (every uncertain input at its median, the rest fixed), by forward-mode AD
  (``jax.jacfwd`` through the solve with ``diffrax.ForwardMode``), for the scalar outputs and
  as time histories of the channels, p dy(t)/dp / max_t |y|.
* ``sobol_indices``: first-order and total Sobol indices from Saltelli's sampling scheme
  (matrices A, B and the D matrices AB_i, A with column i from B), Jansen's estimators

      S_i  = 1 - mean((f(B) - f(AB_i))^2) / (2 V)
      ST_i = mean((f(A) - f(AB_i))^2) / (2 V),     V = var([f(A), f(B)]),

  with bootstrap confidence intervals (resampling the N base rows); Saltelli's 2010
  first-order estimator (SALib's) is reported beside them as a cross-check.
* ``morris_analysis``: Morris elementary-effects screening through SALib (the better tool
  for it), on the inputs' quantile scale.

Global methods need independent inputs: a spec with a ``[correlation]`` is refused for them.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ._uq import (
    FIELDS,
    OUTPUTS,
    Engine,
    Spec,
    _figure,
    _jsonable,
    _nominal_shape,
    _progress,
    _pulse_end,
    _reduce,
    _scaled_pulse,
    display_unit,
    evaluate,
    sample_table,
    unit_si,
)

METHODS = ("local", "sobol", "morris")
# Time-history channels of the local analysis.
LOCAL_CHANNELS = (
    "midspan_stress_total",
    "midspan_stress_bending",
    "midspan_stress_axial",
    "base_force",
    "head_force",
    "midspan_deflection",
)
MORRIS_RANGE = (0.005, 0.995)  # the quantile range Morris' [0, 1] grid is mapped onto


# ---------------------------------------------------------------------------------------------
# Sobol indices (pure numpy: any model)


def saltelli_unit(n: int, d: int, *, seed: int = 0) -> np.ndarray:
    """Saltelli's sample in the unit cube, shape (n (d + 2), d), in SALib's order (for each
    base row j: A_j, AB_1j, ..., AB_dj, B_j). A and B are the two halves of one scrambled
    Sobol sequence of dimension 2d (n a power of 2 keeps its balance)."""
    from ._uq import EPS, sample_unit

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


def sobol_indices(
    ya: np.ndarray,
    yb: np.ndarray,
    yab: np.ndarray,
    *,
    n_boot: int = 1000,
    conf: float = 0.95,
    seed: int = 0,
) -> dict[str, np.ndarray]:
    """Sobol indices from f(A) (n,), f(B) (n,), f(AB) (n, d).

    Returns S1 and ST (Jansen), S1_saltelli (Saltelli 2010, on output centred by the mean of
    every evaluation, as SALib does), each with ``*_ci`` (percentile bootstrap, (d, 2)) and
    ``*_se`` (bootstrap standard deviation)."""
    ya, yb, yab = (np.asarray(v, dtype=float) for v in (ya, yb, yab))
    n, d = yab.shape
    if ya.shape != (n,) or yb.shape != (n,):
        raise ValueError(f"shapes: f(A) {ya.shape}, f(B) {yb.shape}, f(AB) {yab.shape}")
    if n < 2:
        raise ValueError(f"need at least 2 base samples, got {n}")
    mu = np.mean(np.concatenate([ya, yb, yab.ravel()]))
    ya, yb, yab = ya - mu, yb - mu, yab - mu  # centring: Saltelli 2010's estimator needs it
    s1, st, s1s = _indices(ya, yb, yab)
    out = {"S1": s1, "ST": st, "S1_saltelli": s1s, "n": n, "n_boot": n_boot, "conf": conf}
    if n_boot > 0:
        rng = np.random.default_rng(seed)
        boots = {"S1": [], "ST": [], "S1_saltelli": []}
        step = max(1, int(2e7 // max(n * (d + 2), 1)))  # bounded memory
        for k0 in range(0, n_boot, step):
            r = rng.integers(0, n, size=(min(step, n_boot - k0), n))
            b1, bt, bs = _indices(ya[r], yb[r], yab[r])
            boots["S1"].append(b1)
            boots["ST"].append(bt)
            boots["S1_saltelli"].append(bs)
        alpha = (1 - conf) / 2
        for k, v in boots.items():
            v = np.concatenate(v)
            out[f"{k}_ci"] = np.stack(
                [np.nanquantile(v, alpha, axis=0), np.nanquantile(v, 1 - alpha, axis=0)], axis=1
            )
            out[f"{k}_se"] = np.nanstd(v, axis=0, ddof=1)
    return out


def ishigami(x: np.ndarray, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    """The Ishigami function of x in [-pi, pi]^3 (known Sobol indices: ``ishigami_indices``)."""
    x = np.asarray(x, dtype=float)
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices(a: float = 7.0, b: float = 0.1) -> dict[str, np.ndarray]:
    """Analytic first-order and total indices of the Ishigami function."""
    pi = math.pi
    v1 = 0.5 * (1 + b * pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return {"S1": np.array([v1, v2, 0.0]) / v, "ST": np.array([v1 + v13, v2, v13]) / v}


# ---------------------------------------------------------------------------------------------
# the model's analyses


def _require_independent(spec: Spec, method: str) -> None:
    if spec.correlation is not None:
        names = [spec.names[i] for i in range(spec.dim)
                 if np.any(spec.correlation[i, np.arange(spec.dim) != i] != 0)]
        raise ValueError(
            f"{spec.source}: --method {method} needs independent inputs, but the spec "
            f"correlates {', '.join(names)} ([correlation]); remove it for the global "
            "analysis, or use --method local"
        )
    if spec.dim == 0:
        raise ValueError(f"{spec.source}: no uncertain inputs: nothing to analyse")


def _outputs_of(spec: Spec) -> list[str]:
    return list(spec.outputs) + (["load_ratio"] if spec.failure is not None else [])


def _unit_of(spec: Spec, name: str) -> tuple[str, float, str]:
    if name == "load_ratio":
        return "", 1.0, ""
    kind = OUTPUTS[name][0]
    label, f = display_unit(kind, spec.units)
    return label, f, unit_si(kind)


def _evaluate_many(spec: Spec, x: np.ndarray, *, chunk: int, progress: bool, engine=None,
                   desc: str = "") -> Any:
    """Every row of x through the engine, in chunks (one compile), as a sample table."""
    import pandas as pd

    engine = engine or Engine(spec.model)
    bar = _progress(len(x), 0, progress)
    parts = []
    try:
        for a in range(0, len(x), chunk):
            b = min(a + chunk, len(x))
            out = evaluate(spec, x[a:b], engine=engine, pad_to=chunk)
            parts.append(sample_table(spec, x[a:b], out, start=a))
            bar.update(b - a)
    finally:
        bar.close()
    return pd.concat(parts, ignore_index=True)


def sobol_analysis(spec: Spec, n: int = 256, *, seed: int = 0, n_boot: int = 1000,
                   conf: float = 0.95, chunk: int = 256, progress: bool = False,
                   engine=None) -> tuple[dict[str, Any], Any]:
    """Sobol indices of every output of ``spec`` from n (d + 2) model runs.

    Base rows with any failed solve are left out of every estimator (counted in the
    result). Returns (result dict, sample table with columns ``base`` and ``block``)."""
    _require_independent(spec, "sobol")
    if not (isinstance(n, int) and n >= 2):
        raise ValueError(f"--n: got {n!r}, expected at least 2 base samples")
    d = spec.dim
    u = saltelli_unit(n, d, seed=seed)
    x = spec.transform(u, correlated=False)
    # Rows that differ from A only in the failure strength have A's model outputs: skip them.
    blocks = np.tile(np.arange(d + 2), n)
    strength_block = (spec.names.index("strength") + 1) if "strength" in spec.names else None
    need = blocks != strength_block
    df = _evaluate_many(spec, x[need], chunk=chunk, progress=progress, engine=engine)
    df = _fill_strength_rows(spec, df, x, need, blocks, strength_block)
    df.insert(1, "base", np.repeat(np.arange(n), d + 2))
    df.insert(2, "block", [("A" if k == 0 else "B" if k == d + 1 else f"AB_{spec.names[k - 1]}")
                           for k in blocks])
    ok = df["ok"].to_numpy(bool).reshape(n, d + 2).all(axis=1)
    valid = df["valid"].to_numpy(bool).reshape(n, d + 2).all(axis=1)
    result: dict[str, Any] = {
        "method": "sobol",
        "estimators": "Jansen (S1, ST); Saltelli 2010 first order beside it (S1_saltelli)",
        "sampling": "Saltelli, A and B from one scrambled Sobol sequence of dimension 2d",
        "n_base": n,
        "evaluations": int(need.sum()),
        "evaluations_total": n * (d + 2),
        "inputs": spec.names,
        "base_rows_used": int(ok.sum()),
        "base_rows_dropped_failed": int((~ok).sum()),
        "base_rows_with_invalid_samples": int((ok & ~valid).sum()),
        "seed": seed,
        "confidence": conf,
        "bootstrap": n_boot,
        "outputs": {},
    }
    for name in _outputs_of(spec):
        y = df[name].to_numpy(float).reshape(n, d + 2)[ok]
        if len(y) < 2:
            result["outputs"][name] = {"note": "fewer than 2 usable base rows"}
            continue
        ya, yb, yab = y[:, 0], y[:, d + 1], y[:, 1 : d + 1]
        var = float(np.var(np.concatenate([ya, yb])))
        flat = np.ptp(y) <= 1e-12 * np.max(np.abs(y)) if np.all(np.isfinite(y)) else True
        if flat:  # e.g. the DRI of a fixed pulse: the same number in every sample
            result["outputs"][name] = {
                "note": "the output does not vary (or is not finite): indices undefined",
                "variance_si": var,
            }
            continue
        s = sobol_indices(ya, yb, yab, n_boot=n_boot, conf=conf, seed=seed)
        entry = {}
        for i, inp in enumerate(spec.names):
            entry[inp] = {
                "S1": s["S1"][i], "S1_ci": s.get("S1_ci", np.full((d, 2), np.nan))[i],
                "S1_se": s.get("S1_se", np.full(d, np.nan))[i],
                "ST": s["ST"][i], "ST_ci": s.get("ST_ci", np.full((d, 2), np.nan))[i],
                "ST_se": s.get("ST_se", np.full(d, np.nan))[i],
                "S1_saltelli": s["S1_saltelli"][i],
            }
        result["outputs"][name] = {
            "indices": entry,
            "ranking_by_ST": sorted(spec.names, key=lambda k: -np.nan_to_num(entry[k]["ST"])),
            "variance_si": var,
        }
    return result, df


def _fill_strength_rows(spec, df, x, need, blocks, strength_block):
    """Insert the AB_strength rows: A's model outputs, their own strength and load ratio."""
    if strength_block is None:
        return df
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


def morris_analysis(spec: Spec, r: int = 20, *, seed: int = 0, levels: int = 4,
                    n_boot: int = 1000, conf: float = 0.95, chunk: int = 256,
                    progress: bool = False, engine=None) -> tuple[dict[str, Any], Any]:
    """Morris screening (SALib) with r trajectories on the quantile scale: the unit grid is
    mapped onto the quantiles ``MORRIS_RANGE`` of each input, so an elementary effect is the
    change of the output per unit of that range. Trajectories with a failed solve are left
    out (counted)."""
    from SALib.analyze import morris as morris_analyze
    from SALib.sample import morris as morris_sample

    _require_independent(spec, "morris")
    if not (isinstance(r, int) and r >= 2):
        raise ValueError(f"--n: got {r!r}, expected at least 2 Morris trajectories")
    d = spec.dim
    problem = {"num_vars": d, "names": spec.names, "bounds": [[0.0, 1.0]] * d}
    grid = morris_sample.sample(problem, N=r, num_levels=levels, seed=seed)
    lo, hi = MORRIS_RANGE
    x = spec.transform(lo + (hi - lo) * grid, correlated=False)
    df = _evaluate_many(spec, x, chunk=chunk, progress=progress, engine=engine)
    df.insert(1, "trajectory", np.repeat(np.arange(r), d + 1))
    ok = df["ok"].to_numpy(bool).reshape(r, d + 1).all(axis=1)
    keep = np.repeat(ok, d + 1)
    result: dict[str, Any] = {
        "method": "morris",
        "trajectories": r,
        "trajectories_used": int(ok.sum()),
        "trajectories_dropped_failed": int((~ok).sum()),
        "levels": levels,
        "quantile_range": list(MORRIS_RANGE),
        "evaluations": len(x),
        "inputs": spec.names,
        "seed": seed,
        "confidence": conf,
        "outputs": {},
        "note": "mu_star: mean |elementary effect| per unit of each input's quantile range "
                f"{MORRIS_RANGE[0]:g} to {MORRIS_RANGE[1]:g}, in the output's SI unit",
    }
    for name in _outputs_of(spec):
        y = df[name].to_numpy(float)[keep]
        if ok.sum() < 2 or not np.all(np.isfinite(y)) or np.ptp(y) <= 1e-12 * np.max(np.abs(y)):
            result["outputs"][name] = {"note": "too few trajectories, or the output is constant"}
            continue
        s = morris_analyze.analyze(problem, grid[keep], y, num_resamples=n_boot,
                                   conf_level=conf, num_levels=levels, seed=seed)
        entry = {
            inp: {"mu_star": float(s["mu_star"][i]), "mu_star_conf": float(s["mu_star_conf"][i]),
                  "mu": float(s["mu"][i]), "sigma": float(s["sigma"][i])}
            for i, inp in enumerate(spec.names)
        }
        top = max(v["mu_star"] for v in entry.values()) or 1.0
        for v in entry.values():
            v["mu_star_relative"] = v["mu_star"] / top
        result["outputs"][name] = {
            "indices": entry,
            "ranking_by_mu_star": sorted(spec.names, key=lambda k: -entry[k]["mu_star"]),
        }
    return result, df


# ---------------------------------------------------------------------------------------------
# local sensitivities (forward-mode AD)


def _local_inputs(spec: Spec) -> tuple[list[str], dict[str, float]]:
    """The inputs of the local analysis and their nominal values (SI; G for gz): every
    property with a non-zero nominal value, the G level and the pulse duration."""
    props, forcing, strength = spec.columns(spec.transform(np.full((1, spec.dim), 0.5))
                                            if spec.dim else np.zeros((1, 0)))
    nominal = dict(zip(FIELDS, props[0]))
    if spec.uses_mu:
        base = spec._base()
        mu = base["mu"] if "mu" in base else spec.input("mu").dist.median()
        nominal.pop("lam_bar")
        nominal["mu"] = mu
    nominal["gz"] = forcing[0, 0] / 9.80665
    end = _pulse_end(_nominal_shape(spec))
    if end is not None:
        nominal["duration"] = end * forcing[0, 1]
    order = [f for f in FIELDS if f in nominal] + [k for k in ("mu", "gz", "duration")
                                                   if k in nominal]
    names = [k for k in order if nominal[k] != 0]
    return names, {k: float(nominal[k]) for k in names}


def local_sensitivity(spec: Spec, *, channels=LOCAL_CHANNELS) -> dict[str, Any]:
    """Normalized sensitivities at the nominal point (see the module docstring).

    Returns a dict with ``inputs``, ``nominal`` (SI), ``outputs`` (the nominal values, SI),
    ``elasticity[output][input]`` and the time histories ``t`` (s), ``series[channel]``
    (T,) and ``series_sensitivity[channel]`` (T, inputs) = p dy/dp / max |y|."""
    import diffrax as dfx
    import jax
    import jax.numpy as jnp

    from ._dri import dri
    from ._properties import Properties
    from ._solve import SolveError, simulate
    from ._units import G0

    names, nominal = _local_inputs(spec)
    settings = spec.model
    shape = _nominal_shape(spec)
    end0 = _pulse_end(shape)
    theta0 = jnp.log(jnp.asarray([nominal[k] for k in names]))
    d_derived = spec.d_derived
    r_nom = nominal["r"]
    fixed = {f: nominal[f] for f in FIELDS if f in nominal}
    zero = {f: 0.0 for f in FIELDS if f not in nominal and f != "lam_bar"}

    def build(theta):
        v = {k: jnp.exp(theta[i]) for i, k in enumerate(names)}
        vals = {**{k: jnp.asarray(x) for k, x in fixed.items()},
                **{k: jnp.asarray(x) for k, x in zero.items()}}
        vals.update({k: v[k] for k in FIELDS if k in v})
        if d_derived and "d" in v:
            vals["d"] = v["d"] * vals["r"] / r_nom  # d follows r, as in the Monte Carlo
        if "mu" in v:
            vals["lam_bar"] = vals["M"] / (v["mu"] * vals["A"] * vals["L"])
        amp = v["gz"] * G0
        scale = v["duration"] / end0 if "duration" in v else jnp.asarray(1.0)
        return Properties(**{f: vals[f] for f in FIELDS}), _scaled_pulse(shape, amp, scale)

    def f(theta):
        props, pulse = build(theta)
        resp = simulate(props, pulse, duration=settings.t_end, n_save=settings.n_save,
                        n_axial=settings.n_axial, n_bending=settings.n_bending,
                        supports=settings.supports, rtol=settings.rtol, atol=settings.atol,
                        solver=settings.solver, max_steps=settings.max_steps,
                        adjoint=dfx.ForwardMode(), throw=False)
        red = _reduce(resp, settings.peak_window)
        scal = jnp.stack([red[k] for k in spec.outputs if k != "dri"])
        ser = jnp.stack([getattr(resp, c) for c in channels])
        return scal, ser, resp.ok, resp.t

    fj = jax.jit(lambda th: (f(th), jax.jacfwd(lambda t: f(t)[:2])(th)))
    (scal, ser, ok, t), (jscal, jser) = fj(theta0)
    if not bool(ok):
        raise SolveError("the nominal solve of the local analysis failed; check the spec")
    scal, ser, jscal, jser = (np.asarray(v) for v in (scal, ser, jscal, jser))
    model_outs = [k for k in spec.outputs if k != "dri"]
    elastic: dict[str, dict[str, float | None]] = {}
    values: dict[str, float] = {}
    for i, k in enumerate(model_outs):
        values[k] = float(scal[i])
        elastic[k] = {n: (float(jscal[i, j] / scal[i]) if scal[i] != 0 else None)
                      for j, n in enumerate(names)}
    if "dri" in spec.outputs:  # linear single-DOF model: central differences in ln(input)
        _, p0 = build(theta0)
        values["dri"] = float(dri(p0, duration=settings.t_end)[0])
        elastic["dri"] = {n: 0.0 for n in names}
        h = 1e-4
        for j, n in enumerate(names):
            if n in ("gz", "duration"):
                e = np.zeros(len(names))
                e[j] = h
                up = float(dri(build(theta0 + e)[1], duration=settings.t_end)[0])
                dn = float(dri(build(theta0 - e)[1], duration=settings.t_end)[0])
                elastic["dri"][n] = (math.log(up) - math.log(dn)) / (2 * h)
    if spec.failure is not None:
        k = spec.failure.output
        values["load_ratio"] = values[k] / _median_strength(spec)
        elastic["load_ratio"] = {**elastic[k], "strength": -1.0}
    peak = np.max(np.abs(ser), axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        sens = np.where(peak[..., None] > 0, jser / peak[..., None], 0.0)
    return {
        "method": "local",
        "inputs": names,
        "nominal_si": nominal,
        "uncertain": spec.names,
        "outputs_si": values,
        "elasticity": elastic,
        "ranking": {k: sorted((n for n in v if v[n] is not None), key=lambda n: -abs(v[n]))
                    for k, v in elastic.items()},
        "t": np.asarray(t),
        "channels": list(channels),
        "series": {c: ser[i] for i, c in enumerate(channels)},
        "series_sensitivity": {c: sens[i] for i, c in enumerate(channels)},
        "note": (
            "elasticity = d ln(output) / d ln(input) at the nominal point (uncertain inputs at "
            "their medians), by forward-mode AD through the solve (peaks: the derivative of "
            "the sampled maximum). Time histories: p dy(t)/dp / max_t |y(t)|. DRI: central "
            "differences (it depends on the pulse only)."
            + (" d follows r (d = sqrt(3) r) as in the Monte Carlo; the d column varies d at "
               "fixed r." if d_derived else "")
        ),
    }


def _median_strength(spec: Spec) -> float:
    if spec.failure.strength is not None:
        return spec.failure.strength
    return spec.input("strength").dist.median()


# ---------------------------------------------------------------------------------------------
# the command


SENSITIVITY_FILES = {"sensitivity.json", "sensitivity.png", "local_timeseries.csv",
                     "local_timeseries.png", "sobol_samples.parquet", "morris_samples.parquet"}


@contextlib.contextmanager
def staged_output(out_dir: str | Path, known: set[str]) -> Iterator[Path]:
    """A staging folder renamed to ``out_dir`` on success (an existing ``out_dir`` is
    replaced only when it holds nothing but the files in ``known``)."""
    from ._report import OutputError

    target = Path(out_dir).absolute()
    here = Path.cwd().resolve()
    if target.resolve() in (here, *here.parents):
        raise OutputError(f"--out {str(out_dir)!r} is the current folder or above it; "
                          "name a new folder")
    if target.exists():
        if not target.is_dir():
            raise OutputError(f"--out {str(out_dir)!r} exists and is not a folder")
        foreign = sorted(p.name for p in target.iterdir() if p.name not in known)
        if foreign:
            raise OutputError(
                f"--out {str(out_dir)!r} already holds files spinejax sensitivity did not "
                f"write ({', '.join(foreign[:3])}); choose a new folder or empty it"
            )
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    except OSError as e:
        raise OutputError(f"--out {str(out_dir)!r}: cannot create it ({e.strerror or e})") from None
    try:
        yield tmp
        os.chmod(tmp, 0o755)
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
            os.rename(target, old / "previous")
            os.rename(tmp, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def run_sensitivity(spec: Spec, out_dir: str | Path, *, method: str = "local",
                    n: int | None = None, seed: int = 0, n_boot: int = 1000,
                    chunk: int = 256, progress: bool = True, echo=None,
                    figures: bool = True) -> dict[str, Any]:
    """``spinejax sensitivity``: run one method and write its folder; returns the result."""
    from ._uq import Engine

    if method not in METHODS:
        raise ValueError(f"--method: got {method!r}, expected one of {', '.join(METHODS)}")
    if not (isinstance(chunk, int) and chunk >= 1):
        raise ValueError(f"--chunk: got {chunk!r}, expected a positive integer")
    if method != "local":
        _require_independent(spec, method)
    t0 = time.time()
    with staged_output(out_dir, SENSITIVITY_FILES) as tmp:
        if method == "local":
            res = local_sensitivity(spec)
            _write_local(spec, res, tmp, figures)
        else:
            engine = Engine(spec.model)
            if method == "sobol":
                res, df = sobol_analysis(spec, 256 if n is None else n, seed=seed, n_boot=n_boot,
                                         chunk=chunk, progress=progress, engine=engine)
                df.to_parquet(tmp / "sobol_samples.parquet", index=False)
            else:
                res, df = morris_analysis(spec, 20 if n is None else n, seed=seed,
                                          n_boot=n_boot, chunk=chunk, progress=progress,
                                          engine=engine)
                df.to_parquet(tmp / "morris_samples.parquet", index=False)
            res["devices"] = {"count": engine.ndev, "platform": engine.devices[0].platform}
            if figures:
                plot_global(spec, res, tmp / "sensitivity.png")
        res["seconds"] = round(time.time() - t0, 3)
        res["spec"] = {"source": spec.source, "title": spec.title, "sha256": spec.digest()}
        res["model"] = dataclasses.asdict(spec.model)
        _write_json(tmp / "sensitivity.json", _public(res))
    if echo is not None:
        echo.write(format_sensitivity(res) + "\n")
    return res


def _public(res: dict[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in res.items() if k not in ("t", "series", "series_sensitivity")}
    if "series" in res:
        out["timeseries_file"] = "local_timeseries.csv"
    return out


def _write_json(path: Path, data: dict) -> None:
    with open(path, "w") as fh:
        json.dump(_jsonable(data), fh, indent=2, allow_nan=False)
        fh.write("\n")


def _write_local(spec: Spec, res: dict[str, Any], folder: Path, figures: bool) -> None:
    import csv

    from ._report import channel_unit

    t_ms = res["t"] * 1e3
    header = ["t_ms"]
    cols = [t_ms]
    for c in res["channels"]:
        label, scale = channel_unit(c, spec.units)
        header.append(f"{c}_{label.replace(' ', '_')}" if label else c)
        cols.append(res["series"][c] * scale)
        for j, n in enumerate(res["inputs"]):
            header.append(f"S_{c}__{n}")
            cols.append(res["series_sensitivity"][c][:, j])
    with open(folder / "local_timeseries.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in zip(*(np.asarray(c).tolist() for c in cols)):
            w.writerow([repr(float(v)) for v in row])
    if figures:
        plot_local(spec, res, folder / "sensitivity.png")
        plot_local_series(spec, res, folder / "local_timeseries.png")


# ---------------------------------------------------------------------------------------------
# figures and the terminal table


def plot_local(spec: Spec, res: dict[str, Any], path) -> Path:
    outs = list(res["elasticity"])
    ncols = min(3, len(outs))
    nrows = -(-len(outs) // ncols)
    fig, axes = _figure(nrows, ncols, (4.3 * ncols, 3.0 * nrows))
    for ax, o in zip(axes.flat, outs):
        e = res["elasticity"][o]
        names = [n for n in res["ranking"][o]][::-1]
        vals = [e[n] for n in names]
        colors = ["tab:red" if n in res["uncertain"] else "tab:gray" for n in names]
        ax.barh(names, vals, color=colors)
        ax.axvline(0, color="k", lw=0.6)
        ax.set_title(o, fontsize=9)
        ax.set_xlabel("d ln(output) / d ln(input)", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(outs):]:
        ax.set_visible(False)
    fig.suptitle(f"{spec.title}: local sensitivities at the nominal point (red: uncertain "
                 "in the spec)", fontsize=9)
    fig.savefig(path, dpi=110)
    return Path(path)


def plot_local_series(spec: Spec, res: dict[str, Any], path, top: int = 5) -> Path:
    chans = res["channels"]
    fig, axes = _figure(len(chans), 1, (7.5, 2.2 * len(chans)))
    t_ms = res["t"] * 1e3
    for ax, c in zip(axes[:, 0], chans):
        s = res["series_sensitivity"][c]
        order = np.argsort(-np.max(np.abs(s), axis=0))[:top]
        for j in order:
            ax.plot(t_ms, s[:, j], label=res["inputs"][j], lw=1)
        ax.set_ylabel(c.replace("midspan_", ""), fontsize=7)
        ax.axhline(0, color="k", lw=0.5)
        ax.legend(fontsize=6, ncol=top, loc="upper left")
    axes[-1, 0].set_xlabel("t [ms]")
    fig.suptitle("p dy(t)/dp / max|y|: the sensitivity time histories", fontsize=9)
    fig.savefig(path, dpi=110)
    return Path(path)


def plot_global(spec: Spec, res: dict[str, Any], path) -> Path:
    outs = [o for o, v in res["outputs"].items() if "indices" in v]
    ncols = min(3, max(len(outs), 1))
    nrows = max(1, -(-len(outs) // ncols))
    fig, axes = _figure(nrows, ncols, (4.3 * ncols, 3.0 * nrows))
    names = res["inputs"]
    yy = np.arange(len(names))
    for ax, o in zip(axes.flat, outs):
        ind = res["outputs"][o]["indices"]
        if res["method"] == "sobol":
            for off, key, color in ((-0.2, "S1", "tab:blue"), (0.2, "ST", "tab:orange")):
                v = np.array([ind[n][key] for n in names], dtype=float)
                ci = np.array([ind[n][f"{key}_ci"] for n in names], dtype=float)
                err = np.abs(np.stack([v - ci[:, 0], ci[:, 1] - v]))
                ax.barh(yy + off, v, height=0.4, color=color, label=key, xerr=err,
                        error_kw={"lw": 0.8})
            ax.set_xlim(-0.05, 1.05)
            ax.set_xlabel("Sobol index (95 % bootstrap CI)", fontsize=8)
        else:
            v = np.array([ind[n]["mu_star"] for n in names]) * _unit_of(spec, o)[1]
            conf = np.array([ind[n]["mu_star_conf"] for n in names]) * _unit_of(spec, o)[1]
            ax.barh(yy, v, xerr=conf, color="tab:green", label="mu*")
            ax.set_xlabel(f"Morris mu* [{_unit_of(spec, o)[0] or '-'}]", fontsize=8)
        ax.set_yticks(yy, names, fontsize=7)
        ax.set_title(o, fontsize=9)
    for ax in list(axes.flat)[len(outs):]:
        ax.set_visible(False)
    if outs:
        axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"{spec.title}: {res['method']} sensitivity", fontsize=9)
    fig.savefig(path, dpi=110)
    return Path(path)


def format_sensitivity(res: dict[str, Any]) -> str:
    lines = []
    if res["method"] == "local":
        lines.append("local sensitivities d ln(output)/d ln(input) at the nominal point:")
        for o, e in res["elasticity"].items():
            top = res["ranking"][o][:5]
            lines.append(f"  {o:<20} " + "  ".join(f"{n} {e[n]:+.3g}" for n in top))
    elif res["method"] == "sobol":
        lines.append(f"Sobol indices (Jansen), {res['n_base']} base samples, "
                     f"{res['evaluations']} solves, {res['base_rows_dropped_failed']} base rows "
                     "dropped (failed solves):")
        for o, v in res["outputs"].items():
            if "indices" not in v:
                lines.append(f"  {o:<20} {v.get('note', '')}")
                continue
            ind = v["indices"]
            lines.append(f"  {o:<20} " + "  ".join(
                f"{n} S1 {ind[n]['S1']:.2f} ST {ind[n]['ST']:.2f}"
                for n in v["ranking_by_ST"][:4]))
    else:
        lines.append(f"Morris screening, {res['trajectories_used']} of {res['trajectories']} "
                     "trajectories used:")
        for o, v in res["outputs"].items():
            if "indices" not in v:
                lines.append(f"  {o:<20} {v.get('note', '')}")
                continue
            ind = v["indices"]
            lines.append(f"  {o:<20} " + "  ".join(
                f"{n} {ind[n]['mu_star_relative']:.2f}" for n in v["ranking_by_mu_star"][:5]))
    return "\n".join(lines)


__all__ = [
    "METHODS", "saltelli_unit", "split_saltelli", "sobol_indices", "ishigami",
    "ishigami_indices", "sobol_analysis", "morris_analysis", "local_sensitivity",
    "run_sensitivity",
]
