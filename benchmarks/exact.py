"""The exact-kinematics option (``kinematics="exact"``) against the modal model, same run:
warm solve time, step count and compile time of one solve of the paper's 20 G case over
40 ms (401 saves) at 64, 128 (the default) and 256 segments, and the modal default
(32 axial / 32 bending modes). The cost docs/refinements.md (*Exact kinematics*) quotes.

    python benchmarks/exact.py [--out benchmarks/results]

Writes exact.json to --out.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import jax

import spinejax as sj

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench import machine, script_parser, timeit, write_results  # noqa: E402


def row(props, label, **options):
    t0 = time.perf_counter()
    r = sj.simulate(props, sj.constant(20), **options)
    jax.block_until_ready(r.base_force)
    first = time.perf_counter() - t0
    warm = timeit(lambda: sj.simulate(props, sj.constant(20), **options).base_force, repeat=5)
    out = dict(case=label, steps=int(r.num_steps), warm_s=warm, first_call_s=first)
    print(f"{label:28s} {int(r.num_steps):6d} steps  warm {warm:7.3f} s  first call {first:6.1f} s")
    return out


def main() -> None:
    args = script_parser(__doc__).parse_args()
    props = sj.Properties.paper_1970()
    rows = [row(props, "modal 32/32 (default)")]
    for n in (64, 128, 256):
        rows.append(row(props, f"exact, {n} segments", kinematics="exact", n_segments=n))
    base = rows[0]["warm_s"]
    for r in rows:
        r["ratio_to_modal"] = r["warm_s"] / base
    print("ratios to the modal solve:", ", ".join(f"{r['ratio_to_modal']:.1f}" for r in rows))
    write_results(args.out, "exact.json", dict(machine=machine(), rows=rows))


if __name__ == "__main__":
    main()
