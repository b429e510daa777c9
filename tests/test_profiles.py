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
    E, lam = np.float64(3171 * 6894.757), 0.771
    truth = dict(E=E, lam_bar=lam)
    p = base.replace(**truth)
    vals = [np.float64(p.wave_speed), np.float64(p.axial_frequency()), E]  # SI: arrays
    obs = ["wave_speed", "axial_frequency_rod", "E"]
    scalars = tuple(
        sj.ScalarData(id=o, observable=o, value=v, sigma=0.1 * v)
        for o, v in zip(obs, vals, strict=True)
    )
    prob = sj.Problem(
        base=base,
        free=(sj.FreeParameter("E", "10000 psi"), sj.FreeParameter("lam_bar", 0.33)),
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
        free=(sj.FreeParameter("E", "8000 psi"), sj.FreeParameter("lam_bar", 0.5)),
    )
    b = fit(other, multistart=3, profile_points=5)
    assert sj.fit_compile_count() == n0
    assert a.estimate != b.estimate and b.converged


def _campaign(name, **replace):
    prob, opts, _ = load_campaign(ROOT / "fit" / f"{name}.toml")
    return (prob.replace(**replace) if replace else prob), opts


def _reported_as_the_rules_say(res, capsys):
    """Issue 25, item 7: for every parameter, the standard error and intervals that
    result.json and the terminal table show are the ones its verdict allows
    (sj.VERDICT_RULES): none under at a bound, structurally non-identifiable and
    undetermined; an open side exactly for practically non-identifiable; both ends for
    identifiable when profiled."""
    from spinejax._cli.fit import print_table

    print_table(res)
    docs = {n: p.to_json() for n, p in res.parameters.items()}
    profiled = {n: bool(p.profile.values) for n, p in res.parameters.items()}
    _check_reported(docs, profiled, capsys.readouterr().out)


def _check_reported(docs: dict, profiled: dict, table: str) -> None:
    """``_reported_as_the_rules_say`` on each parameter's result.json entry, whether it was
    profiled, and the terminal table's text."""
    rows = {line.split()[0]: line for line in table.splitlines() if line}
    for n, doc in docs.items():
        label = doc["verdict"]
        assert label in sj.VERDICT_RULES
        hidden = label in ("at a bound", "structurally non-identifiable", "undetermined")
        ends = doc["profile_95"] if profiled[n] else doc["wald_95"]
        if hidden:
            assert doc["standard_error"] is None and doc["wald_95"] == [None, None], n
            assert doc["profile_95"] == [None, None]
            assert rows[n].endswith(f" {'-':>10} {'none':>24}  {label}"), rows[n]
        else:
            assert doc["standard_error"] is not None and None not in doc["wald_95"], n
            open_side = None in ends
            assert open_side == (label == "practically non-identifiable"), n


def test_structurally_non_identifiable_gets_no_interval(capsys):
    # E and M move together along a valley of exactly equal fit: no SE, no interval, and the
    # reason in words; lam_bar (fixed by f / c alone) keeps its interval.
    prob, opts = _campaign("non_identifiable")
    res = fit(prob, **opts)
    _reported_as_the_rules_say(res, capsys)
    for n in ("E", "M"):
        p = res.parameters[n]
        assert p.verdict.label == "structurally non-identifiable"
        assert p.standard_error is None and p.wald_95 == (None, None)
        assert p.profile.interval == (None, None)
        assert "combination" in p.verdict.evidence
    assert res.verdict["lam_bar"] == "identifiable" and res.se["lam_bar"] is not None


def test_stiff_camp_says_the_model_cannot_reach_the_data(capsys):
    # 44 Hz at 191 ft/s needs f > c / (4 L): lam_bar runs to 0 and E to infinity. Both are
    # 'at a bound' with no interval, and the warnings name the frequency the model misses
    # and the closest it comes (the rod's limit c / (4 L) = 31.8 Hz at 191 ft/s), and say
    # why the fit stopped short.
    prob, opts = _campaign("literature_stiff")
    res = fit(prob, profile=False, **opts)
    _reported_as_the_rules_say(res, capsys)
    assert not res.converged and res.chi2_data > 1.0
    assert res.verdict == {"E": "at a bound", "lam_bar": "at a bound"}
    assert "toward 0" in res.evidence["lam_bar"] and "toward infinity" in res.evidence["E"]
    text = " ".join(res.warnings)
    assert "ref7_frequency" in text and "closest the model comes" in text
    # why it stopped: LM used all its steps, chasing a nearly flat valley (E lam_bar fixed)
    assert "its limit, max_steps" in res.convergence
    assert "nearly flat direction" in res.convergence and "ln E" in res.convergence


def test_rejected_model_is_said_first_and_marks_every_interval(capsys):
    # four data, two parameters: the chi2 test rejects (p << 0.01)
    prob, opts = _campaign("literature_both")
    res = fit(prob, **opts)
    _reported_as_the_rules_say(res, capsys)
    assert res.dof == 2 and res.p_value < 1e-6 and res.consistent is False
    assert res.model_rejected and res.warnings[0].startswith("the model is rejected")
    assert all(p.conditional for p in res.parameters.values())
    assert res.parameters["E"].to_json()["conditional_on_rejected_model"] is True


# The coupled-frequency fit as a script of its own (see the test): argv = repository root,
# output.
_COUPLED_SCRIPT = """
import contextlib, io, json, sys
from pathlib import Path

import jax

import spinejax as sj
from spinejax._cli.fit import print_table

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
table = io.StringIO()
with contextlib.redirect_stdout(table):
    print_table(res)
doc = dict(
    verdict=res.verdict,
    evidence=res.evidence,
    warnings=res.warnings,
    parameters={n: p.to_json() for n, p in res.parameters.items()},
    profiled={n: bool(p.profile.values) for n, p in res.parameters.items()},
    table=table.getvalue(),
)
out.write_text(json.dumps(doc))
"""


@pytest.mark.verification  # runtime-bound: 14 batches of fits through the coupled eigenproblem
def test_coupled_frequency_jump_is_detected(tmp_path):
    # The soft camp read with the curved column's coupled resonance: the dominant mode
    # switches as lam_bar varies (2.4 Hz <-> ~14 Hz), so the profile jumps and the fit ends
    # at a kink. No parameter may be called identifiable; the evidence names the jump, no
    # standard error or interval stands beside "undetermined", and the warnings name the
    # way out. The fits run long rather than compile much (the eigenproblem and its
    # derivative at every residual): in their own process at the runtime-bound flags
    # (helpers.run_runtime_bound), 66 CPU s in-process under the suite's.
    (tmp_path / "run.py").write_text(_COUPLED_SCRIPT)
    run_runtime_bound(str(tmp_path / "run.py"), str(ROOT), str(tmp_path / "out.json"))
    res = json.loads((tmp_path / "out.json").read_text())
    assert "identifiable" not in res["verdict"].values()
    assert "not smooth" in res["evidence"]["lam_bar"]
    _check_reported(res["parameters"], res["profiled"], res["table"])
    assert all(
        p["standard_error"] is None and p["profile_95"] == [None, None]
        for p in res["parameters"].values()
    )
    assert any(FIX in w for w in res["warnings"])


FIX = 'observable_map = { axial_frequency = "axial_frequency_rod" }'


def test_one_resonance_campaign_is_told_the_reading_a_fit_can_use(tmp_path):
    # Issue 25, item 6: a wave speed (250 +- 25 ft/s) and one resonance (15 +- 1.5 Hz), E
    # and lam_bar free. Read as the default axial_frequency (the coupled mode of largest
    # effective mass) the fit ends where the dominant mode switches, with chi^2 still to
    # be gained: not converged, and the warnings name the observable_map line. Read as the
    # straight rod's first mode it is exactly determined: the closed form beta = 2 pi L f
    # / c, lam_bar = 1 / (beta tan beta), E = c^2 M / (lam_bar A L) to 1e-6.
    (tmp_path / "d.csv").write_text(
        "id,observable,value,sigma,unit\nc,wave_speed,250,25,ft/s\nf,axial_frequency,15,1.5,Hz\n"
    )
    text = (
        '[free.E]\nstart = "10000 psi"\n[free.lam_bar]\nstart = 0.33\n[scalars]\nfile = "d.csv"\n'
    )
    (tmp_path / "coupled.toml").write_text(text)
    (tmp_path / "rod.toml").write_text(text + FIX + "\n")
    prob, _, _ = load_campaign(tmp_path / "coupled.toml")
    res = fit(prob, multistart=6, profile=False)
    assert not res.converged and "Newton decrement" in res.convergence
    assert set(res.verdict.values()) == {"undetermined"}
    assert any(FIX in w and "f read as axial_frequency" in w for w in res.warnings)
    prob, _, _ = load_campaign(tmp_path / "rod.toml")
    rod = fit(prob, multistart=6, profile=False)
    assert rod.converged and not any(FIX in w for w in rod.warnings)
    c, f, p = 250 * 0.3048, 15.0, prob.base
    beta = 2 * math.pi * float(p.L) * f / c
    lam = 1 / (beta * math.tan(beta))
    assert math.isclose(rod.estimate["lam_bar"], lam, rel_tol=1e-6)
    assert math.isclose(
        rod.estimate["E"], c**2 * float(p.M) / (lam * float(p.A) * float(p.L)), rel_tol=1e-6
    )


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
    zs, chi2, ok, _ = levenberg_marquardt(
        lambda z, a: rosen(z, a)[:2], jnp.asarray([-1.2, 1.0]), 100, a
    )
    assert bool(ok) and float(chi2) < 1e-20
    np.testing.assert_allclose(zs, [1.0, 1.0], atol=1e-9)


def test_decrement_is_the_chi2_still_to_be_gained():
    # The convergence test's number, g^T F^+ g (g = J^T r, F = J^T J), is the chi^2 a
    # Gauss-Newton step gains: for a linear model exactly chi2(z) - chi2_min, whose square
    # root is the distance to the minimum in standard errors (the metric F). Checked at
    # points 0.01 .. 3 standard errors from the minimum, to 1e-9 relative (round-off of
    # the normal equations), and the Gauss-Newton step lands on the minimum.
    import jax

    from spinejax._fit.optimise import gauss_newton

    res = _linear_problem()
    A, d, s = (np.asarray(v) for v in (res.A, res.data, res.sigma))
    W = np.diag(1 / s**2)
    C = np.linalg.inv(A.T @ W @ A)
    z_hat = C @ A.T @ W @ d
    L = np.linalg.cholesky(C)
    rng = np.random.default_rng(3)
    chi2_min = float(np.sum(np.asarray(res(jnp.asarray(z_hat))) ** 2))
    for dist in (0.01, 0.3, 3.0):
        u = rng.normal(size=3)
        z = z_hat + dist * L @ (u / np.linalg.norm(u))  # `dist` standard errors away
        r = np.asarray(res(jnp.asarray(z)))
        J = np.asarray(jax.jacfwd(res)(jnp.asarray(z)))
        dec = curvature(J, r).decrement
        assert math.isclose(dec, float(r @ r) - chi2_min, rel_tol=1e-9)
        assert math.isclose(dec, dist**2, rel_tol=1e-9)
        dz, dec_jax = gauss_newton(jnp.asarray(J), jnp.asarray(r), jnp.ones(3))
        assert math.isclose(float(dec_jax), dec, rel_tol=1e-9)
        np.testing.assert_allclose(z + np.asarray(dz), z_hat, atol=1e-9)


def test_a_fit_stopped_short_is_polished_to_the_same_answer():
    # Levenberg-Marquardt cut off after one step (of the 10 or so it needs from the start,
    # a factor 3 away in E): the Gauss-Newton polish after it brings the chi^2 still to be
    # gained below 1e-3, so the fit is converged, at the estimate of the full fit to 1e-3
    # standard errors. (Before: "did not converge", LM's own flag.)
    prob, _, _ = _cheap_problem()
    full = fit(prob, multistart=3, profile=False)
    cut = fit(prob, multistart=3, max_steps=1, profile=False)
    assert full.converged and cut.converged, cut.convergence
    assert cut.decrement <= sj.DECREMENT_TOL
    assert "Newton decrement" in cut.convergence
    for n in prob.names:
        se = full.se[n]
        assert se is not None and abs(cut.estimate[n] - full.estimate[n]) < 1e-3 * se, n


def test_group_misfit_p_values_follow_the_noise_model():
    # The "not reproduced" test of one group of data at the best fit: its chi^2 against
    # c chi^2_nu (Satterthwaite, with the leverage of the fit). Under the noise model its
    # p-value is uniform: over 4000 noise draws of a linear model (10 data, 3 parameters;
    # a group of 3 precise data, of leverage 2.1 out of 3), the fraction below
    # 0.01, 0.05 and 0.5 is within 4 binomial s.e. of it. The plain chi^2_n (no leverage)
    # would not be: its p-values for that group are far too large (checked, so that the
    # test can tell the two apart).
    from scipy.stats import chi2 as chi2_dist

    from spinejax._fit.uncertainty import group_misfit

    rng = np.random.default_rng(11)
    A = rng.normal(size=(10, 3))
    A[:3] *= 8.0  # three precise data: they carry most of the information
    groups = {"high leverage": np.arange(3), "rest": np.arange(3, 10), "one": np.array([5])}
    F = A.T @ A
    cov = np.linalg.inv(F)
    H = A @ cov @ A.T
    assert np.trace(H[:3, :3]) > 2.0  # the group's leverage, out of 3
    n = 4000
    p = {g: np.empty(n) for g in groups}
    naive = np.empty(n)
    for i in range(n):
        r = (np.eye(10) - H) @ rng.normal(size=10)  # the residuals at the fit
        for g, rows in groups.items():
            p[g][i] = group_misfit(r, A, cov, rows).p
        naive[i] = chi2_dist.sf(float(r[:3] @ r[:3]), 3)
    for g in groups:
        for q in (0.01, 0.05, 0.5):
            frac = float(np.mean(p[g] < q))
            assert abs(frac - q) < 4 * math.sqrt(q * (1 - q) / n), (g, q, frac)
    assert np.mean(naive < 0.05) < 0.005  # chi^2_3 ignores the leverage: almost never small


def test_coverage_study_as_the_fits_run_counts_every_fit(tmp_path):
    # Mode 'as-fit': every draw fitted by fit() from the campaign's starts (3 starts, 5
    # profile points), every draw counted. On the closed-form problem all 40 converge and
    # both intervals cover at 0.95 within 3 Monte Carlo s.e. (0.034 for 40 draws). The
    # per-draw records go to a file: a second call with more draws fits only the new ones
    # (the first ones come back from the file unchanged), and a file of another study is
    # refused. With lam_bar boxed into [0.7, 0.85] around its truth 0.771 some optima fall
    # outside the box: those fits do not converge (at a bound) and give no interval, and
    # they count as misses, not as skipped draws.
    prob, truth, clean = _cheap_problem()
    opts = dict(multistart=3, profile_points=5)
    record = tmp_path / "draws.jsonl"
    first = sj.coverage_study(
        prob, truth, clean, n_draws=20, seed=5, fit_options=opts, record=record
    )
    out = sj.coverage_study(prob, truth, clean, n_draws=40, seed=5, fit_options=opts, record=record)
    assert len(record.read_text().splitlines()) == 41  # the header and 40 draws, none twice
    assert out.draws[:20] == first.draws
    assert out.mode == "as-fit" and out.n_converged == 40 and out.convergence_rate == 1.0
    tol = 3 * math.sqrt(0.95 * 0.05 / 40)
    for n, rec in out.parameters.items():
        assert rec.profile_coverage is not None
        assert abs(rec.profile_coverage - 0.95) <= tol, (n, rec)
        assert abs(rec.coverage - 0.95) <= tol, (n, rec)
    with pytest.raises(sj.CampaignError, match="holds another study .*fit_options"):
        sj.coverage_study(
            prob,
            truth,
            clean,
            n_draws=2,
            seed=5,
            fit_options=dict(opts, multistart=2),
            record=record,
        )
    boxed = prob.replace(
        free=(prob.free[0], sj.FreeParameter("lam_bar", 0.75, lower=0.7, upper=0.85))
    )
    box = sj.coverage_study(boxed, truth, clean, n_draws=20, seed=5, fit_options=opts)
    missed = [d for d in box.draws if not d.converged]
    assert 0 < len(missed) < 20 and box.n_converged == 20 - len(missed)
    assert all("bound" in d.convergence and d.profile_95["E"] == (None, None) for d in missed)
    for n, rec in box.parameters.items():
        hits = sum(d.converged and d.covers(n, truth[n], "profile") for d in box.draws)
        assert rec.profile_coverage == hits / 20  # over all 20 draws
        assert rec.profile_coverage <= box.n_converged / 20
