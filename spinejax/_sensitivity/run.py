"""``run_sensitivity``: one method into a staged output folder, and its terminal table."""

from __future__ import annotations

import csv
import dataclasses
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import OptionError
from .._misc import staged_output, write_json
from .._outputs.response import CHANNELS
from .._units import UNIT_SYSTEMS
from .._uq import Engine, Spec
from .common import require_independent
from .local import LocalSensitivity, local_sensitivity
from .morris import MorrisResult, morris_analysis
from .plots import plot_global, plot_local, plot_local_series
from .sobol import SobolResult, sobol_analysis

METHODS = ("local", "sobol", "morris")
SENSITIVITY_FILES = {
    "sensitivity.json",
    "sensitivity.png",
    "local_timeseries.csv",
    "local_timeseries.png",
    "sobol_samples.parquet",
    "morris_samples.parquet",
}

SensitivityResult = LocalSensitivity | SobolResult | MorrisResult

#: The global methods: name -> (analysis, default ``n``: Sobol base samples, Morris
#: trajectories).
GLOBAL_METHODS: dict[str, tuple[Callable[..., SobolResult | MorrisResult], int]] = {
    "sobol": (sobol_analysis, 256),
    "morris": (morris_analysis, 20),
}


def _write_local(spec: Spec, res: LocalSensitivity, folder: Path, figures: bool) -> None:
    header = ["t_ms"]
    cols = [res.t * 1e3]
    for c in res.channels:
        # the column names of spinejax simulate's timeseries.csv (Response.columns)
        suffix, scale = UNIT_SYSTEMS[spec.units].get(CHANNELS[c][0], ("", 1.0))
        header.append(f"{c}_{suffix}" if suffix else c)
        cols.append(res.series[c] * scale)
        for j, n in enumerate(res.inputs):
            header.append(f"S_{c}__{n}")
            cols.append(res.series_sensitivity[c][:, j])
    with open(folder / "local_timeseries.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in zip(*(np.asarray(c).tolist() for c in cols)):
            w.writerow([repr(float(v)) for v in row])
    if figures:
        plot_local(spec, res, folder / "sensitivity.png")
        plot_local_series(spec, res, folder / "local_timeseries.png")


def run_sensitivity(
    spec: Spec,
    out_dir: str | Path,
    *,
    method: str = "local",
    n: int | None = None,
    seed: int = 0,
    n_boot: int = 1000,
    chunk: int = 256,
    progress: bool = True,
    echo=None,
    figures: bool = True,
) -> SensitivityResult:
    """``spinejax sensitivity``: run one ``method`` ('local', 'sobol' with ``n`` base
    samples (default 256), 'morris' with ``n`` trajectories (default 20)) and write its
    folder (sensitivity.json, sensitivity.png, and local_timeseries.csv/.png or the
    evaluated samples), complete or not at all; prints ``format_sensitivity`` to ``echo``
    when given. Returns the typed result, its ``run`` filled (devices, seconds, spec,
    model)."""
    if method not in METHODS:
        raise OptionError(f"--method: got {method!r}, expected one of {', '.join(METHODS)}")
    if not (isinstance(chunk, int) and chunk >= 1):
        raise OptionError(f"--chunk: got {chunk!r}, expected a positive integer")
    if method != "local":
        require_independent(spec, method)
    t0 = time.time()
    res: SensitivityResult
    with staged_output(out_dir, SENSITIVITY_FILES) as tmp:
        run: dict = {}
        if method == "local":
            res = local_sensitivity(spec)
            _write_local(spec, res, tmp, figures)
        else:
            engine = Engine(spec.model)
            analysis, default_n = GLOBAL_METHODS[method]
            res = analysis(
                spec,
                default_n if n is None else n,
                seed=seed,
                n_boot=n_boot,
                chunk=chunk,
                progress=progress,
                engine=engine,
            )
            res.samples.to_parquet(tmp / f"{method}_samples.parquet", index=False)
            run["devices"] = {"count": engine.ndev, "platform": engine.devices[0].platform}
            if figures:
                plot_global(spec, res, tmp / "sensitivity.png")
        run["seconds"] = round(time.time() - t0, 3)
        run["spec"] = {"source": spec.source, "title": spec.title, "sha256": spec.digest()}
        run["model"] = spec.model.as_dict()
        res = dataclasses.replace(res, run=run)
        write_json(tmp / "sensitivity.json", res.to_json())
    if echo is not None:
        echo.write(format_sensitivity(res) + "\n")
    return res


def format_sensitivity(res: SensitivityResult) -> str:
    """A short table of a sensitivity result for the terminal."""
    lines = []
    if isinstance(res, LocalSensitivity):
        lines.append("local sensitivities d ln(output)/d ln(input) at the nominal point:")
        for o, e in res.elasticity.items():
            top = res.ranking[o][:5]
            lines.append(f"  {o:<20} " + "  ".join(f"{n} {e[n]:+.3g}" for n in top))
    elif isinstance(res, SobolResult):
        lines.append(
            f"Sobol indices (Jansen), {res.n_base} base samples, {res.evaluations} solves, "
            f"{res.base_rows_dropped_failed} base rows dropped (failed solves):"
        )
        lines += _ranked_rows(
            res.outputs, lambda v: v.ranking_by_ST, 4, lambda i: f"S1 {i.S1:.2f} ST {i.ST:.2f}"
        )
        lines += [f"  caveat: {o}: {w}" for o, v in res.outputs.items() for w in v.warnings]
    else:
        lines.append(
            f"Morris screening, {res.trajectories_used} of {res.trajectories} trajectories used:"
        )
        lines += _ranked_rows(
            res.outputs, lambda v: v.ranking_by_mu_star, 5, lambda i: f"{i.mu_star_relative:.2f}"
        )
    lines += [f"  caveat: {c}" for c in res.caveats]
    return "\n".join(lines)


def _ranked_rows(
    outputs: Mapping[str, Any],
    ranking: Callable[[Any], list[str] | None],
    top: int,
    cell: Callable[[Any], str],
) -> list[str]:
    """The lines of a global method's table, one an output: its first ``top`` inputs by
    ``ranking(output)``, each as ``NAME cell(index)``, or the output's note where its
    indices are undefined."""
    rows = []
    for o, v in outputs.items():
        if v.indices is None:
            rows.append(f"  {o:<20} {v.note or ''}")
            continue
        ranked = (ranking(v) or [])[:top]
        rows.append(f"  {o:<20} " + "  ".join(f"{n} {cell(v.indices[n])}" for n in ranked))
    return rows
