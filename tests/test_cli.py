"""The ``spinejax`` console script: outputs, units, overrides, and one-line errors.

Every solve compiles the model once per process and shape, so the successful runs share one
small configuration (5 ms, 8 axial / 4 bending modes, 51 saved times) and are made once, in
a module-scoped fixture; in-process runs after the first reuse the compiled solve. The error
cases fail before any solve.
"""

from __future__ import annotations

import csv
import importlib.metadata
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.io import loadmat

import spinejax as sj
import spinejax_cli
from spinejax import dri, read_timeseries, run_simulation
from spinejax._cli import main
from spinejax._misc import new_figure
from spinejax._report import plots as report_plots
from spinejax._report import solve_settings

# one xdist worker runs this file: its module fixtures (and caches) are built once
pytestmark = pytest.mark.xdist_group("cli")

FAST = ["--duration-ms", "5", "--n-axial", "8", "--n-bending", "4"]
IN, LBF, PSI = 0.0254, 4.4482216152605, 6894.757293168361


def _sim(out: Path, *extra: str, figures: bool = False) -> int:
    # without the figure unless it is the point (test_simulate_draws_its_figure): drawing
    # response.png costs ~4 s a run and needs the span-wise fields, another program
    return main(["simulate", *FAST, "--out", str(out), *extra, *([] if figures else NO_FIG)])


NO_FIG = ["--no-figures"]


_RUNS: dict = {}


# built once per process (--dist loadfile keeps this file on one worker); its outputs live
# in the session's temporary folder, which stays until the session ends
@pytest.fixture(scope="session")
def runs(tmp_path_factory):
    if not _RUNS:
        _RUNS.update(_build_runs(tmp_path_factory))
    return _RUNS


def _build_runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("cli")
    toml = base / "subject.toml"
    toml.write_text('# overrides\nE = "7428 psi"\nY0 = "0.03 m"\nd = "0.8 in"\n')
    pulse = base / "seat.csv"
    pulse.write_text("t_ms,a_G\n0,0\n2,10\n8,10\n10,0\n")
    out = {"base": base}
    codes = {
        "imperial": _sim(base / "imperial"),
        "si": _sim(base / "si", "--units", "si"),
        "set": _sim(base / "set", "--set", "E=7428psi", "--set", "Y0=1.5in"),
        # the file sets Y0 = 0.03 m; --set, applied last, wins
        "file": _sim(base / "file", "--properties", str(toml), "--set", "Y0=1.5in"),
        "pulsefile": _sim(base / "pulsefile", "--pulse", str(pulse), "--gz", "12"),
        "measured": _sim(base / "measured", "--pulse", str(pulse)),
        "mat": _sim(base / "mat", "--format", "mat"),
    }
    out["codes"] = codes
    props, pulse20 = sj.Properties.paper_1970(), sj.constant(20.0)
    out["api"] = run_simulation(
        props,
        pulse20,
        out_dir=base / "api",
        options=sj.SolveOptions(duration="5 ms", n_axial=8, n_bending=4, n_save=51),
        figures=False,
    )
    return out


def _summary(d: Path) -> dict:
    return json.loads((d / "summary.json").read_text())


def test_all_runs_succeed(runs):
    assert runs["codes"] == {k: 0 for k in runs["codes"]}
    for name in ("imperial", "si", "set", "file", "pulsefile", "measured", "mat"):
        d = runs["base"] / name
        assert sorted(p.name for p in d.iterdir()) == [
            "summary.json",
            "timeseries.csv",
        ] + (["timeseries.mat"] if name == "mat" else [])
        assert sorted(_summary(d)["files"]) == sorted(p.name for p in d.iterdir())
        assert _summary(d)["schema_version"] == sj.SCHEMA_VERSION  # every JSON's first key
    # no staging folders left beside the outputs
    assert not [p for p in runs["base"].iterdir() if ".partial-" in p.name or ".old-" in p.name]


@pytest.mark.verification  # the figure (~4 s a save) and the span-wise fields' program
def test_simulate_draws_its_figure(runs, tmp_path):
    # The default run draws response.png beside the files, from a solve that also returns
    # the span-wise fields: the same numbers as the run without the figure.
    out = tmp_path / "fig"
    assert _sim(out, figures=True) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "response.png",
        "summary.json",
        "timeseries.csv",
    ]
    assert (out / "response.png").stat().st_size > 10_000
    assert _summary(out)["files"] == ["timeseries.csv", "summary.json", "response.png"]
    a = read_timeseries(out / "timeseries.csv")
    b = read_timeseries(runs["base"] / "imperial" / "timeseries.csv")
    assert list(a) == list(b)
    for k in a:
        np.testing.assert_allclose(a[k], b[k], rtol=1e-12, atol=1e-12, err_msg=k)


@pytest.mark.verification  # a fresh interpreter: JAX imported, the solve traced and compiled
def test_console_script_entry_point_and_subprocess(runs, tmp_path):
    eps = importlib.metadata.entry_points(group="console_scripts")
    (ep,) = [e for e in eps if e.name == "spinejax"]
    assert ep.value == "spinejax_cli:main"
    script = Path(sys.executable).with_name("spinejax")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "spinejax_cli"]
    out = tmp_path / "sub"
    cache = tmp_path / "cache"
    env = {k: v for k, v in os.environ.items() if k not in ("SPINEJAX_NO_CACHE", "EQX_ON_ERROR")}
    proc = subprocess.run(
        [*cmd, "simulate", *FAST, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(env, SPINEJAX_CACHE_DIR=str(cache)),
    )
    assert proc.returncode == 0, proc.stderr
    assert "mid-span deflection" in proc.stdout and "DRI" in proc.stdout
    # the solve and the DRI programs went into the persistent compilation cache (JAX skips
    # any program with a host callback, which equinox's runtime checks are unless the CLI
    # process turns them into NaN), and their traced programs into cache/programs
    # (spinejax._solve.programs): the next run loads both instead of tracing and compiling
    stored = sorted(p.name.split("-")[0] for p in (cache / "programs").iterdir())
    assert stored == ["dri", "solve"], stored
    compiled = [p for p in cache.iterdir() if p.name.startswith("jit_")]
    assert len(compiled) >= 2, compiled
    # the separate process gives the same numbers as the in-process run
    a = read_timeseries(out / "timeseries.csv")
    b = read_timeseries(runs["base"] / "imperial" / "timeseries.csv")
    assert list(a) == list(b)
    for k in a:
        np.testing.assert_allclose(a[k], b[k], rtol=1e-10, atol=1e-12, err_msg=k)
    # a refused input exits 2 with its message, also while the DRI's program compiles in
    # its thread (a fresh cache: it is compiling when the solve refuses the input); an
    # interpreter that left with the thread inside XLA aborted with 134 ("terminate called")
    proc = subprocess.run(
        [*cmd, "simulate", *FAST, "--material", "sls", "--out", str(tmp_path / "bad")],
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(env, SPINEJAX_CACHE_DIR=str(tmp_path / "cache2")),
    )
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "sls_tau: got 0 s, expected a positive value with material='sls'" in proc.stderr
    assert "terminate" not in proc.stderr and not (tmp_path / "bad").exists()


def test_help_is_complete(capsys):
    assert main(["simulate", "--help"]) == 0
    text = capsys.readouterr().out
    for opt in (
        "--preset",
        "--gz",
        "--pulse",
        "--duration-ms",
        "--supports",
        "--n-axial",
        "--n-bending",
        "--rtol",
        "--set",
        "--properties",
        "--units",
        "--out",
        "examples:",
    ):
        assert opt in text
    assert main(["paper", "--help"]) == 0
    assert "examples:" in capsys.readouterr().out
    assert main(["--help"]) == 0


def test_timeseries_columns(runs):
    resp, _ = runs["api"]
    for units in ("imperial", "si"):
        d = runs["base"] / units
        with open(d / "timeseries.csv", newline="") as fh:
            header = next(csv.reader(fh))
        assert header == list(resp.columns(units)) + ["valid", "within_limits"]
        assert header[0] == "t_ms"
        data = read_timeseries(d / "timeseries.csv")
        assert set(np.unique(data["valid"])) <= {0.0, 1.0}
        # saved every 0.1 ms (--save-every-ms), the paper's 40 ms in 400 steps
        assert len(data["t_ms"]) == 51 and data["t_ms"][-1] == pytest.approx(5.0)
    assert "midspan_deflection_in" in header or "midspan_deflection_m" in header


def test_imperial_and_si_scale_consistently(runs):
    imp = read_timeseries(runs["base"] / "imperial" / "timeseries.csv")
    si = read_timeseries(runs["base"] / "si" / "timeseries.csv")
    np.testing.assert_array_equal(imp["t_ms"], si["t_ms"])
    np.testing.assert_allclose(
        imp["midspan_deflection_in"] * IN, si["midspan_deflection_m"], rtol=1e-12, atol=1e-15
    )
    np.testing.assert_allclose(
        imp["axial_shortening_in"] * IN, si["axial_shortening_m"], rtol=1e-12
    )
    np.testing.assert_allclose(imp["base_force_lbf"] * LBF, si["base_force_N"], rtol=1e-12)
    np.testing.assert_allclose(
        imp["head_force_lbf"] * LBF, si["head_force_N"], rtol=1e-12, atol=1e-9
    )
    np.testing.assert_allclose(
        imp["midspan_stress_total_psi"] * PSI, si["midspan_stress_total_Pa"], rtol=1e-12, atol=1e-9
    )
    np.testing.assert_allclose(
        imp["midspan_moment_lbf_in"] * LBF * IN, si["midspan_moment_N_m"], rtol=1e-12, atol=1e-12
    )
    np.testing.assert_array_equal(imp["max_slope_rad"], si["max_slope_rad"])
    np.testing.assert_array_equal(imp["valid"], si["valid"])
    # the summaries agree too, in SI, and display their own units
    s_imp, s_si = _summary(runs["base"] / "imperial"), _summary(runs["base"] / "si")
    assert s_imp["peaks"]["base_force_max"]["unit"] == "lbf"
    assert s_si["peaks"]["base_force_max"]["unit"] == "N"
    assert s_imp["peaks"]["base_force_max"]["value_si"] == pytest.approx(
        s_si["peaks"]["base_force_max"]["value"], rel=1e-12
    )
    assert s_imp["properties"]["display"]["E"] == {"value": pytest.approx(10_000), "unit": "psi"}
    assert s_si["properties"]["display"]["E"]["unit"] == "Pa"


def test_summary_contents(runs):
    s = _summary(runs["base"] / "imperial")
    assert s["spinejax_version"] == sj.__version__
    assert s["units"] == "imperial"
    for key in ("settings", "properties", "peaks", "bending_share", "validity", "dri", "channels"):
        assert key in s
    for key in (
        "midspan_deflection_max",
        "base_force_max",
        "base_force_min",
        "head_force_max",
        "head_force_min",
        "midspan_stress_total_max",
    ):
        assert {"value", "unit", "value_si", "unit_si", "t_ms", "outside_theory"} <= set(
            s["peaks"][key]
        )
    assert set(s["channels"]) == set(sj.CHANNELS)
    for key in ("at_end", "at_peak_total_stress"):
        e = s["bending_share"][key]
        mag = abs(e["axial"]) + abs(e["bending"])
        assert e["share"] == pytest.approx(abs(e["bending"]) / mag)
    assert s["bending_share"]["at_end"]["t_ms"] == pytest.approx(5.0)
    v = s["validity"]
    assert v["slope_limit_rad"] == 0.5
    for key in ("first_invalid_t_ms", "first_slope_exceeded_t_ms", "first_strain_exceeded_t_ms"):
        assert v[key] is None or 0 <= v[key] <= 5.0
    assert v["valid_throughout"] == (v["first_invalid_t_ms"] is None)
    assert s["dri"]["value"] == pytest.approx(float(dri(sj.constant(20.0))[0]), rel=1e-12)
    assert s["dri"]["value"] == pytest.approx(
        20 * (1 + math.exp(-0.224 * math.pi / math.sqrt(1 - 0.224**2))), rel=1e-6
    )
    st = s["settings"]
    assert (st["preset"], st["pulse"], st["gz"], st["duration_ms"]) == (
        "paper-1970",
        "constant",
        20.0,
        5.0,
    )
    assert (st["supports"], st["n_axial"], st["n_bending"], st["rtol"]) == ("pinned", 8, 4, 1e-8)
    si = s["properties"]["si"]
    assert si == pytest.approx({**sj.Properties.paper_1970().as_dict(), "mu": si["mu"]})
    assert set(s["properties"]["display"]) == set(sj.PROPERTY_FIELDS) | {"mu"}


def test_cli_equals_python_api(runs):
    resp, summary = runs["api"]
    cli = read_timeseries(runs["base"] / "imperial" / "timeseries.csv")
    api = read_timeseries(runs["base"] / "api" / "timeseries.csv")
    direct = sj.simulate(
        sj.Properties.paper_1970(),
        sj.constant(20.0),
        duration="5 ms",
        n_axial=8,
        n_bending=4,
        n_save=51,
    ).columns("imperial")
    for k, v in direct.items():
        np.testing.assert_array_equal(cli[k], api[k], err_msg=k)
        np.testing.assert_allclose(cli[k], v, rtol=1e-12, atol=1e-12, err_msg=k)
    s = _summary(runs["base"] / "imperial")
    assert s["peaks"] == summary["peaks"]
    assert s["channels"] == summary["channels"]
    assert s["dri"] == summary["dri"]


def test_set_overrides(runs):
    s = _summary(runs["base"] / "set")
    assert s["properties"]["si"]["E"] == pytest.approx(7428 * PSI, rel=1e-12)
    assert s["properties"]["si"]["Y0"] == pytest.approx(1.5 * IN, rel=1e-12)
    assert s["properties"]["display"]["Y0"]["value"] == pytest.approx(1.5)
    assert s["settings"]["overrides_set"] == {"E": "7428psi", "Y0": "1.5in"}
    # the other properties keep the preset's values, and the response changes
    assert s["properties"]["si"]["L"] == pytest.approx(18 * IN)
    base = _summary(runs["base"] / "imperial")
    assert s["peaks"]["base_force_max"]["value"] != base["peaks"]["base_force_max"]["value"]


def test_properties_file_then_set(runs):
    s = _summary(runs["base"] / "file")
    si = s["properties"]["si"]
    assert si["E"] == pytest.approx(7428 * PSI, rel=1e-12)  # from the file, with its unit
    assert si["d"] == pytest.approx(0.8 * IN, rel=1e-12)  # from the file
    assert si["Y0"] == pytest.approx(1.5 * IN, rel=1e-12)  # --set beats the file's 0.03 m
    assert si["r"] == pytest.approx(0.527 * IN)  # the preset
    assert s["settings"]["overrides_file"]["Y0"] == "0.03 m"


def test_pulse_file_run(runs):
    s = _summary(runs["base"] / "pulsefile")
    assert s["settings"]["gz"] == pytest.approx(12.0)
    assert "seat.csv" in s["settings"]["pulse"]
    # the file's shape scaled to 12 G: a 10 ms pulse, so its DRI is finite and below a step's
    assert 0 < s["dri"]["value"] < 12 * 1.49
    p = s["pulse"]
    assert p["scaled"] is True and p["kind"] == "Tabulated"
    assert (p["peak_G"], p["measured_peak_G"], p["scaled_to_G"]) == pytest.approx((12, 10, 12))
    # the table ends at 10 ms; the 5 ms run sees its rise to 12 G (from 2 ms on)
    ts = read_timeseries(runs["base"] / "pulsefile" / "timeseries.csv")
    assert ts["base_accel_g"].max() == pytest.approx(12.0, rel=1e-12)


def test_pulse_file_runs_at_its_own_amplitude_without_gz(runs):
    # The regression a review found (a measured pulse silently rescaled to the default 20 G):
    # without --gz a pulse file runs at its own peak, through the CLI, to the CSV's digits.
    s = _summary(runs["base"] / "measured")
    p = s["pulse"]
    assert p["scaled"] is False and p["scaled_to_G"] is None
    assert p["peak_G"] == pytest.approx(10.0) and s["settings"]["gz_requested"] is None
    assert p["table_ms"] == [0.0, 10.0] and "0 after the table" in p["after_table"]
    ts = read_timeseries(runs["base"] / "measured" / "timeseries.csv")
    # the table: 0 at 0 ms, 10 G from 2 ms (linear between), as measured
    np.testing.assert_allclose(ts["base_accel_g"], np.clip(ts["t_ms"] / 2, 0, 1) * 10, rtol=1e-12)


def test_column_peaks_have_time_and_location(runs):
    s = _summary(runs["base"] / "imperial")
    length_in = s["properties"]["display"]["L"]["value"]
    ts = read_timeseries(runs["base"] / "imperial" / "timeseries.csv")
    for key, col in (
        ("max_stress_max", "max_stress"),
        ("max_stress_anterior_max", "max_stress_anterior"),
        ("max_stress_posterior_max", "max_stress_posterior"),
        ("max_tensile_stress_max", "max_tensile_stress"),
    ):
        e = s["peaks"][key]
        assert e["unit"] == "psi" and e["x_unit"] == "in" and e["x_from"] == "base"
        assert 0.0 <= e["x"] <= length_in
        assert e["x_si"] == pytest.approx(e["x"] * IN, rel=1e-12)
        i = int(np.argmax(ts[col + "_psi"]))
        # the peak is the column's own maximum, at its saved time and place (CSV: repr floats)
        assert e["value"] == ts[col + "_psi"][i] and e["t_ms"] == pytest.approx(ts["t_ms"][i])
        assert e["x"] == pytest.approx(ts[col + "_x_in"][i], rel=1e-12)
    # the headline is the column's maximum, not mid-span, and at least the mid-span value
    h = s["headline"]
    assert h["key"] == "max_stress_max" and "over the column" in h["what"]
    assert h["value"] == s["peaks"]["max_stress_max"]["value"]
    assert h["value"] >= s["peaks"]["midspan_stress_total_max"]["value"] * (1 - 1e-9)
    table = sj.format_peaks(s)
    assert "model: elastic column, rigid seat" in table.splitlines()[1]
    assert "over the column" in table.splitlines()[2] and "x [in]" in table


def test_peak_past_the_validity_exit_is_flagged(runs):
    # the 5 ms run stays valid; declare it outside the theory from saved time 38 on (a slope
    # past the limit) and the peaks reached later must be flagged, with the in-theory peak
    resp, _ = runs["api"]
    slope = np.asarray(resp.max_slope).copy()
    slope[38:] = 2 * sj.SLOPE_LIMIT
    cut = eqx.tree_at(lambda r: r.max_slope, resp, jnp.asarray(slope))
    assert int(np.argmax(~np.asarray(cut.valid))) == 38
    plain = _summary(runs["base"] / "api")
    s = sj.summarize_run(
        cut, sj.Properties.paper_1970(), sj.constant(20.0), settings=plain["settings"]
    )
    e = s["peaks"]["max_stress_max"]
    v = np.asarray(resp.max_stress) / PSI
    assert int(np.argmax(v)) >= 38  # rising to the end of the run
    assert e["outside_theory"] is True
    inside = e["in_theory"]
    j = int(np.argmax(v[:38]))
    assert inside["value"] == pytest.approx(v[j], rel=1e-12)
    assert inside["t_ms"] == pytest.approx(float(resp.t[j]) * 1e3, rel=1e-12)
    assert inside["x"] == pytest.approx(float(resp.max_stress_x[j]) / IN, rel=1e-12)
    assert e["value"] > inside["value"]
    rows = sj.format_peaks(s).splitlines()
    line = next(ln for ln in rows if "over the column, max" in ln)
    assert "outside the theory" in line and f"{inside['value']:.4g}" in line
    # the unmodified run: nothing flagged
    assert not any(p["outside_theory"] for p in plain["peaks"].values())


def test_format_mat_round_trips(runs):
    d = runs["base"] / "mat"
    m = loadmat(d / "timeseries.mat")
    ts = read_timeseries(d / "timeseries.csv")
    for k, v in ts.items():
        np.testing.assert_array_equal(m[k].ravel(), v, err_msg=k)
    s = _summary(d)
    summ = m["summary"][0, 0]
    assert (
        float(summ["peaks_max_stress_max_value"].ravel()[0])
        == s["peaks"]["max_stress_max"]["value"]
    )
    assert float(summ["dri_value"].ravel()[0]) == s["dri"]["value"]
    assert "timeseries.mat" in s["files"] and "timeseries.mat" in sj.OUTPUT_FILES


def test_no_tension_minimum_for_the_constant_pulse(runs):
    s = _summary(runs["base"] / "imperial")
    e = s["peaks"]["base_force_min"]
    ts = read_timeseries(runs["base"] / "imperial" / "timeseries.csv")
    # the CSV's minimum is the truncation residual at t = 0 (the exact force there is 0)
    residual = abs(ts["base_force_lbf"][0])
    assert ts["base_force_lbf"].min() >= -2 * residual - 1e-9
    assert e["tension"] is False and e["value"] is None and "no tension" in e["note"]
    assert "no tension" in sj.format_peaks(s)


def test_clamped_euler_load_is_four_times_pinned(runs):
    resp, _ = runs["api"]
    props = sj.Properties.paper_1970()
    euler = {}
    for supports in ("pinned", "clamped"):
        settings = solve_settings(sj.SolveOptions(supports=supports))
        s = sj.summarize_run(resp, props, sj.constant(20.0), settings=settings, with_dri=False)
        euler[supports] = s["properties"]["derived"]["euler_load"]
    assert euler["pinned"]["value_si"] == pytest.approx(
        math.pi**2 * float(props.EI) / float(props.L) ** 2, rel=1e-12
    )
    assert euler["clamped"]["value_si"] == pytest.approx(4 * euler["pinned"]["value_si"], rel=1e-12)
    assert "clamped" in euler["clamped"]["note"]


def test_huge_mode_counts_are_refused(tmp_path, capsys):
    assert main(["simulate", "--n-bending", "10000", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--n-bending" in err and "256" in err and "10000" in err
    with pytest.raises(sj.OptionError, match=r"n_bending: got 10000, expected at most 256"):
        sj.SolveOptions(n_bending=10000)
    with pytest.raises(sj.OptionError, match="n_axial"):
        sj.SolveOptions(n_axial=257)
    assert not (tmp_path / "o").exists()


@pytest.mark.verification  # draws the figure
def test_paper_fig4_plots_the_anterior_fibre(runs, monkeypatch, tmp_path):
    resp, _ = runs["api"]
    made = []

    def spy(*args):
        fig, ax = new_figure(*args)
        made.append(ax)
        return fig, ax

    monkeypatch.setattr(report_plots, "new_figure", spy)
    sj.plot_fig4({20.0: resp}, tmp_path / "fig4.png")
    line = made[0][0, 0].lines[0]
    assert "anterior" in line.get_label()
    np.testing.assert_allclose(
        line.get_ydata(), np.asarray(resp.midspan_stress_anterior) / PSI, rtol=1e-12
    )
    # not the either-fibre total (they differ where the posterior fibre is the more compressed)
    assert not np.allclose(resp.midspan_stress_anterior, resp.midspan_stress_total)


@pytest.mark.verification  # Figs. 2-4: eight 40 ms solves and three figures
def test_paper_command(tmp_path):
    d = tmp_path / "paper"
    assert main(["paper", "--out", str(d), "--n-axial", "8", "--n-bending", "4"]) == 0
    names = {p.name for p in d.iterdir()}
    assert {
        "fig2_midspan_deflection.png",
        "fig3_axial_force.png",
        "fig4_fibre_stress.png",
        "paper_summary.json",
    } <= names
    s = json.loads((d / "paper_summary.json").read_text())
    assert next(iter(s)) == "schema_version" and s["schema_version"] == sj.SCHEMA_VERSION
    assert set(s["levels"]) == {"10G", "20G"}
    assert s["checks"]["wave_speed_ft_s"] == pytest.approx(116.19, abs=0.01)
    assert s["checks"]["lumped_axial_frequency_Hz"] == pytest.approx(13.53, abs=0.01)
    for lv in s["levels"].values():
        assert lv["bending_share"]["at_end"]["t_ms"] == pytest.approx(40.0)
        assert lv["base_force_max"]["ratio_curved_to_straight"] > 0


def test_rerun_replaces_previous_output(runs, tmp_path):
    out = tmp_path / "again"
    assert _sim(out) == 0
    first = (out / "timeseries.csv").read_text()
    assert _sim(out, "--units", "si") == 0
    assert (out / "timeseries.csv").read_text() != first
    assert _summary(out)["units"] == "si"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["again"]


# ---- bad inputs: one line on stderr, nonzero status, nothing written ------------------------


def _bad_files(tmp: Path) -> dict[str, Path]:
    files = {
        "empty.csv": "",
        "nonnum.csv": "t_ms,a_G\n0,0\n1,abc\n2,0\n",
        "nonmono.csv": "t_ms,a_G\n0,0\n2,5\n1,5\n3,0\n",
        "unitcol.csv": "t_ms,a_g\n0,0\n1,5\n2,0\n",
        "bad.toml": "E = 7428 psi\n",
        "unknown.toml": 'stiffness = "1 psi"\n',
        "noun.toml": 'E = "10 furlongs"\n',
    }
    out = {}
    for name, text in files.items():
        (tmp / name).write_text(text)
        out[name] = tmp / name
    (tmp / "afile").write_text("not a folder\n")
    return out


BAD = [
    (["simulate", "--bogus"], 2, "--bogus"),
    (["simulate", "--preset", "paper-2020"], 2, "paper-2020"),
    (["simulate", "--set", "E7428psi"], 2, "NAME=VALUE"),
    (["simulate", "--set", "stiffness=3psi"], 2, "unknown property 'stiffness'"),
    (["simulate", "--set", "E=7428psx"], 2, "psx"),
    (["simulate", "--set", "E=7428"], 2, "needs a unit"),
    (["simulate", "--set", "L=3psi"], 2, "expected length"),
    (["simulate", "--set", "Y0=20in"], 2, "Y0"),
    (["simulate", "--gz", "0"], 2, "--gz"),
    (["simulate", "--duration-ms", "-5"], 2, "--duration-ms"),
    (["simulate", "--units", "cgs"], 2, "--units"),
    (["simulate", "--pulse", "{tmp}/missing.csv"], 2, "does not exist"),
    (["simulate", "--pulse", "{tmp}/empty.csv"], 2, "empty.csv"),
    (["simulate", "--pulse", "{tmp}/nonnum.csv"], 2, "non-numeric"),
    (["simulate", "--pulse", "{tmp}/nonmono.csv"], 2, "strictly increasing"),
    (["simulate", "--pulse", "{tmp}/unitcol.csv"], 2, "no acceleration column"),
    (["simulate", "--pulse", "sawtooth:3"], 2, "unknown pulse"),
    (["simulate", "--properties", "{tmp}/missing.toml"], 2, "does not exist"),
    (["simulate", "--properties", "{tmp}/bad.toml"], 2, "invalid TOML"),
    (["simulate", "--properties", "{tmp}/unknown.toml"], 2, "unknown property 'stiffness'"),
    (["simulate", "--properties", "{tmp}/noun.toml"], 2, "furlongs"),
    (["paper", "--n-axial", "0"], 2, "--n-axial"),
    (["simulate", "--n-bending", "10000"], 2, "--n-bending"),
    ([], 2, "choose a command"),
]


@pytest.mark.parametrize("argv, code, needle", BAD, ids=[" ".join(a[0]) or "none" for a in BAD])
def test_bad_input_is_one_line_and_writes_nothing(argv, code, needle, tmp_path, capsys):
    _bad_files(tmp_path)
    out = tmp_path / "out"
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    rc = main([*argv, *(["--out", str(out)] if argv else [])])
    err = capsys.readouterr().err
    assert rc == code
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("spinejax") and ": error: " in lines[0]
    assert needle in lines[0]
    assert "Traceback" not in err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


def test_unwritable_out(tmp_path, capsys, monkeypatch):
    # under a regular file: no folder can be made there, even as root
    (tmp_path / "afile").write_text("x")
    out = tmp_path / "afile" / "run"
    assert _sim(out) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0] and "cannot create" in err[0]
    assert (tmp_path / "afile").read_text() == "x"
    # an existing file as --out
    assert _sim(tmp_path / "afile") == 1
    assert "not a folder" in capsys.readouterr().err
    # a folder of someone else's files is not overwritten
    other = tmp_path / "notes"
    other.mkdir()
    (other / "mine.txt").write_text("keep")
    assert _sim(other) == 1
    err = capsys.readouterr().err
    assert "did not write" in err and "mine.txt" in err
    assert sorted(p.name for p in other.iterdir()) == ["mine.txt"]
    # the current folder (or one above it) is never swapped out
    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.chdir(empty)
    assert _sim(Path(".")) == 1
    assert "current folder" in capsys.readouterr().err
    assert list(empty.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "empty", "notes"]


def test_failure_while_writing_leaves_nothing(runs, tmp_path, capsys, monkeypatch):
    def broken(path, data):
        raise OSError(28, "No space left on device", str(path))

    # the name run_simulation looks up (spinejax._report.single imports it from _misc)
    monkeypatch.setattr("spinejax._report.single.write_json", broken)
    out = tmp_path / "deep" / "run"
    assert _sim(out) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "No space left on device" in err[0]
    assert list(tmp_path.iterdir()) == []  # neither the folder nor the parents made for it


# ---- the process environment: set by the console script's launcher, never by the import ----


def test_configure_environment_sets_the_cli_defaults():
    env: dict[str, str] = {}
    spinejax_cli.configure_environment(env)
    assert env["EQX_ON_ERROR"] == "nan"
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert env["XLA_FLAGS"] == f"--xla_force_host_platform_device_count={n}"


def test_configure_environment_keeps_what_the_user_set():
    env = {"EQX_ON_ERROR": "raise", "XLA_FLAGS": "--xla_force_host_platform_device_count=3"}
    spinejax_cli.configure_environment(env)
    assert env == {"EQX_ON_ERROR": "raise", "XLA_FLAGS": "--xla_force_host_platform_device_count=3"}
    # other XLA flags of the user's stay, the device count is added after them
    env = {"XLA_FLAGS": "--xla_cpu_enable_fast_math=false"}
    spinejax_cli.configure_environment(env)
    flags = env["XLA_FLAGS"].split()
    assert flags[0] == "--xla_cpu_enable_fast_math=false"
    assert flags[1].startswith("--xla_force_host_platform_device_count=")


def test_configure_environment_picks_the_compile_flags_by_command():
    # The first run of a command compiles its programs: the single solves of simulate and
    # paper at LLVM -O0 (a quarter of the compile, ~1.6x the run time of tens of ms), the
    # long-running commands without LLVM's expensive passes (half the compile, the same run
    # time); a user's own compiler settings win, and no command (the API) adds nothing.
    assert spinejax_cli.command_of(["--debug", "fit", "c.toml", "--out", "o"]) == "fit"
    assert spinejax_cli.command_of(["--help"]) is None
    for command, flag in (
        ("simulate", "--xla_backend_optimization_level=0"),
        ("paper", "--xla_backend_optimization_level=0"),
        ("fit", "--xla_llvm_disable_expensive_passes=true"),
        ("mc", "--xla_llvm_disable_expensive_passes=true"),
    ):
        env: dict[str, str] = {}
        spinejax_cli.configure_environment(env, command=command)
        flags = env["XLA_FLAGS"].split()
        assert flag in flags and "--xla_cpu_use_fusion_emitters=false" in flags, command
    env = {"XLA_FLAGS": "--xla_backend_optimization_level=3"}
    spinejax_cli.configure_environment(env, command="simulate")
    assert env["XLA_FLAGS"].split()[0] == "--xla_backend_optimization_level=3"
    assert not any("fusion_emitters" in f for f in env["XLA_FLAGS"].split())


def test_import_spinejax_leaves_the_environment_alone():
    env = {k: v for k, v in os.environ.items() if k not in ("EQX_ON_ERROR", "XLA_FLAGS")}
    code = (
        "import os, sys, spinejax\n"
        "print(os.environ.get('EQX_ON_ERROR'), os.environ.get('XLA_FLAGS'))\n"
        "print('spinejax_cli' in sys.modules)"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["None", "None", "False"]


# ---- exit statuses: only bad input is 2; anything unexpected is an internal error -----------


def _raise(exc: BaseException):
    def run(args):
        raise exc

    return run


@pytest.mark.parametrize(
    "exc, code",
    [
        (sj.SpinejaxInputError("E: got -1 Pa, expected a positive modulus"), 2),
        (sj.PropertyError("Y0: got 1 m, expected below the slope limit"), 2),
        (sj.OptionError("n_axial: got 0, expected an integer >= 1"), 2),
        (sj.SolveError("step limit reached"), 1),
    ],
    ids=["SpinejaxInputError", "PropertyError", "OptionError", "SolveError"],
)
def test_error_classes_map_to_exit_statuses(exc, code, monkeypatch, capsys):
    monkeypatch.setattr("spinejax._cli.simulate.run", _raise(exc))
    assert main(["simulate"]) == code
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("spinejax simulate: error: ") and str(exc) in lines[0]
    assert "internal error" not in err and "Traceback" not in err


@pytest.mark.parametrize(
    "exc",
    [ZeroDivisionError("division by zero"), ValueError("a bare ValueError"), KeyError("k")],
    ids=["ZeroDivisionError", "ValueError", "KeyError"],
)
def test_internal_error_exits_70_with_a_traceback_file(exc, monkeypatch, capsys, tmp_path):
    monkeypatch.setattr("spinejax._cli.simulate.run", _raise(exc))
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    assert main(["simulate"]) == 70
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("spinejax simulate: error: internal error")
    assert type(exc).__name__ in lines[0] and "--debug" in lines[0]
    assert "Traceback" not in err
    (tb,) = tmp_path.glob("spinejax-traceback-*.txt")
    assert str(tb) in lines[0]
    text = tb.read_text()
    assert text.startswith("Traceback") and type(exc).__name__ in text
    assert "in run" in text  # the frame that raised


@pytest.mark.parametrize(
    "argv", [["--debug", "simulate"], ["simulate", "--debug"]], ids=["before", "after"]
)
def test_debug_prints_the_traceback(argv, monkeypatch, capsys, tmp_path):
    monkeypatch.setattr("spinejax._cli.simulate.run", _raise(ZeroDivisionError("boom")))
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    assert main(argv) == 70
    err = capsys.readouterr().err
    assert err.startswith("Traceback (most recent call last):")
    assert "ZeroDivisionError: boom" in err
    last = err.strip().splitlines()[-1]
    assert "internal error" in last and "traceback is above" in last
    assert list(tmp_path.iterdir()) == []  # no file when it is printed


def test_in_theory_force_minimum_follows_the_same_tension_rule():
    # A base force that starts at its truncation residual (0.4 at t = 0, exact value 0),
    # leaves the theory at the 4th save and only then dips to real tension (-50): the whole
    # run's minimum is tension, the in-theory minimum (-0.3, within 2 x the residual) is not.
    from types import SimpleNamespace

    from spinejax._report.peaks import peak_entry, tension_check

    resp = SimpleNamespace(
        t=np.linspace(0.0, 0.004, 5),
        valid=np.array([True, True, True, False, False]),
        base_force=np.array([0.4, 900.0, -0.3, 500.0, -50.0]),
    )
    e = tension_check(peak_entry(resp, "base_force", "min", None, "si"), resp, "base_force")
    assert e["tension"] is True and e["value_si"] == -50.0 and e["outside_theory"]
    inside = e["in_theory"]
    assert inside["tension"] is False and inside["value"] is None and "no tension" in inside["note"]
