"""The paper comparison's tables (docs/paper_comparison.md and the summary in docs/model.md),
from the stored ``spinejax paper`` runs of ``benchmarks/paper_numbers.py``
(``benchmarks/results/paper_numbers.json``: the defaults and one bending mode)."""

from __future__ import annotations

import json
import re

from table_runs import RESULTS, run_line


def _paper() -> tuple[dict, dict, dict]:
    """(the default run's summary, its levels, the one-bending-mode run's levels) of
    benchmarks/results/paper_numbers.json (``benchmarks/paper_numbers.py``)."""
    doc = json.loads((RESULTS / "paper_numbers.json").read_text())
    return doc, doc["default"]["levels"], doc["one_bending_mode"]["levels"]


_PAPER_SOURCE = "benchmarks/results/paper_numbers.json"


def _table(head: str, rows: list[str], doc: dict) -> str:
    cols = head.count("|") - 1
    rows = [re.sub(r"(?<![\w.+])-(?=\d)", "\u2212", r) for r in rows]  # the pages' minus sign
    return "\n".join([head, "|" + " --- |" * cols, *rows, "", run_line(doc, _PAPER_SOURCE)])


def _at(entry: dict, unit: str = "psi") -> str:
    """'1220 psi at x = 4.64 in, 40.0 ms' of a column-stress entry."""
    where = "the base" if entry["x"] == 0 else f"x = {entry['x']:.2f} {entry['x_unit']}"
    return f"{entry['value']:.0f} {unit} at {where}, {entry['t_ms']:.1f} ms"


def _row(label: str, cell) -> str:
    """A row of a two-level table: its label, then ``cell(level)`` at 10 G and at 20 G."""
    return f"| {label} | {cell('10G')} | {cell('20G')} |"


def _never(t) -> str:
    return "never" if t is None else f"{t:.1f} ms"


def paper_stress() -> str:
    doc, lv, _ = _paper()
    c = {g: lv[g]["column_stress"] for g in ("10G", "20G")}
    s = {g: lv[g]["stress"] for g in ("10G", "20G")}

    rows = [
        _row(
            "over 0–40 ms",
            lambda g: (
                f"**{_at(c[g]['max_stress_max'])}**"
                + (", outside the theory" if c[g]["max_stress_max"]["outside_theory"] else "")
            ),
        ),
        _row(
            "within the theory (before the first validity flag)",
            lambda g: f"**{_at(c[g]['max_stress_max']['in_theory'])}**",
        ),
        _row(
            "anterior (concave) fibre, over 0–40 ms", lambda g: _at(c[g]["max_stress_anterior_max"])
        ),
        _row(
            "posterior (convex) fibre, within the theory",
            lambda g: _at(c[g]["max_stress_posterior_max"]["in_theory"]),
        ),
        _row(
            "mid-span, either fibre (peak)",
            lambda g: (
                f"{s[g]['peak_total_curved']:.0f} psi at {s[g]['t_peak_total_curved_ms']:.1f} ms"
            ),
        ),
        _row(
            "mid-span, anterior fibre (the paper's Fig. 4, peak)",
            lambda g: (
                f"{s[g]['peak_anterior_curved']:.0f} psi at "
                f"{s[g]['t_peak_anterior_curved_ms']:.1f} ms"
            ),
        ),
        _row(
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

    rows = [
        _row(
            "at 40 ms: axial part / bending part / total",
            lambda g: (
                f"{end[g]['axial']:.1f} / {end[g]['bending']:.1f} / {end[g]['total']:.1f} psi"
            ),
        ),
        _row("**share at 40 ms**", lambda g: f"**{100 * end[g]['share']:.0f} %**"),
        _row(
            "share at 10, 20, 25, 30, 35 ms",
            lambda g: (
                ", ".join(f"{100 * at[g][t]:.0f}" for t in ("10", "20", "25", "30", "35")) + " %"
            ),
        ),
        _row("at or above 30 % from", lambda g: _never(at[g]["at_or_above_30pct_from_ms"])),
        _row(
            "at the peak total stress",
            lambda g: (
                f"{100 * pk[g]['share']:.0f} % ({pk[g]['total']:.0f} psi at {pk[g]['t_ms']:.1f} ms)"
            ),
        ),
        _row(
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

    rows = [
        _row(
            "peak base force, curved",
            lambda g: f"{bf[g]['curved']:.0f} lbf at {bf[g]['t_curved_ms']:.1f} ms",
        ),
        _row(
            "peak base force, straight",
            lambda g: f"{bf[g]['straight']:.0f} lbf at {bf[g]['t_straight_ms']:.1f} ms",
        ),
        _row("curved / straight", lambda g: f"**{100 * bf[g]['ratio_curved_to_straight']:.0f} %**"),
        _row(
            "dynamic response factor (peak / ((M + μAL̄) a)), curved vs straight",
            lambda g: f"{drf[g]['curved']:.2f} vs {drf[g]['straight']:.2f}",
        ),
        _row(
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

    rows = [
        _row(
            "peak head force, curved (straight)",
            lambda g: (
                f"{h[g]['max_curved']:.0f} lbf at {h[g]['t_max_curved_ms']:.1f} ms "
                f"({h[g]['max_straight']:.0f} lbf at {h[g]['t_max_straight_ms']:.1f} ms)"
            ),
        ),
        _row("head force at 40 ms, curved", lambda g: f"**{h[g]['end_curved']:.0f} lbf**"),
        _row(
            "tensile from (after its peak)",
            lambda g: f"**{_never(h[g]['first_tension_after_peak_ms'])}**",
        ),
        _row("1 bending mode: at 40 ms", lambda g: _force_at_end(one[g]["head_force"])),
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

    v = {g: lv[g]["validity"] for g in ("10G", "20G")}
    vs = {g: lv[g]["validity_straight"] for g in ("10G", "20G")}
    st = {g: lv[g]["max_strain_max"] for g in ("10G", "20G")}
    rows = [
        _row("slope > 0.5 rad from", lambda g: f"**{_never(v[g]['first_slope_exceeded_t_ms'])}**"),
        _row("max slope at 40 ms", lambda g: f"{lv[g]['max_slope_end_rad']:.2f} rad"),
        _row(
            "strain > 10 % from, curved (straight column)",
            lambda g: (
                f"{_never(v[g]['first_strain_exceeded_t_ms'])} "
                f"({_never(vs[g]['first_strain_exceeded_t_ms'])})"
            ),
        ),
        _row(
            "largest axial strain, curved (straight)",
            lambda g: f"{100 * st[g]['curved']:.1f} % ({100 * st[g]['straight']:.1f} %)",
        ),
        _row(
            "1 bending mode: slope > 0.5 rad from",
            lambda g: _never(one[g]["validity"]["first_slope_exceeded_t_ms"]),
        ),
        _row(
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
