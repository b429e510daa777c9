"""The assembled modal system (``Modal``, built by ``_model.modal.assemble``) and its equations of
motion: the accelerations and their mass solve, the diffrax vector field on the flat state,
the forces by momentum balance, the energies, the moment's coordinates. The equations
themselves, and the refinements' terms, are in ``_model.modal``'s docstring. ``Modal`` lives here,
with the functions that read it, so that ``_model.modal`` (which assembles it, and computes the
cushion's unit response with ``rates``) imports this module and not the other way round."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._components.head import PointMass
from .._components.material import Material
from .._components.restraint import Restraint
from .._components.seat import Seat


class Modal(eqx.Module):
    """The assembled non-dimensional modal system for one set of properties (all traced)."""

    L: Float[Array, ""]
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
    material: Material  # the column's law, prepared (non-dimensional parameters)
    head: PointMass  # the head-torso mass, prepared (its ratio lam, offset e, inertia J)
    dpsiL: Float[Array, " nb"] | None  # pinned: psi_j'(L), the top's slope per mode
    top_g: Float[Array, " nb"] | None  # pinned: B^-1 dpsiL (B the bending mass matrix)
    top_sa: Float[Array, ""]  # sum phiL^2 / m (the top's axial modal flexibility)
    top_sb: Float[Array, ""]  # dpsiL . B^-1 dpsiL (the top's rotational one; 0 clamped)
    restraint: Restraint  # the lateral restraint, prepared (non-dimensional parameters)
    seat: Seat  # what carries the base, prepared (non-dimensional parameters)
    supports: str = eqx.field(static=True)
    n_bending: int = eqx.field(static=True)
    # a seat with states (a cushion): the accelerations (W'', Y'') of a unit base
    # acceleration at rest and dP(0)/da = base_force(1, W''_a) (``seat_accelerations``);
    # None for the rigid seat
    seat_Wa: Float[Array, " na"] | None = None
    seat_Ya: Float[Array, " nb"] | None = None
    seat_dPda: Float[Array, ""] | None = None

    @property
    def lam(self):
        """The head-torso mass lam_bar L / r (unit mu A r): the axial modes' end mass."""
        return self.head.ratio

    @property
    def omega_a(self):
        return self.beta / self.L

    @property
    def omega_b(self):
        """Bending modal frequencies sqrt((kb + k_r L) / mb) of the straight column on its
        restraint (k_r L: the restraint's modal stiffness, G = L I), the damping ratios'
        reference, so that ``zeta_bending`` stays each mode's fraction of critical damping
        with a restraint (exact for pinned ends; for clamped ends with rotary inertia, of
        the diagonal of the mass matrix)."""
        return jnp.sqrt((self.kb + self.restraint.stiffness() * self.L) / self.mb)

    @property
    def n_internal(self) -> int:
        """States after the base's three: the material's (``Material.n_internal``: the
        dissipated energy first, then a law's internal strains; none for an elastic law)."""
        return self.material.n_internal(self.beta.shape[0], self.n_bending)

    @property
    def n_seat(self) -> int:
        """States of the seat pan after all the others: (V_s, U_s) with a cushion."""
        return self.seat.n_states


def accelerations(modal: Modal, a, W, Wd, Y, Yd, internal=None):
    """Modal accelerations (W'', Y'') and the quadrature-point axial force P(x_q).

    ``internal``: the material's internal states (``split_internal``); None: zero (the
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
    le, c = modal.head.coupling()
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
    points, and for a material with internal states the rates [dissipated power, the law's
    internal rates] (``extra`` is None for an elastic law).

    The material (``Modal.material``, ``_components.material``) gives the stresses'
    generalised forces and P; here the geometric coupling int P y' psi_j' dx, the base's
    inertia load -a b, the modal damping and the restraint are added and the masses solved.
    The four quadrature mat-vecs are the cost of
    a step. The bending ones use the property-independent d psi / d xi (then divide by L),
    so a batch over properties shares one matrix and vmap turns them into matrix-matrix
    products; the axial matrix depends on lam_bar through beta and is per sample, stored in
    both layouts so that neither product transposes it at every stage."""
    dy = (modal.dpsi_xi @ Y) / modal.L
    f = 0.5 * (dy**2 - modal.dy0**2)
    damp_a = 2 * modal.zeta_a * modal.omega_a * modal.m * Wd
    damp_b = 2 * modal.zeta_b * modal.omega_b * modal.mb * Yd
    restraint = modal.restraint.force(modal, Y, Yd)  # ``_components.restraint``
    P, Fa, Fb, power, internal_rates = modal.material.forces(modal, W, Wd, Y, Yd, dy, f, internal)
    Fa = -a * modal.b + Fa - damp_a
    # the geometric coupling int P y' psi_j' dx: the kinematics', whatever the law
    Fb = Fb + (modal.wq * P * dy) @ modal.dpsi_xi / modal.L - damp_b - restraint
    extra = None
    if power is not None:  # a dissipative law: its power and the modal damping's
        power = power + jnp.sum(damp_a * Wd) + jnp.sum(damp_b * Yd)
        power = power + modal.restraint.dissipated_power(modal, Y, Yd)
        extra = jnp.concatenate([power[None], internal_rates])
    return *_solve_masses(modal, a, Fa, Fb), P, extra


def split_state(modal: Modal, state: Float[Array, " n"]):
    """(W, W', Y, Y', [v_b, U_b, work]) from the flat state vector."""
    na, nb = modal.beta.shape[0], modal.n_bending
    W, Wd, Y, Yd, aux, _ = jnp.split(state, np.cumsum([na, na, nb, nb, 3]))
    return W, Wd, Y, Yd, aux


def split_internal(modal: Modal, state: Float[Array, " n"]):
    """(dissipated energy, the law's internal states or None) from the flat state; the
    dissipated energy is None for an elastic law (no such state), the internal states None
    for a law with only the dissipation (Kelvin-Voigt)."""
    na, nb = modal.beta.shape[0], modal.n_bending
    n0 = 2 * na + 2 * nb + 3
    n = modal.n_internal
    if n == 0:
        return None, None
    rest = state[n0 : n0 + n]
    return rest[0], (rest[1:] if n > 1 else None)


def split_seat(modal: Modal, state: Float[Array, " n"]):
    """(V_s, U_s), the seat pan's velocity and position (the last two states), or None for
    the rigid seat (no such states)."""
    if modal.seat.rigid:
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
    Fc = modal.seat.force(Us - Ub, Vs - vb)
    Wdd0, Ydd0, P, extra = rates(modal, 0.0, W, Wd, Y, Yd, internal)
    ab = (Fc - base_force(modal, 0.0, Wdd0, Ydd0)) / (modal.seat.base_mass() + dPda)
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
    if not modal.seat.rigid:
        return _cushion_field(modal, a, state)
    _, internal = split_internal(modal, state)
    Wdd, Ydd, _, extra = rates(modal, a, W, Wd, Y, Yd, internal)
    P0 = base_force(modal, a, Wdd, Ydd)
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
        Us, Ub = seat[1], aux[1]
        parts.append(extra.at[0].add(modal.seat.dissipated_power(Us - Ub, Vs - vb)))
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
    return out - modal.head.coupling()[0] * top_rotation(modal, Ydd)


def head_acceleration(modal: Modal, a, Wdd, Ydd):
    """Axial acceleration of the head-torso mass centre, a + w_tt(L) - e theta_tt (the top's
    a + w_tt(L) when e = 0)."""
    out = a + modal.phiL @ Wdd
    if modal.dpsiL is None:
        return out
    return modal.head.acceleration(out, top_rotation(modal, Ydd))


def head_moment(modal: Modal, a, Wdd, Ydd):
    """M_e = lam e (a + w_tt(L) - e theta_tt) - J theta_tt: the moment the head-torso mass
    puts on the column's top (non-dimensional, unit A E r; = the curvature change there for
    pinned ends, the weak form's natural boundary condition). 0 for clamped ends."""
    if modal.dpsiL is None:
        return jnp.zeros((), modal.L.dtype)
    return modal.head.moment(a + modal.phiL @ Wdd, top_rotation(modal, Ydd))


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
    if modal.dpsiL is not None:  # the eccentric mass: 1/2 lam (v - e theta')^2 + 1/2 J theta'^2
        thd = top_rotation(modal, Yd)
        kinetic = kinetic + modal.head.kinetic_energy(vb + modal.phiL @ Wd, thd)
    dy = (modal.dpsi_xi @ Y) / modal.L
    f = 0.5 * (dy**2 - modal.dy0**2)
    _, internal = split_internal(modal, state)
    strain = modal.material.stored_energy(modal, W, Y, dy, f, internal)
    strain = strain + modal.restraint.stored_energy(modal, Y)  # the restraint's springs
    seat = split_seat(modal, state)
    if seat is not None:  # the base mass and the cushion's spring
        kinetic = kinetic + 0.5 * modal.seat.base_mass() * vb**2
        strain = strain + modal.seat.stored_energy(seat[1] - aux[1])
    return kinetic, strain


def bending_stress_coords(modal: Modal, state):
    """Coefficients of the moment's curvature M / (E I) in the modes psi_j'' / L^2: the
    material's (``Material.moment_coords``: Y - Y_rest elastic, + tau Y' Kelvin-Voigt,
    - g Q SLS)."""
    _, _, Y, Yd, _ = split_state(modal, state)
    _, internal = split_internal(modal, state)
    return modal.material.moment_coords(modal, Y, Yd, internal)
