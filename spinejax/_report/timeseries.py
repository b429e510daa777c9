"""``timeseries.csv`` (and ``timeseries.mat``): every output channel of a run, one row per
saved time."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from .._misc import write_mat_file
from .._outputs.response import Response


def write_timeseries(path: str | Path, resp: Response, units: str = "imperial") -> None:
    """Write ``resp.columns(units)`` (``t_ms`` then every channel, the unit in the column
    name), ``valid`` (0/1: in the theory, ``Response.valid``: within the validity limits
    at this and every earlier time, the one definition the summary, the figures, Monte
    Carlo and the fits use) and ``within_limits`` (0/1: within the limits at this time
    alone, ``Response.within_limits``; not validity) as CSV at full float precision
    (``repr``, so reading it back gives the same floats)."""
    cols = validity_columns(resp, resp.columns(units), int)
    names = list(cols)
    rows = zip(*(np.asarray(cols[n]).tolist() for n in names))
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in rows:
            w.writerow([repr(v) if isinstance(v, float) else v for v in row])


def validity_columns(resp: Response, cols: dict[str, Any], dtype) -> dict[str, Any]:
    """``cols`` with the ``valid`` and ``within_limits`` columns added (``write_timeseries``)."""
    cols["valid"] = np.asarray(resp.valid).astype(dtype)
    cols["within_limits"] = np.asarray(resp.within_limits).astype(dtype)
    return cols


def read_timeseries(path: str | Path) -> dict[str, np.ndarray]:
    """Read a ``timeseries.csv`` back: column name -> float array of shape (T,)."""
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        header = next(r)
        data = np.asarray([[float(v) for v in row] for row in r], dtype=float)
    return {h: data[:, i] for i, h in enumerate(header)}


def write_mat(path: str | Path, resp: Response, units: str, summary: dict[str, Any]) -> None:
    """Write ``timeseries.mat`` (MATLAB): every column of timeseries.csv as a variable of
    the same name (shape (T, 1)), and ``summary``, a struct of the summary's numeric
    scalars (``write_mat_file``)."""
    cols = validity_columns(resp, resp.columns(units), float)
    write_mat_file(path, {k: np.asarray(v, dtype=float)[:, None] for k, v in cols.items()}, summary)
