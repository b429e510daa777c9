"""The examples and reference tables of docs/formats.md: each example file on the page is
written out under its title's name and read by the library, as a user's file would be; the
generated tables (every property, every [model] key) are what the code makes now."""

import json
import re
import tomllib
from importlib.util import module_from_spec, spec_from_file_location
from pathlib import Path

import numpy as np
import pytest

import spinejax as sj

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "formats.md"
RECORD = ROOT / "benchmarks" / "results" / "verification.json"
BLOCK = re.compile(r'```(toml|csv) title="([^"]+)"\n(.*?)```', re.S)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The page's example files, written into one folder (they refer to each other)."""
    out = tmp_path_factory.mktemp("formats")
    blocks = BLOCK.findall(PAGE.read_text())
    names = [name for _, name, _ in blocks]
    assert len(names) == len(set(names)) == 8, names
    for _, name, text in blocks:
        (out / name).write_text(text)
    return out


def test_the_generated_tables_are_current():
    # every table docs/tables.py writes (from the code and from the benchmarks' JSON)
    # equals the committed one
    spec = spec_from_file_location("docs_tables", ROOT / "docs" / "tables.py")
    assert spec is not None and spec.loader is not None
    tables = module_from_spec(spec)
    spec.loader.exec_module(tables)
    assert tables.stale() == [], "stale tables: run python docs/tables.py"
    text = PAGE.read_text()
    for name in sj.PROPERTY_FIELDS:
        assert f"| `{name}` |" in text, name
    for name in tables.TABLES:  # each table is on some page
        assert any(f"<!-- table:{name}:start" in p.read_text() for p in tables.pages()), name


def test_a_verification_table_value_is_held_by_its_test(request):
    # the fixture the verification tables are written from (tests/conftest.py) fails a value
    # over its tolerance, a non-finite one, and a tolerance other than the recorded one (so
    # a table cannot go on stating a tolerance its test changed); taken by name, so that a
    # recording run (which runs the tests that take it) leaves this test out
    measured = request.getfixturevalue("measured")
    checks = json.loads(RECORD.read_text())["checks"]
    key = next(k for k, c in checks.items() if c["tol"] is not None and c.get("lo") is None)
    tol = checks[key]["tol"]
    with pytest.raises(AssertionError, match=f"measured {2 * tol:.3g}, tolerance {tol:.3g}"):
        measured(key, 2 * tol, tol=tol)
    with pytest.raises(AssertionError, match="measured nan"):
        measured(key, float("nan"))
    with pytest.raises(AssertionError, match="lower bound"):
        measured(key, 0.0, tol=tol, lo=0.5 * tol)
    with pytest.raises(AssertionError, match=r"are not the recorded \("):
        measured(key, 0.0, tol=2 * tol)
    with pytest.raises(AssertionError, match="none recorded"):
        measured("no_such_check", 0.0, tol=1.0)
    measured(key, 0.5 * tol, tol=tol)  # the recorded bounds: passes


def test_each_recorded_check_is_still_made_by_its_test():
    # the other direction: a check in the record (so in a table) whose test was deleted,
    # renamed or no longer records it would go on being shown; each recorded key must be
    # the first argument of a measured(...) call in its test's function (an f-string key
    # matched with its fields as wildcards)
    for key, check in json.loads(RECORD.read_text())["checks"].items():
        path, _, name = check["test"].partition("::")
        name = name.split("[")[0]
        source = (ROOT / path).read_text()
        start = source.find(f"def {name}(")
        assert start >= 0, f"{key}: {check['test']} is gone: run python benchmarks/verification.py"
        end = min(
            (i for i in (source.find("\ndef ", start + 1), source.find("\n@", start + 1)) if i > 0),
            default=len(source),
        )
        calls = re.findall(r'measured\(\s*(f?)"([^"]*)"', source[start:end])
        patterns = [
            re.escape(k) if not f else re.sub(r"\\\{[^}]*\\\}", ".+", re.escape(k))
            for f, k in calls
        ]
        assert any(re.fullmatch(p, key) for p in patterns), (
            f"{key}: {check['test']} no longer records it: run python benchmarks/verification.py"
        )


def test_properties_file(files):
    values = tomllib.loads((files / "subject.toml").read_text())
    p = sj.Properties.paper_1970(**values)  # what --properties does with the same strings
    assert np.isclose(float(p.E), 7428 * 6894.757293168361)
    assert float(p.lam_bar) == 0.4 and float(p.zeta_axial) == 0.05


def test_pulse_and_series_files(files):
    pulse = sj.Tabulated.from_csv(files / "seat.csv")
    assert np.isclose(pulse.measured_peak_G, 12.0)
    assert np.isclose(float(pulse.end()), 0.030)
    series = sj.read_series(
        files / "drop.csv", {"base_force_lbf": "12 lbf"}, str(files / "seat.csv"), None
    )
    assert series.times.shape == (7,) and set(series.channels) == {"base_force"}


def test_campaign_spec_and_design_files(files):
    campaign = sj.load_campaign(files / "campaign.toml")
    problem = campaign[0]
    assert [f.name for f in problem.free] == ["E", "lam_bar"]
    assert len(problem.series) == 1 and len(problem.scalars) == 2
    spec = sj.load_spec(files / "spec.toml")
    assert {i.name for i in spec.inputs} >= {"E", "Y0"}
    design = sj.load_design(files / "design.toml")
    assert [c.id for c in design.candidates] == ["wave_speed", "base_force_10g"]
    two = sj.load_campaign(files / "specimens.toml").problem
    assert two.names == ["E", "Y0[A]", "Y0[B]"] and [s.name for s in two.specimens] == ["A", "B"]
    assert [s.id for s in two.series] == ["A/drop-1", "B/drop-1"]
    assert all(f.population for f in two.free[1:])
    assert np.isclose(two.specimens[1].properties["L"], 17 * 0.0254)


def test_the_measured_pulse_how_to_runs(files, monkeypatch):
    # docs/howto_pulse.md's Python block, as written, next to the formats page's seat.csv
    # (the file it reads), with the solve made small: the how-to is about the pulse calls
    text = (ROOT / "docs" / "howto_pulse.md").read_text()
    code = text.split("## From Python\n\n```python\n")[1].split("```")[0]
    code = code.replace('duration="40 ms")', 'duration="10 ms", n_axial=4, n_bending=2)')
    assert "n_axial=4" in code
    monkeypatch.chdir(files)
    exec(compile(code, "howto_pulse.md", "exec"), {})


def test_the_material_how_to_runs():
    # docs/components.md's Python blocks, as written, in order: the law (the same energy as
    # docs/examples/strain_stiffening.py, which tests/test_components.py fits), a solve with
    # it, and the fit's Problem (built from a small synthetic drop test; the fit itself is
    # test_components'), with the solve made small; then the seat of one's own (the same
    # force and energy as docs/examples/stiffening_foam.py, which test_components runs) and
    # the restraint of one's own (test_components' Harness)
    text = (ROOT / "docs" / "components.md").read_text()
    blocks = [b.split("```")[0] for b in text.split("```python\n")[1:]]
    assert len(blocks) == 5
    foam = (ROOT / "docs" / "examples" / "stiffening_foam.py").read_text()
    for line in blocks[3].splitlines()[3:]:
        assert line.split("#")[0].strip() in foam, line
    # the restraint of one's own: the class tests/test_components.py checks, line by line
    tested = (ROOT / "tests" / "test_components.py").read_text()
    for line in blocks[4].splitlines():
        assert line.split("#")[0].strip() in tested, line
    example = (ROOT / "docs" / "examples" / "strain_stiffening.py").read_text()
    assert "return eps**2 / 2 - self.beta * eps**3 / 3" in blocks[0] and example
    assert "return eps**2 / 2 - self.beta * eps**3 / 3" in example
    run = blocks[1].replace("n_axial=16, n_bending=8", "n_axial=4, n_bending=2")
    assert "n_axial=4" in run
    fit = blocks[2].split("result = sj.fit(problem)")[0]
    names: dict = {}
    exec(compile(blocks[0] + run, "components.md", "exec"), names)
    ts = np.linspace(0.001, 0.010, 10)
    names["drop_tests"] = (
        sj.SeriesData(
            id="drop",
            pulse=sj.half_sine(16, "20 ms"),
            times=ts,
            channels={"base_force": np.asarray(names["r"].base_force)[:10]},
            sigmas={"base_force": "50 N"},
        ),
    )
    exec(compile(fit, "components.md", "exec"), names)
    assert names["problem"].names == ["E", "material.beta"]
