"""Units at the boundary, pulses, and clear errors on bad input."""

import math
from typing import Any

import numpy as np
import pytest

import spinejax as sj
from spinejax._units import UNIT_SYSTEMS, display_unit, si_label


def test_paper_preset_in_si(paper):
    # The paper's inch-pound-second table, converted by pint.
    assert math.isclose(float(paper.E), 10000 * 6894.757293168361, rel_tol=1e-12)
    assert math.isclose(float(paper.L), 18 * 0.0254, rel_tol=1e-12)
    assert math.isclose(float(paper.M), 0.055 * 4.4482216152605 / 0.0254, rel_tol=1e-12)
    # c = sqrt(E/mu) = 116.2 ft/s (the paper quotes 120 ft/s); lumped spring-mass 13.5 Hz.
    assert math.isclose(float(paper.wave_speed) / 0.3048, 116.19, rel_tol=1e-4)
    assert math.isclose(float(paper.lumped_axial_frequency()), 13.53, rel_tol=1e-3)


def test_si_and_imperial_agree():
    a = sj.Properties.create(
        E="10000 psi",
        A="1.8 in^2",
        r="0.527 in",
        L="18 in",
        Y0="2 in",
        M="0.055 lbf*s^2/in",
        lam_bar=0.33,
    )
    b = sj.Properties.create(
        E="68.94757293168361 MPa",
        A=np.float64(1.8 * 0.0254**2),  # an SI value: an array (NumPy scalar)
        r="13.3858 mm",
        L="0.4572 m",
        Y0="50.8 mm",
        M=a.M,
        lam_bar=0.33,
    )
    for k in ("E", "A", "L", "Y0", "M"):
        assert math.isclose(float(getattr(a, k)), float(getattr(b, k)), rel_tol=1e-9)


def test_mu_and_lam_bar_are_one_property(paper):
    p = sj.Properties.paper_1970(mu=f"{float(paper.mu)} kg/m^3")
    assert math.isclose(float(p.lam_bar), 0.33, rel_tol=1e-12)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(E="-5 psi"), "E: got .* expected a positive"),
        (dict(E="0 psi"), "E: got .* expected a positive"),
        (dict(E="nan psi"), "E: value .* is not finite"),
        (dict(M="inf kg"), "M: value .* not finite"),
        (dict(E="10000 furlongs"), "E: .*furlongs"),
        (dict(E="3 in"), "E: .* expected pressure"),
        (dict(Y0="10 in"), "Y0: .* expected Y0 small against L"),
        (dict(zeta_axial=1.5), "zeta_axial: got 1.5"),
        (dict(Q="1 in"), "unknown property"),
    ],
)
def test_bad_properties_name_the_field(kw, match):
    with pytest.raises(ValueError, match=match):
        sj.Properties.paper_1970(**kw)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(n_axial=0), "n_axial: got 0"),
        (dict(n_bending=0), "n_bending: got 0"),
        (dict(supports="free"), "supports: got 'free'"),
        (dict(duration="-1 s"), "duration: got -1.0"),
        (dict(ts=np.array([0.0, 0.002, 0.001])), "ts: expected .* strictly increasing"),
        (dict(rtol=0.0), "rtol: got 0.0"),
        (dict(solver="euler4"), "solver: got 'euler4'"),
        (dict(initial_shape=np.ones(3)), "initial_shape: got"),
    ],
)
def test_bad_options_name_the_field(paper, kw, match):
    with pytest.raises(ValueError, match=match):
        sj.simulate(paper, sj.constant(20), **{"n_axial": 4, "n_bending": 2, **kw})


def test_step_limit_is_reported(paper):
    with pytest.raises(sj.SolveError, match="step limit reached: max_steps=5"):
        sj.simulate(paper, sj.constant(20), duration="10 ms", n_axial=4, n_bending=2, max_steps=5)


@pytest.mark.parametrize(
    "text, match",
    [
        ("t_ms,a_G\n0,0\n1,nan\n2,1\n", "non-finite values at rows \\[1\\]"),
        ("t_ms,a_G\n0,0\n2,1\n1,1\n", "strictly increasing"),
        ("t_ms,a_G\n0,0\n1,x\n", "line 3: non-numeric"),
        ("t_ms,acc\n0,0\n1,1\n", "no acceleration column"),
        ("time,a_G\n0,0\n1,1\n", "time column .time. has no unit in its name"),
        ("t_ms,a\n0,0\n1,1\n", "column 'a' has no unit"),
        ("", "expected a header and at least 2 rows"),
    ],
)
def test_bad_pulse_files(tmp_path, text, match):
    f = tmp_path / "pulse.csv"
    f.write_text(text)
    with pytest.raises(ValueError, match=match):
        sj.Tabulated.from_csv(f)


def test_missing_pulse_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        sj.Tabulated.from_csv(tmp_path / "nope.csv")


@pytest.mark.verification  # a 401-sample table's and a half-sine's programs
def test_tabulated_pulse_reproduces_analytic_pulse(paper, tmp_path):
    # A finely tabulated half-sine (linear interpolation error ~ (pi h / T)^2 / 8 = 7.7e-6
    # of the peak for 401 samples) gives the analytic half-sine's response to ~1e-5. (1001
    # samples, 1.2e-6, made this the suite's slowest solve: every sample is a slope kink the
    # step control must cross.)
    t = np.linspace(0.0, 0.02, 401)
    f = tmp_path / "hs.csv"
    rows = "\n".join(f"{ti * 1e3:.9f},{12 * math.sin(math.pi * ti / 0.02):.12f}" for ti in t)
    f.write_text("t_ms,a_G\n" + rows + "\n")
    tab = sj.Tabulated.from_csv(f)
    assert math.isclose(float(tab.peak_G), 12.0, rel_tol=1e-9)
    kw: dict[str, Any] = dict(
        duration="30 ms", n_save=31, n_axial=8, n_bending=4, rtol=1e-10, atol=1e-12
    )
    a = sj.simulate(paper, tab, **kw)
    b = sj.simulate(paper, sj.half_sine(12, "20 ms"), **kw)
    for ch in ("midspan_deflection", "base_force"):
        x, y = np.asarray(getattr(a, ch)), np.asarray(getattr(b, ch))
        assert np.max(np.abs(x - y)) < 1e-5 * np.max(np.abs(y))


def test_pulse_shapes():
    hs = sj.half_sine(10, "50 ms")
    assert math.isclose(float(hs(0.025)), 10 * sj.G0, rel_tol=1e-12)
    assert float(hs(0.06)) == 0.0
    tr = sj.trapezoid(8, "10 ms", "20 ms", "5 ms")
    np.testing.assert_allclose(
        np.asarray(tr(np.array([0.005, 0.02, 0.0325, 0.04]))),
        np.array([4, 8, 4, 0]) * sj.G0,
        rtol=1e-12,
        atol=1e-12,
    )
    with pytest.raises(ValueError, match="gz: got -1"):
        sj.constant(-1)
    with pytest.raises(ValueError, match="unknown pulse"):
        sj.parse_pulse("square:3", 10)


def test_display_units_are_one_table_and_exact():
    # One table serves the simulate summary and the UQ/sensitivity tables;
    # the factors are pint's, checked here against the defining constants (in = 0.0254 m,
    # lbf = 4.4482216152605 N), to round-off.
    lbf, inch = 4.4482216152605, 0.0254
    assert display_unit("stress", "imperial") == ("psi", pytest.approx(inch**2 / lbf, rel=1e-14))
    assert display_unit("pressure", "si") == ("Pa", 1.0)
    assert display_unit("length", "imperial") == ("in", pytest.approx(1 / inch, rel=1e-14))
    label, f = display_unit("density", "imperial")
    assert label == "lbf s^2/in^4" and f == pytest.approx(inch**4 / lbf, rel=1e-13)
    assert display_unit("flexural_rigidity", "si") == ("N m^2", 1.0)
    assert display_unit("time", "si") == ("ms", pytest.approx(1e3, rel=1e-15))
    assert display_unit("velocity", "imperial") == ("ft/s", pytest.approx(1 / 0.3048, rel=1e-14))
    assert display_unit("frequency", "imperial") == ("Hz", 1.0)  # no imperial entry: SI
    assert display_unit("dimensionless", "imperial") == ("", 1.0)
    assert display_unit("G", "si") == ("G", 1.0) and si_label("G") == "G"
    assert si_label("density") == "kg/m^3" and si_label("acceleration") == "m/s^2"
    with pytest.raises(ValueError, match="units: got 'cgs'"):
        display_unit("length", "cgs")


def test_output_column_units_agree_with_the_display_table():
    # UNIT_SYSTEMS names the CSV columns (midspan_deflection_in, ...) and scales them; its
    # hand-written factors must be the display table's (pint's) to round-off.
    for system, table in UNIT_SYSTEMS.items():
        for kind in ("length", "force", "stress"):
            assert table[kind][1] == pytest.approx(display_unit(kind, system)[1], rel=1e-14)
    lbf_in = display_unit("force", "imperial")[1] * display_unit("length", "imperial")[1]
    assert UNIT_SYSTEMS["imperial"]["moment"][1] == pytest.approx(lbf_in, rel=1e-14)
    assert UNIT_SYSTEMS["imperial"]["energy"][1] == pytest.approx(lbf_in, rel=1e-14)
