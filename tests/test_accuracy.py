"""``SolveOptions(accuracy=...)``: the choice from the measured table, its refusals, and the
levels met on cases the table was not built from."""

import sys
from pathlib import Path

import numpy as np
import pytest

import spinejax as sj
from spinejax._solve import accuracy as _accuracy

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from accuracy_table import REFERENCE, draw_cases, headline_error  # noqa: E402


def test_accuracy_chooses_the_table_row_and_a_new_accuracy_chooses_afresh():
    rows = _accuracy.table()
    assert [r["accuracy"] for r in rows] == sorted((r["accuracy"] for r in rows), reverse=True)
    for row in rows:
        o = sj.SolveOptions(accuracy=row["accuracy"])
        assert tuple(getattr(o, k) for k in _accuracy.CHOSEN) == tuple(
            row[k] for k in _accuracy.CHOSEN
        )
        assert o.measured_error == row["measured_error"] <= row["accuracy"] / 2
    coarse, fine = rows[0], rows[-1]
    # between two levels: the finer one; a copy keeps the choice, a new accuracy re-chooses
    between = sj.SolveOptions(accuracy=0.999 * coarse["accuracy"])
    assert between.n_axial == rows[1]["n_axial"] and between.rtol == rows[1]["rtol"]
    o = sj.SolveOptions(accuracy=coarse["accuracy"]).replace(duration="20 ms")
    assert o.n_axial == coarse["n_axial"] and o.accuracy == coarse["accuracy"]
    o = o.replace(accuracy=fine["accuracy"])
    assert o.n_axial == fine["n_axial"] and o.rtol == fine["rtol"]
    back = o.replace(accuracy=None)
    assert (back.n_axial, back.n_bending, back.rtol, back.n_tail) == (32, 32, 1e-8, 512)
    assert back.measured_error == _accuracy.converged_error()
    assert sj.SolveOptions(n_axial=12).measured_error is None  # not measured: not claimed


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(accuracy=1e-7), r"accuracy: got 1e-07, expected a fraction of peak in \["),
        (dict(accuracy=1.5), r"accuracy: got 1.5, expected a fraction of peak"),
        (dict(accuracy="3e-3"), r"accuracy: got '3e-3', expected a fraction of peak"),
        (dict(accuracy=3e-3, n_axial=20), r"n_axial: got 20 with accuracy=0.003, which chooses"),
        (dict(accuracy=3e-3, rtol=1e-9), r"rtol: got 1e-09 with accuracy=0.003, which chooses"),
        (dict(accuracy=3e-3, kinematics="exact"), r"accuracy: got 0.003 with kinematics='exact'"),
    ],
)
def test_a_bad_accuracy_or_a_clash_is_refused_naming_the_field(kw, match):
    with pytest.raises(sj.OptionError, match=match):
        sj.SolveOptions(**kw)


def test_an_accuracy_with_a_model_without_the_tail_recovery_keeps_its_choice():
    # a viscoelastic column has no closed-form tail (n_tail is 0 in the program): the
    # program's options keep the mode counts and tolerances the accuracy chose
    from spinejax._solve.solve import _prepare

    props = sj.Properties.paper_1970(kv_tau="1 ms")
    opts = sj.SolveOptions(accuracy=3e-3, material="kelvin_voigt")
    prepared = _prepare(props, opts)
    row = _accuracy.choose(3e-3)
    assert prepared.n_tail == 0 and isinstance(prepared.material, sj.KelvinVoigt)
    assert (prepared.n_axial, prepared.n_bending) == (row["n_axial"], row["n_bending"])
    assert float(prepared.rtol) == row["rtol"] and opts.measured_error == row["measured_error"]


def test_accuracy_in_a_file_table_and_on_the_command_line_chooses_the_same():
    row = _accuracy.choose(3e-3)
    o = sj.SolveOptions.from_table({"accuracy": 3e-3, "duration": "60 ms"})
    assert (o.n_axial, o.n_bending, o.rtol) == (row["n_axial"], row["n_bending"], row["rtol"])
    with pytest.raises(sj.OptionError, match=r"model.n_bending: got 40 with accuracy=0.003"):
        sj.SolveOptions.from_table({"accuracy": 3e-3, "n_bending": 40})


@pytest.fixture(scope="module")
def held_out():
    """Seed 7's cases (the table was built on seed 2026's) with their reference solves:
    the table's own reference (64 axial / 48 bending modes, rtol 1e-10; the converged
    defaults are not fine enough: their peak error is 5e-4 of peak by the same measure),
    solved once for both levels."""
    return [
        (
            props,
            pulse,
            duration,
            sj.simulate(props, pulse, duration=duration, n_save=201, **REFERENCE),
        )
        for _, props, pulse, duration in draw_cases(seed=7, n=5)
    ]


@pytest.mark.verification
@pytest.mark.parametrize("level", [3e-3, 1e-3])
def test_accuracy_levels_are_met_on_cases_the_table_was_not_built_from(level, held_out):
    """The table was built on seed 2026's cases with a margin of 2 (benchmarks/
    accuracy_table.py); here seed 7's, over the same spread, against the table's own
    reference (``held_out``)."""
    opts = sj.SolveOptions(accuracy=level, n_save=201)
    worst = 0.0
    for props, pulse, duration, ref in held_out:
        got = sj.simulate(props, pulse, options=opts.replace(duration=duration))
        worst = max(worst, *headline_error(got, ref).values())
    assert worst <= level, f"accuracy={level:g}: measured {worst:.2e} of peak"
    assert np.isfinite(worst)


def test_accuracy_on_the_command_line_replaces_the_specs_discretisation():
    # `spinejax mc SPEC --accuracy R`: the spec's own mode counts and tolerances give way to
    # the table's choice; a bad value is one line naming the flag (nothing is solved here)
    from spinejax._cli.common import CLIError
    from spinejax._cli.main import build_parser
    from spinejax._cli.mc import prepare

    root = Path(__file__).resolve().parents[1]
    parser = build_parser()
    args = parser.parse_args(["mc", str(root / "uq" / "paper_20g.toml"), "--accuracy", "3e-3"])
    spec, _ = prepare(args)
    row = _accuracy.choose(3e-3)
    assert (spec.options.n_axial, spec.options.n_bending) == (row["n_axial"], row["n_bending"])
    assert spec.model.as_dict()["measured_error"] == row["measured_error"]
    plain, _ = prepare(parser.parse_args(["mc", str(root / "uq" / "paper_20g.toml")]))
    assert (plain.options.n_axial, plain.options.n_bending) == (32, 16)  # the file's own
    with pytest.raises(CLIError, match=r"argument --accuracy: expected a fraction of peak in"):
        parser.parse_args(["simulate", "--accuracy", "1e-7"])
