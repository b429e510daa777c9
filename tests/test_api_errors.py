"""The Python API's refusals (issue 31, in part): what was passed, what was expected and
what to call instead, in Python terms, for the mistakes a notebook user makes. Each case
failed on f304eb6 with an error that did not name the mistake (quoted beside it), or
passed silently."""

import dataclasses
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from canonical import TINY

import spinejax as sj
from spinejax import OptionError, PropertyError, PulseError
from spinejax._cli import main

PULSE = sj.constant(20.0)
PAPER_TEXT = {"E": "10000 psi", "A": "1.8 in**2", "r": "0.527 in", "L": "18 in", "Y0": "2 in"}
PAPER_TEXT |= {"M": "0.055 lbf*s**2/in", "lam_bar": 0.33}


def pint_ms():
    import pint

    return pint.UnitRegistry().ms


def test_simulate_refuses_a_number_for_the_pulse(paper):
    # was: AttributeError: 'int' object has no attribute 'jump_times'
    with pytest.raises(PulseError, match=r"pulse: got int 20, expected a spinejax pulse"):
        sj.simulate(paper, 20)
    with pytest.raises(PropertyError, match=r"props: got dict, expected a spinejax.Properties"):
        sj.simulate({"E": 5e7}, PULSE)


def test_simulate_of_batched_properties_names_simulate_batch(paper):
    # was: TypeError: div got incompatible shapes for broadcasting: (401,), (2,)
    batch = paper.replace(E=jnp.array([5e7, 6e7]))
    with pytest.raises(PropertyError, match=r"E has shape \(2,\).*call simulate_batch"):
        sj.simulate(batch, PULSE, options=TINY)


def test_mismatched_batch_lengths_name_the_fields(paper):
    # was: 22 bare shapes, no field names
    batch = paper.replace(E=jnp.array([5e7, 6e7]), Y0=jnp.array([0.03, 0.04, 0.05]))
    with pytest.raises(PropertyError, match=r"got E \(2,\), Y0 \(3,\)"):
        sj.simulate_batch(batch, PULSE, options=TINY)


def test_forward_mode_names_the_adjoint_to_use(paper):
    # was: JAX's "can't apply forward-mode autodiff (jvp) to a custom_vjp function"
    def peak(E):
        return sj.simulate(paper.replace(E=E), PULSE, options=TINY).base_force.max()

    with pytest.raises(OptionError, match=r"ForwardSensitivity"):
        jax.jacfwd(peak)(paper.E)


def test_negative_properties_are_refused_on_every_construction_path(paper):
    # was: replace and the plain constructor took E = -5 Pa; the run came out NaN
    with pytest.raises(PropertyError, match=r"^E: got -5 Pa, expected a positive value"):
        paper.replace(E="-5 Pa")
    fields = {k: getattr(paper, k) for k in sj.PROPERTY_FIELDS}
    with pytest.raises(PropertyError, match=r"^lam_bar: got -0.33, expected a positive value"):
        sj.Properties(**{**fields, "lam_bar": -0.33})
    # a batch is checked sample by sample, naming how many are bad
    with pytest.raises(PropertyError, match=r"E: got 1 of 3 samples \(e.g. -1\) Pa"):
        paper.replace(E=jnp.array([5e7, -1.0, 6e7]))
    # traced values are the solve's to check: jit, grad and vmap still construct freely
    assert jax.jit(lambda E: paper.replace(E=E).E)(-1.0) == -1.0


def test_the_plain_constructor_takes_units(paper):
    # was: "Value '7428 psi' with dtype <U8 is not a valid JAX array type", nine frames deep
    fields = {k: getattr(paper, k) for k in sj.PROPERTY_FIELDS}
    p = sj.Properties(**{**fields, "E": "7428 psi", "L": "18 in"})
    assert np.isclose(float(p.E), 7428 * 6894.757293168361, rtol=1e-12)
    assert np.isclose(float(p.L), 18 * 0.0254, rtol=1e-12)
    with pytest.raises(sj.UnitError, match=r"E"):
        sj.Properties(**{**fields, "E": "7428 in"})


def test_check_properties_takes_a_properties(paper):
    # was: 'Properties' object has no attribute 'items'
    sj.check_properties(paper)  # the paper's column is valid
    bad = eqx.tree_at(lambda p: p.r, paper, paper.L * 2)  # tree_at skips the constructor
    with pytest.raises(PropertyError, match=r"^r: got .*expected the radius of gyration << L"):
        sj.check_properties(bad)


def test_format_peaks_says_what_the_summary_lacks(paper):
    # was: TypeError: unsupported format string passed to NoneType.__format__
    r = sj.simulate(paper, PULSE, options=TINY)
    bare = sj.summarize_run(r, paper, PULSE, with_dri=False)
    with pytest.raises(OptionError, match=r"settings lack \['duration_ms', 'supports'.*options="):
        sj.format_peaks(bare)
    # with the run's options the table is made, and its header names them
    text = sj.format_peaks(sj.summarize_run(r, paper, PULSE, options=TINY, with_dri=False))
    assert "20 G, 10 ms, pinned ends (8 axial / 6 bending modes)" in text


def test_series_data_of_the_wrong_length_says_so(paper):
    # was: "values must be finite, one per time" for a length mismatch
    t = np.linspace(0.0, 0.01, 11)
    with pytest.raises(sj.CampaignError, match=r"got 10 values .* for 11 times"):
        sj.SeriesData(
            id="s",
            pulse=PULSE,
            times=t,
            channels={"base_force": np.ones(10)},
            sigmas={"base_force": "1 N"},
        )
    with pytest.raises(sj.CampaignError, match=r"got nan at t = 0.003 s \(sample 3\)"):
        v = np.ones(11)
        v[3] = np.nan
        sj.SeriesData(
            id="s", pulse=PULSE, times=t, channels={"base_force": v}, sigmas={"base_force": "1 N"}
        )


def test_run_mc_into_a_used_folder_speaks_python(tmp_path):
    # was: "pass --resume", a command-line flag, to a Python caller
    from spinejax._uq.run import _prepare_out

    out = tmp_path / "run"
    (out / "chunks").mkdir(parents=True)
    (out / "manifest.json").write_text(
        '{"n_chunks": 2, "chunks": {"0": {"file": "chunks/chunk_0.npz"}}}'
    )
    (out / "chunks" / "chunk_0.npz").write_bytes(b"")
    with pytest.raises(sj.OutputError, match=r"pass resume=True to continue it"):
        _prepare_out(out, False, {}, {})


#: The refusal's first part, the same in Python, TOML and on the command line.
BARE_E = (
    "E: got the bare number 7428, expected a pressure with its unit (a bare number is "
    'ambiguous: it needs a unit), e.g. E = "7428 psi"'
)


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda p: sj.Properties.paper_1970(E=7428), "E"),
        (lambda p: sj.Properties.create(**{**PAPER_TEXT, "E": 7428}), "E"),
        (lambda p: p.replace(Y0=0.0254), "Y0"),
        (lambda p: sj.Properties(**{**p.__dict__, "L": 18.0}), "L"),
        (lambda p: sj.Properties.paper_1970(mu=1100.0), "mu"),
        (lambda p: sj.SolveOptions(duration=40), "duration"),
        (lambda p: sj.SolveOptions().replace(duration=0.04), "duration"),
        (lambda p: sj.simulate(p, PULSE, duration=0.04), "duration"),
        (lambda p: sj.half_sine(20, 0.1), "duration"),
        (lambda p: sj.trapezoid(20, 10, 50, 10), "rise"),
        (lambda p: sj.dri(PULSE, duration=0.04), "duration"),
        (lambda p: sj.FreeParameter("E", 8000), "E.start"),
        (lambda p: sj.FreeParameter("E", "8000 psi", lower=1e6, upper="2e4 psi"), "E.lower"),
        (lambda p: sj.ScalarData("c", "wave_speed", "150 ft/s", 5.0), "data c.sigma"),
        (lambda p: _series(sigmas={"base_force": 50.0}), "series s.sigmas.base_force"),
        (lambda p: sj.Candidate("c", sigma=2.0, observable="wave_speed"), "candidate 'c'.sigma"),
    ],
)
def test_a_bare_number_for_a_dimensional_argument_is_refused(paper, call, field):
    # was: each ran silently in SI (E = 7428 Pa, a 0.1 ms half-sine, a 40 s run)
    with pytest.raises(sj.UnitError, match=rf"^{field}: got the bare number .* with its unit") as e:
        call(paper)
    assert "values already in SI go in as arrays" in str(e.value)  # the documented SI path


def _series(**kw):
    t = np.linspace(0.0, 0.01, 11)
    base = dict(id="s", pulse=PULSE, times=t, channels={"base_force": np.ones(11)})
    return sj.SeriesData(**{**base, **kw})


def test_fit_data_take_quantities_with_units():
    # was: FreeParameter(start="8000 psi") and a sigma of "50 lbf": TypeError, must be real
    f = sj.FreeParameter("E", "8000 psi", lower="1000 psi", upper="20 ksi")
    assert f.start == pytest.approx(8000 * 6894.757293168361, rel=1e-12)
    assert f.upper == pytest.approx(20e3 * 6894.757293168361, rel=1e-12)
    assert f.fmt(f.start) == "8000 psi"  # shown in the unit it was written in
    assert sj.FreeParameter("lam_bar", 0.4).start == 0.4  # dimensionless: bare
    s = _series(sigmas={"base_force": "50 lbf"})
    assert s.sigmas["base_force"] == pytest.approx(50 * 4.4482216152605, rel=1e-12)
    d = sj.ScalarData("c", "wave_speed", "150 ft/s", "5 ft/s")
    assert (d.value, d.sigma) == (pytest.approx(45.72, rel=1e-12), pytest.approx(1.524))
    c = sj.Candidate("c", sigma="5 ft/s", observable="wave_speed")
    assert c.sigma == pytest.approx(1.524, rel=1e-12) and c.shown_sigma() == "5 ft/s"
    # what the classes store passes the rule again: a copy is made without a unit error
    assert dataclasses.replace(f, start=f.start).start == f.start
    assert dataclasses.replace(s, t_max=s.times[5]).t_max == pytest.approx(0.005)


def test_the_python_refusal_is_the_tomls_and_the_clis(paper, tmp_path, capsys):
    with pytest.raises(sj.UnitError) as e:
        sj.Properties.paper_1970(E=7428)
    assert str(e.value).startswith(BARE_E)
    f = tmp_path / "p.toml"
    f.write_text("E = 7428\n")
    assert main(["simulate", "--properties", str(f), "--out", str(tmp_path / "o")]) == 2
    assert BARE_E in capsys.readouterr().err


def test_units_zero_and_arrays_pass_the_unit_rule(paper):
    # a unit (string or pint), zero (no unit needed) and arrays (SI by contract) all work
    assert float(paper.replace(Y0="1.5 in").Y0) == pytest.approx(1.5 * 0.0254, rel=1e-15)
    assert float(paper.replace(Y0=0).Y0) == 0.0  # zero is zero in every unit
    assert float(paper.replace(head_offset="3 cm").replace(head_offset=0.0).head_offset) == 0.0
    assert float(paper.replace(E=np.asarray(6e7)).E) == 6e7
    assert float(paper.replace(E=jnp.float64(6e7)).E) == 6e7
    assert float(sj.Properties(**paper.__dict__).E) == float(paper.E)  # arrays round-trip
    assert float(paper.replace(lam_bar=0.4).lam_bar) == 0.4  # dimensionless: bare
    assert sj.half_sine(20, "30 ms").duration == pytest.approx(0.030, rel=1e-15)
    assert float(sj.half_sine("20 G", np.float64(0.03)).amplitude) == pytest.approx(20 * sj.G0)
    assert float(sj.trapezoid(20, "10 ms", 0, "10 ms").plateau) == 0.0
    assert sj.SolveOptions(duration="40 ms").duration == sj.SolveOptions().duration
    # traced values are SI: grad through replace and through a pulse's duration
    g = jax.grad(lambda E: paper.replace(E=E).wave_speed)(paper.E)
    assert float(g) > 0


def test_values_far_from_a_spine_warn_naming_the_unit(paper):
    # a unit written out but the wrong one for the number: most likely a slip
    with pytest.warns(sj.UnitWarning, match=r"E = 7428 Pa .* write '7428 psi'") as rec:
        sj.Properties.paper_1970(E="7428 Pa")
    assert rec[0].filename == __file__  # it points at the user's line, not at spinejax's
    with pytest.warns(sj.UnitWarning, match=r"L = 18 m .* write '18 in'"):
        paper.replace(L="18 m")
    with pytest.warns(sj.UnitWarning, match=r"M = 0.055 kg .* write '0.055 lb s\^2/in'"):
        sj.Properties.paper_1970(M=np.asarray(0.055))  # an SI array is checked too
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sj.Properties.paper_1970(E="7428 psi", L="18 in")  # the same numbers with units


def test_solve_options_take_a_duration_with_its_unit():
    # was: SolveOptions(duration="40 ms") said "got '40 ms' s"
    assert sj.SolveOptions(duration="40 ms").duration == pytest.approx(0.040, rel=1e-15)
    with pytest.raises(sj.UnitError, match=r"duration: '40 kg' has dimension \[mass\]"):
        sj.SolveOptions(duration="40 kg")
    with pytest.warns(sj.UnitWarning, match=r"duration = 40 s .* write '40 ms'") as rec:
        sj.SolveOptions(duration="40 s")
    assert rec[0].filename == __file__
    with pytest.warns(sj.UnitWarning, match=r"duration = 30 s") as rec:
        sj.SolveOptions().replace(duration="30000 ms")
    assert rec[0].filename == __file__


def test_pulse_times_in_the_wrong_unit_warn(paper):
    # was: half_sine(20, 0.1) (0.1 s meant) ran a 0.1 ms pulse, and a table of times in ms
    # given to from_arrays (seconds) ran inside its first interval: both silently
    with pytest.warns(sj.UnitWarning, match=r"half_sine: a 0.1 ms pulse .* check the unit"):
        sj.half_sine(20, "0.1 ms")
    with pytest.warns(sj.UnitWarning, match=r"trapezoid: a 0.07 ms pulse"):
        sj.trapezoid(20, "0.01 ms", "0.05 ms", "0.01 ms")
    t_ms = np.linspace(0.0, 100.0, 101)
    tab = sj.Tabulated.from_arrays(t_ms, 20 * sj.G0 * np.sin(np.pi * t_ms / 100))
    with pytest.warns(sj.PulseWarning, match=r"run ends before the table's second time") as rec:
        sj.simulate(paper, tab, options=TINY)  # simulate runs the pulse's own checks
    assert rec[0].filename == __file__
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sj.half_sine(20, "100 ms")
        ms = sj.Tabulated.from_arrays(t_ms * pint_ms(), 20 * sj.G0 * np.sin(np.pi * t_ms / 100))
        ok = sj.Tabulated.from_arrays(t_ms * 1e-3, 20 * sj.G0 * np.sin(np.pi * t_ms / 100))
        sj.simulate(paper, ok, options=TINY)
    np.testing.assert_array_equal(ms.times, ok.times)  # a pint array converts to seconds
    # the check runs inside a trace too (a table closed over by a jitted function)
    peak = jax.jit(lambda E: sj.simulate(paper.replace(E=E), ok, options=TINY).base_force[-1])
    assert np.isfinite(float(peak(paper.E)))
