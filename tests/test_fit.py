"""Identification: observables, fits of the literature camps, identifiability verdicts,
synthetic recovery from independent finite-difference data, coverage, bad campaigns."""

import dataclasses
import json
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import finite_difference_jvp, run_runtime_bound
from scipy.io import loadmat

import spinejax as sj
from spinejax import CampaignError, fit, load_campaign, read_series
from spinejax._cli import main

# one xdist worker runs this file: its module fixtures (and caches) are built once
pytestmark = pytest.mark.xdist_group("fit")

ROOT = Path(__file__).resolve().parents[1]
FT = 0.3048
PSI = 6894.757293168361


def test_time_of_flight_matches_wave_speed(paper):
    # Exact rod: the head force starts as 2 mu A c a (t - L/c), so the 5 %-of-M a arrival is
    # (L/c)(1 + 0.05 lam_bar / 2) to first order; the modal front at 32 modes is within 0.1 %.
    t = float(sj.time_of_flight(paper))
    expect = float(paper.L / paper.wave_speed) * (1 + 0.05 * 0.33 / 2)
    assert abs(t - expect) < 1e-3 * expect


@pytest.mark.verification  # a 2 s record, 8,001 saved times
def test_linear_frequency_matches_spectral_peak(paper):
    # The coupled linear eigenproblem against the spectrum of a simulated free response after a
    # small (0.05 G) 2 ms pulse: the shortening's dominant peak within 0.3 % (2 s record,
    # zero-padded Hann spectrum; the residual is the small nonlinearity and the finite record).
    fa = float(sj.axial_frequency(paper))
    ts = np.linspace(0, 2.0, 8001)
    r = sj.simulate(paper, sj.half_sine(0.05, "2 ms"), ts=ts, n_axial=16, n_bending=8)
    x = np.asarray(r.axial_shortening)
    x = x - x.mean()
    X = np.abs(np.fft.rfft(x * np.hanning(x.size), n=8 * x.size))
    f = np.fft.rfftfreq(8 * x.size, ts[1] - ts[0])
    peak = f[np.argmax(X * (f > 8))]
    assert abs(peak - fa) < 3e-3 * fa


def _campaign(name, **replace):
    prob, opts, _ = load_campaign(ROOT / "fit" / f"{name}.toml")
    return (prob.replace(**replace) if replace else prob), opts


def test_objective_gradient_matches_finite_difference():
    # chi2 of the soft camp in the unconstrained space: AD against central differences.
    prob, _ = _campaign("literature_soft")
    rfn = prob.residual_fn()
    chi2 = lambda z: jnp.sum(rfn(z) ** 2)  # noqa: E731
    z0 = prob.z0() + jnp.array([0.3, -0.2])
    g = jax.grad(chi2)(z0)
    for i in range(2):
        e = jnp.zeros(2).at[i].set(1.0)
        fd = finite_difference_jvp(chi2, z0, e)
        assert abs(float(g[i]) - float(fd)) < 1e-6 * abs(float(fd))


def test_soft_camp_is_exactly_determined():
    # Two data, two parameters: the fit must hit the closed form. beta = 2 pi L f / c,
    # lam_bar = 1/(beta tan beta), E = c^2 M / (lam_bar A L).
    prob, opts = _campaign("literature_soft")
    res = fit(prob, **opts)
    c, f = 100 * FT, 10.0
    p = prob.base
    beta = 2 * math.pi * float(p.L) * f / c
    lam = 1 / (beta * math.tan(beta))
    E = c**2 * float(p.M) / (lam * float(p.A) * float(p.L))
    assert res.converged and res.dof == 0 and res.p_value is None
    assert math.isclose(res.estimate["lam_bar"], lam, rel_tol=1e-6)
    assert math.isclose(res.estimate["E"], E, rel_tol=1e-6)
    assert res.chi2_data < 1e-12
    for n in ("E", "lam_bar"):
        lo, hi = res.profile95[n]
        assert lo < res.estimate[n] < hi
        assert res.verdict[n] == "identifiable"
    # issue 31: a short repr with the estimates and the test, not the nested problem
    text = repr(res)
    assert text.startswith(f"FitResult(E={res.estimate['E']:.6g} +- ")
    assert "(identifiable)" in text and "on 0 dof" in text and "converged" in text
    assert len(text) < 300
    # and the CLI's table as text (issue 31: notebooks hand-rolled their prints)
    table = sj.format_fit(res).splitlines()
    assert table[0].startswith("parameter  unit      estimate    std err") and len(table) == 5
    assert table[1].split()[0] == "E" and table[1].endswith("identifiable")
    assert table[-1].startswith("convergence: ")


@pytest.fixture(scope="module")
def drop():
    prob, opts = _campaign("synthetic_drop", n_axial=8, n_bending=4)
    meta = json.loads((ROOT / "data" / "synthetic_drop_truth.json").read_text())
    return prob, opts, meta


# Noise-free FD data of a 12 G, 25 ms half-sine drop recorded to 60 ms (61 samples: the
# drop fixture's shape; data/make_synthetic_drop.py), and 2 % of each channel's peak.
REPLICATES = ROOT / "tests" / "data" / "drop_12g_25ms_to_60ms_clean.csv"
REPLICATE_SIGMA = {
    "base_force_lbf": "12.4762 lbf",
    "head_force_lbf": "7.05294 lbf",
    "midspan_deflection_in": "0.0360234 in",
}


@pytest.mark.verification  # 8 fits through the drop campaign's solves
def test_the_verdict_does_not_depend_on_the_number_of_starts(drop):
    # Noise replicates of a drop test (draws 12 and 17 of default_rng(7)), fitted from
    # the campaign's starts with 1 and 2 starts. Every fit must be converged, consistent (p
    # 0.2 .. 0.9), with the same verdicts, no channel called "not reproduced", and the same
    # estimates to 1e-3 standard errors whatever the number of starts. Before (convergence
    # needed LM's own flag and |g_i| <= 1e-3 sqrt(F_ii)) each reached the same minimum with
    # 1 and 2 starts (chi2 equal to 1e-8) but was converged with one and not with the other,
    # every parameter then undetermined: under this suite's settings draws 12 and 17 with 2
    # starts (12 also warning that two channels were "not reproduced"), under the command
    # line's draw 3 with 2 starts (40 draws each: 2 and 1 flips). The test runs at this
    # suite's settings, so it fits the two draws that flipped under them (draw 3, the
    # command line's case, passed here before the fix too). The column leaves the
    # moderate-rotation theory from ~34 ms on (warned); the FD data solve the same
    # equations, so the fits stay consistent.
    prob, _, _ = drop
    clean = read_series(REPLICATES, REPLICATE_SIGMA, "half-sine:25", 12.0, id="hs")
    base = prob.replace(series=(clean,))
    d0, s = base.data_vector()
    noise = np.random.default_rng(7).standard_normal((40, d0.size)) * s
    for draw in (12, 17):
        p = base.with_data(d0 + noise[draw])
        one, two = (fit(p, multistart=m, profile=False) for m in (1, 2))
        assert one.converged and two.converged, (draw, one.convergence, two.convergence)
        assert one.consistent and one.verdict == two.verdict
        assert set(one.verdict.values()) == {"identifiable"}
        assert not any("not reproduced" in w for w in one.warnings + two.warnings)
        for n in p.names:
            se = one.se[n]
            assert se is not None and abs(one.estimate[n] - two.estimate[n]) < 1e-3 * se, (draw, n)


@pytest.mark.verification  # fits through the drop campaign's solves
def test_misfit_warnings_follow_the_noise(drop):
    # The drop campaign's data with the head load cell reading 5 % high: chi2 = 181.5 on
    # 180 dof, p = 0.50, a consistent fit. Levenberg-Marquardt cut off after 3 steps: the
    # Gauss-Newton polish finishes it (chi^2 still to be gained 2e-6), and no channel is
    # called "not reproduced". (Before: "did not converge", and "head_force is not
    # reproduced: rms misfit 1.10 sigma", an rms a correct model gives.) Reading 10 % high,
    # the model is rejected (p = 9e-7) and the misfit is the head force's alone: its chi^2
    # 156 on 61 points against 60 +- 11 under the noise model, p = 1.5e-10; base force and
    # deflection stay unnamed (before, base force was named too, at rms 1.09 sigma).
    prob, _, _ = drop
    s = prob.series[0]

    def head_high(factor):
        ch = dict(s.channels, head_force=s.channels["head_force"] * factor)
        return prob.replace(series=(dataclasses.replace(s, channels=ch),))

    res = fit(head_high(1.05), multistart=2, profile=False, max_steps=3)
    assert res.converged and res.consistent and res.p_value > 0.4, res.convergence
    assert not any("not reproduced" in w for w in res.warnings), res.warnings
    bad = fit(head_high(1.10), multistart=2, profile=False)
    assert bad.converged and bad.model_rejected and bad.p_value < 1e-5
    named = [w for w in bad.warnings if "not reproduced" in w]
    assert len(named) == 1 and named[0].startswith(
        "series drop-1, head_force is not reproduced (p = "
    )
    p = float(named[0].split("(p = ")[1].split(")")[0])
    assert p < 1e-6


# The drop campaign's fits as a script of their own (the tests below read its output): the
# recovery from the FD data, the bookkeeping of data outside the theory, and the coverage
# study. They run long rather than compile much, and through one compiled program (one
# campaign shape): in their own process at the runtime-bound flags (helpers.
# run_runtime_bound), traced and compiled once for the three. argv = repository root, output.
_DROP_SCRIPT = """
import dataclasses, json, sys
from pathlib import Path

import jax
import numpy as np

import spinejax as sj

# the suite's strict modes (tests/conftest.py)
jax.config.update("jax_numpy_rank_promotion", "raise")
jax.config.update("jax_numpy_dtype_promotion", "strict")
root, out = Path(sys.argv[1]), Path(sys.argv[2])
# 8 axial and 4 bending modes differ from the FD data by < 0.1 sigma
prob, _, _ = sj.load_campaign(root / "fit" / "synthetic_drop.toml")
prob = prob.replace(n_axial=8, n_bending=4)
meta = json.loads((root / "data" / "synthetic_drop_truth.json").read_text())
truth = {k: np.float64(v) for k, v in meta["truth_si"].items()}  # SI: arrays

rec = sj.fit(prob, multistart=2, profile_points=9)
recovery = dict(
    converged=bool(rec.converged), consistent=bool(rec.consistent), profile95=rec.profile95,
    verdict=rec.verdict,
)

s = prob.series[0]
pulse = sj.half_sine(25.0, "30 ms")
r = sj.simulate(prob.base.replace(**truth), pulse, options=prob.options, ts=s.times)
bad = ~np.asarray(r.valid)
series = dataclasses.replace(
    s, pulse=pulse, channels={c: np.asarray(getattr(r, c)) for c in s.channels}
)
hot = prob.replace(series=(series,))
res = sj.fit(hot, multistart=2, profile=False)
kept = sj.fit(hot, multistart=2, profile=False, valid_only=True)
outside = dict(
    series=s.id, channels=len(s.channels), bad=int(bad.sum()), bad_first=bool(bad[0]),
    bad_last=bool(bad[-1]), t_out=float(np.asarray(s.times)[bad][0]),
    outside_theory=res.outside_theory[s.id], warnings=res.warnings,
    json_points=int(res.to_json()["outside_theory"][s.id]["points"]),
    dropped={k: int(v) for k, v in kept.dropped.items()},
    kept_n_data=int(kept.problem.n_data), hot_n_data=int(hot.n_data),
    kept_outside=kept.outside_theory[s.id], kept_estimate=kept.estimate,
)

clean = sj.read_series(
    root / "data" / "synthetic_drop_clean.csv", meta["sigma"], meta["pulse"], meta["gz"]
)
vec = np.concatenate([clean.channels[ch] for ch in prob.series[0].channels])
cov = sj.coverage_study(
    prob, truth, vec, n_draws=100, seed=3, profile=False, chunk=2, max_steps=200
)
out.write_text(json.dumps(dict(recovery=recovery, outside=outside, coverage=cov.to_json())))
"""


@pytest.fixture(scope="module")
def drop_studies(tmp_path_factory):
    """The output of ``_DROP_SCRIPT``, and the truth (data/synthetic_drop_truth.json)."""
    tmp = tmp_path_factory.mktemp("drop")
    (tmp / "run.py").write_text(_DROP_SCRIPT)
    run_runtime_bound(str(tmp / "run.py"), str(ROOT), str(tmp / "out.json"))
    meta = json.loads((ROOT / "data" / "synthetic_drop_truth.json").read_text())
    return json.loads((tmp / "out.json").read_text()), meta["truth_si"]


@pytest.mark.verification  # fits through the drop campaign's solves
def test_synthetic_recovery_from_finite_difference_data(drop_studies):
    # Data made by the independent FD solver (no inverse crime) plus 2 % noise; 8 axial and 4
    # bending modes differ from the FD data by < 0.1 sigma. The truth must lie inside the
    # reported 95 % profile intervals, and the fit must pass its own chi2 test.
    out, truth = drop_studies
    res = out["recovery"]
    assert res["converged"] and res["consistent"]
    for n, t in truth.items():
        lo, hi = res["profile95"][n]
        assert lo is not None and hi is not None
        assert lo <= t <= hi, (n, lo, t, hi)
        assert res["verdict"][n] == "identifiable"


@pytest.mark.verification  # fits through the drop campaign's solves
def test_fit_counts_and_drops_data_outside_the_theory(drop_studies):
    # The drop campaign's shape (so the fit reuses the compiled program of the recovery fit)
    # with its data made by the model itself at 25 G instead of 10 G: the column leaves the
    # moderate-rotation theory (slope > 0.5 rad) at 24.5 ms of the 30 ms record. The fit
    # must count the points past it, warn, and with valid_only refit without them,
    # recovering the truth (noise-free data of the same model: the point is the bookkeeping).
    out, truth = drop_studies
    o = out["outside"]
    assert 10 <= o["bad"] <= 14 and o["bad_last"] and not o["bad_first"]
    n_bad = o["bad"] * o["channels"]
    assert o["outside_theory"] == [n_bad, o["t_out"]]
    assert any("outside the moderate-rotation theory" in w for w in o["warnings"])
    assert o["json_points"] == n_bad
    assert o["dropped"] == {o["series"]: n_bad} and o["kept_n_data"] == o["hot_n_data"] - n_bad
    assert o["kept_outside"] == [0, None]
    for n, v in truth.items():
        assert math.isclose(o["kept_estimate"][n], v, rel_tol=1e-6), n


@pytest.mark.verification  # coverage: 100 refits
def test_interval_coverage_over_noise_draws(drop_studies):
    # 100 vmapped noise draws on the noise-free FD data: the 95 % Wald intervals must cover
    # the truth at the nominal rate within 3 Monte Carlo standard errors (sqrt(.95 .05 / 100)
    # = 0.022). Measured: E 0.96, lam_bar 0.95, Y0 0.97, all 100 converged. (The profile
    # intervals' coverage is tested on a closed-form problem in test_profiles.py, and on
    # this campaign fitted as `spinejax fit` fits it by benchmarks/coverage_drop.py: here it
    # would cost 6 located ends per draw, ~15x this test.) 100 refits are runtime-bound:
    # the study runs in the drop campaign's own process (_DROP_SCRIPT), 51 CPU s there
    # against 194 s in-process under the suite's flags.
    out = drop_studies[0]["coverage"]
    print(json.dumps(out, indent=1))
    assert out["n_draws"] == 100 and out["n_converged"] >= 95
    for n, rec in out["parameters"].items():
        assert abs(rec["coverage"] - 0.95) <= 3 * math.sqrt(0.95 * 0.05 / out["n_converged"]), n


BAD = [
    (
        "[free.E]\nstart='1 psi'\n[scalars]\nfile='d.csv'\n",
        "id,observable,value,unit\n",
        "missing columns \\['sigma'\\]",
    ),
    (
        "[free.E]\nstart='1 psi'\n[scalars]\nfile='d.csv'\n",
        "id,observable,value,sigma,unit\na,wave_velocity,1,1,m/s\n",
        "unknown observable",
    ),
    (
        "[free.E]\nstart='1 psi'\n[scalars]\nfile='d.csv'\n",
        "id,observable,value,sigma,unit\na,wave_speed,1,1,blorps/s\n",
        "a value",
    ),
    (
        "[free.E]\nstart='1 psi'\n[scalars]\nfile='d.csv'\n",
        "id,observable,value,sigma,unit\na,wave_speed,1,0,m/s\n",
        "sigma = 0.0 must be > 0",
    ),
    (
        "[free.E]\nstart='1 psi'\n[scalars]\nfile='d.csv'\n",
        "id,observable,value,sigma,unit\na,wave_speed,nan,1,m/s\n",
        "not finite",
    ),
    (
        "[free.Q]\nstart='1 psi'\n[scalars]\nfile='d.csv'\n",
        "id,observable,value,sigma,unit\na,wave_speed,1,1,m/s\n",
        "unknown property 'Q'",
    ),
    (
        "[free.E]\nstart='1 psi'\nlower='2 psi'\nupper='3 psi'\n[scalars]\nfile='d.csv'\n",
        "id,observable,value,sigma,unit\na,wave_speed,1,1,m/s\n",
        "start 1 psi is outside the bounds \\(2 psi, 3 psi\\)",  # in the campaign's unit
    ),
    # the one unit rule: a dimensional value without its unit is refused, naming the key
    (
        "[free.E]\nstart=10000\n[scalars]\nfile='d.csv'\n",
        "id,observable,value,sigma,unit\na,wave_speed,1,1,m/s\n",
        "free.E.\\.start: got the bare number 10000",
    ),
    (
        "[fixed]\nY0=1.5\n[free.E]\nstart='1 psi'\n[scalars]\nfile='d.csv'\n",
        "id,observable,value,sigma,unit\na,wave_speed,1,1,m/s\n",
        "\\[fixed\\].Y0: .*bare number 1.5",
    ),
    (
        "[free.E]\nstart='1 psi'\n[[series]]\nfile='s.csv'\npulse='constant'\ngz=10\n"
        "sigma={head_force_lbf=20}\n",
        None,
        "sigma.head_force_lbf: got the bare number 20",
    ),
    (
        "[free.E]\nstart='1 psi'\n[[series]]\nfile='s.csv'\npulse='constant'\ngz='twelve'\n"
        "sigma={head_force_lbf='1 lbf'}\n",
        None,
        "gz: got 'twelve', expected the pulse's peak in G",
    ),
    (
        "[free.E]\nstart='1 psi'\n[[series]]\nfile='s.csv'\npulse='half-sine:30'\n"
        "sigma={head_force_lbf='1 lbf'}\n",
        None,
        "missing 'gz'",
    ),
    (
        "[free.E]\nstart='1 psi'\n[scalars]\nids=['a']\n",
        None,
        "\\[scalars\\]: expected a table with 'file'",
    ),
    (
        "[free.E]\nstart='1 psi'\n[[series]]\nfile='t.csv'\npulse='constant'\ngz=10\n"
        "sigma={head_force_lbf='1 lbf'}\n",
        None,
        "time column 'time' has no unit in its name",
    ),
    (
        "[free.E]\nstart='1 psi'\n[[series]]\nfile='s.csv'\npulse='constant'\ngz=10\n"
        "sigma={base_force_lbf='1 lbf'}\n",
        None,
        "missing column 'base_force_lbf'",
    ),
]


@pytest.mark.parametrize("toml, csvtext, match", BAD)
def test_bad_campaigns_name_the_field(tmp_path, toml, csvtext, match):
    (tmp_path / "c.toml").write_text(toml)
    (tmp_path / "d.csv").write_text(csvtext or "")
    (tmp_path / "s.csv").write_text("t_ms,head_force_lbf\n0,0\n1,1\n")
    (tmp_path / "t.csv").write_text("time,head_force_lbf\n0,0\n1,1\n")
    with pytest.raises(CampaignError, match=match):
        load_campaign(tmp_path / "c.toml")


def test_series_time_unit_comes_from_the_header(tmp_path):
    # t_ms and t_s name the same instants: the one rule of pulse files and fit series
    (tmp_path / "ms.csv").write_text("t_ms,head_force_lbf\n0,0\n0.5,1\n1,2\n")
    (tmp_path / "s.csv").write_text("t_s,head_force_lbf\n0,0\n0.0005,1\n0.001,2\n")
    a = read_series(tmp_path / "ms.csv", {"head_force_lbf": "1 lbf"}, "constant", 10.0)
    b = read_series(tmp_path / "s.csv", {"head_force_lbf": "4.44822 N"}, "constant", 10.0)
    np.testing.assert_allclose(a.times, [0.0, 5e-4, 1e-3], rtol=1e-15)
    np.testing.assert_allclose(b.times, a.times, rtol=1e-15)
    np.testing.assert_allclose(b.sigmas["head_force"], a.sigmas["head_force"], rtol=1e-5)


def test_cli_fit_writes_result_and_exit_codes(tmp_path, capsys):
    out = tmp_path / "soft"
    argv = ["fit", str(ROOT / "fit" / "literature_soft.toml"), "--out", str(out)]
    assert main([*argv, "--format", "mat"]) == 0
    doc = json.loads((out / "result.json").read_text())
    assert doc["schema_version"] == sj.SCHEMA_VERSION
    for key in (
        "parameters",
        "correlation",
        "objective",
        "chi2",
        "p_value",
        "converged",
        "settings",
        "version",
    ):
        assert key in doc
    e = doc["parameters"]["E"]
    assert set(e) >= {"estimate", "unit", "standard_error", "profile_95", "verdict"}
    assert all((out / f).exists() for f in ("fit.png", "profiles.png", "correlation.png"))
    # the campaign writes E in psi: result.json and the table say psi too
    shown = e["in_campaign_unit"]
    assert shown["unit"] == "psi" and e["unit"] == "Pa"
    assert math.isclose(shown["estimate"] * PSI, e["estimate"], rel_tol=1e-12)
    assert math.isclose(shown["profile_95"][1] * PSI, e["profile_95"][1], rel_tol=1e-12)
    table = capsys.readouterr().out
    assert f"E          psi    {shown['estimate']:>11.5g}" in table
    assert doc["convergence"]["converged"] is True and "Newton decrement" in table
    # every verdict the code can give is explained, the same words in result.json and --help
    assert list(doc["verdicts"]) == list(sj.VERDICT_RULES) and set(sj.VERDICT_RULES) == set(
        sj.VERDICTS
    )
    assert main(["fit", "--help"]) == 0
    help_text = " ".join(capsys.readouterr().out.split())
    for label, rule in sj.VERDICT_RULES.items():
        assert f"{label}: {rule}" in help_text
    # --format mat: the same numbers for MATLAB
    mat = loadmat(out / "result.mat")
    assert math.isclose(float(mat["estimate_si"][0, 0]), e["estimate"], rel_tol=1e-12)
    assert mat["profile_E"].shape[1] == 2
    # not converged -> exit 3, result still written
    bad = tmp_path / "stiff"
    rc = main(
        [
            "fit",
            str(ROOT / "fit" / "literature_stiff.toml"),
            "--out",
            str(bad),
            "--no-profile",
        ]
    )
    assert rc == 3 and json.loads((bad / "result.json").read_text())["converged"] is False
    # ... and says why, on stderr and in result.json: the step limit, along a flat direction
    why = json.loads((bad / "result.json").read_text())["convergence"]
    assert why["converged"] is False and why["decrement"] > why["tolerance"] == sj.DECREMENT_TOL
    err = capsys.readouterr().err
    assert "its limit, max_steps" in why["reason"] and why["reason"] in err
    # no profiles computed: no (empty) profiles figure
    assert (bad / "fit.png").exists() and not (bad / "profiles.png").exists()
    # bad input -> exit 2, one line
    assert main(["fit", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "x")]) != 0
    assert not (tmp_path / "x").exists()


def test_optax_adam_reaches_the_least_squares_solution():
    # The optax path minimises the same chi2: on the exactly determined soft camp it must land
    # on the LM/closed-form solution (chi2 -> 0); 1500 Adam steps at lr 0.05 in log space get
    # the estimates to ~1e-4 relative.
    prob, _ = _campaign("literature_soft")
    lm = fit(prob, multistart=1, profile=False)
    ad = fit(prob, multistart=1, profile=False, method="adam", max_steps=1500)
    for n in ("E", "lam_bar"):
        assert math.isclose(ad.estimate[n], lm.estimate[n], rel_tol=1e-3)
    assert ad.chi2_data < 1e-4
