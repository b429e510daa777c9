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
* head-torso eccentricity (properties ``head_offset`` e, ``head_inertia`` J; the paper's
  "bending moment contribution of the head-torso mass eccentricities"): the mass centre sits
  at lateral offset e from the top, so with the top's rotation theta = y'(L) its axial
  position is L + w(L) - e theta (moderate rotations: e (cos theta - 1) and e theta^3 / 6
  dropped). Its kinetic energy 1/2 lam (v_b + w_t(L) - e theta_t)^2 + 1/2 J theta_t^2 adds
  -lam e (v_b + w_t(L)) theta_t + (lam e^2 + J) theta_t^2 / 2 to the modes' own; Lagrange's
  equations (v_b cancels)

      m_n W_n'' - lam e phi_n(L) theta''                             = Fa_n
      B Y'' + (lam e^2 + J) dpsiL theta'' - lam e dpsiL (phiL . W'') = Fb + lam e a dpsiL

  (dpsiL_j = psi_j'(L)), i.e. the top carries the moment M_e = lam e (a + w_tt(L) - e
  theta_tt) - J theta_tt, the natural boundary condition (y - y0)''(L) = M_e. The rank-2
  mass coupling is solved in closed form (``_solve_masses``); the base force gains
  -lam e theta'' (momentum of the mass centre). Pinned ends only: the clamped modes have
  psi_j'(L) = 0, the clamp reacts the moment, and nothing is carried. Stress outputs recover
  the moment at the top (``_solve._mode_values``), which the sine series puts at 0.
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


class ModelConfig(eqx.Module):
    """Discretisation sizes and the material model (static: they shape arrays or the
    program; changing them recompiles). ``viscoelastic``: 'elastic' (the paper's), or
    'kelvin_voigt' / 'sls' (see the module docstring), which add right-hand-side work and
    states and so are a static switch: the elastic program is the paper's, unchanged."""

    n_axial: int = eqx.field(static=True, default=32)
    n_bending: int = eqx.field(static=True, default=32)
    supports: str = eqx.field(static=True, default="pinned")
    n_quad: int = eqx.field(static=True, default=0)  # 0: default_quadrature(...)
    viscoelastic: str = eqx.field(static=True, default="elastic")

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
    ecc: Float[Array, ""]  # head-torso mass centre's lateral offset e / r
    J_head: Float[Array, ""]  # its moment of inertia J / (mu A r^3)
    dpsiL: Float[Array, " nb"] | None  # pinned: psi_j'(L), the top's slope per mode
    top_g: Float[Array, " nb"] | None  # pinned: B^-1 dpsiL (B the bending mass matrix)
    top_sa: Float[Array, ""]  # sum phiL^2 / m (the top's axial modal flexibility)
    top_sb: Float[Array, ""]  # dpsiL . B^-1 dpsiL (the top's rotational one; 0 clamped)
    supports: str = eqx.field(static=True)
    n_bending: int = eqx.field(static=True)
    viscoelastic: str = eqx.field(static=True, default="elastic")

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
    # head-torso eccentricity: the top's slope psi_j'(L) (pinned; the clamped modes have
    # psi_j'(L) = 0 exactly, the clamp reacts the moment, so nothing is carried for them)
    dpsiL = top_g = None
    top_sb = jnp.zeros((), dtype)
    if config.supports == "pinned":
        dpsiL = jnp.asarray(bending_basis("pinned", config.n_bending, (1.0,))[1][0], dtype) / L
        top_g = dpsiL / mb
        top_sb = dpsiL @ top_g
    return Modal(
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
        ecc=props.head_offset_nd.astype(dtype),
        J_head=props.head_inertia_nd.astype(dtype),
        dpsiL=dpsiL,
        top_g=top_g,
        top_sa=jnp.sum(sb**2 / m),
        top_sb=top_sb,
        supports=config.supports,
        n_bending=config.n_bending,
        viscoelastic=config.viscoelastic,
    )


def accelerations(modal: Modal, a, W, Wd, Y, Yd, internal=None):
    """Modal accelerations (W'', Y'') and the quadrature-point axial force P(x_q).

    ``internal``: the SLS internal strains (Z, Q) (``split_internal``); None: zero (the
    instantaneous response). ``rates`` gives their rates and the dissipated power."""
    Wdd, Ydd, P, _ = rates(modal, a, W, Wd, Y, Yd, internal)
    return Wdd, Ydd, P


def _bending_solve(modal: Modal, Fb):
    return Fb / modal.mb if modal.mb_inv is None else modal.mb_inv @ Fb


def _solve_masses(modal: Modal, a, Fa, Fb):
    """(W'', Y'') from the generalised forces: the diagonal axial and the bending mass
    matrices, plus (pinned ends) the head-torso eccentricity's rank-2 coupling

        m W'' - lam e phiL theta''                        = Fa
        B Y'' + (lam e^2 + J) dpsiL theta'' - lam e dpsiL u = Fb + lam e a dpsiL

    (u = phiL . W'', theta'' = dpsiL . Y''), solved in closed form: with u0 = phiL . Fa/m and
    theta0 = dpsiL . B^-1 Fb + lam e a s_b, theta'' = (theta0 + s_b lam e u0) /
    (1 + s_b (lam e^2 (1 - lam s_a) + J)), u = u0 + lam e s_a theta''. Two dot products and
    two axpys; at e = J = 0 the added terms are exact zeros (x + 0 y = x), so the
    arithmetic is the plain diagonal solve's, bit for bit."""
    Wdd = Fa / modal.m
    Ydd = _bending_solve(modal, Fb)
    if modal.dpsiL is None or modal.top_g is None:
        return Wdd, Ydd
    le = modal.lam * modal.ecc
    c = le * modal.ecc + modal.J_head
    sa, sb = modal.top_sa, modal.top_sb
    u0 = modal.phiL @ Wdd
    theta0 = modal.dpsiL @ Ydd + le * a * sb
    thdd = (theta0 + sb * le * u0) / (1 + sb * (c - le * le * sa))
    u = u0 + le * sa * thdd
    Wdd = Wdd + (le * thdd) * (modal.phiL / modal.m)
    Ydd = Ydd + (le * (a + u) - c * thdd) * modal.top_g
    return Wdd, Ydd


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
    damp_b = 2 * modal.zeta_b * modal.omega_b * modal.mb * Yd
    if ve == "elastic":
        P = -(modal.dphi @ W + f)
        Fa = -a * modal.b - modal.k * W - modal.dphiT @ (modal.wq * f)
        Fa = Fa - damp_a
        Fb = -modal.kb * Yb + (modal.wq * P * dy) @ modal.dpsi_xi / modal.L
        Fb = Fb - damp_b
        return *_solve_masses(modal, a, Fa, Fb), P, None
    power = jnp.sum(damp_a * Wd) + jnp.sum(damp_b * Yd)
    if ve == "kelvin_voigt":
        tau = modal.tau_kv
        dwt = modal.dphi @ Wd
        ft = dy * ((modal.dpsi_xi @ Yd) / modal.L)
        P = -(modal.dphi @ W + f + tau * (dwt + ft))
        Fa = -a * modal.b - modal.k * (W + tau * Wd)
        Fa = Fa - modal.dphiT @ (modal.wq * (f + tau * ft)) - damp_a
        Fb = -modal.kb * (Yb + tau * Yd) + (modal.wq * P * dy) @ modal.dpsi_xi / modal.L
        Fb = Fb - damp_b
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
        Fb = Fb - damp_b
        Zd = (S - Z) / tau
        Qd = (Yb - Q) / tau
        power = power + g * tau * (jnp.sum(Zd**2 / modal.k) + jnp.sum(modal.kb * Qd**2))
        extra = jnp.concatenate([power[None], Zd, Qd])
    return *_solve_masses(modal, a, Fa, Fb), P, extra


def split_state(modal: Modal, state: Float[Array, " n"]):
    """(W, W', Y, Y', [v_b, U_b, work]) from the flat state vector."""
    na, nb = modal.beta.shape[0], modal.n_bending
    W, Wd, Y, Yd, aux, _ = jnp.split(state, np.cumsum([na, na, nb, nb, 3]))
    return W, Wd, Y, Yd, aux


def split_internal(modal: Modal, state: Float[Array, " n"]):
    """(dissipated energy, SLS internal strains (Z, Q) or None) from the flat state; the
    dissipated energy is None for the elastic model (no such state)."""
    na, nb = modal.beta.shape[0], modal.n_bending
    rest = state[2 * na + 2 * nb + 3 :]
    if modal.viscoelastic == "elastic":
        return None, None
    if modal.viscoelastic == "kelvin_voigt":
        return rest[0], None
    return rest[0], (rest[1 : 1 + na], rest[1 + na :])


def vector_field(t, state, args):
    """diffrax vector field on the flat state [W, W', Y, Y', v_b, U_b, work] (length
    2 na + 2 nb + 3), followed for the viscoelastic models by the dissipated energy and
    (SLS) the internal strains [Z, Q] (``Modal.n_internal``); time non-dimensional.

    One flat array rather than a tuple of five: the solver's own per-step arithmetic (stage
    sums, error norm, interpolation, the vmapped while loop's selects) is one op per leaf, and
    at these sizes that bookkeeping costs as much as the right-hand side (benchmarks/)."""
    modal, pulse, tunit, aunit = args
    W, Wd, Y, Yd, aux = split_state(modal, state)
    a = pulse(t * tunit) / aunit
    _, internal = split_internal(modal, state)
    Wdd, Ydd, _, extra = rates(modal, a, W, Wd, Y, Yd, internal)
    P0 = base_force(modal, a, Wdd, Ydd)
    vb = aux[0]
    parts = [Wd, Wdd, Yd, Ydd, jnp.stack([a, vb, P0 * vb])]
    return jnp.concatenate(parts if extra is None else parts + [extra])


def initial_state(modal: Modal) -> Float[Array, " n"]:
    """At rest in the stress-free shape: W = W' = 0, Y = Y_rest, Y' = 0, base at rest (and
    no dissipated energy, no internal strain)."""
    na, nb = modal.beta.shape[0], modal.n_bending
    z = jnp.zeros
    dtype = modal.L.dtype
    return jnp.concatenate([z(2 * na, dtype), modal.Yrest, z(nb + 3 + modal.n_internal, dtype)])


def top_rotation(modal: Modal, Y):
    """theta = y'(L) = dpsiL . Y, the top's slope (of Y, Y' or Y''); 0 for clamped ends."""
    if modal.dpsiL is None:
        return jnp.zeros((), modal.L.dtype)
    return modal.dpsiL @ Y


def base_force(modal: Modal, a, Wdd, Ydd):
    """P(0) by momentum balance of the whole column and end mass:
    P(0) = int u_tt dx + lam (axial acceleration of the mass centre)
         = a (L + lam) + b . W'' - lam e theta''."""
    out = a * (modal.L + modal.lam) + modal.b @ Wdd
    if modal.dpsiL is None:
        return out
    return out - modal.lam * modal.ecc * top_rotation(modal, Ydd)


def head_acceleration(modal: Modal, a, Wdd, Ydd):
    """Axial acceleration of the head-torso mass centre, a + w_tt(L) - e theta_tt (the top's
    a + w_tt(L) when e = 0)."""
    out = a + modal.phiL @ Wdd
    if modal.dpsiL is None:
        return out
    return out - modal.ecc * top_rotation(modal, Ydd)


def head_moment(modal: Modal, a, Wdd, Ydd):
    """M_e = lam e (a + w_tt(L) - e theta_tt) - J theta_tt: the moment the head-torso mass
    puts on the column's top (non-dimensional, unit A E r; = the curvature change there for
    pinned ends, the weak form's natural boundary condition). 0 for clamped ends."""
    if modal.dpsiL is None:
        return jnp.zeros((), modal.L.dtype)
    thdd = top_rotation(modal, Ydd)
    return modal.lam * modal.ecc * head_acceleration(modal, a, Wdd, Ydd) - modal.J_head * thdd


def axial_force_integral(modal: Modal, a, Wdd, Ydd, xi):
    """P(x) = lam u_tt(mass centre) + int_x^L u_tt dx' (momentum balance of the part above
    x; the mass centre's axial acceleration is a + w_tt(L) - e theta_tt).

    Converges like the modal accelerations integrated once, much faster than the modal
    series -(w' + f) near the wave fronts sent out by a sudden onset."""
    xi = jnp.asarray(xi, modal.beta.dtype)
    head = modal.lam * head_acceleration(modal, a, Wdd, Ydd)
    lead = (1,) * xi.ndim
    shape = jnp.cos(jnp.multiply.outer(xi, modal.beta)) - jnp.cos(modal.beta).reshape(
        lead + modal.beta.shape
    )
    weights = (modal.L / modal.beta).reshape(lead + modal.beta.shape)
    return head + a * modal.L * (1 - xi) + (shape * weights) @ Wdd


def energy_terms(modal: Modal, state):
    """(kinetic, stored) energy of the discrete system, non-dimensional (unit A E r);
    ``state`` is the flat state vector of ``vector_field``. Kinetic: with the rotary term
    omega^2/2 int (y_t')^2 dx and the eccentric head-torso mass's
    -lam e (v_b + w_t(L)) theta_t + (lam e^2 + J) theta_t^2 / 2. Stored: the strain energy,
    for the SLS its free energy
    psi = strain - g sum_n (S_n Z_n - Z_n^2/2) / k_n - g sum_j kb_j (Yb_j Q_j - Q_j^2/2),
    for which d(kinetic + psi)/dt = base power - dissipated power exactly."""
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
    if modal.dpsiL is not None:  # the eccentric mass: 1/2 lam (v - e theta')^2 + 1/2 J theta'^2
        thd = top_rotation(modal, Yd)
        kinetic = kinetic + thd * (
            -modal.lam * modal.ecc * (vb + modal.phiL @ Wd)
            + 0.5 * (modal.lam * modal.ecc**2 + modal.J_head) * thd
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
