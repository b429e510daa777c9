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
* another material (``SolveOptions.material``, a component: ``_components.material``):
  ``KelvinVoigt`` (sigma = E (eps + tau eps_t), ``kv_tau``) on the axial strain
  eps = w' + f and on the curvature, ``SLS``, a standard linear solid
  sigma = E eps - (E - E_inf) q, tau q_t + q = eps (``sls_tau``, ``sls_ratio`` =
  E_inf / E) with modal internal strains, or a law of one's own (``ElasticLaw``). The
  viscoelastic laws' dissipated energy is integrated along as a state;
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
  the moment at the top (``_solve.outputs._mode_values``), which the sine series puts at 0.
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

from .._basis import (
    axial_roots,
    bending_basis,
    bending_slope_gram,
    default_quadrature,
    gauss_legendre,
)
from .._components.head import PointMass
from .._components.material import Elastic, Material
from .._components.material import material as as_material
from .._components.restraint import LinearRestraint, Restraint
from .._components.restraint import restraint as as_restraint
from .._components.seat import Rigid, Seat
from .._components.seat import seat as as_seat
from .._errors import OptionError
from .._inputs.properties import Properties
from .dynamics import Modal, base_force, rates


class ModelConfig(eqx.Module):
    """Discretisation sizes and the model's structure (static: they shape arrays or the
    program; changing them recompiles; the material and the seat are components,
    ``assemble``'s ``material`` and ``seat``; the kinematics is one too, ``SolveOptions``')."""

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


def default_shape(config: ModelConfig) -> np.ndarray:
    """Coefficients of the default stress-free shape with unit mid-span offset:
    sin(pi x/L) for pinned ends (the paper's), sin^2(pi x/L) for clamped ends."""
    xq, _ = gauss_legendre(config.quad)
    return bending_basis(config.supports, config.n_bending, tuple(xq))[4]


def assemble(
    props: Properties,
    config: ModelConfig,
    shape: Float[Array, " nb"] | None = None,
    material: Material | str | None = None,
    seat: Seat | str | None = None,
    restraint: Restraint | str | None = None,
) -> Modal:
    """Build the modal system from dimensional properties (differentiable in all of them,
    and in the material's parameters).

    ``shape``: coefficients c_j of the stress-free shape in the bending modes, scaled so that
    y0(x) = Y0 sum_j c_j psi_j(x) / r (non-dimensional); default: ``default_shape(config)``.
    ``material``: the column's law (a ``Material`` or its name; default ``Elastic()``, the
    paper's). ``seat``: what carries the base (a ``Seat`` or its name; default ``Rigid()``,
    the paper's). ``restraint``: the lateral restraint (a ``Restraint`` or its name; default
    ``LinearRestraint()``, of the properties ``restraint_stiffness`` and ``restraint_damping``,
    0 in the paper). ``SolveOptions.components`` holds the three, by these names.
    """
    dtype = jnp.result_type(props.E)
    L = props.L_nd
    head = PointMass().prepare(props)
    lam = head.ratio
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
    # head-torso eccentricity: the top's slope psi_j'(L) (pinned; the clamped modes have
    # psi_j'(L) = 0 exactly, the clamp reacts the moment, so nothing is carried for them)
    dpsiL = top_g = None
    top_sb = jnp.zeros((), dtype)
    if config.supports == "pinned":
        dpsiL = jnp.asarray(bending_basis("pinned", config.n_bending, (1.0,))[1][0], dtype) / L
        top_g = dpsiL / mb
        top_sb = dpsiL @ top_g
    modal = Modal(
        L=L,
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
        material=(Elastic() if material is None else as_material(material)).prepare(props),
        head=head,
        dpsiL=dpsiL,
        top_g=top_g,
        top_sa=jnp.sum(sb**2 / m),
        top_sb=top_sb,
        restraint=(LinearRestraint() if restraint is None else as_restraint(restraint)).prepare(
            props
        ),
        seat=(Rigid() if seat is None else as_seat(seat)).prepare(props),
        supports=config.supports,
        n_bending=config.n_bending,
    )
    if modal.seat.rigid:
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
        (
            Wa,
            Ya,
            base_force(modal, 1.0, Wa, Ya)
            - base_force(modal, 0.0, jnp.zeros_like(Wa), jnp.zeros_like(Ya)),
        ),
        is_leaf=lambda x: x is None,
    )
