"""The documentation site builds (``mkdocs build --strict``, mkdocs.yml): every page, link and
reference resolves, the API reference holds every public name and the CLI reference every
command, and the tutorials (the notebooks) run top to bottom in smoke mode, executed by
mkdocs-jupyter with errors not allowed, so a failing notebook fails the build."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import spinejax as sj
from spinejax._cli.main import build_parser

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9]*.py"))
# the notebooks that draw figures under their cells, and how many
DRAWS = {"01_paper.py": 1, "03_uncertainty.py": 4}

# one build for the file: each notebook is a fresh kernel (JAX and spinejax imported cold)
# drawing its figures
pytestmark = pytest.mark.verification


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    nb_out = tmp_path_factory.mktemp("nb")
    env = dict(os.environ, SPINEJAX_SMOKE="1", SPINEJAX_NB_OUT=str(nb_out), NO_MKDOCS_2_WARNING="1")
    env.pop("MPLBACKEND", None)  # the kernel's own inline backend shows the figures
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    return out


def test_the_site_builds_with_every_page(site):
    pages = ("guide", "formats", "model", "paper_comparison", "refinements", "fit", "data")
    for page in (*pages, "changelog"):
        assert (site / page / "index.html").is_file(), page
    # the README is the home page, its links rewritten to the site's pages
    home = (site / "index.html").read_text()
    assert 'href="guide/"' in home and 'href="docs/' not in home
    assert 'src="figures/fig4_fibre_stress.png"' in home


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_each_tutorial_ran_in_smoke_mode(site, nb):
    page = (site / "tutorials" / nb.stem / "index.html").read_text()
    # executed: the cells carry their printed output, and the figures drawn under a cell
    # are on the page (a failing cell would have failed the build: allow_errors is false)
    assert 'class="jp-RenderedText jp-OutputArea-output"' in page, nb.name
    if nb.name in DRAWS:
        assert page.count('src="data:image/png') >= DRAWS[nb.name], nb.name


def test_api_reference_holds_every_public_name(site):
    page = (site / "api" / "index.html").read_text()
    ids = set(re.findall(r'id="spinejax\.([A-Za-z_0-9]+)"', page))
    missing = sorted(set(sj.__all__) - ids)
    assert not missing, missing


def test_cli_reference_holds_every_command(site):
    page = (site / "cli" / "index.html").read_text()
    sub = next(a for a in build_parser()._actions if hasattr(a, "choices") and a.choices)
    for name in sub.choices:
        assert f"spinejax {name}" in page and f"usage: spinejax {name}" in page, name
