"""One run, as ``spinejax simulate`` makes it: solve, summarise, write the folder, print
the peaks table."""

from __future__ import annotations

import contextvars
import threading
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any, TextIO

from .._dri import dri
from .._errors import OptionError
from .._inputs.forcing import Pulse
from .._inputs.properties import Properties
from .._misc import staged_output, write_json
from .._outputs.response import Response
from .._solve.options import SolveOptions
from .._solve.solve import simulate
from .._units import display_unit
from .output import OUTPUT_FILES, print_to
from .peaks import summarize_run
from .plots import plot_response
from .summary import check_units
from .timeseries import write_mat, write_timeseries

# The rows of the peaks table: label -> key of summary["peaks"]; the column's maxima first.
_PEAK_ROWS = (
    ("fibre stress over the column, max", "max_stress_max"),
    ("  anterior (concave) fibre", "max_stress_anterior_max"),
    ("  posterior (convex) fibre", "max_stress_posterior_max"),
    ("  tensile fibre stress, max", "max_tensile_stress_max"),
    ("mid-span fibre stress, max", "midspan_stress_total_max"),
    ("mid-span deflection, max", "midspan_deflection_max"),
    ("base force, max compression", "base_force_max"),
    ("base force, min (tension < 0)", "base_force_min"),
    ("head force, max compression", "head_force_max"),
    ("head force, min (tension < 0)", "head_force_min"),
    ("max slope (|y'|; exact: |theta|)", "max_slope_max"),
    ("max axial strain", "max_strain_max"),
)
#: Formats ``run_simulation`` writes: CSV and JSON always, ``mat`` (MATLAB) on request.
FORMATS = ("csv", "json", "mat")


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
    formats: Iterable[str] = (),
    status: TextIO | None = None,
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
        figures: also draw ``response.png`` (the solve then also returns the span-wise
            fields, for the span x time map of the fibre stress).
        settings: extra entries of the recorded settings (the CLI records its preset and
            overrides there).
        echo: a text stream (or True for stdout) to print the peaks table to.
        formats: extra formats among ``FORMATS``: 'mat' also writes ``timeseries.mat``
            (MATLAB, through scipy); CSV and JSON are always written.
        status: a text stream for short status lines (solving, writing, with the elapsed
            seconds), or None.

    Writes ``timeseries.csv``, ``summary.json``, (``figures``) ``response.png`` and
    (``'mat'``) ``timeseries.mat``. Returns ``(response, summary)``; raises ``SolveError``
    when the solve fails, ``OutputError`` when ``out_dir`` cannot be used, a
    ``SpinejaxInputError`` for bad arguments.
    """
    check_units(units)
    formats = tuple(formats)
    for f in formats:
        if f not in FORMATS:
            raise OptionError(f"formats: got {f!r}, expected some of {list(FORMATS)}")
    options = SolveOptions() if options is None else options
    record = {"preset": None, "units": units, **(settings or {})}
    start = time.perf_counter()

    def say(text: str) -> None:
        if status is not None:
            print(f"spinejax: {text} ({time.perf_counter() - start:.1f} s)", file=status)

    with staged_output(out_dir, OUTPUT_FILES) as tmp:
        say("solving (the first solve of a shape compiles first)")
        # The summary's DRI is a second program: traced and compiled beside the solve's
        # compile (XLA compiles without holding the GIL), so a cold start pays the longer of
        # the two compiles instead of their sum; summarize_run's own call then finds it.
        # The thread runs in this context (the CLI's program cache is a context variable).
        ctx = contextvars.copy_context()
        warm_dri = threading.Thread(
            target=ctx.run, args=(_warm_dri, pulse, options.t_end), daemon=True
        )
        warm_dri.start()
        try:
            resp = simulate(props, pulse, options=options.replace(fields=figures or options.fields))
        finally:
            # joined before anything propagates: an interpreter that exits while the thread
            # is inside XLA's compiler aborts (exit 134, "terminate called"), so a refused
            # input would not exit 2 with its message
            warm_dri.join()
        say("solved; writing")
        summary = summarize_run(resp, props, pulse, units=units, options=options, settings=record)
        files = ["timeseries.csv", "summary.json"] + (["response.png"] if figures else [])
        files += ["timeseries.mat"] if "mat" in formats else []
        summary["files"] = files
        write_timeseries(tmp / "timeseries.csv", resp, units)
        write_json(tmp / "summary.json", summary)
        if "mat" in formats:
            write_mat(tmp / "timeseries.mat", resp, units, summary)
        if figures:
            label, factor = display_unit("length", units)
            title = (
                f"{summary['pulse']['name']} pulse, {summary['settings']['gz']:g} G, "
                f"{options.supports} ends, Y0 = {float(props.Y0) * factor:.3g} {label}\n"
                f"{summary['model']['text']}"
            )
            plot_response(resp, tmp / "response.png", units=units, title=title)
    say("done")
    print_to(echo, format_peaks(summary) + f"\nwrote {out_dir}/ ({', '.join(files)})")
    return resp, summary


def _warm_dri(pulse: Pulse, duration: Any) -> None:
    """Compile (or load) the DRI's program for ``pulse``; a failure is left to the summary's
    own call, which reports it."""
    try:
        dri(pulse, duration=duration)
    except Exception:  # noqa: BLE001
        pass


_CUSHION_ROWS = (
    ("seat force, max compression", "seat_force_max"),
    ("cushion compression, max", "cushion_compression_max"),
    ("cushion travel (compression / stroke)", "cushion_travel_max"),
)


def _number(e: dict[str, Any]) -> str:
    """A peak's value; a peak still rising (falling, for a minimum) at the last saved time
    of its window is a bound on the peak, written '>=' ('<=')."""
    if e.get("tension") is False:
        return "no tension"
    if e["value"] is None:
        return "n/a"
    bound = ("<=" if e["value"] < 0 else ">=") if e.get("still_rising") else ""
    return f"{bound}{e['value']:.4g}"


def _peak_line(label: str, e: dict[str, Any]) -> str:
    v = _number(e)
    note = ""
    x = f"{e['x']:.3g}" if e.get("x") is not None else ""
    if e.get("outside_theory"):
        inside = e.get("in_theory")
        note = "  * outside the theory; in theory: " + (
            "none (invalid from the start)"
            if inside is None
            else _number(inside)
            if inside.get("tension") is False or inside["value"] is None
            else f"{_number(inside)} at {inside['t_ms']:.2f} ms"
            + (f", x = {inside['x']:.3g}" if inside.get("x") is not None else "")
        )
    return f"  {label:<38}{v:>12}  {e['unit']:<8}{e['t_ms']:>8.2f}{x:>9}{note}"


def _bound_note(pk: dict[str, Any]) -> str | None:
    """The legend of the '>=' / '<=' marks, when the table has any."""
    at_end = any(e.get("still_rising") for e in pk.values())
    at_exit = any((e.get("in_theory") or {}).get("still_rising") for e in pk.values())
    if not (at_end or at_exit):
        return None
    where = [
        w
        for w, on in (
            ("at the end of the run", at_end),
            ("(in theory) at the last time inside the theory", at_exit),
        )
        if on
    ]
    return (
        "  >= / <=: still rising (falling) " + " and ".join(where) + ": the peak lies "
        "beyond it, so the value is a bound, not the peak"
    )


def format_peaks(summary: dict[str, Any]) -> str:
    """The peaks table ``spinejax simulate`` prints, from a run's summary (``summarize_run``
    with its ``settings``): the header (properties, pulse, window, ends, modes) and the model
    (material, seat, restraint, kinematics), the headline (the largest compressive fibre
    stress over the column), the peaks with their units, times and locations (x from the
    base), each peak reached outside the theory marked with the in-theory peak beside it and
    each still rising at the end of its window marked as a bound, the seat cushion's peaks,
    the bending shares, the DRI and the validity."""
    s = summary["settings"]
    missing = [k for k in ("gz", "duration_ms", "supports", "n_axial", "n_bending") if k not in s]
    if missing:
        raise OptionError(
            f"summary: its settings lack {missing}, which the table's header names; make it "
            "with summarize_run(resp, props, pulse, options=<the run's SolveOptions>), or "
            "run with run_simulation(props, pulse, options=...), which records them"
        )
    pk = summary["peaks"]
    pulse = summary.get("pulse", {})
    head = (
        f"spinejax {summary['spinejax_version']}: {s.get('preset') or 'custom'} properties, "
        f"{pulse.get('name') or s.get('pulse')} pulse at {s.get('gz'):g} G, "
        f"{s.get('duration_ms'):g} ms, "
        + (
            f"{s.get('supports')} ends ({s.get('n_axial')} axial / {s.get('n_bending')} bending "
            "modes"
            + (
                f"; accuracy {s['accuracy']:g}: peaks within {s['measured_error']:.1e} measured)"
                if s.get("accuracy") is not None and s.get("measured_error") is not None
                else ")"
            )
            if s.get("kinematics", "moderate") == "moderate"
            else f"{s.get('supports')} ends"
        )
    )
    h = pk["max_stress_max"]
    xu = h.get("x_unit", "")
    flags = [
        f
        for f, on in (
            ("outside the theory", h["outside_theory"]),
            ("still rising at the end of the run", h.get("still_rising")),
        )
        if on
    ]
    headline = (
        f"  largest compressive fibre stress over the column: {h['value']:.4g} {h['unit']} "
        f"at x = {h['x']:.3g} {xu} from the base, t = {h['t_ms']:.2f} ms"
        + (f" ({'; '.join(flags)})" if flags else "")
    )
    lines = [head]
    if summary.get("model"):
        lines.append(f"  model: {summary['model']['text']}")
    window = summary.get("window") or {}
    if window.get("note"):
        lines.append(f"  NOTE: {window['note']}")
    lines += [
        headline,
        f"  {'quantity':<38}{'value':>12}  {'unit':<8}{'t [ms]':>8}{'x [' + xu + ']':>9}",
    ]
    rows = _PEAK_ROWS + tuple(r for r in _CUSHION_ROWS if r[1] in pk)
    lines += [_peak_line(label, pk[key]) for label, key in rows]
    bs = summary["bending_share"]
    for label, key in (("at end", "at_end"), ("at peak stress", "at_peak_total_stress")):
        e = bs[key]
        v = "n/a" if e["share"] is None else f"{100 * e['share']:.1f}"
        lines.append(f"  {'mid-span bending share ' + label:<38}{v:>12}  {'%':<8}{e['t_ms']:>8.2f}")
    if summary.get("dri"):
        d = summary["dri"]
        after = "  (after the run's end: the DRI model runs past it)" if d["peak_after_run"] else ""
        lines.append(
            f"  {'DRI of the seat pan (Stech-Payne)':<38}{d['value']:>12.4g}  {'G':<8}"
            f"{d['t_peak_ms']:>8.2f}{'':>9}{after}"
        )
        lines.append(f"  {'DRI reached within the run':<38}{d['value_within_window']:>12.4g}  G")
    val = summary["validity"]
    if val["valid_throughout"]:
        lines.append(
            "  validity: within the limits throughout ("
            + _limits_text(val)
            + (", cushion within its stroke" if "cushion_travel_max" in pk else "")
            + ")"
        )
    else:
        parts = []
        if val["first_slope_exceeded_t_ms"] is not None:
            t = val["first_slope_exceeded_t_ms"]
            parts.append(f"{val['slope_measure']} > {val['slope_limit_rad']:.4g} rad at {t:.2f} ms")
        if val["first_strain_exceeded_t_ms"] is not None:
            t = val["first_strain_exceeded_t_ms"]
            parts.append(f"strain > {100 * val['strain_limit']:g} % at {t:.2f} ms")
        if val.get("first_stroke_exceeded_t_ms") is not None:
            t = val["first_stroke_exceeded_t_ms"]
            parts.append(f"cushion past its stroke (bottomed out, not modelled) at {t:.2f} ms")
        lines.append(
            "  validity: " + "; ".join(parts) + " (from then on outside the theory, "
            "timeseries.csv valid = 0; peaks marked * were reached there)"
        )
    note = _bound_note(pk)
    if note:
        lines.append(note)
    if any(e.get("tension") is False for e in pk.values()):
        lines.append(
            "  no tension: the force minimum is within the residual at t = 0 (modal "
            "truncation, or the exact chain's lumped base mass; the exact force there is 0) "
            "or within round-off of the force's peak"
        )
    return "\n".join(lines)


def _limits_text(val: dict[str, Any]) -> str:
    return (
        f"{val['slope_measure']} <= {val['slope_limit_rad']:.4g} rad, strain <= "
        f"{100 * val['strain_limit']:g} %"
    )
