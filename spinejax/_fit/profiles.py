"""Profile likelihoods and their 95 % intervals, located to a stated tolerance.

The profile of parameter i is chi2_p(z_i) = min over the others of chi^2, and its 95 %
interval is where Delta chi2_p = chi2_p - chi2_min reaches 3.84 (the chi^2_1 quantile; the
likelihood-ratio interval of Venzon and Moolgavkar, Appl. Stat. 37, 1988). The grid (for the
figure, and to bracket each side) is one batch of held fits; then each crossing is found by
regula falsi with the Illinois modification on the signed root q = sqrt(Delta chi2_p), which
is exactly linear in z_i for a linear-Gaussian problem (the first interpolation is exact
there) and nearly so close to it, to |q - 1.96| < ``Q_TOL``. Every held fit goes through
``solve_batch``: the same compiled program as the multistart.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .optimise import solve_batch
from .residuals import Residuals

CHI2_95_1DOF = 3.841458820694124
Z_95 = 1.959963984540054
#: Tolerance on the signed root at a located crossing: |sqrt(Delta chi2) - 1.96| < Q_TOL,
#: i.e. the interval end within 1e-4 standard errors for a near-quadratic profile.
Q_TOL = 1e-4
#: The farthest a profile is followed from the estimate in z (log or logit units): e^3 = 20x.
T_MAX = 3.0
#: A grid step of the signed root larger than this (and than JUMP_RATIO x the median step)
#: is a jump: the profile is not smooth there.
JUMP_STEP = 1.0
JUMP_RATIO = 4.0


@dataclasses.dataclass(frozen=True)
class Crossings:
    """Per side of a profile: ``t`` [z units] the distance from the estimate to where Delta
    chi2 = 3.84 (nan when not found); ``status`` 'closed' (located to ``Q_TOL``), 'open'
    (Delta chi2 < 3.84 out to ``T_MAX``), 'jump' (Delta chi2 jumps across 3.84: the
    crossing is a discontinuity, ``t`` is where) or 'unresolved' (not located within the
    iterations; ``t`` the last estimate); ``q_min`` the smallest signed root seen below 0
    (a held fit better than the best fit: the fit was not at its minimum)."""

    t: np.ndarray
    status: np.ndarray
    below_min: np.ndarray


def locate_crossings(
    res: Residuals,
    z_hat: np.ndarray,
    held: np.ndarray,
    sign: np.ndarray,
    chi2_min: np.ndarray,
    *,
    t_lo: np.ndarray,
    q_lo: np.ndarray,
    t_hi: np.ndarray,
    q_hi: np.ndarray,
    first: np.ndarray | None = None,
    data: np.ndarray | None = None,
    chunk: int,
    max_steps: int,
    iterations: int = 12,
) -> Crossings:
    """Locate, for S profile sides at once, the distance t > 0 along ``sign`` (+-1) of
    component ``held`` from ``z_hat`` (S, k) where the profile's signed root q(t) =
    sqrt(chi2_p - chi2_min) reaches 1.96. Known points: (``t_lo``, ``q_lo``) below 1.96
    and (``t_hi``, ``q_hi``) above (``t_hi`` = inf when none yet: then extrapolate
    q = a t from the lower point, growing at least 1.5x, capped at ``T_MAX``; ``first``
    (S,), e.g. 1.96 Wald standard errors, is the first try of a side without a bracket).
    ``data`` (S, n) per side (default the problem's). Each iteration is one ``solve_batch``
    of the sides still active."""
    S = len(held)
    t_lo, q_lo = np.array(t_lo, float), np.array(q_lo, float)
    t_hi, q_hi = np.array(t_hi, float), np.array(q_hi, float)
    t_out = np.full(S, np.nan)
    status = np.full(S, "unresolved", dtype=object)
    below = np.zeros(S, bool)
    active = np.ones(S, bool)
    last_end = np.zeros(S, int)  # which end the previous update replaced: -1 lo, +1 hi
    f_lo, f_hi = q_lo - Z_95, q_hi - Z_95  # Illinois-weighted values
    for it in range(iterations):
        if not active.any():
            break
        br = np.isfinite(t_hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            falsi = t_lo - f_lo * (t_hi - t_lo) / (f_hi - f_lo)
            grow = np.where(q_lo > 0.05, t_lo * Z_95 / q_lo, 4.0 * t_lo)
        grow = np.minimum(np.maximum(grow, 1.5 * t_lo), T_MAX)
        t_new = np.where(br, falsi, grow)
        if first is not None and it == 0:
            t_new = np.where(br, t_new, np.minimum(first, T_MAX))
        bad = ~(np.isfinite(t_new) & (t_new > 0))
        t_new = np.where(bad, 0.5 * (t_lo + np.minimum(t_hi, T_MAX)), t_new)
        idx = np.flatnonzero(active)
        zs = np.asarray(z_hat)[idx]
        hv = zs[np.arange(len(idx)), held[idx]] + sign[idx] * t_new[idx]
        out = solve_batch(
            res,
            zs,
            held=held[idx],
            held_value=hv,
            data=None if data is None else np.asarray(data)[idx],
            chunk=chunk,
            max_steps=max_steps,
        )
        dchi = out.chi2 - chi2_min[idx]
        below[idx] |= dchi < -1e-6 * np.maximum(1.0, chi2_min[idx])
        q = np.sqrt(np.maximum(dchi, 0.0))
        q = np.where(np.isfinite(q), q, np.inf)  # a failed held solve: far outside
        for j, s in enumerate(idx):
            tn, qn = t_new[s], q[j]
            if abs(qn - Z_95) < Q_TOL:
                t_out[s], status[s], active[s] = tn, "closed", False
            elif qn < Z_95:
                if tn >= T_MAX and not br[s]:
                    status[s], active[s] = "open", False
                    continue
                t_lo[s], q_lo[s], f_lo[s] = tn, qn, qn - Z_95
                if last_end[s] == -1 and br[s]:
                    f_hi[s] /= 2  # Illinois: the same end twice, halve the other's weight
                last_end[s] = -1
            else:
                t_hi[s], q_hi[s], f_hi[s] = tn, qn, qn - Z_95
                if last_end[s] == +1:
                    f_lo[s] /= 2
                last_end[s] = +1
            if active[s] and np.isfinite(t_hi[s]) and _jump(t_lo[s], q_lo[s], t_hi[s], q_hi[s]):
                t_out[s], status[s], active[s] = t_hi[s], "jump", False
    for s in np.flatnonzero(active & np.isfinite(t_hi)):
        if _jump(t_lo[s], q_lo[s], t_hi[s], q_hi[s], ratio=1e2):
            t_out[s], status[s], active[s] = t_hi[s], "jump", False
    rest = active & np.isfinite(t_hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_out[rest] = (t_lo - (q_lo - Z_95) * (t_hi - t_lo) / (q_hi - q_lo))[rest]
    return Crossings(t=t_out, status=status, below_min=below)


def _jump(t_lo: float, q_lo: float, t_hi: float, q_hi: float, ratio: float = 1e3) -> bool:
    """Whether a bracket has closed on a jump of q across 1.96: its secant slope is
    ``ratio`` times the mean slope 1.96 / t_hi a smooth profile has out to there."""
    width = t_hi - t_lo
    return width <= 0 or (q_hi - q_lo) * t_hi > ratio * Z_95 * width


@dataclasses.dataclass(frozen=True)
class ProfileScan:
    """The profiles of all k parameters: ``grid`` (k, n) the held values in z;
    ``delta_chi2`` (k, n); ``lower``, ``upper`` (k,) the interval ends in z (nan: not
    found); ``status`` (k, 2) per side ('closed', 'open', 'jump', 'unresolved');
    ``notes`` (k,) what a reader must know (a jump on the grid, a held fit better than the
    best: the fit was not at its minimum), '' when nothing."""

    grid: np.ndarray
    delta_chi2: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    status: np.ndarray
    notes: tuple[str, ...]


def _grid_jump(q: np.ndarray, c: int) -> tuple[int, int] | None:
    """The grid interval (j, j +- 1) where the signed root jumps, walking out from ``c``."""
    for step in (-1, 1):
        idx = np.arange(c, -1, -1) if step < 0 else np.arange(c, len(q))
        d = np.diff(q[idx])
        if len(d) >= 2:
            med = np.median(np.abs(d))
            big = np.flatnonzero((np.abs(d) > JUMP_STEP) & (np.abs(d) > JUMP_RATIO * med))
            if big.size:
                return int(idx[big[0]]), int(idx[big[0] + 1])
    return None


def profile_scan(
    res: Residuals,
    z: np.ndarray,
    se_z: np.ndarray,
    chi2_min: float,
    *,
    n: int,
    chunk: int,
    max_steps: int,
) -> ProfileScan:
    """Profile every parameter of the best fit ``z`` (k,): a grid of ``n`` held values
    (odd n puts one on the estimate) over +-4 standard errors ``se_z`` in z (at least
    1e-4, at most ``T_MAX``), the others re-optimised from ``z``; then each interval end
    located by ``locate_crossings`` from the grid's bracket."""
    z = np.asarray(z, float)
    k = z.size
    half = np.where(np.isfinite(se_z), np.clip(4.0 * np.asarray(se_z), 1e-4, T_MAX), T_MAX)
    grid = z[:, None] + half[:, None] * np.linspace(-1.0, 1.0, n)[None, :]
    held = np.repeat(np.arange(k), n)
    out = solve_batch(
        res,
        np.repeat(z[None], k * n, 0),
        held=held,
        held_value=grid.ravel(),
        chunk=chunk,
        max_steps=max_steps,
    )
    raw = out.chi2.reshape(k, n) - chi2_min
    dchi = np.maximum(raw, 0.0)
    q = np.sqrt(dchi)
    # per side: the first grid point outward at or above 3.84 brackets the crossing
    sides = [(i, s) for i in range(k) for s in (-1, 1)]
    t_lo, q_lo, t_hi, q_hi = (np.zeros(2 * k) for _ in range(4))
    notes = [""] * k
    for j, (i, s) in enumerate(sides):
        dist = s * (grid[i] - z[i])
        order = [m for m in np.argsort(dist) if dist[m] > 0]
        t_lo[j], q_lo[j], t_hi[j], q_hi[j] = 0.0, 0.0, np.inf, np.nan
        for m in order:
            if q[i, m] >= Z_95:
                t_hi[j], q_hi[j] = dist[m], q[i, m]
                break
            t_lo[j], q_lo[j] = dist[m], q[i, m]
    cr = locate_crossings(
        res,
        np.repeat(z[None], 2 * k, 0),
        np.repeat(np.arange(k), 2),
        np.tile([-1.0, 1.0], k),
        np.full(2 * k, chi2_min),
        t_lo=t_lo,
        q_lo=q_lo,
        t_hi=t_hi,
        q_hi=q_hi,
        chunk=chunk,
        max_steps=max_steps,
    )
    lower = z - cr.t[0::2]
    upper = z + cr.t[1::2]
    status = cr.status.reshape(k, 2)
    for i in range(k):
        msg = []
        c = int(np.argmin(np.abs(grid[i] - z[i])))
        jump = _grid_jump(np.where(grid[i] < z[i], -q[i], q[i]), c)
        if jump is not None:
            a, b = sorted(jump)
            msg.append(
                f"the profile is not smooth: Delta chi2 jumps from {dchi[i, a]:.3g} to "
                f"{dchi[i, b]:.3g} between neighbouring grid points (a non-smooth observable, "
                "e.g. the dominant mode switching)"
            )
        if "jump" in status[i]:
            msg.append("Delta chi2 jumps across 3.84 at an interval end")
        if raw[i].min() < -1e-6 * max(1.0, chi2_min) or cr.below_min[2 * i : 2 * i + 2].any():
            msg.append(
                f"a held fit reached Delta chi2 = {raw[i].min():.3g} < 0: the best fit is not "
                "the minimum"
            )
        if "unresolved" in status[i]:
            msg.append("an interval end was not located within the iterations")
        notes[i] = "; ".join(msg)
    return ProfileScan(
        grid=grid,
        delta_chi2=dchi,
        lower=np.where(np.isin(status[:, 0], ("closed", "jump", "unresolved")), lower, np.nan),
        upper=np.where(np.isin(status[:, 1], ("closed", "jump", "unresolved")), upper, np.nan),
        status=status,
        notes=tuple(notes),
    )
