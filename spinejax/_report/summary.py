"""The content of ``summary.json``: the property table, per-channel statistics, validity
flags, bending shares and the DRI of one run, in display units and in SI."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._dri import OMEGA, ZETA, dri
from .._errors import OptionError
from .._inputs.forcing import Pulse, pulse_end_time
from .._inputs.properties import PROPERTY_FIELDS, Properties
from .._outputs.response import CHANNELS, STRAIN_LIMIT, Response
from .._solve.options import SolveOptions
from .._units import G0, UNIT_SYSTEMS, display_unit, si_label

UNITS = ("imperial", "si")
#: Euler load of each end restraint, in units of the pinned-pinned pi^2 EI / L^2.
EULER_FACTOR = {"pinned": 1.0, "clamped": 4.0}


def check_units(units: str) -> None:
    """Raise ``OptionError`` unless ``units`` is 'imperial' or 'si'."""
    if units not in UNITS:
        raise OptionError(f"units: got {units!r}, expected one of {list(UNITS)}")


def channel_unit(name: str, units: str) -> tuple[str, float]:
    """(unit label, factor from SI) of output channel ``name`` in the ``units`` system;
    ``value_si * factor`` is the displayed value ('rad' for slopes, '' for strains)."""
    kind = CHANNELS[name][0]
    sysu = UNIT_SYSTEMS[units]
    if kind in sysu:
        suffix, scale = sysu[kind]
        return suffix.replace("_", " "), scale
    if kind == "rad":
        return "rad", 1.0
    return "", 1.0


def solve_settings(options: SolveOptions) -> dict[str, Any]:
    """The solve options recorded in ``settings`` of summary.json (the same keys as always:
    ``duration_ms``, ``supports``, ``n_axial``, ``n_bending``, ``rtol``, ``atol``,
    ``n_save``; with ``ts`` given, its end time and length), then the model's options
    ``viscoelastic``, ``seat``, ``kinematics`` (and ``n_segments`` for the exact chain,
    ``restraint`` for a restraint of one's own),
    ``n_tail``, the ``accuracy`` asked for and the discretisation's ``measured_error``
    (``SolveOptions.measured_error``: a fraction of peak, None where not measured)."""
    out = {
        "duration_ms": options.t_end * 1e3,
        "supports": options.supports,
        "n_axial": options.n_axial,
        "n_bending": options.n_bending,
        "rtol": float(options.rtol),
        "atol": float(options.atol),
        "n_save": options.n_save if options.ts is None else int(np.shape(options.ts)[0]),
        "viscoelastic": options.material.label,  # the key of every summary since 0.1
        "seat": options.seat.label,
        "kinematics": options.kinematics.label,
    }
    if not options.kinematics.modal:
        out["n_segments"] = options.n_segments
    if options.restraint.label != "linear":  # one's own (the built-in's key is the properties')
        out["restraint"] = options.restraint.label
    out["n_tail"] = options.n_tail
    # the discretisation's accuracy: asked for (None: set by hand or the defaults) and
    # measured (the accuracy table's peak error; None where not measured)
    out["accuracy"] = options.accuracy
    out["measured_error"] = options.measured_error
    return out


def finite_or_none(x: Any) -> float | None:
    """``float(x)``, or None for NaN/inf (JSON has no NaN)."""
    x = float(x)
    return x if math.isfinite(x) else None


def first_true_ms(mask: np.ndarray, t_ms: np.ndarray) -> float | None:
    """The first of the times ``t_ms`` at which ``mask`` holds, or None when it never does."""
    idx = np.flatnonzero(mask)
    return float(t_ms[idx[0]]) if idx.size else None


def _share(bending: float, axial: float) -> float | None:
    """Share of the fibre stress carried by bending, |sb| / (|sa| + |sb|), in [0, 1]: what the
    paper's "bending moment stress contribution ... about 30 percent" measures when the axial
    part is compressive, and still bounded when the axial part turns tensile."""
    den = abs(axial) + abs(bending)
    return finite_or_none(abs(bending) / den) if den != 0 else None


def _display(value_si: float, kind: str, units: str) -> tuple[float, str]:
    label, factor = display_unit(kind, units)
    return float(value_si) * factor, label


def property_table(props: Properties, units: str, supports: str = "pinned") -> dict[str, Any]:
    """Every property in SI (``si``) and in the display units (``display``: value, unit),
    plus the derived quantities (``derived``: wave speed, frequencies, Euler load, EI); the
    Euler load is that of the ``supports`` ('pinned' pi^2 EI / L^2, 'clamped' four times it)."""
    si = props.as_dict()
    si["mu"] = float(props.mu)
    kinds = {k: v[0] for k, v in PROPERTY_FIELDS.items()}
    kinds["mu"] = "density"
    display = {}
    for k, v in si.items():
        value, label = _display(v, kinds[k], units)
        display[k] = {"value": value, "unit": label}
    derived_si = {
        "wave_speed": (float(props.wave_speed), "velocity"),
        "lumped_axial_frequency": (float(props.lumped_axial_frequency()), "frequency"),
        "axial_frequency": (float(props.axial_frequency()), "frequency"),
        "euler_load": (EULER_FACTOR[supports] * float(props.euler_load), "force"),
        "EI": (float(props.EI), "flexural_rigidity"),
    }
    derived = {}
    for k, (v, kind) in derived_si.items():
        value, label = _display(v, kind, units)
        derived[k] = {"value": value, "unit": label, "value_si": v, "unit_si": si_label(kind)}
    derived["wave_speed"]["note"] = "sqrt(E/mu), the continuum compressional wave speed"
    derived["lumped_axial_frequency"]["note"] = (
        "sqrt(k/m)/(2 pi), k = EA/L, m = M + mu A L/2: the paper's 13.5 Hz"
    )
    derived["axial_frequency"]["note"] = "first mode of the straight rod with end mass"
    derived["euler_load"]["note"] = (
        "clamped-clamped 4 pi^2 EI / L^2"
        if supports == "clamped"
        else "pinned-pinned pi^2 EI / L^2"
    )
    return {"si": si, "display": display, "derived": derived}


def channel_stats(resp: Response, units: str) -> dict[str, dict[str, Any]]:
    """Per channel: max, min and end value with the times of max and min [ms], in display
    units and in SI (``*_si``), and the channel's description."""
    t_ms = np.asarray(resp.t) * 1e3
    out = {}
    for name, (_, desc) in CHANNELS.items():
        v = np.asarray(getattr(resp, name), dtype=float)
        label, scale = channel_unit(name, units)
        label_si, _ = channel_unit(name, "si")
        i, j = int(np.nanargmax(v)), int(np.nanargmin(v))
        out[name] = {
            "unit": label,
            "max": finite_or_none(v[i] * scale),
            "t_max_ms": float(t_ms[i]),
            "min": finite_or_none(v[j] * scale),
            "t_min_ms": float(t_ms[j]),
            "end": finite_or_none(v[-1] * scale),
            "unit_si": label_si,
            "max_si": finite_or_none(v[i]),
            "min_si": finite_or_none(v[j]),
            "end_si": finite_or_none(v[-1]),
            "description": desc,
        }
    return out


def validity_flags(resp: Response) -> dict[str, Any]:
    """The limits and the first saved times [ms] past the slope limit, the strain limit or
    either (None: never), the last saved time in the theory, and whether the run stays in
    the theory throughout. A run is in the theory up to its first time past a limit and
    outside it from then on (``Response.valid``)."""
    t_ms = np.asarray(resp.t) * 1e3
    slope = np.asarray(resp.max_slope) > resp.slope_limit
    strain = np.asarray(resp.max_strain) > STRAIN_LIMIT
    valid = np.asarray(resp.valid)
    inside = np.flatnonzero(valid)
    return {
        "slope_limit_rad": finite_or_none(resp.slope_limit),
        "slope_measure": "|y'|" if resp.kinematics == "moderate" else "|theta|",
        "strain_limit": STRAIN_LIMIT,
        "valid_throughout": bool(valid.all()),
        "first_invalid_t_ms": first_true_ms(~valid, t_ms),
        "last_valid_t_ms": float(t_ms[inside[-1]]) if inside.size else None,
        "first_slope_exceeded_t_ms": first_true_ms(slope, t_ms),
        "first_strain_exceeded_t_ms": first_true_ms(strain, t_ms),
        "first_stroke_exceeded_t_ms": first_true_ms(np.asarray(resp.cushion_travel) > 1.0, t_ms),
        "note": (
            "first saved time at which max |y'| exceeds the slope limit or max |axial strain| "
            "the strain limit (null: never); from then on every result is outside the "
            "moderate-rotation, small-strain theory (timeseries.csv: valid = 0), even where "
            "the slope comes back under its limit (within_limits = 1); with a seat cushion, "
            "also its first time past the cushion's stroke (first_stroke_exceeded_t_ms: it "
            "has bottomed out, which the model's linear cushion does not represent)"
            if resp.kinematics == "moderate"
            else "exact kinematics: first saved time at which the tangent's angle |theta| "
            "exceeds a quarter turn somewhere on the column (the column folds back towards "
            "the seat: the chain has no self-contact or seat contact) or max |axial strain| "
            "the strain limit (the linear elastic material's range); null: never; every "
            "later result is outside the model's range (timeseries.csv: valid = 0)"
        ),
    }


def model_record(props: Properties, settings: dict[str, Any], units: str) -> dict[str, Any]:
    """What ran besides the column's basic properties, each as a short text in the display
    units: the material model, the seat, the lateral restraint, the kinematics, modal
    damping, the head-torso mass's eccentricity and rotary inertia (``settings``: the
    recorded solve options ``viscoelastic``, ``seat``, ``kinematics``, ``n_segments``);
    ``text`` is the one line the table's header and the figure's title print."""

    def q(name: str) -> str:
        value, label = _display(float(np.asarray(getattr(props, name))), _kind(name), units)
        return f"{value:.4g} {label}".strip()

    def nonzero(*names: str) -> bool:
        return any(float(np.asarray(getattr(props, n))) != 0 for n in names)

    visc = settings.get("viscoelastic", "elastic")
    material = {
        "elastic": "elastic",
        "kelvin_voigt": f"Kelvin-Voigt (kv_tau = {q('kv_tau')})",
        "sls": f"standard linear solid (sls_tau = {q('sls_tau')}, sls_ratio = {q('sls_ratio')})",
    }.get(visc, visc)
    seat = settings.get("seat", "rigid")
    seat_text = (
        "rigid seat"
        if seat == "rigid"
        else f"seat cushion (k_c = {q('cushion_stiffness')}, c_c = {q('cushion_damping')}, "
        f"base mass {q('base_mass')}, stroke {q('cushion_stroke')})"
    )
    restraint = (
        f"{settings['restraint']} restraint"
        if "restraint" in settings
        else f"lateral restraint (k_r = {q('restraint_stiffness')}, c_r = {q('restraint_damping')})"
        if nonzero("restraint_stiffness", "restraint_damping")
        else "no restraint"
    )
    kin = settings.get("kinematics", "moderate")
    kinematics = (
        "moderate-rotation kinematics"
        if kin == "moderate"
        else f"exact kinematics ({settings.get('n_segments')} segments)"
    )
    out: dict[str, Any] = {
        "material": material,
        "seat": seat_text,
        "restraint": restraint,
        "kinematics": kinematics,
    }
    extras = []
    if nonzero("zeta_axial", "zeta_bending"):
        out["damping"] = (
            f"modal damping (zeta_axial = {q('zeta_axial')}, zeta_bending = {q('zeta_bending')})"
        )
        extras.append(out["damping"])
    if nonzero("head_offset", "head_inertia"):
        out["head_mass"] = f"head-torso mass offset {q('head_offset')}, inertia {q('head_inertia')}"
        extras.append(out["head_mass"])
    if nonzero("rotary_inertia"):
        out["rotary_inertia"] = f"rotary inertia omega^2 = {q('rotary_inertia')}"
        extras.append(out["rotary_inertia"])
    out["text"] = ", ".join([f"{material} column", seat_text, restraint, kinematics, *extras])
    return out


def _kind(name: str) -> str:
    return PROPERTY_FIELDS[name][0]


def window_record(resp: Response, pulse: Pulse) -> dict[str, Any]:
    """The run's time window against its pulse: the run's end, the pulse's end (None: a
    sustained pulse) and whether the run covers it (a run that stops before its pulse
    ends leaves the rest of the loading out)."""
    end_ms = float(np.asarray(resp.t)[-1]) * 1e3
    pulse_end = pulse_end_time(pulse)
    covers = pulse_end is None or end_ms >= pulse_end * 1e3 * (1 - 1e-9)
    out: dict[str, Any] = {
        "run_end_ms": end_ms,
        "pulse_end_ms": None if pulse_end is None else pulse_end * 1e3,
        "covers_pulse": bool(covers),
    }
    if pulse_end is not None and not covers:
        out["note"] = (
            f"the run ends at {end_ms:.4g} ms, before its pulse does "
            f"({pulse_end * 1e3:.4g} ms): the loading after the run's end is not simulated"
        )
    return out


def bending_shares(resp: Response, units: str) -> dict[str, Any]:
    """Bending share |sb| / (|sa| + |sb|) of the mid-span maximum fibre stress at the end time
    (``at_end``) and at the peak total stress (``at_peak_total_stress``), with the stresses."""
    t_ms = np.asarray(resp.t) * 1e3
    sb = np.asarray(resp.midspan_stress_bending, dtype=float)
    sa = np.asarray(resp.midspan_stress_axial, dtype=float)
    st = np.asarray(resp.midspan_stress_total, dtype=float)
    label, scale = channel_unit("midspan_stress_total", units)

    def at(i: int) -> dict[str, Any]:
        return {
            "t_ms": float(t_ms[i]),
            "share": _share(sb[i], sa[i]),
            "bending": finite_or_none(sb[i] * scale),
            "axial": finite_or_none(sa[i] * scale),
            "total": finite_or_none(st[i] * scale),
            "unit": label,
        }

    return {"at_end": at(len(st) - 1), "at_peak_total_stress": at(int(np.nanargmax(st)))}


def dri_summary(pulse: Pulse, duration: float, seat: str = "rigid") -> dict[str, Any]:
    """The Dynamic Response Index of ``pulse`` [G], the time of its peak (``peak_after_run``
    when that is past the run's end), the value reached within ``duration`` [s] (the run's
    window), how far the DRI model was integrated, and ``input``: the DRI is of the input
    pulse a(t), the seat pan's acceleration (with ``seat='cushion'`` the column's base
    moves otherwise; on the rigid seat the base moves with the seat pan)."""
    value, t, delta = dri(pulse, duration=np.float64(duration))
    t = np.asarray(t)
    x = np.asarray(delta) * OMEGA**2 / G0
    inside = t <= duration * (1 + 1e-12)
    t_peak = float(t[int(np.argmax(x))])
    return {
        "value": float(value),
        "unit": "G",
        "input": "the seat pan's acceleration a(t), the input pulse"
        + (" (the cushion's seat pan, not the column's base)" if seat == "cushion" else ""),
        "t_peak_ms": t_peak * 1e3,
        "peak_after_run": bool(t_peak > duration * (1 + 1e-12)),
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
