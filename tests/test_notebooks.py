"""The notebooks (jupytext percent scripts) run top to bottom in smoke mode."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

# each notebook is a fresh interpreter (JAX and spinejax imported cold) drawing figures
pytestmark = pytest.mark.verification

NB = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("[0-9]*.py"))


@pytest.mark.parametrize("path", NB, ids=[p.name for p in NB])
def test_notebook_runs_in_smoke_mode(path, tmp_path):
    env = dict(os.environ, SPINEJAX_SMOKE="1", SPINEJAX_NB_OUT=str(tmp_path), MPLBACKEND="Agg")
    proc = subprocess.run(
        [sys.executable, str(path)],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
