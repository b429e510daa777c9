"""What a run reports, so that a user who follows the README and ``--help`` cannot report a
wrong peak without being told (issue 25): a run covers its pulse, a peak at the end of its
window is a bound, one definition of validity (the exact kinematics' included), the seat
cushion's stroke and its own peaks, the model named in every header, and the smaller
records (the command line, round-off that is not tension, one-line warnings).

The solves are the small shared configuration of tests/helpers.py (``SHORT``: 10 ms, 5 / 3
modes, 6 saved times); the validity rules are checked on responses whose slope, strain or
cushion channels are replaced by known histories, where the answer is known exactly.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from types import SimpleNamespace

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import SHORT

import spinejax as sj
from spinejax._cli import main
from spinejax._cli.common import save_count
from spinejax._report.peaks import peak_entry, pulse_name, tension_check
from spinejax._report.single import format_peaks

# the CLI runs of this file: SHORT's shape (5 / 3 modes, 6 saved times) with the figure's
# span-wise fields, so they share one compiled solve
CLI_SHAPE = ["--n-axial", "5", "--n-bending", "3"]


@pytest.fixture(scope="module")
def short(paper):
    """The paper's column under a constant 20 G for 10 ms (the fibre stresses still rise
    at 10 ms: the bow grows), solved once."""
    return sj.simulate(paper, sj.constant(20.0), options=SHORT)


def _with(resp, **channels):
    """``resp`` with some channels replaced by known histories (arrays of shape (T,))."""
    names = list(channels)
    return eqx.tree_at(
        lambda r: [getattr(r, n) for n in names],
        resp,
        [jnp.asarray(channels[n], jnp.float64) for n in names],
    )


def _write_pulse(path, t_ms, a_g, header=("t_ms", "a_G")):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(zip(t_ms, a_g, strict=True))
    return path


# ---- one definition of validity --------------------------------------------------------


def test_valid_ends_at_the_first_exit_and_stays_ended(short):
    # A slope history that leaves the limit at the third saved time and comes back under it
    # at the fifth: within_limits is pointwise (1 1 0 0 1 1), valid is the theory's (1 1 0 0
    # 0 0): what follows an invalid state is not the theory's prediction.
    slope = np.array([0.3, 0.4, 0.6, 0.7, 0.4, 0.3])
    r = _with(short, max_slope=slope)
    np.testing.assert_array_equal(np.asarray(r.within_limits), [1, 1, 0, 0, 1, 1])
    np.testing.assert_array_equal(np.asarray(r.valid), [1, 1, 0, 0, 0, 0])
    # the same definition in every writer and reader: the CSV's valid column, the summary's
    # in-theory peaks, the Monte Carlo's valid-throughout flag
    stress = np.array([0.0, 1.0, 2.0, 3.0, 9.0, 4.0]) * 1e6  # peaks after the exit
    r = _with(r, max_stress=stress)
    e = peak_entry(r, "max_stress", "max", "max_stress_x", "si")
    assert e["outside_theory"] and e["value_si"] == 9e6
    assert e["in_theory"]["value_si"] == 1e6  # not 9e6: the return under the limit is not valid
    flags = sj.summarize_run(r, sj.Properties.paper_1970(), sj.constant(20.0))["validity"]
    assert flags["first_invalid_t_ms"] == pytest.approx(4.0)
    assert flags["last_valid_t_ms"] == pytest.approx(2.0)
    assert not flags["valid_throughout"]
    from spinejax._uq.engine import peak_outputs

    assert not bool(peak_outputs(r, "full")["valid"])


def test_timeseries_valid_column_is_the_summary_s_validity(short, tmp_path):
    slope = np.array([0.3, 0.4, 0.6, 0.7, 0.4, 0.3])
    stress = np.array([0.0, 1.0, 2.0, 3.0, 9.0, 4.0]) * 1e6
    r = _with(short, max_slope=slope, max_stress=stress)
    sj.write_timeseries(tmp_path / "ts.csv", r, "si")
    d = sj.read_timeseries(tmp_path / "ts.csv")
    np.testing.assert_array_equal(d["valid"], [1, 1, 0, 0, 0, 0])
    np.testing.assert_array_equal(d["within_limits"], [1, 1, 0, 0, 1, 1])
    # filtering the CSV by valid == 1 gives the summary's in-theory peak (in Pa)
    inside = d["max_stress_Pa"][d["valid"] == 1].max()
    assert (
        inside == peak_entry(r, "max_stress", "max", "max_stress_x", "si")["in_theory"]["value_si"]
    )


def test_exact_kinematics_is_valid_up_to_a_quarter_turn(short):
    # The exact chain has no slope expansion, but past |theta| = pi/2 somewhere the column
    # folds back towards the seat (no self- or seat contact in the model): its validity ends
    # there. The moderate model's limit is 0.5 rad.
    r = dataclasses.replace(short, kinematics="exact")
    assert r.slope_limit == sj.FOLD_LIMIT == pytest.approx(math.pi / 2)
    slope = np.array([0.4, 0.9, 1.5, 1.6, 3.14, 1.0])
    r = _with(r, max_slope=slope)
    np.testing.assert_array_equal(np.asarray(r.valid), [1, 1, 1, 0, 0, 0])
    s = sj.summarize_run(r, sj.Properties.paper_1970(), sj.constant(20.0))
    v = s["validity"]
    assert v["slope_limit_rad"] == pytest.approx(math.pi / 2)
    assert v["slope_measure"] == "|theta|"
    assert v["first_slope_exceeded_t_ms"] == pytest.approx(6.0)
    # a folded column (3.14 rad) is outside the theory, and so is every peak it reaches
    assert s["peaks"]["max_slope_max"]["outside_theory"]
    assert s["peaks"]["max_slope_max"]["in_theory"]["value_si"] == pytest.approx(1.5)
    assert "|theta| > 1.571 rad at 6.00 ms" in format_peaks({**s, "settings": _settings()})


def _settings(**kw):
    return {
        "preset": "paper-1970",
        "pulse": "constant",
        "gz": 20.0,
        "duration_ms": 10.0,
        "supports": "pinned",
        "n_axial": 5,
        "n_bending": 3,
        "kinematics": "moderate",
        **kw,
    }


# ---- peaks that are bounds ----------------------------------------------------------------


def test_a_peak_at_the_end_of_the_run_is_marked_still_rising(short, paper):
    # Under a sustained 20 G the column's maximum stress rises through the first 10 ms: its
    # peak is the last saved time's value, a lower bound of the true peak.
    st = np.asarray(short.max_stress)
    assert np.argmax(st) == st.size - 1 and st[-1] > st[-2]
    s = sj.summarize_run(short, paper, sj.constant(20.0), settings=_settings())
    h = s["headline"]
    assert h["still_rising"] and h["t_ms"] == pytest.approx(10.0)
    text = format_peaks(s)
    assert "still rising at the end of the run" in text.splitlines()[2]
    assert f">={h['value']:.4g}" in text
    # a peak inside the run is not a bound
    r = _with(short, max_stress=np.array([0.0, 1.0, 5.0, 3.0, 2.0, 1.0]) * 1e6)
    e = peak_entry(r, "max_stress", "max", "max_stress_x", "si")
    assert not e["still_rising"]


def test_in_theory_peak_at_the_exit_is_marked_still_rising(short):
    slope = np.array([0.3, 0.4, 0.45, 0.7, 0.8, 0.9])
    stress = np.array([0.0, 1.0, 2.0, 3.0, 9.0, 4.0]) * 1e6
    r = _with(short, max_slope=slope, max_stress=stress)
    e = peak_entry(r, "max_stress", "max", "max_stress_x", "si")
    assert e["outside_theory"] and not e["still_rising"]  # 9e6 at 8 ms, then it falls
    assert e["in_theory"]["value_si"] == 2e6 and e["in_theory"]["still_rising"]


# ---- a run covers its pulse ----------------------------------------------------------------


def test_a_measured_pulse_longer_than_40_ms_is_run_to_its_end(tmp_path, capsys):
    # A 45 ms seat pulse without --duration-ms: the run lasts 45 ms (it used to stop at the
    # default 40 ms, reporting a peak still rising at 40 ms as the peak). Saved every 9 ms,
    # so the shape is this file's one compiled solve.
    pulse = _write_pulse(
        tmp_path / "seat.csv", [0, 5, 40, 45], [0, 12, 12, 0], header=("t_ms", "a_G")
    )
    out = tmp_path / "run"
    argv = ["simulate", *CLI_SHAPE, "--pulse", str(pulse), "--save-every-ms", "9"]
    assert main([*argv, "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["settings"]["duration_ms"] == pytest.approx(45.0)
    assert s["settings"]["n_save"] == 6
    assert s["window"] == {"run_end_ms": 45.0, "pulse_end_ms": 45.0, "covers_pulse": True}
    # the whole command line is recorded, not just the command's name
    assert s["settings"]["command"] == " ".join(["spinejax", *argv, "--out", str(out)])
    assert "NOTE" not in capsys.readouterr().out
    # a duration given is kept, and the header says the run stops before its pulse does
    out2 = tmp_path / "short"
    assert (
        main([*argv[:-1], "4", "--duration-ms", "20", "--out", str(out2)]) == 0
    )  # 20 ms every 4 ms: the same shape
    s = json.loads((out2 / "summary.json").read_text())
    assert s["settings"]["duration_ms"] == pytest.approx(20.0)
    assert s["window"]["covers_pulse"] is False
    text = capsys.readouterr().out
    assert "NOTE: the run ends at 20 ms, before its pulse does (45 ms)" in text


def test_the_save_grid_does_not_move_with_the_duration():
    # The in-theory peak is taken over the saved times: with a fixed count (401) a 120 ms and
    # a 100 ms run of the same pulse were saved at different times and reported different
    # peaks. A fixed interval saves both at the same times wherever they overlap.
    every = 1e-4
    a = np.linspace(0.0, 0.100, save_count(0.100, every))
    b = np.linspace(0.0, 0.120, save_count(0.120, every))
    assert a.size == 1001 and b.size == 1201
    np.testing.assert_allclose(b[: a.size], a, atol=1e-15)
    assert save_count(0.040, every) == 401  # the paper's grid, as before
    assert np.diff(np.linspace(0, 0.0993, save_count(0.0993, every))).max() <= every * (1 + 1e-9)


_COVER_SPEC = """
[forcing]
pulse = "half-sine:60"
gz = 15
[properties]
E = {dist = "lognormal", median = "10000 psi", gsd = 1.2}
"""


def test_monte_carlo_spec_covers_its_pulse_unless_t_end_is_given():
    spec = sj.parse_spec(_COVER_SPEC, "cover.toml")
    assert spec.model.t_end == pytest.approx(0.060)
    assert spec.window_note is None
    # a sampled duration: the longest pulse the spec can draw
    sampled = _COVER_SPEC.replace(
        "gz = 15\n", 'gz = 15\nduration = {dist = "uniform", low = "50 ms", high = "80 ms"}\n'
    )
    assert sj.parse_spec(sampled, "cover2.toml").model.t_end == pytest.approx(0.080)
    # t_end given: kept, with a note
    spec = sj.parse_spec('[model]\nt_end = "30 ms"\n' + _COVER_SPEC, "cover3.toml")
    assert spec.model.t_end == pytest.approx(0.030)
    assert "before the pulse does (up to 60 ms)" in (spec.window_note or "")


# ---- the seat cushion -------------------------------------------------------------------------


def test_cushion_past_its_stroke_is_outside_the_model(paper):
    # A stiff cushion (300 kN/m, 10 kg base mass) under 20 G with a 2 mm stroke: it passes
    # its stroke within the 10 ms, and the model's linear cushion cannot bottom out, so the
    # run is outside the model from then on; the seat's own peaks are reported and the
    # header, summary and DRI name the seat.
    props = paper.replace(
        cushion_stiffness="300 kN/m",
        cushion_damping="2 kN*s/m",
        base_mass="10 kg",
        cushion_stroke="2 mm",
    )
    r = sj.simulate(props, sj.constant(20.0), options=SHORT.replace(seat="cushion"))
    travel = np.asarray(r.cushion_travel)
    np.testing.assert_allclose(travel, np.asarray(r.cushion_compression) / 0.002, rtol=1e-12)
    over = np.flatnonzero(travel > 1.0)
    assert over.size and over[0] > 0
    valid = np.asarray(r.valid)
    assert not valid[over[0] :].any()  # from the first time past the stroke on
    s = sj.summarize_run(
        r, props, sj.constant(20.0), units="si", settings=_settings(seat="cushion")
    )
    assert s["validity"]["first_stroke_exceeded_t_ms"] == pytest.approx(
        float(np.asarray(r.t)[over[0]]) * 1e3
    )
    assert {"seat_force_max", "cushion_compression_max", "cushion_travel_max"} <= set(s["peaks"])
    assert "seat cushion" in s["model"]["seat"] and "stroke 0.002 m)" in s["model"]["seat"]
    assert "cushion" in s["dri"]["input"]
    text = format_peaks(s)
    assert "model: elastic column, seat cushion" in text
    assert "seat force, max compression" in text
    assert "cushion past its stroke" in text


def test_every_header_names_the_model(short, paper):
    s = sj.summarize_run(short, paper, sj.constant(20.0), settings=_settings())
    assert s["model"]["text"] == (
        "elastic column, rigid seat, no restraint, moderate-rotation kinematics"
    )
    props = paper.replace(restraint_stiffness="20 kN/m**2", kv_tau="2 ms", zeta_axial=0.1)
    s = sj.summarize_run(
        short, props, sj.constant(20.0), settings=_settings(viscoelastic="kelvin_voigt")
    )
    text = s["model"]["text"]
    assert text.startswith("Kelvin-Voigt (kv_tau = 2 ms) column, rigid seat, lateral restraint")
    assert "modal damping (zeta_axial = 0.1" in text
    assert "cushion_travel_max" not in s["peaks"]  # a rigid seat has no cushion rows


# ---- the smaller records ----------------------------------------------------------------------


def test_round_off_is_not_tension():
    # A force that is exactly 0 at t = 0 (a cushion's, the exact chain's) has no residual to
    # measure against: a minimum of -1e-9 of its peak (-9.8e-7 lbf of 1,000) is round-off.
    lbf = 4.4482216152605
    v = np.array([0.0, 500.0, 1000.0, -9.755e-7, 10.0]) * lbf
    resp = SimpleNamespace(base_force=v)
    e = tension_check({"value": -9.755e-7, "value_si": v[3]}, resp, "base_force")  # type: ignore
    assert e["tension"] is False and e["value"] is None
    v[3] = -1.0 * lbf  # a real tension of 1 lbf against a 1,000 lbf peak is one
    e = tension_check({"value": -1.0, "value_si": v[3]}, resp, "base_force")  # type: ignore
    assert e["tension"] is True


def test_pulse_file_messages_and_names(tmp_path):
    # the wrong header names the columns the CLI takes (not the API's unit= argument)
    bad = _write_pulse(tmp_path / "bad.csv", [0, 1, 2], [0, 1, 0], header=("t_ms", "accel"))
    with pytest.raises(sj.SpinejaxInputError) as e:
        sj.Tabulated.from_csv(bad)
    assert "'a_G' (in G) or 'a_m_s2'" in str(e.value) and "unit=" not in str(e.value)
    # titles and headers name the file, not its path (summary.json's source keeps it)
    (tmp_path / "deep").mkdir()
    tab = sj.Tabulated.from_csv(_write_pulse(tmp_path / "deep" / "seat.csv", [0, 1, 2], [0, 1, 0]))
    assert pulse_name(tab) == "seat.csv (1 G as measured)"
    assert str(tmp_path / "deep") in tab.describe()


def test_a_time_column_in_the_wrong_unit_warns_once_on_one_line(tmp_path, capsys):
    # t_ms holding seconds: from_csv warns of the column's unit; the run's own check (the
    # table spans under 1 % of the run) would say the same again and stays quiet.
    t_s = np.linspace(0.0, 0.0993, 8)
    pulse = _write_pulse(tmp_path / "yog.csv", t_s, np.minimum(22.0, 400 * t_s))
    out = tmp_path / "run"
    argv = [*CLI_SHAPE, "--pulse", str(pulse), "--save-every-ms", "8", "--out", str(out)]
    assert main(["simulate", *argv]) == 0
    err = capsys.readouterr().err
    warnings = [ln for ln in err.splitlines() if "warning" in ln]
    assert len(warnings) == 1, err
    assert warnings[0].startswith("spinejax simulate: warning: ") and "t_s" in warnings[0]
    assert "warnings.warn" not in err and "PulseWarning" not in err
