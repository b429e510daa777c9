"""The data files a campaign reads: scalar observations (a CSV of rows by id) and measured
time histories (a CSV with a time column and channel columns named as ``spinejax simulate``
names them, each with its unit in its name). Every problem is a ``CampaignError`` naming the
file and, where there is one, the line or column."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import CampaignError, SpinejaxInputError
from .._inputs.pulses import parse_pulse
from .._observables import OBSERVABLES
from .._outputs.response import CHANNELS
from .._units import UNIT_SYSTEMS, as_si, from_text, time_column_scale, to_si, ureg
from .problem import ScalarData, SeriesData

SCALAR_COLUMNS = ("id", "observable", "value", "sigma", "unit")


def _quote(path: Path) -> str:
    return repr(str(path))


def read_scalar_data(path: str | Path) -> dict[str, dict[str, str]]:
    """Rows of a scalar-observation CSV (columns id, observable, value, sigma, unit, and
    optional others such as source), keyed by id."""
    path = Path(path)
    where = f"data file {_quote(path)}"
    if not path.is_file():
        raise CampaignError(f"{where} does not exist")
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        header = list(reader.fieldnames or [])
        rows = list(reader)
    missing = [c for c in SCALAR_COLUMNS if c not in header]
    if missing:
        raise CampaignError(f"{where}: missing columns {missing}")
    if not rows:
        raise CampaignError(f"{where}: no rows")
    out: dict[str, dict[str, str]] = {}
    for r in rows:
        if r["id"] in out:
            raise CampaignError(f"{where}: id {r['id']!r} appears twice")
        out[r["id"]] = r
    return out


def scalar_from_row(
    row: dict[str, str], observable: str | None = None, *, where: str = "data"
) -> ScalarData:
    """A ``ScalarData`` from one row of a scalar-observation CSV, read as ``observable``
    (default the row's own); value and sigma are converted to SI with the row's unit.
    ``where`` (e.g. the file) starts the message of any error."""
    rid = row["id"]
    obs = observable or row["observable"]
    if obs not in OBSERVABLES:
        raise CampaignError(
            f"{where}: data {rid!r}: unknown observable {obs!r}; expected one of "
            f"{sorted(OBSERVABLES)}"
        )
    kind = OBSERVABLES[obs][0]
    unit = (row["unit"] or "").strip()
    try:
        value = float(row["value"])
        sigma = float(row["sigma"])
    except (TypeError, ValueError):
        raise CampaignError(f"{where}: data {rid!r}: value/sigma must be numbers") from None
    if not (math.isfinite(value) and math.isfinite(sigma)):
        raise CampaignError(f"{where}: data {rid!r}: value {value} or sigma {sigma} is not finite")
    if not sigma > 0:
        raise CampaignError(f"{where}: data {rid!r}: sigma = {sigma} must be > 0")
    try:
        v = to_si(f"{value} {unit}", f"data {rid} value", kind)
        s = to_si(f"{sigma} {unit}", f"data {rid} sigma", kind)
        return ScalarData(
            id=rid,
            observable=obs,
            value=np.float64(v),  # SI (the unit rule: arrays are SI)
            sigma=np.float64(s),
            source=row.get("source") or "",
            unit=unit,
        )
    except SpinejaxInputError as e:
        raise CampaignError(f"{where}: {e}") from None


def channel_column(column: str) -> tuple[str, float]:
    """A series CSV column -> (channel, factor to SI): 'base_force_lbf' -> ('base_force',
    4.448...). Raises ``CampaignError`` for a column that is not a channel with its unit."""
    for system in UNIT_SYSTEMS.values():
        for kind, (suffix, scale) in system.items():
            if column.endswith("_" + suffix):
                ch = column[: -len(suffix) - 1]
                if ch in CHANNELS and CHANNELS[ch][0] == kind:
                    return ch, 1.0 / scale
    if column.endswith("_rad") and column[:-4] in CHANNELS:
        return column[:-4], 1.0
    raise CampaignError(
        f"unknown channel column {column!r}: expected a spinejax channel with its unit suffix "
        f"(e.g. base_force_lbf, midspan_deflection_in); channels: {sorted(CHANNELS)}"
    )


def read_series(
    path: str | Path,
    sigma: dict[str, Any],
    pulse_spec: str,
    gz: float | None,
    id: str | None = None,
    overrides: dict[str, float] | None = None,
) -> SeriesData:
    """A measured time history: a time column (``t_ms`` or ``t_s``: the unit is in the
    name) and the channel columns named in ``sigma`` (column -> sigma, a quantity with its
    unit, e.g. ``"12 lbf"``: a bare number is refused, as everywhere); the experiment's
    pulse (``pulse_spec`` as ``parse_pulse`` reads it: a table at its own amplitude unless
    ``gz`` [G] is given); ``overrides`` properties [SI] of this specimen. ``id`` defaults to
    the file's stem."""
    path = Path(path)
    where = f"series file {_quote(path)}"
    if not path.is_file():
        raise CampaignError(f"{where} does not exist")
    try:
        with path.open(newline="") as fh:
            rows = [r for r in csv.reader(fh) if r and not r[0].startswith("#")]
    except (OSError, UnicodeDecodeError) as e:
        raise CampaignError(f"{where}: cannot read it ({e})") from None
    if len(rows) < 3:
        raise CampaignError(f"{where}: expected a header and at least 2 rows")
    header = [h.strip() for h in rows[0]]
    try:
        t_scale = time_column_scale(header[0], where)
    except SpinejaxInputError as e:
        raise CampaignError(f"{e} (the first column)") from None
    if not sigma or not isinstance(sigma, dict):
        raise CampaignError(f"{where}: give sigma for at least one channel column")
    cols = {}
    for c in sigma:
        if c not in header:
            raise CampaignError(
                f"{where}: missing column {c!r} (named in sigma); the file has {header}"
            )
        cols[c] = header.index(c)
    try:
        data = np.array([[float(r[0])] + [float(r[i]) for i in cols.values()] for r in rows[1:]])
    except (ValueError, IndexError):
        raise CampaignError(f"{where}: non-numeric or missing values") from None
    if not np.all(np.isfinite(data)):
        bad = np.where(~np.all(np.isfinite(data), axis=1))[0] + 2
        raise CampaignError(f"{where}: NaN or inf values on lines {bad.tolist()}")
    t = data[:, 0] * t_scale
    if np.any(np.diff(t) <= 0):
        raise CampaignError(f"{where}: {header[0]} must be strictly increasing")
    channels, sigmas, columns = {}, {}, {}
    try:
        for k, c in enumerate(cols, start=1):
            ch, factor = channel_column(c)
            kind = CHANNELS[ch][0]
            si_kind = {"stress": "pressure", "moment": "force", "energy": "force"}.get(kind, kind)
            channels[ch] = data[:, k] * factor
            columns[ch] = c
            s = sigma[c]
            field = f"sigma.{c}"
            if kind == "rad":
                s_si = from_text(s, field, "dimensionless")
            elif kind in ("moment", "energy"):
                # no pint kind for lbf*in: the column's own unit, written out
                unit = c.rsplit("_", 2 if c.endswith(("_N_m", "_lbf_in")) else 1)
                s_si = _column_sigma(s, field, "_".join(unit[1:]), factor)
            else:
                s_si = from_text(s, field, si_kind)
            if not (math.isfinite(s_si) and s_si > 0):
                raise CampaignError(f"{field}: got {s!r}, expected a positive value")
            sigmas[ch] = np.float64(s_si)  # SI
        pulse = parse_pulse(pulse_spec, gz)
    except (SpinejaxInputError, ValueError) as e:
        raise CampaignError(f"{where}: {e}") from None
    return SeriesData(
        id=id or path.stem,
        pulse=pulse,
        times=t,
        channels=channels,
        sigmas=sigmas,
        overrides=as_si(overrides or {}),
        columns=columns,
    )


def _column_sigma(s: Any, field: str, suffix: str, factor: float) -> float:
    """sigma of a moment/energy column, written with the column's unit (``"3 lbf*in"`` for
    ``*_lbf_in``, ``"0.5 N*m"`` for ``*_N_m``)."""
    unit = {"lbf_in": "lbf*in", "N_m": "N*m", "J": "J"}.get(suffix, suffix)
    if not isinstance(s, str) or not s.strip().endswith(tuple(unit.split("*")[-1:])):
        from_text(s, field, "force")  # refuses a bare number with the usual message
        raise CampaignError(f'{field}: got {s!r}, expected a value in {unit}, e.g. "1 {unit}"')
    try:
        q = ureg(s)
        return float(q.to(unit).magnitude) * factor
    except Exception:
        raise CampaignError(f"{field}: got {s!r}, expected a value in {unit}") from None
