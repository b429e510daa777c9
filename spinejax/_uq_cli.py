"""``spinejax mc`` and ``spinejax sensitivity``: uncertainty propagation and sensitivity
analysis of an uncertainty spec (TOML; see docs/uncertainty.md and the specs in uq/).

Bad input (the spec, the options) raises ValueError: one line, exit status 2. Output problems
raise spinejax._report.OutputError: exit status 1.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

_SPEC_HELP = """\
the spec (TOML; docs/uncertainty.md has the schema, uq/ the shipped specs):
  outputs = ["peak_stress_total", "bending_share", "peak_base_force", ...]
  [model]       t_end = "40 ms", n_axial, n_bending, supports, rtol, peak_window = "full"|"valid"
  [forcing]     pulse = "constant" | "half-sine:MS" | ...;  gz = 20 or a distribution;
                duration = a distribution (pulses that end)
  [properties]  NAME = "VALUE UNIT" (fixed) or a distribution, e.g.
                E  = {dist = "lognormal", median = "10000 psi", gsd = 1.3}
                Y0 = {dist = "truncnormal", mean = "2 in", sd = "0.3 in",
                      low = "1.4 in", high = "2.6 in"}
                L  = {dist = "uniform", low = "17 in", high = "19 in"}
                M  = {dist = "triangular", low = "0.045 lbf*s**2/in", mode = "0.055 lbf*s**2/in",
                      high = "0.065 lbf*s**2/in"}
  [correlation] names = ["E", "A"], matrix = [[1, 0.4], [0.4, 1]]   (Gaussian copula)
  [failure]     output = "peak_stress_total", strength = "1000 psi" or a distribution
"""

_MC_EPILOG = (
    _SPEC_HELP
    + """
output (--out DIR; written chunk by chunk, so an interrupted run resumes with --resume):
  manifest.json          the run's settings and the finished chunks
  chunks/chunk-*.parquet the samples of each chunk (inputs, outputs, ok, validity)
  samples.parquet        every sample (pandas.read_parquet), when the run is complete
  summary.json           mean, std, quantiles with Monte Carlo errors, exceedance probability
                         (Wilson interval), counts of failed and invalid samples
  histograms.png, ecdf.png, scatter.png

devices: the samples are sharded over every device JAX sees: the GPUs, or on a CPU one XLA
device per core (the CLI sets XLA_FLAGS=--xla_force_host_platform_device_count=<cores> unless
XLA_FLAGS already names a count), each solving its samples one at a time; --distributed
joins a multi-host run (jax.distributed.initialize; every host runs the same command,
process 0 writes).

examples:
  spinejax mc uq/paper_20g.toml --n 2000 --out mc20
  spinejax mc uq/paper_20g.toml --n 4096 --sobol --out mc20q --chunk 512
  spinejax mc uq/paper_20g.toml --n 2000 --out mc20 --resume     # after an interruption

exit status: 0 success, 2 bad input, 1 the run failed, 130 interrupted (resume with --resume).
"""
)

_SENS_EPILOG = (
    """\
methods:
  local   d ln(output)/d ln(input) at the nominal point (uncertain inputs at their medians),
          forward-mode AD through the solve; numbers and time histories (one solve)
  sobol   first-order and total Sobol indices (Saltelli sampling, Jansen estimators,
          bootstrap CIs); N (d + 2) solves, --n N base samples (default 256, a power of 2)
  morris  Morris screening (SALib), --n trajectories (default 20); (d + 1) solves each
  sobol and morris need independent inputs (no [correlation]).

output (--out DIR): sensitivity.json, sensitivity.png, and local_timeseries.csv/.png (local)
or the evaluated samples (sobol_samples.parquet, morris_samples.parquet).

"""
    + _SPEC_HELP
    + """
examples:
  spinejax sensitivity uq/paper_20g.toml --out sens-local
  spinejax sensitivity uq/paper_20g.toml --method sobol --n 512 --out sens-sobol
  spinejax sensitivity uq/paper_20g.toml --method morris --n 30 --out sens-morris

exit status: 0 success, 2 bad input, 1 the run failed.
"""
)


def _at_least(lo: int, what: str):
    def conv(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v

    return conv


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return v


def _common(p) -> None:
    p.add_argument("spec", metavar="SPEC.toml", help="the uncertainty spec")
    p.add_argument("--seed", type=_seed, default=0, metavar="S",
                   help="random seed (default: %(default)s); the same seed gives the same samples")
    p.add_argument("--chunk", type=_at_least(1, "a positive integer"), default=256, metavar="C",
                   help="samples per evaluation chunk (default: %(default)s; padded to a "
                   "multiple of the device count)")
    p.add_argument("--units", choices=("imperial", "si"), default=None,
                   help="units of the summary and figures (default: the spec's, else imperial)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    g = p.add_argument_group("multi-host (jax.distributed)")
    g.add_argument("--distributed", action="store_true",
                   help="call jax.distributed.initialize() first (auto-detects SLURM, Open MPI, "
                   "...; or give the three options below)")
    g.add_argument("--coordinator", metavar="HOST:PORT", default=None,
                   help="address of process 0")
    g.add_argument("--num-processes", type=_at_least(1, "a positive integer"), default=None,
                   metavar="N")
    g.add_argument("--process-id", type=_at_least(0, "a non-negative integer"), default=None,
                   metavar="I")


def add_parsers(sub) -> None:
    mc = sub.add_parser(
        "mc",
        help="Monte Carlo propagation of an uncertainty spec (chunked, resumable, sharded)",
        description=(
            "Sample the spec's uncertain inputs (seeded; --sobol for scrambled Sobol points),\n"
            "solve every sample (vmapped, sharded over the devices, in chunks streamed to\n"
            "DIR), and summarize the outputs: statistics with Monte Carlo errors, the\n"
            "exceedance probability of the failure criterion, and figures."
        ),
        epilog=_MC_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _common(mc)
    mc.add_argument("--n", type=_at_least(2, "at least 2 samples"), default=1000, metavar="N",
                    help="number of samples (default: %(default)s)")
    mc.add_argument("--out", default="spinejax-mc", metavar="DIR",
                    help="run folder (default: %(default)s)")
    mc.add_argument("--sobol", action="store_true",
                    help="scrambled Sobol quasi-random points (scipy.stats.qmc; N a power of 2)")
    mc.add_argument("--resume", action="store_true",
                    help="continue the run in DIR (same spec, --n, --seed, --sobol, --chunk)")

    se = sub.add_parser(
        "sensitivity",
        help="local (AD), Sobol or Morris sensitivities of an uncertainty spec",
        description=(
            "Sensitivity of the spec's outputs to its inputs: local normalized derivatives\n"
            "at the nominal point (forward-mode AD), global Sobol indices with bootstrap\n"
            "confidence intervals, or Morris screening."
        ),
        epilog=_SENS_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _common(se)
    se.add_argument("--out", default="spinejax-sensitivity", metavar="DIR",
                    help="output folder (default: %(default)s)")
    se.add_argument("--method", choices=("local", "sobol", "morris"), default="local",
                    help="analysis (default: %(default)s)")
    se.add_argument("--n", type=_at_least(2, "at least 2"), default=None, metavar="N",
                    help="sobol: base samples (default 256); morris: trajectories (default 20)")
    se.add_argument("--bootstrap", type=_at_least(0, "a non-negative integer"), default=1000,
                    metavar="B", help="bootstrap resamples of the CIs (default: %(default)s)")


def _init_distributed(args) -> None:
    if not args.distributed:
        if any(v is not None for v in (args.coordinator, args.num_processes, args.process_id)):
            raise ValueError("--coordinator, --num-processes and --process-id need --distributed")
        return
    import jax

    kw = {}
    if args.coordinator is not None:
        kw["coordinator_address"] = args.coordinator
    if args.num_processes is not None:
        kw["num_processes"] = args.num_processes
    if args.process_id is not None:
        kw["process_id"] = args.process_id
    try:
        jax.distributed.initialize(**kw)
    except (RuntimeError, ValueError) as e:
        raise ValueError(f"--distributed: jax.distributed.initialize() failed ({e})") from None


def run(args) -> int:
    from ._uq import load_spec

    _init_distributed(args)
    spec = load_spec(args.spec)
    if args.units is not None:
        spec = dataclasses.replace(spec, units=args.units)
    import jax

    lead = jax.process_index() == 0
    progress = not args.quiet and lead
    if args.command == "mc":
        from ._uq import run_mc

        try:
            run_mc(spec, args.n, args.out, seed=args.seed, sobol=args.sobol, chunk=args.chunk,
                   resume=args.resume, progress=progress, figures=not args.no_figures,
                   echo=sys.stdout if lead else None)
        except KeyboardInterrupt:
            print(f"spinejax mc: error: interrupted; the finished chunks are kept in "
                  f"{args.out!r}: rerun with --resume to continue", file=sys.stderr)
            return 130
        return 0
    if args.command == "sensitivity":
        from ._sensitivity import run_sensitivity

        run_sensitivity(spec, args.out, method=args.method, n=args.n, seed=args.seed,
                        n_boot=args.bootstrap, chunk=args.chunk, progress=progress,
                        figures=not args.no_figures, echo=sys.stdout if lead else None)
        return 0
    raise ValueError(f"unknown command {args.command!r}")
