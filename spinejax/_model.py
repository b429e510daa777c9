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
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._basis import axial_roots, bending_basis, default_quadrature, gauss_legendre
from ._errors import OptionError
from ._properties import Properties


class ModelConfig(eqx.Module):
    """Discretisation sizes (static: they shape arrays; changing them recompiles)."""

    n_axial: int = eqx.field(static=True, default=32)
    n_bending: int = eqx.field(static=True, default=32)
    supports: str = eqx.field(static=True, default="pinned")
    n_quad: int = eqx.field(static=True, default=0)  # 0: default_quadrature(...)

    def __check_init__(self):
        if not isinstance(self.n_axial, int) or self.n_axial < 1:
            raise OptionError(f"n_axial: got {self.n_axial!r}, expected an integer >= 1")
        if not isinstance(self.n_bending, int) or self.n_bending < 1:
            raise OptionError(f"n_bending: got {self.n_bending!r}, expected an integer >= 1")
        if self.supports not in ("pinned", "clamped"):
            raise OptionError(f"supports: got {self.supports!r}, expected 'pinned' or 'clamped'")
        if not isinstance(self.n_quad, int) or self.n_quad < 0:
            raise OptionError(f"n_quad: got {self.n_quad!r}, expected an integer >= 0 (0 = auto)")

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
    kb: Float[Array, " nb"]  # bending modal stiffnesses (modal mass is L)
    Yrest: Float[Array, " nb"]  # coefficients of the stress-free shape y0
    dy0: Float[Array, " q"]  # y0'(x_q)
    zeta_a: Float[Array, ""]
    zeta_b: Float[Array, ""]
    supports: str = eqx.field(static=True)
    n_bending: int = eqx.field(static=True)

    @property
    def omega_a(self):
        return self.beta / self.L

    @property
    def omega_b(self):
        return jnp.sqrt(self.kb / self.L)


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
        Yrest=Yrest,
        dy0=(dpsi_xi @ Yrest) / L,
        zeta_a=props.zeta_axial.astype(dtype),
        zeta_b=props.zeta_bending.astype(dtype),
        supports=config.supports,
        n_bending=config.n_bending,
    )


def accelerations(modal: Modal, a, W, Wd, Y, Yd):
    """Modal accelerations (W'', Y'') and the quadrature-point axial force P(x_q).

    The four quadrature mat-vecs are the cost of a step. The bending ones use the
    property-independent d psi / d xi (then divide by L), so a batch over properties shares
    one matrix and vmap turns them into matrix-matrix products; the axial matrix depends on
    lam_bar through beta and is per sample, stored in both layouts so that neither product
    transposes it at every stage."""
    dy = (modal.dpsi_xi @ Y) / modal.L
    f = 0.5 * (dy**2 - modal.dy0**2)
    P = -(modal.dphi @ W + f)
    Fa = -a * modal.b - modal.k * W - modal.dphiT @ (modal.wq * f)
    Fa = Fa - 2 * modal.zeta_a * modal.omega_a * modal.m * Wd
    Fb = -modal.kb * (Y - modal.Yrest) + (modal.wq * P * dy) @ modal.dpsi_xi / modal.L
    Fb = Fb - 2 * modal.zeta_b * modal.omega_b * modal.L * Yd
    return Fa / modal.m, Fb / modal.L, P


def split_state(modal: Modal, state: Float[Array, " n"]):
    """(W, W', Y, Y', [v_b, U_b, work]) from the flat state vector."""
    na, nb = modal.beta.shape[0], modal.n_bending
    W, Wd, Y, Yd, aux = jnp.split(state, np.cumsum([na, na, nb, nb]))
    return W, Wd, Y, Yd, aux


def vector_field(t, state, args):
    """diffrax vector field on the flat state [W, W', Y, Y', v_b, U_b, work] (length
    2 na + 2 nb + 3); time non-dimensional.

    One flat array rather than a tuple of five: the solver's own per-step arithmetic (stage
    sums, error norm, interpolation, the vmapped while loop's selects) is one op per leaf, and
    at these sizes that bookkeeping costs as much as the right-hand side (benchmarks/)."""
    modal, pulse, tunit, aunit = args
    W, Wd, Y, Yd, aux = split_state(modal, state)
    a = pulse(t * tunit) / aunit
    Wdd, Ydd, _ = accelerations(modal, a, W, Wd, Y, Yd)
    P0 = base_force(modal, a, Wdd)
    vb = aux[0]
    return jnp.concatenate([Wd, Wdd, Yd, Ydd, jnp.stack([a, vb, P0 * vb])])


def initial_state(modal: Modal) -> Float[Array, " n"]:
    """At rest in the stress-free shape: W = W' = 0, Y = Y_rest, Y' = 0, base at rest."""
    na, nb = modal.beta.shape[0], modal.n_bending
    z = jnp.zeros
    dtype = modal.L.dtype
    return jnp.concatenate([z(2 * na, dtype), modal.Yrest, z(nb + 3, dtype)])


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
    """(kinetic, strain) energy of the discrete system, non-dimensional (unit A E r);
    ``state`` is the flat state vector of ``vector_field``."""
    W, Wd, Y, Yd, aux = split_state(modal, state)
    vb = aux[0]
    kinetic = (
        0.5 * vb**2 * (modal.L + modal.lam)
        + vb * (modal.b @ Wd)
        + 0.5 * jnp.sum(modal.m * Wd**2)
        + 0.5 * modal.L * jnp.sum(Yd**2)
    )
    dy = (modal.dpsi_xi @ Y) / modal.L
    f = 0.5 * (dy**2 - modal.dy0**2)
    dw = modal.dphi @ W
    strain = (
        0.5 * jnp.sum(modal.k * W**2)
        + jnp.sum(modal.wq * (dw * f + 0.5 * f**2))
        + 0.5 * jnp.sum(modal.kb * (Y - modal.Yrest) ** 2)
    )
    return kinetic, strain
