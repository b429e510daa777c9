"""Per-sample against shared stepping in ``simulate_batch`` (issue 13: the batch as one
system), on the paper's 20 G, 40 ms case at the defaults (32 axial / 32 bending modes,
Dopri8, rtol 1e-8, float64, 41 saved points).

    python benchmarks/stepping.py [--quick] [--out benchmarks/results]

For batches of 1, 100 and 1,000 (``--quick``: 1 and 100) with E, lam_bar and Y0 varying by
U(0.8, 1.2) (every axial matrix per sample) and with only E and Y0 varying (lam_bar and L
shared: every quadrature matrix one matrix), the throughput of ``stepping='per-sample'``
(the CPU default: one sample at a time) and ``stepping='shared'``, each compiled ahead of
the timed run, both in this run; then the same with one XLA device per core (the batch
sharded over the cores, what ``spinejax mc`` sets up). Writes stepping.json to --out.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import jax
import numpy as np

import spinejax as sj

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench import _per_core_devices, batch_of, machine, script_parser, write_results  # noqa: E402


def main() -> None:
    ap = script_parser(__doc__ or "")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    p, pulse = sj.Properties.paper_1970(), sj.constant(20)
    rows = []
    for n in (1, 100) if args.quick else (1, 100, 1000):
        for shared_lam in (False, True):
            b = batch_of(p, n, shared=shared_lam)
            rate = {}
            for stepping in ("per-sample", "shared"):
                run = (
                    jax.jit(
                        lambda b, s=stepping: sj.simulate_batch(b, pulse, stepping=s, n_save=41)
                    )
                    .lower(b)
                    .compile()
                )
                jax.block_until_ready(run(b).ok)
                t0 = time.perf_counter()
                r = run(b)
                jax.block_until_ready(r.ok)
                rate[stepping] = n / (time.perf_counter() - t0)
                assert bool(np.all(np.asarray(r.ok)))
            rows.append(
                dict(
                    batch=n,
                    lam_bar_shared=shared_lam,
                    per_sample_samples_per_s=rate["per-sample"],
                    shared_samples_per_s=rate["shared"],
                    ratio=rate["shared"] / rate["per-sample"],
                    auto=sj.default_stepping(b),
                )
            )
            print(
                f"batch {n:5d}, lam_bar {'shared' if shared_lam else 'varies'}: per-sample "
                f"{rate['per-sample']:6.1f}/s, shared {rate['shared']:6.1f}/s "
                f"({rate['shared'] / rate['per-sample']:.2f}x); auto = {rows[-1]['auto']}",
                flush=True,
            )
    n = 200 if args.quick else 1000
    per_core = {
        f"lam_bar_{'shared' if sh else 'varies'}_{st}": _per_core_devices(n, sh, st)
        for sh in (False, True)
        for st in ("per-sample", "shared")
    }
    for k, v in per_core.items():
        print(f"one device per core ({v['devices']}), {n} samples, {k}: {v['samples_per_s']:.1f}/s")
    write_results(
        args.out,
        "stepping.json",
        dict(machine=machine(), jax=jax.__version__, rows=rows, per_core_devices=per_core),
    )


if __name__ == "__main__":
    main()
