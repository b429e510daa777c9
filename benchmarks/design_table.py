"""fit/README.md's experiment-design table: what fixes Ȳ0 when only a wave speed and a
resonance are measured.

    python benchmarks/design_table.py

Runs ``sj.design_experiment`` on ``fit/design_wave_resonance.toml`` (the paper's column,
E, λ̄ and Ȳ0 free) and scores the pair wave_speed + resonance with each time-history
candidate added (``DesignResult.score_set``, as ``spinejax design --set`` does), writing
``benchmarks/results/design_table.json``; ``python docs/tables.py`` writes the table from it.
About a minute on two cores.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench import machine, script_parser, write_results  # noqa: E402

import spinejax as sj  # noqa: E402

PAIR = ("wave_speed", "resonance")


def main() -> None:
    args = script_parser(__doc__ or "").parse_args()
    design = sj.load_design(HERE.parent / "fit" / "design_wave_resonance.toml")
    res = sj.design_experiment(design)
    rows = []
    for c in design.candidates:
        if c.id in PAIR:
            continue
        s = res.score_set((*PAIR, c.id))
        rows.append(dict(added=c.id, describe=c.describe(), **s.to_json()))
        print(c.id, {k: f"{v:.2%}" for k, v in s.relative_se.items()})
    pair = res.score_set(PAIR)
    write_results(
        args.out,
        "design_table.json",
        dict(
            machine=machine(),
            design="fit/design_wave_resonance.toml",
            target=design.target_relative_se,
            pair=pair.to_json(),
            rows=rows,
        ),
    )


if __name__ == "__main__":
    main()
