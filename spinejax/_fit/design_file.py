"""The design file (TOML): a campaign's preset, [fixed], [model] and [free.NAME] tables with
[design] and [[candidate]] tables, read into a ``Design`` (see fit/README.md, *Experiment
design*). Every problem is a ``CampaignError`` naming the file and the key."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import CampaignError, SpinejaxInputError
from .._inputs.pulses import parse_pulse
from .._misc import read_toml
from .._observables import OBSERVABLES
from .._outputs.response import CHANNELS
from .._units import from_text, ureg
from .campaign import _table, model_part, specimen_head
from .candidate import _SIGMA_KIND, Candidate
from .data_files import _quote
from .design import Design

DESIGN_KEYS = ("target_relative_se", "search", "use_priors")
CANDIDATE_KEYS = (
    "id",
    "kind",
    "observable",
    "channel",
    "pulse",
    "gz",
    "window",
    "rate",
    "sigma",
    "specimen",
)
SECTIONS = (
    "name",
    "description",
    "preset",
    "fixed",
    "model",
    "free",
    "specimen",
    "design",
    "candidate",
)


def _channel_sigma(channel: str, value: Any, field: str) -> float:
    """A channel's sigma as written, in SI: the one unit rule (``from_text``), in the
    channel's unit kind ('N*m' for a moment or an energy)."""
    kind = CHANNELS[channel][0]
    if kind not in ("moment", "energy"):
        return from_text(value, field, _SIGMA_KIND.get(kind, kind))
    if not isinstance(value, str) or not value.strip() or value.strip()[-1].isdigit():
        from_text(value, field, "force")  # refuses the bare number with the usual message
    try:
        return float(ureg(value).to("N*m").magnitude)
    except Exception:
        raise CampaignError(f'{field}: got {value!r}, expected a moment, e.g. "3 lbf*in"') from None


def _time(value: Any, field: str) -> float:
    return from_text(value, field, "time")


def _candidate(c: Any, j: int, here: Path, where: str) -> Candidate:
    key = f"{where}: [[candidate]] {j + 1}"
    if not isinstance(c, dict):
        raise CampaignError(f"{key}: expected a table")
    extra = set(c) - set(CANDIDATE_KEYS)
    if extra:
        raise CampaignError(f"{key}: unknown keys {sorted(extra)}; expected {list(CANDIDATE_KEYS)}")
    for need in ("id", "kind", "sigma"):
        if need not in c:
            raise CampaignError(f"{key}: missing {need!r}")
    specimen = c.get("specimen", "")
    if not isinstance(specimen, str):
        raise CampaignError(f"{key}.specimen: got {specimen!r}, expected a specimen's name")
    cid = c["id"]
    if not isinstance(cid, str) or not cid:
        raise CampaignError(f"{key}.id: got {cid!r}, expected a name")
    key = f"{key} ({cid!r})"
    kind = c["kind"]
    if kind not in ("scalar", "series"):
        raise CampaignError(f"{key}.kind: got {kind!r}, expected 'scalar' or 'series'")
    need, other = ("observable", "channel") if kind == "scalar" else ("channel", "observable")
    if need not in c or other in c:
        raise CampaignError(f"{key}: a {kind} candidate takes {need!r}, not {other!r}")
    sigma = c["sigma"]
    shown = str(sigma) if isinstance(sigma, str) else ""
    try:
        if kind == "scalar":
            obs = c["observable"]
            if obs not in OBSERVABLES:
                raise CampaignError(
                    f"{key}.observable: got {obs!r}, expected one of {sorted(OBSERVABLES)}"
                )
            for k in ("pulse", "gz", "window", "rate"):
                if k in c:
                    raise CampaignError(f"{key}.{k}: a scalar candidate has no {k}")
            s = from_text(sigma, f"{key}.sigma", OBSERVABLES[obs][0])
            if not s > 0:
                raise CampaignError(f"{key}.sigma: got {sigma!r}, expected a positive value")
            return Candidate(
                id=cid, sigma=np.float64(s), observable=obs, sigma_text=shown, specimen=specimen
            )
        ch = c["channel"]
        if ch not in CHANNELS:
            raise CampaignError(f"{key}.channel: got {ch!r}, expected one of {sorted(CHANNELS)}")
        for k in ("pulse", "window", "rate"):
            if k not in c:
                raise CampaignError(f"{key}: missing {k!r}")
        s = _channel_sigma(ch, sigma, f"{key}.sigma")
        if not (math.isfinite(s) and s > 0):
            raise CampaignError(f"{key}.sigma: got {sigma!r}, expected a positive value")
        win = c["window"]
        if not isinstance(win, list) or len(win) != 2:
            raise CampaignError(
                f'{key}.window: got {win!r}, expected [start, end] with units, e.g. ["0 ms", '
                '"30 ms"]'
            )
        window = (_time(win[0], f"{key}.window[0]"), _time(win[1], f"{key}.window[1]"))
        if not 0 <= window[0] < window[1]:
            raise CampaignError(f"{key}.window: got {win!r}, expected 0 <= start < end")
        rate = from_text(c["rate"], f"{key}.rate", "frequency")
        if not (math.isfinite(rate) and rate > 0):
            raise CampaignError(f"{key}.rate: got {c['rate']!r}, expected a positive rate")
        gz = c.get("gz")
        if gz is not None and (isinstance(gz, bool) or not isinstance(gz, int | float) or gz <= 0):
            raise CampaignError(f"{key}.gz: got {gz!r}, expected the pulse's peak in G (> 0)")
        spec = c["pulse"]
        if not isinstance(spec, str):
            raise CampaignError(f"{key}.pulse: got {spec!r}, expected a pulse spec or a CSV path")
        if spec.lower().endswith(".csv"):
            spec = str(here / spec)
        elif gz is None:
            raise CampaignError(f"{key}: missing 'gz', the peak of the {spec!r} pulse in G")
        try:
            pulse = parse_pulse(spec, None if gz is None else float(gz))
        except (SpinejaxInputError, OSError, ValueError) as e:
            raise CampaignError(f"{key}.pulse: {e}") from None
        return Candidate(
            id=cid,
            sigma=np.float64(s),  # SI (the unit rule: arrays are SI)
            channel=ch,
            pulse=pulse,
            window=(np.float64(window[0]), np.float64(window[1])),
            rate=np.float64(rate),
            sigma_text=shown,
            specimen=specimen,
        )
    except CampaignError:
        raise
    except SpinejaxInputError as e:
        raise CampaignError(str(e)) from None


def load_design(path: str | Path) -> Design:
    """Read a design TOML (see fit/README.md, *Experiment design*): a campaign's
    ``preset``, ``[fixed]``, ``[model]`` and ``[free.X]`` (the nominal point: each
    ``start``) with ``[design]`` (``target_relative_se``, ``search``, ``use_priors``) and
    ``[[candidate]]`` tables. Raises ``CampaignError`` naming the file and the key."""
    path = Path(path)
    where = f"design {_quote(path)}"
    spec = read_toml(path, where, CampaignError)
    unknown = set(spec) - set(SECTIONS)
    if unknown:
        raise CampaignError(f"{where}: unknown sections {sorted(unknown)}; expected {SECTIONS}")
    specimen_spec = spec.get("specimen", [])
    if not isinstance(specimen_spec, list):
        raise CampaignError(f"{where}: specimen must be [[specimen]] tables")
    base, free, options = model_part(spec, where, need_free=not specimen_spec)
    specimens = []
    for j, sp in enumerate(specimen_spec):
        specimen, own, _ = specimen_head(sp, j, where, ("name", "properties", "free"))
        specimens.append(specimen)
        free += own
    settings = _table(spec, "design", where)
    for k in settings:
        if k not in DESIGN_KEYS:
            raise CampaignError(f"{where}: [design].{k}: unknown key; expected {list(DESIGN_KEYS)}")
    use_priors = settings.get("use_priors", True)
    if not isinstance(use_priors, bool):
        raise CampaignError(
            f"{where}: [design].use_priors: got {use_priors!r}, expected true/false"
        )
    cands = spec.get("candidate", [])
    if not isinstance(cands, list) or not cands:
        raise CampaignError(f"{where}: expected [[candidate]] tables (at least one)")
    candidates = tuple(_candidate(c, j, path.parent, where) for j, c in enumerate(cands))
    try:
        return Design(
            base=base,
            free=free,
            candidates=candidates,
            options=options,
            target_relative_se=settings.get("target_relative_se", 0.05),
            search=settings.get("search", "auto"),
            use_priors=use_priors,
            name=str(spec.get("name", path.stem)),
            specimens=tuple(specimens),
        )
    except CampaignError as e:
        raise CampaignError(f"{where}: [design]: {e}") from None
