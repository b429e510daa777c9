"""Exact response of a straight elastic rod with an end mass to a base acceleration.

Non-dimensional (length r, time r/c): u_tt = u_xx on 0 < x < L, u(0, t) = U_b(t),
-u_x(L, t) = lam u_tt(L, t), at rest at t = 0. d'Alembert: u = F(t - x) + G(t + x).
With p(t) = F(t - L) (wave arriving at the head) and q(t) = G(t + L) (reflected wave),
the head condition integrates once to

    lam q' + q = p - lam p',   q = 0 for t <= L,

and the base condition gives p(t) = U_b(t - L) - q(t - 2 L): a delay equation solved
by the method of steps, one interval of length 2 L at a time, with DOP853 at rtol 1e-13
(:func:`straight_rod_step`).  :class:`StraightRod` solves the same recursion in closed
form (polynomial x exponential on each interval) and evaluates u, u_t, u_tt and P = -u_x
at any (x, t) arrays, with a fast tabulated P for ODE right-hand sides
(:meth:`StraightRod.force_evaluator`); :func:`straight_rod_exact` gives the outputs of
:func:`straight_rod_step` from it (the two agree to ~1e-10 of the peak over 6 reflections).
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
        for t0, t1, sol, pfun in segments:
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
        for t0, t1, sol, pfun in segs:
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
        sol = solve_ivp(
            rhs, (t0, t1), [q0], method="DOP853", rtol=1e-13, atol=1e-16, dense_output=True
        )
        segments.append((t0, t1, sol.sol, pfun))
        t0 = t1

    def pp(s):  # p and p' at any time (zero before L)
        s = np.atleast_1d(np.asarray(s, dtype=float))
        out_p = np.zeros_like(s)
        out_pd = np.zeros_like(s)
        for a0, a1, _, pfun in segments:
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


# ---------------------------------------------------------------------------
# Closed form (constant a): piecewise polynomial x exponential characteristics
# ---------------------------------------------------------------------------
class StraightRod:
    """Closed-form straight-rod solution for a constant base acceleration ``a`` from t = 0.

    Same problem as :func:`straight_rod_step`, written u(x, t) = p(t - x) + q(t + x - 2 L)
    (p, q here are the head-arrival and reflected waves of the module docstring shifted by L:
    p(tau) = F(tau), q(tau) = G(tau + 2 L); both vanish for tau <= 0).  The base condition
    gives p(tau) = U_b(tau) - q(tau - 2 L), the head condition lam q' + q = p - lam p'.
    On segment k (tau = 2 L k + sigma, 0 <= sigma < 2 L) both are A(sigma) + B(sigma) *
    exp(-sigma/lam) with polynomials A, B (deg A = 2, deg B = k), obtained exactly by the
    method of steps in polynomial arithmetic:

        p_k = a (sigma + 2 L k)**2 / 2 - q_{k-1},
        R_k = p_k - lam p_k'  ->  A_R = A_p - lam A_p',  B_R = 2 B_p - lam B_p',
        q_k:  A_q = sum_n (-lam)**n A_R^(n),  B_q = c_k + (1/lam) int_0^sigma B_R,
        c_k fixed by continuity q_k(0) = q_{k-1}(2 L)  (q_0(0) = 0).

    p, q and their first derivatives are continuous; the second derivatives jump at the
    segment ends (the travelling kinks of P).  Evaluation is vectorised (Horner on padded
    coefficient tables) and cheap enough for use inside an ODE right-hand side.
    Accuracy: rounding only (~1e-15 relative to a*L**2 for u, to a*L for P).
    """

    def __init__(self, L: float, lam: float, a: float, t_max: float):
        self.L, self.lam, self.a = float(L), float(lam), float(a)
        if self.lam < 0:
            raise ValueError("lam must be >= 0")
        P = np.polynomial.Polynomial
        L2 = 2.0 * self.L
        K = int(np.floor(max(float(t_max), 0.0) / L2)) + 2
        lam = self.lam
        segs_p, segs_q = [], []
        Aq_prev, Bq_prev = P([0.0]), P([0.0])
        q_end_prev = 0.0
        for k in range(K):
            Ap = P([0.5 * self.a * (L2 * k) ** 2, self.a * L2 * k, 0.5 * self.a]) - Aq_prev
            Bp = -Bq_prev
            AR = Ap - lam * Ap.deriv()
            Aq, term, fac = P([0.0]), AR, 1.0
            for _ in range(len(AR.coef)):  # sum_n (-lam)^n A_R^(n), terminates
                Aq = Aq + fac * term
                term, fac = term.deriv(), -lam * fac
            if lam > 0:
                BR = 2.0 * Bp - lam * Bp.deriv()
                Bq = BR.integ() / lam
                q0 = q_end_prev if k > 0 else 0.0
                Bq = Bq + (q0 - Aq(0.0) - Bq(0.0))
            else:  # lam = 0: q = p (free end, P(L) = 0)
                Aq, Bq = AR, P([0.0])
            segs_p.append((Ap, Bp))
            segs_q.append((Aq, Bq))
            q_end_prev = Aq(L2) + Bq(L2) * (np.exp(-L2 / lam) if lam > 0 else 0.0)
            Aq_prev, Bq_prev = Aq, Bq
        self.K, self.L2 = K, L2
        self.tau_max = K * L2
        self._segs = {"p": segs_p, "q": segs_q}
        self._tab = {}
        for name, segs in (("p", segs_p), ("q", segs_q)):
            for d in (0, 1, 2):
                A_list, B_list = [], []
                for A, B in segs:
                    # d-th derivative of A + B e, e = exp(-s/lam): A^(d) + B_d e,
                    # B_{d+1} = B_d' - B_d/lam
                    Ad = A.deriv(d) if d else A
                    Bd = B
                    for _ in range(d):
                        Bd = Bd.deriv() - Bd / lam if lam > 0 else P([0.0])
                    A_list.append(Ad.coef)
                    B_list.append(Bd.coef)
                self._tab[(name, d)] = (self._pad(A_list), self._pad(B_list))

    @staticmethod
    def _pad(coefs):
        D = max(len(c) for c in coefs)
        out = np.zeros((len(coefs), D))
        for i, c in enumerate(coefs):
            out[i, : len(c)] = c
        return out

    def wave(self, name: str, d: int, tau):
        """d-th derivative (d = 0, 1, 2) of p (name 'p') or q ('q') at tau (any shape)."""
        tau = np.asarray(tau, dtype=float)
        if np.any(tau > self.tau_max):
            raise ValueError("tau beyond the tabulated range; increase t_max")
        A, B = self._tab[(name, d)]
        k = np.clip(np.floor(tau / self.L2).astype(np.intp), 0, self.K - 1)
        s = tau - self.L2 * k
        Ak, Bk = A[k], B[k]
        va = Ak[..., -1]
        for j in range(A.shape[1] - 2, -1, -1):
            va = va * s + Ak[..., j]
        vb = Bk[..., -1]
        for j in range(B.shape[1] - 2, -1, -1):
            vb = vb * s + Bk[..., j]
        if self.lam > 0:
            va = va + vb * np.exp(-np.maximum(s, 0.0) / self.lam)
        return np.where(tau > 0, va, 0.0)

    def _seg_eval(self, name, d, k, s):
        """d-th derivative of segment k's expression at local sigma s (array)."""
        A, B = self._tab[(name, d)]
        va = np.polynomial.polynomial.polyval(s, A[k])
        if self.lam > 0:
            va = va + np.polynomial.polynomial.polyval(s, B[k]) * np.exp(-s / self.lam)
        return va

    def force_evaluator(self, x, ds_target=0.05):
        """Fast P_rod(x, t) at fixed points x (1-D), for use inside an ODE right-hand side.

        p' and q' are tabulated on a uniform tau grid whose spacing ds = 2 L / M (<=
        ds_target) puts the kinks (tau = 2 L k) on grid nodes; each cell holds the cubic
        Hermite interpolant of the exact values and one-sided slopes (p'', q'' from the
        closed form).  Interpolation error <= ds**4/384 max|p^(5)|; measured at the paper's
        parameters with ds = 0.05: < 1e-15 of a*L for t < 2 L, 1.3e-12 for t < 3 L, 6e-11 by
        t = 8 L (the higher derivatives grow with each reflection).  Returns f(t) giving an
        array shaped like x for scalar t, (len(x), k) for t of shape (k,).
        """
        x = np.asarray(x, dtype=float)
        M = max(1, int(np.ceil(self.L2 / ds_target)))
        ds = self.L2 / M
        tabs = {}
        for name in ("p", "q"):
            c = np.zeros((4, self.K * M + 1))  # cell j: [s_j, s_j + ds], last cell pad
            for k in range(self.K):
                s0 = ds * np.arange(M)
                s1 = s0 + ds
                f0, f1 = self._seg_eval(name, 1, k, s0), self._seg_eval(name, 1, k, s1)
                g0, g1 = self._seg_eval(name, 2, k, s0) * ds, self._seg_eval(name, 2, k, s1) * ds
                sl = slice(k * M, (k + 1) * M)
                c[0, sl] = f0
                c[1, sl] = g0
                c[2, sl] = 3 * (f1 - f0) - 2 * g0 - g1
                c[3, sl] = 2 * (f0 - f1) + g0 + g1
            c[0, -1] = c[0, -2] + c[1, -2] + c[2, -2] + c[3, -2]
            tabs[name] = c
        nmax = self.K * M
        inv = 1.0 / ds

        def interp(c, tau):
            r = np.maximum(tau, 0.0) * inv
            j = np.minimum(r.astype(np.intp), nmax)
            r -= j
            return ((c[3][j] * r + c[2][j]) * r + c[1][j]) * r + c[0][j]

        cp, cq = tabs["p"], tabs["q"]
        tau_max = self.tau_max
        xoff = x - 2 * self.L

        def P(t):
            t = np.asarray(t, dtype=float)
            if np.any(t > tau_max):
                raise ValueError("t beyond the range of the rod solution")
            if t.ndim:
                xx, xo, t = x[:, None], xoff[:, None], t[None, :]
            else:
                xx, xo = x, xoff
            return interp(cp, t - xx) - interp(cq, t + xo)

        return P

    # -- fields (x, t broadcast against each other) --------------------------
    def u(self, x, t):
        return self.wave("p", 0, t - x) + self.wave("q", 0, t + x - 2 * self.L)

    def u_t(self, x, t):
        return self.wave("p", 1, t - x) + self.wave("q", 1, t + x - 2 * self.L)

    def u_tt(self, x, t):
        return self.wave("p", 2, t - x) + self.wave("q", 2, t + x - 2 * self.L)

    def P(self, x, t):
        """Axial force P = -u_x (compression positive)."""
        return self.wave("p", 1, t - x) - self.wave("q", 1, t + x - 2 * self.L)


def straight_rod_exact(L: float, lam: float, a: float, t: np.ndarray) -> dict[str, np.ndarray]:
    """Same outputs as :func:`straight_rod_step`, from the closed form :class:`StraightRod`."""
    t = np.asarray(t, dtype=float)
    rod = StraightRod(L, lam, a, float(t.max()))
    return {
        "head_displacement": rod.u(L, t),
        "base_displacement": np.where(t > 0, 0.5 * a * t**2, 0.0),
        "base_force": rod.P(0.0, t),
        "head_force": rod.P(L, t),
        "midspan_force": rod.P(0.5 * L, t),
    }
