"""The column's critical section: the span-wise fibre-stress maxima of spinejax/_outputs/stress.py.

Measured on the paper's 20 G case over 0-40 ms (201 saved times, default 32 + 32 modes),
the numbers the README quotes (pinned / clamped):

- resolution: the default 65 stations with the parabolic refinement against the same solve
  on 1025 stations: max_stress within 3.9e-4 / 1.8e-4 of its peak, its location within
  0.081 / 0.015 in (so the default n_field = 65 stays).
- against the independent FD reference (tests/reference_fd.py, split, axial_refine 4, 128
  cells, h = 0.14 in): within 9.7e-4 / 5.0e-3 of peak (pinned at 256 cells: 8.9e-4);
  location within 0.086 / 0.141 in (one FD cell) where the maximum is well separated.
- the maximum over 0-40 ms: pinned 2582 psi at x = 3.31 in from the base, at 40 ms (still
  rising); clamped 4220 psi at the clamped base (x = 0).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import STRESS_FD_CASE, STRESS_FD_TIMES, finite_difference_jvp, stress_fd

import spinejax as sj
from spinejax._outputs.stress import refined_max

IN = 0.0254  # m
PSI = 6894.757293168361  # Pa
TS = STRESS_FD_TIMES  # 201 times over 40 ms (the stored FD solutions')
FINE = 1025  # = 64 * 16 + 1: the default 65 stations are every 16th fine station
FD_CELLS = STRESS_FD_CASE["n_cells"]


# ---- 1. the parabolic refinement ---------------------------------------------------------
@pytest.mark.parametrize("x0", [0.137, 0.5, 0.5123, 0.86, 0.9001])
def test_refined_max_is_exact_for_a_parabola(x0):
    """A quadratic profile is its own parabola through any three stations: the refined
    maximum and location are exact to round-off (1e-12, values of order 1)."""
    x = jnp.linspace(0.0, 1.0, 17)
    f = (2.5 - 3.7 * (x - x0) ** 2)[None, :]
    v, xv = refined_max(f, x)
    np.testing.assert_allclose(v, [2.5], rtol=1e-12)
    np.testing.assert_allclose(xv, [x0], atol=1e-12)


def test_refined_location_is_continuous():
    """A bump moving through the grid gives a location that moves with it: no jump where the
    largest sample changes station (a plain argmax jumps by a whole station, 1/16 here).
    The bump is not quadratic: the refinement error is O(h^3) (measured 1.6e-4 at h = 1/16,
    tolerance 2e-4), and the largest step stays within twice the vertex's own step."""
    x = jnp.linspace(0.0, 1.0, 17)
    x0s = jnp.linspace(0.3, 0.45, 301)
    f = jnp.cos(3.0 * (x[None, :] - x0s[:, None]))
    _, xv = refined_max(f, x)
    steps = np.abs(np.diff(np.asarray(xv)))
    assert steps.max() < 2.0 * float(x0s[1] - x0s[0]), steps.max()
    np.testing.assert_allclose(xv, x0s, atol=2e-4)


def test_end_point_maximum_stays_at_the_end():
    """A profile rising to an end keeps its maximum there (no extrapolation past it)."""
    x = jnp.linspace(0.0, 1.0, 9)
    f = jnp.stack([1.0 + x**2, 2.0 - x])  # max at x = 1 and at x = 0
    v, xv = refined_max(f, x)
    np.testing.assert_array_equal(np.asarray(xv), [1.0, 0.0])
    np.testing.assert_array_equal(np.asarray(v), [2.0, 2.0])


def test_refined_max_gradient_is_the_vertex_value_derivative():
    """jax.grad of the refined maximum w.r.t. the samples is the derivative of the vertex
    value f0 - (fm - fp)^2 / (8 (fm - 2 f0 + fp)) of the parabola through the largest sample
    and its neighbours (closed form, rel 1e-10: round-off), zero elsewhere, and it matches
    central differences along random tangents (rel 1e-6: the sqrt(eps) step's error is
    ~1e-8 and the largest sample does not change within it)."""
    x = jnp.linspace(0.0, 1.0, 11)
    f = jnp.sin(2.5 * x) + 0.1 * x
    fn = lambda s: refined_max(s[None, :], x)[0][0]  # noqa: E731
    g = np.asarray(jax.grad(fn)(f))
    k = int(jnp.argmax(f))
    fm, f0, fp = (float(f[k + i]) for i in (-1, 0, 1))
    q = (fm - fp) / (fm - 2 * f0 + fp)
    want = np.zeros(f.shape)
    want[k - 1 : k + 2] = [-q / 4 + q * q / 8, 1 - q * q / 4, q / 4 + q * q / 8]
    np.testing.assert_allclose(g, want, rtol=1e-10, atol=1e-14)
    for seed in range(3):
        t = jax.random.normal(jax.random.PRNGKey(seed), f.shape)
        np.testing.assert_allclose(g @ np.asarray(t), finite_difference_jvp(fn, f, t), rtol=1e-6)


# ---- the paper's 20 G case on a fine grid (one solve per support) -------------------------
@pytest.fixture(scope="module", params=["pinned", "clamped"])
def fine(request, paper):
    """(supports, response on FINE stations with fields, default-station max_stress and its
    location recomputed from the fine fields' every 16th station)."""
    r = sj.simulate(
        paper, sj.constant(20), ts=TS, supports=request.param, n_field=FINE, fields=True
    )
    x = jnp.asarray(r.fields_x)
    coarse = refined_max(jnp.asarray(r.stress_field)[:, ::16], x[::16])
    return request.param, r, tuple(np.asarray(c) for c in coarse)


@pytest.mark.verification  # 32 / 32 modes on 1,025 stations
def test_default_stations_resolve_the_maximum(fine, measured):
    """2. The default stations (65, refined) against 1025 stations of the same solve: the
    maximum within 1e-3 of its peak and its location within 0.15 in (measured pinned 3.9e-4
    and 0.08 in: the profile's peak near the base is sharp, h = 0.27 in at 65 stations)."""
    supports, r, (ms, msx) = fine
    assert sj.SolveOptions().n_field == 65  # the stations subsampled above
    fs, fx = np.asarray(r.max_stress), np.asarray(r.max_stress_x)
    err = np.max(np.abs(ms - fs)) / fs.max()
    dx = np.max(np.abs(msx - fx)) / IN
    print(supports, f"resolution err {err:.2e} of peak, location {dx:.3f} in")
    print(supports, f"peak {fs.max() / PSI:.1f} psi at {fx[np.argmax(fs)] / IN:.3f} in")
    measured(f"stations_{supports}_max", err, tol=1e-3)
    measured(f"stations_{supports}_location_in", dx, tol=0.15)


@pytest.mark.verification  # 32 / 32 modes on 1,025 stations
def test_other_channels_are_consistent(fine, paper):
    """4. max_stress = max(anterior, posterior) (to round-off: the same profiles); the
    tensile maximum and max_stress equal the largest of their profiles on the fine grid
    (refined >= sampled, above by < 1e-5 of peak at h = L/1024); max_stress bounds the
    mid-span total stress; base_accel is the constant 20 G pulse."""
    _, r, _ = fine
    ms = np.asarray(r.max_stress)
    np.testing.assert_allclose(
        ms, np.maximum(r.max_stress_anterior, r.max_stress_posterior), rtol=1e-12, atol=1e-6
    )
    sf = np.asarray(r.stress_field)
    tens = sf - 2.0 * np.asarray(r.force_field) / float(paper.A)  # |sigma_b| - sigma_a
    for got, prof in ((ms, sf), (np.asarray(r.max_tensile_stress), tens)):
        over = got - prof.max(axis=1)
        assert np.all(over >= -1e-9 * ms.max()) and np.all(over < 1e-5 * ms.max()), over
    assert np.all(ms >= np.asarray(r.midspan_stress_total) - 1e-9 * ms.max())
    np.testing.assert_allclose(r.base_accel[1:], 20 * sj.G0, rtol=1e-14)


# ---- 3. against the independent finite-difference reference -------------------------------
@pytest.mark.verification  # 32 / 32 modes on 1,025 stations against the stored FD
def test_max_stress_agrees_with_finite_differences(fine, paper, measured):
    """The FD solution's span-wise maximum compressive fibre stress, sigma = P/A + E d
    |y'' - y0''| at its nodes, against spinejax's default-station max_stress: within 1 % of
    peak over 0-40 ms (the issue's bar; measured 9.7e-4 / 5.0e-3 pinned / clamped at
    128 cells: the clamped peak sits at the clamp, where the FD curvature is first order).
    Location: the stress spinejax predicts at the FD's critical section is within 1 % of
    spinejax's maximum at every time (robust when two sections are within the tolerance of each
    other), and where spinejax's maximum is well separated (every section more than 1 in
    away is below it by 2 % of peak; the peak is broad, 8 % down at 1.1 in) the two
    locations agree within 3 FD cells."""
    p = paper
    supports, r, (ms, msx) = fine
    fd = stress_fd(supports)  # stored: FD_CELLS cells at TS, checked against the FD source
    sig = float(p.E) * (fd["force_field"] + float(p.d / p.r) * np.abs(fd["curvature_change_field"]))
    xfd = fd["x"] * float(p.r)
    k = np.argmax(sig, axis=0)
    fdmax, fdx = sig.max(axis=0), xfd[k]
    peak = fdmax.max()
    err = np.max(np.abs(fdmax - ms)) / peak
    # spinejax's stress at the FD's critical section (linear interpolation on 1025 stations)
    x, sf = np.asarray(r.fields_x), np.asarray(r.stress_field)
    at_fd = np.array([np.interp(fdx[i], x, sf[i]) for i in range(TS.size)])
    err_at = np.max(ms - at_fd) / peak
    far = np.abs(x[None, :] - msx[:, None]) > 1.0 * IN
    separated = np.max(np.where(far, sf, -np.inf), axis=1) < ms - 0.02 * peak
    dx = np.abs(fdx - msx)[separated] / IN
    h = xfd[1] / IN
    print(supports, f"FD err {err:.2e}, at FD section {err_at:.2e}, ", end="")
    print(f"separated {separated.sum()} of {TS.size}, location {dx.max():.3f} in (h {h:.3f})")
    measured(f"fd_max_stress_{supports}", err, tol=1e-2)
    assert err_at < 1e-2, err_at
    assert separated.sum() > TS.size // 3  # measured 98 of 201 (pinned): the later times
    measured(f"fd_max_stress_{supports}_location_in", dx.max())
    measured(f"fd_max_stress_{supports}_location_cells", dx.max() / h, tol=3)


# ---- 5. differentiability ------------------------------------------------------------------
SMALL = sj.SolveOptions(duration="40 ms", n_save=21, n_axial=8, n_bending=6, rtol=1e-12, atol=1e-14)


def _peak(props):
    return jnp.max(sj.simulate(props, sj.constant(20), options=SMALL).max_stress) / 1e7


@pytest.fixture(scope="module")
def peak_grad(paper):
    """jax.grad of the peak w.r.t. all the properties: one reverse-mode program for both
    parameters below (each grad compiles its own forward and backward solve)."""
    return jax.grad(_peak)(paper)


@pytest.mark.verification  # a reverse-mode program over 40 ms
@pytest.mark.parametrize("name", ["E", "Y0"])
def test_peak_max_stress_gradient(paper, peak_grad, name):
    """jax.grad of the peak over time of max_stress against central differences (rel 1e-4:
    rtol 1e-12 makes the solve smooth in the parameter to ~1e-10 and the sqrt(eps) relative
    step's truncation error is ~1e-11; the peak is at the last time, 40 ms, still rising,
    and its station does not change within the step, checked below)."""
    x0 = np.float64(getattr(paper, name))  # SI: an array (the unit rule)
    fn = lambda v: _peak(paper.replace(**{name: v}))  # noqa: E731
    g = getattr(peak_grad, name)
    fd = finite_difference_jvp(fn, jnp.asarray(x0), jnp.asarray(1.0), scale=abs(x0))
    r = sj.simulate(paper, sj.constant(20), options=SMALL)
    assert int(jnp.argmax(r.max_stress)) == SMALL.n_save - 1
    np.testing.assert_allclose(g, fd, rtol=1e-4)
