"""Reading an uncertainty spec (TOML; schema in docs/uncertainty.md): every error is a
``SpecError`` naming the file and the field, raised before anything is solved."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import SpecError, SpinejaxInputError
from .._inputs.properties import (
    MAX_INITIAL_SLOPE,
    PROPERTY_ALIASES,
    PROPERTY_FIELDS,
    check_properties,
    in_range,
)
from .._misc import read_toml
from .._solve.accuracy import CHOSEN
from .._solve.options import SolveOptions
from .._units import si_label
from .distributions import EPS, correlation_matrix
from .parse_dist import DistParser, _bounds_text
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
_IN = 0.0254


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


class SpecParser(DistParser):
    """The checks of one spec, section by section (``parse``); ``source`` names the file
    (the distributions' checks: ``DistParser``)."""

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
