"""Pulses as measured (a CSV pulse runs at its own amplitude), the time column's unit read
from its header, the pulse warnings, and the one unit rule for property input."""

import json
import math
import warnings

import jax.numpy as jnp
import numpy as np
import pytest

import spinejax as sj
from spinejax._cli import main
from spinejax._cli.common import build_pulse

# A measured 16 G seat pulse: 1 ms rise, 3 ms plateau, 1 ms fall.
SEAT_MS = "t_ms,a_G\n0,0\n1,16\n4,16\n5,0\n"
SEAT_S = "t_s,a_G\n0,0\n0.001,16\n0.004,16\n0.005,0\n"
FAST = ["--duration-ms", "5", "--n-axial", "8", "--n-bending", "4"]


@pytest.fixture
def seat(tmp_path):
    f = tmp_path / "seat.csv"
    f.write_text(SEAT_MS)
    return f


def _base_accel_g(out):
    ts = sj.read_timeseries(out / "timeseries.csv")
    return np.asarray(ts["base_accel_g"], dtype=float)


def test_csv_pulse_is_used_as_measured(seat):
    tab = sj.parse_pulse(str(seat))
    assert isinstance(tab, sj.Tabulated)
    assert math.isclose(float(tab.peak_G), 16.0, rel_tol=1e-12)
    assert tab.scaled_to_G is None and tab.measured_peak_G == pytest.approx(16.0, rel=1e-12)
    assert tab.describe() == f"{seat} (16 G as measured)"
    scaled = sj.parse_pulse(str(seat), 20.0)
    assert isinstance(scaled, sj.Tabulated)
    assert math.isclose(float(scaled.peak_G), 20.0, rel_tol=1e-12)
    assert scaled.describe() == f"{seat} (scaled from 16 G to 20 G)"
    # the shape is the table's: the plateau is the peak, the ramps are linear
    np.testing.assert_allclose(
        np.asarray(scaled(np.array([0.0005, 0.002]))), [10 * sj.G0, 20 * sj.G0]
    )
    # analytic pulses keep the 20 G default, and take gz as before
    assert float(sj.parse_pulse("constant").peak_G) == pytest.approx(20.0)
    assert float(sj.parse_pulse("half-sine:50", 12).peak_G) == pytest.approx(12.0)


def test_base_pulse_has_describe():
    assert sj.constant(5).describe() == "constant"
    assert sj.Pulse.describe(sj.constant(5)) == "Constant"  # the base class's default


class _Ramp(sj.Pulse):
    """A user's pulse: a ramp to its amplitude over 10 ms, held (one jump time)."""

    amplitude: float = 1.0

    def __call__(self, t):
        return self.amplitude * jnp.clip(t / 0.01, 0.0, 1.0)

    def jump_times(self):
        return [0.01]


def test_each_pulse_says_its_end_and_rescales_itself(seat):
    # what depends on a pulse's kind is a method of its class (issue 30): the end of the
    # finite pulses, the uncertainty specs' rescaling, the report's title and record
    c, h = sj.constant(20), sj.half_sine(20, "100 ms")
    tr, tab = sj.trapezoid(20, "10 ms", "50 ms", "10 ms"), sj.parse_pulse(str(seat))
    assert isinstance(tab, sj.Tabulated)
    assert sj.pulse_end(c) is None
    assert float(sj.pulse_end(h)) == float(h.duration)
    assert float(sj.pulse_end(tr)) == float(tr.rise + tr.plateau + tr.fall)
    assert float(sj.pulse_end(tab)) == float(tab.times[-1])
    r = tr.rescaled(5.0, 2.0)
    assert type(r) is sj.Trapezoid and float(r.amplitude) == 5.0
    np.testing.assert_array_equal(
        [float(v) for v in (r.rise, r.plateau, r.fall)],
        [float(v) * 2.0 for v in (tr.rise, tr.plateau, tr.fall)],
    )
    rt = tab.rescaled(3.0, 0.5)
    np.testing.assert_array_equal(np.asarray(rt.times), 0.5 * np.asarray(tab.times))
    assert rt.source == tab.source and rt.measured_peak_G is None
    assert float(h.rescaled(1.0, 3.0).duration) == float(h.duration) * 3.0
    assert (
        type(c.rescaled(2.0, 9.0)) is sj.Constant and float(c.rescaled(2.0, 9.0).amplitude) == 2.0
    )
    assert tab.title() == "seat.csv (16 G as measured)" and h.title() == h.describe()
    assert tab.record_fields()["table_ms"] == pytest.approx([0.0, 5.0]) and h.record_fields() == {}
    # a user's pulse gets the defaults: its end at its last jump time, no time scale
    assert float(sj.pulse_end(_Ramp())) == 0.01
    with pytest.raises(sj.PulseError, match="unsupported pulse _Ramp for an uncertainty spec"):
        _Ramp().rescaled(1.0, 2.0)


def test_16g_pulse_runs_at_16g_through_simulate(paper, seat):
    # base_accel is a(t) at the saved times; the 3 ms plateau holds saved times, so its peak
    # is the table's 16 G exactly (to round-off: the plateau needs no interpolation).
    r = sj.simulate(paper, sj.parse_pulse(str(seat)), duration="5 ms", n_axial=8, n_bending=4)
    assert float(np.max(np.asarray(r.base_accel))) / sj.G0 == pytest.approx(16.0, rel=1e-12)


def test_t_s_and_t_ms_give_the_same_pulse(tmp_path, seat):
    f = tmp_path / "seat_s.csv"
    f.write_text(SEAT_S)
    a, b = sj.Tabulated.from_csv(seat), sj.Tabulated.from_csv(f)
    # 1e-3 * ms vs the decimal seconds: equal to round-off
    np.testing.assert_allclose(np.asarray(a.times), np.asarray(b.times), rtol=1e-15, atol=1e-18)
    np.testing.assert_array_equal(np.asarray(a.shape), np.asarray(b.shape))
    assert float(a.amplitude) == float(b.amplitude)


def test_time_column_scale():
    assert sj.time_column_scale("t_ms", "x") == 1e-3
    assert sj.time_column_scale(" t_s ", "x") == 1.0
    with pytest.raises(sj.UnitError, match="series.csv: time column 'time'.*'t_ms'.*'t_s'"):
        sj.time_column_scale("time", "series.csv")


@pytest.mark.parametrize("name", ["time_ms", "t", "t_us"])
def test_unknown_time_header_is_refused(tmp_path, name):
    f = tmp_path / "p.csv"
    f.write_text(f"{name},a_G\n0,0\n1,5\n2,0\n")
    with pytest.raises(sj.PulseError, match=f"time column '{name}'.*'t_ms'.*'t_s'"):
        sj.Tabulated.from_csv(f)
    assert main(["simulate", "--pulse", str(f), *FAST, "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "text, match",
    [
        ("t_s,a_G\n0,0\n20,16\n40,0\n", "'t_s' runs to 40 s.*'t_ms'"),
        ("t_ms,a_G\n0,0\n0.002,16\n0.004,0\n", "'t_ms' ends at 0.004 ms.*'t_s'"),
    ],
)
def test_time_column_in_the_other_unit_warns(tmp_path, text, match):
    f = tmp_path / "p.csv"
    f.write_text(text)
    with pytest.warns(sj.PulseWarning, match=match):
        sj.Tabulated.from_csv(f)


def test_short_pulse_warns(seat):
    tab = sj.Tabulated.from_csv(seat)  # spans 5 ms
    with pytest.warns(sj.PulseWarning, match="spans 5 ms, under 1 % of the 1000 ms run"):
        tab.check_against(1.0)
    with pytest.warns(sj.PulseWarning, match="under 1 %"):
        build_pulse(str(seat), None, duration_s=1.0)


def test_normal_pulses_do_not_warn(seat, tmp_path):
    f = tmp_path / "seat_s.csv"
    f.write_text(SEAT_S)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for path in (seat, f):
            tab = sj.Tabulated.from_csv(path)
            tab.check_against(0.040)  # 5 ms of a 40 ms run (12 %)
            tab.check_against(0.5)  # exactly 1 % does not warn
            build_pulse(str(path), 20.0, duration_s=0.040)
        build_pulse("half-sine:100", None, duration_s=0.12)


# ---- one unit rule for properties input ----


def _props_run(tmp_path, text, *extra):
    f = tmp_path / "subject.toml"
    f.write_text(text)
    # no figure: the file's values are the point, read back from summary.json
    argv = ["simulate", *FAST, "--properties", str(f), *extra, "--no-figures"]
    return main([*argv, "--out", str(tmp_path / "o")])


def test_bare_dimensional_value_in_properties_file_is_refused(tmp_path, capsys):
    assert _props_run(tmp_path, "E = 7428\n") == 2
    err = capsys.readouterr().err
    assert "E" in err and "bare number 7428" in err and 'E = "7428 psi"' in err
    assert not (tmp_path / "o").exists()
    # a quoted number has no unit either
    assert _props_run(tmp_path, 'Y0 = "0.03"\n') == 2
    assert "Y0" in capsys.readouterr().err


def test_bare_dimensionless_values_are_accepted(tmp_path):
    assert _props_run(tmp_path, 'lam_bar = 0.4\nzeta_axial = 0.1\nE = "7428 psi"\n') == 0
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    si = s["properties"]["si"]
    assert si["lam_bar"] == pytest.approx(0.4, rel=1e-12)
    assert si["E"] == pytest.approx(7428 * 6894.757293168361, rel=1e-12)


def test_set_uses_the_same_rule(tmp_path, capsys):
    out = str(tmp_path / "o")
    assert main(["simulate", *FAST, "--set", "E=7428", "--out", out]) == 2
    err = capsys.readouterr().err
    assert "bare number" in err and "needs a unit" in err and "--set E=7428psi" in err


@pytest.mark.parametrize(
    "where, shown",
    [
        (["--set", "A=-0.18in**2"], "A: got -0.18 in**2, expected a positive value"),
        (["--set", "E=-5MPa"], "E: got -5 MPa, expected a positive value"),
    ],
)
def test_range_error_shows_the_users_unit(tmp_path, capsys, where, shown):
    assert main(["simulate", *FAST, *where, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert shown in err and "0.000116129" not in err


def test_range_error_in_file_shows_the_users_unit(tmp_path, capsys):
    assert _props_run(tmp_path, 'r = "-0.5 in"\n') == 2
    assert "r: got -0.5 in, expected a positive value" in capsys.readouterr().err
