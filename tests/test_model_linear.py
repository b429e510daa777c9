"""Linear checks of the modal model against analytic frequencies."""

import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import central_difference, rod_roots

import spinejax as sj
from spinejax import linear_modes
from spinejax._basis import axial_roots
from spinejax._model.dynamics import initial_state, vector_field  # the right-hand side itself


@pytest.mark.parametrize("lam_bar", [1e-4, 0.05, 0.33, 3.0, 1e4])
def test_axial_roots_match_brentq(lam_bar):
    # Fixed-count Newton against SciPy's brentq (xtol 1e-15), over the range of lam_bar and
    # every root the tail recovery uses (32 + 512): agreement to round-off of beta (~1e-16
    # relative; 4 ulp of the largest beta allowed).
    got = np.asarray(axial_roots(jnp.asarray(lam_bar), 544))
    np.testing.assert_allclose(got, rod_roots(lam_bar, 544), rtol=1e-15, atol=4e-16 * 544 * 4)


@pytest.mark.parametrize("lam", [1e-3, 0.33, 30.0])
def test_axial_root_derivative_is_implicit_derivative(lam):
    # d beta / d lam_bar from implicit differentiation of beta tan beta = 1/lam_bar:
    # (tan b + b sec^2 b) db = -dlam / lam^2; forward and reverse mode alike.
    d = np.asarray(jax.jacfwd(lambda l: axial_roots(l, 40))(jnp.asarray(lam)))
    b = rod_roots(lam, 40)
    expect = -1.0 / lam**2 / (np.tan(b) + b / np.cos(b) ** 2)
    np.testing.assert_allclose(d, expect, rtol=1e-9)
    g = jax.grad(lambda l: axial_roots(l, 40).sum())(jnp.asarray(lam))
    np.testing.assert_allclose(float(g), expect.sum(), rtol=1e-9)

    # second derivative (jacfwd of jacfwd) against a central difference of the first
    # derivative, itself exact as just checked; h = 1e-4 lam: truncation ~1e-8, round-off
    # ~1e-12 relative (a difference of the closed form above is too ill-conditioned near
    # beta = (k + 1/2) pi at small lam). One differentiable Newton step would be off by ~2 %.
    def d1(lv):
        return np.asarray(jax.jacfwd(lambda l: axial_roots(l, 40))(jnp.asarray(lv)))

    d2_fd = central_difference(d1, lam, 1.0, 1e-4 * lam)
    d2 = np.asarray(jax.jacfwd(jax.jacfwd(lambda l: axial_roots(l, 40)))(jnp.asarray(lam)))
    np.testing.assert_allclose(d2, d2_fd, rtol=1e-6, atol=1e-9 * np.max(np.abs(d2_fd)))


def test_straight_axial_frequencies(straight, measured):
    # The straight column's linear axial frequencies are the end-mass rod's:
    # beta tan beta = 1/lam_bar, f = beta c / (2 pi L). rel 1e-6 is the tolerance; the
    # modal basis contains these modes exactly, so the agreement is to round-off.
    p = straight
    modes = linear_modes(p, n_axial=8, n_bending=4)
    f = np.asarray(modes.frequencies)
    axial = np.sort(f[np.asarray(modes.axial_fraction) > 0.5])
    c, L = float(p.wave_speed), float(p.L)
    expect = rod_roots(0.33, 8) * c / (2 * math.pi * L)
    measured("axial_frequencies", np.max(np.abs(axial / expect - 1)), tol=1e-6)
    # the property helper gives the same first mode
    np.testing.assert_allclose(float(p.axial_frequency()), expect[0], rtol=1e-10)


def test_pinned_bending_frequencies(straight, measured):
    # Unloaded pinned beam: f_j = (j pi / L)^2 sqrt(EI / (mu A)) / (2 pi); the sine modes are
    # exact eigenfunctions, so rel 1e-4 is met with margin.
    p = straight
    modes = linear_modes(p, n_axial=4, n_bending=6)
    f = np.asarray(modes.frequencies)
    bend = np.sort(f[np.asarray(modes.axial_fraction) < 0.5])
    EI, mu, A, L = float(p.EI), float(p.mu), float(p.A), float(p.L)
    expect = (np.arange(1, 7) * math.pi / L) ** 2 * math.sqrt(EI / (mu * A)) / (2 * math.pi)
    measured("pinned_bending_frequencies", np.max(np.abs(bend / expect - 1)), tol=1e-4)


def test_clamped_bending_frequencies(straight, measured):
    # Clamped-clamped beam: (k L) = 4.7300..., 7.8532..., 10.9956...; the Galerkin basis
    # exact clamped modes are in the basis, so rel 1e-4 holds with margin.
    p = straight
    modes = linear_modes(p, n_axial=4, n_bending=16, supports="clamped")
    f = np.asarray(modes.frequencies)
    bend = np.sort(f[np.asarray(modes.axial_fraction) < 0.5])[:3]
    EI, mu, A, L = float(p.EI), float(p.mu), float(p.A), float(p.L)
    kl = np.array([4.730040744862704, 7.853204624095838, 10.995607838001671])
    expect = (kl / L) ** 2 * math.sqrt(EI / (mu * A)) / (2 * math.pi)
    measured("clamped_bending_frequencies", np.max(np.abs(bend / expect - 1)), tol=1e-4)


def test_curvature_couples_and_shifts_frequencies(paper, straight):
    # With Y0 = 2 in the axial and first bending modes mix (axial fraction strictly between 0
    # and 1), and the first coupled axial-like mode moves away from the straight rod's value.
    curved = linear_modes(paper, n_axial=16, n_bending=8)
    flat = linear_modes(straight, n_axial=16, n_bending=8)
    frac = np.asarray(curved.axial_fraction)
    assert np.any((frac > 0.05) & (frac < 0.95))
    assert not np.allclose(np.asarray(curved.frequencies), np.asarray(flat.frequencies), rtol=1e-3)


def test_numpy_baseline_integrates_the_same_equations(paper, monkeypatch):
    # benchmarks/numpy_baseline.py is the solve_ivp baseline of the performance table; its
    # claim to integrate the identical ODE is checked here, at a random state, to round-off.
    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from numpy_baseline import numpy_system

    na, nb = 6, 4
    rhs, y0, _ = numpy_system(paper, na, nb)
    m = sj.assemble(paper, sj.ModelConfig(n_axial=na, n_bending=nb))
    np.testing.assert_allclose(y0, np.asarray(initial_state(m)), rtol=0, atol=0)
    s = y0 + 1e-2 * np.random.default_rng(0).standard_normal(y0.shape)
    a = 0.37
    ours = vector_field(
        0.1,
        jnp.asarray(s),
        (m, sj.Constant(amplitude=a * paper.accel_unit), paper.time_unit, paper.accel_unit),
    )
    np.testing.assert_allclose(rhs(0.1, s, a), np.asarray(ours), rtol=1e-12, atol=1e-14)
