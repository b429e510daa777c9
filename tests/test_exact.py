"""The exact-kinematics option (``kinematics='exact'``, spinejax/_solve/exact.py): the JAX chain
against the independent numpy elastica (tests/reference_elastica.py, verified in
tests/test_elastica.py against Euler's elastica, its own second-order grid convergence and
the moderate-rotation FD reference), its energy balance, the small-rotation limit against
the moderate-rotation model, derivatives against central differences, batching without
recompiling, and the options it refuses."""

from typing import Any

import diffrax as dfx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import central_difference
from reference_elastica import elastica_solve

import spinejax as sj

N = 32  # the chain of the shared solve: the same discretisation as the reference's
KW: dict[str, Any] = dict(kinematics="exact", n_segments=N, n_save=101)


@pytest.fixture(scope="module")
def paper_exact(paper):
    """The paper's 20 G case over 40 ms (to 1.58 rad and 8 % strain) on 32 segments, with
    the numpy reference on the same chain."""
    resp = sj.simulate(paper, sj.constant(20), **KW)
    t_nd = np.asarray(resp.t / paper.time_unit)
    a_nd = float(20 * sj.G0 / paper.accel_unit)
    ref = elastica_solve(
        float(paper.L_nd),
        float(paper.lam_nd),
        float(paper.Y0_nd),
        a_nd,
        t_nd,
        n_cells=N,
        d_over_r=float(paper.d / paper.r),
        rtol=1e-11,
        atol=1e-13,
    )
    return resp, ref


@pytest.mark.verification  # the paper's 20 G case on 32 segments over 40 ms
def test_agrees_with_the_numpy_elastica(paper, paper_exact, measured):
    # The same discrete model (nodes at equal arc length on the bow, exact turning angles,
    # lumped masses) written twice: the JAX one in the base frame relative to rest, its arc
    # length by Gauss-Legendre and Newton, the numpy one in absolute coordinates with
    # elliptic integrals, DOP853 at rtol 1e-11. What is left is the two integrators' error
    # (Dopri8 at rtol 1e-8): measured 1.3e-9 (deflection) to 5.7e-7 (mid-span stress) of
    # the running peak over 40 ms past 1.5 rad. Bar 5e-6 of peak for every channel.
    resp, ref = paper_exact
    F, E, r = float(paper.force_unit), float(paper.E), float(paper.r)
    scales = dict(
        midspan_deflection=r,
        midspan_offset=r,
        head_displacement=r,
        base_force=F,
        head_force=F,
        midspan_force=F,
        midspan_moment=float(paper.EI) / r,
        midspan_stress_total=E,
        midspan_stress_anterior=E,
        max_stress=E,
        max_stress_anterior=E,
        max_stress_posterior=E,
        max_tensile_stress=E,
        kinetic_energy=F * r,
        base_work=F * r,
        max_slope=1.0,
        max_strain=1.0,
    )
    for name, scale in scales.items():
        ours = np.asarray(getattr(resp, name)) / scale
        theirs = ref["work" if name == "base_work" else name]
        measured(
            f"exact_vs_numpy_{name}", np.max(np.abs(ours - theirs)) / np.max(np.abs(theirs)), 5e-6
        )
    # where the column's maximum stress is: the refined location moves by the value's error
    # over the profile's curvature, so compare to 1e-4 of the span (t = 0: no stress, no place)
    x_ours = np.asarray(resp.max_stress_x)[1:] / r
    dx = np.max(np.abs(x_ours - ref["max_stress_x"][1:])) / float(paper.L_nd)
    measured("exact_max_stress_location", dx, tol=1e-4)
    assert bool(resp.ok) and resp.kinematics == "exact"


@pytest.mark.verification  # the paper's 20 G case on 32 segments over 40 ms
def test_energy_balance(paper_exact, measured):
    # The chain is the Euler-Lagrange system of its discrete Lagrangian, so kinetic + strain
    # energy equals the base's work exactly, semi-discretely; what is left is the
    # integrator's error (measured 5e-12 of the work at rtol 1e-8). Bar 1e-9.
    resp, _ = paper_exact
    work = np.asarray(resp.base_work)
    err = np.max(np.abs(work - np.asarray(resp.kinetic_energy + resp.strain_energy)))
    measured("exact_energy_balance", err / work.max(), tol=1e-9)
    assert np.max(np.abs(np.asarray(resp.dissipated_energy))) < 1e-9 * work.max()


@pytest.mark.verification  # the paper's 20 G case on 32 segments over 40 ms
def test_validity_holds_past_0_5_rad_and_ends_where_the_column_folds_back(paper_exact):
    # Past 0.5 rad (at 16.7 ms in the moderate-rotation model) the chain is still inside its
    # theory, up to where its tangent turns past a quarter turn somewhere (|theta| > pi/2):
    # from there the column folds back towards the seat, which the chain (no self- or seat
    # contact) cannot represent. The paper's 20 G case reaches 1.58 rad at 40 ms, with the
    # strain under its 10 % limit (8 %): validity ends at the first saved time past pi/2.
    resp, _ = paper_exact
    slope = np.asarray(resp.max_slope)
    assert resp.slope_limit == sj.FOLD_LIMIT == np.pi / 2
    first = int(np.argmax(slope > np.pi / 2))
    assert first > 0 and slope[first - 1] > 1.5
    valid = np.asarray(resp.valid)
    assert valid[:first].all() and not valid[first:].any()
    assert np.max(np.asarray(resp.max_strain)) < 0.1


@pytest.mark.verification  # beside the modal defaults (32 / 32 modes)
def test_small_rotation_limit_is_the_moderate_rotation_model(paper, measured):
    # A bow of 0.1 in (slope b = pi Y0 / L = 0.017 rad) at 2 G over 40 ms: rotations and
    # strains are small, and the two theories differ by what the moderate-rotation one
    # drops, O(b^2) = 3e-4 (the arc is b^2 / 4 longer than its chord, the inclined ends),
    # plus the discretisations: the chain's of the onset front, which it disperses (first
    # order in the forces), and the modal truncation. Measured on 32 segments: head
    # displacement 1.6e-4 of peak (on 64 segments it halves with Y0 squared: the theory's
    # b^2), mid-span deflection 2.3e-3, base force 1.2e-2 (7.5e-3 on 64 segments).
    # Bars: 5e-4, 5e-3, 2e-2. The same solve program as the fixture's (no new compile).
    props = paper.replace(Y0="0.1 in")
    exact = sj.simulate(props, sj.constant(2), **KW)
    modal = sj.simulate(props, sj.constant(2), n_save=101)
    for name, bar in (
        ("head_displacement", 5e-4),
        ("midspan_deflection", 5e-3),
        ("base_force", 2e-2),
    ):
        a, b = np.asarray(getattr(exact, name)), np.asarray(getattr(modal, name))
        measured(f"exact_small_rotation_{name}", np.max(np.abs(a - b)) / np.max(np.abs(b)), bar)


@pytest.mark.verification  # reverse- and forward-mode programs of the chain
def test_derivatives_against_central_differences(paper, measured):
    # The chain's geometry (arc length, Newton inversion) and the solve are traced, so the
    # outputs are differentiable in the bow Y0, the mass ratio and E. Forward sensitivities
    # (the fits' path, jacfwd) and reverse mode (jax.grad, the default adjoint) against
    # central differences with h = 1e-4 relative: truncation ~1e-8, and the step-size
    # choice's jitter ~rtol / h, hence rtol 1e-11. Over 10 ms on 8 segments (the derivative
    # machinery depends on neither). Measured agreement 5e-9 (both modes). Bar 1e-6.
    kw: dict[str, Any] = dict(KW, rtol=1e-11, atol=1e-13)
    theta = jnp.array([float(paper.Y0), float(paper.lam_bar), float(paper.E)])

    def outputs(th, **options):
        p = paper.replace(Y0=th[0], lam_bar=th[1], E=th[2])
        r = sj.simulate(p, sj.constant(20), **(kw | options))
        return jnp.stack([r.max_stress[-1] / 1e6, r.base_force[-1] / 1e3])

    small: dict[str, Any] = dict(n_segments=8, duration="10 ms", n_save=11)
    jac = jax.jacfwd(lambda th: outputs(th, adjoint=sj.ForwardSensitivity(), **small))(theta)
    grad = jax.grad(lambda th: outputs(th, **small)[0])(theta)
    jac_err, grad_err = [], []
    for i in range(3):
        t = jnp.zeros(3).at[i].set(1.0)
        fd = np.asarray(
            central_difference(lambda th: outputs(th, **small), theta, t, 1e-4 * theta[i])
        )
        jac_err.append(np.max(np.abs(np.asarray(jac[:, i]) - fd) / np.abs(fd)))
        grad_err.append(abs(float(grad[i]) - fd[0]) / abs(fd[0]))
    measured("exact_jacfwd_vs_central_difference", max(jac_err), tol=1e-6)
    measured("exact_grad_vs_central_difference", max(grad_err), tol=1e-6)


@pytest.mark.verification  # the paper's 20 G case on 32 segments over 40 ms
def test_batch_matches_single_and_does_not_recompile(paper, paper_exact, measured):
    # A batch over E and Y0 gives each sample's single solve (round-off), and new property
    # values reuse the compiled programs (the chain's geometry is traced, not static).
    resp, _ = paper_exact
    before = sj.compile_count()
    other = sj.simulate(paper.replace(E=paper.E * 1.1), sj.constant(20), **KW)
    assert sj.compile_count() == before
    batch = paper.replace(E=jnp.stack([paper.E, paper.E * 1.1]), Y0=jnp.stack([paper.Y0] * 2))
    rb = sj.simulate_batch(batch, sj.constant(20), **KW)
    worst = 0.0
    for k, single in enumerate((resp, other)):
        for name in ("midspan_deflection", "base_force", "max_stress"):
            a, b = np.asarray(getattr(rb, name))[k], np.asarray(getattr(single, name))
            assert np.allclose(a, b, rtol=1e-10, atol=1e-12 * np.max(np.abs(b))), name
            worst = max(worst, float(np.max(np.abs(a - b)) / np.max(np.abs(b))))
    measured("exact_batch_vs_single", worst, tol=1e-10)
    assert np.all(np.asarray(rb.ok))
    with pytest.raises(sj.OptionError, match="stepping"):
        sj.simulate_batch(batch, sj.constant(20), stepping="shared", **KW)


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(supports="clamped"), "supports: got 'clamped' with kinematics='exact'"),
        (dict(material="sls"), "material: got 'sls' with kinematics='exact'"),
        (dict(seat="cushion"), "seat: got 'cushion' with kinematics='exact'"),
        (dict(n_segments=63), "n_segments: got 63, expected an even integer >= 4"),
        (dict(n_segments=2048), "n_segments: got 2048, expected at most 1024"),
        (dict(initial_shape=np.ones(32)), "initial_shape: given with kinematics='exact'"),
    ],
)
def test_refused_options(change, match):
    with pytest.raises(sj.OptionError, match=match.replace("(", r"\(")):
        sj.SolveOptions(kinematics="exact", **change)


def test_segments_without_exact_kinematics_are_refused():
    # n_segments shapes only the exact chain: set with the modal model it would be silently
    # unused, so it is an error naming the option
    with pytest.raises(sj.OptionError, match="n_segments: got 64 with kinematics='moderate'"):
        sj.SolveOptions(n_segments=64)


@pytest.mark.parametrize("name, value", [("head_offset", "-30 mm"), ("zeta_axial", 0.05)])
def test_refused_properties(paper, name, value):
    # the chain models none of the modal model's refinements: a non-zero one is an error,
    # not silently dropped
    with pytest.raises(sj.PropertyError, match=f"{name}: got .* with kinematics='exact'"):
        sj.simulate(paper.replace(**{name: value}), sj.constant(20), **KW)


def test_campaign_and_spec_tables_take_it():
    # the [model] table of a fit campaign or an uncertainty spec selects it like any option
    opts = sj.SolveOptions.from_table({"kinematics": "exact", "n_segments": 64})
    assert opts.kinematics == sj.Exact() and opts.n_segments == 64
    # the name and the component are one option: equal options, one program
    assert opts == sj.SolveOptions(kinematics=sj.Exact(), n_segments=64)
    with pytest.raises(sj.OptionError, match="model.kinematics"):
        sj.SolveOptions.from_table({"kinematics": "finite"})
    assert isinstance(sj.SolveOptions(kinematics="exact").diffrax_solver, dfx.Dopri8)
