"""The 1970 paper's case as its figures show it (``spinejax paper``): constant 10 G and 20 G,
40 ms, pinned ends, curved and straight; Figs. 2-4 and the numbers docs/paper_comparison.md
quotes."""

from __future__ import annotations

from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .._errors import OptionError
from .._inputs.properties import Properties
from .._inputs.pulses import constant
from .._misc import staged_output, write_json
from .._outputs.response import Response
from .._solve.options import SolveOptions
from .._solve.solve import simulate
from .._units import G0
from .._version import __version__
from .output import OUTPUT_FILES, print_to
from .peaks import PEAKS, peak_entry
from .plots import plot_fig2, plot_fig3, plot_fig4
from .summary import (
    bending_shares,
    channel_stats,
    channel_unit,
    check_units,
    dri_summary,
    finite_or_none,
    property_table,
    solve_settings,
    validity_flags,
)
from .timeseries import write_timeseries

PAPER_LEVELS = (10.0, 20.0)  # G
PAPER_DURATION = 0.040  # s
PAPER_N_SAVE = 401
PAPER_SUPPORTS = "pinned"
# What the paper states, for the comparison (docs/paper_comparison.md).
PAPER_CLAIMS = {
    "wave_speed_ft_s": 120.0,
    "axial_frequency_Hz": 13.5,
    "bending_share_at_40ms": 0.30,
}
PAPER_FILES = (
    "fig2_midspan_deflection.png",
    "fig3_axial_force.png",
    "fig4_fibre_stress.png",
    "paper_summary.json",
)


def paper_options(options: SolveOptions | None = None) -> SolveOptions:
    """The options of the paper's solves: ``options`` (default ``SolveOptions()``) with its
    mode counts, tolerances and solver; the window, save times and supports are the paper's
    (40 ms, 401 times, pinned), and ``OptionError`` says so when ``options`` sets others."""
    options = SolveOptions() if options is None else options
    fixed = {"duration": PAPER_DURATION, "n_save": PAPER_N_SAVE, "supports": PAPER_SUPPORTS}
    for name, value in fixed.items():
        if getattr(options, name) != value:
            raise OptionError(
                f"{name}: got {getattr(options, name)!r}, but the paper's case has "
                f"{name} = {value!r}; use run_simulation for other cases"
            )
    if options.ts is not None:
        raise OptionError("ts: the paper's case saves 401 times over 40 ms; leave ts unset")
    return options


def paper_numbers(
    curved: dict[float, Response],
    straight: dict[float, Response],
    props: Properties,
    units: str,
) -> dict[str, Any]:
    """The numbers docs/paper_comparison.md quotes, per G level ("10G", "20G"): peak base
    force curved vs straight, the dynamic response factor, head force, mid-span deflection
    at 10-40 ms, shortening, stresses, bending shares, validity and the DRI. ``curved`` and
    ``straight`` map the G level to its response; ``units`` those of the values."""
    out = {}
    m_total = float(props.M) + float(props.mu * props.A * props.L)
    for gz in sorted(curved):
        c, s = curved[gz], straight[gz]
        t_ms = np.asarray(c.t) * 1e3
        sc, ss = channel_stats(c, units), channel_stats(s, units)
        static = m_total * gz * G0  # base force that holds the whole mass at gz G
        head = np.asarray(c.head_force)
        i_pk = int(np.argmax(head))
        later = np.flatnonzero(head[i_pk:] < 0)
        defl_label, defl_scale = channel_unit("midspan_deflection", units)
        defl = np.asarray(c.midspan_deflection) * defl_scale
        at = {f"{tm:g}": float(np.interp(tm, t_ms, defl)) for tm in (10, 20, 30, 40)}
        out[f"{gz:g}G"] = {
            "base_force_max": {
                "curved": sc["base_force"]["max"],
                "straight": ss["base_force"]["max"],
                "t_curved_ms": sc["base_force"]["t_max_ms"],
                "t_straight_ms": ss["base_force"]["t_max_ms"],
                "ratio_curved_to_straight": sc["base_force"]["max_si"] / ss["base_force"]["max_si"],
                "unit": sc["base_force"]["unit"],
            },
            "dynamic_response_factor": {
                "note": "max base force / ((M + mu A L) a), the static load of the whole mass",
                "curved": sc["base_force"]["max_si"] / static,
                "straight": ss["base_force"]["max_si"] / static,
            },
            "head_force": {
                "max_curved": sc["head_force"]["max"],
                "t_max_curved_ms": sc["head_force"]["t_max_ms"],
                "max_straight": ss["head_force"]["max"],
                "t_max_straight_ms": ss["head_force"]["t_max_ms"],
                "min_curved": sc["head_force"]["min"],
                "t_min_curved_ms": sc["head_force"]["t_min_ms"],
                "end_curved": sc["head_force"]["end"],
                "end_straight": ss["head_force"]["end"],
                "first_tension_after_peak_ms": float(t_ms[i_pk + later[0]]) if later.size else None,
                "unit": sc["head_force"]["unit"],
            },
            "midspan_deflection": {
                "at_ms": at,
                "max": sc["midspan_deflection"]["max"],
                "unit": defl_label,
            },
            "axial_shortening_end": {
                "curved": sc["axial_shortening"]["end"],
                "straight": ss["axial_shortening"]["end"],
                "unit": sc["axial_shortening"]["unit"],
            },
            "stress": {
                "peak_total_curved": sc["midspan_stress_total"]["max"],
                "t_peak_total_curved_ms": sc["midspan_stress_total"]["t_max_ms"],
                "peak_total_straight": ss["midspan_stress_total"]["max"],
                "peak_anterior_curved": sc["midspan_stress_anterior"]["max"],
                "t_peak_anterior_curved_ms": sc["midspan_stress_anterior"]["t_max_ms"],
                "unit": sc["midspan_stress_total"]["unit"],
                "note": "mid-span: peak_total (either fibre), peak_anterior (the paper's Fig. 4)",
            },
            "column_stress": {
                "note": "over the whole column (x from the base), each with the peak within "
                "the theory beside it when reached outside it",
                **{
                    key: peak_entry(c, name, "max", loc, units)
                    for key, (name, _, loc) in PEAKS.items()
                    if loc is not None
                },
                "straight_max_stress": peak_entry(s, "max_stress", "max", "max_stress_x", units),
            },
            "bending_share": bending_shares(c, units),
            "bending_share_at_ms": _share_timeline(c),
            "validity": validity_flags(c),
            "max_slope_end_rad": sc["max_slope"]["end"],
            "max_strain_max": {
                "curved": sc["max_strain"]["max"],
                "straight": ss["max_strain"]["max"],
            },
            "validity_straight": validity_flags(s),
            "dri": dri_summary(constant(gz), PAPER_DURATION),
        }
    return out


def _share_timeline(resp: Response) -> dict[str, Any]:
    """Bending share of the mid-span fibre stress at a few times, and the time from which it
    stays at or above 30 % (the paper's figure) up to the end of the run."""
    t_ms = np.asarray(resp.t) * 1e3
    sb = np.abs(np.asarray(resp.midspan_stress_bending, dtype=float))
    sa = np.abs(np.asarray(resp.midspan_stress_axial, dtype=float))
    den = sa + sb
    share = np.where(den > 0, sb / np.where(den > 0, den, 1.0), 0.0)
    out: dict[str, Any] = {
        f"{tm:g}": finite_or_none(np.interp(tm, t_ms, share)) for tm in (10, 20, 25, 30, 35, 40)
    }
    below = np.flatnonzero(share < 0.30)
    if below.size == 0:
        out["at_or_above_30pct_from_ms"] = float(t_ms[0])
    elif below[-1] + 1 < len(t_ms):
        out["at_or_above_30pct_from_ms"] = float(t_ms[below[-1] + 1])
    else:
        out["at_or_above_30pct_from_ms"] = None
    return out


def run_paper(
    out_dir: str | Path = "spinejax-paper",
    *,
    options: SolveOptions | None = None,
    units: str = "imperial",
    props: Properties | None = None,
    echo: TextIO | bool | None = None,
) -> dict[str, Any]:
    """The paper's case as the paper shows it: constant 10 G and 20 G, 40 ms, pinned ends,
    curved and straight (the same properties with Y0 = 0).

    Args:
        out_dir: the output folder (staged, renamed into place when complete).
        options: mode counts, tolerances and solver of the solves (``paper_options``: the
            window, save times and supports are the paper's).
        units: 'imperial' (the paper's) or 'si'.
        props: the properties (default ``Properties.paper_1970()``).
        echo: a text stream (or True for stdout) to print the comparison to.

    Writes Figs. 2-4, the four time series and ``paper_summary.json``; returns the summary.
    """
    check_units(units)
    options = paper_options(options)
    props = Properties.paper_1970() if props is None else props
    straight_props = props.replace(Y0=0.0)
    with staged_output(out_dir, OUTPUT_FILES) as tmp:
        curved = {g: simulate(props, constant(g), options=options) for g in PAPER_LEVELS}
        straight = {g: simulate(straight_props, constant(g), options=options) for g in PAPER_LEVELS}
        table = property_table(props, units)
        recorded = solve_settings(options)
        summary = {
            "spinejax_version": __version__,
            "units": units,
            "settings": {
                "preset": "paper-1970",
                "pulse": "constant",
                "levels_G": list(PAPER_LEVELS),
                **recorded,
                "straight": "the same properties with Y0 = 0",
            },
            "properties": table,
            "paper_claims": PAPER_CLAIMS,
            "checks": {
                "wave_speed_ft_s": table["derived"]["wave_speed"]["value_si"] / 0.3048,
                "lumped_axial_frequency_Hz": table["derived"]["lumped_axial_frequency"]["value_si"],
                "axial_frequency_Hz": table["derived"]["axial_frequency"]["value_si"],
                "d_over_r": float(props.d / props.r),
            },
            "levels": paper_numbers(curved, straight, props, units),
        }
        files: list[str] = list(PAPER_FILES)
        plot_fig2(curved, tmp / files[0], units=units)
        plot_fig3(curved, straight, tmp / files[1], units=units)
        plot_fig4(curved, tmp / files[2], units=units)
        for g in PAPER_LEVELS:
            for kind, resp in (("curved", curved[g]), ("straight", straight[g])):
                name = f"paper_timeseries_{g:g}G_{kind}.csv"
                write_timeseries(tmp / name, resp, units)
                files.append(name)
        summary["files"] = files
        write_json(tmp / "paper_summary.json", summary)
    print_to(echo, format_paper(summary) + f"\nwrote {out_dir}/ ({', '.join(files[:4])}, ...)")
    return summary


def format_paper(summary: dict[str, Any]) -> str:
    """The comparison ``spinejax paper`` prints, from ``paper_summary.json``'s content: the
    wave speed and frequencies against the paper's, and per G level the peak base force
    curved vs straight, the bending share at 40 ms, the validity and the DRI."""
    ch = summary["checks"]
    lines = [
        f"spinejax {summary['spinejax_version']}: the 1970 paper's case "
        "(constant +Gz, 40 ms, pinned)",
        f"  wave speed sqrt(E/mu)        {ch['wave_speed_ft_s']:8.1f} ft/s  (paper: 120 ft/s)",
        f"  lumped EA/L, M + mu A L/2    {ch['lumped_axial_frequency_Hz']:8.2f} Hz"
        "    (paper: 13.5 Hz)",
        f"  continuum rod, first mode    {ch['axial_frequency_Hz']:8.2f} Hz",
    ]
    for key, lv in summary["levels"].items():
        b = lv["base_force_max"]
        bs = lv["bending_share"]["at_end"]["share"]
        v = lv["validity"]
        m = lv["column_stress"]["max_stress_max"]
        inside = m.get("in_theory")
        lines.append(
            f"  {key}: fibre stress over the column, max {m['value']:.4g} {m['unit']} at x = "
            f"{m['x']:.3g} {m['x_unit']}, t = {m['t_ms']:.2f} ms"
            + (
                f" (outside the theory; in theory {inside['value']:.4g} at {inside['t_ms']:.2f} ms,"
                f" x = {inside['x']:.3g})"
                if inside
                else ""
            )
        )
        lines.append(
            f"  {key}: base force max {b['curved']:.4g} {b['unit']} curved vs {b['straight']:.4g} "
            f"straight ({100 * b['ratio_curved_to_straight']:.0f} %); bending share at 40 ms "
            f"{'n/a' if bs is None else f'{100 * bs:.0f} %'}; slope > 0.5 rad from "
            f"{v['first_slope_exceeded_t_ms']} ms; DRI {lv['dri']['value']:.3g}"
        )
    return "\n".join(lines)
