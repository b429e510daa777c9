"""Units at the boundary: pint parses what users type; the JAX core sees SI floats."""

from __future__ import annotations

import math
from typing import Any, cast

import numpy as np
import pint

from ._errors import OptionError, UnitError


def _registry() -> pint.UnitRegistry:
    # pint parses its definition files on every start (~1 s here, a fifth of a CLI run);
    # its own cache (the user's cache folder, keyed by a hash of the definitions) makes it
    # ~0.1 s. The cache is a speed-up and never a failure: a folder that cannot be created
    # (read-only home) or a file another process is still writing (flexcache does not write
    # atomically; parallel test workers start together) falls back to parsing.
    try:
        return pint.UnitRegistry(cache_folder=":auto:")
    except Exception:
        return pint.UnitRegistry()


ureg = _registry()
#: Standard gravity [m/s^2]: the unit of "G" in +Gz (``constant(20)`` is 20 G0).
G0 = 9.80665

# Base SI unit of each property dimension; parsed values are converted to these.
_SI = {
    "pressure": "Pa",
    "length": "m",
    "area": "m**2",
    "mass": "kg",
    "dimensionless": "dimensionless",
    "time": "s",
    "acceleration": "m/s**2",
    "force": "N",
    "density": "kg/m**3",
    "velocity": "m/s",
    "frequency": "Hz",
    "flexural_rigidity": "N*m**2",
    "stress": "Pa",
    "moment_of_inertia": "kg*m**2",
    # a spring and a damper (the seat cushion) and their per-length forms (a restraint
    # distributed along the column: force per unit length per unit displacement)
    "stiffness": "N/m",
    "damping": "N*s/m",
    "stiffness_per_length": "N/m**2",
    "damping_per_length": "N*s/m**2",
}

# Display units of reports and tables, per unit system (pint spellings). A kind a system does
# not list is shown in SI. The one table behind spinejax simulate's summary and the
# uncertainty/sensitivity tables (UNIT_SYSTEMS above names output columns; a test keeps its
# factors equal to these).
_DISPLAY = {
    "si": {"time": "ms"},
    "imperial": {
        "pressure": "psi",
        "stress": "psi",
        "area": "in**2",
        "length": "in",
        "mass": "lbf*s**2/in",
        "density": "lbf*s**2/in**4",
        "velocity": "ft/s",
        "force": "lbf",
        "flexural_rigidity": "lbf*in**2",
        "moment_of_inertia": "lbf*s**2*in",
        "time": "ms",
    },
}


def unit_label(unit: str) -> str:
    """A pint unit spelled for a table header: 'kg/m**3' -> 'kg/m^3', 'N*m**2' -> 'N m^2'."""
    return "" if unit == "dimensionless" else unit.replace("**", "^").replace("*", " ")


def si_label(kind: str) -> str:
    """Label of the SI unit of ``kind`` ('' for dimensionless or unknown kinds, 'G' for G)."""
    if kind == "G":
        return "G"
    return unit_label(_SI[kind]) if kind in _SI else ""


def display_unit(kind: str, units: str) -> tuple[str, float]:
    """(label, factor from SI) of ``kind`` in the ``units`` system ('si' | 'imperial').

    ``value_si * factor`` is the displayed value. 'G' stays G; unknown kinds get ('', 1)."""
    if units not in _DISPLAY:
        raise OptionError(f"units: got {units!r}, expected one of {sorted(_DISPLAY)}")
    if kind == "G":
        return "G", 1.0
    if kind not in _SI:
        return "", 1.0
    unit = _DISPLAY[units].get(kind, _SI[kind])
    if unit == _SI[kind]:
        return unit_label(unit), 1.0
    return unit_label(unit), float(ureg.Quantity(1.0, _SI[kind]).to(unit).magnitude)


# Unit suffixes for output columns, per output system.
UNIT_SYSTEMS = {
    "si": {
        "length": ("m", 1.0),
        "force": ("N", 1.0),
        "stress": ("Pa", 1.0),
        "moment": ("N_m", 1.0),
        "energy": ("J", 1.0),
        "accel": ("g", 1.0 / G0),
    },
    "imperial": {
        "length": ("in", 1.0 / 0.0254),
        "force": ("lbf", 1.0 / 4.4482216152605),
        "stress": ("psi", 1.0 / 6894.757293168361),
        "moment": ("lbf_in", 1.0 / (4.4482216152605 * 0.0254)),
        "energy": ("lbf_in", 1.0 / (4.4482216152605 * 0.0254)),
        "accel": ("g", 1.0 / G0),
    },
}


def _parse(value: Any, field: str) -> pint.Quantity:
    if isinstance(value, pint.Quantity):
        return value
    if isinstance(value, str):
        text = value.strip()
        # "G" is not a pint unit (pint's G is the gravitational constant); users mean standard g.
        if text.endswith("G") and not text.endswith("psiG"):
            number = text[:-1].strip()
            try:
                return float(number) * G0 * ureg("m/s**2")
            except ValueError:
                pass
        try:
            q = ureg(text)
        except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError) as e:
            raise UnitError(f"{field}: cannot parse {value!r} as a quantity ({e})") from None
        except Exception as e:  # pint raises assorted errors on junk
            raise UnitError(f"{field}: cannot parse {value!r} as a quantity ({e})") from None
        if not isinstance(q, pint.Quantity):
            q = ureg.Quantity(float(q), "dimensionless")
        return cast(pint.Quantity, q)
    raise UnitError(
        f"{field}: expected a quantity with a unit (e.g. '10000 psi' or a pint Quantity), "
        f"got {value!r}"
    )


def to_si(value: Any, field: str, kind: str) -> float:
    """Convert ``value`` (a pint Quantity, a string such as ``'7428 psi'``, or a plain number
    already in SI) to a float in the SI unit of ``kind``.

    Raises UnitError naming ``field`` when the unit is unknown or of the wrong dimension.
    """
    target = _SI[kind]
    if not isinstance(value, str | pint.Quantity | bool) and hasattr(value, "__float__"):
        out = float(value)  # a plain number (Python, NumPy or JAX scalar) is taken as SI
    else:
        q = _parse(value, field)
        try:
            out = float(q.to(target).magnitude)
        except pint.errors.DimensionalityError:
            raise UnitError(
                f"{field}: {value!r} has dimension {q.dimensionality}, expected {kind} "
                f"(convertible to {target})"
            ) from None
    if not math.isfinite(out):
        raise UnitError(f"{field}: value {value!r} is not finite")
    return out


#: An example of a value with its unit, per kind, for error messages.
UNIT_EXAMPLES = {
    "pressure": "7428 psi",
    "stress": "1000 psi",
    "length": "1.5 in",
    "area": "1.8 in**2",
    "mass": "0.055 lbf*s**2/in",
    "density": "1100 kg/m**3",
    "time": "40 ms",
    "force": "500 lbf",
    "velocity": "100 ft/s",
    "frequency": "10 Hz",
    "flexural_rigidity": "6000 lbf*in**2",
    "acceleration": "20 G",
    "moment_of_inertia": "0.02 kg*m**2",
    "stiffness": "80 kN/m",
    "damping": "1 kN*s/m",
    "stiffness_per_length": "20 kN/m**2",
    "damping_per_length": "200 N*s/m**2",
    "moment": "10 N*m",
    "angular_frequency": "52.9 rad/s",
    "energy": "1 J",
}


def from_text(value: Any, field: str, kind: str) -> float:
    """A value a user wrote in a file or on the command line, in SI: the one unit rule.

    Dimensional kinds need a unit (``'7428 psi'``): a bare number (or a string holding only
    a number, ``'7428'``) is refused with an error naming ``field`` and an example, since it
    cannot be known which unit was meant. Zero needs no unit (it is zero in every unit).
    Dimensionless kinds (lambda-bar, damping ratios) stay bare numbers. The Python API
    applies the same rule through ``user_value``, which also takes arrays as SI."""
    if kind == "dimensionless":
        if isinstance(value, str):
            return to_si(value, field, kind)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise UnitError(f"{field}: got {value!r}, expected a number")
        return to_si(value, field, kind)
    if is_bare_number(value):
        if float(value) == 0.0:
            return 0.0
        raise UnitError(bare_number_message(value, field, kind))
    return to_si(value, field, kind)


def is_bare_number(value: Any) -> bool:
    """Whether ``value`` is a number a user typed without a unit: a Python ``int`` or
    ``float`` (not a bool, a NumPy scalar or an array) or a string holding only a number."""
    return type(value) in (int, float) or _is_number(value)


def bare_number_message(value: Any, field: str, kind: str) -> str:
    """The one refusal of a bare number for a dimensional value (TOML, the CLI and the
    Python API say the same)."""
    example = UNIT_EXAMPLES.get(kind, "VALUE UNIT")
    what = kind.replace("_", " ")
    article = "an" if what[0] in "aeiou" else "a"
    return (
        f"{field}: got the bare number {value!r}, expected {article} {what} with "
        "its unit (a bare number is ambiguous: it needs a unit), "
        f'e.g. {field.rsplit(".", 1)[-1]} = "{example}"'
    )


#: What the Python API adds to the refusal: where SI values go instead.
SI_PATH_HINT = (
    "; values already in SI go in as arrays (np.asarray(x), jnp.asarray(x)), "
    "which the API takes as SI"
)


def as_si(values: Any) -> dict[str, Any]:
    """``values`` (name -> value) with its plain numbers marked as SI (NumPy float64): for
    spinejax's own code, which holds SI floats from a parsed file and hands them to the
    API; strings and quantities pass unchanged (``user_value`` converts them)."""
    return {k: np.float64(v) if type(v) in (int, float) else v for k, v in values.items()}


#: The channels' kinds (``CHANNELS``) in the unit rule's terms, and the SI units of the two
#: that the unit tables do not name.
_CHANNEL_KINDS = {
    "accel": "acceleration",
    "rad": "dimensionless",
    "ratio": "dimensionless",
    "strain": "dimensionless",
}
_EXTRA_SI = {"moment": "N*m", "energy": "J"}


def user_value(value: Any, field: str, kind: str) -> Any:
    """A dimensional argument of the Python API, in SI: the CLI's unit rule (``from_text``)
    plus the documented SI path.

    - a unit string (``'7428 psi'``, ``'40 ms'``, ``'20 G'``) or a pint Quantity (scalar or
      array) is converted to SI (a NumPy float64 or array, which passes this rule again);
    - an array (NumPy, JAX, a NumPy scalar, a tracer under ``jit``/``grad``/``vmap``) is SI
      by contract and is returned unchanged;
    - a bare Python ``int``/``float`` is refused (``UnitError`` naming ``field``, an example
      and the SI path), except zero and dimensionless kinds.
    """
    kind = _CHANNEL_KINDS.get(kind, kind)
    target = _SI.get(kind) or _EXTRA_SI[kind]
    if not isinstance(value, str | pint.Quantity) and hasattr(value, "dtype"):
        return value
    if kind in _EXTRA_SI or (isinstance(value, pint.Quantity) and np.ndim(value.magnitude) > 0):
        if is_bare_number(value):
            if float(value) == 0.0:
                return np.float64(0.0)
            raise UnitError(bare_number_message(value, field, kind) + SI_PATH_HINT)
        q = _parse(value, field)
        try:
            out = np.asarray(q.to(target).magnitude, dtype=float)
        except pint.errors.DimensionalityError:
            raise UnitError(
                f"{field}: {value!r} has dimension {q.dimensionality}, expected {kind} "
                f"(convertible to {target})"
            ) from None
        return np.float64(out) if out.ndim == 0 else out
    if kind != "dimensionless" and is_bare_number(value) and float(value) != 0.0:
        raise UnitError(bare_number_message(value, field, kind) + SI_PATH_HINT)
    # a NumPy scalar: SI by the same contract, so the result goes back in unchanged
    if kind == "dimensionless" and not isinstance(value, str | pint.Quantity):
        return np.float64(to_si(value, field, kind))
    return np.float64(from_text(value, field, kind))


def _is_number(text: Any) -> bool:
    """Whether ``text`` is a string holding just a number (``'7428'``: no unit)."""
    if not isinstance(text, str):
        return False
    try:
        float(text)
    except ValueError:
        return False
    return True


#: Accepted names of a time column (pulse files, fit series) -> factor to seconds.
TIME_COLUMNS = {"t_ms": 1e-3, "t_s": 1.0}


def time_column_scale(header_name: str, where: str) -> float:
    """The factor from a time column's values to seconds, read from its header: ``t_ms``
    (milliseconds) -> 1e-3, ``t_s`` (seconds) -> 1. The one rule for pulse files and fit
    series; any other name raises ``UnitError`` naming the column and the accepted names."""
    name = header_name.strip()
    if name not in TIME_COLUMNS:
        raise UnitError(
            f"{where}: time column {name!r} has no unit in its name; expected 't_ms' "
            "(milliseconds) or 't_s' (seconds)"
        )
    return TIME_COLUMNS[name]


def written_unit(written: Any) -> Any:
    """The pint unit a value was written in (``'10000 psi'`` or ``10000 * ureg.psi`` -> psi);
    None for a bare number, a dimensionless value or text that does not parse."""
    if isinstance(written, pint.Quantity):
        unit = written.units
    elif isinstance(written, str) and not _is_number(written):
        try:
            unit = _parse(written, "value").units
        except UnitError:
            return None
    else:
        return None
    return None if str(unit) == "dimensionless" else unit


def in_user_unit(value_si: float, written: Any, kind: str) -> str:
    """``value_si`` shown in the unit the user wrote ``written`` in (``'-0.18 in**2'`` ->
    ``'-0.18 in**2'``), for error messages; SI with its label when ``written`` has no unit."""
    unit = written_unit(written)
    if unit is not None:
        try:
            v = ureg.Quantity(value_si, _SI[kind]).to(unit).magnitude
            return f"{v:.6g} {unit:~C}"
        except (pint.errors.DimensionalityError, KeyError):
            pass
    label = si_label(kind)
    return f"{value_si:.6g} {label}".strip()


#: The unit a table shows a pressure in when the user wrote none: MPa, since Pa reads
#: badly at 1e7 (a campaign's E written in psi is shown in psi).
_SHOWN_DEFAULT = {"pressure": "MPa", "stress": "MPa"}


def shown_unit(kind: str, written: Any = None) -> tuple[str, float]:
    """(label, factor from SI) to show a value of ``kind`` in: the unit ``written`` was
    given in (``'7428 psi'`` -> ('psi', 1/6894.76)); without one, SI (MPa for a pressure).
    Dimensionless kinds and unknown ones get ('', 1)."""
    if kind not in _SI or kind == "dimensionless":
        return "", 1.0
    unit: Any = written_unit(written)
    if unit is None:
        unit = ureg.Unit(_SHOWN_DEFAULT.get(kind, _SI[kind]))
    try:
        factor = float(ureg.Quantity(1.0, _SI[kind]).to(unit).magnitude)
    except pint.errors.DimensionalityError:
        return si_label(kind), 1.0
    return f"{unit:~C}".replace("**", "^").replace("*", " "), factor
