"""Head-torso eccentricity (issue 15, item 1): the head/upper-torso mass centre offset e from
the column's top (property ``head_offset``) and the mass's own moment of inertia J
(``head_inertia``). Checked: the static limit against an independent beam-column solution
with the end moment lam e a (deflection and the recovered moment at and near the top), the
energy balance with the new kinetic terms, that e = J = 0 is the paper's model and that a
clamped top reacts the moment (nothing changes), gradients, batching, no recompiles, and the
command line / TOML path."""

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from canonical import TINY
from helpers import finite_difference_jvp, power_balance
from scipy.integrate import solve_bvp

import spinejax as sj
from spinejax._basis import bending_modes_at
from spinejax._cli import main
from spinejax._cli.common import build_properties, parse_set, read_properties_file
from spinejax._model.dynamics import (
    energy_terms,
    head_moment,
    initial_state,
    rates,
    split_state,
    vector_field,
)
from spinejax._model.modal import assemble
from spinejax._solve.outputs import _observe

# one xdist worker runs this file: the few compiled programs are shared by its tests
pytestmark = pytest.mark.xdist_group("eccentricity")

# the suite's canonical configuration (10 ms, 8 axial / 6 bending modes, 11 saved times:
# tests/canonical.py)
SMALL = TINY
# A head/upper-torso mass centre ~3 cm forward of the spine (docs/refinements.md): forward is
# the concave (anterior) side of the paper's column, so e < 0 in the property's convention (+ on
# the bow's side). J: a 25 kg head and upper torso with a radius of gyration of ~0.12 m about
# its centre, 25 * 0.12^2 = 0.36 kg m^2; the paper's M is 9.6 kg, so ~0.14 kg m^2 for its mass.
ECC = dict(head_offset="-30 mm", head_inertia="0.14 kg*m**2")


def _random_state(m, scale=0.05, seed=3):
    s0 = initial_state(m)
    rng = np.random.default_rng(seed)
    return s0 + scale * jnp.asarray(rng.standard_normal(s0.shape))


# ---- the static limit: the beam-column with an end moment ----------------------------------


def _beam_column_reference(L, lam, Y0, a, Me, xi):
    """Independent reference: under a constant base acceleration a the static axial force is
    P(x) = a (lam + L - x) (compression > 0; the exact momentum balance, whatever the bending),
    and the bending problem z'''' + (P (z + y0)')' = 0 for z = y - y0 on (0, L), with
    z(0) = z(L) = 0, z''(0) = 0, z''(L) = M_e (the mass's end moment), is linear. Solved by
    scipy's collocation solve_bvp to tol 1e-12. Returns (z, z'') at x = xi L."""
    k = math.pi / L

    def f(x, s):
        P = a * (lam + L - x)
        dy0, ddy0 = Y0 * k * np.cos(k * x), -Y0 * k**2 * np.sin(k * x)
        z, z1, z2, z3 = s
        return np.vstack([z1, z2, z3, a * (z1 + dy0) - P * (z2 + ddy0)])

    def bc(s0, s1):
        return np.array([s0[0], s0[2], s1[0], s1[2] - Me])

    xs = np.linspace(0.0, L, 401)
    sol = solve_bvp(f, bc, xs, np.zeros((4, xs.size)), tol=1e-12, max_nodes=200000)
    assert sol.status == 0, sol.message
    v = sol.sol(np.asarray(xi) * L)
    return v[0], v[2]


def _static_state(p, n_axial, n_bending, a):
    """The model's static equilibrium under a constant a: zero velocities and zero
    accelerations of its own right-hand side (``rates``), by Newton's method from the rest
    shape (the stretching term makes the modal equations nonlinear)."""
    m = sj.assemble(p, sj.ModelConfig(n_axial=n_axial, n_bending=n_bending))

    def acc(q):
        W, Y = q[:n_axial], q[n_axial:]
        Wdd, Ydd, _, _ = rates(m, a, W, jnp.zeros_like(W), Y, jnp.zeros_like(Y))
        return jnp.concatenate([Wdd, Ydd])

    q = jnp.concatenate([jnp.zeros(n_axial, m.L.dtype), m.Yrest])
    step = jax.jit(lambda q: q + jnp.linalg.solve(jax.jacfwd(acc)(q), -acc(q)))
    for _ in range(6):
        q = step(q)
    assert float(jnp.max(jnp.abs(acc(q)))) < 1e-15  # converged (quadratically) to round-off
    s = initial_state(m)
    s = s.at[:n_axial].set(q[:n_axial])
    s = s.at[2 * n_axial : 2 * n_axial + n_bending].set(q[n_axial:])
    return m, s


def test_static_limit_against_the_beam_column_with_an_end_moment(paper, measured):
    # The model's static equilibrium under half the Euler load at the base (a constant a, so
    # P(0) = a (L + lam) = 0.5 pi^2 / L^2) against the reference above, with the mass forward
    # (e = -3 cm) and J given (which has no static effect): deflection over 21 stations and
    # the moment (curvature change, through the solver's own output path ``_observe``) at the
    # top, near it (xi = 0.95) and at mid-span. With 32 axial / 16 bending modes the errors
    # are (deflection and moment over the stations relative to their largest |value|, the
    # others relative to the value there): deflection 1.6e-4 (mid-span 1.6e-4), moment
    # 2.7e-4, 1.2e-3 at xi = 0.95, 1.3e-4 at mid-span; the plain modal series of the moment
    # is off by 0.14 of the largest moment at the top (it says 0 where M_e is), 8.8e-2 at
    # xi = 0.95 and 3.0e-3 at mid-span. Tolerances: 2x the measured. They converge with the
    # modes (docs/refinements.md: with 128 axial modes the deflection error is 3.9e-4,
    # 2.6e-5, 5.9e-6, 2.5e-6 with 8, 16, 32, 64 bending modes, the moment's 8.8e-4, 7.6e-5,
    # 1.6e-5, 6.7e-6; at 32 axial modes the axial truncation of the static P is the floor).
    # The moment at the top is M_e = lam e a exactly (the recovery puts it there).
    p = paper.replace(**ECC)
    L, lam, Y0 = float(p.L_nd), float(p.lam_nd), float(p.Y0_nd)
    a = 0.5 * (math.pi / L) ** 2 / (L + lam)
    Me = lam * float(p.head_offset_nd) * a
    xi = np.linspace(0.0, 1.0, 21)
    z_ref, k_ref = _beam_column_reference(L, lam, Y0, a, Me, xi)
    pulse = sj.Constant(amplitude=a * p.accel_unit)
    nb = 16
    m, s = _static_state(p, 32, nb, a)

    @eqx.filter_jit
    def observe(m, s, pulse, tunit, aunit):
        Wdd, Ydd, _, _ = rates(m, a, *split_state(m, s)[:4])
        return _observe(m, pulse, tunit, aunit, 0.0, s, xi), head_moment(m, a, Wdd, Ydd)

    o, me = observe(m, s, pulse, p.time_unit, p.accel_unit)
    me = float(me)
    assert me == pytest.approx(Me, rel=1e-12)  # static: M_e = lam e a
    y, k = np.asarray(o["dy_field"]), np.asarray(o["curv_field"])
    scale_y, scale_k = np.max(np.abs(z_ref)), np.max(np.abs(k_ref))
    measured("eccentric_static_deflection", np.max(np.abs(y - z_ref)) / scale_y, tol=3.2e-4)
    mid = float(o["midspan_y"] - o["midspan_y0"])
    assert abs(mid - z_ref[10]) < 3.2e-4 * scale_y
    measured("eccentric_static_moment", np.max(np.abs(k - k_ref)) / scale_k, tol=5.4e-4)
    measured("eccentric_static_moment_095", abs(k[-2] / k_ref[-2] - 1), tol=2.4e-3)
    assert abs(float(o["midspan_curv"]) - k_ref[10]) < 2.6e-4 * abs(k_ref[10])
    assert k[-1] == pytest.approx(k_ref[-1], rel=1e-12)  # the top carries M_e
    # the plain modal series: 0 at the top, 14 % of the largest moment off there
    plain = k - me * (xi - bending_modes_at("pinned", nb, xi)[0] @ _sine_coeffs_of_xi(nb))
    assert abs(plain[-1]) < 1e-12 * abs(Me)
    assert np.max(np.abs(plain - k_ref)) > 0.1 * scale_k
    assert abs(plain[-2] - k_ref[-2]) > 0.05 * abs(k_ref[-2])  # 8.8e-2 at xi = 0.95


def _sine_coeffs_of_xi(n):
    """h_j = int_0^1 xi sqrt(2) sin(j pi xi) dxi = sqrt(2) (-1)^(j+1) / (j pi)."""
    j = np.arange(1, n + 1)
    return math.sqrt(2.0) * (-1.0) ** (j + 1) / (j * math.pi)


# ---- energy balance with the new kinetic terms ----------------------------------------------


@pytest.mark.parametrize(
    "viscoelastic,extra",
    [
        ("elastic", dict(rotary_inertia=1.0, zeta_bending=0.05)),
        ("kelvin_voigt", dict(kv_tau="2 ms")),
        ("sls", dict(sls_tau="15 ms", sls_ratio=0.5, rotary_inertia=1.0)),
    ],
)
def test_power_balance_of_the_right_hand_side(paper, viscoelastic, extra):
    # As in test_refinements: d(kinetic + stored)/dt along the vector field = P(0) v_b -
    # dissipated power, exactly for the semi-discrete system at a random state (pinned: the
    # kinetic energy's -lam e (v_b + w_t(L)) theta_t + (lam e^2 + J) theta_t^2 / 2 and the base
    # force's -lam e theta'' are what the rank-2 mass coupling needs): rel 1e-11 of the power
    # scale (round-off of sums of O(1) terms). Every material model goes through rates.
    p = paper.replace(**ECC, **extra)
    cfg = sj.ModelConfig(n_axial=6, n_bending=4)
    m = sj.assemble(p, cfg, material=viscoelastic)
    s = _random_state(m)
    args = (m, sj.Constant(amplitude=0.3 * p.accel_unit), p.time_unit, p.accel_unit)
    dE, work_rate, diss, _ = power_balance(m, s, args)
    scale = float(jnp.abs(work_rate) + jnp.abs(diss))
    assert abs(float(dE - (work_rate - diss))) < 1e-11 * scale
    # and the eccentric terms are really there: without them the balance fails at O(1)
    kin_plain = energy_terms(
        sj.assemble(p.replace(head_offset=0.0, head_inertia=0.0), cfg, material=viscoelastic), s
    )
    assert abs(float(energy_terms(m, s)[0] - kin_plain[0])) > 1e-3 * abs(float(kin_plain[0]))


# 20 ms: the axial wave reaches the head at 12.9 ms; before that the head hardly accelerates
# and its moment lam e (a + w_tt(L) - e theta_tt) is small. Same program as SMALL (save times
# and tolerances are traced).
LONGER = SMALL.replace(duration="20 ms")


def test_energy_balance_along_the_20g_solve(paper, measured):
    # The paper's 20 G case, 20 ms, pinned, with e = -3 cm and J: base work = kinetic +
    # strain (elastic, undamped: nothing dissipated but the integrator's defect), rel 1e-8
    # of the work (as for the refinements; measured ~1e-11 at rtol 1e-10, the record in
    # benchmarks/results/verification.json). The eccentricity matters: the mid-span moment
    # moves by 16 % of its peak by 20 ms (measured), the head force by 4.6 %, the largest
    # fibre stress by 0.26 % (the column's maximum is near the base by then, far from the
    # top's moment).
    r = sj.simulate(paper.replace(**ECC), sj.constant(20), options=LONGER)
    W = np.asarray(r.base_work)
    E = np.asarray(r.kinetic_energy + r.strain_energy)
    measured("eccentric_energy_balance", np.max(np.abs(E - W)) / np.max(np.abs(W)), tol=1e-8)
    base = sj.simulate(paper, sj.constant(20), options=LONGER)
    for ch, lo in (("midspan_moment", 0.1), ("head_force", 0.02), ("max_stress", 1e-3)):
        a, b = np.asarray(getattr(base, ch)), np.asarray(getattr(r, ch))
        assert np.max(np.abs(b - a)) > lo * np.max(np.abs(a)), ch


# ---- e = J = 0 is the paper's model; a clamped top reacts the moment ------------------------


def test_defaults_are_the_papers_model(paper):
    # Defaults 0 (tests/test_refinements.py::test_papers_case_unchanged_to_round_off checks the
    # 20 G solve against numbers recorded before any refinement, same step count); at e = J = 0
    # the right-hand side is the plain diagonal solve's bit for bit (the rank-2 terms are
    # exact zeros).
    assert float(paper.head_offset) == 0 and float(paper.head_inertia) == 0
    for name in ("head_offset", "head_inertia"):
        assert name in sj.PROPERTY_FIELDS
    m = sj.assemble(paper, sj.ModelConfig(n_axial=6, n_bending=4))
    s = _random_state(m)
    W, Wd, Y, Yd, _ = split_state(m, s)
    Wdd, Ydd, _, _ = rates(m, 0.37, W, Wd, Y, Yd)
    plain = dataclasses.replace(m, dpsiL=None, top_g=None)  # the path without eccentricity
    Wdd0, Ydd0, _, _ = rates(plain, 0.37, W, Wd, Y, Yd)
    assert np.array_equal(np.asarray(Wdd), np.asarray(Wdd0))
    assert np.array_equal(np.asarray(Ydd), np.asarray(Ydd0))


def test_clamped_top_reacts_the_moment(paper):
    # The clamped modes have psi_j'(L) = 0 (|psi'(1)| < 1e-9 of the modes' slope scale, the
    # exact modes' value evaluated in floating point): the top cannot rotate, the clamp
    # reacts the mass's moment, and the generalised forces of e and J vanish. The model
    # carries nothing for them with clamped ends, so the right-hand side and every
    # observation are those of e = J = 0 (rel 1e-12; they are in fact identical).
    _, dpsi, _ = bending_modes_at("clamped", 8, [0.0, 1.0])
    assert np.max(np.abs(dpsi)) < 1e-9 * 8 * math.pi
    cfg = sj.ModelConfig(n_axial=6, n_bending=4, supports="clamped")
    xi = np.linspace(0.0, 1.0, 5)
    outs = []
    for p in (paper, paper.replace(**ECC)):
        m = sj.assemble(p, cfg)
        s = _random_state(m)
        pulse = sj.Constant(amplitude=0.3 * p.accel_unit)
        ds = vector_field(0.0, s, (m, pulse, p.time_unit, p.accel_unit))
        o = _observe(m, pulse, p.time_unit, p.accel_unit, 0.0, s, xi)
        outs.append([ds, *o.values()])
    for a, b in zip(*outs, strict=True):
        np.testing.assert_allclose(np.asarray(b), np.asarray(a), rtol=1e-12, atol=0)


# ---- differentiable, vmappable, no recompiles -----------------------------------------------


def _loss(theta, props, adjoint=None):
    """A loss of the 20 G solve over 20 ms (max fibre stress and base force scaled to O(1))
    as a function of theta = (head_offset [m], head_inertia [kg m^2])."""
    p = props.replace(head_offset=theta[0], head_inertia=theta[1])
    r = sj.simulate(
        p,
        sj.constant(20),
        options=LONGER.replace(rtol=1e-12, atol=1e-14),
        adjoint=adjoint,
    )
    return jnp.mean((r.max_stress / 1e6) ** 2) + jnp.mean((r.base_force / 1e3) ** 2)


@pytest.mark.verification  # a forward-sensitivity program
def test_derivative_in_head_offset_and_inertia_matches_central_difference(paper):
    # d loss / d (e, J) by the forward sensitivities (jax.jacfwd through simulate with
    # ForwardSensitivity, the fits' path: one augmented solve, two tangent columns) against
    # central differences with steps 1e-4 m and 1e-4 kg m^2 at rtol 1e-12: the difference's
    # truncation (~h^2, h / e = 3e-3) and its noise (~rtol loss / h = 5e-7 of the
    # derivative) allow rel 1e-5. Measured: 9.0e-7 for e, 3.9e-7 for J (the derivatives are
    # small: 3 cm changes the loss by 3e-4 of itself, the moment acting late in the 20 ms).
    theta = jnp.array([-0.03, 0.14])  # ECC in SI: e [m], J [kg m^2]
    jac = jax.jacfwd(_loss)(theta, paper, sj.ForwardSensitivity())
    for i, h in ((0, 1e-4), (1, 1e-4)):
        t = jnp.zeros(2).at[i].set(1.0)
        fd = float(finite_difference_jvp(lambda x: _loss(x, paper), theta, t, scale=h / 1.49e-8))
        assert abs(float(jac[i]) - fd) <= 1e-5 * abs(fd), (i, float(jac[i]), fd)


@pytest.mark.verification  # a vmapped batch program
def test_batch_over_head_offset_equals_single_and_does_not_recompile(paper):
    # simulate_batch over three offsets (vmapped per-sample solves) equals the single solves
    # to rel 1e-8 of each channel's peak: each sample takes the steps it takes alone; the
    # batched arithmetic's round-off, amplified by Dopri8's dense output at the saves between
    # steps, is measured at 1.4e-9 (as in test_model_gradients). New offsets reuse the
    # single-solve program.
    es = jnp.array([-0.03, 0.0, 0.02])
    J = ECC["head_inertia"]
    pb = paper.replace(head_offset=es, head_inertia=J)
    batch = sj.simulate_batch(pb, sj.constant(20), options=SMALL, stepping="per-sample", chunk=None)
    n0 = None
    for i, e in enumerate(np.asarray(es)):
        one = sj.simulate(
            paper.replace(head_offset=e, head_inertia=J), sj.constant(20), options=SMALL
        )
        for ch in ("midspan_deflection", "base_force", "max_stress", "midspan_moment"):
            a, c = np.asarray(getattr(one, ch)), np.asarray(getattr(batch, ch))[i]
            np.testing.assert_allclose(c, a, rtol=0, atol=1e-8 * np.max(np.abs(a)), err_msg=ch)
        n0 = sj.compile_count() if n0 is None else n0
    assert sj.compile_count() == n0


# ---- the command line and TOML --------------------------------------------------------------


def test_command_line_and_toml(paper, tmp_path, capsys):
    # --set head_offset=3cm and a TOML file go through the one unit rule (a length needs its
    # unit), J through its new unit kind; a wrong dimension names the field.
    p = build_properties(
        "paper-1970", {}, parse_set(["head_offset=3cm", "head_inertia=0.1kg*m**2"])
    )
    assert math.isclose(float(p.head_offset), 0.03) and math.isclose(float(p.head_inertia), 0.1)
    toml = tmp_path / "subject.toml"
    toml.write_text('head_offset = "-1.2 in"\nhead_inertia = "1 lbf*s**2*in"\n')
    q = build_properties("paper-1970", read_properties_file(str(toml)), {})
    assert math.isclose(float(q.head_offset), -1.2 * 0.0254)
    assert math.isclose(float(q.head_inertia), 4.4482216152605 * 0.0254, rel_tol=1e-12)
    for bad, needle in [
        ("head_offset=3kg", "head_offset"),
        ("head_offset=3", "bare number"),
        ("head_inertia=-1kg*m**2", "head_inertia: got -1"),
        ("head_inertia=2m", "head_inertia"),
    ]:
        rc = main(["simulate", "--set", bad, "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and needle in err[0], (bad, err)
    assert not (tmp_path / "o").exists()
    assert "head_offset" in _help(capsys)


def _help(capsys) -> str:
    assert main(["simulate", "--help"]) == 0
    return capsys.readouterr().out


# ---- linear modes with the coupled mass matrix ------------------------------------------


def test_linear_modes_with_the_eccentric_mass(paper):
    # linear_modes builds the full mass matrix (the rank-2 coupling of e and J) to turn the
    # accelerations' Jacobian into a stiffness; its frequencies must be those of the solver's
    # own right-hand side linearised about rest (the eigenvalues +-i omega of the Jacobian of
    # vector_field, which never forms the mass matrix): rel 1e-9 (a non-symmetric eigenproblem
    # of size 18). J alone adds kinetic energy (a positive semi-definite mass term), so it can
    # only lower the frequencies (Rayleigh).
    p = paper.replace(**ECC)
    na, nb = 5, 4
    m = sj.assemble(p, sj.ModelConfig(n_axial=na, n_bending=nb))
    args = (m, sj.Constant(amplitude=0.0), p.time_unit, p.accel_unit)
    Jac = eqx.filter_jit(jax.jacfwd(lambda s, args: vector_field(0.0, s, args)))(
        initial_state(m), args
    )
    n = 2 * (na + nb)
    s = np.linalg.eigvals(np.asarray(Jac)[:n, :n])
    omega = np.sort(np.imag(s[np.imag(s) > 0]))
    lin = sj.linear_modes(p, n_axial=na, n_bending=nb)
    got = np.sort(np.asarray(lin.frequencies)) * 2 * math.pi * float(p.time_unit)
    np.testing.assert_allclose(got, omega, rtol=1e-9)
    f0 = np.sort(np.asarray(sj.linear_modes(paper, n_axial=na, n_bending=nb).frequencies))
    fJ = np.sort(
        np.asarray(
            sj.linear_modes(
                paper.replace(head_inertia="0.14 kg*m**2"), n_axial=na, n_bending=nb
            ).frequencies
        )
    )
    assert np.all(fJ <= f0 * (1 + 1e-12)) and np.any(fJ < f0 * (1 - 1e-3))


def test_the_head_component_is_the_properties_rigid_body_and_its_terms_agree(paper):
    """``sj.PointMass`` (``Modal.head``) is prepared from the properties (lam_bar L / r,
    e / r, J / (mu A r^3)), and its terms are one body's: the mass coupling is the Hessian
    of its kinetic energy in (v_top, theta_t), and its moment is minus the rate of that
    energy's theta_t-momentum, lam e a_top - (lam e^2 + J) theta_tt (Lagrange), for any
    accelerations. Exact identities of a quadratic form, checked to round-off (1e-12)."""
    props = paper.replace(head_offset="2 cm", head_inertia="0.02 kg*m**2")
    head = sj.PointMass().prepare(props)
    mu_A_r = props.force_unit * props.time_unit**2 / props.r  # mass unit: force time^2 / r
    np.testing.assert_allclose(float(head.ratio), float(props.lam_bar * props.L / props.r))
    np.testing.assert_allclose(float(head.offset), float(props.head_offset / props.r))
    np.testing.assert_allclose(
        float(head.inertia), float(props.head_inertia / (mu_A_r * props.r**2)), rtol=1e-12
    )
    assert float(head.offset) > 0 and float(head.inertia) > 0  # the check is not 0 == 0
    H = jax.hessian(lambda q: head.kinetic_energy(q[0], q[1]))(jnp.array([0.3, -0.7]))
    le, c = head.coupling()
    np.testing.assert_allclose(np.asarray(H), [[0.0, -float(le)], [-float(le), float(c)]])
    top, thdd = 1.7, -0.4
    momentum_rate = jax.grad(head.kinetic_energy, argnums=1)(top, thdd)  # d/dt dT/dtheta_t
    np.testing.assert_allclose(float(head.moment(top, thdd)), -float(momentum_rate), rtol=1e-12)
    m = assemble(props, sj.ModelConfig(n_axial=4, n_bending=3))  # the assembly's head
    assert jax.tree.all(jax.tree.map(lambda a, b: bool(a == b), m.head, head))
