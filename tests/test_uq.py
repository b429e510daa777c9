"""Uncertainty specs, sampling, the Monte Carlo engine, statistics, resume and sharding.

Every model run here uses one small configuration (8 ms, 6 axial / 3 bending modes, 33 saved
times, chunks of 16), so the sharded solve compiles once per process and is reused by every
test (and by tests/test_sensitivity.py). The error cases fail before any solve.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers import interrupt_cli
from scipy import stats

from spinejax import (
    PROPERTY_FIELDS,
    SCHEMA_VERSION,
    Engine,
    OutputError,
    SpecError,
    evaluate_samples,
    load_spec,
    parse_spec,
    run_mc,
    sample_statistics,
    sample_unit,
    wilson_interval,
)
from spinejax._cli import main
from spinejax._dri import OMEGA, ZETA

REPO = Path(__file__).resolve().parents[1]
CHUNK = 16  # the chunk of every run (the small model is conftest's uq_small)
PSI = 6894.757293168361
IN = 0.0254


# The known-answer specs. (a) d lognormal, everything else fixed: the bending stress is
# E d kappa and kappa does not depend on d, so peak_stress_bending = K d exactly and is
# lognormal with median K * median(d) and the same gsd. (b) gz lognormal: the DRI of a constant
# pulse is the step response's overshoot, DRI = gz (1 + exp(-zeta pi / sqrt(1 - zeta^2))).
D_MEDIAN, D_GSD, STRENGTH_PSI = 0.9 * IN, 1.25, None
SPEC_D_BODY = """
[forcing]
gz = 20
[properties]
d = {dist = "lognormal", median = "0.9 in", gsd = 1.25}
[failure]
output = "peak_stress_bending"
strength = "STRENGTH psi"
"""
SPEC_G_BODY = """
[forcing]
gz = {dist = "lognormal", median = 10, gsd = 1.2}
"""


@pytest.fixture(scope="module")
def spec_d_text(uq_small):
    return uq_small(SPEC_D_BODY)


@pytest.fixture(scope="module")
def kd(spec_d_text):
    """K = peak bending stress per unit d [Pa/m] at the fixed properties (one tiny run)."""
    spec = parse_spec(spec_d_text.replace("STRENGTH", "1000"), "d")
    x = np.asarray([[D_MEDIAN]])
    out = evaluate_samples(spec, x, pad_to=CHUNK)
    return float(out["peak_stress_bending"][0] / D_MEDIAN)


@pytest.fixture(scope="module")
def spec_d(kd, spec_d_text):
    """``spec_d(strength_ratio)``: the d spec with the strength at ``strength_ratio`` times
    the median bending stress."""

    def make(strength_ratio=1.3):
        s = strength_ratio * kd * D_MEDIAN / PSI
        return parse_spec(spec_d_text.replace("STRENGTH", f"{s:.17g}"), "d")

    return make


# ---------------------------------------------------------------------------------------------
# bad input: a clear error naming the field, before any solve


BAD = [
    ('E = {dist = "gamma", median = "1 psi"}', "properties.E.dist", "unknown distribution"),
    ('foo = {dist = "uniform", low = "1 in", high = "2 in"}', "properties.foo", "unknown property"),
    (
        'A = {dist = "truncnormal", mean = "1.8 in**2", sd = "-0.1 in**2", low = "1 in**2"}',
        "properties.A.sd",
        "positive standard deviation",
    ),
    ('E = {dist = "lognormal", median = "10000 psi", gsd = 0.8}', "properties.E.gsd", "> 1"),
    ('L = {dist = "uniform", low = "19 in", high = "17 in"}', "properties.L", "must be below"),
    (
        'L = {dist = "triangular", low = "17 in", mode = "20 in", high = "19 in"}',
        "properties.L.mode",
        "outside",
    ),
    ('E = {dist = "normal", mean = "10000 psi", sd = "1000 psi"}', "properties.E", "non-physical"),
    ('A = {dist = "uniform", low = "0 in**2", high = "2 in**2"}', "properties.A", "non-physical"),
    (
        'zeta_axial = {dist = "uniform", low = 0, high = 1.2}',
        "properties.zeta_axial",
        "non-physical",
    ),
    ('E = {dist = "lognormal", median = 10000, gsd = 1.3}', "properties.E.median", "bare number"),
    (
        'E = {dist = "lognormal", median = "10000 in", gsd = 1.3}',
        "properties.E.median",
        "dimension",
    ),
    ('Y0 = {dist = "lognormal", median = "2 in", gsd = 1.3}', "properties.Y0", "initial slope"),
    ('E = {dist = "uniform", low = "5000 psi"}', "properties.E", "needs ['high']"),
    (
        'E = {dist = "uniform", low = "5000 psi", high = "9000 psi", sd = "1 psi"}',
        "properties.E",
        "does not take",
    ),
    ('E = "-5 psi"', "properties.E", "expected E > 0"),
]


@pytest.mark.parametrize("line, field, words", BAD)
def test_bad_property_specs_name_the_field(line, field, words, uq_small):
    with pytest.raises(SpecError) as e:
        parse_spec(uq_small(f"[properties]\n{line}\n"), "bad.toml")
    msg = str(e.value)
    assert msg.startswith("bad.toml: ")
    assert field in msg and words in msg, msg
    assert "\n" not in msg


@pytest.mark.parametrize(
    "body, field, words",
    [
        (
            '[properties]\nE = {dist = "lognormal", median = "1e4 psi", gsd = 1.2}\n'
            '[correlation]\nnames = ["E", "A"]\nmatrix = [[1, 0.5], [0.5, 1]]',
            "correlation.names",
            "not an uncertain input",
        ),
        (
            '[properties]\nE = {dist = "lognormal", median = "1e4 psi", gsd = 1.2}\n'
            'A = {dist = "uniform", low = "1.6 in**2", high = "2 in**2"}\n'
            '[correlation]\nnames = ["E", "A"]\nmatrix = [[1, 1.5], [1.5, 1]]',
            "correlation.matrix",
            "[-1, 1]",
        ),
        (
            '[properties]\nE = {dist = "lognormal", median = "1e4 psi", gsd = 1.2}\n'
            'A = {dist = "uniform", low = "1.6 in**2", high = "2 in**2"}\n'
            'L = {dist = "uniform", low = "17 in", high = "19 in"}\n'
            '[correlation]\nnames = ["E", "A", "L"]\n'
            "matrix = [[1, 0.9, -0.9], [0.9, 1, 0.9], [-0.9, 0.9, 1]]",
            "correlation.matrix",
            "positive definite",
        ),
        (
            '[forcing]\npulse = "constant"\nduration = {dist = "uniform", low = "1 ms", '
            'high = "2 ms"}',
            "forcing.duration",
            "sustained",
        ),
        ('[forcing]\ngz = {dist = "normal", mean = 20, sd = 2}', "forcing.gz", "non-physical"),
        ('[forcing]\npulse = "sawtooth"', "forcing.pulse", "unknown pulse"),
        ('[failure]\noutput = "bending_share"\nstrength = "1 psi"', "failure.output", "expected"),
        ('[failure]\nstrength = "1000 lbf"', "failure.strength", "dimension"),
        ("[model]\nn_axial = 0", "model", ""),
        ("[bogus]\nx = 1", "bogus", "unknown section"),
    ],
)
def test_bad_specs_name_the_field(body, field, words, uq_small):
    text = 'outputs = ["peak_stress_total"]\n' + body if "[model]" in body else uq_small(body)
    with pytest.raises(SpecError) as e:
        parse_spec(text, "bad.toml")
    assert field in str(e.value) and words in str(e.value), str(e.value)


def test_unknown_output_and_sample_count(tmp_path, uq_small):
    small = uq_small
    with pytest.raises(SpecError, match="outputs: unknown output 'peak_stress'"):
        parse_spec(small("", outputs='["peak_stress"]'), "x")
    spec = parse_spec(
        small('[properties]\nE = {dist = "lognormal", median = "1e4 psi", gsd = 1.2}'), "x"
    )
    with pytest.raises(ValueError, match="--n: got 1, expected at least 2"):
        run_mc(spec, 1, tmp_path / "never")
    assert not (tmp_path / "never").exists()


def test_forcing_columns_and_csv_beside_the_spec(tmp_path, uq_small):
    small = uq_small
    (tmp_path / "seat.csv").write_text("t_ms,a_G\n0,0\n10,1\n50,1\n60,0\n")
    spec_file = tmp_path / "p.toml"
    spec_file.write_text(
        small("""
        [forcing]
        pulse = "seat.csv"
        gz = {dist = "uniform", low = 10, high = 20}
        duration = {dist = "uniform", low = "30 ms", high = "90 ms"}
        """)
    )
    spec = load_spec(spec_file)  # the CSV is found beside the spec, not in the cwd
    assert spec.names == ["gz", "duration"]
    x = np.array([[12.0, 0.030], [18.0, 0.090]])
    props, forcing, strength = spec.columns(x)
    assert strength is None and props.shape == (2, len(PROPERTY_FIELDS))
    # amplitude in m/s^2; the table's times scaled so the pulse ends at the sampled duration
    assert np.allclose(forcing[:, 0], x[:, 0] * 9.80665, rtol=1e-15)
    assert np.allclose(forcing[:, 1], x[:, 1] / 0.060, rtol=1e-12)
    fixed = parse_spec(small("[forcing]\ngz = 20\n"), "fixed")
    with pytest.raises(ValueError, match="no uncertain inputs"):
        run_mc(fixed, 10, tmp_path / "never")


def test_cli_bad_input_is_one_line_exit_2(tmp_path, capsys, uq_small):
    small = uq_small
    bad = tmp_path / "bad.toml"
    bad.write_text(small('[properties]\nE = {dist = "normal", mean = "1e4 psi", sd = "5e3 psi"}'))
    assert main(["mc", str(bad), "--n", "10", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "properties.E" in err and "non-physical" in err, err
    assert main(["mc", str(bad), "--n", "1"]) == 2
    assert "--n" in capsys.readouterr().err
    assert main(["sensitivity", str(tmp_path / "missing.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_shipped_specs_parse():
    for path in sorted((REPO / "uq").glob("*.toml")):
        spec = load_spec(path)
        assert spec.dim >= 1, path
    paper = load_spec(REPO / "uq" / "paper_20g.toml")
    # the nominal point (every median) is the paper's table
    med = paper.nominal()
    assert med["E"] == pytest.approx(10000 * PSI, rel=1e-12)
    assert med["Y0"] == pytest.approx(2 * IN, rel=1e-6)  # symmetric truncation: mean = median
    assert med["L"] == pytest.approx(18 * IN, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# sampling and statistics (no solves)


def test_sampling_is_seeded_and_the_copula_correlates(uq_small):
    small = uq_small
    a, b = sample_unit(500, 3, seed=7), sample_unit(500, 3, seed=7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, sample_unit(500, 3, seed=8))
    q = sample_unit(512, 3, seed=7, sobol=True)
    assert np.array_equal(q, sample_unit(512, 3, seed=7, sobol=True))
    # the Sobol points fill each axis evenly: 512 points, 64 per 1/64 interval
    assert np.all(np.histogram(q[:, 0], bins=64, range=(0, 1))[0] == 8)
    spec = parse_spec(
        small("""
        [properties]
        E = {dist = "lognormal", median = "1e4 psi", gsd = 1.3}
        A = {dist = "uniform", low = "1.6 in**2", high = "2 in**2"}
        [correlation]
        names = ["E", "A"]
        matrix = [[1, 0.6], [0.6, 1]]
        """),
        "c",
    )
    x = spec.transform(spec.sample_unit(20000, seed=1))
    rho = stats.spearmanr(x[:, 0], x[:, 1]).statistic
    # Gaussian copula: Spearman = (6 / pi) asin(rho / 2) = 0.5840; its sampling SD at n = 20000
    # is about (1 - rho_s^2) / sqrt(n) = 0.005, so 0.02 is four SDs.
    assert abs(rho - 6 / math.pi * math.asin(0.3)) < 0.02
    # the marginals are untouched by the copula (KS p-values of a correct fit are uniform:
    # 1e-3 fails a correct sampler once in a thousand seeds)
    ln = np.log(x[:, 0] / (1e4 * PSI)) / math.log(1.3)
    assert stats.kstest(ln, "norm").pvalue > 1e-3
    assert stats.kstest(x[:, 1], "uniform", args=(1.6 * IN**2, 0.4 * IN**2)).pvalue > 1e-3


def test_statistics_formulas():
    # Wilson interval: closed form for k = 0 is [0, z^2 / (n + z^2)]
    lo, hi = wilson_interval(0, 10)
    assert lo == 0 and hi == pytest.approx(1.959964**2 / (10 + 1.959964**2), rel=1e-6)
    lo, hi = wilson_interval(50, 100)
    assert (lo + hi) / 2 == pytest.approx(0.5, abs=1e-12) and hi - lo == pytest.approx(
        0.1924, abs=1e-3
    )
    x = np.random.default_rng(0).normal(3.0, 2.0, 40000)
    st = sample_statistics(x)
    assert st["mean_se"] == pytest.approx(2.0 / 200, rel=0.02)
    # normal data: se(s) = sigma / sqrt(2 n) = 0.00707 (the kurtosis estimate is noisy: 5 %)
    assert st["std_se"] == pytest.approx(2.0 / math.sqrt(2 * 40000), rel=0.05)
    # quantile SE of the median of a normal: sigma sqrt(pi / (2 n)) = 0.01253. The estimate
    # comes from the width of an order-statistic interval, itself random (about 5 % SD over
    # seeds at this n): 15 % is three of those
    assert st["quantiles"]["q50"]["se"] == pytest.approx(2 * math.sqrt(math.pi / 80000), rel=0.15)


def test_truncated_lognormal_is_the_lognormal_conditioned_on_its_range():
    # low / high on a lognormal: its cdf is the untruncated one renormalised on [low, high],
    # F_t(x) = (F(x) - F(low)) / (F(high) - F(low)), closed form through the normal cdf; the
    # inverse maps the uniforms' ends inside the range
    from scipy import stats

    spec = parse_spec(
        "outputs = ['peak_base_force']\n[forcing]\npulse = 'constant'\ngz = 10\n"
        "[properties]\nY0 = {dist = 'lognormal', median = '1.4 in', gsd = 1.3, "
        "low = '1 in', high = '2.4 in'}\n"
    )
    d = next(i.dist for i in spec.inputs if i.name == "Y0")
    full = stats.lognorm(s=math.log(1.3), scale=1.4 * 0.0254)
    lo, hi = 0.0254, 2.4 * 0.0254
    x = np.linspace(lo, hi, 9)
    expect = (full.cdf(x) - full.cdf(lo)) / (full.cdf(hi) - full.cdf(lo))
    np.testing.assert_allclose(d.cdf(x), expect, rtol=1e-12, atol=1e-15)
    u = np.array([1e-12, 0.3, 0.5, 1 - 1e-12])
    np.testing.assert_allclose(d.cdf(d.ppf(u)), u, rtol=1e-9, atol=1e-15)
    assert lo <= d.ppf(u).min() and d.ppf(u).max() <= hi
    assert d.support() == (lo, hi, True, True)


# ---------------------------------------------------------------------------------------------
# Monte Carlo against known answers


def _close_in_se(value, exact, se, k=3.0):
    # k = 3 standard errors: a correct estimator misses with probability 0.3 %
    return abs(value - exact) <= k * se


def test_mc_bending_stress_is_lognormal_like_d(kd, spec_d, tmp_path):
    spec = spec_d(strength_ratio=1.3)
    res = run_mc(spec, 400, tmp_path / "d", seed=11, chunk=CHUNK, progress=False, figures=False)
    summary = res.summary
    df = pd.read_parquet(tmp_path / "d" / "samples.parquet")
    pd.testing.assert_frame_equal(res.samples, df)
    assert df["ok"].all() and len(df) == 400
    n_files = len(res.files)  # issue 31: a short repr, not the whole sample table
    assert repr(res).startswith(f"McResult(400 samples in {str(tmp_path / 'd')!r}, {n_files} files")
    # sigma_b = E d kappa with kappa independent of d: exact up to rounding (1e-12)
    ratio = df["peak_stress_bending"] / df["d"]
    assert np.allclose(ratio, kd, rtol=1e-12, atol=0)
    s = math.log(D_GSD)
    med = kd * D_MEDIAN
    exact_mean = med * math.exp(s**2 / 2)
    exact_sd = exact_mean * math.sqrt(math.exp(s**2) - 1)
    st = summary.outputs["peak_stress_bending"].stats_si
    assert _close_in_se(st["mean"], exact_mean, st["mean_se"])
    assert _close_in_se(st["std"], exact_sd, st["std_se"])
    for q in st["quantiles"].values():
        exact_q = med * math.exp(s * stats.norm.ppf(q["p"]))
        assert _close_in_se(q["value"], exact_q, q["se"]), q
    # P(K d > 1.3 K d_median) = 1 - Phi(ln 1.3 / ln gsd) = 0.0658; Wilson interval at 95 %
    ex = summary.exceedance
    exact_p = 1 - stats.norm.cdf(math.log(1.3) / s)
    assert ex.ci[0] <= exact_p <= ex.ci[1], (ex, exact_p)
    assert ex.n == 400 and ex.k == int(df["exceeds"].sum())
    c = summary.counts
    assert c["total"] == 400 and c["ok"] == 400 and c["failed"] == 0


def test_mc_dri_of_a_lognormal_level(tmp_path, uq_small):
    spec = parse_spec(uq_small(SPEC_G_BODY, outputs='["dri"]'), "g")
    summary = run_mc(
        spec, 200, tmp_path / "g", seed=3, chunk=CHUNK, progress=False, figures=False, sobol=True
    ).summary
    df = pd.read_parquet(tmp_path / "g" / "samples.parquet")
    overshoot = 1 + math.exp(-ZETA * math.pi / math.sqrt(1 - ZETA**2))
    # the DRI solve runs at rtol 1e-10 with a Newton-refined peak: 1e-7 covers it
    assert np.allclose(df["dri"] / df["gz"], overshoot, rtol=1e-7)
    s = math.log(1.2)
    st = summary.outputs["dri"].stats_si
    exact_mean = 10 * overshoot * math.exp(s**2 / 2)
    # Sobol points: the i.i.d. standard error is conservative, so 3 of them is generous
    assert _close_in_se(st["mean"], exact_mean, st["mean_se"])
    assert OMEGA == 52.9


# ---------------------------------------------------------------------------------------------
# resume, outputs, failures


def _strip_times(result):
    s = json.loads(json.dumps(result.to_json()))
    s.pop("compute_seconds", None)
    return s


def test_resume_after_a_kill_gives_the_uninterrupted_result(spec_d, tmp_path):
    spec = spec_d()
    n = 40  # three chunks of 16, 16, 8
    full = run_mc(spec, n, tmp_path / "full", seed=5, chunk=CHUNK, progress=False)
    assert (
        run_mc(spec, n, tmp_path / "cut", seed=5, chunk=CHUNK, progress=False, stop_after=1) is None
    )
    man = json.loads((tmp_path / "cut" / "manifest.json").read_text())
    assert man["schema_version"] == SCHEMA_VERSION
    assert sorted(man["chunks"]) == ["0"] and not man["complete"]
    assert not (tmp_path / "cut" / "summary.json").exists()
    # resumed with another [model] setting (here --stepping's): refused, naming it
    other = spec.replace_model(stepping="shared")
    with pytest.raises(
        OutputError,
        match=r"other \[model\] settings \(stepping: was unset \(the default\), now 'shared'",
    ):
        run_mc(other, n, tmp_path / "cut", seed=5, chunk=CHUNK, progress=False, resume=True)
    # a second kill, then a chunk file lost (e.g. a kill between write and manifest update)
    run_mc(
        spec, n, tmp_path / "cut", seed=5, chunk=CHUNK, progress=False, resume=True, stop_after=1
    )
    (tmp_path / "cut" / "chunks" / "chunk-00001.parquet").unlink()
    # without --resume a started folder is refused; with other settings too
    with pytest.raises(OutputError, match="--resume"):
        run_mc(spec, n, tmp_path / "cut", seed=5, chunk=CHUNK, progress=False)
    with pytest.raises(OutputError, match="different --seed"):
        run_mc(spec, n, tmp_path / "cut", seed=6, chunk=CHUNK, progress=False, resume=True)
    with pytest.raises(OutputError, match="different spec"):
        run_mc(spec_d(1.1), n, tmp_path / "cut", seed=5, chunk=CHUNK, progress=False, resume=True)
    resumed = run_mc(spec, n, tmp_path / "cut", seed=5, chunk=CHUNK, progress=False, resume=True)
    a = pd.read_parquet(tmp_path / "full" / "samples.parquet")
    b = pd.read_parquet(tmp_path / "cut" / "samples.parquet")
    # bit for bit: the same samples through the same compiled solve
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert _strip_times(full) == _strip_times(resumed)
    for f in ("summary.json", "histograms.png", "ecdf.png", "scatter.png", "manifest.json"):
        assert (tmp_path / "cut" / f).is_file(), f


def test_a_folder_left_before_the_first_chunk_starts_afresh(spec_d, tmp_path):
    # What an interruption before the first chunk can leave (issue 25.4: the folder of
    # `timeout -s INT 5 spinejax mc ...` held an empty chunks/ and both reruns were refused
    # with "already holds files and no manifest.json"): one command starts it afresh
    spec = spec_d()
    empty = tmp_path / "empty"  # what a kill during the first chunk's compile leaves
    (empty / "chunks").mkdir(parents=True)
    between = tmp_path / "between"  # a kill between the chunk file and its manifest
    (between / "chunks").mkdir(parents=True)
    (between / "chunks" / "chunk-00000.parquet").write_bytes(b"never listed")
    (between / ".manifest.json.tmp-123").write_bytes(b"{")
    listed_none = tmp_path / "listed_none"  # a manifest listing no finished chunk
    (listed_none / "chunks").mkdir(parents=True)
    (listed_none / "manifest.json").write_text(json.dumps({"seed": 9, "n": 7, "chunks": {}}))
    for folder, resume in ((empty, False), (between, True), (listed_none, False)):
        res = run_mc(spec, 16, folder, seed=5, chunk=CHUNK, progress=False, resume=resume)
        assert res is not None and res.summary.counts["total"] == 16, folder
        man = json.loads((folder / "manifest.json").read_text())
        assert man["complete"] and man["seed"] == 5 and sorted(man["chunks"]) == ["0"]
        assert not [p for p in folder.rglob(".*")], folder  # no temporary files left
    # a folder holding anything else is not taken for a run, and the message says what it holds
    other = tmp_path / "other"
    (other / "chunks").mkdir(parents=True)
    (other / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match=r"no manifest\.json, so no Monte Carlo run.*notes\.txt"):
        run_mc(spec, 16, other, seed=5, chunk=CHUNK, progress=False, resume=True)
    assert sorted(p.name for p in other.iterdir()) == ["chunks", "notes.txt"]


def _interrupt_call(monkeypatch, at_call: int) -> None:
    """The Monte Carlo loop's ``at_call``-th chunk raises KeyboardInterrupt (a Ctrl-C in a
    notebook or another in-process caller)."""
    import spinejax._uq.run as uq_run

    real, calls = uq_run.evaluate_samples, []

    def evaluate(*a, **kw):
        calls.append(1)
        if len(calls) == at_call:
            raise KeyboardInterrupt
        return real(*a, **kw)

    monkeypatch.setattr(uq_run, "evaluate_samples", evaluate)


def test_cli_mc_interrupted_in_process_says_what_it_kept(
    spec_d_text, tmp_path, capsys, monkeypatch
):
    spec_file = tmp_path / "d.toml"
    spec_file.write_text(spec_d_text.replace("STRENGTH", "1000"))
    out = tmp_path / "run"
    argv = ["mc", str(spec_file), "--n", "40", "--chunk", str(CHUNK), "--out", str(out)]
    argv += ["--quiet", "--no-figures"]
    # interrupted during the first chunk: the folder made for the run is removed
    with monkeypatch.context() as m:
        _interrupt_call(m, 1)
        assert main(argv) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "spinejax mc: error: interrupted; no chunk had finished, so nothing was written: the "
        "same command starts afresh"
    ]
    assert list(tmp_path.iterdir()) == [spec_file]
    # interrupted during the second chunk: the first is kept, and the line says so
    with monkeypatch.context() as m:
        _interrupt_call(m, 2)
        assert main(argv) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"spinejax mc: error: interrupted; 1 of 3 chunks are finished and kept in "
        f"{str(out)!r}: rerun the same command with --resume to continue"
    ]
    assert sorted(p.name for p in out.iterdir()) == ["chunks", "manifest.json"]
    assert [p.name for p in (out / "chunks").iterdir()] == ["chunk-00000.parquet"]
    # and the same command with --resume finishes it
    assert main([*argv, "--resume"]) == 0
    assert len(pd.read_parquet(out / "samples.parquet")) == 40


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs pseudo-terminals")
@pytest.mark.verification  # a CLI run in a subprocess; the in-process resume is the fast tier's
def test_cli_mc_interrupted_after_a_chunk_resumes_with_one_command(
    spec_d_text, tmp_path, monkeypatch
):
    # SIGINT to the console script once a chunk is listed (issue 25.4); the resume runs
    # in this process, on this file's compiled solve
    (tmp_path / "d.toml").write_text(spec_d_text.replace("STRENGTH", "1000"))
    n, n_chunks = 8 * CHUNK, 8
    argv = ["mc", "d.toml", "--n", str(n), "--chunk", str(CHUNK), "--out", "run", "--quiet"]
    argv += ["--no-figures"]
    run = tmp_path / "run"
    code, lines, seconds = interrupt_cli(
        argv, tmp_path, lambda pid, text: (run / "manifest.json").exists()
    )
    listed = json.loads((run / "manifest.json").read_text())["chunks"]
    k = len(listed)
    assert 1 <= k < n_chunks
    assert (code, lines) == (
        130,
        [
            f"spinejax mc: error: interrupted; {k} of {n_chunks} chunks are finished and kept "
            "in 'run': rerun the same command with --resume to continue"
        ],
    )
    assert seconds < 1.0, seconds
    # finished chunks only (one more may be in place, not yet listed), no temporary file
    assert sorted(p.name for p in run.iterdir()) == ["chunks", "manifest.json"]
    files = sorted(p.name for p in (run / "chunks").iterdir())
    assert all(re.fullmatch(r"chunk-\d{5}\.parquet", f) for f in files), files
    assert {c["file"].removeprefix("chunks/") for c in listed.values()} <= set(files)
    monkeypatch.chdir(tmp_path)
    assert main([*argv, "--resume"]) == 0
    assert list(pd.read_parquet(run / "samples.parquet")["sample"]) == list(range(n))


def test_failed_and_invalid_samples_are_counted_not_dropped(tmp_path, uq_small):
    small = uq_small
    # E spread over four decades at 20 G: the soft columns leave the validity range within
    # 8 ms, the stiffest need more than max_steps = 300 steps (their solves fail). Both kinds
    # stay in the table and are counted.
    spec = parse_spec(
        small("""
        [forcing]
        gz = 20
        [properties]
        E = {dist = "lognormal", median = "1e5 psi", gsd = 30}
        """),
        "f",
    )
    df_summary = run_mc(spec, 32, tmp_path / "f", seed=0, chunk=CHUNK, progress=False).summary
    df = pd.read_parquet(tmp_path / "f" / "samples.parquet")
    c = df_summary.counts
    assert len(df) == 32 and c["total"] == 32
    assert c["failed"] == int((~df["ok"]).sum()) > 0
    assert c["failed_by_reason"] == {"max_steps_reached": c["failed"]}
    assert c["invalid"] == int((df["ok"] & ~df["valid"]).sum()) > 0
    assert sum(c["invalid_by_reason"].values()) == c["invalid"]
    st = df_summary.outputs["peak_stress_total"].stats_si
    assert st["n"] == c["ok"] and math.isfinite(st["mean"])  # over the successful samples
    assert df_summary.outputs["peak_stress_total"].valid_only["n"] == c["valid"]


def test_cli_mc_writes_the_run_folder(kd, spec_d_text, tmp_path, capsys):
    spec_file = tmp_path / "d.toml"
    spec_file.write_text(spec_d_text.replace("STRENGTH", "1000"))
    out = tmp_path / "run"
    rc = main(
        [
            "mc",
            str(spec_file),
            "--n",
            "20",
            "--chunk",
            str(CHUNK),
            "--out",
            str(out),
            "--seed",
            "2",
            "--quiet",
            "--units",
            "si",
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "peak_stress_bending" in text and "P(peak_stress_bending > strength)" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["schema_version"] == SCHEMA_VERSION
    assert summary["units"] == "si" and summary["n"] == 20
    assert summary["outputs"]["peak_stress_bending"]["unit"] == "Pa"
    df = pd.read_parquet(out / "samples.parquet")
    assert list(df["sample"]) == list(range(20))
    # a finished folder is not overwritten silently
    assert main(["mc", str(spec_file), "--n", "20", "--out", str(out), "--quiet"]) == 1
    assert "--resume" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------
# sharding: two forced CPU devices give the one-device result, sample for sample

_SHARD_SCRIPT = """
import sys, numpy as np, jax
jax.config.update("jax_numpy_rank_promotion", "raise")
from spinejax import parse_spec, Engine, evaluate_samples
spec = parse_spec(open(sys.argv[1]).read(), "s")
x = np.load(sys.argv[2])
engine = Engine(spec.model)
assert jax.device_count() == 2 and engine.ndev == 2, jax.devices()
out = evaluate_samples(spec, x, engine=engine, pad_to=int(sys.argv[4]))
np.savez(sys.argv[3], **out)
"""

SPEC_SHARD_BODY = """
[forcing]
gz = 20
[properties]
E = {dist = "lognormal", median = "10000 psi", gsd = 1.3}
Y0 = {dist = "uniform", low = "1.5 in", high = "2.5 in"}
"""
SHARD_OUTPUTS = '["peak_stress_total", "peak_stress_bending", "peak_base_force", "bending_share"]'


@pytest.mark.verification  # a fresh interpreter with two XLA devices
def test_two_devices_equal_one_device(tmp_path, uq_small):
    text = uq_small(SPEC_SHARD_BODY, outputs=SHARD_OUTPUTS)
    spec = parse_spec(text, "s")
    x = spec.transform(spec.sample_unit(7, seed=3))  # odd: padded to a multiple of 2
    one = evaluate_samples(spec, x, engine=Engine(spec.model), pad_to=CHUNK)
    (tmp_path / "s.toml").write_text(text)
    np.save(tmp_path / "x.npy", x)
    (tmp_path / "run.py").write_text(_SHARD_SCRIPT)
    flags = f"{os.environ.get('XLA_FLAGS', '')} --xla_force_host_platform_device_count=2"
    env = dict(os.environ, XLA_FLAGS=flags.strip(), JAX_PLATFORMS="cpu")
    r = subprocess.run(
        [
            sys.executable,
            str(tmp_path / "run.py"),
            str(tmp_path / "s.toml"),
            str(tmp_path / "x.npy"),
            str(tmp_path / "two.npz"),
            str(CHUNK),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    two = dict(np.load(tmp_path / "two.npz"))
    assert set(two) == set(one)
    for k, v in one.items():
        assert two[k].shape == v.shape == (7,), k
        if v.dtype.kind in "biuU":  # ints, bools, the censoring reason
            assert np.array_equal(two[k], v), k  # step counts, codes, flags: identical
        else:
            # each device vmaps 8 samples instead of 16: XLA may vectorise the arithmetic
            # differently, so agreement is to rounding (1e-13 seen), not bit for bit
            scale = np.nanmax(np.abs(v)) if np.isfinite(v).any() else 1.0
            assert np.allclose(two[k], v, rtol=1e-10, atol=1e-10 * scale, equal_nan=True), k


def test_shared_stepping_meets_the_tolerance_and_is_named(uq_small):
    # [model] stepping = "shared": each device solves its samples as one system under one
    # step-size controller (simulate_batch's shared stepping). Each sample still meets
    # rtol 1e-9 (time-integration error ~1e-8 of peak), so the peaks agree with the
    # one-at-a-time engine's to 1e-6 of each (the bar; measured 1.9e-9). summary.json
    # lists the stepping only when shared, so a spec without it keeps its digest (old runs
    # still resume).
    text = uq_small(SPEC_SHARD_BODY, outputs=SHARD_OUTPUTS)
    spec = parse_spec(text, "s")
    shared = parse_spec(text.replace("[model]\n", '[model]\nstepping = "shared"\n'), "s")
    assert shared.model.stepping == "shared" and spec.model.stepping == "per-sample"
    assert "stepping" not in spec.model.as_dict()
    assert shared.model.as_dict()["stepping"] == "shared"
    x = spec.transform(spec.sample_unit(7, seed=3))
    one = evaluate_samples(spec, x, engine=Engine(spec.model), pad_to=CHUNK)
    got = evaluate_samples(shared, x, engine=Engine(shared.model), pad_to=CHUNK)
    assert got["ok"].all() and one["ok"].all()
    assert len(set(got["num_steps"].tolist())) == 1  # one system: one step count
    for k in ("peak_stress_total", "peak_stress_bending", "peak_base_force"):
        assert np.max(np.abs(got[k] - one[k]) / np.abs(one[k])) < 1e-6, k
    with pytest.raises(SpecError, match=r"model\.stepping: got 'packed', expected one of"):
        parse_spec(text.replace("[model]\n", '[model]\nstepping = "packed"\n'), "s")
    with pytest.raises(SpecError, match=r"model\.stepping: got 'x'"):
        spec.replace_model(stepping="x")
    with pytest.raises(SpecError, match=r"model\.stepping: got 'shared' with kinematics='exact'"):
        shared.replace_model(kinematics="exact", accuracy=None, n_segments=8)
    # a component is recorded by its name (summary.json is JSON), only when not the default
    exact = spec.replace_model(kinematics="exact", accuracy=None, n_segments=8).model.as_dict()
    assert exact["kinematics"] == "exact" and exact["n_segments"] == 8
    assert "kinematics" not in spec.model.as_dict() and "restraint" not in exact
    json.dumps(exact)


def test_stepping_on_the_command_line(tmp_path, uq_small):
    # `spinejax mc SPEC --stepping shared` (and sensitivity: the same flags) replaces the
    # spec's; a bad value is argparse's one line naming the flag and the choices (nothing
    # is solved here)
    from spinejax._cli.common import CLIError
    from spinejax._cli.main import build_parser
    from spinejax._cli.mc import prepare

    path = tmp_path / "s.toml"
    path.write_text(uq_small(SPEC_SHARD_BODY, outputs=SHARD_OUTPUTS))
    parser = build_parser()
    for command in ("mc", "sensitivity"):
        spec, _ = prepare(parser.parse_args([command, str(path), "--stepping", "shared"]))
        assert spec.model.stepping == "shared"
        plain, _ = prepare(parser.parse_args([command, str(path)]))
        assert plain.model.stepping == "per-sample"
    with pytest.raises(CLIError, match=r"argument --stepping: invalid choice: 'packed'"):
        parser.parse_args(["mc", str(path), "--stepping", "packed"])


# ---------------------------------------------------------------------------------------------
# the column's maximum, censored peaks, the unit rule (issue 12)

SPEC_CENSOR_BODY = """
[forcing]
gz = 20
[properties]
E = {dist = "uniform", low = "LOW psi", high = "HIGH psi"}
[failure]
strength = "500 psi"
"""


def _censor_spec(uq_small, low=800, high=4000):
    body = SPEC_CENSOR_BODY.replace("LOW", str(low)).replace("HIGH", str(high))
    text = uq_small(body, outputs='["peak_max_stress", "x_peak_max_stress", "peak_stress_total"]')
    return parse_spec(text.replace("rtol =", 'peak_window = "valid"\nrtol ='), "censor")


def test_censored_peaks_and_the_bounds_of_the_exceedance(uq_small, tmp_path):
    # Constant 20 G on the small model: the column's largest stress rises throughout the
    # 8 ms (the bow grows), so with peak_window = "valid" every sample that leaves the
    # validity range (the soft ones, E below about 1100 psi) has its peak at its last valid
    # time, still rising: censored at the validity exit; a sample valid throughout peaks at
    # the last saved time of the run, still rising: censored at the run's end. Known
    # answer: every peak is censored, the reason is the exit exactly for the invalid ones.
    spec = _censor_spec(uq_small)
    assert spec.failure is not None and spec.failure.output == "peak_max_stress"  # the default
    res = run_mc(spec, 16, tmp_path / "c", seed=1, chunk=CHUNK, progress=False)
    assert res is not None
    df = res.samples
    ok, valid, cens = (df[k].to_numpy(bool) for k in ("ok", "valid", "censored"))
    assert ok.all() and cens.all() and 0 < valid.sum() < len(df)
    np.testing.assert_array_equal(df["censored_peak_max_stress"], cens)
    assert set(df.loc[~valid, "censored_reason"]) == {"peak at validity exit, still rising"}
    assert set(df.loc[valid, "censored_reason"]) == {"peak at the end of the run, still rising"}
    np.testing.assert_allclose(df.loc[valid, "window_end"], 8e-3)
    np.testing.assert_allclose(df.loc[valid, "t_peak_max_stress"], 8e-3)
    # a peak censored at the exit is at the last valid saved time (one save step, 0.25 ms,
    # before the first invalid one)
    at_exit = ~valid
    dt = 8e-3 / 32
    np.testing.assert_allclose(df.loc[at_exit, "t_peak_max_stress"], df.loc[at_exit, "window_end"])
    np.testing.assert_allclose(df.loc[at_exit, "window_end"], df.loc[at_exit, "t_invalid"] - dt)
    # the location is on the column, the span-wise maximum is at least the mid-span one
    assert ((df["x_peak_max_stress"] >= 0) & (df["x_peak_max_stress"] <= 18 * IN)).all()
    assert (df["peak_max_stress"] >= df["peak_stress_total"] * (1 - 1e-9)).all()
    # bounds: exceedances as seen (lower), censored counted as exceeding (upper), exactly
    ex = res.summary.exceedance
    assert ex is not None
    exc = df["exceeds"].to_numpy(bool)
    k_lo, k_up, n = int(exc.sum()), int((exc | cens).sum()), len(df)
    assert k_up > k_lo  # the soft censored samples are below 500 psi at their exit
    assert not exc[at_exit].all()
    assert ex.censored == int(cens.sum()) and ex.k == k_lo
    assert ex.lower is not None and ex.upper is not None
    assert (ex.lower["k"], ex.upper["k"]) == (k_lo, k_up)
    assert ex.upper["probability"] == k_up / n
    assert tuple(ex.lower["ci"]) == wilson_interval(k_lo, n)
    assert tuple(ex.upper["ci"]) == wilson_interval(k_up, n)
    assert f"lower bound: {int(cens.sum())} of {n} peaks censored" in ex.headline
    assert res.summary.outputs["peak_max_stress"].censored == int(cens.sum())
    summary = json.loads((tmp_path / "c" / "summary.json").read_text())
    assert summary["exceedance"]["reported"] == "lower bound"
    assert summary["exceedance"]["headline"].startswith("P(peak_max_stress > strength) >= ")
    assert summary["counts"]["censored"] == int(cens.sum())
    # summary.csv: a row per output (display unit) and the two exceedance bounds
    table = pd.read_csv(tmp_path / "c" / "summary.csv")
    rows = table.set_index("row")
    out = table[table["row"] == "output"].set_index("name")
    st = res.summary.outputs["peak_max_stress"].stats
    assert out.loc["peak_max_stress", "unit"] == "psi"
    assert out.loc["peak_max_stress", "mean"] == pytest.approx(st["mean"], rel=1e-9)
    assert out.loc["peak_max_stress", "q95_se"] == pytest.approx(
        st["quantiles"]["q95"]["se"], rel=1e-9
    )
    assert rows.loc["exceedance_upper_bound", "k"] == k_up
    assert rows.loc["exceedance_lower_bound", "ci_high"] == pytest.approx(ex.ci[1], rel=1e-9)
    # a resume of the finished run changes nothing, not even the timings
    before = (tmp_path / "c" / "summary.json").read_text()
    run_mc(spec, 16, tmp_path / "c", seed=1, chunk=CHUNK, progress=False, resume=True)
    assert (tmp_path / "c" / "summary.json").read_text() == before


def test_mc_caveat_when_no_sample_stays_valid(uq_small, tmp_path, capsys):
    spec_file = tmp_path / "soft.toml"
    text = uq_small(
        SPEC_CENSOR_BODY.replace("LOW", "800").replace("HIGH", "900"),
        outputs='["peak_max_stress"]',
    )
    spec_file.write_text(text.replace("rtol =", 'peak_window = "valid"\nrtol ='))
    args = ["mc", str(spec_file), "--n", "4", "--chunk", str(CHUNK), "--quiet", "--no-figures"]
    assert main([*args, "--out", str(tmp_path / "r")]) == 0
    text = capsys.readouterr().out
    assert "valid_only n = 0" in text and "caveat" in text
    assert "P(peak_max_stress > strength) >= 0 (lower bound: 4 of 4 peaks censored" in text


@pytest.mark.parametrize(
    "section, line, field",
    [
        ("properties", "E = 7428", "properties.E"),
        ("properties", 'A = {dist = "uniform", low = 1.4, high = "2 in**2"}', "properties.A.low"),
        ("properties", 'E = {dist = "lognormal", median = 9000, gsd = 1.2}', "properties.E.median"),
        ("failure", "strength = 1000", "failure.strength"),
        ("failure", 'strength = {dist = "lognormal", median = 900, gsd = 1.2}', "failure.strength"),
    ],
)
def test_bare_numbers_are_refused_naming_the_field(section, line, field, uq_small):
    other = '\n[properties]\nY0 = {dist = "uniform", low = "1.5 in", high = "2.5 in"}\n'
    body = f"[{section}]\n{line}\n" + (other if section == "failure" else "")
    with pytest.raises(SpecError, match=r"bare number") as e:
        parse_spec(uq_small(body), "bare.toml")
    assert f"bare.toml: {field}" in str(e.value) and ' = "' in str(e.value)  # an example


def test_dimensionless_values_stay_bare_and_errors_show_the_users_unit(uq_small):
    spec = parse_spec(
        uq_small(
            '[forcing]\ngz = 18\n[properties]\nlam_bar = {dist = "uniform", low = 0.25, '
            "high = 0.4}\nzeta_axial = 0.1\n"
        ),
        "ok.toml",
    )
    assert spec.gz == 18 and spec.fixed["zeta_axial"] == 0.1
    line = 'A = {dist = "truncnormal", mean = "1.8 in**2", sd = "-0.18 in**2", low = "1.3 in**2"}'
    with pytest.raises(SpecError, match=r"properties\.A\.sd: got -0\.18 in\*\*2, expected"):
        parse_spec(uq_small(f"[properties]\n{line}\n"), "u.toml")


def test_overflowing_sampling_is_refused_before_the_folder(uq_small, tmp_path, capsys):
    spec_file = tmp_path / "huge.toml"
    spec_file.write_text(
        uq_small('[properties]\nE = {dist = "lognormal", median = "10000 psi", gsd = 1e300}\n')
    )
    out = tmp_path / "never"
    assert main(["mc", str(spec_file), "--n", "4", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "properties.E" in err and "overflows" in err
    assert not out.exists()


def test_shipped_specs_use_the_columns_maximum():
    for path in sorted((REPO / "uq").glob("*.toml")):
        spec = load_spec(path)
        assert spec.failure is not None and spec.failure.output == "peak_max_stress", path
        assert spec.outputs[0] == "peak_max_stress" and "peak_stress_total" in spec.outputs
        assert "column's maximum" in path.read_text() or "whole column" in path.read_text()
