"""Uncertainty of a fit: the Laplace / Gauss-Newton covariance (J^T J)^-1 in z, mapped to
physical units by the delta method; profile likelihoods (each parameter held on a grid, the
others re-optimised, vmapped) and their 95 % intervals where Delta chi^2 = 3.84; a verdict
per parameter; the chi^2 goodness of fit; and a frequentist coverage check of the intervals.
"""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from .._errors import CampaignError
from .optimise import Residuals, levenberg_marquardt
from .problem import FreeParameter, Problem
from .result import (
    IDENTIFIABLE,
    PRACTICALLY_NON_IDENTIFIABLE,
    STRUCTURALLY_NON_IDENTIFIABLE,
    CoverageStudy,
    ParameterCoverage,
    Profile,
    Verdict,
)

CHI2_95_1DOF = 3.841458820694124
Z_95 = 1.959963984540054


@dataclasses.dataclass(frozen=True)
class Curvature:
    """The Gauss-Newton picture at a point z: ``fisher`` J^T J (k, k); its ``eigenvalues``
    (ascending) and ``eigenvectors`` (columns); ``covariance`` its pseudo-inverse; ``se_z``
    the standard errors in z; ``correlation`` (k, k); ``gradient`` J^T r."""

    fisher: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    covariance: np.ndarray
    se_z: np.ndarray
    correlation: np.ndarray
    gradient: np.ndarray

    def stationary(self) -> bool:
        """Whether the gradient is small against the curvature (a converged LM or Adam run
        must also end at a stationary point)."""
        scale = np.sqrt(np.maximum(np.diag(self.fisher), 1e-300))
        return not np.any(np.abs(self.gradient) > 1e-3 * scale + 1e-6)


def curvature(rfn: Residuals, z: Array) -> Curvature:
    """The Gauss-Newton curvature of sum(rfn(z)^2)/2 at ``z`` (forward-mode Jacobian)."""
    J = jax.jacfwd(lambda zz: rfn(zz))(z)
    F = np.asarray(J.T @ J)
    evals, evecs = np.linalg.eigh(F)
    cov = np.linalg.pinv(F, rcond=1e-12, hermitian=True)
    se_z = np.sqrt(np.maximum(np.diag(cov), 0.0))
    d = np.sqrt(np.maximum(np.diag(cov), 1e-300))
    return Curvature(
        fisher=F,
        eigenvalues=evals,
        eigenvectors=evecs,
        covariance=cov,
        se_z=se_z,
        correlation=cov / np.outer(d, d),
        gradient=np.asarray(J.T @ rfn(z)),
    )


def profile_grids(
    rfn: Residuals, z: Array, se_z: np.ndarray, chi2_min: float, n: int, max_steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """Profile likelihoods of every parameter at once: parameter i held at each of ``n``
    grid values (+-4 standard errors in z, clipped to 0.05 .. 3), the others re-optimised
    from the best fit; all k n problems in one vmapped LM (one compile). Returns the grids
    in z and Delta chi^2, each (k, n).

    The held component is masked out of the residual's input, so LM sees a zero Jacobian
    column for it and leaves it alone."""
    k = z.shape[0]
    half = np.where(np.isfinite(se_z), np.clip(4.0 * se_z, 0.05, 3.0), 3.0)
    grids = np.asarray(z)[:, None] + half[:, None] * np.linspace(-1.0, 1.0, n)[None, :]

    def solve_at(i, zi):
        mask = jnp.arange(k) == i

        def fn(zf, a):
            return rfn(jnp.where(mask, zi, zf))

        _, c, _ = levenberg_marquardt(fn, z, max_steps)
        return c

    idx = jnp.repeat(jnp.arange(k), n)
    chis = eqx.filter_jit(jax.vmap(solve_at))(idx, jnp.asarray(grids.ravel()))
    dchi = np.maximum(np.asarray(chis).reshape(k, n) - chi2_min, 0.0)
    return grids, dchi


def profile_interval(
    f: FreeParameter, grid: np.ndarray, dchi: np.ndarray, z_best: float
) -> Profile:
    """The ``Profile`` of ``f`` from its grid in z and Delta chi^2: the 95 % interval where
    Delta chi^2 first reaches 3.84 on each side (linear interpolation; None: open)."""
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

    return Profile(
        values=tuple(float(f.from_z(g)) for g in grid),
        delta_chi2=tuple(float(v) for v in dchi),
        lower=crossing(-1),
        upper=crossing(+1),
    )


def verdicts(
    problem: Problem, curv: Curvature, profiles: dict[str, Profile], profiled: bool
) -> dict[str, Verdict]:
    """A verdict per parameter: structurally non-identifiable when a null direction of the
    Fisher matrix (eigenvalue < 1e-9 of the largest) loads on it (> 0.1) and its profile is
    flat (max Delta chi^2 < 1, or no profile); practically non-identifiable when the profile
    interval stays open on a side; identifiable otherwise."""
    evals, evecs = curv.eigenvalues, curv.eigenvectors
    lam_max = max(float(evals[-1]), 1e-300)
    null = [j for j in range(len(evals)) if evals[j] < 1e-9 * lam_max]
    out = {}
    for i, f in enumerate(problem.free):
        loads = [abs(evecs[i, j]) for j in null]
        prof = profiles[f.name]
        flat = bool(prof.delta_chi2) and max(prof.delta_chi2) < 1.0
        lo, hi = prof.interval
        if loads and max(loads) > 0.1 and (flat or not profiled):
            top = max(prof.delta_chi2) if prof.delta_chi2 else float("nan")
            out[f.name] = Verdict(
                STRUCTURALLY_NON_IDENTIFIABLE,
                f"Fisher matrix eigenvalue {float(evals[null[0]]):.3g} (vs max {lam_max:.3g}) "
                f"with loading {max(loads):.2f} on {f.name}; profile max Delta chi2 "
                f"{top:.3g} < 1 over the explored range",
            )
        elif profiled and (lo is None or hi is None):
            side = (
                "both sides" if lo is None and hi is None else ("below" if lo is None else "above")
            )
            out[f.name] = Verdict(
                PRACTICALLY_NON_IDENTIFIABLE,
                f"profile Delta chi2 stays below 3.84 {side} over the explored range "
                f"{f.fmt(prof.values[0])} .. {f.fmt(prof.values[-1])}",
            )
        else:
            out[f.name] = Verdict(
                IDENTIFIABLE,
                f"profile 95 % interval closed: [{f.fmt(lo)}, {f.fmt(hi)}]"
                if profiled and lo is not None and hi is not None
                else "Wald only",
            )
    return out


def goodness_of_fit(chi2_data: float, n_data: int, k: int) -> tuple[int, float | None, bool]:
    """(dof, p-value, consistent) of the chi^2 test: dof = n_data - k; p the chi^2
    survival function (None when dof <= 0); consistent when p >= 0.01, or, with no test,
    when the model matches the data exactly (chi^2 < 1e-6 n_data)."""
    from scipy.stats import chi2 as chi2_dist  # optional heavy dependency

    dof = n_data - k
    p_value = float(chi2_dist.sf(chi2_data, dof)) if dof > 0 else None
    if p_value is not None:
        return dof, p_value, bool(p_value >= 0.01)
    # dof <= 0: no test, but an exactly determined problem the model cannot match at all
    # (chi2 left over) is inconsistent data all the same.
    return dof, None, bool(chi2_data < 1e-6 * max(n_data, 1))


def coverage_study(
    problem: Problem,
    truth: dict[str, float],
    clean: np.ndarray,
    *,
    n_draws: int = 100,
    seed: int = 0,
    max_steps: int = 50,
) -> CoverageStudy:
    """Frequentist check of the reported 95 % intervals: add ``n_draws`` Gaussian noise draws
    (the problem's sigmas) to noise-free data ``clean`` [SI], shape (n_data,), made at
    ``truth`` (name -> SI value; ideally by an independent solver), refit each (vmapped LM,
    started at the truth: the study is about the intervals, not the global search), and
    count how often the Gauss-Newton (Wald, in the unconstrained space) 95 % interval covers
    the truth.

    Returns a ``CoverageStudy``: per parameter the coverage, its Monte Carlo standard error
    sqrt(p (1 - p) / n), the mean estimate and the truth, over the draws whose fit converged
    (only those are counted)."""
    missing = [f.name for f in problem.free if f.name not in truth]
    if missing:
        raise CampaignError(f"truth: no value for the free parameters {missing}")
    rfn = problem.residual_fn()
    z_true = jnp.stack([f.to_z(jnp.asarray(truth[f.name])) for f in problem.free])
    _, s = problem.data_vector()
    clean_data = jnp.asarray(clean)
    if clean_data.shape != s.shape:
        raise CampaignError(
            f"clean: got shape {clean_data.shape}, expected {s.shape} (the data vector)"
        )
    noise = jax.random.normal(jax.random.PRNGKey(seed), (n_draws, s.size)) * jnp.asarray(s)[None, :]

    def one(data):
        z, _, ok = levenberg_marquardt(lambda zz, a: rfn(zz, data), z_true, max_steps)
        J = jax.jacfwd(lambda zz: rfn(zz, data))(z)
        se = jnp.sqrt(jnp.diag(jnp.linalg.inv(J.T @ J)))
        return jnp.abs(z - z_true) <= Z_95 * se, ok, z, se

    covered, ok, zs, _ = eqx.filter_jit(jax.vmap(one))(clean_data[None, :] + noise)
    covered, ok = np.asarray(covered), np.asarray(ok)
    n = int(ok.sum())
    params = {}
    for i, f in enumerate(problem.free):
        p = float(covered[ok, i].mean()) if n else float("nan")
        params[f.name] = ParameterCoverage(
            coverage=p,
            mc_standard_error=math.sqrt(p * (1 - p) / n) if n else float("nan"),
            mean_estimate=float(np.mean([float(f.from_z(z)) for z in np.asarray(zs)[ok, i]])),
            truth=float(truth[f.name]),
        )
    return CoverageStudy(n_draws=n_draws, n_converged=n, parameters=params)
