"""Fitting campaigns (TOML); the data files they read are ``data_files``'.

A campaign names the preset and fixed properties, the free parameters (start, optional
bounds and prior, with units), the scalar observations (rows of a data CSV, by id) and the
measured time histories (a CSV with ``t_ms`` and channels named as ``spinejax simulate``
names its columns, with sigma per channel and the experiment's pulse), and optionally the
discretisation (``[model]``, any ``SolveOptions`` field) and the fit settings (``[fit]``).
Paths are relative to the campaign file. See fit/README.md for the schema. Every problem is
a ``CampaignError`` naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any, NamedTuple

from .._components.parameters import component_field, parameter_kind
from .._errors import CampaignError, SpinejaxInputError
from .._inputs.properties import PROPERTY_FIELDS, Properties, property_from_text
from .._observables import FIT_OPTIONS
from .._solve.options import SolveOptions
from .._units import as_si, from_text, written_unit
from .data_files import _quote, read_scalar_data, read_series, scalar_from_row
from .problem import FreeParameter, Problem, ScalarData, SeriesData
from .specimens import Specimen

SECTIONS = (
    "name",
    "description",
    "preset",
    "fixed",
    "model",
    "free",
    "scalars",
    "series",
    "specimen",
    "fit",
)
SPECIMEN_KEYS = ("name", "properties", "free", "scalars", "series")
FREE_KEYS = ("start", "lower", "upper", "prior_mean", "prior_sd")
#: ... and in a specimen's [specimen.free.NAME] table also
SPECIMEN_FREE_KEYS = (*FREE_KEYS, "population")
SERIES_KEYS = ("id", "file", "pulse", "gz", "sigma", "overrides")
# [fit] key -> (test, what is expected): the settings of ``fit`` a campaign may carry
FIT_KEYS: dict[str, tuple[Any, str]] = {
    "multistart": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "seed": (lambda v: _is_int(v), "an integer"),
    "max_steps": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "profile_points": (lambda v: _is_int(v) and v >= 2, "an integer >= 2"),
    "profile": (lambda v: isinstance(v, bool), "true or false"),
    "valid_only": (lambda v: isinstance(v, bool), "true or false"),
}


class Campaign(NamedTuple):
    """What ``load_campaign`` returns (unpacks as ``problem, fit_options, spec``):
    ``problem`` the ``Problem``; ``fit_options`` the ``[fit]`` settings, keyword arguments
    of ``fit``; ``spec`` the campaign file as parsed (a dict)."""

    problem: Problem
    fit_options: dict[str, Any]
    spec: dict[str, Any]


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _table(spec: dict[str, Any], key: str, where: str) -> dict[str, Any]:
    v = spec.get(key, {})
    if not isinstance(v, dict):
        raise CampaignError(f"{where}: [{key}] must be a table, got {type(v).__name__}")
    return v


def _quantity(name: str, value: Any, where: str, *, check_range: bool = True) -> float:
    """A property value as the campaign wrote it, in SI: the one unit rule (a dimensional
    value needs its unit) and, with ``check_range``, the property's range. ``where`` is
    ``'campaign ...: [table].key'``: the message names the key."""
    head, _, key = where.rpartition(": ")
    try:
        if component_field(name) is not None:  # a component's: a plain number
            return from_text(value, where, parameter_kind(name))
        if check_range:
            return property_from_text(name, value, head, field=key)
        return from_text(value, where, PROPERTY_FIELDS[name][0])
    except SpinejaxInputError as e:
        raise CampaignError(str(e)) from None


def _property_table(v: Any, key: str) -> dict[str, float]:
    """A table of properties as the campaign wrote it (``key`` names it in messages), each
    in SI by the unit rule and checked against its range."""
    if not isinstance(v, dict):
        raise CampaignError(f"{key}: expected a table of properties")
    for k in v:
        if k not in PROPERTY_FIELDS:
            raise CampaignError(
                f"{key}: unknown property {k!r}; expected one of {sorted(PROPERTY_FIELDS)}"
            )
    return {k: _quantity(k, x, f"{key}.{k}") for k, x in v.items()}


def _free(name: str, f: Any, where: str, specimen: str = "") -> FreeParameter:
    key = f"{where}: [{'specimen.' if specimen else ''}free.{name}]"
    allowed = SPECIMEN_FREE_KEYS if specimen else FREE_KEYS
    if name not in PROPERTY_FIELDS and component_field(name) is None:
        raise CampaignError(
            f"{key}: unknown property {name!r}; expected one of {sorted(PROPERTY_FIELDS)} "
            'or a component\'s parameter ("material.NAME", "seat.NAME")'
        )
    if not isinstance(f, dict):
        raise CampaignError(f"{key}: expected a table with 'start' (and optional bounds)")
    if "start" not in f:
        raise CampaignError(f"{key}: missing 'start'")
    if not specimen and "population" in f:
        raise CampaignError(
            f"{key}.population: a population is of per-specimen values; free {name} in each "
            "[[specimen]]'s own table ([specimen.free." + name + "]) with population = true"
        )
    extra = set(f) - set(allowed)
    if extra:
        raise CampaignError(f"{key}: unknown keys {sorted(extra)}; expected {list(allowed)}")
    population = f.get("population", False)
    if not isinstance(population, bool):
        raise CampaignError(f"{key}.population: got {population!r}, expected true or false")
    q = {
        k: _quantity(name, f[k], f"{key}.{k}", check_range=k != "prior_sd")
        for k in FREE_KEYS
        if k in f
    }
    unit = written_unit(f["start"])
    try:
        return FreeParameter(
            name=name,
            unit="" if unit is None else str(unit),
            specimen=specimen,
            population=population,
            **as_si(q),
        )
    except CampaignError as e:
        raise CampaignError(f"{key}: {e}") from None


def _scalars(sc: Any, here: Path, where: str) -> list[ScalarData]:
    if not isinstance(sc, dict) or "file" not in sc:
        raise CampaignError(f"{where}: [scalars]: expected a table with 'file' (a data CSV)")
    extra = set(sc) - {"file", "ids", "observable_map"}
    if extra:
        raise CampaignError(
            f"{where}: [scalars]: unknown keys {sorted(extra)}; expected file, ids, observable_map"
        )
    file = here / sc["file"]
    rows = read_scalar_data(file)
    omap = sc.get("observable_map", {})
    ids = sc.get("ids", list(rows))
    if not isinstance(omap, dict):
        raise CampaignError(f"{where}: [scalars].observable_map: expected a table")
    if not isinstance(ids, list) or not all(isinstance(i, str) for i in ids):
        raise CampaignError(f"{where}: [scalars].ids: expected a list of ids")
    out = []
    for i in ids:
        if i not in rows:
            raise CampaignError(f"{where}: [scalars].ids: id {i!r} not in {sc['file']}")
        row = rows[i]
        out.append(
            scalar_from_row(row, omap.get(row["observable"]), where=f"data file {_quote(file)}")
        )
    return out


def _series(s: Any, j: int, here: Path, where: str) -> SeriesData:
    key = f"{where}: [[series]] {j + 1}"
    if not isinstance(s, dict):
        raise CampaignError(f"{key}: expected a table")
    for need in ("file", "pulse", "sigma"):
        if need not in s:
            raise CampaignError(f"{key}: missing {need!r}")
    extra = set(s) - set(SERIES_KEYS)
    if extra:
        raise CampaignError(f"{key}: unknown keys {sorted(extra)}; expected {list(SERIES_KEYS)}")
    gz = s.get("gz")
    if gz is not None and (isinstance(gz, bool) or not isinstance(gz, int | float) or gz <= 0):
        raise CampaignError(
            f"{key}.gz: got {gz!r}, expected the pulse's peak in G (a positive number)"
        )
    ov_si = _property_table(s.get("overrides", {}), f"{key}.overrides")
    pulse = s["pulse"]
    if not isinstance(pulse, str):
        raise CampaignError(f"{key}.pulse: got {pulse!r}, expected a pulse spec or a CSV path")
    if Path(pulse).suffix.lower() == ".csv":
        if not Path(pulse).is_absolute():
            pulse = str(here / pulse)  # like every other path, relative to the campaign
    elif gz is None:
        raise CampaignError(
            f"{key}: missing 'gz', the peak of the {pulse!r} pulse in G (a measured pulse "
            "CSV needs none: it is used at its own amplitude)"
        )
    return read_series(
        here / s["file"],
        s["sigma"],
        pulse,
        None if gz is None else float(gz),
        id=s.get("id"),
        overrides=ov_si,
    )


def specimen_head(
    sp: Any, j: int, where: str, keys: tuple[str, ...] = SPECIMEN_KEYS
) -> tuple[Specimen, tuple[FreeParameter, ...], str]:
    """A ``[[specimen]]`` table's name, fixed ``properties`` and ``[specimen.free.NAME]``
    parameters (its only keys among ``keys``): (its ``Specimen``, its own free parameters,
    the key that names it in messages)."""
    key = f"{where}: [[specimen]] {j + 1}"
    if not isinstance(sp, dict):
        raise CampaignError(f"{key}: expected a table")
    if "name" not in sp or not isinstance(sp["name"], str):
        raise CampaignError(f"{key}: missing 'name' (a string)")
    name = sp["name"]
    key = f"{where}: [[specimen]] {name!r}"
    extra = set(sp) - set(keys)
    if extra:
        raise CampaignError(f"{key}: unknown keys {sorted(extra)}; expected {list(keys)}")
    props = sp.get("properties", {})
    props_si = _property_table(props, f"{key}.properties")
    units = {k: f"{u:~}" for k, v in props.items() if (u := written_unit(v)) is not None}
    try:
        specimen = Specimen(name=name, properties=as_si(props_si), units=units)
    except CampaignError as e:
        raise CampaignError(f"{key}: {e}") from None
    own = tuple(_free(n, f, key, specimen=name) for n, f in _table(sp, "free", key).items())
    return specimen, own, key


def _specimen(
    sp: Any, j: int, here: Path, where: str
) -> tuple[Specimen, tuple[FreeParameter, ...], list[ScalarData], list[SeriesData]]:
    """A campaign's ``[[specimen]]`` table: its ``Specimen``, its own free parameters and its
    data (series ids prefixed by the specimen's name, ``'S1/drop-1'``)."""
    specimen, own, key = specimen_head(sp, j, where)
    name = specimen.name
    sc = _scalars(sp["scalars"], here, key) if "scalars" in sp else []
    sc = [dataclasses.replace(d, specimen=name) for d in sc]
    series_spec = sp.get("series", [])
    if not isinstance(series_spec, list):
        raise CampaignError(f"{key}: series must be [[specimen.series]] tables")
    se = []
    for i, s in enumerate(series_spec):
        d = _series(s, i, here, key)
        se.append(dataclasses.replace(d, id=f"{name}/{d.id}", specimen=name))
    return specimen, own, sc, se


def _fit_options(opts: dict[str, Any], where: str) -> dict[str, Any]:
    for k, v in opts.items():
        if k not in FIT_KEYS:
            raise CampaignError(
                f"{where}: [fit]: unknown key {k!r}; expected one of {sorted(FIT_KEYS)}"
            )
        ok, expected = FIT_KEYS[k]
        if not ok(v):
            raise CampaignError(f"{where}: [fit].{k}: got {v!r}, expected {expected}")
    return dict(opts)


def model_part(
    spec: dict[str, Any], where: str, here: Path | None = None, *, need_free: bool = True
) -> tuple[Properties, tuple[FreeParameter, ...], SolveOptions]:
    """The model half of a campaign or design file: ``preset``, ``[fixed]`` (the base
    properties), ``[free.NAME]`` (the free parameters; at least one when ``need_free``) and
    ``[model]`` (the solve options, default ``FIT_OPTIONS``). Raises ``CampaignError``
    naming ``where`` and the key."""
    if spec.get("preset", "paper-1970") != "paper-1970":
        raise CampaignError(f"{where}: preset: got {spec['preset']!r}, expected 'paper-1970'")
    fixed = _table(spec, "fixed", where)
    for k, v in fixed.items():
        if k not in PROPERTY_FIELDS:
            raise CampaignError(
                f"{where}: [fixed]: unknown property {k!r}; expected one of "
                f"{sorted(PROPERTY_FIELDS)}"
            )
        _quantity(k, v, f"{where}: [fixed].{k}")
    try:
        base = Properties.paper_1970(**fixed)
    except SpinejaxInputError as e:
        raise CampaignError(f"{where}: [fixed]: {e}") from None
    free_spec = _table(spec, "free", where)
    if not free_spec and need_free:
        raise CampaignError(f"{where}: no [free.NAME] parameters")
    free = tuple(_free(name, f, where) for name, f in free_spec.items())
    options = SolveOptions.from_table(
        _table(spec, "model", where),
        where=f"{where}: model",
        base=FIT_OPTIONS,
        error=CampaignError,
        here=here,
    )
    return base, free, options


def load_campaign(path: str | Path) -> Campaign:
    """Read a campaign TOML (see fit/README.md): returns a ``Campaign`` (problem, fit
    options, the parsed file), which unpacks as ``problem, opts, spec`` so that
    ``fit(problem, **opts)`` runs it. Raises ``CampaignError`` naming the file and key."""
    path = Path(path)
    where = f"campaign {_quote(path)}"
    if not path.is_file():
        raise CampaignError(f"{where} does not exist")
    try:
        spec = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise CampaignError(f"{where}: not valid TOML ({e})") from None
    except UnicodeDecodeError:
        raise CampaignError(f"{where}: not a text file") from None
    here = path.parent
    unknown = set(spec) - set(SECTIONS)
    if unknown:
        raise CampaignError(
            f"{where}: unknown sections {sorted(unknown)}; expected {', '.join(SECTIONS)}"
        )
    specimen_spec = spec.get("specimen", [])
    if not isinstance(specimen_spec, list):
        raise CampaignError(f"{where}: specimen must be [[specimen]] tables")
    if specimen_spec and ("scalars" in spec or spec.get("series")):
        raise CampaignError(
            f"{where}: data at the campaign level ([scalars] or [[series]]) beside "
            "[[specimen]] tables: put each datum in its specimen's table"
        )
    base, free, options = model_part(spec, where, here, need_free=not specimen_spec)
    scalars = _scalars(spec["scalars"], here, where) if "scalars" in spec else []
    series_spec = spec.get("series", [])
    if not isinstance(series_spec, list):
        raise CampaignError(f"{where}: series must be [[series]] tables")
    series = [_series(s, j, here, where) for j, s in enumerate(series_spec)]
    specimens = []
    for j, sp in enumerate(specimen_spec):
        specimen, own, sc, se = _specimen(sp, j, here, where)
        specimens.append(specimen)
        free += own
        scalars += sc
        series += se
    opts = _fit_options(_table(spec, "fit", where), where)
    try:
        problem = Problem(
            base=base,
            free=tuple(free),
            scalars=tuple(scalars),
            series=tuple(series),
            options=options,
            name=str(spec.get("name", path.stem)),
            specimens=tuple(specimens),
        )
    except CampaignError as e:
        raise CampaignError(f"{where}: {e}") from None
    return Campaign(problem, opts, spec)
