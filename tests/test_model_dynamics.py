"""Dynamic checks: energy balance, exact straight-rod waves, quasi-static amplification."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from exact_rod import straight_rod_step

import spinejax as sj

# the paper's 20 G case at production mode counts and windows (16 / 8 to 64 modes, up to
# 300 ms): verification tier; the fast tier checks the same energy identity on the tiny
# canonical configuration (test_refinements, test_eccentricity, test_seat)
pytestmark = pytest.mark.verification


def test_work_energy_balance_paper_20g(paper, measured):
    # The semi-discrete Galerkin system is exactly Lagrangian (quadrature energy), so kinetic +
    # strain energy - base work is zero up to the integrator's error; at rtol 1e-10 the defect is
    # ~1e-12 of the work (benchmarks/results/verification.json). 1e-7 leaves margin without hiding a
    # wrong term (a missing stretching or end-mass term breaks this at the 1e-2 level).
    r = sj.simulate(paper, sj.constant(20), n_axial=16, n_bending=8, rtol=1e-10, atol=1e-12)
    E = np.asarray(r.kinetic_energy + r.strain_energy)
    W = np.asarray(r.base_work)
    measured("energy_balance_20g", np.max(np.abs(E - W)) / np.max(np.abs(W)), tol=1e-7)
    assert np.max(W) > 0


def test_free_vibration_conserves_energy(paper, measured):
    # One full 10 ms sine period of base acceleration (peak 30 G, a tabulated pulse) leaves the
    # seat at rest again and the column in large free vibration (slopes > 0.5 rad); from then
    # on a = 0 and the base, at rest, does no work, so the energy is constant. 300 ms is ~4
    # axial and >1 bending period (and many periods of the higher modes); drift must stay below
    # 1e-6 (the tolerance) at rtol 1e-11.
    tp = np.linspace(0.0, 0.010, 401)
    pulse = sj.Tabulated.from_arrays(tp, 30 * sj.G0 * np.sin(2 * np.pi * tp / 0.010))
    ts = np.linspace(0.010, 0.300, 59)
    r = sj.simulate(paper, pulse, ts=ts, n_axial=8, n_bending=6, rtol=1e-11, atol=1e-13)
    E = np.asarray(r.kinetic_energy + r.strain_energy)
    W = np.asarray(r.base_work)
    # the seat velocity after the pulse is zero only to the integrator tolerance
    assert np.ptp(W) < 1e-7 * abs(W[0])
    measured("free_vibration_drift", np.max(np.abs(E - E[0])) / E[0], tol=1e-6)
    # the perturbation is large: slopes swing well beyond the rest value pi Y0/L = 0.35 rad
    assert float(np.max(r.max_slope)) > 0.42


@pytest.fixture(scope="module")
def straight_case(straight):
    p = straight
    ts = np.linspace(0.0, 0.040, 401)  # t = 0..3.1 L: three reflections at the head/base
    L, lam = float(p.L_nd), float(p.lam_nd)
    a = 20 * sj.G0 / float(p.accel_unit)
    exact = straight_rod_step(L, lam, a, ts / float(p.time_unit))
    return p, ts, exact


def test_straight_rod_against_characteristics(straight_case, measured):
    # Y0 = 0: no bending; the axial problem is linear and the characteristics solution is
    # exact. Plain modal forces converge like 1/N (the onset kinks travelling along the rod
    # give modal coefficients ~ 1/n^2; measured base force 5.2e-3, 2.5e-3, 1.3e-3 of peak at
    # N = 16, 32, 64); the head displacement, an integral quantity, much faster. With the
    # closed-form response of the next 512 modes to the onset (the default), the forces are
    # accurate at any N: measured 1.5e-4 (base), 1.2e-4 (head) from N = 8 to 64, the rest being
    # the modes beyond N + 512.
    p, ts, exact = straight_case
    F, r = float(p.force_unit), float(p.r)

    def errors(na, n_tail):
        res = sj.simulate(
            p,
            sj.constant(20),
            ts=ts,
            n_axial=na,
            n_bending=1,
            rtol=1e-10,
            atol=1e-12,
            n_tail=n_tail,
        )
        e = {}
        for ch, scale in (("base_force", F), ("head_force", F), ("head_displacement", r)):
            got = np.asarray(getattr(res, ch)) / scale
            e[ch] = np.max(np.abs(got - exact[ch])) / np.max(np.abs(exact[ch]))
        return e

    plain = {na: errors(na, 0) for na in (32, 64)}
    rate = {ch: math.log2(plain[32][ch] / plain[64][ch]) for ch in plain[64]}
    print("plain modal error vs exact", plain, "observed rates", rate)
    for na in (32, 64):
        measured(f"characteristics_plain_base_force_{na}", plain[na]["base_force"])
    # first order, as the kink argument predicts: a rate above 0.8
    measured("characteristics_plain_base_force_rate", rate["base_force"], lo=0.8)
    measured("characteristics_plain_head_displacement_rate", rate["head_displacement"], lo=2.5)
    measured("characteristics_plain_head_displacement_64", plain[64]["head_displacement"], 1e-7)
    tail = {na: errors(na, 512) for na in (8, 32)}
    print("with tail modes", tail)
    for ch in ("base_force", "head_force"):
        measured(f"characteristics_tail_{ch}", max(e[ch] for e in tail.values()), tol=3e-4)


def test_tail_modes_carry_the_axial_damping(straight_case):
    # The closed-form tail (n_tail) is the truncated modes' linear response to a jump of a(t).
    # With modal damping each of those modes rings down as e^(-zeta w s); on the linear
    # straight rod the tail from mode 9 on must then equal modes 9..32 solved explicitly
    # (damped) plus the tail from mode 33: the forces at 8 and 32 axial modes agree to the
    # modes beyond 520 (measured 2e-5 of peak at zeta 0.2, 201 saves). With an undamped tail
    # (the defect this guards) they differed by 1.2 % (base) and 3.7 % (head force).
    p, ts, _ = straight_case
    p = p.replace(zeta_axial=np.asarray(0.2))
    runs = {
        na: sj.simulate(p, sj.constant(20), ts=ts, n_axial=na, n_bending=1, rtol=1e-10, atol=1e-12)
        for na in (8, 32)
    }
    for ch in ("base_force", "head_force", "midspan_force"):
        coarse, fine = (np.asarray(getattr(runs[na], ch)) for na in (8, 32))
        err = np.max(np.abs(coarse - fine)) / np.max(np.abs(fine))
        assert err < 2e-4, (ch, err)


@pytest.mark.parametrize("ratio", [0.5, 0.8])
def test_quasi_static_amplification(paper, ratio, measured):
    # Below buckling a slowly-settled uniform compression P amplifies the initial bow by
    # 1/(1 - P/P_cr). A heavy end mass (lam_bar = 100) makes P(x) = a (lam + L - x) uniform to
    # 0.5 %, which moves the amplification only at second order (~1e-5); damping settles the
    # transients (the static state does not depend on it); a tiny Y0 keeps the stretching
    # nonlinearity ~1e-8. Tolerance 1e-4.
    p = paper.replace(lam_bar=100.0, Y0="0.002 in", zeta_axial=0.7, zeta_bending=0.5)
    L, lam = float(p.L_nd), float(p.lam_nd)
    a_nd = ratio * (math.pi / L) ** 2 / (lam + L / 2)  # P(L/2) = ratio * P_cr
    ts = np.array([0.0, 40000 * float(p.time_unit)])
    r = sj.simulate(
        p,
        sj.Constant(amplitude=a_nd * float(p.accel_unit)),
        ts=ts,
        n_axial=4,
        n_bending=3,
        rtol=1e-10,
        atol=1e-13,
    )
    amp = float(r.midspan_offset[-1] / p.Y0)
    measured(
        f"quasi_static_amplification_{ratio * 100:.0f}pc", abs(amp * (1 - ratio) - 1), tol=1e-4
    )


def test_quadrature_is_converged(paper):
    # The default Gauss rule integrates the modal products to round-off: doubling it changes
    # nothing beyond the integrator's tolerance.
    kw = dict(duration="20 ms", n_save=21, n_axial=12, n_bending=6, rtol=1e-11, atol=1e-13)
    a = sj.simulate(paper, sj.constant(20), **kw)
    q = sj.ModelConfig(n_axial=12, n_bending=6).quad
    b = sj.simulate(paper, sj.constant(20), n_quad=2 * q, **kw)
    for ch in ("midspan_deflection", "base_force", "midspan_stress_total"):
        x, y = np.asarray(getattr(a, ch)), np.asarray(getattr(b, ch))
        assert np.max(np.abs(x - y)) < 1e-8 * np.max(np.abs(y))


def test_float32_option_error_is_small(paper):
    # float32 is a throughput option: at rtol 1e-5 (float32 cannot honour much tighter) the
    # paper's 20 G fibre stress stays within 1 % of the float64 answer (measured 0.2 %).
    p32 = jax.tree_util.tree_map(lambda v: v.astype(jnp.float32), paper)
    ts = jnp.linspace(0, 0.040, 81, dtype=jnp.float32)
    kw = dict(n_axial=16, n_bending=8)
    r32 = sj.simulate(
        p32, sj.Constant(amplitude=jnp.float32(20 * sj.G0)), ts=ts, rtol=1e-5, atol=1e-7, **kw
    )
    r64 = sj.simulate(paper, sj.constant(20), ts=np.asarray(ts, float), **kw)
    assert r32.midspan_stress_total.dtype == jnp.float32
    s64 = np.asarray(r64.midspan_stress_total)
    err = np.max(np.abs(np.asarray(r32.midspan_stress_total, float) - s64)) / np.max(s64)
    assert err < 1e-2
