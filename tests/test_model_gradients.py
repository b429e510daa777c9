"""Differentiability: AD through the solve against finite differences, forward = reverse,
vmap/grad commute, and new parameter values never recompile."""

import diffrax as dfx
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from canonical import TINY
from helpers import SHORT, finite_difference_jvp, tree_allclose

import spinejax as sj
from spinejax._solve.solve import batch_chunk, serial_is_faster

# one xdist worker runs this file: its module fixtures (and caches) are built once
pytestmark = pytest.mark.xdist_group("gradients")

# Short window and few modes keep each compile cheap; rtol 1e-12 makes the solution smooth in
# the parameters to ~1e-12, so a central difference with a relative step 1.5e-6 is accurate to
# ~1e-7 and the rel 1e-5 is a real test.
SMOOTH = sj.SolveOptions(
    duration="12 ms", n_save=13, n_axial=6, n_bending=4, rtol=1e-12, atol=1e-14
)


# The single solves of the recompile and batch tests below: SHORT with a step limit that the
# stiff sample of the failure test exceeds (the others need 14 steps). One options value, so
# those tests share one compiled program instead of compiling three.
SINGLE = SHORT.replace(max_steps=35)


def _loss(props, amplitude, adjoint=None):
    r = sj.simulate(props, sj.Constant(amplitude=amplitude), options=SMOOTH, adjoint=adjoint)
    # fibre stress and deflection, each scaled to O(1)
    return jnp.mean((r.midspan_stress_total / 1e6) ** 2) + jnp.mean(
        (r.midspan_deflection / 0.01) ** 2
    )


@pytest.fixture(scope="module")
def ad_grad(paper):
    amp = jnp.asarray(20 * sj.G0)
    return jax.grad(_loss, argnums=(0, 1))(paper, amp)


@pytest.mark.verification  # a reverse-mode program (~13 s); test_failures' grad is the fast tier's
@pytest.mark.parametrize("name", ["E", "lam_bar", "Y0", "L", "M", "amplitude"])
def test_grad_matches_central_difference(paper, ad_grad, name, measured):
    amp0 = 20 * sj.G0
    gp, ga = ad_grad
    if name == "amplitude":
        x0, g = amp0, float(ga)
        f = lambda s: _loss(paper, amp0 * (1 + s))  # noqa: E731
    else:
        x0, g = np.float64(getattr(paper, name)), float(getattr(gp, name))
        f = lambda s: _loss(paper.replace(**{name: x0 * (1 + s)}), amp0)  # noqa: E731
    fd = float(finite_difference_jvp(f, 0.0, 1.0, scale=100.0))  # d loss / d ln(x)
    ad = g * x0
    measured(f"grad_vs_central_difference_{name}", abs(ad - fd) / abs(fd), tol=1e-5)


@pytest.mark.verification  # a ForwardMode Jacobian program
def test_jacfwd_equals_grad(paper, ad_grad, measured):
    # Forward mode (diffrax.ForwardMode) and reverse mode must give the same gradient, to
    # round-off of the two different linearisations (rel 1e-9).
    names = ["E", "lam_bar", "Y0"]

    def f(theta):
        p = paper.replace(**dict(zip(names, theta)))
        return _loss(p, jnp.asarray(20 * sj.G0), adjoint=dfx.ForwardMode())

    theta = jnp.stack([getattr(paper, n) for n in names])
    jf = jax.jacfwd(f)(theta)
    gp, _ = ad_grad
    rev = jnp.stack([getattr(gp, n) for n in names])
    jf, rev = np.asarray(jf), np.asarray(rev)
    measured("jacfwd_vs_grad", np.max(np.abs(jf - rev) / np.abs(rev)), tol=1e-9)


@pytest.mark.verification  # four programs: vmap of grad, grad of vmap, vmap, loop
def test_vmap_of_grad_equals_grad_of_vmap(paper, measured):
    amp = jnp.asarray(15 * sj.G0)
    Es = jnp.array([8e6, 1e7, 1.3e7]) * 6894.757 / 1e4 * 1.0  # 800..1300 psi in Pa

    def loss_E(E):
        return _loss(paper.replace(E=E), amp)

    vg = jax.vmap(jax.grad(loss_E))(Es)
    gv = jax.grad(lambda e: jnp.sum(jax.vmap(loss_E)(e)))(Es)
    vg, gv = np.asarray(vg), np.asarray(gv)
    measured("vmap_of_grad_vs_grad_of_vmap", np.max(np.abs(vg - gv) / np.abs(gv)), tol=1e-10)
    # and vmap equals a Python loop: the same steps, so the last save (a step end) agrees to
    # round-off (1e-12); the saves in between come from Dopri8's degree-7 dense output,
    # whose large coefficients turn the batched arithmetic's round-off into ~1e-12 of the
    # deflection and ~1e-10 of the stress. Cross-talk between samples would be O(1).
    loop = jnp.stack([loss_E(E) for E in Es])
    np.testing.assert_allclose(np.asarray(jax.vmap(loss_E)(Es)), np.asarray(loop), rtol=1e-9)

    def last(E):
        r = sj.simulate(paper.replace(E=E), sj.Constant(amplitude=amp), options=SMOOTH)
        return r.midspan_deflection[-1]

    np.testing.assert_allclose(
        np.asarray(jax.vmap(last)(Es)), np.asarray(jnp.stack([last(E) for E in Es])), rtol=1e-12
    )


def test_new_property_values_do_not_recompile(paper):
    sj.simulate(paper, sj.constant(20), options=SINGLE)
    n0 = sj.compile_count()
    for E, lam, y0, gz in [("50 MPa", 0.2, "30 mm", 10.0), ("80 MPa", 0.5, "10 mm", 25.0)]:
        p = paper.replace(E=E, lam_bar=lam, Y0=y0)
        sj.simulate(p, sj.constant(gz), options=SINGLE)
    assert sj.compile_count() == n0


def test_new_times_tolerances_and_unused_tail_modes_do_not_recompile(paper):
    # The options go whole into the program (_solve.solve._prepare): their save times, duration
    # and tolerances are traced, their static fields shape it; n_tail, where the tail
    # recovery does not apply (a viscoelastic column), is set to 0 and compiles nothing new.
    pulse = sj.constant(20)
    kv = TINY.replace(viscoelastic="kelvin_voigt")
    sj.simulate(paper, pulse, options=TINY)
    sj.simulate(paper, pulse, options=kv)
    n0 = sj.compile_count()
    for opts in (
        TINY.replace(duration="8 ms"),
        TINY.replace(rtol=1e-9, atol=1e-11),
        TINY.replace(ts=jnp.linspace(0.0, 0.012, 11)),
        kv.replace(n_tail=64),
        kv.replace(n_tail=0, duration="20 ms"),
    ):
        sj.simulate(paper, pulse, options=opts)
    assert sj.compile_count() == n0


@pytest.mark.parametrize(
    "chunk",
    [
        pytest.param(None, marks=pytest.mark.verification),  # one program each: the CPU
        1,  # default (1) is the fast tier's
        pytest.param(2, marks=pytest.mark.verification),
    ],
)
def test_batch_equals_single_and_isolates_failures(paper, chunk):
    # A sample that cannot finish within max_steps (a 100x stiffer column needs 65 Dopri8
    # steps, the others 14) is flagged, and the other samples equal their single solves exactly
    # (no NaN poisoning): whole batch vmapped (None), one at a time (1, the CPU default),
    # and chunks of 2 with a remainder.
    opts = SINGLE
    Es = jnp.array([6.9e7, 6.9e9, 9e7])
    batch = jax.tree_util.tree_map(lambda v: jnp.stack([v] * 3), paper)
    batch = eqx.tree_at(lambda p: p.E, batch, Es)
    pulses = sj.Constant(amplitude=jnp.array([20.0, 10.0, 15.0]) * sj.G0)
    out = sj.simulate_batch(
        batch, pulses, pulse_axis=0, chunk=chunk, options=opts, stepping="per-sample"
    )
    ok = np.asarray(out.ok)
    assert ok.tolist() == [True, False, True]
    assert int(out.result[1]) == int(dfx.RESULTS.max_steps_reached._value)
    for i in (0, 2):
        single = sj.simulate(
            paper.replace(E=Es[i]),
            sj.Constant(amplitude=float(pulses.amplitude[i])),
            options=opts,
        )
        got = jax.tree_util.tree_map(lambda v: v[i], out)
        # equal to round-off: vmapped reductions sum in another order, and the early values
        # (~1 Pa) are a cancellation of terms of the peak's size (~1e6 Pa)
        peak = float(np.max(np.abs(single.midspan_stress_total)))
        assert tree_allclose(
            got.midspan_stress_total, single.midspan_stress_total, rtol=1e-10, atol=1e-12 * peak
        )
        assert np.all(np.isfinite(np.asarray(got.base_force)))


@pytest.mark.parametrize("chunk", [pytest.param(None, marks=pytest.mark.verification), 1])
def test_batch_with_shared_scalar_fields_equals_single(paper, chunk):
    # Fields left scalar are shared by the batch (computed once, one quadrature matrix); the
    # samples must still equal their single solves, to round-off (measured 1.6e-15 of peak;
    # 1e-12 as above). Over long runs the different operation order can change an adaptive
    # step decision and then move results by up to ~rtol of the peak; not on this short case.
    Es = jnp.array([6.9e7, 9e7])
    y0s = jnp.array([0.03, 0.04])
    batch = eqx.tree_at(lambda p: (p.E, p.Y0), paper, (Es, y0s))
    out = sj.simulate_batch(
        batch, sj.constant(20), chunk=chunk, options=SINGLE, stepping="per-sample"
    )
    assert out.midspan_stress_total.shape == (2, 6) and np.all(np.asarray(out.ok))
    for i in range(2):
        single = sj.simulate(paper.replace(E=Es[i], Y0=y0s[i]), sj.constant(20), options=SINGLE)
        peak = float(np.max(np.abs(single.midspan_stress_total)))
        np.testing.assert_allclose(
            np.asarray(out.midspan_stress_total[i]),
            np.asarray(single.midspan_stress_total),
            rtol=0,
            atol=1e-12 * peak,
        )


def test_batch_rejects_mismatched_batch_sizes(paper):
    bad = eqx.tree_at(
        lambda p: (p.E, p.Y0), paper, (jnp.array([6.9e7, 9e7]), jnp.array([0.03, 0.04, 0.05]))
    )
    with pytest.raises(ValueError, match="same size"):
        sj.simulate_batch(bad, sj.constant(20), duration="10 ms", n_save=6)
    with pytest.raises(ValueError, match="chunk"):
        sj.simulate_batch(
            eqx.tree_at(lambda p: p.E, paper, jnp.array([6.9e7, 9e7])),
            sj.constant(20),
            duration="10 ms",
            n_save=6,
            chunk=0,
        )


def test_one_sample_at_a_time_is_chosen_per_platform():
    # The single rule behind simulate_batch's chunk='auto' and the Monte Carlo engine's
    # per-device loop: lax.map on CPUs (faster there, benchmarks/profile_solve.py), vmap on
    # accelerators, and vmap for a mixed set (an accelerator among them sets the pace).
    from types import SimpleNamespace

    cpu, gpu = SimpleNamespace(platform="cpu"), SimpleNamespace(platform="gpu")
    assert serial_is_faster([cpu, cpu])
    assert not serial_is_faster([gpu])
    assert not serial_is_faster([cpu, gpu])
    assert serial_is_faster() == (jax.default_backend() == "cpu")
    assert batch_chunk(10, "auto") == (1 if jax.default_backend() == "cpu" else None)
    assert batch_chunk(10, 4) == 4 and batch_chunk(3, 4) is None and batch_chunk(3, None) is None
