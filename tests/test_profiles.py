"""Identification you can trust: profile intervals located exactly (a linear-Gaussian problem
whose answer is +-1.96 sigma), their coverage over noise draws beside the Wald intervals',
the verdicts in plain words on the cases that show each, validity of the data used, and one
compiled program per campaign shape."""

import json
import math
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import run_runtime_bound
from jaxtyping import Array

import spinejax as sj
from spinejax import fit, load_campaign
from spinejax._fit.optimise import solve_batch
from spinejax._fit.profiles import Z_95, profile_scan
from spinejax._fit.uncertainty import curvature

pytestmark = pytest.mark.xdist_group("profiles")

ROOT = Path(__file__).resolve().parents[1]


class LinearGaussian(eqx.Module):
    """r(z) = (A z - d) / sigma: the profile of z_i is exactly quadratic, its 95 % interval
    z_hat_i +- 1.96 sqrt(C_ii) with C = (A^T W A)^-1, W = diag(1 / sigma^2)."""

    A: Array
    data: Array
    sigma: Array

    def predictions(self, z):
        return self.A @ z

    def whiten(self, z, pred, data):
        return (pred - (self.data if data is None else data)) / self.sigma

    def __call__(self, z, data=None):
        return self.whiten(z, self.predictions(z), data)


def _linear_problem(seed=0, m=12, k=3):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(m, k))
    sigma = 0.1 + rng.uniform(size=m)
    d = A @ np.array([0.5, -1.0, 2.0]) + sigma * rng.normal(size=m)
    return LinearGaussian(jnp.asarray(A), jnp.asarray(d), jnp.asarray(sigma))


@pytest.mark.parametrize("points", [3, 7, 21])
def test_linear_gaussian_profile_interval_is_exact(points):
    # Whatever the grid (3 points: only +-4 SE; 7; 21), the located ends are the analytic
    # z_hat +- 1.96 sqrt(C_ii) to 1e-3 SE: the crossings are solved to |q - 1.96| < 1e-4 and
    # LM converges to ~1e-9 (the old grid interpolation was 20 % short at 2.5 SE spacing).
    res = _linear_problem()
    A, d, s = (np.asarray(v) for v in (res.A, res.data, res.sigma))
    W = np.diag(1 / s**2)
    C = np.linalg.inv(A.T @ W @ A)
    z_hat = C @ A.T @ W @ d
    se = np.sqrt(np.diag(C))
    b = solve_batch(res, np.zeros((1, 3)), chunk=1, max_steps=100)
    assert np.allclose(b.z[0], z_hat, atol=1e-9)
    curv = curvature(b.jacobian[0], b.residuals[0])
    assert np.allclose(curv.se_z, se, rtol=1e-10)
    scan = profile_scan(res, b.z[0], curv.se_z, float(b.chi2[0]), n=points, chunk=1, max_steps=100)
    assert (scan.status == "closed").all()
    assert np.all(np.abs(scan.lower - (z_hat - Z_95 * se)) < 1e-3 * se)
    assert np.all(np.abs(scan.upper - (z_hat + Z_95 * se)) < 1e-3 * se)


def test_profile_finds_the_ends_of_a_skewed_profile():
    # A nonlinear one-parameter problem with a known profile: r = (exp(z) - d) / s, so
    # chi2(z) = ((e^z - d)/s)^2 and Delta chi2 = 3.84 exactly at z = log(d +- 1.96 s) (the
    # minimum is 0 at log d); the ends are asymmetric in z, unlike a Wald interval.
    class Exp(eqx.Module):
        data: Array

        def predictions(self, z):
            return jnp.exp(z)

        def whiten(self, z, pred, data):
            return (pred - (self.data if data is None else data)) / 0.3

        def __call__(self, z, data=None):
            return self.whiten(z, self.predictions(z), data)

    res = Exp(jnp.asarray([1.0]))
    b = solve_batch(res, np.zeros((1, 1)) + 0.2, chunk=1, max_steps=100)
    curv = curvature(b.jacobian[0], b.residuals[0])
    scan = profile_scan(res, b.z[0], curv.se_z, float(b.chi2[0]), n=5, chunk=1, max_steps=100)
    assert math.isclose(scan.lower[0], math.log(1 - Z_95 * 0.3), rel_tol=1e-4)
    assert math.isclose(scan.upper[0], math.log(1 + Z_95 * 0.3), rel_tol=1e-4)


def _cheap_problem():
    # Closed-form observables only (wave speed, the straight rod's frequency, a direct E
    # test), E and lam_bar free in log space: nonlinear, and cheap enough for 100 draws
    # with profiles.
    base = sj.Properties.paper_1970()
    E, lam = 3171 * 6894.757, 0.771
    truth = dict(E=E, lam_bar=lam)
    p = base.replace(**truth)
    vals = [float(p.wave_speed), float(p.axial_frequency()), E]
    obs = ["wave_speed", "axial_frequency_rod", "E"]
    scalars = tuple(
        sj.ScalarData(id=o, observable=o, value=v, sigma=0.1 * v)
        for o, v in zip(obs, vals, strict=True)
    )
    prob = sj.Problem(
        base=base,
        free=(sj.FreeParameter("E", 1e4 * 6894.757), sj.FreeParameter("lam_bar", 0.33)),
        scalars=scalars,
    )
    return prob, truth, np.asarray(vals)


def test_profile_and_wald_coverage_over_noise_draws():
    # 200 draws of 10 % noise: both 95 % intervals cover the truth at the nominal rate within
    # 3 Monte Carlo standard errors (sqrt(.95 .05 / 200) = 0.015), the profile ones being the
    # intervals the fits report, located by the same code.
    prob, truth, clean = _cheap_problem()
    out = sj.coverage_study(prob, truth, clean, n_draws=200, seed=5)
    assert out.n_converged >= 195
    tol = 3 * math.sqrt(0.95 * 0.05 / out.n_converged)
    for n, rec in out.parameters.items():
        assert rec.profile_coverage is not None
        assert abs(rec.profile_coverage - 0.95) <= tol, (n, rec)
        assert abs(rec.coverage - 0.95) <= tol, (n, rec)


def test_a_second_fit_of_the_same_shape_compiles_nothing():
    # Other data values, other starts and other bounds-free values: the same compiled program
    # serves the multistart, the profile grid, the interval ends and the curvature.
    prob, truth, clean = _cheap_problem()
    a = fit(prob, multistart=3, profile_points=5)
    n0 = sj.fit_compile_count()
    rng = np.random.default_rng(1)
    other = prob.replace(
        scalars=tuple(
            sj.ScalarData(
                id=d.id, observable=d.observable, value=d.value * (1 + 0.05 * e), sigma=d.sigma
            )
            for d, e in zip(prob.scalars, rng.normal(size=3), strict=True)
        ),
        free=(sj.FreeParameter("E", 8e3 * 6894.757), sj.FreeParameter("lam_bar", 0.5)),
    )
    b = fit(other, multistart=3, profile_points=5)
    assert sj.fit_compile_count() == n0
    assert a.estimate != b.estimate and b.converged


def _campaign(name, **replace):
    prob, opts, _ = load_campaign(ROOT / "fit" / f"{name}.toml")
    return (prob.replace(**replace) if replace else prob), opts


def test_structurally_non_identifiable_gets_no_interval():
    # E and M move together along a valley of exactly equal fit: no SE, no interval, and the
    # reason in words; lam_bar (fixed by f / c alone) keeps its interval.
    prob, opts = _campaign("non_identifiable")
    res = fit(prob, **opts)
    for n in ("E", "M"):
        p = res.parameters[n]
        assert p.verdict.label == "structurally non-identifiable"
        assert p.standard_error is None and p.wald_95 == (None, None)
        assert p.profile.interval == (None, None)
        assert "combination" in p.verdict.evidence
    assert res.verdict["lam_bar"] == "identifiable" and res.se["lam_bar"] is not None


def test_stiff_camp_says_the_model_cannot_reach_the_data():
    # 44 Hz at 191 ft/s needs f > c / (4 L): lam_bar runs to 0 and E to infinity. Both are
    # 'at a bound' with no interval, and the warnings name the frequency the model misses
    # and the closest it comes (the rod's limit c / (4 L) = 31.8 Hz at 191 ft/s).
    prob, opts = _campaign("literature_stiff")
    res = fit(prob, profile=False, **opts)
    assert not res.converged and res.chi2_data > 1.0
    assert res.verdict == {"E": "at a bound", "lam_bar": "at a bound"}
    assert "toward 0" in res.evidence["lam_bar"] and "toward infinity" in res.evidence["E"]
    text = " ".join(res.warnings)
    assert "ref7_frequency" in text and "closest the model comes" in text


def test_rejected_model_is_said_first_and_marks_every_interval():
    # four data, two parameters: the chi2 test rejects (p << 0.01)
    prob, opts = _campaign("literature_both")
    res = fit(prob, **opts)
    assert res.dof == 2 and res.p_value < 1e-6 and res.consistent is False
    assert res.model_rejected and res.warnings[0].startswith("the model is rejected")
    assert all(p.conditional for p in res.parameters.values())
    assert res.parameters["E"].to_json()["conditional_on_rejected_model"] is True


# The coupled-frequency fit as a script of its own (see the test): argv = repository root,
# output.
_COUPLED_SCRIPT = """
import json, sys
from pathlib import Path

import jax

import spinejax as sj

# the suite's strict modes (tests/conftest.py)
jax.config.update("jax_numpy_rank_promotion", "raise")
jax.config.update("jax_numpy_dtype_promotion", "strict")
root, out = Path(sys.argv[1]), Path(sys.argv[2])
prob, opts, _ = sj.load_campaign(root / "fit" / "literature_soft.toml")
scal = tuple(
    sj.ScalarData(id=d.id, observable="axial_frequency", value=d.value, sigma=d.sigma)
    if d.observable == "axial_frequency_rod"
    else d
    for d in prob.scalars
)
res = sj.fit(prob.replace(scalars=scal), **opts)
out.write_text(json.dumps({"verdict": res.verdict, "evidence": res.evidence}))
"""


@pytest.mark.verification  # runtime-bound: 14 batches of fits through the coupled eigenproblem
def test_coupled_frequency_jump_is_detected(tmp_path):
    # The soft camp read with the curved column's coupled resonance: the dominant mode
    # switches as lam_bar varies (2.4 Hz <-> ~14 Hz), so the profile jumps and the fit ends
    # at a kink. No parameter may be called identifiable; the evidence names the jump. The
    # fits run long rather than compile much (the eigenproblem and its derivative at every
    # residual): in their own process at the runtime-bound flags (helpers.run_runtime_bound),
    # 66 CPU s in-process under the suite's.
    (tmp_path / "run.py").write_text(_COUPLED_SCRIPT)
    run_runtime_bound(str(tmp_path / "run.py"), str(ROOT), str(tmp_path / "out.json"))
    res = json.loads((tmp_path / "out.json").read_text())
    assert "identifiable" not in res["verdict"].values()
    assert "not smooth" in res["evidence"]["lam_bar"]


def test_levenberg_marquardt_gets_the_jacobian_as_a_matrix():
    # The LM fits hand optimistix the residual's Jacobian formed once per point (jacfwd
    # inside a custom vjp, jac="bwd"). Its reverse-mode Jacobian must be jacfwd's exactly
    # (the same numbers, moved), the value the residual's; and LM must still solve a
    # nonlinear problem: Rosenbrock's residuals from (-1.2, 1) reach (1, 1) (chi^2 to
    # round-off; rtol 1e-9 in z).
    import jax

    from spinejax._fit.optimise import _materialised, levenberg_marquardt

    def rosen(z, a):
        return jnp.stack([a * (z[1] - z[0] ** 2), 1.0 - z[0], 0.1 * jnp.sin(z[0] * z[1])])

    z = jnp.asarray([0.3, -0.7])
    a = jnp.asarray(10.0)
    np.testing.assert_array_equal(_materialised(z, rosen, a), rosen(z, a))
    np.testing.assert_allclose(
        jax.jacrev(lambda zz: _materialised(zz, rosen, a))(z),
        jax.jacfwd(lambda zz: rosen(zz, a))(z),
        rtol=0,
        atol=1e-15,
    )
    zs, chi2, ok = levenberg_marquardt(
        lambda z, a: rosen(z, a)[:2], jnp.asarray([-1.2, 1.0]), 100, a
    )
    assert bool(ok) and float(chi2) < 1e-20
    np.testing.assert_allclose(zs, [1.0, 1.0], atol=1e-9)
