"""``spinejax paper``: the paper's Figs. 2-4 and the numbers docs/paper_comparison.md quotes."""

from __future__ import annotations

import sys

from .._report import run_paper
from .common import EXIT_STATUS, add_command, add_out, add_solve_options, add_units, solve_options

NAME = "paper"
SOLVE_FLAGS = ("n_axial", "n_bending", "rtol")

EPILOG = (
    """\
The paper's case as its figures show it: constant 10 G and 20 G, 40 ms, pinned ends, the
curved column and the straight one (Y0 = 0). Writes fig2_midspan_deflection.png,
fig3_axial_force.png, fig4_fibre_stress.png, the four time series and paper_summary.json
(the numbers docs/paper_comparison.md quotes).

examples:
  spinejax paper
  spinejax paper --out paper-si --units si
  spinejax paper --n-axial 16 --n-bending 16     # a quicker, coarser check

"""
    + EXIT_STATUS
)


def add_parser(sub) -> None:
    pap = add_command(
        sub,
        NAME,
        "reproduce the paper's Figs. 2-4 and write paper_summary.json",
        "Reproduce the 1970 paper's Figs. 2-4 with this model.",
        EPILOG,
    )
    add_out(pap, "spinejax-paper")
    add_units(pap, help="units of the figures and files (default: %(default)s)")
    add_solve_options(pap, SOLVE_FLAGS)


def run(args) -> int:
    run_paper(
        args.out,
        options=solve_options(args, SOLVE_FLAGS),
        units=args.units,
        echo=sys.stdout,
    )
    return 0
