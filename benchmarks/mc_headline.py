"""The Monte Carlo headline of docs/uncertainty.md: the paper's 20 G case under the shipped
uncertainty specs, as ``spinejax mc`` and ``spinejax sensitivity`` run them.

    python benchmarks/mc_headline.py [--out benchmarks/results] [--n 1024] [--sobol-n 512]

Runs ``spinejax.run_mc`` on uq/paper_20g.toml (the peaks over the whole 40 ms) and
uq/paper_20g_valid.toml (the peaks while inside the theory) with ``--n`` samples, seed 1,
chunks of 512, in memory, and Sobol indices (``run_sensitivity``, method 'sobol', ``--sobol-n``
base samples, seed 1) of uq/paper_20g.toml's outputs; writes the summaries (summary.json's
and sensitivity.json's contents) into ``mc_headline.json`` with the machine and the commit,
from which ``docs/tables.py`` writes the tables.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import spinejax as sj

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from bench import machine, script_parser, write_results  # noqa: E402

SPECS = ("paper_20g", "paper_20g_valid")


def main(argv: list[str] | None = None) -> None:
    ap = script_parser(__doc__ or "")
    ap.add_argument("--n", type=int, default=1024)
    ap.add_argument("--sobol-n", type=int, default=512)
    args = ap.parse_args(argv)
    runs, seconds = {}, {}
    for name in SPECS:
        t0 = time.perf_counter()
        spec = sj.load_spec(ROOT / "uq" / f"{name}.toml")
        res = sj.run_mc(spec, args.n, seed=1, chunk=512, progress=False, figures=False)
        assert res is not None
        runs[name] = res.summary.to_json()
        seconds[name] = time.perf_counter() - t0
        print(f"{name}: {seconds[name]:.1f} s", flush=True)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        spec = sj.load_spec(ROOT / "uq" / "paper_20g.toml")
        sens = sj.run_sensitivity(
            spec,
            Path(tmp) / "sobol",
            method="sobol",
            n=args.sobol_n,
            seed=1,
            chunk=512,
            progress=False,
            figures=False,
        )
    seconds["sobol"] = time.perf_counter() - t0
    print(f"sobol: {seconds['sobol']:.1f} s", flush=True)
    write_results(
        args.out,
        "mc_headline.json",
        dict(
            machine=machine(),
            n=args.n,
            sobol_n=args.sobol_n,
            seconds=seconds,
            mc=runs,
            sobol=sens.to_json(),
        ),
    )


if __name__ == "__main__":
    main()
