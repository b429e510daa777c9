"""Independent geometrically exact reference: the planar extensible elastica of the column.

The same column as tests/reference_fd.py and the same non-dimensionalisation (length r,
time r/c, force A E; EI = 1, EA = 1 since I = A r^2; mass per unit length 1), but with
EXACT kinematics: finite rotations, exact stretch, no slope expansion. It shares no code
with spinejax (numpy / scipy only) and is a reference, not a fast path.

Continuum model (Kirchhoff extensible elastica: planar Reissner rod without shear)
-------------------------------------------------------------------------------
Material coordinate s = arc length of the stress-free shape, 0 <= s <= S. The stress-free
shape is the initial bow y0 = Y0 sin(pi x / L) from (0, 0) to (L, 0); its arc length is
    S = (2 L / pi) sqrt(1 + b^2) E(m),   b = pi Y0 / L,  m = b^2 / (1 + b^2)
(E the complete elliptic integral of the second kind), and its natural curvature kappa0(s)
is the bow's exact curvature y0'' / (1 + y0'^2)^(3/2) in arc length. Position r(s, t) =
(X, Y), stretch nu = |r_s| (nu0 = 1 on the arc-length reference), tangent r_s / nu =
(cos theta, sin theta), curvature kappa = theta_s (per unit reference length). Constitutive
laws and energy:
    N = EA (nu - 1)   (tension > 0; the axial "force" P = -N, compression > 0),
    m = EI (theta_s - kappa0),
    V = int_0^S [ EA (nu - 1)^2 / 2 + EI (theta_s - kappa0)^2 / 2 ] ds,
    T = int_0^S rhoA |r_t|^2 / 2 ds + lam |r_t(S)|^2 / 2.
Shear is not a degree of freedom (Kirchhoff constraint, the "infinitely stiff shear" limit):
the paper's model ignores transverse shear, and the spine's slenderness (L / r = 34) makes
the shear correction O((r / L)^2) ~ 1e-3, far below the kinematic effects measured here.
Rotary inertia is ignored (as in the paper). Equations of motion, with the internal force
n = N t + Q t_perp (t_perp = t rotated by +90 deg) and the moment balance m_s + nu Q = 0:
    rhoA r_tt = n_s   (0 < s < S).
An alternative constitutive choice, the bending strain per DEFORMED length (m = EI (theta_s /
nu - kappa0), bending="deformed"), differs at O(strain x curvature); both are hyperelastic
and exact in their kinematics, and the spread between them bounds how much the strain-order
terms of the section law (which no kinematic theory fixes) can matter.
rhoA = 1 per unit reference arc length ("arc", default: the physical density), or rhoA =
L / S ("chord": the moderate-rotation theory's total column mass mu A L, spread uniformly in
s) -- the two differ by S / L - 1 = O(b^2 / 4) (2.9 % for the paper's bow), one of the terms
the moderate-rotation theory drops.

Boundary conditions (the paper's pinned case; clamped is not implemented):
    base  s = 0: X = U_b(t) (U_b'' = a(t), U_b(0) = U_b'(0) = 0), Y = 0, m = 0;
    head  s = S: Y = 0 (the head slides along the axis, as the paper's end mass moves only
                 axially), m = 0, end mass lam (translational only, no rotary inertia):
                 lam X_tt(S) = -n_x(S)  (so the head force is lam X_tt(S), the paper's (4a)).
Initial state: the stress-free bow at rest.

Mapping to the moderate-rotation model: its material point x is the bow's point x0(s) = x;
y(x, t) ~ Y(s, t), u(x, t) ~ X(s, t) - x0(s). The moderate-rotation strain u' + [(y')^2 -
(y0')^2] / 2 is the expansion of nu - 1 to second order in the slopes, (P y')' that of the
lateral component of n_s, y'' that of theta_s. What it drops is O(theta^2) relative, plus
the rotation term -y0' u' (bow slope x axial strain) in theta - theta0, amplitude-
independent relative to the early bending response. The bow alone has b = 0.35 rad: even
the rest geometry differs at the few-% level (S / L = 1.029; the ends are inclined, so the
base's axial motion is cos(theta0) along the rod: a straight-rod wave force ~ cos^2 theta0
= 0.89 of the moderate-rotation one at the onset, before bending takes up the rest).

The paper's case in these units (tests/helpers.PAPER_ND): L = 34.1556, lam = 0.33 L, Y0 =
3.79507, a = 0.00209330 (20 G; 10 G half of it), 40 ms = 105.82, d / r = sqrt(3) (the
paper's d of spinejax.Properties.paper_1970) for the fibre stresses.

Discretisation: a discrete elastica (exact kinematics, second order)
--------------------------------------------------------------------
N (even) straight segments between nodes r_i, i = 0..N, placed at equal arc-length spacing
h = S / N on the bow (s_i = i h, x0_i from inverting s(x) with the incomplete elliptic
integral). Reference lengths l0_j = |r0_{j+1} - r0_j| (the bow's chords, so the rest state is
exactly stress-free), reference turning angles phi0_i at interior nodes, hbar_i = (l0_{i-1} +
l0_i) / 2. Discrete energy:
    V_h = sum_j EA (l_j / l0_j - 1)^2 l0_j / 2 + sum_{i=1}^{N-1} EI (phi_i - phi0_i)^2 / (2 hbar_i),
with l_j = |r_{j+1} - r_j| and phi_i = atan2(t_{i-1} x t_i, t_{i-1} . t_i) the exact turning
angle (no bending spring at the pinned ends: m = 0 there). For bending="deformed" the
curvature is phi_i / lbar_i (lbar_i the mean of the two adjacent current lengths) and the
spring energy EI (phi_i / lbar_i - phi0_i / hbar_i)^2 hbar_i / 2 (its gradient adds a
tangential term to G_j, see segment_forces). Lumped masses rhoA hbar_i
(interior), rhoA l0_0 / 2 (base), rhoA l0_{N-1} / 2 + lam (head). With M_i = EI (phi_i -
phi0_i) / hbar_i (M_0 = M_N = 0), the segment forces are
    G_j = dV_h / de_j = N_j t_j + (M_j - M_{j+1}) n_j / l_j,   N_j = EA (l_j / l0_j - 1),
(n_j = t_j rotated by +90 deg) and the node forces f_i = G_i - G_{i-1} (G_{-1} = G_N = 0):
the chain is exactly the Euler-Lagrange system of the discrete Lagrangian. Everything is a
second-order approximation of the continuum (chord stretch, turning angle / hbar curvature,
trapezoidal lumping): O(h^2) for smooth solutions. The sudden onset of a constant a(t)
sends kinks along the rod, which the discrete wave equation disperses; pointwise force
errors then converge like ~h^0.5 - h^1 near the fronts (as for the unsplit FD reference);
deflections, moments and energies are much less affected.

Energy: E = T_h + V_h satisfies dE/dt = R_x U_b' exactly (semi-discretely), with the base
reaction (the base force, compression > 0, momentum balance of the base node)
    R_x = m_0 a(t) - f_{0,x} = m_0 a(t) - G_{0,x};
the work W = int R_x U_b' dt is integrated as an ODE state, so |E - W| measures only the
time integrator's error (tests/test_elastica.py).

Time: method of lines, scipy.integrate.solve_ivp (DOP853, rtol 1e-10 by default). The state
is [X_1..X_{N-1}, Y_1..Y_{N-1}, X_N, (velocities), U_b, V_b, W]. The explicit step is
limited by the bending stiffness (omega_max ~ 4 / h^2).

Measured on the paper's pinned 20 G case over 40 ms (benchmarks/validity.py): the 128-cell
solution differs from the 256-cell one by at most 2.3e-4 (mid-span deflection), 4.7e-3
(base force), 5.9e-3 (mid-span fibre stress) and 2.1e-3 (column maximum stress) of the
running peak, 1e-3 to 2e-3 at 40 ms; a 256-cell solve takes 35-90 s on one (shared) core, a
128-cell one 12-25 s. Energy balance |E - W| / max W ~ 1e-13 at rtol 1e-9.

Outputs (elastica_solve): mid-span (the material point s = S / 2, x0 = L / 2) lateral
deflection Y - Y0 (relative to the bow, the sign of spinejax's midspan_deflection), base,
head and mid-span axial forces, mid-span bending moment and curvature change, fibre stresses
in units of E (the paper's rod-theory formula sigma = P / A +- M d / I, i.e. P +- (d / r)
(kappa - kappa0), the same section model as the moderate-rotation solvers: only the
kinematics differ), the column's maximum compressive fibre stress and where it is, max
|theta|, max |theta - theta0|, max axial strain |nu - 1|, and the energy terms. Static
helpers: ``static_equilibrium`` (Newton on the same node forces) and
``euler_elastica_length`` (the exact extensible Euler elastica, by quadrature).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq, root
from scipy.special import ellipe, ellipeinc

__all__ = [
    "Chain",
    "bow_arclength",
    "elastica_solve",
    "euler_elastica_length",
    "static_equilibrium",
]


def bow_arclength(x, L, Y0):
    """Arc length s(x) of y0 = Y0 sin(pi x / L) from x = 0 (incomplete elliptic integral)."""
    b = np.pi * Y0 / L
    m = b * b / (1.0 + b * b)
    return (L / np.pi) * np.sqrt(1.0 + b * b) * ellipeinc(np.pi * np.asarray(x, float) / L, m)


def _bow_x_of_s(s, L, Y0):
    """Invert bow_arclength by Newton (ds/dx = sqrt(1 + y0'^2) >= 1, monotone)."""
    b = np.pi * Y0 / L
    s = np.asarray(s, float)
    S = 2.0 * (L / np.pi) * np.sqrt(1.0 + b * b) * ellipe(b * b / (1.0 + b * b))
    x = s * (L / S)
    for _ in range(50):
        g = bow_arclength(x, L, Y0) - s
        x = x - g / np.sqrt(1.0 + (b * np.cos(np.pi * x / L)) ** 2)
        if np.max(np.abs(g)) < 1e-14 * L:
            break
    return x


def _accel_fun(a):
    if callable(a):
        return a
    a_const = float(a)
    return lambda t: a_const


class Chain:
    """The discrete elastica (module docstring). State layout
    [X_1..X_{N-1}, Y_1..Y_{N-1}, X_N, their velocities (same order), U_b, V_b, W]."""

    def __init__(
        self, L, lam, Y0, a=0.0, *, n_cells=128, density="arc", bending="reissner", EA=1.0, EI=1.0
    ):
        N = int(n_cells)
        if N < 4 or N % 2:
            raise ValueError("n_cells must be even and >= 4")
        if density not in ("arc", "chord"):
            raise ValueError("density must be 'arc' or 'chord'")
        if bending not in ("reissner", "deformed"):
            raise ValueError("bending must be 'reissner' or 'deformed'")
        self.bending = bending
        self.L, self.lam, self.Y0 = float(L), float(lam), float(Y0)
        self.N, self.EA, self.EI = N, float(EA), float(EI)
        self.afun = _accel_fun(a)
        b = np.pi * self.Y0 / self.L
        self.S = 2.0 * (self.L / np.pi) * np.sqrt(1.0 + b * b) * ellipe(b * b / (1.0 + b * b))
        self.rhoA = 1.0 if density == "arc" else self.L / self.S
        self.s = np.linspace(0.0, self.S, N + 1)
        self.h = self.S / N
        x0 = _bow_x_of_s(self.s, self.L, self.Y0)
        x0[0], x0[-1] = 0.0, self.L
        y0 = self.Y0 * np.sin(np.pi * x0 / self.L)
        y0[0] = y0[-1] = 0.0
        self.X0, self.Y0n = x0, y0
        ex, ey = np.diff(x0), np.diff(y0)
        self.l0 = np.hypot(ex, ey)
        self.theta0 = np.arctan2(ey, ex)
        self.phi0 = self._turning(ex / self.l0, ey / self.l0)
        self.hbar = 0.5 * (self.l0[:-1] + self.l0[1:])
        m = np.empty(N + 1)
        m[1:N] = self.rhoA * self.hbar
        m[0] = 0.5 * self.rhoA * self.l0[0]
        m[N] = 0.5 * self.rhoA * self.l0[-1] + self.lam
        self.mass = m
        n = N - 1
        self.sl_X = slice(0, n)
        self.sl_Y = slice(n, 2 * n)
        self.iXN = 2 * n
        self.nq = 2 * n + 1
        self.sl_q = slice(0, self.nq)
        self.sl_v = slice(self.nq, 2 * self.nq)
        self.iUb, self.iVb, self.iW = 2 * self.nq, 2 * self.nq + 1, 2 * self.nq + 2
        self.n_state = 2 * self.nq + 3
        self.minv = np.concatenate([1.0 / m[1:N], 1.0 / m[1:N], [1.0 / m[N]]])

    @staticmethod
    def _turning(tx, ty):
        cross = tx[:-1] * ty[1:] - ty[:-1] * tx[1:]
        dot = tx[:-1] * tx[1:] + ty[:-1] * ty[1:]
        return np.arctan2(cross, dot)

    # -- kinematics and forces ----------------------------------------------
    def nodes(self, q, Ub):
        """Nodal X, Y (N+1, ...) from the configuration part q and the base position Ub."""
        N = self.N
        extra = q.shape[1:]
        X = np.empty((N + 1,) + extra)
        Y = np.zeros((N + 1,) + extra)
        X[0] = Ub
        X[1:N] = q[self.sl_X]
        X[N] = q[self.iXN]
        Y[1:N] = q[self.sl_Y]
        return X, Y

    def segment_forces(self, X, Y):
        """Segment quantities: tangents, lengths, tensions N_j, turning angles phi (N-1),
        the curvature change kc (N+1, 0 at the ends), the generalised moments Mt = dV/dphi
        (N+1) and the segment forces G = dV/de (Gx, Gy)."""
        ex, ey = np.diff(X, axis=0), np.diff(Y, axis=0)
        ell = np.hypot(ex, ey)
        tx, ty = ex / ell, ey / ell
        shp = (-1,) + (1,) * (X.ndim - 1)
        l0, hbar = self.l0.reshape(shp), self.hbar.reshape(shp)
        Nt = self.EA * (ell / l0 - 1.0)
        phi = self._turning(tx, ty)
        kc = np.zeros(X.shape)
        Mt = np.zeros(X.shape)
        if self.bending == "reissner":  # kappa = theta_s (per reference length)
            kc[1:-1] = (phi - self.phi0.reshape(shp)) / hbar
            Mt[1:-1] = self.EI * kc[1:-1]
            Nb = 0.0
        else:  # "deformed": kappa = theta_s / nu (per deformed length, lbar = mean length)
            lbar = 0.5 * (ell[:-1] + ell[1:])
            kc[1:-1] = phi / lbar - self.phi0.reshape(shp) / hbar
            Mt[1:-1] = self.EI * kc[1:-1] * hbar / lbar
            B = np.zeros(X.shape)  # dV/dlbar at the nodes
            B[1:-1] = -Mt[1:-1] * phi / lbar
            Nb = 0.5 * (B[:-1] + B[1:])  # dV/dl_j from the two adjacent nodes
        sh = (Mt[:-1] - Mt[1:]) / ell
        Gx = (Nt + Nb) * tx - sh * ty
        Gy = (Nt + Nb) * ty + sh * tx
        return dict(ell=ell, tx=tx, ty=ty, N=Nt, kc=kc, M=self.EI * kc, phi=phi, Gx=Gx, Gy=Gy)

    def node_forces(self, X, Y):
        """f_i = -dV/dr_i = G_i - G_{i-1} (N+1, ...), and the segment quantities."""
        sf = self.segment_forces(X, Y)
        Gx, Gy = sf["Gx"], sf["Gy"]
        fx = np.zeros(X.shape)
        fy = np.zeros(X.shape)
        fx[:-1] += Gx
        fx[1:] -= Gx
        fy[:-1] += Gy
        fy[1:] -= Gy
        return fx, fy, sf

    def rhs(self, t, z):
        N = self.N
        q, v = z[self.sl_q], z[self.sl_v]
        Ub, Vb = z[self.iUb], z[self.iVb]
        at = self.afun(t)
        X, Y = self.nodes(q, Ub)
        fx, fy, sf = self.node_forces(X, Y)
        dz = np.empty_like(z)
        dz[self.sl_q] = v
        f = np.concatenate([fx[1:N], fy[1:N], fx[N : N + 1]])
        dz[self.sl_v] = f * self.minv
        Rx = self.mass[0] * at - sf["Gx"][0]
        dz[self.iUb] = Vb
        dz[self.iVb] = at
        dz[self.iW] = Rx * Vb
        return dz

    def initial_state(self):
        z = np.zeros(self.n_state)
        N = self.N
        z[self.sl_X] = self.X0[1:N]
        z[self.sl_Y] = self.Y0n[1:N]
        z[self.iXN] = self.X0[N]
        return z

    # -- diagnostics ----------------------------------------------------------
    def outputs(self, t, Z, d_over_r=1.0):
        """Diagnostics at times t (k,) from states Z (n_state, k)."""
        N, c = self.N, self.N // 2
        t = np.asarray(t, float)
        at = np.array([self.afun(tt) for tt in t], float)
        q, v = Z[self.sl_q], Z[self.sl_v]
        Ub, Vb, W = Z[self.iUb], Z[self.iVb], Z[self.iW]
        X, Y = self.nodes(q, Ub)
        fx, fy, sf = self.node_forces(X, Y)
        VX, VY = self.nodes(v, Vb)
        Nt, M, kappa = sf["N"], sf["M"], sf["kc"]
        P = -Nt  # compression > 0 (segments)
        theta = np.arctan2(sf["ty"], sf["tx"])
        base_force = self.mass[0] * at - sf["Gx"][0]
        head_accel = fx[N] / self.mass[N]
        Pn = np.empty(X.shape)  # axial force at the nodes: mean of the adjacent segments
        Pn[1:N] = 0.5 * (P[:-1] + P[1:])
        Pn[0], Pn[N] = P[0], P[N - 1]
        sb = d_over_r * kappa  # signed bending stress / E, + on the convex (posterior) side
        ke = 0.5 * np.sum(self.mass[:, None] * (VX**2 + VY**2), axis=0)
        e_st = 0.5 * self.EA * np.sum(self.l0[:, None] * (sf["ell"] / self.l0[:, None] - 1) ** 2, 0)
        e_b = 0.5 * self.EI * np.sum(kappa[1:N] ** 2 * self.hbar[:, None], axis=0)
        out = {
            "t": t,
            "midspan_deflection": Y[c] - self.Y0n[c],
            "midspan_offset": Y[c],
            "midspan_axial_displacement": X[c] - self.X0[c],
            "head_displacement": X[N] - self.L,
            "base_displacement": Ub,
            "base_force": base_force,
            "head_force": self.lam * head_accel,
            "midspan_force": Pn[c],
            "midspan_moment": M[c],
            "midspan_curvature_change": kappa[c],
            "midspan_stress_axial": Pn[c],
            "midspan_stress_bending": np.abs(sb[c]),
            "midspan_stress_anterior": Pn[c] - sb[c],
            "midspan_stress_posterior": Pn[c] + sb[c],
            "midspan_stress_total": Pn[c] + np.abs(sb[c]),
            "base_lateral_reaction": -fy[0],
            "head_lateral_reaction": -fy[N],
            "max_slope": np.max(np.abs(theta), axis=0),
            "max_slope_change": np.max(np.abs(theta - self.theta0[:, None]), axis=0),
            "max_strain": np.max(np.abs(Nt / self.EA), axis=0),
            "kinetic_energy": ke,
            "stretch_energy": e_st,
            "bending_energy": e_b,
            "energy": ke + e_st + e_b,
            "work": W,
            "s": self.s,
            "x0": self.X0,
            "X": X,
            "Y": Y,
            "force_field": Pn,
            "curvature_change_field": kappa,
        }
        profiles = {
            "max_stress": Pn + np.abs(sb),
            "max_stress_anterior": Pn - sb,
            "max_stress_posterior": Pn + sb,
            "max_tensile_stress": np.abs(sb) - Pn,
        }
        for name, f in profiles.items():
            val, s_at = _refined_max(f, self.h)
            out[name] = val
            out[name + "_s"] = s_at
            out[name + "_x"] = np.interp(s_at, self.s, self.X0)  # bow x of that material point
        return out


def _refined_max(f, h):
    """Max over axis 0 of node samples f (N+1, k) spaced h, refined by the parabola through
    the largest node and its neighbours; returns (value, arc-length location)."""
    n = f.shape[0]
    k = np.argmax(f, axis=0)
    cols = np.arange(f.shape[1])
    km, kp = np.clip(k - 1, 0, n - 1), np.clip(k + 1, 0, n - 1)
    f0, fm, fp = f[k, cols], f[km, cols], f[kp, cols]
    curv = fm - 2.0 * f0 + fp
    ok = (k > 0) & (k < n - 1) & (curv < 0)
    shift = np.where(ok, 0.5 * (fm - fp) / np.where(ok, curv, -1.0), 0.0)
    return f0 - 0.25 * (fm - fp) * shift, (k + shift) * h


def elastica_solve(
    L,
    lam,
    Y0,
    a,
    t_save,
    *,
    n_cells=128,
    density="arc",
    bending="reissner",
    d_over_r=1.0,
    rtol=1e-10,
    atol=1e-12,
    method="DOP853",
) -> dict:
    """Integrate the discrete elastica from the stress-free bow at rest; outputs (dict of
    arrays of shape (len(t_save),), fields (N+1, len(t_save))) as in Chain.outputs, plus
    "nfev". Units: the module's (r, r/c, A E; stresses in units of E)."""
    t_save = np.asarray(t_save, float)
    if t_save.ndim != 1 or t_save.size < 1 or np.any(np.diff(t_save) <= 0) or t_save[0] < 0:
        raise ValueError("t_save must be a 1-D strictly increasing array of times >= 0")
    ch = Chain(L, lam, Y0, a, n_cells=n_cells, density=density, bending=bending)
    z0 = ch.initial_state()
    if t_save[-1] == 0.0:
        Z, nfev = z0[:, None], 0
    else:
        sol = solve_ivp(
            ch.rhs, (0.0, float(t_save[-1])), z0, method=method, t_eval=t_save, rtol=rtol, atol=atol
        )
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        Z, nfev = sol.y, int(sol.nfev)
    out = ch.outputs(t_save, Z, d_over_r=d_over_r)
    out["nfev"] = nfev
    return out


# -- statics ------------------------------------------------------------------------------
def static_equilibrium(L, P, *, n_cells=64, EA=1.0, EI=1.0):
    """Static post-buckled state of the straight (Y0 = 0) pinned column of reference length
    L under an axial end load P (compression, P_Euler < P < 4 P_Euler roughly) at the head,
    by Newton on the chain's node forces: f_i = 0 at the interior nodes, f_{N,x} = P (the
    load on the head node). Newton starts from the continuum elastica's shape (its end
    rotation from euler_elastica_length, its shape by integrating EI theta'' = -P nu sin
    theta, nu = 1 - P cos(theta) / EA), which keeps it on the buckled branch; the discrete
    answer is the chain's own equilibrium. Returns (end rotation alpha, the chain, X, Y). The
    end rotation is read from the first segment (at s = h / 2, where theta = alpha - O(h^2)
    since theta_s = 0 at a pinned end)."""
    ch = Chain(L, 0.0, 0.0, 0.0, n_cells=n_cells, EA=EA, EI=EI)
    N = ch.N
    if P <= np.pi**2 * EI / L**2:
        raise ValueError("P must exceed the Euler load for a buckled state")
    a_ex = brentq(lambda a: euler_elastica_length(P, a, EI=EI, EA=EA) - L, 1e-6, np.pi - 1e-3)

    def shape(s, z):  # z = (theta, theta_s, X, Y)
        nu = 1.0 - P * np.cos(z[0]) / EA
        return [z[1], -P * nu * np.sin(z[0]) / EI, nu * np.cos(z[0]), nu * np.sin(z[0])]

    sol = solve_ivp(shape, (0.0, L), [a_ex, 0.0, 0.0, 0.0], t_eval=ch.s, rtol=1e-10, atol=1e-12)
    X, Y = sol.y[2], sol.y[3]
    q = np.concatenate([X[1:N], Y[1:N], [X[N]]])

    def unpack(q):
        X = np.concatenate([[0.0], q[: N - 1], [q[2 * N - 2]]])
        Y = np.concatenate([[0.0], q[N - 1 : 2 * N - 2], [0.0]])
        return X, Y

    def resid(q):
        fx, fy, _ = ch.node_forces(*unpack(q))
        return np.concatenate([fx[1:N], fy[1:N], [fx[N] - P]]) / P

    for method in ("hybr", "lm", "hybr"):  # lm (robust) then hybr (polish) when needed
        res = root(resid, q, method=method, options={"xtol": 1e-14})
        q = res.x
        if np.max(np.abs(resid(q))) < 1e-10:
            break
    else:
        raise RuntimeError(f"static Newton failed: {res.message}")
    X, Y = unpack(q)
    alpha = abs(np.arctan2(Y[1] - Y[0], X[1] - X[0]))
    return alpha, ch, X, Y


def euler_elastica_length(P, alpha, *, EI=1.0, EA=1.0):
    """Reference length S of the pinned-pinned extensible Euler elastica carrying the end load
    P (compression) with end rotation alpha. From EI theta'' + P (1 - P cos(theta) / EA)
    sin(theta) = 0 (theta_s in reference arc length, N = -P cos(theta), nu = 1 + N / EA) and
    its first integral, with sin(theta / 2) = k sin(psi), k = sin(alpha / 2):
        S = 2 sqrt(EI / P) int_0^{pi/2} dpsi / [ sqrt(1 - k^2 sin^2 psi)
                                   sqrt(1 - P (cos(theta) + cos(alpha)) / (2 EA)) ],
    which is 2 sqrt(EI / P) K(k) for EA -> infinity (Euler's elastica)."""
    k = np.sin(0.5 * alpha)
    ca = np.cos(alpha)

    def integrand(psi):
        sp2 = (k * np.sin(psi)) ** 2
        ct = 1.0 - 2.0 * sp2
        return 1.0 / (np.sqrt(1.0 - sp2) * np.sqrt(1.0 - P * (ct + ca) / (2.0 * EA)))

    val, _ = quad(integrand, 0.0, 0.5 * np.pi, epsabs=0.0, epsrel=1e-13, limit=200)
    return 2.0 * np.sqrt(EI / P) * val
