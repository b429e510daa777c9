"""Ctrl-C on the console script (issue 25, items 4 and 5): SIGINT at any moment of a
command (importing, tracing, compiling, writing) ends it within a second with status 130
and one line on stderr saying what is true, and leaves nothing half-written.

Each case runs this tree's launcher in a subprocess (``helpers.interrupt_cli``: stderr on a
pseudo-terminal, where the CLI prints its status lines as it does for a user) and sends
SIGINT at the moment a status line, the output's staging folder, the traced-program cache
or the process's threads mark. Small models, and moments that come early: each case costs
an import and at most one compile. The Monte Carlo run interrupted after a chunk and
resumed is in test_uq.py, where the resume reuses that file's compiled solve.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import pytest
from helpers import interrupt_cli, thread_count

REPO = Path(__file__).resolve().parents[1]
FAST = ["--duration-ms", "5", "--n-axial", "8", "--n-bending", "4"]
# the longest a case may take to answer SIGINT ("within a second or two"): the new handler
# answered every moment measured in 0.01-0.3 s; the old one took 2-3.4 s in a compile
ANSWER_S = 1.0
MC_BODY = """
[forcing]
gz = 20
[properties]
E = {dist = "lognormal", median = "10000 psi", gsd = 1.2}
"""

pytestmark = pytest.mark.skipif(
    not Path("/proc/self/task").is_dir(), reason="needs Linux /proc and pseudo-terminals"
)


def _staging(cwd: Path, name: str) -> Callable[[int, str], bool]:
    """The moment the staging folder of ``--out name`` exists (the command is computing)."""
    return lambda pid, text: any(p.name.startswith(f".{name}.partial-") for p in cwd.iterdir())


def _status(line: str) -> Callable[[int, str], bool]:
    """The moment the CLI prints this status line on stderr."""
    return lambda pid, text: line in text


def _importing() -> Callable[[int, str], bool]:
    """The moment the launcher's interrupt thread, the process's first, runs: JAX is still
    being imported."""
    return lambda pid, text: thread_count(pid) >= 2


def _compiling(cache: Path, name: str) -> Callable[[int, str], bool]:
    """A second into XLA's compile of the program ``name``: spinejax._solve.programs stores the
    traced program just before XLA compiles it, in C++, while a Python signal handler waits
    (with XLA's default flags the 32/32-mode solve compiles for 7 s on the CI VM)."""
    seen: list[float] = []

    def at(pid: int, text: str) -> bool:
        if not seen and any((cache / "programs").glob(f"{name}-*.jaxexport")):
            seen.append(time.monotonic())
        return bool(seen) and time.monotonic() - seen[0] >= 1.0

    return at


def _entries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# XLA's default flags (the suite's make compiles quick): the old handler waited out this
# compile (2-3.4 s to answer) or crashed in it (status -11)
SLOW_COMPILE = {"XLA_FLAGS": ""}


@pytest.mark.parametrize(
    "extra, moment, env, prog",
    [
        pytest.param(FAST, "importing", {}, "spinejax", id="importing"),
        pytest.param(FAST, "spinejax: solving", {}, None, id="tracing"),
        # the two moments inside XLA's compile at its default flags (each a 32/32-mode
        # compile in a fresh process, ~7 s): the verification tier's, beside the fast tier's
        # three moments of the same handler
        pytest.param(
            ["--duration-ms", "5"],
            "solve",
            SLOW_COMPILE,
            None,
            id="compiling",
            marks=pytest.mark.verification,
        ),
        pytest.param(  # was "pure virtual method called" and status 134
            ["--duration-ms", "5", "--kinematics", "exact"],
            "solve",
            SLOW_COMPILE,
            None,
            id="compiling-exact",
            marks=pytest.mark.verification,
        ),
        # the summary, the DRI, timeseries.csv and response.png are being made
        pytest.param(FAST, "spinejax: solved; writing", {}, None, id="writing"),
    ],
)
def test_simulate_interrupted_at_any_moment_writes_nothing(tmp_path, extra, moment, env, prog):
    work, cache = tmp_path / "work", tmp_path / "cache"  # a cold cache: every program compiles
    work.mkdir()
    at = (
        _importing()
        if moment == "importing"
        else _status(moment)
        if moment.startswith("spinejax")
        else _compiling(cache, moment)
    )
    code, lines, seconds = interrupt_cli(
        ["simulate", *extra, "--out", "run"], work, at, SPINEJAX_CACHE_DIR=str(cache), **env
    )
    prog = prog or "spinejax simulate"
    assert (code, lines) == (130, [f"{prog}: error: interrupted; nothing was written"])
    assert seconds < ANSWER_S, seconds
    assert _entries(work) == []  # no folder, no staging folder, nothing beside
    # nothing half-written in the cache either (a traced program is written whole or not)
    assert not [p for p in cache.rglob(".*")]


def test_fit_interrupted_while_fitting_writes_nothing(tmp_path):
    code, lines, seconds = interrupt_cli(
        ["fit", str(REPO / "fit" / "literature_soft.toml"), "--out", "fitted"],
        tmp_path,
        _staging(tmp_path, "fitted"),
    )
    assert (code, lines) == (130, ["spinejax fit: error: interrupted; nothing was written"])
    assert seconds < ANSWER_S, seconds
    assert _entries(tmp_path) == []


@pytest.mark.verification  # the handler of the fit and simulate cases, in another command
def test_sensitivity_interrupted_while_differentiating_writes_nothing(tmp_path, uq_small):
    (tmp_path / "spec.toml").write_text(uq_small(MC_BODY, outputs='["peak_stress_total"]'))
    code, lines, seconds = interrupt_cli(
        ["sensitivity", "spec.toml", "--out", "sens", "--quiet"],
        tmp_path,
        _staging(tmp_path, "sens"),
    )
    assert (code, lines) == (
        130,
        ["spinejax sensitivity: error: interrupted; nothing was written"],
    )
    assert seconds < ANSWER_S, seconds
    assert _entries(tmp_path) == ["spec.toml"]


@pytest.mark.verification  # the same, in a fourth command (the fast tier resumes in test_uq)
def test_mc_interrupted_before_its_first_chunk_leaves_nothing(tmp_path, uq_small):
    # issue 25.4: this left an empty chunks/ that both reruns refused
    (tmp_path / "spec.toml").write_text(uq_small(MC_BODY, outputs='["peak_stress_total"]'))
    argv = ["mc", "spec.toml", "--n", "32", "--chunk", "8", "--out", "run", "--quiet"]
    code, lines, seconds = interrupt_cli(
        argv, tmp_path, lambda pid, text: (tmp_path / "run").exists()
    )
    assert (code, lines) == (
        130,
        [
            "spinejax mc: error: interrupted; no chunk had finished, so nothing was written: "
            "the same command starts afresh"
        ],
    )
    assert seconds < ANSWER_S, seconds
    assert _entries(tmp_path) == ["spec.toml"]


def test_in_process_an_interrupted_write_keeps_the_previous_file(tmp_path):
    # the Python API's KeyboardInterrupt: whole_file and staged_output remove what they
    # had not finished, and the note (the CLI's line) says what was kept
    from spinejax._misc import (
        NOTHING_WRITTEN,
        begin_command,
        interrupt_note,
        staged_output,
        whole_file,
    )

    manifest = tmp_path / "manifest.json"
    manifest.write_text("the previous one")
    with pytest.raises(KeyboardInterrupt), whole_file(manifest) as fh:
        fh.write(b"half of the new")
        raise KeyboardInterrupt
    assert manifest.read_text() == "the previous one"
    assert _entries(tmp_path) == ["manifest.json"]
    begin_command("spinejax test")
    assert interrupt_note() == NOTHING_WRITTEN
    with pytest.raises(KeyboardInterrupt), staged_output(tmp_path / "new" / "run", []) as tmp:
        (tmp / "summary.json").write_text("{")
        raise KeyboardInterrupt
    assert _entries(tmp_path) == ["manifest.json"]  # nor the folder made for it
    assert interrupt_note() == NOTHING_WRITTEN
    with staged_output(tmp_path / "run", []) as tmp:
        (tmp / "summary.json").write_text("{}")
    assert interrupt_note() == f"{str(tmp_path / 'run')!r} was already written complete"
    assert _entries(tmp_path) == ["manifest.json", "run"]
