"""The one writer of the docs' generated tables: each is made from the code (every property,
every ``[model]`` key) or from the JSON a benchmark wrote (``benchmarks/results/``), and
sits in its page between ``<!-- table:NAME:start ... -->`` and ``<!-- table:NAME:end -->``.

    python docs/tables.py          # rewrite every table in docs/*.md and fit/README.md
    python docs/tables.py --check  # exit 1 naming each page whose tables are stale

``tests/test_doc_examples.py`` runs the check, so a committed table always says what its
source says now: rerun a benchmark, then this script. A table from a run names the machine
(and the commit, where the run recorded it). The tables from the code are here; those from
a run in ``table_runs.py``, the paper comparison's in ``table_paper.py``.
"""

from __future__ import annotations

import dataclasses
import re
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the tables' sources beside this file (importable also when this file is loaded by path)
sys.path.insert(0, str(Path(__file__).resolve().parent))

import table_paper  # noqa: E402
import table_runs  # noqa: E402
import table_verification  # noqa: E402


def properties() -> str:
    from spinejax import PROPERTY_FIELDS
    from spinejax._inputs.properties import property_unit

    rows = ["| name | unit kind | SI unit | what |", "| --- | --- | --- | --- |"]
    for name, (kind, what) in PROPERTY_FIELDS.items():
        unit = property_unit(name).strip() or "1"
        rows.append(f"| `{name}` | {kind} | {unit} | {what} |")
    return "\n".join(rows)


def model() -> str:
    import spinejax as sj

    rows = ["| key | kind | default | what |", "| --- | --- | --- | --- |"]
    for f in dataclasses.fields(sj.SolveOptions):
        meta = f.metadata
        if not meta.get("file", meta.get("cli", True)):
            continue  # not settable from a file (arrays, objects: the Python API's)
        default = f.default
        shown = "unset" if default is None else default
        if meta.get("kind") == "time" and default is not None:
            shown = f'"{float(default) * 1e3:g} ms"'
        elif isinstance(default, str):
            shown = f'"{default}"'
        elif isinstance(getattr(default, "label", None), str):  # a component, by its name
            shown = f'"{default.label}"'
        what = meta.get("help", "")
        if meta.get("choices"):
            what += ": " + ", ".join(f"`{c}`" for c in meta["choices"])
        rows.append(f"| `{f.name}` | {meta.get('kind')} | {shown} | {what} |")
    return "\n".join(rows)


def axial_frequencies() -> str:
    import math

    import spinejax as sj

    p = sj.Properties.paper_1970()
    k = float(p.E * p.A / p.L)
    spring = lambda m: math.sqrt(k / m) / (2 * math.pi)  # noqa: E731
    M, rod = float(p.M), float(p.mu * p.A * p.L)
    return "\n".join(
        [
            "| model | frequency |",
            "| --- | --- |",
            "| spring k = EA/L̄ carrying M + ½ μAL̄ (`props.lumped_axial_frequency()`) | "
            f"**{float(p.lumped_axial_frequency()):.2f} Hz** |",
            "| continuum rod with end mass, β tan β = 1/λ̄, f = βc/(2πL̄) "
            f"(`props.axial_frequency()`) | **{float(p.axial_frequency()):.2f} Hz** |",
            f"| the same spring carrying M alone / M + μAL̄ | {spring(M):.1f} Hz / "
            f"{spring(M + rod):.1f} Hz |",
        ]
    )


TABLES: dict[str, Callable[[], str]] = {
    "mc_headline": table_runs.mc_headline,
    "sobol_headline": table_runs.sobol_headline,
    "identification": table_runs.identification,
    "specimens_fit": table_runs.specimens_fit,
    "specimens_cost": table_runs.specimens_cost,
    "exact_cost": table_runs.exact_cost,
    "accuracy": table_runs.accuracy,
    "validity": table_runs.validity,
    "paper_stress": table_paper.paper_stress,
    "paper_points": table_paper.paper_points,
    "paper_bending_share": table_paper.paper_bending_share,
    "paper_base_force": table_paper.paper_base_force,
    "paper_head_force": table_paper.paper_head_force,
    "paper_deflection": table_paper.paper_deflection,
    "paper_validity": table_paper.paper_validity,
    "paper_dri": table_paper.paper_dri,
    "mode_convergence": table_runs.mode_convergence,
    "domain_map": table_runs.domain_map,
    "verification": table_verification.verification,
    "exact_checks": table_verification.exact_checks,
    "early_response": table_verification.early_response,
    "components_checks": table_verification.components,
    "properties": properties,
    "axial_frequencies": axial_frequencies,
    "model": model,
    "mc_throughput": table_runs.mc_throughput,
    "cold_start": table_runs.cold_start,
    "refinements": table_runs.refinements,
    "issue13": table_runs.issue13,
    "coverage_drop": table_runs.coverage_drop,
    "design_table": table_runs.design_table,
}


def filled(text: str) -> str:
    """``text`` with every marked table rewritten from its source."""

    def one(m: re.Match) -> str:
        name = m.group(1)
        if name not in TABLES:
            raise SystemExit(f"unknown table {name!r}; expected one of {sorted(TABLES)}")
        return f"{m.group(0).split(chr(10))[0]}\n{TABLES[name]()}\n<!-- table:{name}:end -->"

    return re.sub(
        r"<!-- table:(\w+):start[^>]*-->\n.*?<!-- table:\1:end -->", one, text, flags=re.S
    )


def pages() -> list[Path]:
    """The pages with tables: docs/*.md and the READMEs the site shows (docs/hooks/site.py)."""
    return sorted((ROOT / "docs").glob("*.md")) + [ROOT / "fit" / "README.md"]


def stale() -> list[str]:
    """The pages whose committed tables differ from what their sources give now."""
    return [str(p.relative_to(ROOT)) for p in pages() if filled(p.read_text()) != p.read_text()]


def main(argv: list[str]) -> int:
    if argv == ["--check"]:
        bad = stale()
        for name in bad:
            print(f"{name}: a generated table is stale: run python docs/tables.py")
        return 1 if bad else 0
    if argv:
        print(__doc__)
        return 2
    for p in pages():
        new = filled(p.read_text())
        if new != p.read_text():
            p.write_text(new)
            print(f"wrote {p.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
