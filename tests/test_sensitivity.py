"""Sensitivities: Sobol indices (Ishigami, SALib cross-check), the model's Sobol and Morris
analyses, and the local AD sensitivities against finite differences.

The model runs share the small configuration of tests/test_uq.py (8 ms, 6 / 3 modes, chunks
of 16), so the sharded solve compiles once per process.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from SALib.analyze import sobol as salib_sobol

from spinejax import (
    SCHEMA_VERSION,
    Engine,
    evaluate_samples,
    local_sensitivity,
    morris_analysis,
    parse_spec,
    sobol_analysis,
)
from spinejax._cli import main
from spinejax._sensitivity import (
    ishigami,
    ishigami_indices,
    saltelli_unit,
    sobol_indices,
    split_saltelli,
)
from spinejax._sensitivity.sobol import SobolIndex, _output_indices, sobol_caveats
from spinejax._uq import CENSORING_NOTE

CHUNK = 16  # the chunk of every run (the small model is conftest's uq_small)
SPEC3_OUTPUTS = '["peak_stress_total", "peak_stress_bending", "peak_base_force"]'
SPEC3_BODY = """
[forcing]
gz = 20
[properties]
E = {dist = "lognormal", median = "10000 psi", gsd = 1.3}
Y0 = {dist = "truncnormal", mean = "2 in", sd = "0.3 in", low = "1.2 in", high = "2.6 in"}
d = {dist = "uniform", low = "0.8 in", high = "1.0 in"}
[failure]
output = "peak_stress_total"
strength = {dist = "lognormal", median = "150 psi", gsd = 1.2}
"""


# ---------------------------------------------------------------------------------------------
# Sobol estimators on the Ishigami function (analytic indices)


@pytest.fixture(scope="module")
def ishigami_run():
    n, d = 2**13, 3
    u = saltelli_unit(n, d, seed=1)
    y = ishigami(-math.pi + 2 * math.pi * u)
    return y, d, sobol_indices(*split_saltelli(y, d), n_boot=400, conf=0.99, seed=2)


def test_ishigami_indices_within_their_confidence_intervals(ishigami_run):
    _, d, res = ishigami_run
    exact = ishigami_indices()
    for key in ("S1", "ST"):
        for i in range(d):
            lo, hi = getattr(res, f"{key}_ci")[i]
            # 99 % bootstrap intervals: all six contain the exact values (a correct estimator
            # misses one with probability ~6 %, fixed here by the seed)
            assert lo <= exact[key][i] <= hi, (key, i, lo, exact[key][i], hi)
            # and informative: 2^13 base rows give SEs of 0.008-0.018 (the largest for Jansen's
            # S1 of x3, zero first order but ST = 0.24), so 99 % widths stay below 0.1
            assert hi - lo < 0.1, (key, i, hi - lo)


def test_estimators_equal_salib_on_the_same_samples(ishigami_run):
    y, d, res = ishigami_run
    problem = {"num_vars": d, "names": ["x1", "x2", "x3"], "bounds": [[-math.pi, math.pi]] * d}
    s = salib_sobol.analyze(problem, y, calc_second_order=False, num_resamples=100, seed=3)
    # same formulas on the same numbers: equal to rounding (SALib standardizes y first)
    assert np.allclose(res.S1_saltelli, s["S1"], rtol=0, atol=1e-12)
    assert np.allclose(res.ST, s["ST"], rtol=0, atol=1e-12)
    # Jansen's first order against Saltelli's: two estimators of one quantity agree within
    # the (95 %) SALib confidence half-widths, doubled for the two estimators' own errors
    assert np.all(np.abs(res.S1 - s["S1"]) <= 2 * s["S1_conf"])


def test_saltelli_layout_matches_salib():
    u = saltelli_unit(8, 2, seed=0).reshape(8, 4, 2)
    a, b = u[:, 0], u[:, 3]
    assert np.array_equal(u[:, 1, 0], b[:, 0]) and np.array_equal(u[:, 1, 1], a[:, 1])
    assert np.array_equal(u[:, 2, 1], b[:, 1]) and np.array_equal(u[:, 2, 0], a[:, 0])


# ---------------------------------------------------------------------------------------------
# the model


@pytest.fixture(scope="module")
def spec3_text(uq_small):
    return uq_small(SPEC3_BODY, outputs=SPEC3_OUTPUTS)


@pytest.fixture(scope="module")
def spec3(spec3_text):
    return parse_spec(spec3_text, "s3")


def test_model_sobol_indices_agree_with_salib(spec3):
    n = 16
    res = sobol_analysis(spec3, n, seed=4, n_boot=200, chunk=CHUNK)
    df = res.samples
    d = spec3.dim
    assert res.base_rows_used == n and len(df) == n * (d + 2)
    # the strength changes no model output: its AB rows were not solved but copied from A
    assert res.evaluations == n * (d + 1)
    problem = {"num_vars": d, "names": spec3.names, "bounds": [[0, 1]] * d}
    for name in ("peak_stress_total", "peak_stress_bending", "load_ratio"):
        y = df[name].to_numpy(float)
        s = salib_sobol.analyze(problem, y, calc_second_order=False, num_resamples=50, seed=1)
        ind = res.outputs[name].indices
        mine_s1 = np.array([ind[k].S1_saltelli for k in spec3.names])
        mine_st = np.array([ind[k].ST for k in spec3.names])
        # same estimators on the same model outputs: equal to rounding
        assert np.allclose(mine_s1, s["S1"], rtol=0, atol=1e-10), name
        assert np.allclose(mine_st, s["ST"], rtol=0, atol=1e-10), name
    # a model output does not depend on the strength: its total index is exactly 0
    assert res.outputs["peak_stress_total"].indices["strength"].ST == 0.0
    assert res.outputs["load_ratio"].indices["strength"].ST > 0
    # the bending stress is E d kappa: d has a clear total effect on it
    assert res.outputs["peak_stress_bending"].indices["d"].ST > 0.01


def test_model_morris_screening(spec3):
    res = morris_analysis(spec3, 4, seed=0, n_boot=50, chunk=CHUNK)
    df = res.samples
    assert res.trajectories_used == 4 and len(df) == 4 * (spec3.dim + 1)
    ind = res.outputs["peak_stress_total"].indices
    assert ind["strength"].mu_star == 0.0  # no effect at all
    assert res.outputs["peak_stress_total"].ranking_by_mu_star[0] == "E"
    assert all(math.isfinite(v.mu_star) for v in ind.values())


def test_global_methods_refuse_correlated_inputs(spec3_text):
    spec = parse_spec(
        spec3_text + '[correlation]\nnames = ["E", "Y0"]\nmatrix = [[1, 0.3], [0.3, 1]]\n',
        "corr.toml",
    )
    with pytest.raises(ValueError, match="independent inputs.*E, Y0"):
        sobol_analysis(spec, 8)


@pytest.fixture(scope="module")
def local3(spec3):
    return local_sensitivity(spec3)


def test_local_sensitivities_match_finite_differences(spec3, local3):
    res = local3
    names = res.inputs
    # only what the spec makes uncertain is differentiated (issue 31: was every property
    # with a non-zero value, gz and the duration too; the strength moves no model output)
    assert names == ["E", "Y0", "d"] and res.uncertain == spec3.names
    assert set(res.nominal_si) == set(names)
    # central differences in ln(input) through the same compiled (sharded) solve; step 1e-4:
    # the closed-form tail modes of the force recovery oscillate at up to ~50 (r/c)^-1, so a
    # relative step of 1e-3 in E moves their phase by ~2.6 rad at 40 ms and the difference
    # quotient no longer resolves them; at 1e-4 the truncation is ~1e-6 and the adaptive
    # stepping at rtol 1e-9 adds noise ~rtol / h = 1e-5
    h = 1e-4
    x0 = spec3.transform(np.full((1, spec3.dim), 0.5))
    rows = []
    for name in names:
        for sgn in (1, -1):
            x = x0.copy()
            x[0, spec3.names.index(name)] *= math.exp(sgn * h)
            rows.append(x)
    props, forcing, _ = spec3.columns(np.concatenate(rows))
    engine = Engine(spec3.model)
    out = engine(props, forcing, spec3.unit_pulse, pad_to=CHUNK)
    for k, name in enumerate(names):
        for o in ("peak_stress_total", "peak_base_force"):
            up, dn = out[o][2 * k], out[o][2 * k + 1]
            fd = (math.log(up) - math.log(dn)) / (2 * h)
            ad = res.elasticity[o][name]
            # 1e-4 absolute on elasticities of order 1: well above the FD error above
            assert ad == pytest.approx(fd, abs=1e-4), (o, name, ad, fd)
    # the base force does not depend on the fibre distance d
    assert res.elasticity["peak_base_force"]["d"] == 0.0


def test_local_exact_relations(local3):
    e = local3.elasticity
    # sigma_b = E d kappa, kappa independent of d: d ln(sigma_b) / d ln(d) = 1 exactly
    assert e["peak_stress_bending"]["d"] == pytest.approx(1.0, abs=1e-9)
    # load ratio = stress / strength
    assert e["load_ratio"]["strength"] == -1.0
    # the time history of the same relation: p d sigma_b(t)/dp / max|sigma_b| = sigma_b/max
    j = local3.inputs.index("d")
    s = local3.series["midspan_stress_bending"]
    sens = local3.series_sensitivity["midspan_stress_bending"][:, j]
    assert np.allclose(sens, s / np.max(np.abs(s)), atol=1e-9)
    assert sens.shape == local3.t.shape


def test_cli_sensitivity(tmp_path, capsys, spec3_text):
    spec_file = tmp_path / "s.toml"
    spec_file.write_text(spec3_text)
    out = tmp_path / "sobol"
    assert (
        main(
            [
                "sensitivity",
                str(spec_file),
                "--method",
                "sobol",
                "--n",
                "8",
                "--quiet",
                "--out",
                str(out),
                "--bootstrap",
                "50",
                "--chunk",
                str(CHUNK),
            ]
        )
        == 0
    )
    res = json.loads((out / "sensitivity.json").read_text())
    assert res["schema_version"] == SCHEMA_VERSION
    assert res["method"] == "sobol" and res["n_base"] == 8
    assert (out / "sensitivity.png").is_file() and (out / "sobol_samples.parquet").is_file()
    text = capsys.readouterr().out
    assert "Sobol indices" in text
    # n = 8 cannot resolve the indices: the table and the file say so
    assert "caveat: peak_stress_total: n = 8 base rows is too small" in text
    assert any("too small" in w for w in res["outputs"]["peak_stress_total"]["warnings"])
    assert (
        main(
            [
                "sensitivity",
                str(spec_file),
                "--method",
                "morris",
                "--n",
                "3",
                "--quiet",
                "--out",
                str(tmp_path / "m"),
                "--chunk",
                str(CHUNK),
            ]
        )
        == 0
    )
    assert main(["sensitivity", str(spec_file), "--method", "bogus"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_evaluate_matches_the_local_nominal(spec3, local3):
    out = evaluate_samples(spec3, spec3.transform(np.full((1, spec3.dim), 0.5)), pad_to=CHUNK)
    for o in ("peak_stress_total", "peak_base_force"):
        # the same solve, once by vmap/shard_map and once under jacfwd: rounding only
        assert out[o][0] == pytest.approx(local3.outputs_si[o], rel=1e-10)
    # and the same censoring: the local analysis's caveat names exactly the outputs whose
    # nominal peak the Monte Carlo engine flags as censored (20 G for 8 ms: the peaks are
    # still rising at the run's end), in the Monte Carlo's words
    censored = [o for o in spec3.outputs if bool(out[f"censored_{o}"][0])]
    assert censored  # the case has some
    (caveat,) = [c for c in local3.caveats if c.startswith(CENSORING_NOTE)]
    named = caveat[len(CENSORING_NOTE) :]
    assert [o for o in spec3.outputs if o in named] == censored


def test_sobol_caveats_below_the_resolving_sample_size():
    # Ishigami (known S1, ST): at n = 64 base rows the ST bootstrap half-widths exceed 0.1
    # (measured 0.43) and the caveat names the sample size; at n = 1024 they are below 0.05
    # and S1 <= ST within the CIs: no caveat.
    names = ["x1", "x2", "x3"]
    for n, expect in ((64, True), (1024, False)):
        u = saltelli_unit(n, 3, seed=1)
        y = ishigami(-math.pi + 2 * math.pi * u).reshape(n, 5)
        out = _output_indices(names, y, 400, 0.95, 2)
        assert bool(out.warnings) == expect, (n, out.warnings)
        if expect:
            assert f"n = {n} base rows is too small" in out.warnings[0]
    # S1 above the upper end of ST's interval: impossible for true indices, flagged
    ci = np.array([0.25, 0.35])
    idx = SobolIndex(0.6, np.array([0.5, 0.7]), 0.05, 0.3, ci, 0.03, 0.6)
    (w,) = sobol_caveats({"E": idx}, 512, 100)
    assert "S1 > ST beyond the bootstrap CI for E" in w
    assert "without bootstrap" in sobol_caveats({"E": idx}, 100, 0)[0]
