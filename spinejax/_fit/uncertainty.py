"""Uncertainty of a fit: the Laplace / Gauss-Newton covariance (J^T J)^-1 in z, mapped to
physical units by the delta method; profile likelihoods (each parameter held on a grid, the
others re-optimised, vmapped) and their 95 % intervals where Delta chi^2 = 3.84; a verdict
per parameter; the chi^2 goodness of fit; and a frequentist coverage check of the intervals.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import CampaignError
from .optimise import solve_batch
from .problem import FreeParameter, Problem
from .profiles import Z_95, ProfileScan, locate_crossings
from .result import (
    AT_BOUND,
    IDENTIFIABLE,
    PRACTICALLY_NON_IDENTIFIABLE,
    STRUCTURALLY_NON_IDENTIFIABLE,
    UNDETERMINED,
    CoverageStudy,
    ParameterCoverage,
    Profile,
    Verdict,
)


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


def curvature(jacobian: np.ndarray, residuals: np.ndarray) -> Curvature:
    """The Gauss-Newton curvature of sum(r^2)/2 from the whitened residuals ``residuals``
    (m,) and their Jacobian ``jacobian`` (m, k) in z at the best fit."""
    J = np.asarray(jacobian, float)
    F = J.T @ J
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
        gradient=J.T @ np.asarray(residuals, float),
    )


def profile_of(f: FreeParameter, scan: ProfileScan, i: int) -> Profile:
    """The ``Profile`` of parameter ``f`` (index ``i`` of ``scan``) in physical units."""

    def end(v):
        return None if not np.isfinite(v) else float(f.from_z(v))

    return Profile(
        values=tuple(float(f.from_z(g)) for g in scan.grid[i]),
        delta_chi2=tuple(float(v) for v in scan.delta_chi2[i]),
        lower=end(scan.lower[i]),
        upper=end(scan.upper[i]),
        status=tuple(str(v) for v in scan.status[i]),
        note=scan.notes[i],
    )


#: A log-space parameter that ends more than this factor from its start, in a fit that did
#: not converge, has run toward 0 or infinity: the edge of the parameter space.
RUNAWAY_FACTOR = 1e3


def at_edge(f: FreeParameter, z: float, z_start: float) -> str | None:
    """Why parameter ``f`` at ``z`` sits at the edge of its space, or None: a bounded one
    within 1e-6 (of the span) of a bound; a log-space one more than ``RUNAWAY_FACTOR``
    from its start ``z_start`` (the caller only asks this of unconverged fits)."""
    x = float(f.from_z(z))
    if f.bounded:
        assert f.lower is not None and f.upper is not None
        u = (x - f.lower) / (f.upper - f.lower)
        if u < 1e-6 or u > 1 - 1e-6:
            side = "lower" if u < 0.5 else "upper"
            return f"at its {side} bound {f.fmt(f.lower if u < 0.5 else f.upper)}"
        return None
    factor = math.exp(abs(z - z_start))
    if factor > RUNAWAY_FACTOR:
        where = "0" if z < z_start else "infinity"
        return (
            f"ran toward {where}: {f.fmt(x)} is {factor:.3g}x its start "
            f"{f.fmt(float(f.from_z(z_start)))}"
        )
    return None


def verdicts(
    problem: Problem,
    curv: Curvature,
    profiles: dict[str, Profile],
    profiled: bool,
    *,
    z: np.ndarray,
    z_start: np.ndarray,
    converged: bool,
) -> dict[str, Verdict]:
    """A verdict per parameter, the first that applies of:

    - at a bound: the estimate sits at a bound, or (fit not converged) ran toward 0 or
      infinity (``at_edge``): the model cannot reach the data inside the parameter space;
    - structurally non-identifiable: a null direction of the Fisher matrix (eigenvalue
      < 1e-9 of the largest) loads on it (> 0.1) and its profile is flat (max Delta chi2
      < 1, or no profile): no standard error or interval is reported;
    - undetermined: the fit did not converge, or the profile is not smooth (a jump) or
      found a better fit than the best: no interval can be trusted;
    - practically non-identifiable: the profile interval stays open on a side;
    - identifiable otherwise (the interval is closed)."""
    evals, evecs = curv.eigenvalues, curv.eigenvectors
    lam_max = max(float(evals[-1]), 1e-300)
    null = [j for j in range(len(evals)) if evals[j] < 1e-9 * lam_max]
    out = {}
    for i, f in enumerate(problem.free):
        loads = [abs(evecs[i, j]) for j in null]
        prof = profiles[f.name]
        flat = bool(prof.delta_chi2) and max(prof.delta_chi2) < 1.0
        lo, hi = prof.interval
        edge = None if converged and not f.bounded else at_edge(f, float(z[i]), float(z_start[i]))
        if edge is not None:
            out[f.name] = Verdict(
                AT_BOUND,
                f"{f.name} {edge}: the model cannot reach the data inside the parameter "
                "space (see the misfit of each observation)",
            )
        elif loads and max(loads) > 0.1 and (flat or not profiled):
            top = max(prof.delta_chi2) if prof.delta_chi2 else float("nan")
            out[f.name] = Verdict(
                STRUCTURALLY_NON_IDENTIFIABLE,
                f"Fisher matrix eigenvalue {float(evals[null[0]]):.3g} (vs max {lam_max:.3g}) "
                f"with loading {max(loads):.2f} on {f.name}: the data fix only a combination "
                f"of parameters (profile max Delta chi2 {top:.3g} < 1 over the explored "
                "range); no standard error or interval",
            )
        elif not converged:
            why = "the fit did not converge to a stationary point: no interval can be trusted"
            out[f.name] = Verdict(UNDETERMINED, f"{why}; {prof.note}" if prof.note else why)
        elif prof.note:
            out[f.name] = Verdict(UNDETERMINED, prof.note)
        elif profiled and (lo is None or hi is None):
            side = (
                "both sides" if lo is None and hi is None else ("below" if lo is None else "above")
            )
            out[f.name] = Verdict(
                PRACTICALLY_NON_IDENTIFIABLE,
                f"profile Delta chi2 stays below 3.84 {side} over the explored range "
                f"{f.fmt(prof.values[0])} .. {f.fmt(prof.values[-1])} (and out to a factor "
                "e^3 in z)",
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
    profile: bool = True,
    chunk: int = 10,
) -> CoverageStudy:
    """Frequentist check of the reported 95 % intervals: add ``n_draws`` Gaussian noise draws
    (the problem's sigmas) to noise-free data ``clean`` [SI], shape (n_data,), made at
    ``truth`` (name -> SI value; ideally by an independent solver), refit each (LM started
    at the truth: the study is about the intervals, not the global search), and count how
    often the interval covers the truth: the Gauss-Newton (Wald, in the unconstrained
    space) interval, and with ``profile`` the profile-likelihood interval the fits report
    (each end located by ``locate_crossings``, as ``fit`` does). ``chunk`` problems run
    per compiled batch.

    Returns a ``CoverageStudy``: per parameter the coverage of each interval, its Monte
    Carlo standard error sqrt(p (1 - p) / n), the mean estimate and the truth, over the
    draws whose fit converged (only those are counted)."""
    missing = [f.name for f in problem.free if f.name not in truth]
    if missing:
        raise CampaignError(f"truth: no value for the free parameters {missing}")
    res = problem.residuals()
    k = len(problem.free)
    z_true = np.array([float(f.to_z(jnp.asarray(truth[f.name]))) for f in problem.free])
    _, s = problem.data_vector()
    clean = np.asarray(clean, float)
    if clean.shape != s.shape:
        raise CampaignError(f"clean: got shape {clean.shape}, expected {s.shape} (the data vector)")
    noise = np.asarray(jax.random.normal(jax.random.PRNGKey(seed), (n_draws, s.size))) * s
    draws = clean[None, :] + noise
    fits = solve_batch(
        res, np.repeat(z_true[None], n_draws, 0), data=draws, chunk=chunk, max_steps=max_steps
    )
    ok = fits.ok.copy()
    se = np.full((n_draws, k), np.nan)
    for d in range(n_draws):
        F = fits.jacobian[d].T @ fits.jacobian[d]
        if ok[d] and np.all(np.isfinite(F)) and np.linalg.matrix_rank(F) == k:
            se[d] = np.sqrt(np.diag(np.linalg.inv(F)))
        else:
            ok[d] = False
    wald = np.abs(fits.z - z_true[None]) <= Z_95 * se
    covered = {"wald": wald}
    if profile:
        S = n_draws * 2 * k
        draw = np.repeat(np.arange(n_draws), 2 * k)
        held = np.tile(np.repeat(np.arange(k), 2), n_draws)
        sign = np.tile([-1.0, 1.0], n_draws * k)
        first = Z_95 * np.where(np.isfinite(se[draw, held]), se[draw, held], 0.1)
        cr = locate_crossings(
            res,
            fits.z[draw],
            held,
            sign,
            fits.chi2[draw],
            t_lo=np.zeros(S),
            q_lo=np.zeros(S),
            t_hi=np.full(S, np.inf),
            q_hi=np.full(S, np.nan),
            first=first,
            data=draws[draw],
            chunk=chunk,
            max_steps=max_steps,
        )
        t = np.where(cr.status == "closed", cr.t, np.inf).reshape(n_draws, k, 2)
        lo, hi = fits.z - t[..., 0], fits.z + t[..., 1]
        covered["profile"] = (lo <= z_true[None]) & (z_true[None] <= hi)
    n = int(ok.sum())
    params = {}
    for i, f in enumerate(problem.free):
        cov = {}
        for kind, c in covered.items():
            p = float(c[ok, i].mean()) if n else float("nan")
            cov[kind] = (p, math.sqrt(p * (1 - p) / n) if n else float("nan"))
        params[f.name] = ParameterCoverage(
            coverage=cov["wald"][0],
            mc_standard_error=cov["wald"][1],
            mean_estimate=float(np.mean([float(f.from_z(v)) for v in fits.z[ok, i]])),
            truth=float(truth[f.name]),
            profile_coverage=cov["profile"][0] if profile else None,
            profile_mc_standard_error=cov["profile"][1] if profile else None,
        )
    return CoverageStudy(n_draws=n_draws, n_converged=n, parameters=params)
