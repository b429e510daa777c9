"""Seat and restraint (issue 15 item 2): a lateral restraint q = -k_r (y - y0) - c_r y_t on
the column and a seat cushion (spring and damper in series with the input, carrying a base
mass). The restraint is checked against the pinned beam on an elastic (Winkler) foundation
(frequencies, and the static beam-column with an initial bow); the cushion against the
two-degree-of-freedom and the one-degree-of-freedom closed forms of its limits, for its
convergence to the rigid seat as the stiffness grows, its energy balance, its gradients, its
batching and the command line."""

import math

import diffrax as dfx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg
from helpers import finite_difference_jvp, power_balance

import spinejax as sj
from spinejax._model.dynamics import (
    base_force,
    initial_state,
    rates,
    split_state,
)

pytestmark = pytest.mark.xdist_group("seat")

# Every cushion solve uses these settings (8 axial / 6 bending modes, 21 saved times): the
# constant pulse and the half-sine each compile one program.
OPTS = sj.SolveOptions(
    duration="20 ms", n_save=21, n_axial=8, n_bending=6, rtol=1e-10, atol=1e-12, seat="cushion"
)
# Plausible values (docs/refinements.md): a foam seat cushion of 80 kN/m with 1 kN s/m, the
# pelvis and lower torso (10 kg) on it.
CUSHION = dict(cushion_stiffness="80 kN/m", cushion_damping="1 kN*s/m", base_mass="10 kg")


# ---- the restraint --------------------------------------------------------------------------


def test_restraint_defaults_leave_the_model(paper):
    # Off by default (0): the restraint's terms are exact zeros, the paper's rates unchanged
    # bit for bit at a random state.
    assert float(paper.restraint_stiffness) == 0 and float(paper.restraint_damping) == 0
    assert isinstance(sj.SolveOptions().seat, sj.Rigid)
    m = sj.assemble(paper, sj.ModelConfig(n_axial=6, n_bending=4))
    assert float(m.restraint.k) == 0 and float(m.restraint.c) == 0 and m.seat_Wa is None
    assert initial_state(m).shape == (2 * 6 + 2 * 4 + 3,)


@pytest.mark.parametrize("supports", ["pinned", "clamped"])
def test_restraint_gram_is_diagonal(supports):
    # G_jk = int psi_j psi_k dx = L delta_jk: both bases are orthonormal on [0, 1], so the
    # restraint's Galerkin force is k L (Y - Y_rest) mode by mode (1e-12: the clamped modes'
    # hyperbolic terms evaluated in floating point, on a 200-point Gauss rule).
    from spinejax._basis import bending_basis, gauss_legendre

    xq, wq = gauss_legendre(200)
    psi = bending_basis(supports, 8, tuple(xq))[0]
    np.testing.assert_allclose((psi * wq[:, None]).T @ psi, np.eye(8), atol=1e-12)


@pytest.mark.parametrize("supports", ["pinned", "clamped"])
def test_winkler_foundation_frequencies(straight, supports, measured):
    # Straight column on an elastic foundation: y'''' + k y + y_tt = 0, so every bending mode's
    # omega^2 rises by k (units r, r/c): omega_n^2 = (n pi / L)^4 + k for pinned ends (the
    # sines are the exact modes), kappa_n / L^4 + k for clamped ones (the foundation is
    # L I in the orthonormal modes, so it shifts the diagonal). From the linearised
    # right-hand side's eigenvalues (linear_modes): rel 1e-12 (round-off).
    kr = 2e4  # N/m^2: omega^2 shift comparable to the first pinned mode's (k_nd / (pi/L)^4 ~ 1)
    p = straight.replace(restraint_stiffness=np.float64(kr))
    k_nd = kr * float(p.r) ** 2 / float(p.force_unit)
    modes = sj.linear_modes(p, n_axial=4, n_bending=6, supports=supports)
    f = np.asarray(modes.frequencies)
    got = np.sort(f[np.asarray(modes.axial_fraction) < 0.5])
    free = sj.linear_modes(straight, n_axial=4, n_bending=6, supports=supports)
    f0 = np.asarray(free.frequencies)
    w0 = 2 * math.pi * float(p.time_unit) * np.sort(f0[np.asarray(free.axial_fraction) < 0.5])
    if supports == "pinned":
        L = float(p.L_nd)
        np.testing.assert_allclose(w0**2, (np.arange(1, 7) * math.pi / L) ** 4, rtol=1e-12)
    expect = np.sqrt(w0**2 + k_nd) / (2 * math.pi * float(p.time_unit))
    measured(f"winkler_{supports}", np.max(np.abs(got / expect - 1)), tol=1e-12)
    assert k_nd > 0.5 * (math.pi / float(p.L_nd)) ** 4  # the shift is not negligible


def test_modal_damping_ratio_is_of_the_restrained_modes(straight):
    # zeta_bending is each bending mode's fraction of critical damping on its restraint: the
    # straight column's modes decouple, m Y'' + 2 zeta omega m Y' + (k + k_r L) Y = 0 with
    # omega the restrained frequency, so the linearised right-hand side's eigenvalues have
    # -Re(lambda) / |lambda| = zeta exactly (round-off, 1e-10), where the free column's
    # frequency as the reference would give zeta omega_free / omega (up to 22 % off here).
    zeta = 0.05
    p = straight.replace(restraint_stiffness="20 kN/m**2", zeta_bending=zeta)
    m = sj.assemble(p, sj.ModelConfig(n_axial=4, n_bending=6))
    na, nb = 4, 6

    def field(x):
        W, Y, Wd, Yd = x[:na], x[na : na + nb], x[na + nb : 2 * na + nb], x[2 * na + nb :]
        Wdd, Ydd, _, _ = rates(m, 0.0, W, Wd, Y, Yd)
        return jnp.concatenate([Wd, Yd, Wdd, Ydd])

    x0 = jnp.concatenate([jnp.zeros(na), m.Yrest, jnp.zeros(na + nb)])
    lam = np.linalg.eigvals(np.asarray(jax.jacfwd(field)(x0)))
    lam = lam[lam.imag > 0]
    ratio = -lam.real / np.abs(lam)
    bending = ratio[ratio > 1e-12]  # the undamped axial modes have 0
    assert bending.size == nb
    np.testing.assert_allclose(bending, zeta, rtol=1e-10)


def _static_equilibrium(m, a, n_newton=30):
    """Static equilibrium of the discrete system under a constant base acceleration a:
    W'' = Y'' = 0 at W' = Y' = 0, by Newton's method on ``rates`` (jacfwd)."""
    na, nb = m.beta.shape[0], m.n_bending

    def residual(q):
        W, Y = q[:na], q[na:]
        Wdd, Ydd, _, _ = rates(m, a, W, jnp.zeros(na), Y, jnp.zeros(nb))
        return jnp.concatenate([Wdd, Ydd])

    q = jnp.concatenate([jnp.zeros(na), m.Yrest])
    jac = jax.jit(jax.jacfwd(residual))
    res = jax.jit(residual)
    for _ in range(n_newton):
        q = q - jnp.linalg.solve(jac(q), res(q))
    return q[:na], q[na:], float(jnp.max(jnp.abs(res(q))))


def test_restraint_static_beam_column_on_elastic_support(paper, measured):
    # A pinned beam-column with the initial bow y0 = Y0 sin(pi x / L) under a uniform axial
    # compression P on an elastic support k: (y - y0)'''' + P y'' + k (y - y0) = 0 has the
    # one-mode solution y = A sin(pi x / L), A = Y0 (p^4 + k) / (p^4 + k - P p^2), p = pi / L.
    # The model's static axial force under a constant base acceleration a is exactly
    # a (lam + L - x) (momentum balance, whatever the bending); a large lam_bar makes it
    # nearly uniform, and its mean a (lam + L / 2) is the closed form's P: the linear part
    # a (L / 2 - x) is antisymmetric about mid-span and moves the sine's amplitude only at
    # second order, O(1 / lam_bar^2), plus the axial modal truncation of the static force
    # (8 modes). Measured rel errors of A - Y0 (the deflection) with P = 0.6 of the
    # restrained column's buckling load: 3.8e-6 at lam_bar 100, 3.8e-8 at lam_bar 1e3 (the
    # 1 / lam_bar^2 of the argument); at 1e3, bound 1e-6.
    p = paper.replace(Y0="5 mm", lam_bar=1e3, restraint_stiffness="20 kN/m**2")
    m = sj.assemble(p, sj.ModelConfig(n_axial=8, n_bending=6))
    L, lam, k = float(m.L), float(m.lam), float(m.restraint.k)
    pw = math.pi / L
    P_crit = pw**2 + k / pw**2  # the restrained column's buckling load (one sine)
    a = 0.6 * P_crit / (lam + L / 2)
    W, Y, res = _static_equilibrium(m, a)
    assert res < 1e-12
    y_mid = float(np.sqrt(2.0) * np.sum(np.asarray(Y) * np.sin(np.arange(1, 7) * math.pi / 2)))
    Y0 = float(p.Y0_nd)
    A = Y0 * (pw**4 + k) / (pw**4 + k - 0.6 * P_crit * pw**2)
    measured("restraint_static", abs((y_mid - Y0) - (A - Y0)) / (A - Y0), tol=1e-6)
    # and without the support the same load deflects more (the restraint is there)
    assert (A - Y0) < 0.6 * Y0 / (1 - 0.6 * P_crit / pw**2)


# ---- the cushion: limits with closed forms --------------------------------------------------


def _linear_step_response(Mass, C, K, force, ts):
    """x(t) of M x'' + C x' + K x = force (constant) from rest, exactly: the matrix
    exponential of the first-order system augmented with the constant input."""
    n = Mass.shape[0]
    Minv = np.linalg.inv(Mass)
    A = np.zeros((2 * n + 1, 2 * n + 1))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n] = -Minv @ K
    A[n : 2 * n, n : 2 * n] = -Minv @ C
    A[n : 2 * n, -1] = Minv @ force
    z0 = np.zeros(2 * n + 1)
    z0[-1] = 1.0
    out = np.array([scipy.linalg.expm(A * t) @ z0 for t in ts])
    return out[:, :n], out[:, n : 2 * n]


def test_cushion_two_dof_limit(paper, measured):
    # A column whose own mass is negligible (lam_bar = 1e3) and straight (Y0 = 0: no bending):
    # the base mass m_p on the cushion (k_c, c_c) and the head mass M on the column's axial
    # spring k_a = A E / L, under a constant seat acceleration a from rest. In the relative
    # coordinates z1 = U_s - U_b (cushion), z2 = U_b - U_h (column):
    #   m_p (a - z1'') = k_c z1 + c_c z1' - k_a z2,   M (a - z1'' - z2'') = k_a z2,
    # base force k_a z2, seat force k_c z1 + c_c z1'. Measured max errors over 20 ms, of each
    # channel's peak: base force 5.4e-4, cushion compression 1.7e-4, seat force 2.1e-4 at
    # lam_bar = 1e3, each halving at 2e3 and again at 4e3 (2.7e-4 / 8.4e-5 / 1.0e-4, then
    # 1.3e-4 / 4.2e-5 / 5.2e-5): the column's own mass, M / lam_bar, is what the 2-DOF
    # system leaves out; the axial modes' truncation is below. Bound 1 / lam_bar.
    lb = 1e3
    p = paper.replace(Y0=0.0, lam_bar=lb, **CUSHION)
    a = 20 * sj.G0
    r = sj.simulate(p, sj.constant(20), options=OPTS)
    ts = np.asarray(r.t)
    mp, M, kc, cc = 10.0, float(p.M), 8e4, 1e3
    ka = float(p.E * p.A / p.L)
    Mass = np.array([[mp, 0.0], [M, M]])  # rows: the two equations, in z1'', z2''
    C = np.array([[cc, 0.0], [0.0, 0.0]])
    K = np.array([[kc, -ka], [0.0, ka]])
    z, zd = _linear_step_response(Mass, C, K, np.array([mp * a, M * a]), ts)
    expect = dict(
        base_force=ka * z[:, 1],
        cushion_compression=z[:, 0],
        seat_force=kc * z[:, 0] + cc * zd[:, 0],
    )
    errs = {}
    for ch, want in expect.items():
        got = np.asarray(getattr(r, ch))
        errs[ch] = float(np.max(np.abs(got - want)) / np.max(np.abs(want)))
    measured("cushion_two_dof", max(errs.values()), tol=1.0 / lb)


def test_cushion_rigid_column_limit(paper, measured):
    # A very stiff column (E x 1e4) moves as one body: total mass m = m_p + M + mu A L on
    # the cushion, m z'' + c_c z' + k_c z = m a, z the compression; the base force is the
    # column's and head's (M + mu A L) (a - z''). Measured max errors of each channel's peak
    # (E x 1e3 / 1e4 / 1e5): compression 1.5e-3 / 1.5e-4 / 1.5e-5 and seat force 1.3e-3 /
    # 1.3e-4 / 1.2e-5, falling like 1 / E: the column's compliance, ~ 3 k_c / k_a (k_a = A E /
    # L); bound 10 k_c / k_a. Base force 5.5e-3 / 1.4e-3 / 9.6e-4: the damper's force ramps
    # from t = 0 (a slope jump c_c a / m of the base acceleration) and rings the column's
    # first axial mode at (c_c / m) / omega_1 of the force (2.4e-3 at E x 1e4; with c_c = 0
    # measured 2.5e-4); bound 3e-3.
    with pytest.warns(sj.UnitWarning, match=r"E = 6.895e\+11 Pa"):  # stiff on purpose
        p = paper.replace(E=paper.E * 1e4, **CUSHION)
    r = sj.simulate(p, sj.constant(20), options=OPTS)
    ts = np.asarray(r.t)
    m_col = float(p.M + p.mu * p.A * p.L)
    m = 10.0 + m_col
    a = 20 * sj.G0
    z, zd = _linear_step_response(
        np.array([[m]]), np.array([[1e3]]), np.array([[8e4]]), np.array([m * a]), ts
    )
    zdd = a - (1e3 * zd[:, 0] + 8e4 * z[:, 0]) / m
    expect = dict(
        cushion_compression=z[:, 0],
        seat_force=8e4 * z[:, 0] + 1e3 * zd[:, 0],
        base_force=m_col * (a - zdd),
    )
    errs = {}
    for ch, want in expect.items():
        got = np.asarray(getattr(r, ch))
        errs[ch] = float(np.max(np.abs(got - want)) / np.max(np.abs(want)))
    ka = float(p.E * p.A / p.L)
    assert errs["cushion_compression"] < 10 * 8e4 / ka, errs
    assert errs["seat_force"] < 10 * 8e4 / ka, errs
    measured("cushion_rigid_column_base_force", errs["base_force"], tol=3e-3)


# ---- the cushion: convergence to the rigid seat ---------------------------------------------


@pytest.mark.verification  # a convergence study (half-sine programs)
def test_cushion_converges_to_rigid_seat(paper, measured):
    # The paper's column (curved, 20 G) under a 10 ms half-sine seat pulse (undamped cushion,
    # m_p = 10 kg): as k_c grows the cushioned response tends to the rigid seat's. Max-norm
    # errors over 20 ms relative to the rigid peak, k_c = 1, 4, 16, 64 MN/m (the table in
    # docs/refinements.md), measured:
    #   deflection 0.62, 0.18, 0.041, 0.011   (orders 0.88, 1.07, 0.98)
    #   shortening 0.26, 0.074, 0.014, 0.0038 (orders 0.90, 1.18, 0.97)
    #   base force 0.54, 0.22, 0.064, 0.012   (orders 0.64, 0.89, 1.21)
    #   max stress 0.38, 0.16, 0.041, 0.0076  (orders 0.61, 0.99, 1.21)
    # The displacements converge at first order (the quasi-static compression m a / k_c);
    # the forces approach it from below (their error is the cushion mode's ringing, excited
    # by the half-sine's slope jump at onset, seen through the column's dynamic mass). Asserted:
    # displacement orders within 0.2 of 1 at every doubling pair, force orders > 0.55 and the
    # last pair's > 0.9. Under a step (the paper's constant pulse) the force does not converge
    # in max norm (a spring in series overshoots), see the docs.
    pulse = sj.half_sine(20, "10 ms")
    rigid = sj.simulate(paper, pulse, options=OPTS.replace(seat="rigid"))
    kcs = [1e6, 4e6, 1.6e7, 6.4e7]
    errs = {ch: [] for ch in ("midspan_deflection", "axial_shortening", "base_force", "max_stress")}
    for kc in kcs:
        r = sj.simulate(
            paper.replace(cushion_stiffness=np.float64(kc), base_mass="10 kg"), pulse, options=OPTS
        )
        for ch in errs:
            a, b = np.asarray(getattr(rigid, ch)), np.asarray(getattr(r, ch))
            errs[ch].append(float(np.max(np.abs(b - a)) / np.max(np.abs(a))))
    orders = {
        ch: np.log(np.array(e[:-1]) / np.array(e[1:])) / np.log(4.0) for ch, e in errs.items()
    }
    for ch in ("midspan_deflection", "axial_shortening"):
        assert np.all(np.abs(orders[ch] - 1.0) < 0.2), (ch, errs[ch], orders[ch])
    displacement_orders = np.concatenate([orders["midspan_deflection"], orders["axial_shortening"]])
    measured("cushion_order_min", displacement_orders.min(), lo=0.8)
    measured("cushion_order_max", displacement_orders.max(), tol=1.2)
    for ch in ("base_force", "max_stress"):
        assert np.all(orders[ch] > 0.55) and orders[ch][-1] > 0.9, (ch, errs[ch], orders[ch])


# ---- the cushion: energy ------------------------------------------------------------------


@pytest.mark.parametrize("viscoelastic", ["elastic", "kelvin_voigt"])
def test_cushion_power_balance_of_the_right_hand_side(paper, viscoelastic):
    # Exactly at a random state: d(kinetic + stored)/dt along the vector field = the seat pan's
    # power F_c V_s - the cushion's c_c (V_s - V_b)^2 - modal damping's and the restraint's
    # dashpot power (kinetic with m_p v_b^2 / 2, stored with k_c (U_s - U_b)^2 / 2 and the
    # restraint's spring); for Kelvin-Voigt the dissipation state's rate is that loss. rel
    # 1e-11 of the power scale (round-off).
    p = paper.replace(
        zeta_axial=0.05,
        zeta_bending=0.03,
        restraint_stiffness="20 kN/m**2",
        restraint_damping="300 N*s/m**2",
        kv_tau="2 ms",
        # with the eccentric head-torso mass too: its coupling enters the base's
        # acceleration through the unit response R_a and dP(0)/da (the merged models)
        head_offset="-30 mm",
        head_inertia="0.1 kg*m**2",
        **CUSHION,
    )
    na, nb = 6, 4
    cfg = sj.ModelConfig(n_axial=na, n_bending=nb)
    m = sj.assemble(p, cfg, material=viscoelastic, seat="cushion")
    s0 = initial_state(m)
    assert s0.shape == (2 * na + 2 * nb + 3 + m.n_internal + 2,)
    s = s0 + 0.05 * jnp.asarray(np.random.default_rng(3).standard_normal(s0.shape))
    args = (m, sj.Constant(amplitude=0.3 * p.accel_unit), p.time_unit, p.accel_unit)
    dE, work_rate, diss, ds = power_balance(m, s, args)
    n = 2 * na + 2 * nb
    aux = split_state(m, s)[4]
    cushion_loss = m.seat.c * (s[-2] - aux[0]) ** 2
    if viscoelastic != "elastic":
        assert float(diss) > float(cushion_loss) > 0
    scale = float(jnp.abs(work_rate) + jnp.abs(diss))
    assert abs(float(dE - (work_rate - diss))) < 1e-11 * scale
    # the base's acceleration obeys m_p a_b = F_c - P(0)
    Fc = m.seat.k * (s[-1] - aux[1]) + m.seat.c * (s[-2] - aux[0])
    P0 = base_force(m, ds[n], ds[na : 2 * na], ds[2 * na + nb : n])
    assert abs(float(m.seat.mass * ds[n] - (Fc - P0))) < 1e-12 * float(jnp.abs(Fc) + jnp.abs(P0))


def test_cushion_energy_balance_along_a_solve(paper, measured):
    # Undamped cushion and column (c_c = 0, zeta = 0): nothing is dissipated, so the
    # balance channel base_work - kinetic - strain (the seat pan's work, with the base mass's
    # kinetic and the cushion's spring energy) stays at the integrator's defect: measured
    # 1.8e-13 of the work, bound 1e-8. With c_c = 1 kN s/m it grows monotonically (to 0.40 of
    # the work at 20 ms).
    r = sj.simulate(
        paper.replace(cushion_stiffness="80 kN/m", base_mass="10 kg"), sj.constant(20), options=OPTS
    )
    work = np.asarray(r.base_work)
    defect = float(np.max(np.abs(np.asarray(r.dissipated_energy)))) / float(np.max(work))
    measured("cushion_energy_balance", defect, tol=1e-8)
    r = sj.simulate(paper.replace(**CUSHION), sj.constant(20), options=OPTS)
    d = np.asarray(r.dissipated_energy)
    assert np.all(np.diff(d) > -1e-9 * float(np.max(np.asarray(r.base_work)))) and d[-1] > 0


# ---- the cushion: gradients, batching, options --------------------------------------------


def _loss(props, adjoint=None):
    r = sj.simulate(props, sj.constant(20), options=OPTS, adjoint=adjoint)
    return jnp.mean((r.base_force / 1e3) ** 2) + jnp.mean((r.midspan_deflection / 0.01) ** 2)


@pytest.mark.verification  # a forward-mode program of the cushion
def test_cushion_gradient_matches_central_difference(paper):
    # Forward mode through the solve (diffrax ForwardMode: one jvp program) w.r.t. ln k_c,
    # against a central difference of relative step 1.5e-5 of the primal program the other
    # tests compile (the same arithmetic): rel 1e-5 plus 1e-8 of the loss (the difference's
    # floor at rtol 1e-10). Measured rel difference: 4.7e-9.
    p = paper.replace(**CUSHION)
    loss = float(_loss(p))
    x0 = float(p.cushion_stiffness)

    def f(s, adjoint=None):
        return _loss(p.replace(cushion_stiffness=x0 * (1 + s)), adjoint)

    _, ad = jax.jvp(lambda s: f(s, dfx.ForwardMode()), (jnp.asarray(0.0),), (jnp.asarray(1.0),))
    fd = float(finite_difference_jvp(f, 0.0, 1.0, scale=1000.0))
    assert abs(float(ad) - fd) <= 1e-5 * abs(fd) + 1e-8 * loss, (float(ad), fd)
    assert abs(fd) > 1e-3 * loss  # the stiffness matters


@pytest.mark.verification  # shared-stepping and batch programs of the cushion
def test_cushion_batches_and_does_not_recompile(paper):
    # A batch over cushion_stiffness and the base mass stepped as one system
    # (stepping='shared': the right-hand side vmapped over the batch, one step-size
    # controller with the worst sample's norm) equals the loop of single solves to the
    # tolerance, rel 1e-6 of each channel's peak; new values do not recompile.
    # (stepping='per-sample' with chunk=None, simulate's program under vmap, agrees with the
    # loop to rel 1e-9 except near zero crossings (abs 2e-15 m); left out for CI time.)
    kcs = jnp.array([4e4, 8e4, 1.6e5])
    mps = jnp.array([8.0, 10.0, 12.0])
    pb = paper.replace(cushion_stiffness=kcs, cushion_damping="1 kN*s/m", base_mass=mps)
    shared = sj.simulate_batch(pb, sj.constant(20), options=OPTS, stepping="shared")
    n0 = None
    for i in range(3):
        one = sj.simulate(
            paper.replace(cushion_stiffness=kcs[i], cushion_damping="1 kN*s/m", base_mass=mps[i]),
            sj.constant(20),
            options=OPTS,
        )
        for ch in ("midspan_deflection", "base_force", "seat_force", "cushion_compression"):
            a = np.asarray(getattr(one, ch))
            c = np.asarray(getattr(shared, ch))[i]
            np.testing.assert_allclose(c, a, rtol=0, atol=1e-6 * np.max(np.abs(a)), err_msg=ch)
        if n0 is None:
            n0 = sj.compile_count()
    assert sj.compile_count() == n0


def test_cushion_options_and_properties_are_validated(paper):
    with pytest.raises(sj.OptionError, match="seat: got 'sofa'"):
        sj.SolveOptions(seat="sofa")
    with pytest.raises(sj.PropertyError, match="cushion_stiffness: got 0 N/m"):
        sj.simulate(paper, sj.constant(20), options=OPTS)
    with pytest.raises(sj.PropertyError, match="base_mass: got 0 kg"):
        sj.simulate(paper.replace(cushion_stiffness="80 kN/m"), sj.constant(20), options=OPTS)
    for bad, msg in [
        (dict(restraint_stiffness="-1 kN/m**2"), "restraint_stiffness: got -1"),
        (dict(cushion_damping="-1 N*s/m"), "cushion_damping: got -1"),
        (dict(base_mass="-2 kg"), "base_mass: got -2"),
    ]:
        with pytest.raises(sj.PropertyError, match=msg):
            sj.Properties.paper_1970(**bad)
    with pytest.raises(sj.UnitError, match="cushion_stiffness"):
        sj.Properties.paper_1970(cushion_stiffness="80 kN")
    p = sj.Properties.paper_1970(
        cushion_stiffness="80 kN/m", cushion_damping="1 kN*s/m", restraint_stiffness="20 kPa"
    )
    assert math.isclose(float(p.cushion_stiffness), 8e4) and math.isclose(
        float(p.cushion_damping), 1e3
    )
    assert math.isclose(float(p.restraint_stiffness), 2e4)  # N/m^2 = Pa dimensionally
    o = sj.SolveOptions.from_table({"seat": "cushion"})
    assert isinstance(o.seat, sj.Cushion) and isinstance(o.replace(n_tail=512).seat, sj.Cushion)
    for name in (
        "restraint_stiffness",
        "restraint_damping",
        "cushion_stiffness",
        "cushion_damping",
        "base_mass",
    ):
        assert name in sj.PROPERTY_FIELDS
    # the rigid seat's seat force is its base force, with no compression
    assert "seat_force" in sj.CHANNELS and "cushion_compression" in sj.CHANNELS


def test_cli_simulate_with_a_cushion(tmp_path, capsys):
    # The switch and the properties on the command line: --seat cushion with --set values in
    # units; the CSV carries the new channels; a value in the wrong unit is refused naming
    # the field, before any solve.
    from spinejax._cli import main

    out = tmp_path / "run"
    fast = ["--duration-ms", "5", "--n-axial", "8", "--n-bending", "4"]
    sets = ["--set", "cushion_stiffness=80kN/m", "--set", "base_mass=10kg"]
    argv = ["simulate", *fast, "--seat", "cushion", *sets, "--no-figures", "--out", str(out)]
    assert main(argv) == 0
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert "seat_force_lbf" in header and "cushion_compression_in" in header
    bad = ["--set", "cushion_stiffness=80kN", "--set", "base_mass=10kg"]
    assert main(["simulate", *fast, "--seat", "cushion", *bad, "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "cushion_stiffness" in err and "80kN" in err
    assert not (tmp_path / "b").exists()
