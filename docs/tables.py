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


def mode_convergence() -> str:
    doc = json.loads((RESULTS / "mode_convergence.json").read_text())
    rows = [
        "| supports | axial | bending | deflection | base force | fibre stress | head force "
        "| steps Dopri8 / Tsit5 |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    default = tuple(doc["default"])
    for r in doc["rows"]:
        na, nb = r["n_axial"], r["n_bending"]
        modes = f"**{na}** | **{nb}**" if (na, nb) == default else f"{na} | {nb}"
        e = r["errors"]
        errs = " | ".join(
            f"{e[c]:.1e}"
            for c in ("midspan_deflection", "base_force", "midspan_stress_total", "head_force")
        )
        rows.append(
            f"| {r['supports']} | {modes} | {errs} | {r['steps_dopri8']} / {r['steps_tsit5']} |"
        )
    return "\n".join(rows) + "\n\n" + _run_line(doc, "benchmarks/results/mode_convergence.json")


def _paper() -> tuple[dict, dict, dict]:
    """(the default run's summary, its levels, the one-bending-mode run's levels) of
    benchmarks/results/paper_numbers.json (``benchmarks/paper_numbers.py``)."""
    doc = json.loads((RESULTS / "paper_numbers.json").read_text())
    return doc, doc["default"]["levels"], doc["one_bending_mode"]["levels"]


_PAPER_SOURCE = "benchmarks/results/paper_numbers.json"


def _table(head: str, rows: list[str], doc: dict) -> str:
    cols = head.count("|") - 1
    rows = [re.sub(r"(?<![\w.+])-(?=\d)", "\u2212", r) for r in rows]  # the pages' minus sign
    return "\n".join([head, "|" + " --- |" * cols, *rows, "", _run_line(doc, _PAPER_SOURCE)])


def _at(entry: dict, unit: str = "psi") -> str:
    """'1220 psi at x = 4.64 in, 40.0 ms' of a column-stress entry."""
    where = "the base" if entry["x"] == 0 else f"x = {entry['x']:.2f} {entry['x_unit']}"
    return f"{entry['value']:.0f} {unit} at {where}, {entry['t_ms']:.1f} ms"


def _never(t) -> str:
    return "never" if t is None else f"{t:.1f} ms"


def paper_stress() -> str:
    doc, lv, _ = _paper()
    c = {g: lv[g]["column_stress"] for g in ("10G", "20G")}
    s = {g: lv[g]["stress"] for g in ("10G", "20G")}

    def row(label, cell):
        return f"| {label} | {cell('10G')} | {cell('20G')} |"

    rows = [
        row(
            "over 0–40 ms",
            lambda g: (
                f"**{_at(c[g]['max_stress_max'])}**"
                + (", outside the theory" if c[g]["max_stress_max"]["outside_theory"] else "")
            ),
        ),
        row(
            "within the theory (before the first validity flag)",
            lambda g: f"**{_at(c[g]['max_stress_max']['in_theory'])}**",
        ),
        row(
            "anterior (concave) fibre, over 0–40 ms", lambda g: _at(c[g]["max_stress_anterior_max"])
        ),
        row(
            "posterior (convex) fibre, within the theory",
            lambda g: _at(c[g]["max_stress_posterior_max"]["in_theory"]),
        ),
        row(
            "mid-span, either fibre (peak)",
            lambda g: (
                f"{s[g]['peak_total_curved']:.0f} psi at {s[g]['t_peak_total_curved_ms']:.1f} ms"
            ),
        ),
        row(
            "mid-span, anterior fibre (the paper's Fig. 4, peak)",
            lambda g: (
                f"{s[g]['peak_anterior_curved']:.0f} psi at "
                f"{s[g]['t_peak_anterior_curved_ms']:.1f} ms"
            ),
        ),
        row(
            "straight column (Y0 = 0), over the column", lambda g: _at(c[g]["straight_max_stress"])
        ),
    ]
    return _table("| largest compressive fibre stress over the column | 10 G | 20 G |", rows, doc)


def paper_points() -> str:
    doc, lv, _ = _paper()
    d = doc["default"]
    claims, derived = d["paper_claims"], d["properties"]["derived"]
    a, b = lv["10G"], lv["20G"]
    c = derived["wave_speed"]["value"]
    low = 100 * (1 - c / claims["wave_speed_ft_s"])
    inth = {g: lv[g]["column_stress"]["max_stress_max"]["in_theory"] for g in ("10G", "20G")}
    share = {g: lv[g]["bending_share"]["at_end"]["share"] for g in ("10G", "20G")}
    above = {g: lv[g]["bending_share_at_ms"]["at_or_above_30pct_from_ms"] for g in ("10G", "20G")}
    bf = {g: lv[g]["base_force_max"] for g in ("10G", "20G")}
    out = {g: lv[g]["validity"]["first_invalid_t_ms"] for g in ("10G", "20G")}
    slope = {g: lv[g]["validity"]["first_slope_exceeded_t_ms"] for g in ("10G", "20G")}
    strain = {g: lv[g]["max_strain_max"]["curved"] for g in ("10G", "20G")}
    rows = [
        f"| compressive wave speed | {claims['wave_speed_ft_s']:.0f} ft/s | √(E/μ) = "
        f"**{c:.1f} ft/s** | {low:.0f} % low; the table's rounding |",
        f"| axial frequency | {claims['axial_frequency_Hz']} Hz | lumped EA/L̄ with M + ½μAL̄: "
        f"**{derived['lumped_axial_frequency']['value']:.2f} Hz**; continuum rod: "
        f"**{derived['axial_frequency']['value']:.2f} Hz** | "
        f"{claims['axial_frequency_Hz']} Hz is the lumped number |",
        "| largest compressive fibre stress over the column (within the theory) | not given | "
        + ", ".join(
            f"**{inth[g]['value']:.0f} psi** at x = {inth[g]['x']:.2f} in ({g[:-1]} G)"
            for g in ("10G", "20G")
        )
        + f"; mid-span peak {a['stress']['peak_total_curved']:.0f} / "
        f"{b['stress']['peak_total_curved']:.0f} psi | the column's maximum is not at mid-span |",
        f"| bending share of mid-span fibre stress at 40 ms | about "
        f"{100 * claims['bending_share_at_40ms']:.0f} % | **{100 * share['10G']:.0f} %** (10 G), "
        f"**{100 * share['20G']:.0f} %** (20 G); at or above 30 % from {above['10G']:.1f} / "
        f"{above['20G']:.1f} ms on | not reproduced |",
        '| peak axial force at the load end, curved vs straight | "significantly reduced" | '
        + ", ".join(
            f"**{bf[g]['curved']:.0f} vs {bf[g]['straight']:.0f} lbf "
            f"({100 * bf[g]['ratio_curved_to_straight']:.0f} %)** at {g[:-1]} G"
            for g in ("10G", "20G")
        )
        + " | agrees |",
        f"| head-end force | reduced, tends to tension later | peak "
        f"{a['head_force']['max_curved']:.0f} vs {a['head_force']['max_straight']:.0f} lbf "
        f"(10 G); tensile from **{_never(a['head_force']['first_tension_after_peak_ms'])}** "
        f"(10 G) and **{_never(b['head_force']['first_tension_after_peak_ms'])}** (20 G) "
        "| agrees |",
        f"| mid-span deflection | grows over 40 ms, more at 20 G | "
        f"**{a['midspan_deflection']['at_ms']['40']:.2f} in** (10 G), "
        f"**{b['midspan_deflection']['at_ms']['40']:.2f} in** (20 G) at 40 ms | agrees in trend |",
        f'| 40 ms window | "relevant up to 40 ms" | slope > 0.5 rad from '
        f"**{_never(slope['10G'])}** (10 G) and **{_never(slope['20G'])}** (20 G); largest axial "
        f"strain {100 * strain['10G']:.1f} / {100 * strain['20G']:.1f} % (limit 10 %) | the last "
        + " and ".join(f"{100 * (40 - out[g]) / 40:.0f} % ({g[:-1]} G)" for g in ("10G", "20G"))
        + " of the window are outside the theory |",
    ]
    return _table("| point | paper | spinejax | verdict |", rows, doc)


def paper_bending_share() -> str:
    doc, lv, one = _paper()
    G = ("10G", "20G")
    end = {g: lv[g]["bending_share"]["at_end"] for g in G}
    at = {g: lv[g]["bending_share_at_ms"] for g in G}
    pk = {g: lv[g]["bending_share"]["at_peak_total_stress"] for g in G}

    def row(label, cell):
        return f"| {label} | {cell('10G')} | {cell('20G')} |"

    rows = [
        row(
            "at 40 ms: axial part / bending part / total",
            lambda g: (
                f"{end[g]['axial']:.1f} / {end[g]['bending']:.1f} / {end[g]['total']:.1f} psi"
            ),
        ),
        row("**share at 40 ms**", lambda g: f"**{100 * end[g]['share']:.0f} %**"),
        row(
            "share at 10, 20, 25, 30, 35 ms",
            lambda g: (
                ", ".join(f"{100 * at[g][t]:.0f}" for t in ("10", "20", "25", "30", "35")) + " %"
            ),
        ),
        row("at or above 30 % from", lambda g: _never(at[g]["at_or_above_30pct_from_ms"])),
        row(
            "at the peak total stress",
            lambda g: (
                f"{100 * pk[g]['share']:.0f} % ({pk[g]['total']:.0f} psi at {pk[g]['t_ms']:.1f} ms)"
            ),
        ),
        row(
            "1 bending mode: share at 40 ms, at or above 30 % from",
            lambda g: (
                f"{100 * one[g]['bending_share']['at_end']['share']:.0f} %, "
                + _never(one[g]["bending_share_at_ms"]["at_or_above_30pct_from_ms"])
            ),
        ),
    ]
    return _table("| | 10 G | 20 G |", rows, doc)


def paper_base_force() -> str:
    doc, lv, one = _paper()
    bf = {g: lv[g]["base_force_max"] for g in ("10G", "20G")}
    drf = {g: lv[g]["dynamic_response_factor"] for g in ("10G", "20G")}

    def row(label, cell):
        return f"| {label} | {cell('10G')} | {cell('20G')} |"

    rows = [
        row(
            "peak base force, curved",
            lambda g: f"{bf[g]['curved']:.0f} lbf at {bf[g]['t_curved_ms']:.1f} ms",
        ),
        row(
            "peak base force, straight",
            lambda g: f"{bf[g]['straight']:.0f} lbf at {bf[g]['t_straight_ms']:.1f} ms",
        ),
        row("curved / straight", lambda g: f"**{100 * bf[g]['ratio_curved_to_straight']:.0f} %**"),
        row(
            "dynamic response factor (peak / ((M + μAL̄) a)), curved vs straight",
            lambda g: f"{drf[g]['curved']:.2f} vs {drf[g]['straight']:.2f}",
        ),
        row(
            "1 bending mode: curved / straight",
            lambda g: f"{100 * one[g]['base_force_max']['ratio_curved_to_straight']:.0f} %",
        ),
    ]
    return _table("| | 10 G | 20 G |", rows, doc)


def _force_at_end(h: dict) -> str:
    v = h["end_curved"]
    if v >= 0:
        return f"{v:+.0f} lbf (compressive)"
    return f"{v:.0f} lbf (tension, from {_never(h['first_tension_after_peak_ms'])})"


def paper_head_force() -> str:
    doc, lv, one = _paper()
    h = {g: lv[g]["head_force"] for g in ("10G", "20G")}

    def row(label, cell):
        return f"| {label} | {cell('10G')} | {cell('20G')} |"

    rows = [
        row(
            "peak head force, curved (straight)",
            lambda g: (
                f"{h[g]['max_curved']:.0f} lbf at {h[g]['t_max_curved_ms']:.1f} ms "
                f"({h[g]['max_straight']:.0f} lbf at {h[g]['t_max_straight_ms']:.1f} ms)"
            ),
        ),
        row("head force at 40 ms, curved", lambda g: f"**{h[g]['end_curved']:.0f} lbf**"),
        row(
            "tensile from (after its peak)",
            lambda g: f"**{_never(h[g]['first_tension_after_peak_ms'])}**",
        ),
        row("1 bending mode: at 40 ms", lambda g: _force_at_end(one[g]["head_force"])),
    ]
    return _table("| | 10 G | 20 G |", rows, doc)


def paper_deflection() -> str:
    doc, lv, one = _paper()
    times = ("10", "20", "30", "40")
    rows = []
    for runs, tag in ((lv, ""), (one, ", 1 bending mode")):
        for g in ("10G", "20G"):
            at = runs[g]["midspan_deflection"]["at_ms"]
            cells = [f"{at[t]:.3f}" if at[t] >= 0.01 else f"{at[t]:.4f}" for t in times]
            if not tag:
                cells[-1] = f"**{cells[-1]}**"
            rows.append(f"| {g[:-1]} G{tag} | " + " | ".join(cells) + " |")
    return _table("| t [ms] | 10 | 20 | 30 | 40 |", rows, doc)


def paper_validity() -> str:
    doc, lv, one = _paper()

    def row(label, cell):
        return f"| {label} | {cell('10G')} | {cell('20G')} |"

    v = {g: lv[g]["validity"] for g in ("10G", "20G")}
    vs = {g: lv[g]["validity_straight"] for g in ("10G", "20G")}
    st = {g: lv[g]["max_strain_max"] for g in ("10G", "20G")}
    rows = [
        row("slope > 0.5 rad from", lambda g: f"**{_never(v[g]['first_slope_exceeded_t_ms'])}**"),
        row("max slope at 40 ms", lambda g: f"{lv[g]['max_slope_end_rad']:.2f} rad"),
        row(
            "strain > 10 % from, curved (straight column)",
            lambda g: (
                f"{_never(v[g]['first_strain_exceeded_t_ms'])} "
                f"({_never(vs[g]['first_strain_exceeded_t_ms'])})"
            ),
        ),
        row(
            "largest axial strain, curved (straight)",
            lambda g: f"{100 * st[g]['curved']:.1f} % ({100 * st[g]['straight']:.1f} %)",
        ),
        row(
            "1 bending mode: slope > 0.5 rad from",
            lambda g: _never(one[g]["validity"]["first_slope_exceeded_t_ms"]),
        ),
        row(
            "1 bending mode: strain > 10 % from (largest strain)",
            lambda g: (
                f"{_never(one[g]['validity']['first_strain_exceeded_t_ms'])} "
                f"({100 * one[g]['max_strain_max']['curved']:.1f} %)"
            ),
        ),
    ]
    return _table("| | 10 G | 20 G |", rows, doc)


def paper_dri() -> str:
    doc, lv, _ = _paper()
    d = {g: lv[g]["dri"] for g in ("10G", "20G")}
    rows = [
        f"| DRI (peak of the step response, at {d['10G']['t_peak_ms']:.1f} ms) | "
        f"**{d['10G']['value']:.2f}** | **{d['20G']['value']:.2f}** |",
        f"| largest value reached within the 40 ms window | "
        f"{d['10G']['value_within_window']:.2f} | {d['20G']['value_within_window']:.2f} |",
    ]
    return _table("| | 10 G | 20 G |", rows, doc)


def _pct(x) -> str:
    return "–" if x is None else f"{100 * x:.2g} %"


def validity() -> str:
    doc = json.loads((RESULTS / "validity.json").read_text())
    head = [
        "| paper's case | output | at 0.5 rad | worst past 0.5 rad | at 40 ms |",
        "| --- | --- | --- | --- | --- |",
    ]
    c20, c10 = doc["cases"]["paper_20G"], doc["cases"]["paper_10G"]
    keys = ("error_at_slope_0.5", "max_error_slope_gt_0.5", "error_at_40ms")
    rows = []
    label = (
        f"20 G (0.5 rad at {c20['t_ms_slope_0.5']:.1f} ms; {c20['slope_at_40ms']:.2f} rad at "
        f"40 ms, largest strain {100 * c20['max_strain_window']:.1f} %)"
    )
    names = (
        ("midspan_deflection", "mid-span deflection"),
        ("base_force", "base force"),
        ("midspan_stress_total", "mid-span fibre stress"),
        ("max_stress", "column's maximum fibre stress"),
    )
    for i, (ch, name) in enumerate(names):
        e = c20["channels"][ch]
        cells = " | ".join(_pct(e[k]) for k in keys)
        rows.append(f"| {label if i == 0 else ''} | {name} | {cells} |")
    x = c20["channels"]["max_stress_x"]
    at = c20["max_stress_x_at_40ms_in"]
    loc = [f"{_pct(x[k])[:-2]} % of L" if x[k] is not None else "–" for k in keys]
    loc[-1] += f" ({at['model']:.1f} vs {at['elastica']:.1f} in)"
    rows.append("| | its location | " + " | ".join(loc) + " |")
    chans = [n[0] for n in names]
    cells = " | ".join(
        " / ".join(_pct(c10["channels"][ch][k])[:-2] for ch in chans) + " %" for k in keys
    )
    rows.append(
        f"| 10 G (0.5 rad at {c10['t_ms_slope_0.5']:.1f} ms) | deflection / base force / "
        f"mid-span stress / max stress | {cells} |"
    )
    git = doc.get("git") or {}
    commit = (git.get("head") or "")[:7] + ("+changes" if git.get("spinejax_dirty") else "")
    machine = doc.get("machine")
    line = (
        "*From `benchmarks/results/validity.json`: "
        + (machine if machine else "a run that recorded no machine")
        + (f", commit {commit}" if commit else "")
        + ".*"
    )
    return "\n".join([*head, *rows, "", line])


def accuracy() -> str:
    doc = json.loads((ROOT / "spinejax" / "accuracy_table.json").read_text())
    meta = doc["meta"]
    rows = [
        "| `accuracy` | modes (axial/bending) | rtol | `n_tail` | error, training cases "
        "| single solve |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    groups: dict[tuple, list[float]] = {}
    picks: dict[tuple, dict] = {}
    for r in doc["table"]:
        key = (r["n_axial"], r["n_bending"], r["rtol"], r["n_tail"])
        groups.setdefault(key, []).append(r["accuracy"])
        picks[key] = r
    from spinejax import MC_ACCURACY

    def e(v: float) -> str:
        return f"{v:.0e}".replace("e-0", "e-")

    for key, levels in groups.items():
        r = picks[key]
        names = ", ".join(
            e(v) + (" (`sj.MC_ACCURACY`)" if v == MC_ACCURACY else "")
            for v in sorted(levels, reverse=True)
        )
        rows.append(
            f"| {names} | {r['n_axial']}/{r['n_bending']} | {e(r['rtol'])} | {r['n_tail']} "
            f"| {r['measured_error']:.1e} | {r['solve_ms']:.1f} ms ({r['vs_converged']:.2f}×) |"
        )
    rows.append(
        f"| unset: the converged defaults | 32/32 | 1e-8 | 512 "
        f"| {meta['converged_default_error']:.1e} | {meta['converged_default_ms']:.1f} ms (1×) |"
    )
    line = (
        f"*From `spinejax/accuracy_table.json` (`benchmarks/accuracy_table.py`, "
        f"{meta['cases']} training cases against {meta['reference']['n_axial']}/"
        f"{meta['reference']['n_bending']} modes at rtol {meta['reference']['rtol']:g}): "
        f"{meta['machine']}"
        + (f", commit {meta['commit']}" if meta.get("commit") else ", commit not recorded")
        + ".*"
    )
    return "\n".join([*rows, "", line])


def exact_cost() -> str:
    doc = json.loads((RESULTS / "exact.json").read_text())
    rows = [
        "| solve | steps | warm solve | vs the modal solve | first call (trace, compile) |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in doc["rows"]:
        case = r["case"].replace("exact, 128 segments", "exact, 128 segments (default)")
        warm = r["warm_s"]
        shown = f"{warm:.2f} s" if warm < 1 else f"{warm:.1f} s"
        rows.append(
            f"| {case} | {r['steps']:,} | {shown} | {r['ratio_to_modal']:.1f}× "
            f"| {r['first_call_s']:.1f} s |"
        )
    return "\n".join(rows) + "\n\n" + _run_line(doc, "benchmarks/results/exact.json")


#: What each shipped campaign fits to (its inputs, not its results).
_CAMPAIGN_DATA = {
    "literature_soft": ("soft camp", "100 ft/s, 10 Hz"),
    "literature_stiff": ("stiff camp", "191 ft/s, 44 Hz"),
    "literature_both": ("both camps", "all four"),
    "non_identifiable": ("non-identifiable", "100 ft/s, 10 Hz; E, λ̄, M free"),
    "synthetic_drop": ("synthetic drop (FD data, 2 % noise)", "3 channels × 61 samples"),
}
_SYMBOLS = {"lam_bar": "λ̄", "Y0": "Ȳ0"}


def _g(v: float) -> str:
    return f"{v:,.0f}" if abs(v) >= 1000 else f"{v:.4g}"


def identification() -> str:
    doc = json.loads((RESULTS / "identification.json").read_text())
    truth = doc["synthetic_drop_truth"]
    rows = [
        "| campaign | data | estimate (95 % interval), verdict | χ² / dof, p |",
        "| --- | --- | --- | --- |",
    ]
    for name, res in doc["results"].items():
        label, data = _CAMPAIGN_DATA[name]
        cells = []
        for par, e in res["parameters"].items():
            shown = e["in_campaign_unit"]
            unit = "" if shown["unit"] in ("", "1") else f" {shown['unit']}"
            interval = shown.get("profile_95") or shown.get("wald_95")
            if e["verdict"] in ("identifiable", "practically non-identifiable") and interval:
                lo, hi = ("…" if v is None else _g(v) for v in interval)
                value = f"**{_g(shown['estimate'])}{unit}** ({lo}–{hi})"
            else:  # at a bound, non-identifiable, undetermined: no number to trust
                value = "no estimate"
            if e["conditional_on_rejected_model"]:
                value += "*"
            if name == "synthetic_drop" and par in truth:
                t = truth[par] / (e["estimate"] / shown["estimate"])  # SI -> campaign unit
                value += f", truth {_g(t)}{unit}"
            cells.append(f"{_SYMBOLS.get(par, par)} {value}: {e['verdict']}")
        fit = f"{res['chi2']:.3g} / {res['dof']}"
        if res["p_value"] is not None:
            fit += f", p = {res['p_value']:.2g}"
        if res["model_rejected"]:
            fit += ": **model rejected** (* conditional on it)"
        rows.append(f"| {label} | {data} | " + "; ".join(cells) + f" | {fit} |")
    return "\n".join(rows) + "\n\n" + _run_line(doc, "benchmarks/results/identification.json")


TABLES: dict[str, Callable[[], str]] = {
    "identification": identification,
    "exact_cost": exact_cost,
    "accuracy": accuracy,
    "validity": validity,
    "paper_stress": paper_stress,
    "paper_points": paper_points,
    "paper_bending_share": paper_bending_share,
    "paper_base_force": paper_base_force,
    "paper_head_force": paper_head_force,
    "paper_deflection": paper_deflection,
    "paper_validity": paper_validity,
    "paper_dri": paper_dri,
    "mode_convergence": mode_convergence,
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
