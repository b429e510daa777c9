"""Exact response of a straight elastic rod with an end mass to a base acceleration.

Non-dimensional (length r, time r/c): u_tt = u_xx on 0 < x < L, u(0, t) = U_b(t),
-u_x(L, t) = lam u_tt(L, t), at rest at t = 0. d'Alembert: u = F(t - x) + G(t + x).
With p(t) = F(t - L) (wave arriving at the head) and q(t) = G(t + L) (reflected wave),
the head condition integrates once to

    lam q' + q = p - lam p',   q = 0 for t <= L,

and the base condition gives p(t) = U_b(t - L) - q(t - 2 L): a delay equation solved
by the method of steps, one interval of length 2 L at a time, with DOP853 at rtol 1e-13.
Independent of the modal code: it shares no function with spinejax.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def straight_rod_step(L: float, lam: float, a: float, t: np.ndarray) -> dict[str, np.ndarray]:
    """Constant base acceleration ``a`` from t = 0. Returns head displacement u(L),
    base force P(0) = -u_x(0), head force P(L) = -u_x(L), mid force P(L/2)."""
    t = np.asarray(t, dtype=float)
    Ub = lambda s: np.where(s > 0, 0.5 * a * s**2, 0.0)  # noqa: E731
    vb = lambda s: np.where(s > 0, a * s, 0.0)  # noqa: E731
    tmax = float(t.max()) + L
    segments = []  # (t_start, t_end, dense q)

    def q_and_qdot(s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        q = np.zeros_like(s)
        qd = np.zeros_like(s)
        for (t0, t1, sol, pfun) in segments:
            m = (s > t0) & (s <= t1)
            if m.any():
                q[m] = sol(s[m])[0]
                p, pd = pfun(s[m])
                qd[m] = (p - lam * pd - q[m]) / lam
        return q, qd

    def make_p(prev_count):
        def pfun(s):
            s = np.atleast_1d(s)
            saved = segments[:prev_count]
            q, qd = _eval(saved, s - 2 * L)
            return Ub(s - L) - q, vb(s - L) - qd
        return pfun

    def _eval(segs, s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        q = np.zeros_like(s)
        qd = np.zeros_like(s)
        for (t0, t1, sol, pfun) in segs:
            m = (s > t0) & (s <= t1)
            if m.any():
                q[m] = sol(s[m])[0]
                p, pd = pfun(s[m])
                qd[m] = (p - lam * pd - q[m]) / lam
        return q, qd

    t0 = L
    while t0 < tmax:
        t1 = t0 + 2 * L
        pfun = make_p(len(segments))
        rhs = lambda s, q, pfun=pfun: [(pfun(s)[0][0] - lam * pfun(s)[1][0] - q[0]) / lam]  # noqa: E731
        q0 = segments[-1][2](t0)[0] if segments else 0.0
        sol = solve_ivp(rhs, (t0, t1), [q0], method="DOP853", rtol=1e-13, atol=1e-16,
                        dense_output=True)
        segments.append((t0, t1, sol.sol, pfun))
        t0 = t1

    def pp(s):  # p and p' at any time (zero before L)
        s = np.atleast_1d(np.asarray(s, dtype=float))
        out_p = np.zeros_like(s)
        out_pd = np.zeros_like(s)
        for (a0, a1, _, pfun) in segments:
            m = (s > a0) & (s <= a1)
            if m.any():
                out_p[m], out_pd[m] = pfun(s[m])
        return out_p, out_pd

    p, pd = pp(t)
    q, qd = q_and_qdot(t)
    _, qd_back = q_and_qdot(t - L)
    _, pd_mid = pp(t + 0.5 * L)
    _, qd_mid = q_and_qdot(t - 0.5 * L)
    return {
        "head_displacement": p + q,
        "base_displacement": Ub(t),
        "base_force": vb(t) - 2 * qd_back,
        "head_force": pd - qd,
        "midspan_force": pd_mid - qd_mid,
    }
