"""``spinejax paper``: the paper's Figs. 2-4 and the numbers docs/paper_comparison.md quotes."""

from __future__ import annotations

import argparse
import sys

from .._report import run_paper
from .common import add_solve_options, solve_options

NAME = "paper"
SOLVE_FLAGS = ("n_axial", "n_bending", "rtol")

EPILOG = """\
The paper's case as its figures show it: constant 10 G and 20 G, 40 ms, pinned ends, the
curved column and the straight one (Y0 = 0). Writes fig2_midspan_deflection.png,
fig3_axial_force.png, fig4_fibre_stress.png, the four time series and paper_summary.json
(the numbers docs/paper_comparison.md quotes).

examples:
  spinejax paper
  spinejax paper --out paper-si --units si
"""


def add_parser(sub) -> None:
    pap = sub.add_parser(
        NAME,
        help="reproduce the paper's Figs. 2-4 and write paper_summary.json",
        description="Reproduce the 1970 paper's Figs. 2-4 with this model.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    pap.add_argument(
        "--out",
        default="spinejax-paper",
        metavar="DIR",
        help="output folder (default: %(default)s)",
    )
    pap.add_argument(
        "--units",
        choices=("si", "imperial"),
        default="imperial",
        help="units of the figures and files (default: %(default)s)",
    )
    add_solve_options(pap, SOLVE_FLAGS)


def run(args) -> int:
    run_paper(
        args.out,
        options=solve_options(args, SOLVE_FLAGS),
        units=args.units,
        echo=sys.stdout,
    )
    return 0
