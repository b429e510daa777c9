"""``summary.csv``: the Monte Carlo statistics of a run as one table (a row per output, then
the exceedance rows), for a spreadsheet or a lab's own scripts."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .statistics import McSummary

#: Columns of summary.csv, in order.
SUMMARY_COLUMNS = (
    "row",
    "name",
    "unit",
    "n",
    "censored",
    "mean",
    "mean_se",
    "sd",
    "sd_se",
    *(f"{q}{s}" for q in ("q01", "q05", "q50", "q95", "q99") for s in ("", "_se")),
    "k",
    "probability",
    "ci_low",
    "ci_high",
    "note",
)


def summary_rows(summary: McSummary) -> list[dict[str, Any]]:
    """The rows of summary.csv: one per output (display unit; mean, sd and the quantiles
    with their Monte Carlo standard errors), then the exceedance probability as reported
    and its lower and upper bounds (censored peaks), each with its Wilson interval."""
    rows: list[dict[str, Any]] = []
    for name, o in summary.outputs.items():
        st = o.stats
        row: dict[str, Any] = {"row": "output", "name": name, "unit": o.unit, "n": st["n"]}
        row["censored"] = o.censored
        if "mean" in st:
            row.update(mean=st["mean"], mean_se=st["mean_se"], sd=st["std"], sd_se=st["std_se"])
            for q, v in st["quantiles"].items():
                row[q], row[f"{q}_se"] = v["value"], v["se"]
        rows.append(row)
    ex = summary.exceedance
    if ex is not None:
        for label, b in (("lower_bound", ex.lower), ("upper_bound", ex.upper)):
            if b is None:
                continue
            rows.append(
                {
                    "row": f"exceedance_{label}",
                    "name": ex.criterion,
                    "n": b["n"],
                    "censored": ex.censored,
                    "k": b["k"],
                    "probability": b["probability"],
                    "ci_low": b["ci"][0],
                    "ci_high": b["ci"][1],
                    "note": b["rule"] + ("; the reported value" if label == "lower_bound" else ""),
                }
            )
    return rows


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.10g}"
    text = str(v)
    return f'"{text}"' if ("," in text or '"' in text) else text


def write_summary_csv(path: Path, summary: McSummary) -> Path:
    """Write ``summary_rows`` to ``path`` (CSV, ``SUMMARY_COLUMNS``); returns the path."""
    lines = [",".join(SUMMARY_COLUMNS)]
    for row in summary_rows(summary):
        lines.append(",".join(_cell(row.get(c)) for c in SUMMARY_COLUMNS))
    path.write_text("\n".join(lines) + "\n")
    return path
