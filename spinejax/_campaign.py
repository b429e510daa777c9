"""Fitting campaigns (TOML) and the data formats they read.

A campaign names the preset and fixed properties, the free parameters (start, optional
bounds and prior, with units), the scalar observations (rows of a data CSV, by id) and the
measured time histories (a CSV with ``t_ms`` and channels named as ``spinejax simulate``
names its columns, with sigma per channel and the experiment's pulse). Paths are relative
to the campaign file. See fit/README.md for the schema.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
import tomllib

from ._fit import FreeParameter, Problem, ScalarData, SeriesData
from ._forcing import parse_pulse
from ._observables import OBSERVABLES
from ._properties import PROPERTY_FIELDS, Properties
from ._solve import CHANNELS
from ._units import UNIT_SYSTEMS, to_si

_SCALAR_COLUMNS = ("id", "observable", "value", "sigma", "unit")
_FIT_KEYS = {"multistart", "seed", "max_steps", "profile_points", "profile"}


def read_scalar_data(path: str | Path) -> dict[str, dict[str, str]]:
    """Rows of a scalar-observation CSV (columns id, observable, value, sigma, unit, ...)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"data file {str(path)!r} does not exist")
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        header = reader.fieldnames or []
        rows = list(reader)
    missing = [c for c in _SCALAR_COLUMNS if c not in header]
    if missing:
        raise ValueError(f"data file {str(path)!r}: missing columns {missing}")
    if not rows:
        raise ValueError(f"data file {str(path)!r}: no rows")
    return {r["id"]: r for r in rows}


def scalar_from_row(row: dict[str, str], observable: str | None = None) -> ScalarData:
    obs = observable or row["observable"]
    if obs not in OBSERVABLES:
        raise ValueError(
            f"data {row['id']!r}: unknown observable {obs!r}; expected one of {sorted(OBSERVABLES)}"
        )
    kind = OBSERVABLES[obs][0]
    unit = row["unit"].strip()
    try:
        value = float(row["value"])
        sigma = float(row["sigma"])
    except ValueError:
        raise ValueError(f"data {row['id']!r}: value/sigma must be numbers") from None
    if not (math.isfinite(value) and math.isfinite(sigma)):
        raise ValueError(f"data {row['id']!r}: value {value} or sigma {sigma} is not finite")
    if not sigma > 0:
        raise ValueError(f"data {row['id']!r}: sigma = {sigma} must be > 0")
    v = to_si(f"{value} {unit}", f"data {row['id']} value", kind)
    s = to_si(f"{sigma} {unit}", f"data {row['id']} sigma", kind)
    return ScalarData(id=row["id"], observable=obs, value=v, sigma=s, source=row.get("source", ""))


def _channel_unit(column: str) -> tuple[str, float]:
    """'base_force_lbf' -> ('base_force', factor to SI)."""
    for system in UNIT_SYSTEMS.values():
        for kind, (suffix, scale) in system.items():
            if column.endswith("_" + suffix):
                ch = column[: -len(suffix) - 1]
                if ch in CHANNELS and CHANNELS[ch][0] == kind:
                    return ch, 1.0 / scale
    if column.endswith("_rad") and column[:-4] in CHANNELS:
        return column[:-4], 1.0
    raise ValueError(
        f"unknown channel column {column!r}: expected a spinejax channel with its unit suffix "
        f"(e.g. base_force_lbf, midspan_deflection_in); channels: {sorted(CHANNELS)}"
    )


def read_series(
    path: str | Path,
    sigma: dict[str, Any],
    pulse_spec: str,
    gz: float,
    id: str | None = None,
    overrides: dict[str, float] | None = None,
) -> SeriesData:
    """A measured time history: ``t_ms`` plus channel columns; ``sigma`` per column with unit."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"series file {str(path)!r} does not exist")
    with path.open(newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and not r[0].startswith("#")]
    if len(rows) < 3:
        raise ValueError(f"series file {str(path)!r}: expected a header and at least 2 rows")
    header = [h.strip() for h in rows[0]]
    if "t_ms" not in header:
        raise ValueError(f"series file {str(path)!r}: missing column 't_ms'")
    if not sigma:
        raise ValueError(f"series {str(path)!r}: give sigma for at least one channel column")
    cols = {}
    for c in sigma:
        if c not in header:
            raise ValueError(f"series file {str(path)!r}: missing column {c!r} (named in sigma)")
        cols[c] = header.index(c)
    try:
        data = np.array(
            [
                [float(r[header.index("t_ms")])] + [float(r[i]) for i in cols.values()]
                for r in rows[1:]
            ]
        )
    except (ValueError, IndexError):
        raise ValueError(f"series file {str(path)!r}: non-numeric or missing values") from None
    if not np.all(np.isfinite(data)):
        bad = np.where(~np.all(np.isfinite(data), axis=1))[0] + 2
        raise ValueError(f"series file {str(path)!r}: NaN or inf values on lines {bad.tolist()}")
    t = data[:, 0] * 1e-3
    if np.any(np.diff(t) <= 0):
        raise ValueError(f"series file {str(path)!r}: t_ms must be strictly increasing")
    channels, sigmas = {}, {}
    for k, c in enumerate(cols, start=1):
        ch, factor = _channel_unit(c)
        kind = CHANNELS[ch][0]
        si_kind = {"stress": "pressure", "moment": "force", "energy": "force"}.get(kind, kind)
        channels[ch] = data[:, k] * factor
        s = sigma[c]
        if isinstance(s, str):
            s_si = to_si(s, f"sigma of {c}", si_kind) if kind != "rad" else float(s)
        else:
            s_si = float(s) * factor
        if not (math.isfinite(s_si) and s_si > 0):
            raise ValueError(f"sigma of {c}: got {s!r}, expected a positive value")
        sigmas[ch] = s_si
    return SeriesData(
        id=id or path.stem,
        pulse=parse_pulse(pulse_spec, gz),
        times=t,
        channels=channels,
        sigmas=sigmas,
        overrides=overrides or {},
    )


def _quantity(name: str, value: Any) -> float:
    return to_si(value, name, PROPERTY_FIELDS[name][0])


def load_campaign(path: str | Path) -> tuple[Problem, dict[str, Any], dict[str, Any]]:
    """Read a campaign TOML: returns (Problem, fit options, the raw campaign dict)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"campaign {str(path)!r} does not exist")
    try:
        spec = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"campaign {str(path)!r}: not valid TOML ({e})") from None
    here = path.parent
    known = {"name", "description", "preset", "fixed", "model", "free", "scalars", "series", "fit"}
    unknown = set(spec) - known
    if unknown:
        raise ValueError(f"campaign {str(path)!r}: unknown sections {sorted(unknown)}")
    if spec.get("preset", "paper-1970") != "paper-1970":
        raise ValueError(f"preset: got {spec['preset']!r}, expected 'paper-1970'")
    fixed = spec.get("fixed", {})
    for k in fixed:
        if k not in PROPERTY_FIELDS:
            raise ValueError(
                f"[fixed]: unknown property {k!r}; expected one of {sorted(PROPERTY_FIELDS)}"
            )
    base = Properties.paper_1970(**fixed)
    free_spec = spec.get("free", {})
    if not free_spec:
        raise ValueError("campaign: no [free.NAME] parameters")
    free = []
    for name, f in free_spec.items():
        if name not in PROPERTY_FIELDS:
            raise ValueError(
                f"[free.{name}]: unknown property {name!r}; "
                f"expected one of {sorted(PROPERTY_FIELDS)}"
            )
        if "start" not in f:
            raise ValueError(f"[free.{name}]: missing 'start'")
        extra = set(f) - {"start", "lower", "upper", "prior_mean", "prior_sd"}
        if extra:
            raise ValueError(f"[free.{name}]: unknown keys {sorted(extra)}")
        free.append(
            FreeParameter(
                name=name,
                start=_quantity(name, f["start"]),
                lower=_quantity(name, f["lower"]) if "lower" in f else None,
                upper=_quantity(name, f["upper"]) if "upper" in f else None,
                prior_mean=_quantity(name, f["prior_mean"]) if "prior_mean" in f else None,
                prior_sd=_quantity(name, f["prior_sd"]) if "prior_sd" in f else None,
            )
        )
    scalars = []
    if "scalars" in spec:
        sc = spec["scalars"]
        rows = read_scalar_data(here / sc["file"])
        omap = sc.get("observable_map", {})
        for i in sc.get("ids", list(rows)):
            if i not in rows:
                raise ValueError(f"[scalars]: id {i!r} not in {sc['file']}")
            row = rows[i]
            scalars.append(scalar_from_row(row, omap.get(row["observable"])))
    series = []
    for s in spec.get("series", []):
        for need in ("file", "pulse", "gz", "sigma"):
            if need not in s:
                raise ValueError(f"[[series]]: missing {need!r}")
        ov = {k: _quantity(k, v) for k, v in s.get("overrides", {}).items()}
        series.append(
            read_series(
                here / s["file"],
                s["sigma"],
                s["pulse"],
                float(s["gz"]),
                id=s.get("id"),
                overrides=ov,
            )
        )
    model = spec.get("model", {})
    problem = Problem(
        base=base,
        free=tuple(free),
        scalars=tuple(scalars),
        series=tuple(series),
        n_axial=int(model.get("n_axial", 16)),
        n_bending=int(model.get("n_bending", 8)),
        supports=model.get("supports", "pinned"),
        name=spec.get("name", path.stem),
    )
    opts = dict(spec.get("fit", {}))
    bad = set(opts) - _FIT_KEYS
    if bad:
        raise ValueError(f"[fit]: unknown keys {sorted(bad)}; expected {sorted(_FIT_KEYS)}")
    return problem, opts, spec
