"""Uncertainty of a fit: the Laplace / Gauss-Newton covariance (J^T J)^-1 in z, mapped to
physical units by the delta method; profile likelihoods (each parameter held on a grid, the
others re-optimised, vmapped) and their 95 % intervals where Delta chi^2 = 3.84; whether the
fit converged, and why not; a verdict per parameter; the chi^2 goodness of fit, of the whole
and of each observation and series channel.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .optimise import DECREMENT_TOL, POLISH_STEPS, Multistart
from .problem import FreeParameter, Problem
from .profiles import ProfileScan
from .result import (
    AT_BOUND,
    IDENTIFIABLE,
    PRACTICALLY_NON_IDENTIFIABLE,
    STRUCTURALLY_NON_IDENTIFIABLE,
    UNDETERMINED,
    Profile,
    Verdict,
)


@dataclasses.dataclass(frozen=True)
class Curvature:
    """The Gauss-Newton picture at a point z: ``fisher`` J^T J (k, k); its ``eigenvalues``
    (ascending) and ``eigenvectors`` (columns); ``covariance`` its pseudo-inverse; ``se_z``
    the standard errors in z; ``correlation`` (k, k); ``gradient`` J^T r; ``decrement``
    g^T F^+ g."""

    fisher: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    covariance: np.ndarray
    se_z: np.ndarray
    correlation: np.ndarray
    gradient: np.ndarray

    @property
    def decrement(self) -> float:
        """The Newton decrement g^T F^+ g [chi^2 units]: the chi^2 still to be gained, as a
        Gauss-Newton step predicts it (exact for a linear model); the fits' convergence
        test asks for at most ``optimise.DECREMENT_TOL``."""
        return float(self.gradient @ self.covariance @ self.gradient)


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
    why: str = "",
) -> dict[str, Verdict]:
    """A verdict per parameter, the first that applies of:

    - at a bound: the estimate sits at a bound, or (fit not converged) ran toward 0 or
      infinity (``at_edge``): the model cannot reach the data inside the parameter space;
    - structurally non-identifiable: a null direction of the Fisher matrix (eigenvalue
      < 1e-9 of the largest) loads on it (> 0.1) and its profile is flat (max Delta chi2
      < 1, or no profile): no standard error or interval is reported;
    - undetermined: the fit did not converge (``why``, from ``convergence``), or the
      profile is not smooth (a jump) or found a better fit than the best: no standard
      error or interval can be trusted;
    - practically non-identifiable: the profile interval stays open on a side;
    - identifiable otherwise (the interval is closed)."""
    evals, evecs = curv.eigenvalues, curv.eigenvectors
    lam_max = max(float(evals[-1]), 1e-300)
    null = [j for j in range(len(evals)) if evals[j] < 1e-9 * lam_max]
    out = {}
    for i, f in enumerate(problem.free):
        loads = [abs(evecs[i, j]) for j in null]
        prof = profiles[f.key]
        flat = bool(prof.delta_chi2) and max(prof.delta_chi2) < 1.0
        lo, hi = prof.interval
        edge = None if converged and not f.bounded else at_edge(f, float(z[i]), float(z_start[i]))
        if edge is not None:
            out[f.key] = Verdict(
                AT_BOUND,
                f"{f.key} {edge}: the model cannot reach the data inside the parameter "
                "space (see the misfit of each observation)",
            )
        elif loads and max(loads) > 0.1 and (flat or not profiled):
            top = max(prof.delta_chi2) if prof.delta_chi2 else float("nan")
            out[f.key] = Verdict(
                STRUCTURALLY_NON_IDENTIFIABLE,
                f"Fisher matrix eigenvalue {float(evals[null[0]]):.3g} (vs max {lam_max:.3g}) "
                f"with loading {max(loads):.2f} on {f.key}: the data fix only a combination "
                f"of parameters (profile max Delta chi2 {top:.3g} < 1 over the explored "
                "range); no standard error or interval",
            )
        elif not converged:
            text = f"the fit did not converge ({why or 'see its warnings'}): no standard error or "
            text += "interval can be trusted"
            out[f.key] = Verdict(UNDETERMINED, f"{text}; {prof.note}" if prof.note else text)
        elif prof.note:
            out[f.key] = Verdict(UNDETERMINED, f"{prof.note}: no standard error or interval")
        elif profiled and (lo is None or hi is None):
            side = (
                "both sides" if lo is None and hi is None else ("below" if lo is None else "above")
            )
            out[f.key] = Verdict(
                PRACTICALLY_NON_IDENTIFIABLE,
                f"profile Delta chi2 stays below 3.84 {side} over the explored range "
                f"{f.fmt(prof.values[0])} .. {f.fmt(prof.values[-1])} (and out to a factor "
                "e^3 in z)",
            )
        else:
            out[f.key] = Verdict(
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


def convergence(
    problem: Problem, best: Multistart, curv: Curvature, *, max_steps: int, method: str
) -> tuple[bool, str]:
    """Whether the fit converged, and the sentence that says so or why not. Converged: the
    best start (``optimise.best_start``) ends with a finite objective, a chi^2 still to be
    gained (the Newton decrement) of at most ``DECREMENT_TOL``, and no parameter at a
    bound of its range. Otherwise the reason, the first that applies: no start could be
    solved; a parameter at a bound (the minimum lies outside the parameter space; the
    verdicts say which); a start that ended lower than the best converged one without
    converging; the decrement left after the optimiser (its steps, and whether that was
    its limit) and the polish, with the direction that holds most of it when that is a
    nearly flat one (a Fisher eigenvalue below 1e-6 of the largest)."""
    z = np.asarray(best.z, float)
    if not np.isfinite(best.chi2):
        return False, "no start could be solved: the objective is not finite at any of them"
    edges = [
        f"{f.key} {e}"
        for i, f in enumerate(problem.free)
        if f.bounded and (e := at_edge(f, float(z[i]), float(z[i]))) is not None
    ]
    if edges:
        return False, "; ".join(edges) + ": the minimum lies outside the parameter space"
    dec = best.decrement if best.decrement > 0 else 0.0  # g^T F^+ g >= 0: < 0 is round-off
    if best.converged:
        return True, (
            f"the chi^2 still to be gained (Newton decrement) is {dec:.2g} <= {DECREMENT_TOL:g}"
        )
    what = "Levenberg-Marquardt" if method == "lm" else "Adam"
    limit = " (its limit, max_steps)" if best.steps >= max_steps else ""
    why = (
        f"the chi^2 still to be gained (Newton decrement) is {dec:.3g} > {DECREMENT_TOL:g} "
        f"after {best.steps} {what} steps{limit} and up to {POLISH_STEPS} Gauss-Newton steps"
    )
    if best.lower > 0:
        why = (
            f"start {best.index + 1} of {best.starts} ended {best.lower:.3g} lower in chi^2 than "
            f"the best converged start, and did not converge: {why}"
        )
    lam, vec = curv.eigenvalues, curv.eigenvectors
    if np.isfinite(dec) and lam[-1] > 0:
        keep = lam > 1e-12 * lam[-1]
        share = np.where(keep, (vec.T @ curv.gradient) ** 2 / np.where(keep, lam, 1.0), 0.0)
        j = int(np.argmax(share))
        if lam[j] < 1e-6 * lam[-1]:
            combo = " ".join(
                f"{v:+.3f} {'logit' if f.bounded else 'ln'} {f.key}"
                for v, f in zip(vec[:, j], problem.free, strict=True)
                if abs(v) > 0.05
            )
            why += (
                f", mostly along a nearly flat direction (Fisher eigenvalue {lam[j]:.3g}, "
                f"{lam[j] / lam[-1]:.2g} of the largest): {combo}"
            )
    return False, why


#: A group of data (a scalar observation, or a series channel) whose chi^2 at the best fit
#: is this improbable under the noise model is "not reproduced".
MISFIT_P = 1e-3


@dataclasses.dataclass(frozen=True)
class GroupMisfit:
    """The chi^2 test of one group of data at the best fit: ``chi2`` the sum of its
    whitened residuals squared over its ``n`` fitted data; under the noise model (and the
    linearised fit) chi2 ~ ``scale`` x chi^2_``dof`` (Satterthwaite, see ``group_misfit``);
    ``p`` = P(a draw exceeds chi2); 0 when the group has no residual freedom (the fit
    passes through it whatever the noise) and the model misses it anyway, 1 when it has
    none and is matched."""

    chi2: float
    n: int
    dof: float
    scale: float
    p: float


def group_misfit(
    residuals: np.ndarray, jacobian: np.ndarray, covariance: np.ndarray, rows: np.ndarray
) -> GroupMisfit:
    """The chi^2 test of the data ``rows`` (indices into the whitened ``residuals`` r (m,),
    with ``jacobian`` J (m, k) and the fit's ``covariance`` F^+ (k, k)).

    At a linearised best fit the residuals are r = (I - H) e with e ~ N(0, I) and the hat
    matrix H = J F^+ J^T, so the group's chi^2 = |r_G|^2 is a weighted sum of chi^2_1
    variables, the weights the eigenvalues of A = I - H_GG: mean tr A, variance 2 tr A^2,
    with tr A = n - tr M, tr A^2 = n - 2 tr M + tr M^2, M = F^+ J_G^T J_G (k, k). It is
    approximated by c chi^2_nu with the same mean and variance (Satterthwaite): c =
    tr A^2 / tr A, nu = (tr A)^2 / tr A^2. For n data of small leverage nu -> n, c -> 1
    (chi^2_n); a group that fixes the parameters alone (an exactly determined fit) has
    tr A -> 0: no residual is expected there."""
    from scipy.stats import chi2 as chi2_dist

    rows = np.asarray(rows, int)
    r = np.asarray(residuals, float)[rows]
    Jg = np.asarray(jacobian, float)[rows]
    c2 = float(r @ r)
    n = len(rows)
    M = np.asarray(covariance, float) @ (Jg.T @ Jg)
    t1 = n - float(np.trace(M))
    t2 = n - 2 * float(np.trace(M)) + float(np.trace(M @ M))
    if t1 < 1e-9 * max(n, 1) or t2 <= 0:
        return GroupMisfit(c2, n, 0.0, 1.0, 0.0 if c2 > 1e-6 * max(n, 1) else 1.0)
    scale, dof = t2 / t1, t1**2 / t2
    return GroupMisfit(c2, n, dof, scale, float(chi2_dist.sf(c2 / scale, dof)))
