"""Summarise a test run recorded by benchmarks/compile_log.py:

    python benchmarks/suite_report.py DIR [--top 25] [--json OUT]

Per test file: tests, CPU seconds (the test processes' own and their subprocesses'), XLA
compiles and their CPU seconds. Then the programs: every compile, the distinct ones (by
the fingerprint of their StableHLO), the distinct programs with a loop (the solves, fits
and scans that cost seconds to compile; the rest are eager ops and small jits), how many
of those carry host callbacks (which JAX's persistent cache never stores), the compiles
of a program already compiled elsewhere in the run (another worker, another test), and
the most expensive programs with the tests that compiled them. Totals are given for the
fast tier and the verification tier (the ``verification`` marker) separately. CPU seconds
and counts are what to compare between runs on a loaded machine.
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path


def load(folder: Path) -> tuple[list[dict], list[dict]]:
    compiles, tests = [], []
    for path in sorted(folder.glob("*.jsonl")):
        for line in path.read_text().splitlines():
            if not line.strip():
                continue
            r = json.loads(line)
            r["pid"] = path.stem
            (compiles if r["kind"] == "compile" else tests).append(r)
    return compiles, tests


def summary(compiles: list[dict], tests: list[dict]) -> dict:
    tier_of = {t["nodeid"]: ("verification" if t["verification"] else "fast") for t in tests}
    files: dict[str, dict] = collections.defaultdict(
        lambda: dict(tests=0, cpu=0.0, children_cpu=0.0, compiles=0, compile_cpu=0.0, loops=0)
    )
    for t in tests:
        f = files[t["file"]]
        f["tests"] += 1
        f["cpu"] += t["cpu"]
        f["children_cpu"] += t["children_cpu"]
    for c in compiles:
        name = c["test"].split("::")[0].rsplit("/", 1)[-1] or "(outside a test)"
        f = files[name]
        f["compiles"] += 1
        f["compile_cpu"] += c["cpu"]
        f["loops"] += c["loop"]
    tiers: dict[str, dict] = {}
    for tier in ("fast", "verification"):
        ts = [t for t in tests if tier_of[t["nodeid"]] == tier]
        cs = [c for c in compiles if tier_of.get(c["test"], "fast") == tier]
        tiers[tier] = dict(
            tests=len(ts),
            cpu=sum(t["cpu"] + t["children_cpu"] for t in ts),
            compiles=len(cs),
            compile_cpu=sum(c["cpu"] for c in cs),
            distinct_loop_programs=len({c["fingerprint"] for c in cs if c["loop"]}),
        )
    by_fp: dict[str, list[dict]] = collections.defaultdict(list)
    for c in compiles:
        by_fp[c["fingerprint"]].append(c)
    loops = {fp: cs for fp, cs in by_fp.items() if cs[0]["loop"]}
    repeats = [c for cs in by_fp.values() for c in cs[1:]]
    return dict(
        files=dict(sorted(files.items(), key=lambda kv: -(kv[1]["cpu"] + kv[1]["children_cpu"]))),
        tiers=tiers,
        programs=dict(
            compiles=len(compiles),
            compile_cpu=sum(c["cpu"] for c in compiles),
            distinct=len(by_fp),
            distinct_loop=len(loops),
            distinct_loop_with_callbacks=sum(cs[0]["callbacks"] for cs in loops.values()),
            loop_compiles=sum(len(cs) for cs in loops.values()),
            loop_compile_cpu=sum(c["cpu"] for cs in loops.values() for c in cs),
            repeated_compiles=len(repeats),
            repeated_compile_cpu=sum(c["cpu"] for c in repeats),
        ),
        top=sorted(
            (
                dict(
                    name=cs[0]["name"],
                    fingerprint=fp,
                    compiles=len(cs),
                    cpu=sum(c["cpu"] for c in cs),
                    callbacks=cs[0]["callbacks"],
                    tests=sorted({c["test"] for c in cs}),
                )
                for fp, cs in loops.items()
            ),
            key=lambda r: -r["cpu"],
        ),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    s = summary(*load(a.folder))
    print(
        f"{'file':<28} {'tests':>5} {'cpu s':>8} {'subproc':>8} {'compiles':>8} "
        f"{'comp cpu':>8} {'loops':>5}"
    )
    for name, f in s["files"].items():
        print(
            f"{name:<28} {f['tests']:>5} {f['cpu']:>8.1f} {f['children_cpu']:>8.1f} "
            f"{f['compiles']:>8} {f['compile_cpu']:>8.1f} {f['loops']:>5}"
        )
    for tier, t in s["tiers"].items():
        print(
            f"tier {tier}: {t['tests']} tests, {t['cpu']:.1f} CPU s, {t['compiles']} compiles "
            f"({t['compile_cpu']:.1f} CPU s), {t['distinct_loop_programs']} distinct loop programs"
        )
    p = s["programs"]
    print(
        f"programs: {p['compiles']} compiles ({p['compile_cpu']:.1f} CPU s), {p['distinct']} "
        f"distinct; {p['distinct_loop']} distinct with a loop ({p['loop_compiles']} compiles, "
        f"{p['loop_compile_cpu']:.1f} CPU s), {p['distinct_loop_with_callbacks']} of them with "
        f"host callbacks; {p['repeated_compiles']} compiles of a program compiled before "
        f"({p['repeated_compile_cpu']:.1f} CPU s)"
    )
    for r in s["top"][: a.top]:
        where = ", ".join(t.split("::", 1)[-1] for t in r["tests"][:3])
        more = f" +{len(r['tests']) - 3}" if len(r["tests"]) > 3 else ""
        cb = " [callbacks]" if r["callbacks"] else ""
        print(f"  {r['cpu']:6.1f} s x{r['compiles']} {r['name'][:40]:<40}{cb} {where}{more}")
    if a.json:
        a.json.write_text(json.dumps(s, indent=1))


if __name__ == "__main__":
    main()
