"""The disk cache of traced programs (spinejax._solve.programs, the CLI's warm start): a stored
program gives the jitted function's numbers bit for bit, is reused for new parameter
values, is stored again for a new shape or a damaged file, and anything that cannot be
exported runs through jax.jit unchanged."""

import json
import os
import subprocess
import sys
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from canonical import TINY

import spinejax as sj
from spinejax._solve.programs import Program, program_cache

# Run where equinox's checks are NaN-valued (EQX_ON_ERROR is read at import: the suite's
# own processes keep 'raise'), as the console script runs. argv: the cache folder, output.
_SCRIPT = """
import json, sys
from pathlib import Path

import numpy as np

import spinejax as sj
from spinejax._fit.optimise import _solve_chunk
from spinejax._solve.programs import program_cache
from spinejax._solve.solve import _solve_program

folder, out = Path(sys.argv[1]), Path(sys.argv[2])
opts = sj.SolveOptions(duration="10 ms", n_save=6, n_axial=5, n_bending=3)
p, pulse = sj.Properties.paper_1970(), sj.constant(20.0)
stiffer = p.replace(E=1.3 * p.E)


def channels(r):
    return {c: np.asarray(getattr(r, c)).tolist() for c in ("head_force", "midspan_deflection")}


def files():
    return sorted(f.name for f in folder.iterdir())


res = {"jit": channels(sj.simulate(p, pulse, options=opts))}
res["jit_stiffer"] = channels(sj.simulate(stiffer, pulse, options=opts))
with program_cache(folder):
    res["exported"] = channels(sj.simulate(p, pulse, options=opts))
    res["files_1"] = files()
    res["exported_stiffer"] = channels(sj.simulate(stiffer, pulse, options=opts))
    res["files_2"] = files()  # new values, same program
    _solve_program._loaded.clear()  # as a new process: read from the disk
    r = sj.simulate(p, pulse, options=opts)
    res["loaded"], res["kinematics"] = channels(r), r.kinematics
    res["loaded_ok"] = bool(r.ok)
    (stored,) = folder.glob("solve-*.jaxexport")
    stored.write_bytes(stored.read_bytes()[:100])  # damaged: exported again
    _solve_program._loaded.clear()
    res["repaired"] = channels(sj.simulate(p, pulse, options=opts))
    res["repaired_size"] = stored.stat().st_size
    sj.simulate(p, pulse, options=opts.replace(n_axial=6))  # a new shape
    res["files_3"] = files()

# a fit: the batched Levenberg-Marquardt program (LAPACK's QR inside), stored and loaded
prob, _, _ = sj.load_campaign(Path(sys.argv[3]) / "fit" / "literature_soft.toml")
res["fit_jit"] = sj.fit(prob, multistart=2, profile=False).estimate
with program_cache(folder):
    sj.fit(prob, multistart=2, profile=False)
    _solve_chunk._loaded.clear()
    res["fit_loaded"] = sj.fit(prob, multistart=2, profile=False).estimate
    res["files_4"] = files()
out.write_text(json.dumps(res))
"""

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.verification  # a fresh interpreter exporting a solve and a fit
def test_stored_programs_match_the_jitted_ones_bit_for_bit(tmp_path):
    (tmp_path / "run.py").write_text(_SCRIPT)
    folder = tmp_path / "programs"
    proc = subprocess.run(
        [
            sys.executable,
            str(tmp_path / "run.py"),
            str(folder),
            str(tmp_path / "o.json"),
            str(ROOT),
        ],
        env=dict(os.environ, EQX_ON_ERROR="nan"),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    r = json.loads((tmp_path / "o.json").read_text())
    # the same StableHLO compiled by the same XLA: identical numbers, not merely close
    for key in ("exported", "loaded", "repaired"):
        assert r[key] == r["jit"], key
    assert r["exported_stiffer"] == r["jit_stiffer"] != r["jit"]
    assert r["loaded_ok"] and r["kinematics"] == "moderate"
    (name,) = r["files_1"]
    assert name.startswith("solve-") and name.endswith(".jaxexport")
    assert r["files_2"] == r["files_1"]  # a new E is a new argument value, not a new program
    assert r["repaired_size"] > 10_000
    assert len(r["files_3"]) == 2  # 6 axial modes: another program
    assert r["fit_loaded"] == r["fit_jit"]
    assert sum(f.startswith("fit_batch-") for f in r["files_4"]) == 1


def test_a_program_with_host_callbacks_runs_through_jit(tmp_path, monkeypatch):
    # jax.export refuses a program with a host callback: the cache says so once (a marker
    # file) and the jitted function runs, with its numbers, compiled once.
    def fn(x):
        y = jax.pure_callback(np.sin, jax.ShapeDtypeStruct(x.shape, x.dtype), x)
        return 2.0 * y

    program = Program("callback_probe", fn)
    x = jnp.linspace(0.0, 1.0, 5)
    ref = program(x)
    monkeypatch.setenv("EQX_ON_ERROR", "nan")  # what the cache reads; equinox read 'raise'
    with program_cache(tmp_path):
        got = program(x)
    assert [f.suffix for f in tmp_path.iterdir()] == [".unexportable"]
    np.testing.assert_array_equal(np.asarray(got), 2.0 * np.sin(np.asarray(x)))
    np.testing.assert_array_equal(np.asarray(got), np.asarray(ref))
    assert program.jit._cached._cache_size() == 1  # the same compiled program
    monkeypatch.setenv("EQX_ON_ERROR", "raise")
    with program_cache(tmp_path / "off"):  # inactive: nothing is written
        program(x)
    assert not (tmp_path / "off").exists()


def test_solves_hold_no_host_callback_under_equinox_default(paper):
    # This process runs equinox's default EQX_ON_ERROR=raise, under which every equinox
    # runtime check is a host callback. diffrax's checks of the save times are traced as
    # NaN-valued ones instead (spinejax._checks: the save times are checked on the host),
    # so the solves are programs JAX's persistent compilation cache can store. One program
    # through each of the three places spinejax calls diffrax (the single and per-sample
    # solves in _solve.tangent, with its forward-sensitivity solve; the shared-stepping
    # batch in _solve.packed; the DRI), traced, not compiled.
    assert os.environ.get("EQX_ON_ERROR", "raise") == "raise"
    pulse = sj.constant(20.0)
    batch = eqx.tree_at(lambda p: p.E, paper, paper.E * np.linspace(0.9, 1.1, 16))
    fwd = TINY.replace(adjoint=sj.ForwardSensitivity())

    def final_force(E):
        return sj.simulate(paper.replace(E=E), pulse, options=fwd, throw=False).base_force[-1]

    programs = {
        "simulate": lambda: sj.simulate(paper, pulse, options=TINY, throw=False),
        "forward sensitivity": lambda: jax.jacfwd(final_force)(paper.E),
        "shared batch": lambda: sj.simulate_batch(batch, pulse, options=TINY, stepping="shared"),
        "dri": lambda: sj.dri(pulse),
    }
    for name, run in programs.items():
        text = jax.jit(run).lower().as_text()
        assert "callback" not in text, name
