"""Identification: weighted least squares through the solved model, with honest uncertainty.

The objective is chi^2(theta) = sum_i ((m_i(theta) - d_i) / sigma_i)^2 (+ prior terms), with
m_i an observable of the model (``_observables``) or a channel of a solve at the measured
times. Free parameters live in an unconstrained space z: log(x) for a positive property, or
logit((x - lo) / (hi - lo)) when bounds are given (dynamax's to/from_unconstrained); the
physical values stay physical everywhere else.

Solver: optimistix's Levenberg-Marquardt on the whitened residuals (a least-squares problem,
so Gauss-Newton curvature is the right tool), forward-mode Jacobians through diffrax
(``ForwardMode``: few parameters, many residuals), vmapped multistart. ``method='adam'``
minimises the same chi^2 with optax's Adam instead (any differentiable objective, e.g. with
non-Gaussian priors added by the user); LM is the default and converges in far fewer solves.

Uncertainty: the Laplace / Gauss-Newton covariance (J^T J)^-1 in z, mapped to physical
units by the delta method; profile likelihoods (each parameter fixed on a grid, the others
re-optimised, vmapped), 95 % intervals where Delta chi^2 = 3.84; a verdict per parameter;
chi^2 goodness of fit with its p-value.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import diffrax as dfx
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from ._forcing import Pulse
from ._observables import OBSERVABLES, evaluate
from ._properties import PROPERTY_FIELDS, Properties
from ._solve import CHANNELS, simulate

CHI2_95_1DOF = 3.841458820694124


@dataclasses.dataclass(frozen=True)
class FreeParameter:
    """A free property: ``start`` [SI]; optional ``lower``/``upper`` bounds [SI] (both or
    neither); optional normal prior ``prior_mean``/``prior_sd`` [SI] on the physical value."""

    name: str
    start: float
    lower: float | None = None
    upper: float | None = None
    prior_mean: float | None = None
    prior_sd: float | None = None

    def __post_init__(self):
        if self.name not in PROPERTY_FIELDS:
            raise ValueError(
                f"free parameter {self.name!r}: unknown property; expected one of "
                f"{sorted(PROPERTY_FIELDS)}"
            )
        if (self.lower is None) != (self.upper is None):
            raise ValueError(f"{self.name}: give both bounds or neither")
        if not math.isfinite(self.start):
            raise ValueError(f"{self.name}: start {self.start} is not finite")
        if self.lower is not None:
            if not self.lower < self.upper:
                raise ValueError(
                    f"{self.name}: lower bound {self.lower} >= upper bound {self.upper}"
                )
            if not self.lower < self.start < self.upper:
                raise ValueError(
                    f"{self.name}: start {self.start} is outside the bounds "
                    f"({self.lower}, {self.upper})"
                )
        elif self.start <= 0:
            raise ValueError(
                f"{self.name}: start {self.start} must be positive (log transform); give bounds "
                "for a parameter that can be zero or negative"
            )
        if self.prior_sd is not None and not self.prior_sd > 0:
            raise ValueError(f"{self.name}: prior sd {self.prior_sd} must be positive")

    @property
    def bounded(self) -> bool:
        return self.lower is not None

    def to_z(self, x):
        if self.bounded:
            u = (x - self.lower) / (self.upper - self.lower)
            return jnp.log(u) - jnp.log1p(-u)
        return jnp.log(x)

    def from_z(self, z):
        if self.bounded:
            return self.lower + (self.upper - self.lower) * jax.nn.sigmoid(z)
        return jnp.exp(z)

    def dx_dz(self, x):
        if self.bounded:
            return (x - self.lower) * (self.upper - x) / (self.upper - self.lower)
        return x


@dataclasses.dataclass(frozen=True)
class ScalarData:
    """One scalar observation: ``observable`` (see OBSERVABLES), value and sigma in SI."""

    id: str
    observable: str
    value: float
    sigma: float
    source: str = ""

    def __post_init__(self):
        if self.observable not in OBSERVABLES:
            raise ValueError(
                f"data {self.id!r}: unknown observable {self.observable!r}; expected one of "
                f"{sorted(OBSERVABLES)}"
            )
        if not (math.isfinite(self.value) and math.isfinite(self.sigma)):
            raise ValueError(f"data {self.id!r}: value and sigma must be finite")
        if not self.sigma > 0:
            raise ValueError(f"data {self.id!r}: sigma = {self.sigma} must be > 0")


@dataclasses.dataclass(frozen=True)
class SeriesData:
    """A measured time history: times [s] (T,), and per channel (SI) values (T,) and sigma."""

    id: str
    pulse: Pulse
    times: np.ndarray
    channels: dict[str, np.ndarray]
    sigmas: dict[str, float]
    overrides: dict[str, float] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        t = np.asarray(self.times)
        if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ValueError(f"series {self.id!r}: times must be finite and strictly increasing")
        for ch, v in self.channels.items():
            if ch not in CHANNELS:
                raise ValueError(
                    f"series {self.id!r}: unknown channel {ch!r}; "
                    f"expected one of {sorted(CHANNELS)}"
                )
            if np.shape(v) != t.shape or not np.all(np.isfinite(v)):
                raise ValueError(
                    f"series {self.id!r}, channel {ch}: values must be finite, one per time"
                )
            s = self.sigmas.get(ch)
            if s is None or not (math.isfinite(s) and s > 0):
                raise ValueError(f"series {self.id!r}, channel {ch}: sigma {s!r} must be > 0")


@dataclasses.dataclass(frozen=True)
class Problem:
    base: Properties
    free: tuple[FreeParameter, ...]
    scalars: tuple[ScalarData, ...] = ()
    series: tuple[SeriesData, ...] = ()
    n_axial: int = 16
    n_bending: int = 8
    supports: str = "pinned"
    name: str = "fit"

    def __post_init__(self):
        if not self.free:
            raise ValueError("a fit needs at least one free parameter")
        names = [f.name for f in self.free]
        if len(set(names)) != len(names):
            raise ValueError(f"free parameters repeated: {names}")
        if not self.scalars and not self.series:
            raise ValueError("a fit needs data: scalar observations or time series")

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.free]

    @property
    def n_data(self) -> int:
        return len(self.scalars) + sum(len(s.times) * len(s.channels) for s in self.series)

    def props(self, z) -> Properties:
        vals = {f.name: f.from_z(z[i]) for i, f in enumerate(self.free)}
        return self.base.replace(**vals)

    def z0(self) -> jnp.ndarray:
        return jnp.stack([f.to_z(jnp.asarray(f.start)) for f in self.free])

    def predictions(self, z) -> jnp.ndarray:
        """Model predictions, in the same order as ``data_vector``."""
        p = self.props(z)
        out = []
        kw = dict(n_axial=self.n_axial, n_bending=self.n_bending, supports=self.supports)
        for d in self.scalars:
            if d.observable in ("axial_frequency", "bending_frequency"):
                out.append(evaluate(d.observable, p, **kw)[None])
            else:
                out.append(evaluate(d.observable, p)[None])
        for s in self.series:
            ps = p.replace(**s.overrides) if s.overrides else p
            r = simulate(
                ps, s.pulse, ts=jnp.asarray(s.times), adjoint=dfx.ForwardMode(), throw=False, **kw
            )
            for ch in s.channels:
                out.append(getattr(r, ch))
        return jnp.concatenate(out)

    def data_vector(self) -> tuple[np.ndarray, np.ndarray]:
        vals, sig = [], []
        for d in self.scalars:
            vals.append([d.value])
            sig.append([d.sigma])
        for s in self.series:
            for ch, v in s.channels.items():
                vals.append(np.asarray(v))
                sig.append(np.full(len(v), s.sigmas[ch]))
        return np.concatenate(vals), np.concatenate(sig)

    def residual_fn(self, data: np.ndarray | None = None) -> Callable:
        """z -> whitened residuals (data part, then prior part)."""
        d, s = self.data_vector()
        d = jnp.asarray(d if data is None else data)
        s = jnp.asarray(s)
        priors = [(i, f) for i, f in enumerate(self.free) if f.prior_sd is not None]

        def fn(z, data_override=None):
            dd = d if data_override is None else data_override
            r = (self.predictions(z) - dd) / s
            if priors:
                x = jnp.stack([self.free[i].from_z(z[i]) for i, _ in priors])
                mu = jnp.asarray([f.prior_mean for _, f in priors])
                sd = jnp.asarray([f.prior_sd for _, f in priors])
                r = jnp.concatenate([r, (x - mu) / sd])
            return r

        return fn


def _lm(fn, z0, max_steps, args=None):
    solver = optx.LevenbergMarquardt(rtol=1e-9, atol=1e-12)
    sol = optx.least_squares(
        lambda z, a: fn(z, a), solver, z0, args=args, max_steps=max_steps, throw=False
    )
    r = fn(sol.value, args)
    return sol.value, jnp.sum(r**2), sol.result == optx.RESULTS.successful


def _adam(rfn, z0, steps, learning_rate):
    """optax Adam on chi^2(z), a fixed number of steps in a lax.scan (vmappable)."""
    import optax

    opt = optax.adam(learning_rate)
    loss = lambda z: jnp.sum(rfn(z) ** 2)  # noqa: E731

    def step(carry, _):
        z, state = carry
        g = jax.grad(loss)(z)
        upd, state = opt.update(g, state, z)
        return (optax.apply_updates(z, upd), state), None

    (z, _), _ = jax.lax.scan(step, (z0, opt.init(z0)), None, length=steps)
    c = loss(z)
    return z, c, jnp.isfinite(c)


@dataclasses.dataclass
class FitResult:
    problem: Problem
    z: np.ndarray
    estimate: dict[str, float]
    se: dict[str, float]
    wald95: dict[str, tuple[float, float]]
    profile95: dict[str, tuple[float | None, float | None]]
    profiles: dict[str, dict[str, list]]
    verdict: dict[str, str]
    evidence: dict[str, str]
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

    def to_json(self) -> dict[str, Any]:
        from ._properties import PROPERTY_FIELDS as PF

        params = {}
        for n in self.problem.names:
            lo, hi = self.profile95[n]
            params[n] = dict(
                estimate=self.estimate[n],
                unit=_si_unit(PF[n][0]),
                standard_error=self.se[n],
                wald_95=list(self.wald95[n]),
                profile_95=[lo, hi],
                verdict=self.verdict[n],
                evidence=self.evidence[n],
            )
        return dict(
            parameters=params,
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


def _si_unit(kind):
    return {
        "pressure": "Pa",
        "length": "m",
        "area": "m^2",
        "mass": "kg",
        "dimensionless": "1",
    }.get(kind, kind)


def fit(
    problem: Problem,
    *,
    multistart: int = 8,
    seed: int = 0,
    max_steps: int = 200,
    profile_points: int = 21,
    profile: bool = True,
    progress: bool = False,
    method: str = "lm",
    learning_rate: float = 0.05,
) -> FitResult:
    """Fit ``problem`` by vmapped multistart Levenberg-Marquardt (``method='lm'``) or optax
    Adam on chi^2 (``method='adam'``, ``max_steps`` iterations at ``learning_rate`` in the
    unconstrained space); then uncertainty.

    Returns a ``FitResult`` (estimates in SI, standard errors, Wald and profile 95 %
    intervals, verdicts, correlations, chi^2 and its p-value, a converged flag)."""
    from scipy.stats import chi2 as chi2_dist

    if not (isinstance(multistart, int) and multistart >= 1):
        raise ValueError(f"multistart: got {multistart!r}, expected an integer >= 1")
    rfn = problem.residual_fn()
    fn = lambda z, a: rfn(z)  # noqa: E731
    k = len(problem.free)
    z0 = problem.z0()
    key = jax.random.PRNGKey(seed)
    spread = jnp.asarray([1.0 if f.bounded else 0.5 for f in problem.free])
    starts = jnp.concatenate(
        [z0[None], z0[None] + spread[None, :] * jax.random.normal(key, (multistart - 1, k))], axis=0
    )
    steps = _progress(progress, "multistart fit", 1)
    if method == "lm":
        zs, chis, oks = eqx.filter_jit(jax.vmap(lambda s: _lm(fn, s, max_steps)))(starts)
    elif method == "adam":
        zs, chis, oks = eqx.filter_jit(
            jax.vmap(lambda s: _adam(rfn, s, max_steps, learning_rate))
        )(starts)
    else:
        raise ValueError(f"method: got {method!r}, expected 'lm' or 'adam'")
    steps()
    chis_np = np.where(np.asarray(oks) & np.isfinite(np.asarray(chis)), np.asarray(chis), np.inf)
    best = int(np.argmin(chis_np))
    converged = bool(np.isfinite(chis_np[best]))
    z = zs[best]
    chi2_min = float(chis[best])

    J = jax.jacfwd(lambda zz: rfn(zz))(z)
    F = np.asarray(J.T @ J)
    evals, evecs = np.linalg.eigh(F)
    cov = np.linalg.pinv(F, rcond=1e-12, hermitian=True)
    se_z = np.sqrt(np.maximum(np.diag(cov), 0.0))
    # Converged also means a stationary point: the gradient J^T r small against the curvature.
    grad = np.asarray(J.T @ rfn(z))
    if converged and np.any(np.abs(grad) > 1e-3 * np.sqrt(np.maximum(np.diag(F), 1e-300)) + 1e-6):
        converged = False
    d = np.sqrt(np.maximum(np.diag(cov), 1e-300))
    corr = cov / np.outer(d, d)

    x = {f.name: float(f.from_z(z[i])) for i, f in enumerate(problem.free)}
    se = {f.name: float(se_z[i] * f.dx_dz(x[f.name])) for i, f in enumerate(problem.free)}
    wald = {
        f.name: (float(f.from_z(z[i] - 1.96 * se_z[i])), float(f.from_z(z[i] + 1.96 * se_z[i])))
        for i, f in enumerate(problem.free)
    }

    profiles, prof95 = {}, {}
    if profile:
        tick = _progress(progress, "profiles", 1)
        grids, dchi = _profiles(rfn, z, se_z, chi2_min, profile_points, max_steps)
        tick()
        for i, f in enumerate(problem.free):
            profiles[f.name], prof95[f.name] = _interval(f, grids[i], dchi[i], float(z[i]))
    else:
        for f in problem.free:
            profiles[f.name], prof95[f.name] = {"value": [], "delta_chi2": []}, (None, None)

    verdict, evidence = {}, {}
    lam_max = max(float(evals[-1]), 1e-300)
    null = [j for j in range(k) if evals[j] < 1e-9 * lam_max]
    for i, f in enumerate(problem.free):
        loads = [abs(evecs[i, j]) for j in null]
        prof = profiles[f.name]
        flat = bool(prof["delta_chi2"]) and max(prof["delta_chi2"]) < 1.0
        lo, hi = prof95[f.name]
        if loads and max(loads) > 0.1 and (flat or not profile):
            verdict[f.name] = "structurally non-identifiable"
            evidence[f.name] = (
                f"Fisher matrix eigenvalue {float(evals[null[0]]):.3g} (vs max {lam_max:.3g}) with "
                f"loading {max(loads):.2f} on {f.name}; profile max Delta chi2 "
                f"{max(prof['delta_chi2']) if prof['delta_chi2'] else float('nan'):.3g} < 1 "
                "over the explored range"
            )
        elif profile and (lo is None or hi is None):
            verdict[f.name] = "practically non-identifiable"
            side = (
                "both sides" if lo is None and hi is None else ("below" if lo is None else "above")
            )
            evidence[f.name] = (
                f"profile Delta chi2 stays below 3.84 {side} over the explored range "
                f"{prof['value'][0]:.4g} .. {prof['value'][-1]:.4g}"
            )
        else:
            verdict[f.name] = "identifiable"
            evidence[f.name] = (
                f"profile 95 % interval closed: [{lo:.4g}, {hi:.4g}]" if profile else "Wald only"
            )

    r = np.asarray(rfn(z))
    n_data = problem.n_data
    chi2_data = float(np.sum(r[:n_data] ** 2))
    dof = n_data - k
    p_value = float(chi2_dist.sf(chi2_data, dof)) if dof > 0 else None
    if p_value is not None:
        consistent = bool(p_value >= 0.01)
    else:
        # dof <= 0: no test, but an exactly determined problem the model cannot match at all
        # (chi2 left over) is inconsistent data all the same.
        consistent = bool(chi2_data < 1e-6 * max(n_data, 1))
    dvec, svec = problem.data_vector()
    return FitResult(
        problem=problem,
        z=np.asarray(z),
        estimate=x,
        se=se,
        wald95=wald,
        profile95=prof95,
        profiles=profiles,
        verdict=verdict,
        evidence=evidence,
        correlation=corr,
        chi2=chi2_min,
        chi2_data=chi2_data,
        dof=dof,
        p_value=p_value,
        consistent=consistent,
        converged=converged,
        starts=multistart,
        fisher_eigenvalues=evals,
        predictions=np.asarray(problem.predictions(z)),
        data=dvec,
        sigma=svec,
    )


def _profiles(rfn, z, se_z, chi2_min, n, max_steps):
    """Profile likelihoods of every parameter at once: parameter i held at each grid value,
    the others re-optimised from the best fit; all k * n problems in one vmapped LM (one
    compile). The held component is masked out of the residual's input, so LM sees a zero
    Jacobian column for it and leaves it alone."""
    k = z.shape[0]
    half = np.where(np.isfinite(se_z), np.clip(4.0 * se_z, 0.05, 3.0), 3.0)
    grids = np.asarray(z)[:, None] + half[:, None] * np.linspace(-1.0, 1.0, n)[None, :]

    def solve_at(i, zi):
        mask = jnp.arange(k) == i

        def fn(zf, a):
            return rfn(jnp.where(mask, zi, zf))

        _, c, _ = _lm(fn, z, max_steps)
        return c

    idx = jnp.repeat(jnp.arange(k), n)
    chis = eqx.filter_jit(jax.vmap(solve_at))(idx, jnp.asarray(grids.ravel()))
    dchi = np.maximum(np.asarray(chis).reshape(k, n) - chi2_min, 0.0)
    return grids, dchi


def _interval(f, grid, dchi, z_best):
    """95 % profile interval: where Delta chi2 first reaches 3.84 on each side (None: open)."""
    n = len(grid)
    c = int(np.argmin(np.abs(grid - z_best)))

    def crossing(step):
        j = c
        while 0 <= j + step < n:
            if dchi[j + step] >= CHI2_95_1DOF:
                t = (CHI2_95_1DOF - dchi[j]) / (dchi[j + step] - dchi[j])
                return float(f.from_z(grid[j] + t * (grid[j + step] - grid[j])))
            j += step
        return None

    values = [float(f.from_z(g)) for g in grid]
    return {"value": values, "delta_chi2": dchi.tolist()}, (crossing(-1), crossing(+1))


def _progress(enabled, desc, total):
    if not enabled:
        return lambda: None
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, leave=False)

    def tick():
        bar.update(1)
        if bar.n >= total:
            bar.close()

    return tick


def coverage_study(
    problem: Problem,
    truth: dict[str, float],
    clean: np.ndarray,
    *,
    n_draws: int = 100,
    seed: int = 0,
    max_steps: int = 50,
) -> dict[str, Any]:
    """Frequentist check of the reported 95 % intervals: add ``n_draws`` Gaussian noise draws
    (the problem's sigmas) to noise-free data ``clean`` made at ``truth`` (SI; ideally by an
    independent solver), refit each (vmapped LM, started at the truth: the study is about the
    intervals, not the global search), and count how often the Gauss-Newton (Wald, in the
    unconstrained space) 95 % interval covers the truth.

    Returns per parameter the coverage, its Monte Carlo standard error sqrt(p (1 - p) / n),
    and the number of draws whose fit converged (only those are counted)."""
    rfn = problem.residual_fn()
    z_true = jnp.stack([f.to_z(jnp.asarray(truth[f.name])) for f in problem.free])
    _, s = problem.data_vector()
    clean = jnp.asarray(clean)
    if clean.shape != s.shape:
        raise ValueError(f"clean: got shape {clean.shape}, expected {s.shape} (the data vector)")
    noise = jax.random.normal(jax.random.PRNGKey(seed), (n_draws, s.size)) * jnp.asarray(s)[None, :]

    def one(data):
        z, _, ok = _lm(lambda zz, a: rfn(zz, data), z_true, max_steps)
        J = jax.jacfwd(lambda zz: rfn(zz, data))(z)
        se = jnp.sqrt(jnp.diag(jnp.linalg.inv(J.T @ J)))
        return jnp.abs(z - z_true) <= 1.959963984540054 * se, ok, z, se

    covered, ok, zs, ses = eqx.filter_jit(jax.vmap(one))(clean[None, :] + noise)
    covered, ok = np.asarray(covered), np.asarray(ok)
    n = int(ok.sum())
    out = {"n_draws": n_draws, "n_converged": n, "parameters": {}}
    for i, f in enumerate(problem.free):
        p = float(covered[ok, i].mean()) if n else float("nan")
        out["parameters"][f.name] = {
            "coverage": p,
            "mc_standard_error": math.sqrt(p * (1 - p) / n) if n else float("nan"),
            "mean_estimate": float(np.mean([float(f.from_z(z)) for z in np.asarray(zs)[ok, i]])),
            "truth": float(truth[f.name]),
        }
    return out
