"""The baseline a user would otherwise write: the same modal equations with a NumPy
right-hand side, integrated by scipy.integrate.solve_ivp.

The modal matrices come from ``spinejax.assemble`` (so both sides integrate the identical
ODE); only the right-hand side and the integrator differ.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

import spinejax as sj


def numpy_system(props, n_axial, n_bending, supports="pinned"):
    """(rhs(t, state, a), initial state, modal arrays): undamped, a = base acceleration
    (non-dimensional); the state is laid out as spinejax's flat state."""
    m = sj.assemble(props, sj.ModelConfig(n_axial=n_axial, n_bending=n_bending, supports=supports))
    M = {k: np.asarray(getattr(m, k)) for k in ("b", "k", "m", "wq", "dphi", "kb", "Yrest", "dy0")}
    L, lam = float(m.L), float(m.lam)
    M["dpsi"] = np.asarray(m.dpsi_xi) / L  # d psi / dx at the quadrature points
    na, nb = n_axial, n_bending

    def rhs(t, s, a):
        W, Wd, Y, Yd = (
            s[:na],
            s[na : 2 * na],
            s[2 * na : 2 * na + nb],
            s[2 * na + nb : 2 * na + 2 * nb],
        )
        vb = s[-3]
        dy = M["dpsi"] @ Y
        f = 0.5 * (dy**2 - M["dy0"] ** 2)
        P = -(M["dphi"] @ W + f)
        Wdd = (-a * M["b"] - M["k"] * W - M["dphi"].T @ (M["wq"] * f)) / M["m"]
        Ydd = (-M["kb"] * (Y - M["Yrest"]) + M["dpsi"].T @ (M["wq"] * P * dy)) / L
        P0 = a * (L + lam) + M["b"] @ Wdd
        return np.concatenate([Wd, Wdd, Yd, Ydd, [a, vb, P0 * vb]])

    y0 = np.concatenate([np.zeros(2 * na), M["Yrest"], np.zeros(nb + 3)])
    return rhs, y0, M


def solve_numpy(
    props, gz, t_end_s, n_axial, n_bending, *, method="RK45", rtol=1e-8, atol=1e-10, n_save=401
):
    """Mid-span deflection [m] and fibre-stress-free state at the save times, and nfev."""
    rhs, y0, M = numpy_system(props, n_axial, n_bending)
    T = float(props.time_unit)
    a = gz * sj.G0 / float(props.accel_unit)
    ts = np.linspace(0.0, t_end_s, n_save) / T
    sol = solve_ivp(
        rhs, (0.0, ts[-1]), y0, method=method, rtol=rtol, atol=atol, t_eval=ts, args=(a,)
    )
    Y = sol.y[2 * n_axial : 2 * n_axial + n_bending]
    # the pinned modes sqrt(2) sin(j pi x / L) at mid-span
    psi_mid = np.sqrt(2.0) * np.sin(np.arange(1, n_bending + 1) * np.pi * 0.5)
    defl = (psi_mid @ (Y - M["Yrest"][:, None])) * float(props.r)
    return defl, sol.nfev
