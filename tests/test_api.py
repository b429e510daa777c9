"""The package's contract with its users and maintainers: what importing it does, the
version, docstrings on the public API, public names only in notebooks and docs, and the
layout rules of issue 11 (module size, imports across subpackages, no imports in functions).
"""

from __future__ import annotations

import ast
import importlib.metadata
import inspect
import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import spinejax as sj

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "spinejax"
SUBPACKAGES = ("_uq", "_fit", "_sensitivity", "_report", "_cli")
MAX_MODULE_LINES = 550
# Optional heavy dependencies a function may import where it needs them (import cost, or
# not needed by most users); anything else is imported at the top of its module.
LOCAL_IMPORT_ALLOWED = (
    "arviz",
    "blackjax",
    "corner",
    "matplotlib",
    "pandas",
    "pyarrow",
    "SALib",
    "scipy",
    "tqdm",
    "jax.experimental",
)
PRIVATE_REFERENCE = re.compile(r"spinejax\._|from spinejax\._|sj\._")


def _modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


# ---- import-time behaviour --------------------------------------------------------------


def test_import_enables_x64_and_leaves_the_environment_alone():
    # Importing spinejax turns on float64 (documented in spinejax/__init__.py and the
    # README: the science needs it) and nothing else: the CLI's EQX_ON_ERROR / XLA_FLAGS
    # belong to the spinejax_cli launcher. A fresh interpreter, so this test's own process
    # (already configured by conftest.py) cannot hide a side effect.
    code = textwrap.dedent(
        """
        import json, os
        before = dict(os.environ)
        import jax, jax.numpy as jnp, spinejax
        after = dict(os.environ)
        changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
        print(json.dumps(dict(
            changed=changed, eqx=after.get("EQX_ON_ERROR"), xla=after.get("XLA_FLAGS"),
            x64=bool(jax.config.jax_enable_x64), dtype=str(jnp.zeros(()).dtype),
        )))
        """
    )
    env = {k: v for k, v in os.environ.items() if k not in ("EQX_ON_ERROR", "XLA_FLAGS")}
    env.pop("JAX_ENABLE_X64", None)
    proc = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["changed"] == [], f"import spinejax changed os.environ: {got['changed']}"
    assert got["eqx"] is None and got["xla"] is None
    assert got["x64"] and got["dtype"] == "float64"


def test_version_comes_from_the_installed_metadata():
    assert sj.__version__ == importlib.metadata.version("spinejax")


# ---- the public API ---------------------------------------------------------------------


def _public_names() -> list[str]:
    """Every name ``spinejax/__init__.py`` re-exports (``from .x import Name as Name``,
    or any other import of a name without a leading underscore)."""
    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    names = []
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level >= 1:
            for alias in node.names:
                name = alias.asname or alias.name
                if not name.startswith("_"):
                    names.append(name)
    return sorted(set(names))


def _documented_constants() -> set[str]:
    """Module-level names in spinejax/ documented as data: an assignment followed by a
    string (an attribute docstring) or preceded by a ``#:`` comment (both read by Sphinx)."""
    out = set()
    for path in _modules():
        text = path.read_text()
        lines = text.splitlines()
        body = ast.parse(text).body
        for i, node in enumerate(body):
            if isinstance(node, ast.Assign):
                targets = [t.id for t in node.targets if isinstance(t, ast.Name)]
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                targets = [node.target.id]
            else:
                continue
            following = body[i + 1] if i + 1 < len(body) else None
            has_docstring = (
                isinstance(following, ast.Expr)
                and isinstance(following.value, ast.Constant)
                and isinstance(following.value.value, str)
            )
            above = lines[node.lineno - 2].strip() if node.lineno >= 2 else ""
            if has_docstring or above.startswith("#:"):
                out.update(targets)
    return out


def _auto_docstring(obj) -> bool:
    """Whether a class's docstring is the one dataclasses (and so eqx.Module) generate
    when the author wrote none: ``Name(field, ...)``."""
    doc = obj.__dict__.get("__doc__")
    return not doc or doc.startswith(f"{obj.__name__}(")


def test_all_is_the_reexports_and_nothing_else_is_public():
    # issue 31: `sj.jax` was a public name and there was no __all__
    assert sorted(sj.__all__) == _public_names()
    loose = [n for n in dir(sj) if not n.startswith("_") and n not in sj.__all__]
    # the subpackages' modules are attributes once imported; they are private (underscored)
    assert not loose, loose


def test_every_public_name_has_a_docstring():
    names = _public_names()
    assert len(names) > 20  # the parse found the re-exports
    constants = _documented_constants()
    missing = []
    for name in names:
        obj = getattr(sj, name)
        if inspect.isclass(obj):
            if _auto_docstring(obj):
                missing.append(name)
        elif inspect.isroutine(obj) or inspect.ismodule(obj) or callable(obj):
            if not (inspect.getdoc(obj) or "").strip():
                missing.append(name)
        elif name not in constants:
            missing.append(f"{name} (data: give it an attribute docstring or a '#:' comment)")
    assert not missing, "public names without a docstring: " + ", ".join(missing)


def _user_facing_files() -> list[Path]:
    files = [ROOT / "README.md", ROOT / "fit" / "README.md", ROOT / "data" / "README.md"]
    files += sorted((ROOT / "notebooks").glob("*.py")) + sorted((ROOT / "docs").glob("*.md"))
    return [f for f in files if f.exists()]


def test_notebooks_and_docs_use_public_names_only():
    offenders = []
    for path in _user_facing_files():
        for n, line in enumerate(path.read_text().splitlines(), start=1):
            if PRIVATE_REFERENCE.search(line):
                offenders.append(f"{_rel(path)}:{n}: {line.strip()}")
    assert not offenders, "private spinejax names in notebooks/docs:\n" + "\n".join(offenders)


def test_links_between_the_docs_resolve():
    # README, docs/ and the folders' READMEs link each other by relative path (the README
    # is one screen that links into docs/): every such link names a file that exists
    link = re.compile(r"\]\(([^)\s]+)\)")
    files = _user_facing_files() + [ROOT / "CHANGELOG.md"]
    broken = []
    for path in files:
        for target in link.findall(path.read_text()):
            if target.startswith(("http://", "https://", "#", "mailto:")):
                continue
            if not (path.parent / target.split("#")[0]).exists():
                broken.append(f"{_rel(path)}: {target}")
    assert not broken, "links to files that do not exist:\n" + "\n".join(broken)


# ---- layout rules -----------------------------------------------------------------------


def test_no_module_is_too_long():
    long = {
        _rel(p): n for p in _modules() if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES
    }
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"


def _dotted(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(path: Path, node: ast.ImportFrom) -> str:
    """The absolute module a ``from X import ...`` in ``path`` imports from."""
    if node.level == 0:
        return node.module or ""
    package = _dotted(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    base = package[: len(package) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _group(module: str) -> str | None:
    """The part of spinejax a module belongs to: one of SUBPACKAGES, 'core' (top-level
    modules and the package itself), or None outside spinejax."""
    parts = module.split(".")
    if parts[0] != "spinejax":
        return None
    if len(parts) > 1 and parts[1] in SUBPACKAGES:
        return parts[1]
    return "core"


def _cross_imports():
    """(file, line, source module, imported name, target group) of every import in spinejax/
    from a part of the package other than the importing file's own."""
    for path in _modules():
        own = _group(_dotted(path))
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                source = _resolve(path, node)
                names = [a.name for a in node.names]
            elif isinstance(node, ast.Import):
                source, names = "", [a.name for a in node.names]
            else:
                continue
            if isinstance(node, ast.Import):
                for name in names:
                    target = _group(name)
                    if target is not None and target != own:
                        yield path, node.lineno, name, "", target
                continue
            target = _group(source)
            if target is not None and target != own:
                for name in names:
                    yield path, node.lineno, source, name, target


def test_no_private_name_is_imported_across_subpackages():
    # Each subpackage's __init__.py re-exports what the rest of spinejax may use; the
    # top-level core modules are read through their names without a leading underscore.
    bad = []
    for path, line, source, name, target in _cross_imports():
        dunder = name.startswith("__") and name.endswith("__")  # __version__ is public
        if name.startswith("_") and not dunder:
            bad.append(f"{_rel(path)}:{line}: from {source} import {name}")
    assert not bad, "private names imported across subpackages:\n" + "\n".join(bad)


def test_subpackages_are_used_through_their_init():
    # ``from .._uq import Spec``, not ``from .._uq.spec import Spec``: a subpackage's modules
    # are its own business, its __init__.py is its interface.
    bad = []
    for path, line, source, name, target in _cross_imports():
        if target in SUBPACKAGES and source != f"spinejax.{target}":
            bad.append(f"{_rel(path)}:{line}: from {source} import {name}")
    assert not bad, "imports reaching into another subpackage's modules:\n" + "\n".join(bad)


def _import_graph() -> dict[str, set[str]]:
    """Module -> the spinejax modules it imports, anywhere in its file (``TYPE_CHECKING``
    blocks too): ``from P import m`` of a submodule m is an import of P.m, of a name one of
    P itself."""
    known = {_dotted(p) for p in _modules()}
    graph: dict[str, set[str]] = {}
    for path in _modules():
        me, out = _dotted(path), set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                source = _resolve(path, node)
                for a in node.names:
                    sub = f"{source}.{a.name}"
                    out.add(sub if sub in known else source)
            elif isinstance(node, ast.Import):
                out |= {a.name for a in node.names}
        graph[me] = {m for m in out if m in known and m != me}
    return graph


def test_no_import_circle():
    # No module imports, through any chain, a module that imports it (issue 30: _model and
    # _dynamics did, one of them under TYPE_CHECKING). Strongly connected components of the
    # import graph (Tarjan's algorithm): every one must be a single module.
    graph = _import_graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not circles, f"import circles: {circles}"


def _allowed_locally(module: str) -> bool:
    return any(module == m or module.startswith(m + ".") for m in LOCAL_IMPORT_ALLOWED)


def test_no_imports_inside_functions():
    # Imports inside functions were how cycles got dodged; the module structure fixes those.
    # Only optional heavy dependencies may be imported where they are used.
    bad = {}
    for path in _modules():
        tree = ast.parse(path.read_text())
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.Import):
                    modules = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom):
                    modules = [_resolve(path, node)]
                else:
                    continue
                for m in modules:
                    # keyed by place: an import in a nested function is reported once, under
                    # the innermost function (ast.walk reaches it last)
                    if not _allowed_locally(m):
                        bad[(_rel(path), node.lineno, m)] = fn.name
    shown = [f"{f}:{n}: {fn}() imports {m}" for (f, n, m), fn in sorted(bad.items())]
    assert not shown, "imports inside functions:\n" + "\n".join(shown)


@pytest.mark.parametrize("name", ["EQX_ON_ERROR", "XLA_FLAGS"])
def test_the_cli_launcher_sets_its_environment_itself(name):
    # The settings moved from spinejax/__init__.py to the console-script launcher, which
    # keeps a value the user set.
    import spinejax_cli

    env: dict[str, str] = {}
    spinejax_cli.configure_environment(env)
    assert name in env
    env = {"EQX_ON_ERROR": "raise", "XLA_FLAGS": "--xla_force_host_platform_device_count=3"}
    spinejax_cli.configure_environment(env)
    assert env == {"EQX_ON_ERROR": "raise", "XLA_FLAGS": "--xla_force_host_platform_device_count=3"}
