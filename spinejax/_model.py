"""The modal Galerkin model of the curved column (paper's equations (1)-(4)).

Non-dimensional equations (length r, time r/c, force A E), in the frame of the base,
u(x, t) = U_b(t) + w(x, t), with U_b'' = a(t):

    y'''' + (P y')' + y_tt = y0''''                        (1)
    -P' = a + w_tt                                          (2)
    P = -(w' + f),   f = ((y')^2 - (y0')^2) / 2             (3)
    w(0) = 0,  P(L) = lam (a + w_tt(L)),  y(0) = y(L) = 0, y'' = 0 (pinned) or y' = 0 (clamped)

Galerkin: w = sum_n W_n phi_n(x) with the end-mass rod modes (orthogonal in the mass
inner product int phi phi dx + lam phi(L) phi(L)), y = sum_j Y_j psi_j(x). The weak forms

    m_n W_n'' + k_n W_n + int f phi_n' dx = -a b_n,     b_n = int phi_n dx + lam phi_n(L)
    L Y_j''   + K_j (Y_j - Y0_j) - int P y' psi_j' dx = 0

keep the whole geometric nonlinearity (f quadratic, P y' cubic in Y); only the modal series
is truncated. The nonlinear integrals use Gauss-Legendre quadrature exact to round-off for
the modal wavenumbers, and the linear parts are exact; the discrete system is then exactly
the Euler-Lagrange system of the discrete energy (energy_terms), so it conserves energy.

Refinements the paper names (docs/refinements.md), each off by default:

* rotary inertia (property ``rotary_inertia`` = omega^2, the paper's "omega^2 y_xtt"): (1)
  gains -omega^2 (y_tt')', the bending mass matrix becomes L delta_jk + omega^2 int psi_j'
  psi_k' dx (diagonal for pinned ends, a full matrix whose inverse ``assemble`` stores for
  clamped ends), the kinetic energy gains omega^2/2 int (y_t')^2 dx;
* a viscoelastic material (static ``ModelConfig.viscoelastic``): 'kelvin_voigt'
  (sigma = E (eps + tau eps_t), ``kv_tau``) on the axial strain eps = w' + f and on the
  curvature, or 'sls', a standard linear solid sigma = E eps - (E - E_inf) q,
  tau q_t + q = eps (``sls_tau``, ``sls_ratio`` = E_inf / E) with modal internal strains
  (see ``rates``). Their dissipated energy is integrated along as a state;
* a lateral restraint (properties ``restraint_stiffness`` k_r, ``restraint_damping`` c_r,
  always on, default 0): a distributed support q = -k_r (y - y0) - c_r y_t on the right of
  (1), non-dimensional k = k_r r^2 / (A E), c = c_r c r / (A E). Its Galerkin force is
  -k G (Y - Y_rest) - c G Y' with G_jk = int psi_j psi_k dx = L delta_jk (both bases are
  orthonormal on [0, 1]); its spring energy k L |Y - Y_rest|^2 / 2 is stored energy;
* a seat cushion (static ``ModelConfig.seat = 'cushion'``; 'rigid' is the paper's): the
  pulse is the seat pan's acceleration a_s = U_s''; the base (mass m_p, ``base_mass``) is
  a degree of freedom on a spring k_c and damper c_c (``cushion_stiffness``,
  ``cushion_damping``; non-dimensional k_c r / (A E), c_c c / (A E), m_p / (mu A r)):

      F_c = k_c (U_s - U_b) + c_c (V_s - V_b),    m_p U_b'' = F_c - P(0).

  The column's accelerations are affine in the base's, (W'', Y'') = R_0(state) + a R_a with
  R_a the response of ``rates`` to a unit a at rest (computed once in ``assemble``), and
  P(0) = ``base_force``(a, W''), so U_b'' = (F_c - P_0(0)) / (m_p + dP(0)/da). States
  (V_s, U_s) are appended after all the others (``vector_field``).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._basis import (
    axial_roots,
    bending_basis,
    bending_slope_gram,
    default_quadrature,
    gauss_legendre,
)
from ._errors import OptionError
from ._properties import Properties

#: Constitutive models of the column's material (``ModelConfig.viscoelastic``).
VISCOELASTIC = ("elastic", "kelvin_voigt", "sls")
#: The seat under the column (``ModelConfig.seat``): 'rigid' (the paper's: the base moves with
#: the pulse) or 'cushion' (a spring and damper between the seat pan and a base mass).
SEATS = ("rigid", "cushion")


class ModelConfig(eqx.Module):
    """Discretisation sizes and the material model (static: they shape arrays or the
    program; changing them recompiles). ``viscoelastic``: 'elastic' (the paper's), or
    'kelvin_voigt' / 'sls' (see the module docstring), which add right-hand-side work and
    states and so are a static switch: the elastic program is the paper's, unchanged.
    ``seat``: 'rigid' (the paper's) or 'cushion' (two more states, the seat pan's)."""

    n_axial: int = eqx.field(static=True, default=32)
    n_bending: int = eqx.field(static=True, default=32)
    supports: str = eqx.field(static=True, default="pinned")
    n_quad: int = eqx.field(static=True, default=0)  # 0: default_quadrature(...)
    viscoelastic: str = eqx.field(static=True, default="elastic")
    seat: str = eqx.field(static=True, default="rigid")

    def __check_init__(self):
        if not isinstance(self.n_axial, int) or self.n_axial < 1:
            raise OptionError(f"n_axial: got {self.n_axial!r}, expected an integer >= 1")
        if not isinstance(self.n_bending, int) or self.n_bending < 1:
            raise OptionError(f"n_bending: got {self.n_bending!r}, expected an integer >= 1")
        if self.supports not in ("pinned", "clamped"):
            raise OptionError(f"supports: got {self.supports!r}, expected 'pinned' or 'clamped'")
        if not isinstance(self.n_quad, int) or self.n_quad < 0:
            raise OptionError(f"n_quad: got {self.n_quad!r}, expected an integer >= 0 (0 = auto)")
        if self.viscoelastic not in VISCOELASTIC:
            raise OptionError(
                f"viscoelastic: got {self.viscoelastic!r}, expected one of {list(VISCOELASTIC)}"
            )
        if self.seat not in SEATS:
            raise OptionError(f"seat: got {self.seat!r}, expected one of {list(SEATS)}")

    @property
    def quad(self) -> int:
        return self.n_quad or default_quadrature(self.n_axial, self.n_bending)


class Modal(eqx.Module):
    """The assembled non-dimensional modal system for one set of properties (all traced)."""

    L: Float[Array, ""]
    lam: Float[Array, ""]
    beta: Float[Array, " na"]
    m: Float[Array, " na"]  # axial modal masses
    k: Float[Array, " na"]  # axial modal stiffnesses = omega^2 m
    b: Float[Array, " na"]  # participation of the rigid base motion
    phiL: Float[Array, " na"]  # phi_n(L)
    wq: Float[Array, " q"]  # quadrature weights in x (sum = L)
    dphi: Float[Array, "q na"]  # phi_n'(x_q)
    dphiT: Float[Array, "na q"]  # its transpose, stored (see accelerations)
    dpsi_xi: Float[Array, "q nb"]  # d psi_j / d xi at xi_q (property-independent)
    kb: Float[Array, " nb"]  # bending modal stiffnesses
    mb: Float[Array, " nb"]  # bending modal masses: L + omega^2 G_jj / L (L without rotary)
    rot: Float[Array, "nb nb"] | None  # clamped: the rotary mass matrix omega^2 G / L
    mb_inv: Float[Array, "nb nb"] | None  # clamped: inverse of the mass matrix L I + rot
    Yrest: Float[Array, " nb"]  # coefficients of the stress-free shape y0
    dy0: Float[Array, " q"]  # y0'(x_q)
    zeta_a: Float[Array, ""]
    zeta_b: Float[Array, ""]
    tau_kv: Float[Array, ""]  # Kelvin-Voigt retardation time, non-dimensional
    tau_sls: Float[Array, ""]  # SLS relaxation time, non-dimensional
    g_sls: Float[Array, ""]  # SLS relaxing fraction 1 - E_inf / E
    kr: Float[Array, ""]  # restraint stiffness k_r r^2 / (A E)
    cr: Float[Array, ""]  # restraint damping c_r c r / (A E)
    kc: Float[Array, ""]  # cushion stiffness k_c r / (A E)
    cc: Float[Array, ""]  # cushion damping c_c c / (A E)
    mp: Float[Array, ""]  # base mass m_p / (mu A r)
    supports: str = eqx.field(static=True)
    n_bending: int = eqx.field(static=True)
    viscoelastic: str = eqx.field(static=True, default="elastic")
    seat: str = eqx.field(static=True, default="rigid")
    # seat='cushion': the accelerations (W'', Y'') of a unit base acceleration at rest and
    # dP(0)/da = base_force(1, W''_a) (``seat_accelerations``); None for the rigid seat
    seat_Wa: Float[Array, " na"] | None = None
    seat_Ya: Float[Array, " nb"] | None = None
    seat_dPda: Float[Array, ""] | None = None

    @property
    def omega_a(self):
        return self.beta / self.L

    @property
    def omega_b(self):
        """Bending modal frequencies sqrt(kb / mb) (exact for pinned ends; for clamped ends
        with rotary inertia, of the diagonal of the mass matrix: the damping ratios'
        reference)."""
        return jnp.sqrt(self.kb / self.mb)

    @property
    def n_internal(self) -> int:
        """States after the base's three: the dissipated energy (viscoelastic models) and
        the SLS internal strains (n_axial + n_bending)."""
        if self.viscoelastic == "elastic":
            return 0
        if self.viscoelastic == "kelvin_voigt":
            return 1
        return 1 + self.beta.shape[0] + self.n_bending

    @property
    def n_seat(self) -> int:
        """States of the seat pan after all the others: (V_s, U_s) with a cushion."""
        return 2 if self.seat == "cushion" else 0


def default_shape(config: ModelConfig) -> np.ndarray:
    """Coefficients of the default stress-free shape with unit mid-span offset:
    sin(pi x/L) for pinned ends (the paper's), sin^2(pi x/L) for clamped ends."""
    xq, _ = gauss_legendre(config.quad)
    return bending_basis(config.supports, config.n_bending, tuple(xq))[4]


def assemble(
    props: Properties, config: ModelConfig, shape: Float[Array, " nb"] | None = None
) -> Modal:
    """Build the modal system from dimensional properties (differentiable in all of them).

    ``shape``: coefficients c_j of the stress-free shape in the bending modes, scaled so that
    y0(x) = Y0 sum_j c_j psi_j(x) / r (non-dimensional); default: ``default_shape(config)``.
    """
    dtype = jnp.result_type(props.E)
    L = props.L_nd
    lam = props.lam_nd
    xq, wq = gauss_legendre(config.quad)
    psi, dpsi_xi, _, kappa, shape0 = bending_basis(config.supports, config.n_bending, tuple(xq))
    c = jnp.asarray(shape0 if shape is None else shape, dtype)
    if c.shape != (config.n_bending,):
        raise OptionError(
            f"initial_shape: got {c.shape} coefficients, expected ({config.n_bending},) "
            "(one per bending mode)"
        )

    beta = axial_roots(props.lam_bar.astype(dtype), config.n_axial)
    sb, cb = jnp.sin(beta), jnp.cos(beta)
    m = L * (0.5 - jnp.sin(2 * beta) / (4 * beta)) + lam * sb**2
    k = (beta / L) ** 2 * m
    b = L * (1 - cb) / beta + lam * sb
    xq_j = jnp.asarray(xq, dtype)
    dphi = (beta / L)[None, :] * jnp.cos(xq_j[:, None] * beta[None, :])
    dpsi_xi = jnp.asarray(dpsi_xi, dtype)
    kb = jnp.asarray(kappa, dtype) / L**3
    Yrest = props.Y0_nd * c
    # rotary inertia: mass matrix L I + omega^2 G / L (G = int dpsi/dxi dpsi/dxi dxi)
    G = bending_slope_gram(config.supports, config.n_bending)
    rho = props.rotary_inertia.astype(dtype)
    mb = L + rho * jnp.asarray(np.diag(G).copy(), dtype) / L
    rot = mb_inv = None
    if config.supports != "pinned":
        rot = rho * jnp.asarray(G, dtype) / L
        mb_inv = jnp.linalg.inv(L * jnp.eye(config.n_bending, dtype=dtype) + rot)
        mb_inv = 0.5 * (mb_inv + mb_inv.T)
    tunit = props.time_unit
    F = props.force_unit
    c_wave = props.wave_speed
    modal = Modal(
        L=L,
        lam=lam,
        beta=beta,
        m=m,
        k=k,
        b=b,
        phiL=sb,
        wq=jnp.asarray(wq, dtype) * L,
        dphi=dphi,
        dphiT=dphi.T,
        dpsi_xi=dpsi_xi,
        kb=kb,
        mb=mb,
        rot=rot,
        mb_inv=mb_inv,
        Yrest=Yrest,
        dy0=(dpsi_xi @ Yrest) / L,
        zeta_a=props.zeta_axial.astype(dtype),
        zeta_b=props.zeta_bending.astype(dtype),
        tau_kv=(props.kv_tau / tunit).astype(dtype),
        tau_sls=(props.sls_tau / tunit).astype(dtype),
        g_sls=(1 - props.sls_ratio).astype(dtype),
        kr=(props.restraint_stiffness * props.r**2 / F).astype(dtype),
        cr=(props.restraint_damping * c_wave * props.r / F).astype(dtype),
        kc=(props.cushion_stiffness * props.r / F).astype(dtype),
        cc=(props.cushion_damping * c_wave / F).astype(dtype),
        mp=(props.base_mass / (props.mu * props.A * props.r)).astype(dtype),
        supports=config.supports,
        n_bending=config.n_bending,
        viscoelastic=config.viscoelastic,
        seat=config.seat,
    )
    if config.seat == "rigid":
        return modal
    # The response to a unit base acceleration from rest, from the model's own ``rates``
    # (whatever the mass matrix and the load of a hold), once per assembly.
    na = config.n_axial
    rest = (jnp.zeros(na, dtype), jnp.zeros(na, dtype), modal.Yrest, jnp.zeros_like(Yrest))
    W1, Y1, _, _ = rates(modal, 1.0, *rest)
    W0, Y0, _, _ = rates(modal, 0.0, *rest)
    Wa, Ya = W1 - W0, Y1 - Y0
    return eqx.tree_at(
        lambda m: (m.seat_Wa, m.seat_Ya, m.seat_dPda),
        modal,
        (Wa, Ya, base_force(modal, 1.0, Wa) - base_force(modal, 0.0, jnp.zeros_like(Wa))),
        is_leaf=lambda x: x is None,
    )


def accelerations(modal: Modal, a, W, Wd, Y, Yd, internal=None):
    """Modal accelerations (W'', Y'') and the quadrature-point axial force P(x_q).

    ``internal``: the SLS internal strains (Z, Q) (``split_internal``); None: zero (the
    instantaneous response). ``rates`` gives their rates and the dissipated power."""
    Wdd, Ydd, P, _ = rates(modal, a, W, Wd, Y, Yd, internal)
    return Wdd, Ydd, P


def _bending_solve(modal: Modal, Fb):
    return Fb / modal.mb if modal.mb_inv is None else modal.mb_inv @ Fb


def rates(modal: Modal, a, W, Wd, Y, Yd, internal=None):
    """(W'', Y'', P(x_q), extra): the accelerations, the axial force at the quadrature
    points, and for the viscoelastic models the rates of the internal states
    [dissipated power, Z', Q'] (``extra`` is None for the elastic model).

    The four quadrature mat-vecs are the cost of a step. The bending ones use the
    property-independent d psi / d xi (then divide by L), so a batch over properties shares
    one matrix and vmap turns them into matrix-matrix products; the axial matrix depends on
    lam_bar through beta and is per sample, stored in both layouts so that neither product
    transposes it at every stage.

    Kelvin-Voigt: the axial force is P = -(eps + tau eps_t), eps_t = w_t' + y' y_t', and the
    bending stiffness force -kb (Y - Y_rest + tau Y'): two more mat-vecs (w_t', y_t').

    Standard linear solid: N = eps - g q, tau q_t + q = eps (g = 1 - E_inf/E). The internal
    strain q is kept in the axial strain modes phi_n' (orthogonal: int phi_n' phi_m' dx =
    k_n delta_nm): Z_n = int q phi_n' dx obeys tau Z_n' + Z_n = S_n = int eps phi_n' dx, the
    projection commuting with the pointwise-in-x hereditary law, so the axial equation
    (which needs only int q phi_n') is exact; the bending coupling int P y' psi_j' uses the
    projected q = sum Z_n phi_n' / k_n (converging with n_axial). The bending part is linear
    and diagonal in the modes: tau Q_j' + Q_j = Y_j - Y_rest,j, moment force +g kb Q.
    Hereditary integral discretised as these first-order ODEs in the solver's own steps (no
    convolution history is stored). Dissipated power: g tau (sum Z'^2 / k + kb Q'^2)."""
    ve = modal.viscoelastic
    dy = (modal.dpsi_xi @ Y) / modal.L
    f = 0.5 * (dy**2 - modal.dy0**2)
    Yb = Y - modal.Yrest
    damp_a = 2 * modal.zeta_a * modal.omega_a * modal.m * Wd
    # modal damping + the restraint's dashpot c G Y' (G = L I); its spring -k G (Y - Y_rest)
    damp_b = 2 * modal.zeta_b * modal.omega_b * modal.mb * Yd + modal.cr * modal.L * Yd
    restraint = modal.kr * modal.L * Yb
    if ve == "elastic":
        P = -(modal.dphi @ W + f)
        Fa = -a * modal.b - modal.k * W - modal.dphiT @ (modal.wq * f)
        Fa = Fa - damp_a
        Fb = -modal.kb * Yb + (modal.wq * P * dy) @ modal.dpsi_xi / modal.L
        Fb = Fb - damp_b - restraint
        return Fa / modal.m, _bending_solve(modal, Fb), P, None
    power = jnp.sum(damp_a * Wd) + jnp.sum(damp_b * Yd)
    if ve == "kelvin_voigt":
        tau = modal.tau_kv
        dwt = modal.dphi @ Wd
        ft = dy * ((modal.dpsi_xi @ Yd) / modal.L)
        P = -(modal.dphi @ W + f + tau * (dwt + ft))
        Fa = -a * modal.b - modal.k * (W + tau * Wd)
        Fa = Fa - modal.dphiT @ (modal.wq * (f + tau * ft)) - damp_a
        Fb = -modal.kb * (Yb + tau * Yd) + (modal.wq * P * dy) @ modal.dpsi_xi / modal.L
        Fb = Fb - damp_b - restraint
        power = power + tau * (
            jnp.sum(modal.k * Wd**2)
            + jnp.sum(modal.wq * (2 * dwt + ft) * ft)
            + jnp.sum(modal.kb * Yd**2)
        )
        extra = power[None]
    else:  # sls
        na = modal.beta.shape[0]
        Z, Q = (jnp.zeros(na, W.dtype), jnp.zeros_like(Y)) if internal is None else internal
        g, tau = modal.g_sls, modal.tau_sls
        S = modal.k * W + modal.dphiT @ (modal.wq * f)
        P = -(modal.dphi @ (W - g * Z / modal.k) + f)
        Fa = -a * modal.b - S + g * Z - damp_a
        Fb = -modal.kb * (Yb - g * Q) + (modal.wq * P * dy) @ modal.dpsi_xi / modal.L
        Fb = Fb - damp_b - restraint
        Zd = (S - Z) / tau
        Qd = (Yb - Q) / tau
        power = power + g * tau * (jnp.sum(Zd**2 / modal.k) + jnp.sum(modal.kb * Qd**2))
        extra = jnp.concatenate([power[None], Zd, Qd])
    return Fa / modal.m, _bending_solve(modal, Fb), P, extra


def split_state(modal: Modal, state: Float[Array, " n"]):
    """(W, W', Y, Y', [v_b, U_b, work]) from the flat state vector."""
    na, nb = modal.beta.shape[0], modal.n_bending
    W, Wd, Y, Yd, aux, _ = jnp.split(state, np.cumsum([na, na, nb, nb, 3]))
    return W, Wd, Y, Yd, aux


def split_internal(modal: Modal, state: Float[Array, " n"]):
    """(dissipated energy, SLS internal strains (Z, Q) or None) from the flat state; the
    dissipated energy is None for the elastic model (no such state)."""
    na, nb = modal.beta.shape[0], modal.n_bending
    n0 = 2 * na + 2 * nb + 3
    rest = state[n0 : n0 + modal.n_internal]
    if modal.viscoelastic == "elastic":
        return None, None
    if modal.viscoelastic == "kelvin_voigt":
        return rest[0], None
    return rest[0], (rest[1 : 1 + na], rest[1 + na :])


def split_seat(modal: Modal, state: Float[Array, " n"]):
    """(V_s, U_s), the seat pan's velocity and position (the last two states), or None for
    the rigid seat (no such states)."""
    if modal.seat == "rigid":
        return None
    return state[-2], state[-1]


def seat_accelerations(modal: Modal, state):
    """seat='cushion': (a_b, F_c, W'', Y'', P(x_q), extra) at a state, where a_b is the
    base's acceleration, F_c = k_c (U_s - U_b) + c_c (V_s - V_b) the cushion's force
    (compression > 0) and the rest as ``rates`` at a = a_b. The seat pan's acceleration
    enters only through the seat states' rates (``vector_field``).

    The accelerations are affine in a: (W'', Y'') = R_0 + a R_a with R_0 = ``rates`` at
    a = 0 and R_a = (``Modal.seat_Wa``, ``seat_Ya``); then P(0) = P_0(0) + a dP(0)/da and
    m_p a = F_c - P(0) give a = (F_c - P_0(0)) / (m_p + dP(0)/da)."""
    W, Wd, Y, Yd, aux = split_state(modal, state)
    _, internal = split_internal(modal, state)
    seat = split_seat(modal, state)
    Wa, Ya, dPda = modal.seat_Wa, modal.seat_Ya, modal.seat_dPda
    assert seat is not None and Wa is not None and Ya is not None and dPda is not None
    Vs, Us = seat
    vb, Ub = aux[0], aux[1]
    Fc = modal.kc * (Us - Ub) + modal.cc * (Vs - vb)
    Wdd0, Ydd0, P, extra = rates(modal, 0.0, W, Wd, Y, Yd, internal)
    ab = (Fc - base_force(modal, 0.0, Wdd0)) / (modal.mp + dPda)
    return ab, Fc, Wdd0 + ab * Wa, Ydd0 + ab * Ya, P, extra


def vector_field(t, state, args):
    """diffrax vector field on the flat state [W, W', Y, Y', v_b, U_b, work] (length
    2 na + 2 nb + 3), followed for the viscoelastic models by the dissipated energy and
    (SLS) the internal strains [Z, Q] (``Modal.n_internal``), and with a seat cushion by
    the seat pan's [V_s, U_s] (``Modal.n_seat``; v_b, U_b are then the base's own degree of
    freedom and work is the seat pan's, int F_c V_s dt); time non-dimensional.

    One flat array rather than a tuple of five: the solver's own per-step arithmetic (stage
    sums, error norm, interpolation, the vmapped while loop's selects) is one op per leaf, and
    at these sizes that bookkeeping costs as much as the right-hand side (benchmarks/)."""
    modal, pulse, tunit, aunit = args
    W, Wd, Y, Yd, aux = split_state(modal, state)
    a = pulse(t * tunit) / aunit
    if modal.seat == "cushion":
        return _cushion_field(modal, a, state)
    _, internal = split_internal(modal, state)
    Wdd, Ydd, _, extra = rates(modal, a, W, Wd, Y, Yd, internal)
    P0 = base_force(modal, a, Wdd)
    vb = aux[0]
    parts = [Wd, Wdd, Yd, Ydd, jnp.stack([a, vb, P0 * vb])]
    return jnp.concatenate(parts if extra is None else parts + [extra])


def _cushion_field(modal: Modal, a_s, state):
    """``vector_field`` with a seat cushion: [W', W'', Y', Y'', a_b, v_b, F_c V_s,
    (dissipated power + c_c (V_s - V_b)^2, Z', Q'), a_s, V_s]. The work state is the seat
    pan's work int F_c V_s dt on everything above it."""
    W, Wd, Y, Yd, aux = split_state(modal, state)
    ab, Fc, Wdd, Ydd, _, extra = seat_accelerations(modal, state)
    seat = split_seat(modal, state)
    assert seat is not None
    Vs = seat[0]
    vb = aux[0]
    parts = [Wd, Wdd, Yd, Ydd, jnp.stack([ab, vb, Fc * Vs])]
    if extra is not None:
        parts.append(extra.at[0].add(modal.cc * (Vs - vb) ** 2))
    parts.append(jnp.stack([a_s, Vs]))
    return jnp.concatenate(parts)


def initial_state(modal: Modal) -> Float[Array, " n"]:
    """At rest in the stress-free shape: W = W' = 0, Y = Y_rest, Y' = 0, base at rest (and
    no dissipated energy, no internal strain; the seat pan at rest, the cushion unloaded:
    like the paper's column, no 1 G preload)."""
    na, nb = modal.beta.shape[0], modal.n_bending
    z = jnp.zeros
    dtype = modal.L.dtype
    n_after = nb + 3 + modal.n_internal + modal.n_seat
    return jnp.concatenate([z(2 * na, dtype), modal.Yrest, z(n_after, dtype)])


def base_force(modal: Modal, a, Wdd):
    """P(0) by momentum balance of the whole column and end mass:
    P(0) = int u_tt dx + lam u_tt(L) = a (L + lam) + b . W''."""
    return a * (modal.L + modal.lam) + modal.b @ Wdd


def head_acceleration(modal: Modal, a, Wdd):
    return a + modal.phiL @ Wdd


def axial_force_integral(modal: Modal, a, Wdd, xi):
    """P(x) = lam u_tt(L) + int_x^L u_tt dx' (momentum balance of the part above x).

    Converges like the modal accelerations integrated once, much faster than the modal
    series -(w' + f) near the wave fronts sent out by a sudden onset."""
    xi = jnp.asarray(xi, modal.beta.dtype)
    head = modal.lam * head_acceleration(modal, a, Wdd)
    lead = (1,) * xi.ndim
    shape = jnp.cos(jnp.multiply.outer(xi, modal.beta)) - jnp.cos(modal.beta).reshape(
        lead + modal.beta.shape
    )
    weights = (modal.L / modal.beta).reshape(lead + modal.beta.shape)
    return head + a * modal.L * (1 - xi) + (shape * weights) @ Wdd


def energy_terms(modal: Modal, state):
    """(kinetic, stored) energy of the discrete system, non-dimensional (unit A E r);
    ``state`` is the flat state vector of ``vector_field``. Kinetic: with the rotary term
    omega^2/2 int (y_t')^2 dx. Stored: the strain energy, for the SLS its free energy
    psi = strain - g sum_n (S_n Z_n - Z_n^2/2) / k_n - g sum_j kb_j (Yb_j Q_j - Q_j^2/2),
    for which d(kinetic + psi)/dt = base power - dissipated power exactly. The restraint's
    spring energy is stored energy; with a seat cushion the kinetic energy has the base
    mass's m_p v_b^2 / 2 and the stored energy the cushion's k_c (U_s - U_b)^2 / 2, and the
    input power is the seat pan's F_c V_s."""
    W, Wd, Y, Yd, aux = split_state(modal, state)
    vb = aux[0]
    bend_kin = (
        jnp.sum(modal.mb * Yd**2)
        if modal.rot is None
        else (modal.L * jnp.sum(Yd**2) + Yd @ (modal.rot @ Yd))
    )
    kinetic = (
        0.5 * vb**2 * (modal.L + modal.lam)
        + vb * (modal.b @ Wd)
        + 0.5 * jnp.sum(modal.m * Wd**2)
        + 0.5 * bend_kin
    )
    dy = (modal.dpsi_xi @ Y) / modal.L
    f = 0.5 * (dy**2 - modal.dy0**2)
    dw = modal.dphi @ W
    Yb = Y - modal.Yrest
    strain = (
        0.5 * jnp.sum(modal.k * W**2)
        + jnp.sum(modal.wq * (dw * f + 0.5 * f**2))
        + 0.5 * jnp.sum(modal.kb * Yb**2)
    )
    strain = strain + 0.5 * modal.kr * modal.L * jnp.sum(Yb**2)  # the restraint's spring
    seat = split_seat(modal, state)
    if seat is not None:  # the base mass and the cushion's spring
        kinetic = kinetic + 0.5 * modal.mp * vb**2
        strain = strain + 0.5 * modal.kc * (seat[1] - aux[1]) ** 2
    _, internal = split_internal(modal, state)
    if internal is not None:
        Z, Q = internal
        S = modal.k * W + modal.dphiT @ (modal.wq * f)
        strain = strain - modal.g_sls * (
            jnp.sum((S * Z - 0.5 * Z**2) / modal.k) + jnp.sum(modal.kb * (Yb * Q - 0.5 * Q**2))
        )
    return kinetic, strain


def bending_stress_coords(modal: Modal, state):
    """Coefficients of the moment's curvature M / (E I) in the modes psi_j'' / L^2:
    Y - Y_rest (elastic), + tau Y' (Kelvin-Voigt), - g Q (SLS)."""
    _, _, Y, Yd, _ = split_state(modal, state)
    Yb = Y - modal.Yrest
    if modal.viscoelastic == "kelvin_voigt":
        return Yb + modal.tau_kv * Yd
    _, internal = split_internal(modal, state)
    if internal is not None:
        return Yb - modal.g_sls * internal[1]
    return Yb
