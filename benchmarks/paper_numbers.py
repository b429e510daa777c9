"""The numbers of docs/paper_comparison.md (and of docs/model.md's summary of it): the paper's
case as ``spinejax paper`` runs it, at the defaults and with one bending mode.

    python benchmarks/paper_numbers.py [--out benchmarks/results]

Runs ``spinejax.run_paper`` (constant 10 G and 20 G, 40 ms, pinned ends, curved and straight)
at the model's defaults (32 axial / 32 bending modes, rtol 1e-8) and with one bending mode
(the paper's own approximation), and writes both ``paper_summary.json`` documents into
``paper_numbers.json``, with the machine and the commit; ``docs/tables.py`` writes the
pages' tables from it.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import spinejax as sj

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench import machine, script_parser, write_results  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    args = script_parser(__doc__ or "").parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        default = sj.run_paper(Path(tmp) / "default")
        one_mode = sj.run_paper(Path(tmp) / "one", options=sj.SolveOptions(n_bending=1))
    write_results(
        args.out,
        "paper_numbers.json",
        dict(machine=machine(), default=default, one_bending_mode=one_mode),
    )


if __name__ == "__main__":
    main()
