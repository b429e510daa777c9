"""The docs' tables made from a stored run (``benchmarks/results/``, and the accuracy table the
solve reads, ``spinejax/accuracy_table.json``): one function a table, each returning its
markdown with a last line naming the run's source, machine and commit (``run_line``).
``docs/tables.py`` writes them into the pages; the paper comparison's are in
``table_paper.py``."""

from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def _unrecorded(doc: dict) -> str:
    """For a run made before the scripts recorded their commit: the commit its JSON came in
    with (``committed_in``, written once from ``git log``), the nearest record there is."""
    kept = doc.get("committed_in")
    return ", commit not recorded by that run" + (
        f" (its JSON committed in {kept})" if kept else ""
    )


def run_line(doc: dict, source: str) -> str:
    commit = doc.get("commit")
    return (
        f"*From `{source}`: {doc['machine']}"
        + (f", commit {commit}" if commit else _unrecorded(doc))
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
    return "\n".join(rows) + f"\n\n{run_line(doc, 'benchmarks/results/mc_throughput.json')} {base}."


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
        return "\n".join(rows) + f"\n\n{run_line(doc, 'benchmarks/results/cold_start.json')}"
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
    return "\n".join(out) + "\n" + run_line(doc, "benchmarks/results/domain_map.json")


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
    return "\n".join(rows) + "\n\n" + run_line(doc, "benchmarks/results/mode_convergence.json")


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
        + (f", commit {meta['commit']}" if meta.get("commit") else _unrecorded(meta))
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
    return "\n".join(rows) + "\n\n" + run_line(doc, "benchmarks/results/exact.json")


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
    return "\n".join(rows) + "\n\n" + run_line(doc, "benchmarks/results/identification.json")


def _mc() -> dict:
    return json.loads((RESULTS / "mc_headline.json").read_text())


def _q(stats: dict, q: str, se: bool = True) -> str:
    v = stats["quantiles"][q]
    return f"{v['value']:.0f} ± {v['se']:.0f}" if se else f"{v['value']:.2f}"


def mc_headline() -> str:
    doc = _mc()
    rows = [
        "| spec | median [psi] | 5 % to 95 % [psi] "
        "| where: median (5 % to 95 %) [in from the base] "
        "| P(exceed), 95 % Wilson CI | censored peaks |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, label in (("paper_20g", "full 40 ms"), ("paper_20g_valid", "in theory")):
        m = doc["mc"][name]
        o = m["outputs"]["peak_max_stress"]
        st, x = o["stats"], m["outputs"]["x_peak_max_stress"]["stats"]
        e = m["exceedance"]
        lo, hi = e["ci"]
        p = f"{e['probability']:.3f} ({lo:.3f} to {hi:.3f}; {e['k']} of {e['n']})"
        if e["censored"]:
            up = e["upper_bound"]
            p = (
                f"**≥ {p}** (lower bound), ≤ {up['probability']:.3f} ({up['ci'][0]:.3f} to "
                f"{up['ci'][1]:.3f}; upper bound)"
            )
        else:
            p = f"**{p}**"
        rows.append(
            f"| `{name}.toml` ({label}) | {_q(st, 'q50')} | {_q(st, 'q05')} to {_q(st, 'q95')} "
            f"| {_q(x, 'q50', False)} ({_q(x, 'q05', False)} to {_q(x, 'q95', False)}) | {p} "
            f"| {o['censored']} of {st['n']} |"
        )
    line = run_line(doc, "benchmarks/results/mc_headline.json")
    return "\n".join([*rows, "", line])


def sobol_headline() -> str:
    doc = _mc()
    s = doc["sobol"]
    outputs = ("peak_max_stress", "peak_stress_total")
    names = list(s["outputs"][outputs[0]]["indices"])
    rows = [
        "| output | " + " | ".join(names) + " | sum of first-order |",
        "|" + " --- |" * (len(names) + 2),
    ]
    for o in outputs:
        ind = s["outputs"][o]["indices"]
        cells = " | ".join(f"{ind[n]['ST']:.2f} ({ind[n]['S1']:.2f})" for n in names)
        rows.append(f"| `{o}` | {cells} | {sum(ind[n]['S1'] for n in names):.2f} |")
    line = run_line(doc, "benchmarks/results/mc_headline.json")
    return "\n".join([*rows, "", line])


def _specimens() -> dict:
    return json.loads((RESULTS / "specimens.json").read_text())


def specimens_fit() -> str:
    doc = _specimens()
    fit, truth = doc["fit"], doc["truth"]
    rows = [
        "| parameter | truth | estimate | 95 % profile interval | verdict |",
        "| --- | --- | --- | --- | --- |",
    ]
    for key, e in fit["parameters"].items():
        shown = e["in_campaign_unit"]
        f = shown["estimate"] / e["estimate"]  # SI -> campaign unit
        unit = "" if shown["unit"] in ("", "1") else f" {shown['unit']}"
        lo, hi = shown["profile_95"]
        name = key.replace("lam_bar", "λ̄").replace("Y0", "Ȳ0")
        rows.append(
            f"| {name} | {_g(truth[key] * f)}{unit} | {_g(shown['estimate'])}{unit} | "
            f"{_g(lo)}–{_g(hi)}{unit} | {e['verdict']} |"
        )
    for name, p in fit["populations"].items():
        pt = doc["population_truth"][name]
        u = p["in_campaign_unit"]
        lo, hi = u["median_95"]
        sym = {"Y0": "Ȳ0"}.get(name, name)
        rows.append(
            f"| population median of {sym} | {pt['median']} | {_g(u['median'])} {u['unit']} | "
            f"{_g(lo)}–{_g(hi)} {u['unit']} | |"
        )
        lo, hi = p["log_sd_95"]
        rows.append(
            f"| population log-sd of {sym} | {pt['log_sd']:g} | {p['log_sd']:.3g} | "
            f"{lo:.3g}–{hi:.3g} | |"
        )
    p = fit["p_value"]
    return (
        "\n".join(rows)
        + f"\n\nχ² = {fit['chi2']:.4g} on {fit['dof']} degrees of freedom, p = {p:.2g}.\n\n"
        + run_line(doc, "benchmarks/results/specimens.json")
    )


def specimens_cost() -> str:
    doc = _specimens()
    cost = doc["cost"]
    ref = cost["pooled"]["second_s"]
    what = {
        "joint": "the campaign: 5 specimens, E and λ̄ shared, each Ȳ0 its own",
        "pooled": "the same 915 data as one specimen (one Ȳ0)",
        "separate": "five single-specimen fits (E, λ̄, Ȳ0 each)",
    }
    bare = cost["pooled"].get("no_profiles_s")
    rows = [
        "| fit | parameters | first call (traces, compiles) | second call | second / pooled "
        "| without profiles (best of 3), / pooled |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for k, c in cost.items():
        np_s = c.get("no_profiles_s")
        cell = "" if np_s is None or bare is None else f"{np_s:.2f} s, {np_s / bare:.2f}×"
        rows.append(
            f"| {k}: {what[k]} | {c['parameters']} | {c['first_s']:.1f} s | "
            f"{c['second_s']:.1f} s | {c['second_s'] / ref:.2f}× | {cell} |"
        )
    cov = doc["coverage"]
    n = cov["n_converged"]
    rows += [
        "",
        f"Coverage of the 95 % Wald intervals over {cov['n_draws']} noise draws "
        f"({n} converged; {doc['coverage_modes']} modes; nominal 0.95, 3 Monte Carlo s.e. = "
        f"{3 * (0.95 * 0.05 / n) ** 0.5:.3f}):",
        "",
        "| parameter | coverage | Monte Carlo s.e. |",
        "| --- | --- | --- |",
    ]
    for k, p in cov["parameters"].items():
        name = k.replace("lam_bar", "λ̄").replace("Y0", "Ȳ0")
        rows.append(f"| {name} | {p['coverage']:.3f} | {p['mc_standard_error']:.3f} |")
    return "\n".join(rows) + "\n\n" + run_line(doc, "benchmarks/results/specimens.json")


def refinements() -> str:
    doc = json.loads((RESULTS / "refinements.json").read_text())
    rows = [
        "| case | deflection at 40 ms | peak base force | `max_stress` at 10 / 40 ms "
        "| dissipated / work at 40 ms | steps |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in doc["rows"]:
        ratio = r["dissipated_over_work_40ms"]  # null: a damper outside the column dissipates
        shown = "–" if ratio is None else "0" if round(ratio, 3) == 0 else f"{ratio:.3f}"
        rows.append(
            f"| {r['case']} | {r['deflection_40ms_in']:.3f} in "
            f"| {r['peak_base_force_lbf']:.0f} lbf "
            f"| {r['max_stress_10ms_psi']:.0f} / {r['max_stress_40ms_psi']:.0f} psi "
            f"| {shown} | {r['steps']:,} |"
        )
    s = doc["settings"]
    rtol = f"{s['rtol']:.0e}".replace("e-0", "e-")
    line = run_line(doc, "benchmarks/results/refinements.json")[: -len(".*")] + (
        f"; {s['n_axial']}/{s['n_bending']} modes (the exact kinematics: {s['n_segments']} "
        f"segments), rtol {rtol}, `n_tail={s['n_tail']}`.*"
    )
    return "\n".join([*rows, "", line])


def issue13() -> str:
    """The issue-13 run of ``benchmarks/bench.py`` (the design notes' history): each
    measured cell and each verdict's ratio from its JSON."""
    d = json.loads((RESULTS / "results.json").read_text())
    tp, b = d["throughput_samples_per_s"], d["baselines"]
    solve_ms = d["single_solve_s"] * 1e3
    best_batched = d["throughput_per_core_devices"]["samples_per_s"]
    fit, cli = d["fit_synthetic_drop_s"], d["cli_cold_start_s"]
    fd = [b[f"fd_{n}"] for n in (32, 64, 128)]
    rtol32 = f"{d['float32']['rtol']:.0e}".replace("e-0", "e-")
    rows = [
        "| measurement | issue 13's goal | measured | verdict |",
        "| --- | --- | --- | --- |",
        f"| single solve after compilation | ≤ 3 ms | {solve_ms:.1f} ms ({d['steps']} Dopri8 "
        f"steps, {solve_ms * 1e3 / d['steps']:.0f} µs a step); compile {d['compile_s']:.1f} s; "
        f"Tsit5 {d['single_solve_tsit5_s'] * 1e3:.1f} ms ({d['steps_tsit5']} steps) "
        f"| missed by {solve_ms / 3:.0f}× |",
        "| batch of 1,000, E, λ̄, Ȳ0 varying: `simulate_batch` default (CPU: one sample at a "
        f"time) | ≥ 1,000 samples/s | {tp['default']['1000']:.1f} samples/s (batch 1 / 100: "
        f"{tp['default']['1']:.1f} / {tp['default']['100']:.1f}) "
        f"| missed by {1000 / tp['default']['1000']:.0f}× |",
        "| same, one XLA device per core (`spinejax mc`), "
        f"{d['throughput_per_core_devices']['samples']:,} samples |  | {best_batched:.1f} "
        f"samples/s | missed by {1000 / best_batched:.0f}× |",
        '| same, the batch as one system (`stepping="shared"`), λ̄ varying / λ̄ and L̄ shared '
        f"|  | {tp['shared']['1000']:.1f} / {tp['shared_shared_lam']['1000']:.1f} samples/s "
        f"| the shared-λ̄ batch is {tp['shared_shared_lam']['1000'] / tp['default']['1000']:.2f}"
        "× the default |",
        "| same, whole batch vmapped (`chunk=None`), λ̄ varying / shared |  | "
        f"{tp['vmap']['1000']:.1f} / {tp['vmap_shared_lam']['1000']:.1f} samples/s | slower "
        "than one at a time on a CPU, except shared |",
        "| `solve_ivp` DOP853 on the same ODE (NumPy right-hand side) | spinejax ≥ 100× | "
        f"{b['DOP853']['time_s']:.2f} s/sample | spinejax {b['DOP853']['ratio_to_single']:.0f}× "
        f"(single solve), {b['DOP853']['ratio_to_batched']:.0f}× (best batched): missed |",
        f"| `solve_ivp` RK45, same |  | {b['RK45']['time_s']:.2f} s/sample | spinejax "
        f"{b['RK45']['ratio_to_single']:.0f}× / {b['RK45']['ratio_to_batched']:.0f}× |",
        f"| reverse-mode gradient of a scalar loss | ≤ 3× a solve | {d['grad_over_forward']:.1f}× "
        f"({d['grad_checkpoints4096_over_forward']:.1f}× with 4,096 checkpoints) | missed |",
        "| Jacobian of 3 × 401 outputs w.r.t. (E, λ̄, Ȳ0), `jacfwd` | ≤ 2.5×, in the library | "
        f"{d['jacobian3_forward_sensitivity_over_forward']:.1f}× with `sj.ForwardSensitivity()`;"
        f" {d['jacobian3_over_forward']:.1f}× with `diffrax.ForwardMode` | missed |",
        "| `spinejax fit fit/synthetic_drop.toml` | ≤ 20 s warm, ≤ 45 s cold | "
        f"{fit['warm_cache']:.1f} s warm cache, {fit['cold_cache']:.0f} s cold | missed |",
        f"| `spinejax simulate`, end to end | ≤ 3 s warm | {cli['warm_cache']:.1f} s warm cache, "
        f"{cli['no_cache']:.1f} s without | missed |",
        "| FD reference, 32 / 64 / 128 cells |  | "
        + " / ".join(f"{r['time_s']:.2f}" for r in fd)
        + " s, deflection error "
        + " / ".join(f"{r['error']:.1e}" for r in fd)
        + f" | spinejax: {d['spinejax_default_error']:.1e} in {solve_ms:.0f} ms |",
        f"| float32 (rtol {rtol32}) vs float64, batch 100 |  | "
        f"{d['float32']['speedup_vs_float64']:.2f}× throughput, stress error "
        f"{d['float32']['stress_error']:.1e} of peak |  |",
    ]
    line = (
        f"*From `benchmarks/results/results.json`: {d['machine']}, jax {d['jax']}, diffrax "
        f"{d['diffrax']}; the run of commit 26c95fe (2026-12-17), its JSON committed in "
        f"{d['committed_in']}.*"
    )
    return "\n".join([*rows, "", line])


def coverage_drop() -> str:
    """fit/README.md's coverage table: ``benchmarks/coverage_drop.py``'s replicates, one row
    per number of starts."""
    d = json.loads((RESULTS / "coverage_drop.json").read_text())
    names = list(d["truth"])
    label = {"E": "E", "lam_bar": "λ̄", "Y0": "Ȳ0"}
    head = " | ".join(f"{label.get(n, n)} profile / Wald" for n in names)
    rows = [
        f"| multistart | converged (exit 0) | verdicts | {head} "
        '| "not reproduced" in a consistent fit | s per fit |',
        "|---|---|---|" + "---|" * len(names) + "---|---|",
    ]
    for m, r in sorted(d["multistart"].items(), key=lambda kv: int(kv[0])):
        verdicts = ", ".join(
            f"{n} × all identifiable"
            if set(v.split(", ")) == {f"{x}: identifiable" for x in names}
            else f"{n} × {v}"
            for v, n in r["verdict_counts"].items()
        )
        cov = " | ".join(
            f"{r['coverage'][n]['profile']:.3f} / {r['coverage'][n]['wald']:.3f}" for n in names
        )
        rows.append(
            f"| {m} | {r['n_converged']} / {r['n_draws']} | {verdicts} | {cov} "
            f"| {r['consistent_warned_not_reproduced']} | {r['seconds_per_fit']:.0f} |"
        )
    line = (
        f"*From `benchmarks/results/coverage_drop.json`: {d['machine_from_notes']}; the run "
        f"did not record its commit (its JSON committed in {d['committed_in']}).*"
    )
    return "\n".join([*rows, "", line])


def design_table() -> str:
    """fit/README.md's "what fixes it" table: the wave speed + resonance pair with each time
    history added (``benchmarks/design_table.py``)."""
    d = json.loads((RESULTS / "design_table.json").read_text())
    names = list(d["rows"][0]["relative_se"])
    label = {"E": "E", "lam_bar": "λ̄", "Y0": "Ȳ0"}
    target = d["target"]
    rows = [
        "| added to wave speed + resonance | "
        + " | ".join(label.get(n, n) for n in names)
        + f" | meets {target * 100:g} % |",
        "| --- | " + " | ".join("---" for _ in names) + " | --- |",
    ]
    for r in d["rows"]:
        se = r["relative_se"]
        cells = " | ".join(f"{100 * se[n]:.3g} %" for n in names)
        meets = "yes" if all(se[n] <= target for n in names) else "no"
        rows.append(f"| {r['describe']} | {cells} | {meets} |")
    return "\n".join([*rows, "", run_line(d, "benchmarks/results/design_table.json")])
