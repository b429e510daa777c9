"""Independent finite-difference (method-of-lines) reference solver.

Curved elastic column 0 <= x <= L (non-dimensional: EI = 1, mass/length = 1,
EA = 1), lateral deflection y(x, t), axial displacement u(x, t) (inertial
frame), stress-free shape y0(x):

    (1) y'''' + (P y')' + y_tt = y0''''
    (2) -P' = u_tt
    (3) P = -(u' + 0.5*((y')**2 - (y0')**2))          (P > 0: compression)
    (4) u(0,t) = U_b(t), U_b'' = a(t), U_b(0) = U_b'(0) = 0;  P(L,t) = lam*u_tt(L,t)
        y(0,t) = y(L,t) = 0 and y'' = 0 (pinned) or y' = 0 (clamped) at both ends
        u = u_t = y_t = 0, y = y0 at t = 0.
    y0 = Y0*sin(pi x/L) (pinned) or Y0*sin(pi x/L)**2 (clamped).

Scheme
------
Uniform grid x_i = i*h, h = L/N, i = 0..N (N even).

* Axial: the unknown is w = u - U_b (base frame, w_0 = 0), stored at nodes
  1..N.  Strain and force live on the staggered midpoints x_{i+1/2}:
      eps_{i+1/2} = (w_{i+1}-w_i)/h + 0.5*(s_{i+1/2}**2 - s0_{i+1/2}**2),
      s_{i+1/2} = (y_{i+1}-y_i)/h,   P = -eps.
  Interior nodes (lumped mass h):       h*u_tt_i = eps_{i+1/2} - eps_{i-1/2}
  Head node (half cell + end mass):     (lam + h/2)*u_tt_N = P_{N-1/2}
  with u_tt = w_tt + a(t).
* Bending: y at nodes, y_0 = y_N = 0, unknowns y_1..y_{N-1} (mass h).
  With z = y - y0 the nodal curvature change
      kappa_i = (z_{i+1} - 2 z_i + z_{i-1})/h**2
  uses the ghost rule z_{-1} = -z_1 (pinned, gives kappa_0 = 0) or
  z_{-1} = +z_1 (clamped, gives kappa_0 = 2 z_1/h**2), same at x = L.
  The fourth difference is D4 z_j = (kappa_{j+1} - 2 kappa_j + kappa_{j-1})/h**2
  (identical to the standard 5-point stencil with those ghosts), and
      y_tt_j = -D4 z_j - [P_{j+1/2} s_{j+1/2} - P_{j-1/2} s_{j-1/2}]/h.
* The semi-discrete system is exactly the Euler-Lagrange system of the
  discrete Lagrangian with lumped masses and the discrete energy
      E = 0.5*(h/2)*U_b'**2 + 0.5*sum_{i=1}^{N-1} h*u_t_i**2
          + 0.5*(lam + h/2)*u_t_N**2 + 0.5*sum_{j=1}^{N-1} h*y_t_j**2
          + 0.5*sum_{cells} h*eps**2 + 0.5*h*trapz_{i=0..N}(kappa_i**2),
  so that dE/dt = F_b * U_b' exactly (semi-discretely), where the base force
      F_b = (h/2)*a + sum_{i=1}^{N-1} h*u_tt_i + (lam + h/2)*u_tt_N
          = P_{1/2} + (h/2)*a        (momentum balance with the lumped masses).
  All spatial approximations are second order, O(h**2) (central differences,
  staggered strain, ghost-point BCs of second order, trapezoidal lumping).
* Time: method of lines with scipy.integrate.solve_ivp (DOP853 by default,
  rtol 1e-10).  Extra ODE states U_b, U_b' and the base work
  W = int_0^t F_b U_b' ds are integrated along.  The explicit step is limited
  by the bending stiffness (omega_max ~ 4/h**2), which is affordable for
  N <= 256.  Method "Radau"/"BDF" is supported too (a sparse Jacobian
  sparsity pattern is passed).

Outputs (at t_save): see fd_solve.  "midspan_force" is the average of the two
staggered forces adjacent to mid-span, which is *identical* to the momentum
balance of the upper half with the lumped masses,
P(L/2) = (h/2)u_tt_{N/2} + sum_{i>N/2} h u_tt_i + lam*u_tt_N.
"max_slope" is the maximum of |s_{i+1/2}| over the cell midpoints.

Split mode (split=True, constant a only)
----------------------------------------
The onset of a constant base acceleration sends kinks in P (jumps in u_tt)
along the rod; dispersed by the discrete wave equation they limit the
pointwise force error of the scheme above to ~h^0.5.  With split=True
    u = u_rod + w,
u_rod the EXACT straight-rod solution (Y0 = 0 problem: u_rod_tt = u_rod'',
u_rod(0,t) = U_b, -u_rod'(L) = lam u_rod_tt(L), rest at t = 0; closed form of
exact_rod.StraightRod), which carries all the base forcing and the kinks.
The remainder obeys, with f = 0.5*((y')**2 - (y0')**2) and Ptilde = -(w' + f),
    w_tt = -Ptilde',  w(0,t) = 0,  Ptilde(L,t) = lam w_tt(L,t),  rest at t = 0,
discretised exactly like the axial problem above (state w at nodes 1..N, no
frame acceleration: eps_{i+1/2} = (w_{i+1}-w_i)/h + f_{i+1/2},
h w_tt_i = eps_{i+1/2} - eps_{i-1/2}, (lam + h/2) w_tt_N = -eps_{N-1/2}).
The bending equation uses the full force at the staggered points,
    P_{i+1/2} = P_rod(x_{i+1/2}, t) - eps_{i+1/2},
P_rod = -u_rod' from a cubic-Hermite table of the closed form (<~1e-12 of
a*L).  P_rod(x_{i+1/2}, t) is only C^0 in t (kink when a front crosses the
point), so the integration restarts (carrying the step size) at every such
crossing time (kink_times).  Outputs: base_force = P_rod(0,t) + Ptilde_{1/2}
(w_tt(0) = 0, so this is the lumped momentum balance of w), head_force =
P_rod(L,t) + lam w_tt_N, midspan_force = P_rod(L/2,t) + mean of the two
Ptilde adjacent to L/2, head_displacement = u_rod(L,t) + w_N.  energy uses
the same quadrature with u_t = u_rod_t + w_t and the full strain at the
staggered points; it is no longer an exact invariant of the semi-discrete
system: |E - W|/max W = 5e-5, 1.2e-5, 3e-6, 8e-7 at N = 64..512 (O(h^2)).
For Y0 = 0, f = 0 and w stays exactly 0: the outputs are the exact rod.

Measured on the 20 G pinned paper case (L = 34.156, lam = 0.33 L, Y0 =
3.795, a = 0.0020933, t <= 105.82), pointwise max differences between
successive grids as fractions of the peak (N = 64-128, 128-256, 256-512,
512-1024):
    base_force     9.3e-3 3.8e-3 1.7e-3 7.9e-4   (unsplit: 9.0e-3 6.2e-3 4.7e-3)
    midspan_force  7.3e-3 3.1e-3 1.8e-3 7.9e-4   (unsplit: 7.1e-3 4.2e-3 3.0e-3)
    head_force     1.2e-2 5.3e-3 5.9e-3 3.3e-3   (unsplit: 1.5e-2 1.1e-2 8.2e-3)
i.e. ~h^1.1-1.3 instead of ~h^0.5.  The remaining error is local to the
fronts: the nonlinear coupling (y answers the kink in P_rod with a jump in
its fourth derivative, hence in f''') gives Ptilde a jump in its second
derivative that travels with the fronts and grows along them, again
dispersed by the discrete wave equation; worst where a front meets the
mass-loaded head.

axial_refine = r > 1 (split only) puts w on a grid r times finer (Nw = rN
cells, h_w = h/r, head mass lam + h_w/2) at little cost (the time step stays
limited by the bending stiffness).  Slopes at the fine staggered points come
from the interpolating cubic spline S of the nodal y (natural end conditions
for pinned, S' = 0 for clamped; slopes(), also applied to y0 so that f = 0
at rest), and the y-equation uses its exact transpose,
    h y_tt = -h D4 z + S^T(h_w P s),
so the a = 0 system is again exactly Lagrangian.  With r = 4 the base and
mid-span forces converge at ~h^2 (successive differences 7.3e-3, 2.0e-3,
4.8e-4 for N = 64..512, base; 5.8e-3, 1.6e-3, 3.6e-4 mid-span), N = 256 being
~5e-4 of the peak from N = 512, r = 8; the head force stays ~h^1 (2.2e-3
between N = 256 and 512).
"""

from __future__ import annotations

import os
import sys

import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK23, RK45, Radau, solve_ivp
from scipy.linalg import lapack
from scipy.sparse import lil_matrix

try:  # sibling module (closed-form straight rod), shares nothing with spinejax
    from exact_rod import StraightRod
except ImportError:  # pragma: no cover - imported from elsewhere
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from exact_rod import StraightRod

__all__ = ["fd_solve", "make_system"]


def _accel_fun(a):
    if callable(a):
        return a
    a_const = float(a)
    return lambda t: a_const


class _System:
    """Semi-discrete system; state layout
    [y_1..y_{N-1}, w_1..w_Nw, vy_1..vy_{N-1}, vw_1..vw_Nw, U_b, V_b, W]
    with Nw = N (Nw = r*N for split=True, axial_refine=r)."""

    def __init__(
        self, L, lam, Y0, a, supports="pinned", n_cells=128, split=False, t_max=None, axial_refine=1
    ):
        if supports not in ("pinned", "clamped"):
            raise ValueError("supports must be 'pinned' or 'clamped'")
        N = int(n_cells)
        if N < 4 or N % 2:
            raise ValueError("n_cells must be even and >= 4")
        r = int(axial_refine)
        if r < 1 or r != axial_refine:
            raise ValueError("axial_refine must be a positive integer")
        if r > 1 and not split:
            raise ValueError("axial_refine > 1 needs split=True")
        self.L, self.lam, self.Y0 = float(L), float(lam), float(Y0)
        self.N, self.h = N, self.L / N
        self.r, self.Nw, self.hw = r, N * r, self.L / (N * r)
        self.supports = supports
        self.clamped = supports == "clamped"
        self.afun = _accel_fun(a)
        x = np.linspace(0.0, self.L, N + 1)
        self.x = x
        self.xw = np.linspace(0.0, self.L, self.Nw + 1)  # axial (w) nodes
        self.xm = 0.5 * (self.xw[1:] + self.xw[:-1])  # staggered points x_{i+1/2}
        if self.clamped:
            y0 = self.Y0 * np.sin(np.pi * x / self.L) ** 2
        else:
            y0 = self.Y0 * np.sin(np.pi * x / self.L)
        y0[0] = y0[-1] = 0.0
        self.y0 = y0
        if r > 1:
            self._setup_spline()
        self.s0sq = self.slopes(y0) ** 2
        ny, nw = N - 1, self.Nw
        self.sl_y = slice(0, ny)
        self.sl_w = slice(ny, ny + nw)
        self.sl_vy = slice(ny + nw, 2 * ny + nw)
        self.sl_vw = slice(2 * ny + nw, 2 * ny + 2 * nw)
        self.iUb, self.iVb, self.iW = 2 * (ny + nw), 2 * (ny + nw) + 1, 2 * (ny + nw) + 2
        self.n_state = 2 * (ny + nw) + 3
        self.m_head = self.lam + 0.5 * self.hw
        self.split = bool(split)
        self.rod = None
        if self.split:
            if callable(a):
                raise NotImplementedError("split=True supports a constant acceleration only")
            if t_max is None:
                raise ValueError("split=True needs t_max (range of the exact rod solution)")
            self.rod = StraightRod(self.L, self.lam, float(a), float(t_max))
            # fast (tabulated cubic Hermite) P_rod at [x=0, staggered points]
            self._rod_force = self.rod.force_evaluator(np.concatenate([[0.0], self.xm]))

    # -- slope operator (bending nodes -> axial staggered points) ---------
    def _setup_spline(self):
        """Cubic-spline slope operator for axial_refine r > 1: s = S'(x_{i+1/2}) on the
        fine staggered points, S the interpolating cubic spline of the nodal y with the
        support's end condition (natural S'' = 0: pinned; S' = 0: clamped).  With the
        moments m = S'' at the nodes, T m = D y (T SPD tridiagonal, LAPACK pttrf/pttrs)
        and, in cell j at theta = (x - x_j)/h,
            S' = (y_{j+1} - y_j)/h + h*[m_j (1/6 - (1-theta)**2/2) + m_{j+1} (theta**2/2 - 1/6)].
        """
        N, h, r = self.N, self.h, self.r
        th = (np.arange(r) + 0.5) / r
        self._sa = 1.0 / 6.0 - 0.5 * (1.0 - th) ** 2  # weight of m_j in cell j
        self._sb = 0.5 * th**2 - 1.0 / 6.0  # weight of m_{j+1}
        n = N + 1 if self.clamped else N - 1  # unknown moments
        diag = np.full(n, 2.0 * h / 3.0)
        if self.clamped:
            diag[0] = diag[-1] = h / 3.0
        d, e, info = lapack.dpttrf(diag, np.full(n - 1, h / 6.0))
        if info:
            raise RuntimeError("spline matrix factorisation failed")
        self._Td, self._Te = d, e

    def _Tsolve(self, b):
        x, info = lapack.dpttrs(self._Td, self._Te, b)
        if info:
            raise RuntimeError("spline solve failed")
        return x

    def _moments(self, y):
        """S'' at the nodes (N+1, ...) from nodal y."""
        h, N = self.h, self.N
        m = np.zeros(y.shape)
        d2 = (y[2:] - 2.0 * y[1:N] + y[: N - 1]) / h
        if self.clamped:
            b = np.concatenate([((y[1] - y[0]) / h)[None], d2, ((y[N - 1] - y[N]) / h)[None]])
            m[:] = self._Tsolve(b)
        else:
            m[1:N] = self._Tsolve(d2)
        return m

    def _moments_T(self, mu):
        """Transpose of :meth:`_moments`: (N+1, ...) -> nodal (N+1, ...)."""
        h, N = self.h, self.N
        g = np.zeros(mu.shape)
        if self.clamped:
            lam = self._Tsolve(mu)
            li = lam[1:N] / h
            g[0] -= lam[0] / h
            g[1] += lam[0] / h
            g[N - 1] += lam[N] / h
            g[N] -= lam[N] / h
        else:
            li = self._Tsolve(mu[1:N]) / h
        g[: N - 1] += li
        g[1:N] -= 2.0 * li
        g[2:] += li
        return g

    def slopes(self, y):
        """Slopes at the axial staggered points from nodal y (N+1, ...)."""
        h = self.h
        dy = np.diff(y, axis=0) / h
        if self.r == 1:
            return dy
        extra = y.shape[1:]
        m = self._moments(y)
        sh = (1, self.r) + (1,) * len(extra)
        s = dy[:, None] + h * (
            m[:-1, None] * self._sa.reshape(sh) + m[1:, None] * self._sb.reshape(sh)
        )
        return s.reshape((self.Nw,) + extra)

    def slopes_T(self, v):
        """Transpose of :meth:`slopes`: (Nw, ...) -> nodal (N+1, ...)."""
        N, h = self.N, self.h
        extra = v.shape[1:]
        g = np.zeros((N + 1,) + extra)
        if self.r == 1:
            g[:N] -= v / h
            g[1:] += v / h
            return g
        vv = v.reshape((N, self.r) + extra)
        c = vv.sum(axis=1) / h
        g[:N] -= c
        g[1:] += c
        mu = np.zeros((N + 1,) + extra)
        mu[:N] += h * np.tensordot(self._sa, vv, axes=([0], [1]))
        mu[1:] += h * np.tensordot(self._sb, vv, axes=([0], [1]))
        return g + self._moments_T(mu)

    def kink_times(self, t_end):
        """Times in (0, t_end) at which the RHS's P_rod(x, t) (x = 0 and the staggered
        points) has a kink: t = x + 2 L k (wave p) and t = 2 L (k + 1) - x (wave q)."""
        xs = np.concatenate([[0.0], self.xm])
        L2 = 2.0 * self.L
        K = int(np.ceil(t_end / L2)) + 1
        k = np.arange(K)[:, None]
        tk = np.concatenate([(xs[None, :] + L2 * k).ravel(), (L2 * (k + 1) - xs[None, :]).ravel()])
        tk = np.unique(tk[(tk > 0) & (tk < t_end)])
        if tk.size:  # merge (near-)coincident times
            keep = np.concatenate([[True], np.diff(tk) > 1e-9 * max(1.0, t_end)])
            tk = tk[keep]
        return tk

    def rod_force(self, t):
        """Exact straight-rod force (P_rod(0, t), P_rod(x_{i+1/2}, t)): shapes () and (Nw,)
        for a scalar t, (k,) and (Nw, k) for t of shape (k,)."""
        P = self._rod_force(t)
        return P[0], P[1:]

    # -- kinematics -------------------------------------------------------
    def fields(self, q):
        """Nodal y (0..N), w (0..Nw), staggered slope s and strain eps (Nw),
        kappa (0..N).  q may be (n_state,) or (n_state, k)."""
        h, N, Nw = self.h, self.N, self.Nw
        extra = q.shape[1:]
        y = np.zeros((N + 1,) + extra)
        y[1:N] = q[self.sl_y]
        w = np.zeros((Nw + 1,) + extra)
        w[1:] = q[self.sl_w]
        s = self.slopes(y)
        s0sq = self.s0sq.reshape((Nw,) + (1,) * len(extra))
        eps = np.diff(w, axis=0) / self.hw + 0.5 * (s * s - s0sq)
        z = y - self.y0.reshape((N + 1,) + (1,) * len(extra))
        kap = np.zeros((N + 1,) + extra)
        kap[1:N] = (z[2:] - 2.0 * z[1:N] + z[: N - 1]) / h**2
        if self.clamped:
            kap[0] = 2.0 * z[1] / h**2
            kap[N] = 2.0 * z[N - 1] / h**2
        return y, w, s, eps, kap

    # -- right-hand side --------------------------------------------------
    def rhs(self, t, q):
        h, N, Nw, hw = self.h, self.N, self.Nw, self.hw
        at = self.afun(t)
        y, w, s, eps, kap = self.fields(q)
        dq = np.empty_like(q)
        d4z = (kap[2:] - 2.0 * kap[1:N] + kap[: N - 1]) / h**2
        if self.split:
            # eps is the remainder strain w' + f; the full force adds the exact rod force.
            Prod0, Prod = self.rod_force(t)
            if q.ndim == 2:
                Prod = Prod[:, None]
            Ps = (Prod - eps) * s
            a_frame = 0.0  # w is the remainder, no frame acceleration
            Fb = Prod0 - eps[0]
        else:
            Ps = -eps * s
            a_frame = at
            Fb = -eps[0] + 0.5 * h * at
        if self.r == 1:
            ytt = -d4z - np.diff(Ps, axis=0) / h
        else:  # h y_tt = -h D4 z + S^T (hw P s): transpose of the slope operator
            ytt = -d4z + (hw / h) * self.slopes_T(Ps)[1:N]
        utt_int = np.diff(eps, axis=0) / hw
        utt_N = -eps[Nw - 1] / self.m_head
        dq[self.sl_y] = q[self.sl_vy]
        dq[self.sl_w] = q[self.sl_vw]
        dq[self.sl_vy] = ytt
        vw_dot = np.empty((Nw,) + q.shape[1:])
        vw_dot[: Nw - 1] = utt_int - a_frame
        vw_dot[Nw - 1] = utt_N - a_frame
        dq[self.sl_vw] = vw_dot
        dq[self.iUb] = q[self.iVb]
        dq[self.iVb] = at
        dq[self.iW] = Fb * q[self.iVb]
        return dq

    def jac_sparsity(self):
        """Sparsity pattern of the Jacobian (for implicit methods; axial_refine = 1)."""
        if self.r != 1:
            raise NotImplementedError("implicit methods need axial_refine = 1")
        N, n = self.N, self.n_state
        S = lil_matrix((n, n), dtype=np.int8)
        iy = lambda j: self.sl_y.start + j - 1  # y_j, j=1..N-1
        iw = lambda i: self.sl_w.start + i - 1  # w_i, i=1..N
        ivy = lambda j: self.sl_vy.start + j - 1
        ivw = lambda i: self.sl_vw.start + i - 1
        for j in range(1, N):
            S[iy(j), ivy(j)] = 1
            for k in range(j - 2, j + 3):
                if 1 <= k <= N - 1:
                    S[ivy(j), iy(k)] = 1
            for k in range(j - 1, j + 2):
                if 1 <= k <= N:
                    S[ivy(j), iw(k)] = 1
        for i in range(1, N + 1):
            S[iw(i), ivw(i)] = 1
            for k in range(i - 1, i + 2):
                if 1 <= k <= N:
                    S[ivw(i), iw(k)] = 1
                if 1 <= k <= N - 1:
                    S[ivw(i), iy(k)] = 1
        S[self.iUb, self.iVb] = 1
        for k in (1, 2):
            S[self.iW, iw(k)] = 1
        S[self.iW, iy(1)] = 1
        S[self.iW, self.iVb] = 1
        return S.tocsr()

    def initial_state(self):
        q = np.zeros(self.n_state)
        q[self.sl_y] = self.y0[1 : self.N]
        return q

    # -- diagnostics ------------------------------------------------------
    def outputs(self, t, q):
        """q: (n_state, k) at times t (k,)."""
        h, N, Nw, hw = self.h, self.N, self.Nw, self.hw
        t = np.asarray(t, float)
        at = np.array([self.afun(tt) for tt in t], float)
        y, w, s, eps, kap = self.fields(q)
        Ub, Vb, W = q[self.iUb], q[self.iVb], q[self.iW]
        P = -eps  # full force (unsplit) or remainder Ptilde (split)
        m, mw = N // 2, Nw // 2
        vw = q[self.sl_vw]
        vy = q[self.sl_vy]
        if self.split:
            rod = self.rod
            ut = vw + rod.u_t(self.xw[1:, None], t[None, :])  # nodal u_t, nodes 1..Nw
            eps_full = eps - rod.P(self.xm[:, None], t[None, :])  # full strain -P
            wtt_N = P[Nw - 1] / self.m_head
            base_force = rod.P(0.0, t) + P[0]
            head_force = rod.P(self.L, t) + self.lam * wtt_N
            midspan_force = rod.P(0.5 * self.L, t) + 0.5 * (P[mw - 1] + P[mw])
            head_disp = rod.u(self.L, t) + w[Nw]
        else:
            ut = vw + Vb
            eps_full = eps
            base_force = P[0] + 0.5 * h * at
            head_force = self.lam * P[N - 1] / self.m_head
            midspan_force = 0.5 * (P[m - 1] + P[m])
            head_disp = w[N] + Ub
        ke = (
            0.5 * (0.5 * hw) * Vb**2
            + 0.5 * hw * np.sum(ut[: Nw - 1] ** 2, axis=0)
            + 0.5 * self.m_head * ut[Nw - 1] ** 2
            + 0.5 * h * np.sum(vy**2, axis=0)
        )
        k2 = kap**2
        se = 0.5 * hw * np.sum(eps_full**2, axis=0) + 0.5 * h * (
            np.sum(k2[1:N], axis=0) + 0.5 * (k2[0] + k2[N])
        )
        z = y - self.y0[:, None]
        # The full force at the bending nodes: the mean of the two adjacent staggered forces
        # (the lumped momentum balance of the part above, as for midspan_force), the base and
        # head forces at the ends.
        P_stag = -eps_full  # the full staggered force, split or not
        r = self.r
        force_field = np.empty((N + 1, t.size))
        force_field[1:N] = 0.5 * (P_stag[r - 1 : Nw - 1 : r] + P_stag[r:Nw:r])
        force_field[0], force_field[N] = base_force, head_force
        return {
            "t": t,
            "midspan_deflection": y[m],
            "head_displacement": head_disp,
            "base_displacement": Ub,
            "base_force": base_force,
            "head_force": head_force,
            "midspan_force": midspan_force,
            "midspan_curvature_change": (z[m + 1] - 2.0 * z[m] + z[m - 1]) / h**2,
            "max_slope": np.max(np.abs(np.diff(y, axis=0) / h), axis=0),
            "energy": ke + se,
            "work": W,
            "x": self.x,
            "force_field": force_field,
            "curvature_change_field": kap,
        }


def make_system(
    L, lam, Y0, a, *, supports="pinned", n_cells=128, split=False, t_max=None, axial_refine=1
):
    """Return the semi-discrete system object (rhs(t, q), initial_state(),
    outputs(t, Q), state slices).  Exposed for self-checks.  split=True needs
    t_max (the exact rod solution is built for 0 <= t <= t_max)."""
    return _System(
        L,
        lam,
        Y0,
        a,
        supports=supports,
        n_cells=n_cells,
        split=split,
        t_max=t_max,
        axial_refine=axial_refine,
    )


def fd_solve(
    L,
    lam,
    Y0,
    a,
    t_save,
    *,
    supports="pinned",
    n_cells=128,
    rtol=1e-10,
    atol=1e-12,
    method="DOP853",
    q_init=None,
    split=False,
    axial_refine=1,
) -> dict:
    """Integrate the column from rest (y = y0, u = 0) and return diagnostics.

    Parameters
    ----------
    L, lam, Y0 : float   column length, end mass, initial-shape amplitude
    a : float or callable a(t)   base acceleration (constant from t = 0)
    t_save : increasing 1-D array of output times (t_save[0] >= 0)
    supports : "pinned" or "clamped";  n_cells : even number of cells N
    rtol, atol, method : passed to scipy.integrate.solve_ivp (split: to the
        scipy solver class, restarted at the kink times)
    q_init : optional full initial state vector (layout of make_system);
        default is the rest state of (4c).  With split=True its w entries are
        the remainder u - u_rod.
    split : use the exact straight rod plus an FD remainder (module docstring);
        constant a only (NotImplementedError for a callable).
    axial_refine : int r >= 1, split only: the remainder w on r*N cells
        (explicit methods only for r > 1).

    Returns dict with arrays of shape (len(t_save),): t, midspan_deflection
    (total y(L/2)), head_displacement u(L), base_displacement U_b,
    base_force P(0) (lumped momentum balance), head_force lam*u_tt(L),
    midspan_force P(L/2) (mean of adjacent staggered values = upper-half
    momentum balance), midspan_curvature_change (y''-y0'')(L/2), max_slope
    max|y'| over cell midpoints, energy (discrete kinetic + strain) and work
    (int F_b U_b' dt, integrated as an ODE state).  Also "nfev" (int), the bending
    nodes "x" (N+1,) and the fields at them, shape (N+1, len(t_save)): "force_field" P(x, t)
    (mean of the two adjacent staggered forces; base_force and head_force at the ends) and
    "curvature_change_field" (y'' - y0'')(x, t) (the nodal kappa above).
    """
    t_save = np.asarray(t_save, float)
    if t_save.ndim != 1 or t_save.size < 1 or np.any(np.diff(t_save) <= 0):
        raise ValueError("t_save must be a 1-D strictly increasing array")
    sysm = _System(
        L,
        lam,
        Y0,
        a,
        supports=supports,
        n_cells=n_cells,
        split=split,
        t_max=float(t_save[-1]) if split else None,
        axial_refine=axial_refine,
    )
    q0 = sysm.initial_state() if q_init is None else np.asarray(q_init, float).copy()
    t0 = 0.0
    if t_save[0] < t0:
        raise ValueError("t_save[0] must be >= 0")
    kw = {}
    if method in ("Radau", "BDF", "LSODA"):
        kw["jac_sparsity"] = sysm.jac_sparsity()
    nfev = 0
    if t_save[-1] == t0:
        Q = q0[:, None]
    elif split:
        Q, nfev = _integrate_piecewise(
            sysm.rhs, q0, t_save, sysm.kink_times(t_save[-1]), method, rtol, atol, kw
        )
    else:
        sol = solve_ivp(
            sysm.rhs,
            (t0, float(t_save[-1])),
            q0,
            method=method,
            t_eval=t_save,
            rtol=rtol,
            atol=atol,
            **kw,
        )
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        Q, nfev = sol.y, int(sol.nfev)
    out = sysm.outputs(t_save, Q)
    out["nfev"] = nfev
    return out


_SOLVERS = {
    "DOP853": DOP853,
    "RK45": RK45,
    "RK23": RK23,
    "Radau": Radau,
    "BDF": BDF,
    "LSODA": LSODA,
}


def _integrate_piecewise(fun, q0, t_save, breaks, method, rtol, atol, kw):
    """Integrate from t = 0 to t_save[-1], restarting the (one-step) solver at each
    break time, where the RHS is only C^0 in t, so that every step sees a smooth RHS.
    The step size carries over a restart.  Returns (Q at t_save, nfev)."""
    Solver = _SOLVERS[method]
    T = float(t_save[-1])
    Q = np.empty((q0.size, t_save.size))
    idx = int(np.searchsorted(t_save, 0.0, side="right"))
    Q[:, :idx] = q0[:, None]
    t, q, h_next, nfev = 0.0, q0, None, 0
    for tb in list(breaks) + [T]:
        if tb <= t:
            continue
        opts = dict(rtol=rtol, atol=atol, **kw)
        if h_next is not None:
            opts["first_step"] = min(h_next, tb - t)
        solver = Solver(fun, t, q, tb, **opts)
        while solver.status == "running":
            msg = solver.step()
            if solver.status == "failed":
                raise RuntimeError(f"{method} failed at t = {solver.t}: {msg}")
            j = int(np.searchsorted(t_save, solver.t, side="right"))
            if j > idx:
                Q[:, idx:j] = solver.dense_output()(t_save[idx:j])
                idx = j
        nfev += solver.nfev
        t, q = solver.t, solver.y
        h_next = getattr(solver, "h_abs", None)
    return Q, nfev
