"""The one writer of the docs' generated tables: each is made from the code (every property,
every ``[model]`` key) or from the JSON a benchmark wrote (``benchmarks/results/``), and
sits in its page between ``<!-- table:NAME:start ... -->`` and ``<!-- table:NAME:end -->``.

    python docs/tables.py          # rewrite every table in docs/*.md
    python docs/tables.py --check  # exit 1 naming each page whose tables are stale

``tests/test_doc_examples.py`` runs the check, so a committed table always says what its
source says now: rerun a benchmark, then this script. A table from a run names the machine
(and the commit, where the run recorded it).
"""

from __future__ import annotations

import dataclasses
import json
import re
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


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


def _run_line(doc: dict, source: str) -> str:
    commit = doc.get("commit")
    return (
        f"*From `{source}`: {doc['machine']}"
        + (f", commit {commit}" if commit else ", commit not recorded by that run")
        + ".*"
    )


def mc_throughput() -> str:
    doc = json.loads((RESULTS / "mc_throughput.json").read_text())
    by: dict[str, dict[int, dict]] = {}
    for r in doc["rows"]:
        by.setdefault(r["settings"], {})[r["samples"]] = r
    sizes = sorted({r["samples"] for r in doc["rows"]})
    head = " | ".join(f"samples/s, B = {b:,}" for b in sizes)
    rows = [
        f"| settings | modes, rtol | {head} | vs DOP853 | shared: peaks within |",
        "| --- | --- | " + " | ".join("---" for _ in sizes) + " | --- | --- |",
    ]
    for settings, runs in by.items():
        any_run = next(iter(runs.values()))
        rates = " | ".join(f"{runs[b]['samples_per_s']:.0f}" if b in runs else "" for b in sizes)
        vs = " / ".join(f"{runs[b]['vs_scipy']:.0f}×" for b in sizes if b in runs)
        diff = " / ".join(
            f"{runs[b]['max_rel_diff_vs_per_sample']:.1e}"
            for b in sizes
            if b in runs and "max_rel_diff_vs_per_sample" in runs[b]
        )
        modes = f"{any_run['n_axial']}/{any_run['n_bending']}, {any_run['rtol']:g}"
        rows.append(f"| {settings} | {modes} | {rates} | {vs} | {diff} |")
    base = f"scipy DOP853 baseline of the same run: {doc['scipy_dop853_s']:.3f} s a sample"
    return (
        "\n".join(rows) + f"\n\n{_run_line(doc, 'benchmarks/results/mc_throughput.json')} {base}."
    )


def cold_start() -> str:
    raw = json.loads((RESULTS / "cold_start.json").read_text())
    doc = raw if isinstance(raw, dict) else {"rows": raw}
    codes = list(dict.fromkeys(r["code"] for r in doc["rows"]))
    shown = [c.replace(" (this tree)", "") for c in codes]  # the tree of that run
    rows = [
        "| command | " + " | ".join(f"{c}: cold / warm" for c in shown) + " |",
        "| --- | " + " | ".join("---" for _ in codes) + " |",
    ]
    for command in dict.fromkeys(r["command"] for r in doc["rows"]):
        cells = []
        for c in codes:
            r = next(x for x in doc["rows"] if x["command"] == command and x["code"] == c)
            cells.append(f"{r['cold_s']:.1f} / {r['warm_s']:.1f} s ({r['ratio']:.2f}×)")
        rows.append(f"| `{command}` | " + " | ".join(cells) + " |")
    if "machine" in doc:
        return "\n".join(rows) + f"\n\n{_run_line(doc, 'benchmarks/results/cold_start.json')}"
    return "\n".join(rows) + (
        "\n\n*From `benchmarks/results/cold_start.json`, a run that recorded neither machine nor"
        " commit (the 2-core development VM, 2026-12-24; the script records both now).*"
    )


def domain_map() -> str:
    doc = json.loads((RESULTS / "domain_map.json").read_text())
    durations = sorted({r["duration_ms"] for r in doc["rows"] if r["duration_ms"] is not None})
    levels = sorted({r["gz"] for r in doc["rows"]})
    out = []
    for kin in dict.fromkeys(r["kinematics"] for r in doc["rows"]):
        out += [
            f"**{kin}** kinematics: first time outside the theory [ms] and the limit crossed",
            "",
            "| peak | constant | " + " | ".join(f"{d} ms" for d in durations) + " |",
            "| --- | --- | " + " | ".join("---" for _ in durations) + " |",
        ]
        for g in levels:
            cells = []
            for d in (None, *durations):
                r = next(
                    x
                    for x in doc["rows"]
                    if x["kinematics"] == kin and x["gz"] == g and x["duration_ms"] == d
                )
                cells.append(
                    "inside" if r["exit_ms"] is None else f"{r['exit_ms']:.1f} {r['limit']}"
                )
            out.append(f"| {g} G | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out) + "\n" + _run_line(doc, "benchmarks/results/domain_map.json")


TABLES: dict[str, Callable[[], str]] = {
    "domain_map": domain_map,
    "properties": properties,
    "model": model,
    "mc_throughput": mc_throughput,
    "cold_start": cold_start,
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
    return sorted((ROOT / "docs").glob("*.md"))


def stale() -> list[str]:
    """The pages whose committed tables differ from what their sources give now."""
    return [p.name for p in pages() if filled(p.read_text()) != p.read_text()]


def main(argv: list[str]) -> int:
    if argv == ["--check"]:
        bad = stale()
        for name in bad:
            print(f"docs/{name}: a generated table is stale: run python docs/tables.py")
        return 1 if bad else 0
    if argv:
        print(__doc__)
        return 2
    for p in pages():
        new = filled(p.read_text())
        if new != p.read_text():
            p.write_text(new)
            print(f"wrote docs/{p.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
