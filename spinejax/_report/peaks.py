"""summary.json of one run: its peaks, each with its value, unit, time, where it is for the
column's maxima, whether it was reached outside the theory (and the in-theory peak beside
it), and, for the force minima, whether there is tension at all; the pulse as it ran; and
``summarize_run``, which puts the summary together."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._inputs.forcing import Pulse
from .._inputs.properties import Properties
from .._outputs.response import Response
from .._solve.options import SolveOptions
from .._version import __version__
from .summary import (
    bending_shares,
    channel_stats,
    channel_unit,
    check_units,
    dri_summary,
    finite_or_none,
    model_record,
    property_table,
    solve_settings,
    validity_flags,
    window_record,
)

# key of summary["peaks"] -> (channel, "max" | "min", location channel or None)
PEAKS: dict[str, tuple[str, str, str | None]] = {
    "max_stress_max": ("max_stress", "max", "max_stress_x"),
    "max_stress_anterior_max": ("max_stress_anterior", "max", "max_stress_anterior_x"),
    "max_stress_posterior_max": ("max_stress_posterior", "max", "max_stress_posterior_x"),
    "max_tensile_stress_max": ("max_tensile_stress", "max", "max_tensile_stress_x"),
    "midspan_stress_total_max": ("midspan_stress_total", "max", None),
    "midspan_deflection_max": ("midspan_deflection", "max", None),
    "base_force_max": ("base_force", "max", None),
    "base_force_min": ("base_force", "min", None),
    "head_force_max": ("head_force", "max", None),
    "head_force_min": ("head_force", "min", None),
    "max_slope_max": ("max_slope", "max", None),
    "max_strain_max": ("max_strain", "max", None),
}

#: The headline peak of a run: the largest compressive fibre stress over the column.
HEADLINE = "max_stress_max"

# The end forces are exactly 0 at t = 0 (the column starts at rest, unloaded); what a modal
# solve gives there is its truncation residual (0.24-0.48 lbf at the paper's 20 G). A
# minimum is tension only when it is more negative than this many times that residual.
TENSION_RESIDUALS = 2.0
# Where the force at t = 0 is exactly 0 (a seat cushion's, the exact chain's) the residual
# says nothing, and a minimum of round-off size (-1e-6 lbf against a 1,000 lbf peak) is not
# tension: a tension counts only past this fraction of the force's peak magnitude, far above
# the time stepping's error (rtol 1e-8) and far below any tension that matters.
TENSION_FLOOR = 1e-6

OUTSIDE_NOTE = (
    "outside_theory: the peak was reached at or after the first saved time outside the "
    "theory's validity limits (slope or strain); in_theory is the largest value before it. "
    "still_rising: the peak is at the last saved time (of the run; in in_theory, of the "
    "part inside the theory) and the channel was still rising into it: the run or the "
    "theory ended before the peak did, so the value is a bound, not the peak"
)


def _pick(v: np.ndarray, how: str) -> int:
    return int(np.nanargmax(v) if how == "max" else np.nanargmin(v))


def _value(resp: Response, name: str, loc: str | None, i: int, units: str) -> dict[str, Any]:
    """Value (display and SI), unit, time and (``loc``) location of channel ``name`` at
    saved time ``i``."""
    v = float(np.asarray(getattr(resp, name))[i])
    label, scale = channel_unit(name, units)
    label_si, _ = channel_unit(name, "si")
    out: dict[str, Any] = {
        "value": finite_or_none(v * scale),
        "unit": label,
        "value_si": finite_or_none(v),
        "unit_si": label_si,
        "t_ms": float(np.asarray(resp.t)[i] * 1e3),
    }
    if loc is not None:
        x = float(np.asarray(getattr(resp, loc))[i])
        xlabel, xscale = channel_unit(loc, units)
        out.update(x=finite_or_none(x * xscale), x_unit=xlabel, x_si=finite_or_none(x))
        out["x_from"] = "base"
    return out


def _rising_into(v: np.ndarray, i: int, how: str) -> bool:
    """Whether the channel was still moving towards its extreme (``how``) into saved time
    ``i``: the peak there is a bound, not the peak."""
    if i == 0:
        return False
    return bool(v[i] > v[i - 1]) if how == "max" else bool(v[i] < v[i - 1])


def peak_entry(resp: Response, name: str, how: str, loc: str | None, units: str) -> dict[str, Any]:
    """One peak (max or min over the run) of channel ``name``.

    ``outside_theory``: True when it was reached at or after the validity exit, with
    ``in_theory``, the peak over the valid part of the run (None when the run starts
    outside the theory). ``still_rising``: the peak is at the run's last saved time and the
    channel was still moving towards it there, so the run ended before the peak did: the
    value is a lower bound of the peak (an upper bound for a minimum). In ``in_theory``,
    ``still_rising`` says the same of the last time inside the theory (the peak the theory
    can give is at its validity exit)."""
    v = np.asarray(getattr(resp, name), dtype=float)
    i = _pick(v, how)
    out = _value(resp, name, loc, i, units)
    invalid = np.flatnonzero(~np.asarray(resp.valid))
    exit_i = int(invalid[0]) if invalid.size else len(v)
    out["still_rising"] = bool(i == len(v) - 1 and _rising_into(v, i, how))
    out["outside_theory"] = bool(i >= exit_i)
    if out["outside_theory"]:
        if exit_i > 0:
            j = _pick(v[:exit_i], how)
            out["in_theory"] = _value(resp, name, loc, j, units)
            out["in_theory"]["still_rising"] = bool(j == exit_i - 1 and _rising_into(v, j, how))
        else:
            out["in_theory"] = None
    return out


def tension_check(entry: dict[str, Any], resp: Response, name: str) -> dict[str, Any]:
    """Mark a force minimum: ``tension`` True only when it is below -TENSION_RESIDUALS times
    the residual at t = 0 (where the exact force is 0) and below -TENSION_FLOOR times the
    force's peak magnitude; otherwise its value is None and the note says there is no
    tension. The same rule for its ``in_theory`` minimum."""
    v = np.asarray(getattr(resp, name), dtype=float)
    residual = abs(float(v[0]))
    tol = max(TENSION_RESIDUALS * residual, TENSION_FLOOR * float(np.nanmax(np.abs(v))))
    note = (
        f"no tension: the minimum is within the residual at t = 0 (|{name}| there, where the "
        f"exact value is 0, times {TENSION_RESIDUALS:g}: the modal truncation's, or the exact "
        f"chain's lumped base mass) or within {TENSION_FLOOR:g} of the force's peak (round-off)"
    )
    for e in (entry, entry.get("in_theory")):
        if not e:
            continue
        e["tension"] = bool(e["value_si"] is not None and e["value_si"] < -tol)
        if not e["tension"]:
            e["value_raw"], e["value"], e["value_si"] = e["value"], None, None
            e["note"] = note
    entry["residual_at_t0_si"] = residual
    return entry


#: The seat cushion's own peaks (seat='cushion'), after ``PEAKS``.
CUSHION_PEAKS: dict[str, tuple[str, str, str | None]] = {
    "seat_force_max": ("seat_force", "max", None),
    "cushion_compression_max": ("cushion_compression", "max", None),
    "cushion_travel_max": ("cushion_travel", "max", None),
}


def peak_table(resp: Response, units: str, seat: str = "rigid") -> dict[str, dict[str, Any]]:
    """summary.json ``peaks``: every entry of ``PEAKS`` (and ``CUSHION_PEAKS`` with
    ``seat='cushion'``), the force minima checked for tension."""
    out = {}
    table = {**PEAKS, **CUSHION_PEAKS} if seat == "cushion" else PEAKS
    for key, (name, how, loc) in table.items():
        e = peak_entry(resp, name, how, loc, units)
        out[key] = tension_check(e, resp, name) if how == "min" and "force" in name else e
    return out


def describe_pulse(pulse: Pulse) -> str:
    """The pulse's own description (``Pulse.describe``: 'constant', 'half-sine:100', a
    file name)."""
    return str(pulse.describe())


def pulse_name(pulse: Pulse) -> str:
    """``describe_pulse`` with a file named by its name alone, not its path (``Pulse.title``;
    for titles and headers; summary.json's ``pulse.source`` keeps the path)."""
    return str(pulse.title())


def pulse_record(pulse: Pulse) -> dict[str, Any]:
    """The pulse as it ran: ``source`` (its description: the file and whether it ran as
    measured or scaled), ``kind``, ``peak_G`` (the peak |a| it ran at, in G) and ``scaled``
    (True when a tabulated pulse was rescaled from its own amplitude, with
    ``measured_peak_G`` and ``scaled_to_G``; False for the analytic pulses, which run at the
    requested peak), and for a table its time span (a(t) is zero after its end)."""
    out: dict[str, Any] = {
        "source": describe_pulse(pulse),
        "name": pulse_name(pulse),
        "kind": type(pulse).__name__,
        "peak_G": float(pulse.peak_G),
        "scaled": getattr(pulse, "scaled_to_G", None) is not None,
    }
    out.update(pulse.record_fields())  # a table: its file, peaks and span
    return out


def summarize_run(
    resp: Response,
    props: Properties,
    pulse: Pulse,
    *,
    units: str = "imperial",
    options: SolveOptions | None = None,
    settings: dict[str, Any] | None = None,
    with_dri: bool = True,
) -> dict[str, Any]:
    """The content of ``summary.json`` for one solve: version, units, the recorded
    ``settings``, the pulse as it ran, the property table (the Euler load of
    ``settings['supports']``, default pinned), the headline (the largest compressive fibre
    stress over the column), the peaks (with time, location and whether outside the theory),
    bending shares, validity flags, the DRI (``with_dri``) and every channel's statistics.
    Forces and stresses are compression positive, so a channel's max is its peak compression
    and its min its peak tension. ``options``: the run's ``SolveOptions``, recorded in
    ``settings`` (``solve_settings``) with the pulse; ``settings`` adds to or overrides
    them (``format_peaks`` needs the solve's, from one or the other)."""
    check_units(units)
    settings = {
        "pulse": describe_pulse(pulse),
        "gz": float(pulse.peak_G),
        **({} if options is None else solve_settings(options)),
        **(settings or {}),
    }
    duration = float(np.asarray(resp.t)[-1])
    seat = settings.get("seat", "rigid")
    peaks = peak_table(resp, units, seat)
    return {
        "spinejax_version": __version__,
        "units": units,
        "sign_convention": "forces and stresses compression positive; max = compression, "
        "min = tension",
        "settings": settings,
        "pulse": pulse_record(pulse),
        "properties": property_table(props, units, settings.get("supports", "pinned")),
        "model": model_record(props, settings, units),
        "window": window_record(resp, pulse),
        "headline": {
            "what": "largest compressive fibre stress over the column (either fibre)",
            "key": HEADLINE,
            **peaks[HEADLINE],
        },
        "peaks": peaks,
        "peaks_note": OUTSIDE_NOTE,
        "bending_share": bending_shares(resp, units),
        "validity": validity_flags(resp),
        "dri": dri_summary(pulse, duration, seat) if with_dri else None,
        "channels": channel_stats(resp, units),
        "solver": {"ok": bool(resp.ok), "num_steps": int(resp.num_steps)},
    }
