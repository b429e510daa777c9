"""The pulses a user builds by hand: ``constant``, ``half_sine``, ``trapezoid`` and the CLI's
``--pulse`` strings (``parse_pulse``), with the API's unit rule at the boundary (times carry
their unit; ``gz`` counts G). The pulse classes themselves are in ``_inputs.forcing``."""

from __future__ import annotations

import warnings
from typing import Any

from .._errors import PulseError, UnitWarning
from .._units import G0, to_si, user_value
from .forcing import (
    DEFAULT_GZ,
    Constant,
    HalfSine,
    Pulse,
    Tabulated,
    Trapezoid,
    _nonneg,
    _positive,
)
from .plausible import user_stacklevel


def constant(gz: Any) -> Constant:
    """The paper's suddenly applied, constant +Gz acceleration of ``gz`` G.

    ``gz`` is the load factor: a bare number counts G (``constant(20)``), a quantity is
    converted (``'20 G'``, ``'196 m/s**2'``)."""
    return Constant(amplitude=_gz(gz) * G0)


def half_sine(gz: Any, duration: Any) -> HalfSine:
    """A half-sine pulse a(t) = gz G0 sin(pi t / duration) for 0 <= t <= duration (from t = 0).

    Args:
        gz: peak load factor: a number of G (``20``) or a quantity (``'20 G'``).
        duration: the pulse's length with its unit (``'30 ms'``, a pint Quantity) or an
            array in seconds; a bare Python number is refused (the unit rule).
    """
    t = _time(duration, "duration")
    pulse = HalfSine(amplitude=_gz(gz) * G0, duration=_positive(t, "duration"))
    _warn_if_brief(t, "half_sine")
    return pulse


def trapezoid(gz: Any, rise: Any, plateau: Any, fall: Any) -> Trapezoid:
    """A trapezoid of peak ``gz`` G (a number of G or a quantity): a linear rise over
    ``rise``, a plateau of ``plateau`` (may be 0), a linear fall over ``fall``, from t = 0.
    The times carry their units (``'10 ms'``) or are arrays in seconds; a bare Python number
    is refused, except a plateau of 0."""
    r, p, f = (_time(v, n) for v, n in ((rise, "rise"), (plateau, "plateau"), (fall, "fall")))
    pulse = Trapezoid(
        amplitude=_gz(gz) * G0,
        rise=_positive(r, "rise"),
        plateau=_nonneg(p, "plateau"),
        fall=_positive(f, "fall"),
    )
    _warn_if_brief(r + p + f, "trapezoid")
    return pulse


#: Pulses shorter than this [s] warn: an ejection or drop pulse lasts milliseconds to
#: hundreds of them, so a shorter one is most likely a unit slip ('0.1 ms' for '0.1 s').
MIN_PLAUSIBLE_PULSE = 1e-3


def _warn_if_brief(total_s: float, maker: str) -> None:
    if total_s < MIN_PLAUSIBLE_PULSE:
        warnings.warn(
            f"{maker}: a {total_s * 1e3:g} ms pulse is shorter than any ejection or drop "
            "pulse (>= 1 ms): check the unit of its times",
            UnitWarning,
            stacklevel=user_stacklevel(),
        )


def _gz(v: Any) -> float:
    """A peak load factor [G]: bare numbers count G; quantities are converted from an
    acceleration ('20 G', '196 m/s**2')."""
    if isinstance(v, str) or hasattr(v, "magnitude"):
        v = to_si(v, "gz", "acceleration") / G0
    return _positive(v, "gz")


def _time(v: Any, name: str) -> float:
    """A pulse's time [s], by the API's unit rule (``user_value``)."""
    return float(user_value(v, name, "time"))


def parse_pulse(spec: str, gz: float | None = None) -> Pulse:
    """Parse the CLI's ``--pulse`` string: ``constant``, ``half-sine:MS``,
    ``trapezoid:RISE,PLATEAU,FALL`` (ms), of peak ``gz`` G (20 G when None), or
    ``FILE.csv``: a measured pulse at its own amplitude, or scaled so its peak is ``gz`` G
    when ``gz`` is given (``Tabulated.describe`` says which)."""
    s = spec.strip()
    if s.endswith(".csv"):
        tab = Tabulated.from_csv(s)
        return tab if gz is None else tab.scaled(gz)
    peak = DEFAULT_GZ if gz is None else gz
    if s == "constant":
        return constant(peak)
    if s.startswith("half-sine:"):
        try:
            ms = float(s.split(":", 1)[1])
        except ValueError:
            raise PulseError(
                f"--pulse {spec!r}: expected half-sine:MS, e.g. half-sine:100"
            ) from None
        return half_sine(peak, f"{ms!r} ms")
    if s.startswith("trapezoid:"):
        parts = s.split(":", 1)[1].split(",")
        try:
            rise, plateau, fall = (float(p) for p in parts)
        except ValueError:
            raise PulseError(
                f"--pulse {spec!r}: expected trapezoid:RISE,PLATEAU,FALL in ms, "
                "e.g. trapezoid:10,50,10"
            ) from None
        return trapezoid(peak, *(f"{v!r} ms" for v in (rise, plateau, fall)))
    raise PulseError(
        f"--pulse {spec!r}: unknown pulse; expected constant, half-sine:MS, "
        "trapezoid:RISE,PLATEAU,FALL or FILE.csv"
    )


__all__ = ["constant", "half_sine", "trapezoid", "parse_pulse", "MIN_PLAUSIBLE_PULSE"]
