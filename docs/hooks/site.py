"""mkdocs hooks of the documentation site (mkdocs.yml): the pages made from files that live
elsewhere in the repository, so that each text has one copy.

- ``index.md`` is the README, ``fit.md`` / ``data.md`` / ``changelog.md`` the folders'
  READMEs and the changelog; their links are rewritten to the site's pages. The tutorials
  are the notebooks (``docs/tutorials/*.py`` link to ``notebooks/``), rendered and executed
  by mkdocs-jupyter in their smoke mode (``SPINEJAX_SMOKE=0`` in the environment: in full).
- ``api.md``: every public name of ``spinejax`` (``spinejax.__all__``), grouped by the
  layer it comes from, each rendered from its docstring by mkdocstrings.
- ``cli.md``: every command's ``--help``, from the argparse parsers themselves.

The numerical and reference tables inside the pages are written by ``docs/tables.py``.
"""

from __future__ import annotations

import argparse
import inspect
import os
import re
from pathlib import Path

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[2]

# repository path (from the root) -> the site's page
_PAGES = {
    "README.md": "index.md",
    "fit/README.md": "fit.md",
    "data/README.md": "data.md",
    "CHANGELOG.md": "changelog.md",
}

# the room a public name comes from (its defining module) -> the API page's section, in the
# page's order; a name from no listed room (the shared modules, plain constants) goes to the
# last
_SECTIONS = [
    ("spinejax._inputs", "Inputs: the column's properties and the pulses"),
    (
        "spinejax._components",
        "Model components: the material, the seat, the restraint, the kinematics, the head",
    ),
    ("spinejax._model", "The modal model"),
    ("spinejax._solve", "The solve: options, single and batch solves"),
    ("spinejax._outputs", "Outputs: the response"),
    ("spinejax._fit", "Identification: campaigns, fits, posteriors, experiment design"),
    ("spinejax._uq", "Monte Carlo"),
    ("spinejax._sensitivity", "Sensitivity"),
    ("spinejax._report", "Reports and figures"),
    ("spinejax._errors", "Errors and warnings"),
    ("spinejax._cli", "Command line"),
    ("spinejax", "Shared: units, the DRI, observables, constants"),
]


def _relink(text: str, page: str) -> str:
    """Links of a page moved to ``page`` (a repository path) rewritten for the site: a link
    to a file that is a page becomes that page's, ``docs/x`` becomes ``x``."""
    here = (ROOT / page).parent

    def one(m: re.Match) -> str:
        target = m.group(1)
        if target.startswith(("http://", "https://", "#", "mailto:")):
            return m.group(0)
        path, _, anchor = target.partition("#")
        rel = (here / path).resolve().relative_to(ROOT).as_posix()
        if rel in _PAGES:
            new = _PAGES[rel]
        elif rel.startswith("docs/"):
            new = rel[len("docs/") :]
        else:
            return m.group(0)
        return f"]({new}{'#' + anchor if anchor else ''})"

    return re.sub(r"\]\(([^)\s]+)\)", one, text)


def _section(module: str) -> str:
    for prefix, title in _SECTIONS:
        if module == prefix or module.startswith(prefix + "."):
            return title
    return _SECTIONS[-1][1]


def api_page() -> str:
    import spinejax

    groups: dict[str, list[str]] = {title: [] for _, title in _SECTIONS}
    for name in spinejax.__all__:
        obj = getattr(spinejax, name)
        module = getattr(obj, "__module__", None)
        if not isinstance(module, str) or not module.startswith("spinejax"):
            module = "spinejax"  # constants: their section is the model's
        groups[_section(module)].append(name)

    # in each section the functions first, then the classes, then the constants (each in
    # the order of __all__)
    def kind(name: str) -> int:
        obj = getattr(spinejax, name)
        return 1 if inspect.isclass(obj) else 0 if callable(obj) else 2

    groups = {t: sorted(names, key=kind) for t, names in groups.items()}
    out = [
        "# Python API",
        "",
        "Every public name of `spinejax` (`import spinejax as sj`), from its docstring. The "
        "modules behind them are private; this list is `spinejax.__all__`.",
        "",
    ]
    for _, title in _SECTIONS:
        names = groups[title]
        if not names:
            continue
        out += [f"## {title}", ""]
        out += [f"::: spinejax.{n}\n" for n in names]
    return "\n".join(out) + "\n"


def _help(parser: argparse.ArgumentParser) -> str:
    """The parser's own ``--help`` (its formatter kept: raw epilogs stay raw), wrapped at 80
    columns, which the site's code blocks show without scrolling."""
    before = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "80"  # argparse reads the width from the terminal's size
    try:
        return parser.format_help()
    finally:
        if before is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = before


def cli_page() -> str:
    from spinejax._cli.main import build_parser

    top = build_parser()
    out = ["# Command line", "", "Every command's `--help`, as `spinejax` prints it.", ""]
    out += ["## spinejax", "", "```text", _help(top).rstrip(), "```", ""]
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    for name, parser in sub.choices.items():
        out += [f"## spinejax {name}", "", "```text", _help(parser).rstrip(), "```", ""]
    return "\n".join(out)


def on_config(config):
    # the tutorials run in their smoke mode unless asked otherwise (SPINEJAX_SMOKE=0 runs
    # them at full resolution: minutes for the Monte Carlo notebook); the kernels that
    # mkdocs-jupyter starts inherit the variable
    os.environ.setdefault("SPINEJAX_SMOKE", "1")
    return config


def on_files(files: Files, config) -> Files:
    for src, page in _PAGES.items():
        files.append(File.generated(config, page, content=_relink((ROOT / src).read_text(), src)))
    files.append(File.generated(config, "api.md", content=api_page()))
    files.append(File.generated(config, "cli.md", content=cli_page()))
    return files


def on_page_markdown(markdown: str, page, config, files) -> str:
    src = page.file.src_uri
    if src.endswith(".md") and (ROOT / "docs" / src).exists():
        return _relink(markdown, f"docs/{src}")
    return markdown
