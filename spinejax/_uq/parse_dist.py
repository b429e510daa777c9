"""How one distribution of a spec is read and checked: its law and its parameters with their
units, a specimen campaign's fitted population, and the physical range it must stay inside
(``DistParser``, the base of ``parse.SpecParser``)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import SpecError, UnitError
from .._inputs.properties import (
    PROPERTY_RANGES,
)
from .._units import G0, from_text, in_user_unit, si_label, to_si
from .distributions import DIST_ALIASES, DIST_KEYS, EPS, Dist

# The range of an input that is not a property (the G level, a duration, a strength).
_POSITIVE = (0.0, math.inf, False, False, "a positive value")
# what a spec's dist may be: a law, or a fitted population (a specimen campaign's result)
_DISTS = ", ".join([*DIST_KEYS, "population"])


def _domain(name: str) -> tuple[float, float, bool, bool, str]:
    """Physical range (low, high, low closed, high closed, text) of an input: a property's
    is ``PROPERTY_RANGES``; the G level, a duration and a strength are positive."""
    return PROPERTY_RANGES.get(name, _POSITIVE)


def _bounds_text(name: str) -> str:
    """The range as an inequality: 'E > 0', 'Y0 >= 0', '0 <= zeta_axial < 1'."""
    lo, hi, lo_c, hi_c, _ = _domain(name)
    if math.isinf(hi):
        return f"{name} {'>=' if lo_c else '>'} {lo:g}"
    return f"{lo:g} {'<=' if lo_c else '<'} {name} {'<=' if hi_c else '<'} {hi:g}"


class DistParser:
    """The checks of one distribution (``dist``) and of the quantities in it; ``source``
    names the file in every message."""

    def __init__(self, source: str):
        self.source = source

    def err(self, where: str, msg: str) -> SpecError:
        return SpecError(f"{self.source}: {where}: {msg}")

    # ---- quantities --------------------------------------------------------------------
    def quantity(self, where: str, value: Any, kind: str) -> float:
        """A value in SI (G for kind 'G'); dimensional kinds need a unit."""
        if isinstance(value, bool) or not isinstance(value, str | int | float):
            raise self.err(where, f"expected a number or a string with a unit, got {value!r}")
        if kind == "G":
            if isinstance(value, str):
                try:
                    return float(value)
                except ValueError:
                    pass
                try:
                    return to_si(value, where, "acceleration") / G0
                except UnitError as e:
                    raise self.err(where, str(e).split(": ", 1)[-1]) from None
            return float(value)
        try:
            v = from_text(value, where, kind)  # the one unit rule (spinejax._units)
        except UnitError as e:
            raise self.err(where, str(e).split(": ", 1)[-1]) from None
        if not math.isfinite(v):
            raise self.err(where, f"{value!r} is not finite")
        return v

    def _number(self, where, v) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.err(where, f"expected a number, got {v!r}")
        return float(v)

    def _positive_sd(self, where, sd, written=None, kind="dimensionless"):
        if not sd > 0:
            shown = in_user_unit(sd, written, kind)
            raise self.err(where, f"got {shown}, expected a positive standard deviation")

    # ---- distributions -----------------------------------------------------------------
    def dist(self, where: str, name: str, table: dict, kind: str) -> Dist:
        if "dist" not in table:
            raise self.err(where, f"no 'dist' key; expected dist = one of {_DISTS}")
        kind_d = table["dist"]
        if not isinstance(kind_d, str):
            raise self.err(f"{where}.dist", f"expected a string, got {kind_d!r}")
        kind_d = DIST_ALIASES.get(kind_d.lower(), kind_d.lower())
        if kind_d == "population":
            d = self._population(where, name, table, kind)
            self._check_domain(where, name, d, kind)
            return d
        if kind_d not in DIST_KEYS:
            raise self.err(
                f"{where}.dist",
                f"unknown distribution {table['dist']!r}; expected one of {_DISTS}",
            )
        keys = set(table) - {"dist"}
        d = (
            self._lognormal(where, table, keys, kind)
            if kind_d == "lognormal"
            else self._bounded(where, kind_d, table, keys, kind)
        )
        self._check_domain(where, name, d, kind)
        with np.errstate(all="ignore"):
            ends = d.ppf(np.asarray([EPS, 0.5, 1 - EPS]))
        if not (np.all(np.isfinite(ends)) and ends[0] > -1e300 and ends[-1] < 1e300):
            raise self.err(
                where,
                f"{d.kind} sampling overflows (its {EPS:g} and 1 - {EPS:g} quantiles are "
                f"{ends[0]:.3g} and {ends[-1]:.3g} {si_label(kind) or '(SI)'}); narrow the spread",
            )
        return d

    def _population(self, where: str, name: str, table: dict, kind: str) -> Dist:
        """``{dist = "population", fit = "result.json"}``: the lognormal population of
        ``name`` that a specimen campaign's fit wrote (its ``populations`` entry; median and
        geometric sd as estimated, plug-in), the path relative to the spec; optional ``low``
        and ``high`` truncate it."""
        keys = set(table) - {"dist"}
        if "fit" not in keys or keys - {"fit", "low", "high"}:
            raise self.err(
                where,
                "population takes fit (a result.json of `spinejax fit`) and optional low, "
                f"high (a truncation); got {sorted(keys)}",
            )
        path = table["fit"]
        if not isinstance(path, str):
            raise self.err(f"{where}.fit", f"expected a path to result.json, got {path!r}")
        full = Path(path) if Path(path).is_absolute() else Path(self.source).parent / path
        try:
            doc = json.loads(full.read_text())
        except OSError as e:
            raise self.err(f"{where}.fit", f"cannot read {str(full)!r} ({e.strerror})") from None
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise self.err(f"{where}.fit", f"{str(full)!r} is not a JSON document") from None
        pops = doc.get("populations") if isinstance(doc, dict) else None
        if not isinstance(pops, dict) or name not in pops:
            have = sorted(pops) if isinstance(pops, dict) else []
            raise self.err(
                f"{where}.fit",
                f"{str(full)!r} has no fitted population of {name} (populations: "
                f"{have or 'none'}); fit a specimen campaign with population = true for it",
            )
        p = pops[name]
        try:
            med, gsd = float(p["median"]), float(p["gsd"])
        except (KeyError, TypeError, ValueError):
            raise self.err(
                f"{where}.fit", f"{str(full)!r}: population {name} lacks median and gsd"
            ) from None
        if not (med > 0 and gsd > 1 and math.isfinite(med) and math.isfinite(gsd)):
            raise self.err(
                f"{where}.fit",
                f"population {name}: median {med:g} (SI) and gsd {gsd:g}, expected a median "
                "> 0 and a gsd > 1 (a spread of zero cannot be sampled)",
            )
        ends = self._truncation(where, table, keys, kind)
        return Dist("lognormal", (("median", med), ("gsd", gsd)) + ends)

    def _lognormal(self, where: str, table: dict, keys: set[str], kind: str) -> Dist:
        ends = self._truncation(where, table, keys, kind)
        keys = keys - {"low", "high"}
        if keys == {"median", "gsd"}:
            med = self.quantity(f"{where}.median", table["median"], kind)
            gsd = self._number(f"{where}.gsd", table["gsd"])
            if not gsd > 1:
                raise self.err(
                    f"{where}.gsd",
                    f"got {gsd:g}, expected a geometric standard deviation > 1 "
                    "(gsd = exp(sigma of ln x); 1 would be no spread)",
                )
            if not med > 0:
                shown = in_user_unit(med, table["median"], kind)
                raise self.err(f"{where}.median", f"got {shown}, expected > 0")
            params = {"median": med, "gsd": gsd}
        elif keys == {"mean", "sd"}:
            mean = self.quantity(f"{where}.mean", table["mean"], kind)
            sd = self.quantity(f"{where}.sd", table["sd"], kind)
            self._positive_sd(f"{where}.sd", sd, table["sd"], kind)
            if not mean > 0:
                shown = in_user_unit(mean, table["mean"], kind)
                raise self.err(f"{where}.mean", f"got {shown}, expected > 0 for a lognormal")
            s2 = math.log1p((sd / mean) ** 2)
            params = {"median": mean * math.exp(-s2 / 2), "gsd": math.exp(math.sqrt(s2))}
        else:
            raise self.err(
                where,
                f"lognormal takes median + gsd, or mean + sd (and optional low, high); got "
                f"{sorted(keys)}",
            )
        return Dist("lognormal", tuple(params.items()) + ends)

    def _truncation(self, where: str, table: dict, keys: set[str], kind: str):
        """The optional ``low`` / ``high`` of a lognormal as params: ((name, SI value), ...);
        both positive, low < high."""
        ends = tuple(
            (k, self.quantity(f"{where}.{k}", table[k], kind)) for k in ("low", "high") if k in keys
        )
        for k, v in ends:
            if not v > 0:
                raise self.err(f"{where}.{k}", f"got {table[k]!r}, expected > 0 for a lognormal")
        if len(ends) == 2 and not ends[0][1] < ends[1][1]:
            raise self.err(where, f"low {table['low']!r} must be below high {table['high']!r}")
        return ends

    def _bounded(self, where: str, kind_d: str, table: dict, keys: set[str], kind: str) -> Dist:
        from scipy.stats import norm

        need, optional = DIST_KEYS[kind_d]
        missing = need - keys
        extra = keys - need - optional
        if missing:
            raise self.err(where, f"{kind_d} needs {sorted(missing)} (got {sorted(keys)})")
        if extra:
            raise self.err(
                where, f"{kind_d} does not take {sorted(extra)}; it takes {sorted(need | optional)}"
            )
        params = {k: self.quantity(f"{where}.{k}", table[k], kind) for k in sorted(keys)}
        if "sd" in params:
            self._positive_sd(f"{where}.sd", params["sd"], table["sd"], kind)
        if kind_d == "normal" and ({"low", "high"} & keys):
            kind_d = "truncnormal"  # normal with bounds is the truncated normal
        lo, hi = params.get("low", -math.inf), params.get("high", math.inf)
        if not lo < hi:
            raise self.err(
                where, f"low ({table.get('low')}) must be below high ({table.get('high')})"
            )
        if kind_d == "triangular" and not lo <= params["mode"] <= hi:
            raise self.err(f"{where}.mode", f"{table['mode']!r} is outside [low, high]")
        if kind_d == "truncnormal":
            mass = norm.cdf((hi - params["mean"]) / params["sd"]) - norm.cdf(
                (lo - params["mean"]) / params["sd"]
            )
            if not mass > 1e-12:
                raise self.err(where, "[low, high] holds no probability of the normal")
        order = [k for k in ("mean", "sd", "low", "mode", "high") if k in params]
        return Dist(kind_d, tuple((k, params[k]) for k in order))

    def _check_domain(self, where: str, name: str, d: Dist, kind: str) -> None:
        """The distribution's support inside the input's physical range."""
        lo, hi, lo_att, hi_att = d.support()
        dlo, dhi, dlo_c, dhi_c, _ = _domain(name)
        text = _bounds_text(name)
        unit = si_label(kind)
        unit = f" {unit}" if unit else ""
        if lo < dlo or (lo == dlo and lo_att and not dlo_c):
            hint = (
                "; use lognormal, or truncate it (low/high) inside the physical range"
                if d.kind in ("normal", "truncnormal")
                else "; move the lower bound inside the physical range"
            )
            cut = "<" if dlo_c else "<="
            raise self.err(
                where,
                f"{d.kind} {'without truncation ' if d.kind == 'normal' else ''}puts "
                f"probability on {name} {cut} {dlo:g}{unit}, which is non-physical "
                f"(expected {text}){hint}",
            )
        if hi > dhi or (hi == dhi and hi_att and not dhi_c):
            raise self.err(
                where,
                f"{d.kind} puts probability on {name} >= {dhi:g}{unit}, which is "
                f"non-physical (expected {text}); truncate it (high) inside the range",
            )

    # ---- sections ----------------------------------------------------------------------
