"""What the report commands write: the file names an output folder may hold, and the echo
of a finished run to the terminal."""

from __future__ import annotations

import sys
from typing import TextIO

#: Files spinejax simulate and spinejax paper write; an existing --out folder holding only
#: these (a previous run of either) may be replaced.
OUTPUT_FILES = frozenset(
    {
        "timeseries.csv",
        "timeseries.mat",
        "summary.json",
        "response.png",
        "fig2_midspan_deflection.png",
        "fig3_axial_force.png",
        "fig4_fibre_stress.png",
        "paper_summary.json",
        "paper_timeseries_10G_curved.csv",
        "paper_timeseries_10G_straight.csv",
        "paper_timeseries_20G_curved.csv",
        "paper_timeseries_20G_straight.csv",
    }
)


def print_to(stream: TextIO | bool | None, text: str) -> None:
    """Print ``text`` to ``stream`` (True: stdout; None or False: nowhere)."""
    if stream is None or stream is False:
        return
    print(text, file=sys.stdout if stream is True else stream)
