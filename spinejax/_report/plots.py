"""The figures: ``response.png`` of one run and the paper's Figs. 2-4.

Drawn on matplotlib's Agg canvas (``new_figure``), never through pyplot, so no display is
needed and no global state changes; matplotlib is imported only when a figure is drawn.
Every panel is shaded grey from the first saved time outside the theory's validity limits.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from .._misc import new_figure
from .._outputs.response import FOLD_LIMIT, SLOPE_LIMIT, STRAIN_LIMIT, Response
from .summary import channel_unit, first_true_ms

#: The critical-section marker is drawn where the column's maximum stress is at least this
#: fraction of its peak (below it the location of a near-zero maximum is arbitrary).
SECTION_SHOWN = 0.02

INVALID_NOTE = (
    f"grey: outside the theory (from the first time past slope {SLOPE_LIMIT:g} rad or axial "
    f"strain {100 * STRAIN_LIMIT:g} %)"
)


def invalid_note(resp: Response) -> str:
    """What the grey shading means for ``resp`` (the limits of its kinematics, and the
    cushion's stroke when it has one)."""
    cushion = bool(np.any(np.asarray(resp.cushion_travel) != 0))
    stroke = ", or the cushion past its stroke" if cushion else ""
    if resp.kinematics == "moderate":
        return INVALID_NOTE[:-1] + stroke + ")"
    return (
        "grey: outside the model (from the first |theta| > 90 deg, folding back, or axial "
        f"strain > {100 * STRAIN_LIMIT:g} %{stroke}; exact kinematics)"
    )


def shade_invalid(ax, resp: Response) -> None:
    """Shade ``ax`` grey from the first saved time past either validity limit (slope or
    strain) to the end of the run; nothing when the run stays valid."""
    t_ms = np.asarray(resp.t) * 1e3
    first = first_true_ms(~np.asarray(resp.valid), t_ms)
    if first is not None:
        ax.axvspan(first, t_ms[-1], color="0.5", alpha=0.2, zorder=0, lw=0)


def _series(resp: Response, name: str, units: str):
    label, scale = channel_unit(name, units)
    return np.asarray(resp.t) * 1e3, np.asarray(getattr(resp, name)) * scale, label


# (channel, line style, legend) of the panels that overlay several channels of one kind
_FORCES = (
    ("base_force", "C0", "base (load end)"),
    ("head_force", "C3", "head end"),
    ("midspan_force", "C2--", "mid-span"),
)
_STRESSES = (
    ("midspan_stress_total", "k", "either fibre, largest (total)"),
    ("midspan_stress_axial", "C0--", "axial part P/A"),
    ("midspan_stress_bending", "C3-.", "bending part |M| d / I"),
)
#: What paper Fig. 4 plots (channel, style, legend): the anterior mid-span fibre, as the
#: paper does ("the maximum compressive fiber stress time history at the anterior
#: mid-span"), and the parts of the mid-span stress.
FIG4_SERIES = (
    ("midspan_stress_anterior", "k", "anterior (concave) fibre, mid-span"),
    ("midspan_stress_axial", "C0--", "axial part P/A"),
    ("midspan_stress_bending", "C3-.", "bending part |M| d / I"),
    ("midspan_stress_posterior", "C7:", "posterior (convex) fibre, mid-span"),
)


def _plot_channels(a, resp: Response, units: str, rows) -> str:
    """Plot each (channel, style, legend) row on ``a``; returns the (shared) unit label."""
    for name, style, text in rows:
        t, y, _ = _series(resp, name, units)
        a.plot(t, y, style, label=text)
    return channel_unit(rows[0][0], units)[0]


def _panel(a, resp: Response, units: str, rows, ylabel: str) -> None:
    """Plot ``rows`` on ``a`` (``_plot_channels``) with a zero line and ``ylabel [unit]``."""
    lab = _plot_channels(a, resp, units, rows)
    a.axhline(0.0, color="k", lw=0.5)
    a.set_ylabel(f"{ylabel} [{lab}]")


def _finish_axes(ax) -> None:
    for a in ax.flat:
        a.set_xlabel("time [ms]")
        a.grid(alpha=0.3)
        if a.get_legend() is None and a.get_legend_handles_labels()[0]:
            a.legend(fontsize=8)  # not on a panel with nothing labelled (matplotlib warns)


def _shade_map(a, resp: Response) -> None:
    """Hatch the invalid time range of a span x time map (a grey wash would hide under it)."""
    t_ms = np.asarray(resp.t) * 1e3
    first = first_true_ms(~np.asarray(resp.valid), t_ms)
    if first is not None:
        a.axvspan(first, t_ms[-1], facecolor="none", edgecolor="0.3", hatch="//", lw=0, zorder=3)


def _cell_edges(c: np.ndarray) -> np.ndarray:
    """The edges of cells centred on the increasing coordinates ``c`` (n,): (n + 1,), the
    midpoints between neighbours and the ends mirrored."""
    c = np.asarray(c, float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def _plot_stress_map(fig, a, resp: Response, units: str) -> None:
    """The span x time map of the largest compressive fibre stress (either fibre) with the
    critical section (where the column's maximum is, at each time) on it."""
    label, scale = channel_unit("max_stress", units)
    xlab, xscale = channel_unit("max_stress_x", units)
    a.set_title("Fibre stress along the column (either fibre, largest)")
    a.set_ylabel(f"x from the base [{xlab}]")
    if resp.stress_field is None or resp.fields_x is None:
        a.text(
            0.5,
            0.5,
            "no span-wise fields (solve with fields=True)",
            ha="center",
            transform=a.transAxes,
        )
        return
    t_ms = np.asarray(resp.t) * 1e3
    x = np.asarray(resp.fields_x) * xscale
    z = np.asarray(resp.stress_field).T * scale
    # pcolorfast draws the rectilinear grid as one image (pcolormesh draws every one of the
    # ~26,000 cells as a path: 0.4-0.6 s of a 1.3-2.1 s figure, measured); the cells are
    # centred on the saved times and stations as pcolormesh's shading="auto" centres them
    mesh = a.pcolorfast(_cell_edges(t_ms), _cell_edges(x), z, cmap="magma")
    fig.colorbar(mesh, ax=a, label=f"compressive fibre stress, compression > 0 [{label}]")
    xs = np.asarray(resp.max_stress_x) * xscale
    # Where the column is still nearly unstressed (the first instants of a pulse that starts
    # from 0) its maximum's location is arbitrary and jumps along the span: the marker is
    # drawn where the maximum is at least SECTION_SHOWN of its peak.
    peak = np.asarray(resp.max_stress)
    shown = peak >= SECTION_SHOWN * float(np.nanmax(peak))
    a.plot(
        t_ms[shown],
        xs[shown],
        "c.",
        ms=2,
        label=f"critical section (where >= {SECTION_SHOWN:.0%} of the peak)",
    )
    a.legend(loc="upper left", fontsize=8)
    _shade_map(a, resp)


_COLUMN_STRESSES = (
    ("max_stress", "k", "either fibre, largest"),
    ("max_stress_anterior", "C3--", "anterior (concave) fibre"),
    ("max_stress_posterior", "C0-.", "posterior (convex) fibre"),
    ("max_tensile_stress", "C2:", "largest tensile fibre stress (tension > 0)"),
)
_MIDSPAN_FIBRES = (
    ("midspan_stress_anterior", "C3", "anterior (concave) fibre, mid-span"),
    ("midspan_stress_posterior", "C0", "posterior (convex) fibre, mid-span"),
)


def plot_response(resp: Response, path: str | Path, *, units: str = "imperial", title: str = ""):
    """Write ``response.png`` of one run to ``path``: a span x time map of the fibre stress
    (needs ``resp.stress_field``: solve with ``fields=True``) with the critical section, the
    column's maximum fibre stresses (each fibre named), the base acceleration a(t) in G,
    mid-span deflection and axial shortening, the axial forces (base, head, mid-span), the
    mid-span fibre stresses, and the maximum slope with its validity limit. A response
    without the fields gets the other panels, the map's panel says so, and a
    ``UserWarning`` names the option."""
    if resp.stress_field is None or resp.fields_x is None:
        warnings.warn(
            "plot_response: the response has no span-wise fields, so the fibre-stress map "
            "is left empty (the other panels are drawn); solve with fields=True "
            "(simulate(..., fields=True) or SolveOptions(fields=True)) for it",
            UserWarning,
            stacklevel=2,
        )
    margins = dict(left=0.07, right=0.985, bottom=0.04, top=0.915, hspace=0.32, wspace=0.3)
    fig, ax = new_figure(4, 2, (12, 14), margins=margins)
    _plot_stress_map(fig, ax[0, 0], resp, units)
    _panel(ax[0, 1], resp, units, _COLUMN_STRESSES, "max over the column, compression > 0")
    ax[0, 1].set_title("Fibre stress over the column")
    cushion = bool(np.any(np.asarray(resp.cushion_travel) != 0))
    a = ax[1, 0]
    t, y, _ = _series(resp, "base_accel", units)
    a.plot(t, y, "C1", label="seat-pan acceleration a(t)" if cushion else "base acceleration a(t)")
    a.set_ylim(bottom=min(0.0, 1.1 * float(np.min(y))), top=max(1.0, 1.1 * float(np.max(y))))
    a.set_ylabel("acceleration [G]")
    a.set_title("Seat-pan acceleration (the input)" if cushion else "Base (seat) acceleration")
    a = ax[1, 1]
    t, y, lab = _series(resp, "midspan_deflection", units)
    a.plot(t, y, "C0", label="mid-span deflection y - y0")
    a.plot(*_series(resp, "axial_shortening", units)[:2], "C1", label="axial shortening")
    if cushion:
        t, y, _ = _series(resp, "cushion_compression", units)
        a.plot(t, y, "C2", label="cushion compression")
        # its stroke, from compression / travel where the travel is not ~0
        travel = np.asarray(resp.cushion_travel)
        k = int(np.argmax(np.abs(travel)))
        a.axhline(y[k] / travel[k], color="C2", ls="--", lw=1, label="cushion stroke")
    a.set_ylabel(f"displacement [{lab}]")
    a.set_title("Deflection and shortening" + (", cushion" if cushion else ""))
    _panel(
        ax[2, 0],
        resp,
        units,
        _FORCES + ((("seat_force", "C1:", "seat pan (cushion force)"),) if cushion else ()),
        "axial force, compression > 0",
    )
    ax[2, 0].set_title("Axial force")
    _plot_stresses(ax[2, 1], resp, units)
    ax[2, 1].set_title("Mid-span fibre stress (either fibre, largest, and its parts)")
    _panel(ax[3, 0], resp, units, _MIDSPAN_FIBRES, "mid-span fibre stress, compression > 0")
    ax[3, 0].set_title("Mid-span fibre stress by fibre")
    a = ax[3, 1]
    t, y, _ = _series(resp, "max_slope", units)
    if resp.kinematics == "moderate":
        a.plot(t, y, "C0", label="max |y'| over the column")
        a.axhline(SLOPE_LIMIT, color="C3", ls="--", label=f"validity limit {SLOPE_LIMIT:g} rad")
    else:
        a.plot(t, y, "C0", label="max |theta| over the column (exact kinematics)")
        a.axhline(FOLD_LIMIT, color="C3", ls="--", label="validity limit pi/2 (folding back)")
    a.set_ylabel("slope [rad]")
    a.set_title("Maximum slope")
    for a in ax.flat[1:]:
        shade_invalid(a, resp)
    _finish_axes(ax)
    fig.suptitle(
        (title + "\n" if title else "") + invalid_note(resp) + " (hatched on the map)",
        fontsize=10,
    )
    fig.savefig(path, dpi=110)


def _plot_stresses(a, resp: Response, units: str) -> None:
    lab = _plot_channels(a, resp, units, _STRESSES)
    a.set_ylabel(f"mid-span stress, compression > 0 [{lab}]")


def plot_fig2(curved: dict[float, Response], path: str | Path, *, units: str = "imperial"):
    """Paper Fig. 2 to ``path``: mid-span deflection and total axial displacement at each G
    level of ``curved`` (G level -> response), shaded by the highest level's validity."""
    fig, ax = new_figure(1, 2, (11, 4.5))
    for k, (gz, resp) in enumerate(sorted(curved.items())):
        c = f"C{k}"
        t, y, _ = _series(resp, "midspan_deflection", units)
        ax[0, 0].plot(t, y, c, label=f"{gz:g} G")
        t, y, _ = _series(resp, "axial_shortening", units)
        ax[0, 1].plot(t, y, c, label=f"{gz:g} G, shortening U_b - u(L)")
        t, y, _ = _series(resp, "head_displacement", units)
        ax[0, 1].plot(t, y, c + "--", label=f"{gz:g} G, head displacement u(L)")
    length = channel_unit("midspan_deflection", units)[0]
    ax[0, 0].set_ylabel(f"mid-span lateral deflection y - y0 [{length}]")
    ax[0, 0].set_title("Mid-span deflection")
    ax[0, 1].set_ylabel(f"axial displacement [{length}]")
    ax[0, 1].set_title("Total axial displacement")
    # shade by the most severe run plotted (the highest G level)
    worst = max(curved)
    for a in ax.flat:
        shade_invalid(a, curved[worst])
    _finish_axes(ax)
    fig.suptitle(
        "Fig. 2: mid-span deflections (curved column, constant +Gz)\n"
        f"{INVALID_NOTE}, shown for {worst:g} G",
        fontsize=10,
    )
    fig.savefig(path, dpi=120)


def plot_fig3(
    curved: dict[float, Response],
    straight: dict[float, Response],
    path: str | Path,
    *,
    units: str = "imperial",
):
    """Paper Fig. 3 to ``path``: axial force at the load (base) and head ends, straight vs
    curved, one column of panels per G level (dicts: G level -> response)."""
    levels = sorted(curved)
    fig, ax = new_figure(2, len(levels), (5.5 * len(levels), 7.5))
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
            shade_invalid(a, curved[gz])
    _finish_axes(ax)
    fig.suptitle(
        "Fig. 3: axial force vs time, straight vs curved\n" + INVALID_NOTE + ", curved column",
        fontsize=10,
    )
    fig.savefig(path, dpi=120)


def plot_fig4(curved: dict[float, Response], path: str | Path, *, units: str = "imperial"):
    """Paper Fig. 4 to ``path``: the compressive fibre stress of the anterior (concave) fibre
    at mid-span, as the paper shows it, with the axial and bending parts of the mid-span
    stress and the posterior fibre (``FIG4_SERIES``), one panel per G level of ``curved``
    (G level -> response)."""
    levels = sorted(curved)
    fig, ax = new_figure(1, len(levels), (5.5 * len(levels), 4.5))
    for j, gz in enumerate(levels):
        a = ax[0, j]
        _panel(a, curved[gz], units, FIG4_SERIES, "mid-span fibre stress, compression > 0")
        a.set_title(f"{gz:g} G")
        shade_invalid(a, curved[gz])
    _finish_axes(ax)
    fig.suptitle(
        "Fig. 4: maximum compressive fibre stress at the anterior mid-span\n" + INVALID_NOTE,
        fontsize=10,
    )
    fig.savefig(path, dpi=120)
