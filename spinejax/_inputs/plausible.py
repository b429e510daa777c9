"""Values far outside what a spinal column has: most likely a unit slip.

A value with the wrong unit (``E="7428 Pa"`` for psi; an SI array computed from the wrong
number) is physical, so it passes the range checks, and the run is silently another
column: the paper's E = 10,000 psi is 6.9e7 Pa. (A bare Python number is refused outright:
the unit rule, ``_units.user_value``.) This module warns
(``UnitWarning``) when a property lies more than a factor ~10-100 beyond the range of human
and cadaver spines, naming the unit that would make it plausible.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import warnings
from collections.abc import Mapping

import equinox as eqx

from .._errors import UnitWarning

#: What a human or cadaver spinal column (or a segment of one) plausibly has, in SI, and
#: the imperial units a slip would come from: name -> (low, high, SI unit, ((unit, factor to
#: SI), ...)). Wide on purpose (the paper's column: E 6.9e7 Pa, L 0.46 m, M 9.6 kg, A 1.2e-3
#: m^2, r 1.3e-2 m); outside them a value is most likely in another unit.
PLAUSIBLE: dict[str, tuple[float, float, str, tuple[tuple[str, float], ...]]] = {
    "E": (1e5, 1e10, "Pa", (("psi", 6894.757293168361), ("MPa", 1e6), ("ksi", 6894757.29))),
    "L": (0.02, 2.0, "m", (("in", 0.0254), ("cm", 0.01), ("mm", 1e-3))),
    "A": (1e-5, 0.05, "m^2", (("in^2", 6.4516e-4), ("cm^2", 1e-4), ("mm^2", 1e-6))),
    "r": (1e-3, 0.1, "m", (("in", 0.0254), ("cm", 0.01), ("mm", 1e-3))),
    "M": (0.1, 200.0, "kg", (("lb s^2/in", 175.12683524647636), ("lb", 0.45359237))),
}


# Frames that are never the user's line: spinejax's, equinox's (a Module's construction)
# and dataclasses.replace's (SolveOptions.replace).
_INSIDE = (
    *(
        os.path.dirname(m.__file__ or "") + os.sep
        for m in (sys.modules[(__package__ or "").partition(".")[0]], eqx)
    ),
    dataclasses.__file__,
)


def user_stacklevel() -> int:
    """The ``stacklevel`` of the first frame outside spinejax and equinox: the user's line
    that made the value (the constructor, ``replace``, ``create`` all reach here)."""
    level, f = 1, sys._getframe(1)
    while f is not None and f.f_code.co_filename.startswith(_INSIDE):
        f, level = f.f_back, level + 1
    return level


def warn_implausible(values: Mapping[str, float]) -> None:
    """Warn (``UnitWarning``) for each scalar value [SI] of ``values`` outside
    ``PLAUSIBLE``, naming the unit under which the same number would be plausible; the
    warning points at the user's line."""
    for name, v in values.items():
        if name not in PLAUSIBLE:
            continue
        lo, hi, unit, slips = PLAUSIBLE[name]
        if lo <= v <= hi or not v > 0:  # out-of-range signs are the range checks' to refuse
            continue
        meant = next((u for u, f in slips if lo <= v * f <= hi), None)
        hint = (
            f"if it was meant as {v:g} {meant}, write '{v:g} {meant}'"
            if meant
            else "check its unit"
        )
        warnings.warn(
            f"{name} = {v:.4g} {unit} is far outside what a spinal column has ({lo:g} to "
            f"{hi:g} {unit}, in SI): {hint}",
            UnitWarning,
            stacklevel=user_stacklevel(),
        )
