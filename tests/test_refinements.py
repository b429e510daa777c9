"""The refinements the paper names (issue 15): rotary inertia, a Kelvin-Voigt and a standard
linear solid column. Each is checked against a closed form (Rayleigh-beam frequencies, the
Kelvin-Voigt modal damping, the SLS dispersion relation), for its energy balance, its
gradients and its batching; the paper's case is checked to be unchanged."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from canonical import TINY
from helpers import finite_difference_jvp, power_balance
from scipy.optimize import brentq

import spinejax as sj
from spinejax._model.dynamics import initial_state, rates, split_state, vector_field

# one xdist worker runs this file: the few compiled programs are shared by its tests
pytestmark = pytest.mark.xdist_group("refinements")

# Every solve here uses the suite's canonical configuration (10 ms, 8 axial / 6 bending
# modes, 11 saved times: tests/canonical.py), so each material model compiles once.
SMALL = TINY
# Plausible values (docs/refinements.md): the intervertebral disc's loss tangent is ~0.1-0.2 at
# 1-10 Hz; a Kelvin-Voigt retardation time of 2 ms gives tan delta = omega tau = 0.15 at the first
# axial mode (12 Hz), and a standard linear solid relaxing to half its instantaneous modulus
# (the paper's E is "instantaneous", chosen above the static values) in 15 ms has its largest
# loss, tan delta = 0.35, near the same frequency. Rotary inertia: the section's own (1).
KV = dict(kv_tau="2 ms")
SLS = dict(sls_tau="15 ms", sls_ratio=0.5)


def _rest_jacobian(props, supports="pinned", viscoelastic="elastic", na=5, nb=4):
    """Jacobian of the right-hand side at rest (a = 0) and the modal system."""
    cfg = sj.ModelConfig(n_axial=na, n_bending=nb, supports=supports)
    m = sj.assemble(props, cfg, material=viscoelastic)
    s0 = initial_state(m)
    args = (m, sj.Constant(amplitude=0.0), props.time_unit, props.accel_unit)
    J = jax.jit(jax.jacfwd(lambda s, args: vector_field(0.0, s, args)))(s0, args)
    return np.asarray(J), m


def _drop_base_states(J, m):
    """The rows/columns of W, W', Y', Y' (and the SLS internal strains): without the base's
    three states and the dissipated energy (their rows do not feed back)."""
    na, nb = m.beta.shape[0], m.n_bending
    n = 2 * na + 2 * nb
    keep = list(range(n)) + list(range(n + 3 + (m.n_internal > 0), J.shape[0]))
    return J[np.ix_(keep, keep)]


# ---- the paper's case is unchanged ----------------------------------------------------------


def test_defaults_are_the_papers_model(paper):
    # The new properties default to the paper's model (no rotary inertia, no viscous terms, no
    # relaxation); the default options are the elastic model, whose state is the same length
    # as before (2 na + 2 nb + 3: no dissipation state, no internal strains); rotary inertia
    # at 0 leaves the bending mass exactly L (bit for bit: L + 0).
    assert float(paper.rotary_inertia) == 0 and float(paper.kv_tau) == 0
    assert float(paper.sls_ratio) == 1
    assert isinstance(sj.SolveOptions().material, sj.Elastic)
    m = sj.assemble(paper, sj.ModelConfig(n_axial=8, n_bending=6))
    assert initial_state(m).shape == (2 * 8 + 2 * 6 + 3,)
    assert np.array_equal(np.asarray(m.mb), np.full(6, float(m.L)))
    assert m.rot is None and m.mb_inv is None


def test_papers_case_unchanged_to_round_off(paper):
    # The 20 G case at 10 ms with SMALL's settings against the values recorded from the commit
    # before the refinements (1a59620), same settings: the elastic program is the same
    # arithmetic, so the states agree to the last bit there; rel 1e-12 allows for a different
    # BLAS/XLA build. The step count must be the same (the error norm has the same states).
    r = sj.simulate(paper, sj.constant(20), options=SMALL.replace(n_tail=0))
    before = {  # n_tail=0: the program the early-response test compares against
        "midspan_deflection": 2.783296416775691e-05,
        "base_force": 4102.697392374057,
        "max_stress": 4083188.7823599926,
        "midspan_moment": 3.7794122735100735,
        "kinetic_energy": 14.346263192364239,
    }
    for k, v in before.items():
        np.testing.assert_allclose(float(getattr(r, k)[-1]), v, rtol=1e-12, err_msg=k)
    assert int(r.num_steps) == 30
    # elastic and undamped: nothing dissipated but the integrator's defect
    assert float(np.max(np.abs(r.dissipated_energy))) < 1e-9 * float(np.max(r.base_work))


@pytest.mark.parametrize("supports", ["pinned", "clamped"])
def test_refinements_at_zero_are_the_elastic_model(paper, supports):
    # Kelvin-Voigt at kv_tau = 0 and the SLS at sls_ratio = 1 (nothing relaxes) have the
    # elastic right-hand side: the same W'', Y'' at a random state, to round-off (rel 1e-13:
    # the same terms, summed in another order).
    na, nb = 6, 4
    x = 1e-2 * np.random.default_rng(0).standard_normal(2 * na + 2 * nb)
    out = {}
    for ve, extra in [("elastic", {}), ("kelvin_voigt", {}), ("sls", dict(sls_tau="1 ms"))]:
        p = paper.replace(**extra)
        cfg = sj.ModelConfig(n_axial=na, n_bending=nb, supports=supports)
        m = sj.assemble(p, cfg, material=ve)
        s = initial_state(m).at[: x.size].add(jnp.asarray(x))
        W, Wd, Y, Yd, _ = split_state(m, s)
        Wdd, Ydd, _, _ = rates(m, 0.37, W, Wd, Y, Yd, None)
        out[ve] = np.concatenate([Wdd, Ydd])
    for ve in ("kelvin_voigt", "sls"):
        np.testing.assert_allclose(out[ve], out["elastic"], rtol=1e-13, atol=1e-15)


# ---- rotary inertia -------------------------------------------------------------------------


@pytest.mark.parametrize("rho", [0.3, 1.0])
def test_rayleigh_beam_pinned_frequencies(straight, rho, measured):
    # Straight column, pinned ends: the Rayleigh beam y'''' - rho y_tt'' + y_tt = 0 has
    # omega_n^2 = (n pi/L)^4 / (1 + rho (n pi/L)^2) (units r, r/c) on the sine modes, which are
    # its exact eigenfunctions and the diagonal of the Galerkin mass: rel 1e-12 (round-off).
    p = straight.replace(rotary_inertia=rho)
    modes = sj.linear_modes(p, n_axial=4, n_bending=6)
    f = np.asarray(modes.frequencies)
    got = np.sort(f[np.asarray(modes.axial_fraction) < 0.5])
    k = np.arange(1, 7) * math.pi / float(p.L_nd)
    expect = np.sqrt(k**4 / (1 + rho * k**2)) / (2 * math.pi * float(p.time_unit))
    measured(f"rayleigh_pinned_rho{rho * 10:.0f}", np.max(np.abs(got / expect - 1)), tol=1e-12)
    # and rotary inertia lowers every bending frequency (relative drop ~ rho (n pi/L)^2 / 2)
    base = np.sort(np.asarray(sj.linear_modes(straight, n_axial=4, n_bending=6).frequencies))
    assert np.all(got < np.sort(base[np.asarray(modes.axial_fraction)[np.argsort(f)] < 0.5]))


def _clamped_rayleigh_omegas(L, rho, n):
    """The first n roots of the clamped-clamped Rayleigh beam's frequency determinant
    (y = A cosh ax + B sinh ax + C cos bx + D sin bx, a^2, -b^2 the roots of
    r^4 + rho W^2 r^2 - W^2 = 0), by brentq on a sign scan."""

    def det(w):
        disc = math.sqrt(rho**2 * w**4 + 4 * w**2)
        a, b = math.sqrt((disc - rho * w**2) / 2), math.sqrt((disc + rho * w**2) / 2)
        e = math.exp(-a * L)  # scale the hyperbolic columns by e^{-aL}
        ch, sh = 0.5 * (1 + e * e), 0.5 * (1 - e * e)
        M = np.array(
            [
                [e, 0, 1, 0],
                [0, a * e, 0, b],
                [ch, sh, math.cos(b * L), math.sin(b * L)],
                [a * sh, a * ch, -b * math.sin(b * L), b * math.cos(b * L)],
            ]
        )
        return np.linalg.det(M)

    grid = np.linspace(1e-4, 0.5, 20001)
    vals = np.array([det(w) for w in grid])
    roots = []
    for i in np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]:
        roots.append(brentq(det, grid[i], grid[i + 1], xtol=1e-15, rtol=1e-14))
        if len(roots) == n:
            break
    return np.array(roots)


def test_rayleigh_beam_clamped_frequencies(straight, measured):
    # Clamped ends: the rotary mass matrix is full (psi_j' are not orthogonal), inverted in
    # assemble. The first three frequencies of the straight clamped Rayleigh beam (rho = 1)
    # against the roots of its exact frequency determinant: the Galerkin values are upper
    # bounds converging algebraically with the mode count (the exact mode is not a finite sum
    # of Euler-Bernoulli modes; measured rel errors with 8, 16, 32 modes: 4e-6, 2.4e-7, 1e-8 for
    # the third): with 16 modes rel 1e-6, and above the exact roots.
    rho = 1.0
    p = straight.replace(rotary_inertia=rho)
    modes = sj.linear_modes(p, n_axial=4, n_bending=16, supports="clamped")
    f = np.asarray(modes.frequencies)
    got = np.sort(f[np.asarray(modes.axial_fraction) < 0.5])[:3] * 2 * math.pi
    got = got * float(p.time_unit)
    exact = _clamped_rayleigh_omegas(float(p.L_nd), rho, 3)
    measured("rayleigh_clamped", np.max(np.abs(got / exact - 1)), tol=1e-6)
    assert np.all(got >= exact * (1 - 1e-12))


# ---- viscoelasticity: linear checks ---------------------------------------------------------


@pytest.mark.parametrize("supports", ["pinned", "clamped"])
def test_kelvin_voigt_modal_damping(straight, supports, measured):
    # Straight column at rest: axial and bending modes decouple and are linear; with
    # sigma = E (eps + tau eps_t) each mode obeys m q'' + k (q + tau q') = 0, so its eigenvalues
    # are s = w (-zeta +- i sqrt(1 - zeta^2)) with |s| = w, the elastic frequency, and
    # zeta_n = tau w_n / 2 = eta w_n / (2 E). Eigenvalues of the Jacobian of the solver's own
    # right-hand side against that: rel 1e-9 (a non-symmetric eigenproblem of size 18).
    p = straight.replace(kv_tau="0.5 ms", rotary_inertia=0.5)
    J, m = _rest_jacobian(p, supports, "kelvin_voigt")
    s = np.linalg.eigvals(_drop_base_states(J, m))
    s = s[np.imag(s) > 0]  # every mode is underdamped here: one per conjugate pair
    lin = sj.linear_modes(p, n_axial=5, n_bending=4, supports=supports)
    w = np.sort(np.asarray(lin.frequencies)) * 2 * math.pi * float(p.time_unit)
    tau = float(p.kv_tau / p.time_unit)
    order = np.argsort(np.abs(s))
    measured(f"kv_frequencies_{supports}", np.max(np.abs(np.abs(s)[order] / w - 1)), tol=1e-9)
    zeta = -np.real(s[order]) / np.abs(s[order])
    measured(f"kv_damping_{supports}", np.max(np.abs(zeta / (tau * w / 2) - 1)), tol=1e-9)


def test_sls_dispersion_relation(straight, measured):
    # Standard linear solid, E(t) = E (r + (1 - r) e^{-t/tau}): complex modulus
    # E*(s) = E (1 - g / (1 + s tau)), g = 1 - r. A linear mode of elastic frequency w then obeys
    # s^2 + w^2 E*(s)/E = 0, i.e. tau s^3 + s^2 + tau w^2 s + (1 - g) w^2 = 0: two decaying
    # oscillations (frequency and decay from E* at the modal frequency) and one relaxation
    # root. The eigenvalues of the solver's right-hand side (with the modal internal strains)
    # against the roots of these cubics, mode by mode: rel 1e-9.
    p = straight.replace(sls_tau="4 ms", sls_ratio=0.4, rotary_inertia=1.0)
    J, m = _rest_jacobian(p, "pinned", "sls")
    s = np.linalg.eigvals(_drop_base_states(J, m))
    tau, g = float(p.sls_tau / p.time_unit), 1 - float(p.sls_ratio)
    w2 = np.concatenate([np.asarray(m.k / m.m), np.asarray(m.kb / m.mb)])
    expect = np.concatenate([np.roots([tau, 1.0, tau * v, (1 - g) * v]) for v in w2])
    key = lambda z: (round(np.real(z), 6), round(np.imag(z), 6))  # noqa: E731
    got, expect = sorted(s, key=key), sorted(expect, key=key)
    got, expect = np.array(got), np.array(expect)
    np.testing.assert_allclose(got, expect, rtol=1e-9, atol=1e-12)
    measured("sls_roots", np.max(np.abs(got - expect) / np.abs(expect)), tol=1e-9)
    # the oscillating roots decay (the loss, Im E* at the modal frequency)
    osc = np.array([z for z in got if np.imag(z) > 1e-9])
    assert np.all(np.real(osc) < 0)


# ---- energy balance with dissipation --------------------------------------------------------


@pytest.mark.parametrize(
    "supports,viscoelastic,extra",
    [
        ("pinned", "elastic", dict(rotary_inertia=1.0, zeta_bending=0.05)),
        ("pinned", "kelvin_voigt", dict(KV, rotary_inertia=1.0, zeta_axial=0.05)),
        ("clamped", "kelvin_voigt", dict(KV, rotary_inertia=1.0)),
        ("pinned", "sls", dict(SLS, rotary_inertia=1.0)),
        ("clamped", "sls", dict(SLS, zeta_bending=0.05)),
    ],
)
def test_power_balance_of_the_right_hand_side(paper, supports, viscoelastic, extra):
    # Exactly, for the semi-discrete system at any state: d(kinetic + stored)/dt along the
    # vector field = base power P(0) v_b - dissipated power (the dissipation state's rate,
    # which includes modal damping; for the elastic model, modal damping's power is what is
    # left). Checked by a jvp of the energy along the right-hand side at a random state:
    # rel 1e-11 of the power scale (round-off of sums of O(1) terms).
    p = paper.replace(**extra)
    cfg = sj.ModelConfig(n_axial=6, n_bending=4, supports=supports)
    m = sj.assemble(p, cfg, material=viscoelastic)
    s0 = initial_state(m)
    rng = np.random.default_rng(2)
    s = s0 + 0.05 * jnp.asarray(rng.standard_normal(s0.shape))
    args = (m, sj.Constant(amplitude=0.3 * p.accel_unit), p.time_unit, p.accel_unit)
    dE, work_rate, diss, _ = power_balance(m, s, args)
    if viscoelastic != "elastic":
        assert float(diss) > 0
    scale = float(jnp.abs(work_rate) + jnp.abs(diss))
    assert abs(float(dE - (work_rate - diss))) < 1e-11 * scale


@pytest.mark.parametrize("viscoelastic,extra", [("kelvin_voigt", KV), ("sls", SLS)])
def test_energy_balance_with_dissipation_paper_20g(paper, viscoelastic, extra, measured):
    # Along the solve (the paper's 20 G case, 10 ms, rotary inertia on): base work = kinetic +
    # stored + dissipated, the dissipated energy a state integrated along like the work; at rtol
    # 1e-10 the defect is 1e-12 to 1e-10 of the work (measured: the record); 1e-8 leaves margin
    # without hiding a wrong term (the dissipated energy, asserted > 1e-4 of the work, would be
    # missing from the balance). The dissipated energy is positive and never decreases.
    p = paper.replace(rotary_inertia=1.0, **extra)
    r = sj.simulate(p, sj.constant(20), options=SMALL, viscoelastic=viscoelastic)
    W = np.asarray(r.base_work)
    D = np.asarray(r.dissipated_energy)
    E = np.asarray(r.kinetic_energy + r.strain_energy) + D
    measured(f"energy_balance_{viscoelastic}", np.max(np.abs(E - W)) / np.max(np.abs(W)), 1e-8)
    assert D[-1] > 1e-4 * W[-1] and np.all(np.diff(D) >= -1e-12 * W[-1])


# ---- the paper's claim: early elastic and damped responses almost coincide ------------------


def test_early_response_elastic_and_damped_almost_identical(paper, measured):
    # "the early time response for the elastic and damped models is almost identical": the
    # 20 G case over the first 5 ms (the axial wave reaches the head at 12.9 ms) with the
    # plausible values above. n_tail (the elastic rod's closed form) is off for the
    # viscoelastic models, so off for the elastic comparison too. Measured (8/6 modes), max
    # difference over 5 ms / the elastic peak:
    #   axial shortening: KV 1.7e-4, SLS 2.1e-5 (the displacement response: identical)
    #   base force:       KV 0.20,   SLS 0.038
    #   max fibre stress: KV 0.20,   SLS 0.043
    # so the claim holds for the displacements, and for the forces and stresses of the SLS
    # within 5 %; the Kelvin-Voigt column's viscous stress at the onset's strain rates lifts
    # the forces by up to 20 % (its damping grows with frequency: the sudden onset is where it
    # acts most). The mid-span deflection is micrometres then (peak 1.7e-5 m, sign changing)
    # and is not compared relatively. Bounds: the measured values with ~25 % margin.
    ts = np.linspace(0.0, 0.005, SMALL.n_save)
    el = sj.simulate(paper, sj.constant(20), options=SMALL.replace(n_tail=0), ts=ts)
    out = {}
    for name, ve, extra in [("kv", "kelvin_voigt", KV), ("sls", "sls", SLS)]:
        r = sj.simulate(
            paper.replace(**extra), sj.constant(20), options=SMALL, ts=ts, viscoelastic=ve
        )
        for ch in ("axial_shortening", "base_force", "max_stress"):
            a, b = np.asarray(getattr(el, ch)), np.asarray(getattr(r, ch))
            out[name, ch] = float(np.max(np.abs(b - a)) / np.max(np.abs(a)))
    bounds = {
        ("kv", "axial_shortening"): 2.5e-4,
        ("sls", "axial_shortening"): 3e-5,
        ("kv", "base_force"): 0.25,
        ("kv", "max_stress"): 0.25,
        ("sls", "base_force"): 0.05,
        ("sls", "max_stress"): 0.055,
    }
    for (model, ch), bound in bounds.items():
        measured(f"early_response_{model}_{ch}", out[model, ch], tol=bound)
    # the damping is there: not identical
    assert out["kv", "base_force"] > 0.1 and out["sls", "base_force"] > 0.01, out


# ---- differentiability, batching, options ---------------------------------------------------


def _loss(props, viscoelastic):
    r = sj.simulate(
        props,
        sj.constant(20),
        options=SMALL.replace(rtol=1e-12, atol=1e-14),
        viscoelastic=viscoelastic,
    )
    return jnp.mean((r.max_stress / 1e6) ** 2) + jnp.mean((r.midspan_deflection / 0.01) ** 2)


@pytest.mark.verification  # a reverse-mode program of the SLS model
def test_grad_through_simulate_matches_central_difference(paper):
    # jax.grad through the solve w.r.t. the new properties (the SLS model with rotary inertia
    # on: sls_tau, sls_ratio, rotary_inertia) against a central difference of d loss / d ln(x)
    # with a relative step of 1.5e-5: rel 1e-5 plus 1e-7 of the loss, the difference's floor
    # (rtol 1e-12 makes the solution smooth in the properties to ~1e-12 of the loss, over the
    # step ~1e-7; d loss / d ln(rotary_inertia) is only 0.4 % of the loss). Measured rel
    # differences: sls_tau 3.7e-7, sls_ratio 1.1e-7, rotary_inertia 5.5e-6. kv_tau through the
    # Kelvin-Voigt solve passes the same check (measured: kv_tau 4.7e-8, rotary_inertia 2.8e-6);
    # it is left out here for CI time (a reverse-mode compile is ~50 s on two cores).
    p = paper.replace(rotary_inertia=1.0, **SLS)
    g = jax.grad(_loss)(p, "sls")
    loss = float(_loss(p, "sls"))
    for name in ("sls_tau", "sls_ratio", "rotary_inertia"):
        x0 = np.float64(getattr(p, name))  # SI: an array (the unit rule)
        f = lambda s, name=name, x0=x0: _loss(p.replace(**{name: x0 * (1 + s)}), "sls")
        fd = float(finite_difference_jvp(f, 0.0, 1.0, scale=1000.0))
        ad = float(getattr(g, name)) * x0
        assert abs(ad - fd) <= 1e-5 * abs(fd) + 1e-7 * loss, (name, ad, fd)


@pytest.mark.verification  # a shared-stepping program of the SLS model
def test_batch_shared_stepping_equals_single(paper):
    # A batch over the new properties (sls_ratio and rotary_inertia per sample) stepped as one
    # system (stepping='shared', spinejax/_solve/packed.py: the internal strains and the dissipation
    # state are part of each sample's state) equals the single solves to the tolerance: the
    # batch's worst-sample norm gives steps at most each sample's own, rel 1e-6 of each
    # channel's peak. (stepping='per-sample' runs simulate's own program under lax.map; it
    # agrees to rel 1e-10, measured, and is left out for CI time.) New values do not recompile.
    ratios = jnp.array([0.3, 0.6, 0.9])
    rots = jnp.array([0.0, 0.5, 1.0])
    pb = paper.replace(sls_tau="15 ms", sls_ratio=ratios, rotary_inertia=rots)
    kw = dict(options=SMALL, viscoelastic="sls")
    shared = sj.simulate_batch(pb, sj.constant(20), stepping="shared", **kw)
    n0 = None
    for i in range(3):
        one = sj.simulate(
            paper.replace(sls_tau="15 ms", sls_ratio=ratios[i], rotary_inertia=rots[i]),
            sj.constant(20),
            **kw,
        )
        for ch in ("midspan_deflection", "base_force", "max_stress", "dissipated_energy"):
            a, c = np.asarray(getattr(one, ch)), np.asarray(getattr(shared, ch))
            np.testing.assert_allclose(c[i], a, rtol=0, atol=1e-6 * np.max(np.abs(a)), err_msg=ch)
        if n0 is None:
            n0 = sj.compile_count()
    assert sj.compile_count() == n0


def test_options_and_properties_are_validated(paper):
    with pytest.raises(sj.OptionError, match="material: got 'maxwell'"):
        sj.SolveOptions(material="maxwell")
    with pytest.raises(sj.PropertyError, match="sls_tau: got 0 s"):
        sj.simulate(paper, sj.constant(20), options=SMALL, viscoelastic="sls")
    for bad, msg in [
        (dict(sls_ratio=1.5), "sls_ratio: got 1.5"),
        (dict(kv_tau="-1 ms"), "kv_tau: got -1 ms"),
        (dict(rotary_inertia=-1.0), "rotary_inertia: got -1"),
    ]:
        with pytest.raises(sj.PropertyError, match=msg):
            sj.Properties.paper_1970(**bad)
    # quantities with units, as every dimensional property
    p = sj.Properties.paper_1970(kv_tau="0.2 ms", sls_tau="10 ms", sls_ratio=0.5)
    assert math.isclose(float(p.kv_tau), 2e-4) and math.isclose(float(p.sls_tau), 1e-2)
    # a file's [model] table selects the model; the property lists see the new properties
    o = sj.SolveOptions.from_table({"viscoelastic": "kelvin_voigt"})
    assert isinstance(o.material, sj.KelvinVoigt)  # the file's older key
    assert isinstance(sj.SolveOptions.from_table({"material": "sls"}).material, sj.SLS)
    for name in ("rotary_inertia", "kv_tau", "sls_tau", "sls_ratio"):
        assert name in sj.PROPERTY_FIELDS
