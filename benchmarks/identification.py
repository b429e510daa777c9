"""The identification table of docs/identification.md: every shipped campaign fitted as
``spinejax fit fit/NAME.toml`` fits it.

    python benchmarks/identification.py [--out benchmarks/results]

Fits fit/literature_soft.toml, literature_stiff.toml, literature_both.toml,
non_identifiable.toml and synthetic_drop.toml with the campaign's own settings (its
``[fit]`` table: starts, profiles) and writes each ``result.json`` document into
``identification.json``, with the truth of the synthetic drop test
(data/synthetic_drop_truth.json), the machine and the commit; ``docs/tables.py`` writes the
table from it.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import spinejax as sj

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from bench import machine, script_parser, write_results  # noqa: E402

CAMPAIGNS = (
    "literature_soft",
    "literature_stiff",
    "literature_both",
    "non_identifiable",
    "synthetic_drop",
)


def main(argv: list[str] | None = None) -> None:
    args = script_parser(__doc__ or "").parse_args(argv)
    results = {}
    for name in CAMPAIGNS:
        t0 = time.perf_counter()
        problem, opts, _ = sj.load_campaign(ROOT / "fit" / f"{name}.toml")
        results[name] = sj.fit(problem, **opts).to_json()
        print(f"{name}: {time.perf_counter() - t0:.1f} s", flush=True)
    truth = json.loads((ROOT / "data" / "synthetic_drop_truth.json").read_text())
    write_results(
        args.out,
        "identification.json",
        dict(machine=machine(), results=results, synthetic_drop_truth=truth["truth_si"]),
    )


if __name__ == "__main__":
    main()
