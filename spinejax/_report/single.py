"""One run, as ``spinejax simulate`` makes it: solve, summarise, write the folder, print
the peaks table."""

from __future__ import annotations

from pathlib import Path
from typing import Any, TextIO

from .._forcing import Pulse
from .._misc import staged_output, write_json
from .._options import SolveOptions
from .._properties import Properties
from .._response import Response
from .._solve import simulate
from .._units import display_unit
from .output import OUTPUT_FILES, print_to
from .plots import plot_response
from .summary import check_units, solve_settings, summarize_run
from .timeseries import write_timeseries

# The rows of the peaks table: label -> key of summary["peaks"].
_PEAK_ROWS = (
    ("mid-span deflection, max", "midspan_deflection_max"),
    ("base force, max compression", "base_force_max"),
    ("base force, min (tension < 0)", "base_force_min"),
    ("head force, max compression", "head_force_max"),
    ("head force, min (tension < 0)", "head_force_min"),
    ("mid-span fibre stress, max", "midspan_stress_total_max"),
    ("max slope |y'|", "max_slope_max"),
    ("max axial strain", "max_strain_max"),
)


def run_simulation(
    props: Properties,
    pulse: Pulse,
    *,
    options: SolveOptions | None = None,
    out_dir: str | Path = "spinejax-out",
    units: str = "imperial",
    figures: bool = True,
    settings: dict[str, Any] | None = None,
    echo: TextIO | bool | None = None,
) -> tuple[Response, dict[str, Any]]:
    """Solve, summarise and write a run: what ``spinejax simulate`` does, in one call.

    Args:
        props, pulse: the column's properties and the base acceleration.
        options: the solve's ``SolveOptions`` (default ``SolveOptions()``: 40 ms, 401 saved
            times, pinned ends, 32 axial / 32 bending modes); its duration, supports, mode
            counts, tolerances and save count are recorded in summary.json's ``settings``.
        out_dir: the output folder; written into a staging folder beside it and renamed
            into place when complete (a folder of a previous run is replaced, one with
            other files is refused).
        units: 'imperial' (the paper's) or 'si', for the files and the table.
        figures: also draw ``response.png``.
        settings: extra entries of the recorded settings (the CLI records its preset and
            overrides there).
        echo: a text stream (or True for stdout) to print the peaks table to.

    Writes ``timeseries.csv``, ``summary.json`` and (``figures``) ``response.png``. Returns
    ``(response, summary)``; raises ``SolveError`` when the solve fails, ``OutputError``
    when ``out_dir`` cannot be used, a ``SpinejaxInputError`` for bad arguments.
    """
    check_units(units)
    options = SolveOptions() if options is None else options
    record = {
        "preset": None,
        "pulse": _describe(pulse),
        "gz": float(pulse.peak_G),
        **solve_settings(options),
        "units": units,
    }
    record.update(settings or {})
    with staged_output(out_dir, OUTPUT_FILES) as tmp:
        resp = simulate(props, pulse, options=options)
        summary = summarize_run(resp, props, pulse, units=units, settings=record)
        files = ["timeseries.csv", "summary.json"] + (["response.png"] if figures else [])
        summary["files"] = files
        write_timeseries(tmp / "timeseries.csv", resp, units)
        write_json(tmp / "summary.json", summary)
        if figures:
            label, factor = display_unit("length", units)
            title = (
                f"{record['pulse']} pulse, {record['gz']:g} G, {options.supports} ends, "
                f"Y0 = {float(props.Y0) * factor:.3g} {label}"
            )
            plot_response(resp, tmp / "response.png", units=units, title=title)
    print_to(echo, format_peaks(summary) + f"\nwrote {out_dir}/ ({', '.join(files)})")
    return resp, summary


def _describe(pulse: Pulse) -> str:
    # the built-in pulses describe themselves; a user's Pulse subclass need not
    describe = getattr(pulse, "describe", None)
    return str(describe()) if callable(describe) else type(pulse).__name__


def format_peaks(summary: dict[str, Any]) -> str:
    """The peaks table ``spinejax simulate`` prints, from a run's summary (``summarize_run``
    with its ``settings``): the peaks with their units and times, the bending shares, the
    DRI and the validity."""
    s = summary["settings"]
    pk = summary["peaks"]
    head = (
        f"spinejax {summary['spinejax_version']}: {s.get('preset') or 'custom'} properties, "
        f"{s.get('pulse')} pulse at {s.get('gz'):g} G, {s.get('duration_ms'):g} ms, "
        f"{s.get('supports')} ends ({s.get('n_axial')} axial / {s.get('n_bending')} bending modes)"
    )
    lines = [head, f"  {'quantity':<32}{'value':>12}  {'unit':<8}{'t [ms]':>8}"]
    for label, key in _PEAK_ROWS:
        e = pk[key]
        v = "n/a" if e["value"] is None else f"{e['value']:.4g}"
        lines.append(f"  {label:<32}{v:>12}  {e['unit']:<8}{e['t_ms']:>8.2f}")
    bs = summary["bending_share"]
    for label, key in (("at end", "at_end"), ("at peak stress", "at_peak_total_stress")):
        e = bs[key]
        v = "n/a" if e["share"] is None else f"{100 * e['share']:.1f}"
        lines.append(f"  {'bending share ' + label:<32}{v:>12}  {'%':<8}{e['t_ms']:>8.2f}")
    if summary.get("dri"):
        d = summary["dri"]
        lines.append(
            f"  {'DRI (Stech-Payne)':<32}{d['value']:>12.4g}  {'G':<8}{d['t_peak_ms']:>8.2f}"
        )
        lines.append(f"  {'DRI reached within the run':<32}{d['value_within_window']:>12.4g}  G")
    val = summary["validity"]
    if val["valid_throughout"]:
        lines.append("  validity: slope and strain within the limits throughout")
    else:
        parts = []
        if val["first_slope_exceeded_t_ms"] is not None:
            t = val["first_slope_exceeded_t_ms"]
            parts.append(f"slope > {val['slope_limit_rad']:g} rad at {t:.2f} ms")
        if val["first_strain_exceeded_t_ms"] is not None:
            t = val["first_strain_exceeded_t_ms"]
            parts.append(f"strain > {100 * val['strain_limit']:g} % at {t:.2f} ms")
        lines.append("  validity: " + "; ".join(parts) + " (later results outside the theory)")
    return "\n".join(lines)
