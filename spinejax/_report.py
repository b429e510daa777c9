"""Run summaries, CSV/JSON output, the terminal peaks table and the figures.

``run_simulation`` is the one-call Python equivalent of ``spinejax simulate`` and
``run_paper`` of ``spinejax paper``. Output goes to a staging folder beside the target that
is renamed into place only when everything has been written, so a folder that exists under
the target's name is always complete.

matplotlib is imported only inside the plotting functions (``import spinejax`` stays cheap);
figures are drawn on matplotlib's Agg canvas, never through pyplot, so no display is needed.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from ._dri import OMEGA, ZETA, dri
from ._forcing import Pulse
from ._properties import PROPERTY_FIELDS, Properties
from ._solve import CHANNELS, SLOPE_LIMIT, STRAIN_LIMIT, Response, simulate
from ._units import G0, UNIT_SYSTEMS, display_unit, si_label

UNITS = ("imperial", "si")

# Files spinejax writes; an existing --out folder holding only these may be replaced.
OUTPUT_FILES = {
    "timeseries.csv",
    "summary.json",
    "response.png",
    "fig2_midspan_deflection.png",
    "fig3_axial_force.png",
    "fig4_fibre_stress.png",
    "paper_summary.json",
    "paper_timeseries_10G_curved.csv",
    "paper_timeseries_10G_straight.csv",
    "paper_timeseries_20G_curved.csv",
    "paper_timeseries_20G_straight.csv",
}


class OutputError(OSError):
    """The output folder cannot be written (or would overwrite files spinejax did not write)."""


# ---------------------------------------------------------------------------------------------
# units and small helpers


def _check_units(units: str) -> None:
    if units not in UNITS:
        raise ValueError(f"units: got {units!r}, expected one of {list(UNITS)}")


def channel_unit(name: str, units: str) -> tuple[str, float]:
    """(unit label, scale from SI) of an output channel in the ``units`` system."""
    kind = CHANNELS[name][0]
    sysu = UNIT_SYSTEMS[units]
    if kind in sysu:
        suffix, scale = sysu[kind]
        return suffix.replace("_", " "), scale
    if kind == "rad":
        return "rad", 1.0
    return "", 1.0


def _convert(value_si: float, kind: str, units: str) -> tuple[float, str]:
    label, factor = display_unit(kind, units)
    return float(value_si) * factor, label


def _f(x) -> float | None:
    """A JSON-safe float (None for NaN/inf)."""
    x = float(x)
    return x if math.isfinite(x) else None


def _first_true(mask: np.ndarray, t_ms: np.ndarray) -> float | None:
    idx = np.flatnonzero(mask)
    return float(t_ms[idx[0]]) if idx.size else None


def _share(bending: float, axial: float) -> float | None:
    """Share of the fibre stress carried by bending, |sb| / (|sa| + |sb|), in [0, 1]: what the
    paper's "bending moment stress contribution ... about 30 percent" measures when the axial
    part is compressive, and still bounded when the axial part turns tensile."""
    den = abs(axial) + abs(bending)
    return _f(abs(bending) / den) if den != 0 else None


# ---------------------------------------------------------------------------------------------
# summary


def property_table(props: Properties, units: str) -> dict[str, Any]:
    """Every property in SI and in the display units, plus the derived quantities."""
    si = props.as_dict()
    si["mu"] = float(props.mu)
    kinds = {k: v[0] for k, v in PROPERTY_FIELDS.items()}
    kinds["mu"] = "density"
    display = {}
    for k, v in si.items():
        value, label = _convert(v, kinds[k], units)
        display[k] = {"value": value, "unit": label}
    derived_si = {
        "wave_speed": (float(props.wave_speed), "velocity"),
        "lumped_axial_frequency": (float(props.lumped_axial_frequency()), "frequency"),
        "axial_frequency": (float(props.axial_frequency()), "frequency"),
        "euler_load": (float(props.euler_load), "force"),
        "EI": (float(props.EI), "flexural_rigidity"),
    }
    derived = {}
    for k, (v, kind) in derived_si.items():
        value, label = _convert(v, kind, units)
        derived[k] = {"value": value, "unit": label, "value_si": v, "unit_si": si_label(kind)}
    derived["wave_speed"]["note"] = "sqrt(E/mu), the continuum compressional wave speed"
    derived["lumped_axial_frequency"]["note"] = (
        "sqrt(k/m)/(2 pi), k = EA/L, m = M + mu A L/2: the paper's 13.5 Hz"
    )
    derived["axial_frequency"]["note"] = "first mode of the straight rod with end mass"
    derived["euler_load"]["note"] = "pinned-pinned pi^2 EI / L^2"
    return {"si": si, "display": display, "derived": derived}


def channel_stats(resp: Response, units: str) -> dict[str, dict[str, Any]]:
    """max, min and end value (with times) of every channel, display units and SI."""
    t_ms = np.asarray(resp.t) * 1e3
    out = {}
    for name, (_, desc) in CHANNELS.items():
        v = np.asarray(getattr(resp, name), dtype=float)
        label, scale = channel_unit(name, units)
        label_si, _ = channel_unit(name, "si")
        i, j = int(np.nanargmax(v)), int(np.nanargmin(v))
        out[name] = {
            "unit": label,
            "max": _f(v[i] * scale),
            "t_max_ms": float(t_ms[i]),
            "min": _f(v[j] * scale),
            "t_min_ms": float(t_ms[j]),
            "end": _f(v[-1] * scale),
            "unit_si": label_si,
            "max_si": _f(v[i]),
            "min_si": _f(v[j]),
            "end_si": _f(v[-1]),
            "description": desc,
        }
    return out


def _peak_entry(stats, name, which):
    s = stats[name]
    key = "max" if which == "max" else "min"
    return {
        "value": s[key],
        "unit": s["unit"],
        "value_si": s[key + "_si"],
        "unit_si": s["unit_si"],
        "t_ms": s[f"t_{key}_ms"],
    }


def validity_flags(resp: Response) -> dict[str, Any]:
    t_ms = np.asarray(resp.t) * 1e3
    slope = np.asarray(resp.max_slope) > SLOPE_LIMIT
    strain = np.asarray(resp.max_strain) > STRAIN_LIMIT
    return {
        "slope_limit_rad": SLOPE_LIMIT,
        "strain_limit": STRAIN_LIMIT,
        "valid_throughout": bool(not (slope | strain).any()),
        "first_invalid_t_ms": _first_true(slope | strain, t_ms),
        "first_slope_exceeded_t_ms": _first_true(slope, t_ms),
        "first_strain_exceeded_t_ms": _first_true(strain, t_ms),
        "note": (
            "first saved time at which max |y'| exceeds the slope limit or max |axial strain| "
            "the strain limit (null: never); later results are outside the moderate-rotation, "
            "small-strain theory"
        ),
    }


def bending_shares(resp: Response, units: str) -> dict[str, Any]:
    """Bending share |sb| / (|sa| + |sb|) of the mid-span maximum fibre stress at the end time
    and at the peak total stress (see ``_share``)."""
    t_ms = np.asarray(resp.t) * 1e3
    sb = np.asarray(resp.midspan_stress_bending, dtype=float)
    sa = np.asarray(resp.midspan_stress_axial, dtype=float)
    st = np.asarray(resp.midspan_stress_total, dtype=float)
    label, scale = channel_unit("midspan_stress_total", units)
    k = int(np.nanargmax(st))

    def at(i):
        return {
            "t_ms": float(t_ms[i]),
            "share": _share(sb[i], sa[i]),
            "bending": _f(sb[i] * scale),
            "axial": _f(sa[i] * scale),
            "total": _f(st[i] * scale),
            "unit": label,
        }

    return {"at_end": at(len(st) - 1), "at_peak_total_stress": at(k)}


def dri_summary(pulse: Pulse, duration: float) -> dict[str, Any]:
    value, t, delta = dri(pulse, duration=duration)
    t = np.asarray(t)
    x = np.asarray(delta) * OMEGA**2 / G0
    inside = t <= duration * (1 + 1e-12)
    return {
        "value": float(value),
        "unit": "G",
        "t_peak_ms": float(t[int(np.argmax(x))] * 1e3),
        "value_within_window": float(np.max(x[inside])),
        "integrated_to_ms": float(t[-1] * 1e3),
        "omega_rad_s": OMEGA,
        "zeta": ZETA,
        "model": (
            "Stech-Payne single-DOF: delta'' + 2 zeta omega delta' + omega^2 delta = a(t), "
            "DRI = omega^2 max(delta) / g; integrated past the peak (sustained pulses: at least "
            "one damped period; finite pulses: 3 damped periods after the pulse ends)"
        ),
    }


def summarize(
    resp: Response,
    props: Properties,
    pulse: Pulse,
    *,
    units: str = "imperial",
    settings: dict[str, Any] | None = None,
    with_dri: bool = True,
) -> dict[str, Any]:
    """The content of ``summary.json`` for one solve."""
    from . import __version__

    _check_units(units)
    stats = channel_stats(resp, units)
    duration = float(np.asarray(resp.t)[-1])
    peaks = {
        "midspan_deflection_max": _peak_entry(stats, "midspan_deflection", "max"),
        "base_force_max": _peak_entry(stats, "base_force", "max"),
        "base_force_min": _peak_entry(stats, "base_force", "min"),
        "head_force_max": _peak_entry(stats, "head_force", "max"),
        "head_force_min": _peak_entry(stats, "head_force", "min"),
        "midspan_stress_total_max": _peak_entry(stats, "midspan_stress_total", "max"),
        "max_slope_max": _peak_entry(stats, "max_slope", "max"),
        "max_strain_max": _peak_entry(stats, "max_strain", "max"),
    }
    out = {
        "spinejax_version": __version__,
        "units": units,
        "sign_convention": "forces and stresses compression positive; max = compression, "
        "min = tension",
        "settings": dict(settings or {}),
        "properties": property_table(props, units),
        "peaks": peaks,
        "bending_share": bending_shares(resp, units),
        "validity": validity_flags(resp),
        "dri": dri_summary(pulse, duration) if with_dri else None,
        "channels": stats,
        "solver": {"ok": bool(resp.ok), "num_steps": int(resp.num_steps)},
    }
    return out


# ---------------------------------------------------------------------------------------------
# files


def write_timeseries(path: str | Path, resp: Response, units: str = "imperial") -> None:
    """``Response.columns(units)`` plus ``valid`` (0/1), full float precision."""
    cols = resp.columns(units)
    cols["valid"] = np.asarray(resp.valid).astype(int)
    names = list(cols)
    rows = zip(*(np.asarray(cols[n]).tolist() for n in names))
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in rows:
            w.writerow([repr(v) if isinstance(v, float) else v for v in row])


def read_timeseries(path: str | Path) -> dict[str, np.ndarray]:
    """Read a ``timeseries.csv`` back into float arrays by column."""
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        header = next(r)
        data = np.asarray([[float(v) for v in row] for row in r], dtype=float)
    return {h: data[:, i] for i, h in enumerate(header)}


def write_json(path: str | Path, data: dict[str, Any]) -> None:
    with open(path, "w") as fh:
        json.dump(data, fh, indent=2, allow_nan=False)
        fh.write("\n")


@contextlib.contextmanager
def staged_output(out_dir: str | Path) -> Iterator[Path]:
    """Yield a fresh staging folder beside ``out_dir``; on success rename it to ``out_dir``.

    An existing ``out_dir`` is replaced only when it is empty or holds nothing but files that
    spinejax writes (a previous run); otherwise ``OutputError`` is raised before anything is
    computed. On any failure the staging folder (and any parent folders created for it) are
    removed, so nothing is left under the target's name.
    """
    target = Path(out_dir).absolute()
    here = Path.cwd().resolve()
    if target.resolve() in (here, *here.parents):
        raise OutputError(
            f"--out {str(out_dir)!r} is the current folder or above it; name a new folder"
        )
    if target.exists() or target.is_symlink():
        if not target.is_dir():
            raise OutputError(f"--out {str(out_dir)!r} exists and is not a folder")
        foreign = sorted(p.name for p in target.iterdir() if p.name not in OUTPUT_FILES)
        if foreign:
            shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
            raise OutputError(
                f"--out {str(out_dir)!r} already holds files spinejax did not write ({shown}); "
                "choose a new folder or empty it"
            )
    parent = target.absolute().parent
    created = []
    p = parent
    while not p.exists():
        created.append(p)
        p = p.parent
    try:
        for d in reversed(created):
            d.mkdir()
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=parent))
    except OSError as e:
        _remove_created(created)
        raise OutputError(
            f"--out {str(out_dir)!r}: cannot create the output folder ({e.strerror or e})"
        ) from None
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=parent))
            os.rename(target, old / "previous")
            os.rename(tmp, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_created(created)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _remove_created(created: list[Path]) -> None:
    for d in created:  # deepest first
        with contextlib.suppress(OSError):
            d.rmdir()


# ---------------------------------------------------------------------------------------------
# terminal table


def format_peaks(summary: dict[str, Any]) -> str:
    """The short peaks table printed by ``spinejax simulate``."""
    s = summary["settings"]
    pk = summary["peaks"]
    head = (
        f"spinejax {summary['spinejax_version']}: {s.get('preset') or 'custom'} properties, "
        f"{s.get('pulse')} pulse at {s.get('gz'):g} G, {s.get('duration_ms'):g} ms, "
        f"{s.get('supports')} ends ({s.get('n_axial')} axial / {s.get('n_bending')} bending modes)"
    )
    rows = [
        ("mid-span deflection, max", pk["midspan_deflection_max"]),
        ("base force, max compression", pk["base_force_max"]),
        ("base force, min (tension < 0)", pk["base_force_min"]),
        ("head force, max compression", pk["head_force_max"]),
        ("head force, min (tension < 0)", pk["head_force_min"]),
        ("mid-span fibre stress, max", pk["midspan_stress_total_max"]),
        ("max slope |y'|", pk["max_slope_max"]),
        ("max axial strain", pk["max_strain_max"]),
    ]
    lines = [head, f"  {'quantity':<32}{'value':>12}  {'unit':<8}{'t [ms]':>8}"]
    for label, e in rows:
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


# ---------------------------------------------------------------------------------------------
# figures


def _figure(nrows: int, ncols: int, size: tuple[float, float]):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def _shade_invalid(ax, resp: Response) -> None:
    """Grey from the first saved time past either validity limit (slope or strain)."""
    t_ms = np.asarray(resp.t) * 1e3
    first = _first_true(~np.asarray(resp.valid), t_ms)
    if first is not None:
        ax.axvspan(first, t_ms[-1], color="0.5", alpha=0.2, zorder=0, lw=0)


_INVALID_NOTE = (
    f"grey: outside the theory (slope > {SLOPE_LIMIT:g} rad or axial strain > "
    f"{100 * STRAIN_LIMIT:g} %)"
)


def _series(resp: Response, name: str, units: str):
    label, scale = channel_unit(name, units)
    return np.asarray(resp.t) * 1e3, np.asarray(getattr(resp, name)) * scale, label


def plot_response(resp: Response, path: str | Path, *, units: str = "imperial", title: str = ""):
    """response.png: deflection, end forces, mid-span stresses and slope with its limit."""
    fig, ax = _figure(2, 2, (11, 7.5))
    t, y, lab = _series(resp, "midspan_deflection", units)
    a = ax[0, 0]
    a.plot(t, y, "C0", label="mid-span deflection y - y0")
    a.plot(*_series(resp, "axial_shortening", units)[:2], "C1", label="axial shortening")
    a.set_ylabel(f"displacement [{lab}]")
    a.set_title("Deflection and shortening")
    a = ax[0, 1]
    for name, style, text in (
        ("base_force", "C0", "base (load end)"),
        ("head_force", "C3", "head end"),
        ("midspan_force", "C2--", "mid-span"),
    ):
        t, y, lab = _series(resp, name, units)
        a.plot(t, y, style, label=text)
    a.axhline(0.0, color="k", lw=0.5)
    a.set_ylabel(f"axial force, compression > 0 [{lab}]")
    a.set_title("Axial force")
    a = ax[1, 0]
    for name, style, text in (
        ("midspan_stress_total", "k", "max fibre stress (total)"),
        ("midspan_stress_axial", "C0--", "axial part P/A"),
        ("midspan_stress_bending", "C3-.", "bending part |M| d / I"),
    ):
        t, y, lab = _series(resp, name, units)
        a.plot(t, y, style, label=text)
    a.set_ylabel(f"mid-span stress, compression > 0 [{lab}]")
    a.set_title("Mid-span fibre stress")
    a = ax[1, 1]
    t, y, _ = _series(resp, "max_slope", units)
    a.plot(t, y, "C0", label="max |y'| over the column")
    a.axhline(SLOPE_LIMIT, color="C3", ls="--", label=f"validity limit {SLOPE_LIMIT:g} rad")
    a.set_ylabel("slope [rad]")
    a.set_title("Maximum slope")
    for a in ax.flat:
        _shade_invalid(a, resp)
        a.set_xlabel("time [ms]")
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle((title + "\n" if title else "") + _INVALID_NOTE, fontsize=10)
    fig.savefig(path, dpi=120)


def plot_fig2(curved: dict[float, Response], path: str | Path, *, units: str = "imperial"):
    """Paper Fig. 2: mid-span deflection and total axial displacement at each G level."""
    fig, ax = _figure(1, 2, (11, 4.5))
    for k, (gz, resp) in enumerate(sorted(curved.items())):
        c = f"C{k}"
        t, y, lab = _series(resp, "midspan_deflection", units)
        ax[0, 0].plot(t, y, c, label=f"{gz:g} G")
        t, y, lab2 = _series(resp, "axial_shortening", units)
        ax[0, 1].plot(t, y, c, label=f"{gz:g} G, shortening U_b - u(L)")
        t, y, _ = _series(resp, "head_displacement", units)
        ax[0, 1].plot(t, y, c + "--", label=f"{gz:g} G, head displacement u(L)")
    ax[0, 0].set_ylabel(f"mid-span lateral deflection y - y0 [{lab}]")
    ax[0, 0].set_title("Mid-span deflection")
    ax[0, 1].set_ylabel(f"axial displacement [{lab2}]")
    ax[0, 1].set_title("Total axial displacement")
    _finish(fig, ax, curved, "Fig. 2: mid-span deflections (curved column, constant +Gz)")
    fig.savefig(path, dpi=120)


def plot_fig3(
    curved: dict[float, Response],
    straight: dict[float, Response],
    path: str | Path,
    *,
    units: str = "imperial",
):
    """Paper Fig. 3: axial force at the load (base) and head ends, straight vs curved."""
    levels = sorted(curved)
    fig, ax = _figure(2, len(levels), (5.5 * len(levels), 7.5))
    for j, gz in enumerate(levels):
        for i, (name, where) in enumerate(
            (("base_force", "load (base) end"), ("head_force", "head end"))
        ):
            a = ax[i, j]
            t, y, lab = _series(straight[gz], name, units)
            a.plot(t, y, "C7--", label="straight (uniaxial, Y0 = 0)")
            t, y, lab = _series(curved[gz], name, units)
            a.plot(t, y, "C0", label="curved")
            a.axhline(0.0, color="k", lw=0.5)
            a.set_ylabel(f"axial force, compression > 0 [{lab}]")
            a.set_title(f"{where}, {gz:g} G")
            _shade_invalid(a, curved[gz])
    for a in ax.flat:
        a.set_xlabel("time [ms]")
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(
        "Fig. 3: axial force vs time, straight vs curved\n" + _INVALID_NOTE + ", curved column",
        fontsize=10,
    )
    fig.savefig(path, dpi=120)


def plot_fig4(curved: dict[float, Response], path: str | Path, *, units: str = "imperial"):
    """Paper Fig. 4: mid-span maximum fibre stress and its axial and bending parts."""
    levels = sorted(curved)
    fig, ax = _figure(1, len(levels), (5.5 * len(levels), 4.5))
    for j, gz in enumerate(levels):
        a = ax[0, j]
        for name, style, text in (
            ("midspan_stress_total", "k", "max fibre stress (total)"),
            ("midspan_stress_axial", "C0--", "axial part P/A"),
            ("midspan_stress_bending", "C3-.", "bending part |M| d / I"),
        ):
            t, y, lab = _series(curved[gz], name, units)
            a.plot(t, y, style, label=text)
        a.axhline(0.0, color="k", lw=0.5)
        a.set_ylabel(f"mid-span stress, compression > 0 [{lab}]")
        a.set_title(f"{gz:g} G")
        _shade_invalid(a, curved[gz])
        a.set_xlabel("time [ms]")
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle("Fig. 4: mid-span maximum fibre stress\n" + _INVALID_NOTE, fontsize=10)
    fig.savefig(path, dpi=120)


def _finish(fig, ax, responses, title):
    # shade by the most severe run plotted (the highest G level)
    worst = responses[max(responses)]
    for a in ax.flat:
        _shade_invalid(a, worst)
        a.set_xlabel("time [ms]")
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f"{title}\n{_INVALID_NOTE}, shown for {max(responses):g} G", fontsize=10)


# ---------------------------------------------------------------------------------------------
# one-call runs


def run_simulation(
    props: Properties,
    pulse: Pulse,
    *,
    out_dir: str | Path = "spinejax-out",
    units: str = "imperial",
    duration: float = 0.040,
    supports: str = "pinned",
    n_axial: int = 32,
    n_bending: int = 32,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    n_save: int = 401,
    figures: bool = True,
    settings: dict[str, Any] | None = None,
    echo: TextIO | bool | None = None,
) -> tuple[Response, dict[str, Any]]:
    """Solve, summarise and write a run: what ``spinejax simulate`` does, in one call.

    Writes ``timeseries.csv``, ``summary.json`` and (``figures=True``) ``response.png`` into
    ``out_dir``, staged beside it and renamed into place when complete. ``settings`` adds
    entries to the recorded settings (the CLI records its preset and overrides there).
    ``echo``: a text stream (or True for stdout) to print the peaks table to.

    Returns ``(response, summary)``; raises ``SolveError`` when the solve fails,
    ``OutputError`` when ``out_dir`` cannot be written, ``ValueError`` for bad arguments.
    """
    _check_units(units)
    record = {
        "preset": None,
        "pulse": pulse.describe(),
        "gz": float(pulse.peak_G),
        "duration_ms": float(duration) * 1e3,
        "supports": supports,
        "n_axial": n_axial,
        "n_bending": n_bending,
        "rtol": rtol,
        "atol": atol,
        "n_save": n_save,
        "units": units,
    }
    record.update(settings or {})
    with staged_output(out_dir) as tmp:
        resp = simulate(
            props,
            pulse,
            duration=duration,
            n_save=n_save,
            n_axial=n_axial,
            n_bending=n_bending,
            supports=supports,
            rtol=rtol,
            atol=atol,
        )
        summary = summarize(resp, props, pulse, units=units, settings=record)
        files = ["timeseries.csv", "summary.json"] + (["response.png"] if figures else [])
        summary["files"] = files
        write_timeseries(tmp / "timeseries.csv", resp, units)
        write_json(tmp / "summary.json", summary)
        if figures:
            title = (
                f"{record['pulse']} pulse, {record['gz']:g} G, {supports} ends, "
                f"Y0 = {_convert(float(props.Y0), 'length', units)[0]:.3g} "
                f"{display_unit('length', units)[0]}"
            )
            plot_response(resp, tmp / "response.png", units=units, title=title)
    _echo(echo, format_peaks(summary) + f"\nwrote {out_dir}/ ({', '.join(files)})")
    return resp, summary


def _echo(echo, text):
    if echo is None or echo is False:
        return
    stream = sys.stdout if echo is True else echo
    print(text, file=stream)


PAPER_LEVELS = (10.0, 20.0)
PAPER_DURATION = 0.040
PAPER_CLAIMS = {
    "wave_speed_ft_s": 120.0,
    "axial_frequency_Hz": 13.5,
    "bending_share_at_40ms": 0.30,
}


def paper_numbers(
    curved: dict[float, Response],
    straight: dict[float, Response],
    props: Properties,
    units: str,
) -> dict[str, Any]:
    """The numbers docs/paper_comparison.md quotes, per G level."""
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
                "unit": sc["midspan_stress_total"]["unit"],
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
            "dri": dri_summary(_const(gz), PAPER_DURATION),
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
        f"{tm:g}": _f(np.interp(tm, t_ms, share)) for tm in (10, 20, 25, 30, 35, 40)
    }
    below = np.flatnonzero(share < 0.30)
    if below.size == 0:
        out["at_or_above_30pct_from_ms"] = float(t_ms[0])
    elif below[-1] + 1 < len(t_ms):
        out["at_or_above_30pct_from_ms"] = float(t_ms[below[-1] + 1])
    else:
        out["at_or_above_30pct_from_ms"] = None
    return out


def _const(gz):
    from ._forcing import constant

    return constant(gz)


def run_paper(
    out_dir: str | Path = "spinejax-paper",
    *,
    units: str = "imperial",
    n_axial: int = 32,
    n_bending: int = 32,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    props: Properties | None = None,
    echo: TextIO | bool | None = None,
) -> dict[str, Any]:
    """The paper's case as the paper shows it: constant 10 G and 20 G, 40 ms, pinned ends,
    curved and straight (Y0 = 0). Writes Figs. 2-4, the four time series and
    ``paper_summary.json``; returns the summary."""
    from . import __version__

    _check_units(units)
    props = Properties.paper_1970() if props is None else props
    straight_props = props.replace(Y0=0.0)
    kw = dict(
        duration=PAPER_DURATION,
        n_save=401,
        n_axial=n_axial,
        n_bending=n_bending,
        supports="pinned",
        rtol=rtol,
        atol=atol,
    )
    with staged_output(out_dir) as tmp:
        curved = {g: simulate(props, _const(g), **kw) for g in PAPER_LEVELS}
        straight = {g: simulate(straight_props, _const(g), **kw) for g in PAPER_LEVELS}
        table = property_table(props, units)
        summary = {
            "spinejax_version": __version__,
            "units": units,
            "settings": {
                "preset": "paper-1970",
                "pulse": "constant",
                "levels_G": list(PAPER_LEVELS),
                "duration_ms": PAPER_DURATION * 1e3,
                "supports": "pinned",
                "n_axial": n_axial,
                "n_bending": n_bending,
                "rtol": rtol,
                "atol": atol,
                "n_save": 401,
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
        files = [
            "fig2_midspan_deflection.png",
            "fig3_axial_force.png",
            "fig4_fibre_stress.png",
            "paper_summary.json",
        ]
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
    _echo(echo, format_paper(summary) + f"\nwrote {out_dir}/ ({', '.join(files[:4])}, ...)")
    return summary


def format_paper(summary: dict[str, Any]) -> str:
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
        lines.append(
            f"  {key}: base force max {b['curved']:.4g} {b['unit']} curved vs {b['straight']:.4g} "
            f"straight ({100 * b['ratio_curved_to_straight']:.0f} %); bending share at 40 ms "
            f"{'n/a' if bs is None else f'{100 * bs:.0f} %'}; slope > 0.5 rad from "
            f"{v['first_slope_exceeded_t_ms']} ms; DRI {lv['dri']['value']:.3g}"
        )
    return "\n".join(lines)


__all__ = [
    "run_simulation",
    "run_paper",
    "summarize",
    "write_timeseries",
    "read_timeseries",
    "write_json",
    "format_peaks",
    "plot_response",
    "plot_fig2",
    "plot_fig3",
    "plot_fig4",
    "staged_output",
    "OutputError",
    "OUTPUT_FILES",
]
