"""Reading an uncertainty spec (TOML; schema in docs/uncertainty.md): every error is a
``SpecError`` naming the file and the field, raised before anything is solved."""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import SpecError, SpinejaxInputError, UnitError
from .._inputs.properties import (
    MAX_INITIAL_SLOPE,
    PROPERTY_ALIASES,
    PROPERTY_FIELDS,
    PROPERTY_RANGES,
    check_properties,
    in_range,
)
from .._misc import read_toml
from .._solve.accuracy import CHOSEN
from .._solve.options import SolveOptions
from .._units import G0, from_text, in_user_unit, si_label, to_si
from .distributions import DIST_ALIASES, DIST_KEYS, EPS, Dist, correlation_matrix
from .pulses import pulse_end_time, unit_pulse
from .spec import (
    CHOICES,
    DEFAULT_FAILURE_OUTPUT,
    DEFAULT_OUTPUTS,
    LOAD_KINDS,
    MC_ACCURACY,
    OUTPUTS,
    Failure,
    Input,
    McSettings,
    Spec,
)

_TOP = {"title", "outputs", "units", "model", "forcing", "properties", "correlation", "failure"}
# The range of an input that is not a property (the G level, a duration, a strength).
_POSITIVE = (0.0, math.inf, False, False, "a positive value")
_IN = 0.0254
# what a spec's dist may be: a law, or a fitted population (a specimen campaign's result)
_DISTS = ", ".join([*DIST_KEYS, "population"])


def load_spec(path: str | Path) -> Spec:
    """Read and check a spec file; ``SpecError`` names the file and the field."""
    data = read_toml(path, f"spec {str(path)!r}", SpecError)
    return parse_spec(data, source=str(path))


def parse_spec(data: dict[str, Any] | str, source: str = "spec") -> Spec:
    """Check a spec given as a dict (the parsed TOML) or as TOML text; ``source`` names it
    in the error messages (and places a relative CSV pulse beside it)."""
    if isinstance(data, str):
        try:
            data = tomllib.loads(data)
        except tomllib.TOMLDecodeError as e:
            raise SpecError(f"{source}: invalid TOML ({e})") from None
    return SpecParser(source).parse(data)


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


class SpecParser:
    """The checks of one spec, section by section (``parse``); ``source`` names the file."""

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
            raise self.err(
                where,
                f"no 'dist' key; expected dist = one of {', '.join([*DIST_KEYS, 'population'])}",
            )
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
    def parse(self, data: dict[str, Any]) -> Spec:
        if not isinstance(data, dict):
            raise self.err("spec", "expected a TOML table")
        unknown = set(data) - _TOP
        if unknown:
            raise self.err(
                ", ".join(sorted(unknown)),
                f"unknown section or key; expected {', '.join(sorted(_TOP))}",
            )
        title = data.get("title", Path(self.source).stem)
        if not isinstance(title, str):
            raise self.err("title", f"expected a string, got {title!r}")
        units = data.get("units", "imperial")
        if units not in ("imperial", "si"):
            raise self.err("units", f"got {units!r}, expected 'imperial' or 'si'")
        model_table = self.table(data, "model")
        model = self.model(model_table)
        fixed, inputs = self.properties(self.table(data, "properties"))
        pulse_spec, gz, f_inputs = self.forcing(self.table(data, "forcing"))
        inputs += f_inputs
        outputs = self.outputs(data.get("outputs", list(DEFAULT_OUTPUTS)))
        failure, s_inputs = self.failure(data.get("failure"))
        inputs += s_inputs
        if failure is not None and failure.output not in outputs:
            outputs = (*outputs, failure.output)
        corr = self.correlation(data.get("correlation"), [i.name for i in inputs])
        spec = Spec(
            title=title,
            source=self.source,
            fixed=fixed,
            inputs=tuple(inputs),
            correlation=corr,
            pulse_spec=pulse_spec,
            gz=gz,
            outputs=outputs,
            failure=failure,
            model=model,
            units=units,
            raw=data,
        )
        if not {"t_end", "duration"} & set(model_table):  # no window given: cover the pulse
            end = spec.longest_pulse()
            if end is not None and end > model.t_end:
                spec = dataclasses.replace(spec, model=model.replace(t_end=np.float64(end)))
        try:
            spec.pulse  # noqa: B018 - builds (and so checks) the nominal pulse
            spec.base_values()  # the preset with the fixed values and the medians: validated
        except SpecError:
            raise
        except SpinejaxInputError as e:
            raise self.err("properties", str(e)) from None
        self.joint(spec)
        return spec

    def table(self, data, key) -> dict:
        v = data.get(key, {})
        if not isinstance(v, dict):
            raise self.err(key, f"expected a table [{key}], got {v!r}")
        return v

    def model(self, t: dict) -> McSettings:
        """[model]: the solve options (``SolveOptions.from_table``: ``duration``, the name
        everywhere; ``t_end``, the older key, is read as it; ``accuracy``, else without a
        mode count or tolerance ``MC_ACCURACY``) and the Monte Carlo settings
        ``peak_window``, ``dtype`` and ``stepping`` (``CHOICES``)."""
        t = dict(t)
        own: dict[str, Any] = {}
        for k, choices in CHOICES.items():
            if k in t:
                if t[k] not in choices:
                    raise self.err(f"model.{k}", f"got {t[k]!r}, expected one of {list(choices)}")
                own[k] = t.pop(k)
        # without an accuracy, mode count or tolerance the spec gets the Monte Carlo's
        # stated accuracy (MC_ACCURACY); with any of them, the file's discretisation
        chosen = {"accuracy", *CHOSEN} & set(t)
        try:
            options = SolveOptions.from_table(
                t,
                where="model",
                aliases={"t_end": "duration"},
                error=SpecError,
                base=None if chosen else SolveOptions(accuracy=MC_ACCURACY),
            )
        except SpecError as e:
            raise SpecError(f"{self.source}: {e}") from None
        return McSettings(options=options, **own)

    def properties(self, t: dict) -> tuple[dict[str, float], list[Input]]:
        t = dict(t)
        preset = t.pop("preset", "paper-1970")
        if preset != "paper-1970":
            raise self.err("properties.preset", f"got {preset!r}, expected 'paper-1970'")
        names = {k: k for k in PROPERTY_FIELDS}
        names["mu"] = "mu"
        names.update(PROPERTY_ALIASES)
        fixed: dict[str, float] = {}
        inputs: list[Input] = []
        seen = set()
        for key, value in t.items():
            if key not in names:
                raise self.err(
                    f"properties.{key}",
                    f"unknown property; expected one of {', '.join(sorted(set(names.values())))}",
                )
            name = names[key]
            if name in seen:
                raise self.err(f"properties.{key}", f"{name} is given twice")
            seen.add(name)
            kind = "density" if name == "mu" else PROPERTY_FIELDS[name][0]
            where = f"properties.{key}"
            if isinstance(value, dict):
                inputs.append(Input(name, "properties", kind, self.dist(where, name, value, kind)))
            else:
                v = self.quantity(where, value, kind)
                if not in_range(name, v):
                    unit = si_label(kind)
                    shown = f" ({v:.6g} {unit})" if unit and isinstance(value, str) else ""
                    raise self.err(where, f"got {value!r}{shown}, expected {_bounds_text(name)}")
                fixed[name] = v
        if "mu" in seen and "lam_bar" in seen:
            raise self.err("properties.mu", "give either lam_bar or mu, not both (one is derived)")
        if "mu" in seen:
            fixed.pop("lam_bar", None)
        return fixed, inputs

    def forcing(self, t: dict) -> tuple[str, float | None, list[Input]]:
        allowed = {"pulse", "gz", "duration"}
        unknown = set(t) - allowed
        if unknown:
            raise self.err(
                f"forcing.{sorted(unknown)[0]}", f"unknown key; expected {sorted(allowed)}"
            )
        pulse = t.get("pulse", "constant")
        if not isinstance(pulse, str):
            raise self.err("forcing.pulse", f"expected a string, got {pulse!r}")
        if pulse.strip().endswith(".csv") and not Path(pulse.strip()).is_absolute():
            beside = Path(self.source).parent / pulse.strip()  # relative to the spec file
            if beside.is_file():
                pulse = str(beside)
        inputs: list[Input] = []
        gz_v = t.get("gz", 20.0)
        gz: float | None
        if isinstance(gz_v, dict):
            inputs.append(Input("gz", "forcing", "G", self.dist("forcing.gz", "gz", gz_v, "G")))
            gz = None
        else:
            gz = self.quantity("forcing.gz", gz_v, "G")
            if not gz > 0:
                raise self.err("forcing.gz", f"got {gz_v!r}, expected a positive G level")
        try:
            nominal = unit_pulse(pulse)
        except (ValueError, IndexError, OSError) as e:
            raise self.err("forcing.pulse", str(e)) from None
        if "duration" in t:
            if pulse_end_time(nominal) is None:
                raise self.err(
                    "forcing.duration",
                    f"the pulse {pulse!r} is sustained and has no duration; "
                    "use half-sine:MS, trapezoid:... or a CSV pulse",
                )
            dv = t["duration"]
            if not isinstance(dv, dict):
                raise self.err(
                    "forcing.duration",
                    "expected a distribution table (a fixed duration goes in the pulse string, "
                    "e.g. half-sine:100)",
                )
            d = self.dist("forcing.duration", "duration", dv, "time")
            inputs.append(Input("duration", "forcing", "time", d))
        return pulse, gz, inputs

    def outputs(self, v) -> tuple[str, ...]:
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, list) or not v or not all(isinstance(s, str) for s in v):
            raise self.err("outputs", f"expected a list of output names, got {v!r}")
        for s in v:
            if s not in OUTPUTS:
                raise self.err(
                    "outputs", f"unknown output {s!r}; expected one of {', '.join(OUTPUTS)}"
                )
        return tuple(dict.fromkeys(v))

    def failure(self, t) -> tuple[Failure | None, list[Input]]:
        if t is None:
            return None, []
        if not isinstance(t, dict):
            raise self.err("failure", f"expected a table [failure], got {t!r}")
        unknown = set(t) - {"output", "strength"}
        if unknown:
            raise self.err(
                f"failure.{sorted(unknown)[0]}", "unknown key; expected output, strength"
            )
        out = t.get("output", DEFAULT_FAILURE_OUTPUT)
        loads = [k for k, (kind, _) in OUTPUTS.items() if kind in LOAD_KINDS and k[:2] != "x_"]
        if out not in loads:
            raise self.err("failure.output", f"got {out!r}, expected one of {', '.join(loads)}")
        if "strength" not in t:
            raise self.err(
                "failure.strength",
                "missing: the value (or distribution) the output is compared with",
            )
        kind = LOAD_KINDS[OUTPUTS[out][0]]
        s = t["strength"]
        if isinstance(s, dict):
            d = self.dist("failure.strength", "strength", s, kind)
            return Failure(out, None, kind), [Input("strength", "failure", kind, d)]
        v = self.quantity("failure.strength", s, kind)
        if not v > 0:
            raise self.err("failure.strength", f"got {s!r}, expected a positive value")
        return Failure(out, v, kind), []

    def correlation(self, t, names: list[str]) -> np.ndarray | None:
        if t is None:
            return None
        if not isinstance(t, dict) or set(t) != {"names", "matrix"}:
            raise self.err(
                "correlation", "expected a table with names = [...] and matrix = [[...], ...]"
            )
        cn, m = t["names"], t["matrix"]
        if not isinstance(cn, list) or not all(isinstance(s, str) for s in cn) or len(cn) < 2:
            raise self.err("correlation.names", f"expected a list of 2 or more names, got {cn!r}")
        alias = {
            **{k: k for k in names},
            **{a: c for a, c in PROPERTY_ALIASES.items() if c in names},
        }
        for s in cn:
            if s not in alias:
                raise self.err(
                    "correlation.names",
                    f"{s!r} is not an uncertain input; expected some of {', '.join(names)}",
                )
        cn = [alias[s] for s in cn]
        if len(set(cn)) != len(cn):
            raise self.err("correlation.names", "a name is repeated")
        mat = correlation_matrix(m, len(cn), lambda msg: self.err("correlation.matrix", msg))
        full = np.eye(len(names))
        idx = [names.index(s) for s in cn]
        full[np.ix_(idx, idx)] = mat
        return full

    def joint(self, spec: Spec) -> None:
        """The limits that tie two properties (``check_properties``: initial slope
        pi Y0 / L <= MAX_INITIAL_SLOPE and r < L) at the EPS quantiles of each range."""
        base = spec.base_values()

        def rng(name):
            if name in spec.names:
                lo, hi = spec.input(name).dist.ppf(np.asarray([EPS, 1 - EPS]))
                return float(lo), float(hi), True
            return base[name], base[name], False

        y_lo, y_hi, y_unc = rng("Y0")
        l_lo, l_hi, l_unc = rng("L")
        r_lo, r_hi, r_unc = rng("r")
        slope = math.pi * y_hi / l_lo
        if slope > MAX_INITIAL_SLOPE:
            who = "properties.Y0" if y_unc or not l_unc else "properties.L"
            raise self.err(
                who,
                f"Y0 up to {y_hi / _IN:.4g} in with L down to {l_lo / _IN:.4g} in gives an "
                f"initial slope pi Y0/L = {slope:.3g} rad > {MAX_INITIAL_SLOPE} (outside the "
                "moderate-rotation theory); truncate or narrow the distribution",
            )
        try:
            check_properties(
                {"Y0": y_hi, "L": l_lo, "r": r_hi}, prefix="properties.", error=SpecError
            )
        except SpecError as e:
            raise SpecError(f"{self.source}: {e}") from None
