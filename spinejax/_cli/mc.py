"""``spinejax mc``: Monte Carlo propagation of an uncertainty spec (TOML; see
docs/uncertainty.md and the specs in uq/). Also the flags and setup it shares with
``spinejax sensitivity`` (``add_spec_arguments``, ``prepare``)."""

from __future__ import annotations

import dataclasses
import sys
from typing import Any

import jax

from .._uq import MC_ACCURACY, MC_STEPPINGS, Spec, load_spec, run_mc
from .common import (
    EXIT_STATUS,
    CLIError,
    add_command,
    add_int,
    add_out,
    add_solve_options,
    add_switches,
    add_units,
)

NAME = "mc"

SPEC_HELP = """\
the spec (TOML; docs/uncertainty.md has the schema, uq/ the shipped specs):
  outputs = ["peak_max_stress", "x_peak_max_stress", "peak_stress_total", ...]
  [model]       t_end = "40 ms", n_axial, n_bending, supports, rtol, peak_window = "full"|"valid",
                accuracy = 1e-3, stepping = "per-sample"|"shared"
  [forcing]     pulse = "constant" | "half-sine:MS" | ...;  gz = 20 or a distribution;
                duration = a distribution (pulses that end)
  [properties]  NAME = "VALUE UNIT" (fixed) or a distribution, e.g.
                E  = {dist = "lognormal", median = "10000 psi", gsd = 1.3}
                Y0 = {dist = "truncnormal", mean = "2 in", sd = "0.3 in",
                      low = "1.4 in", high = "2.6 in"}
                L  = {dist = "uniform", low = "17 in", high = "19 in"}
                M  = {dist = "triangular", low = "0.045 lbf*s**2/in", mode = "0.055 lbf*s**2/in",
                      high = "0.065 lbf*s**2/in"}
                Y0 = {dist = "population", fit = "runs/five/result.json", high = "2.6 in"}
                      (the lognormal a specimen campaign's fit estimated; optional low/high)
  [correlation] names = ["E", "A"], matrix = [[1, 0.4], [0.4, 1]]   (Gaussian copula)
  [failure]     output = "peak_max_stress" (the default: the column's largest fibre stress),
                strength = "1000 psi" or a distribution (every dimensional value needs its
                unit; a bare number is refused)
"""

EPILOG = (
    SPEC_HELP
    + """
output (--out DIR; written chunk by chunk, so an interrupted run resumes with --resume):
  manifest.json          the run's settings and the finished chunks
  chunks/chunk-*.parquet the samples of each chunk (inputs, outputs, ok, validity)
  samples.parquet        every sample (pandas.read_parquet), when the run is complete
  summary.json           mean, std, quantiles with Monte Carlo errors, exceedance probability
                         (Wilson interval) with its bounds when peaks are censored, counts
                         of failed, invalid and censored samples
  summary.csv            the same statistics as a table (a row per output, exceedance rows)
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

interrupted (Ctrl-C, or a kill): the chunks already finished stay in DIR and the line says
how many; the same command with --resume continues from there. A run stopped before its
first chunk leaves nothing to resume: the same command starts it afresh, --resume or not.

"""
    + EXIT_STATUS
)


def add_spec_arguments(p) -> None:
    """The flags of ``mc`` and ``sensitivity``: the spec, seed, chunk, units, quiet,
    no-figures and the multi-host options."""
    p.add_argument("spec", metavar="SPEC.toml", help="the uncertainty spec")
    add_int(
        p,
        "--seed",
        0,
        0,
        "S",
        "random seed (default: %(default)s); the same seed gives the same samples",
    )
    add_int(
        p,
        "--chunk",
        1,
        256,
        "C",
        "samples per evaluation chunk (default: %(default)s; padded to a "
        "multiple of the device count)",
    )
    add_units(p, None, "units of the summary and figures (default: the spec's, else imperial)")
    add_solve_options(
        p,
        ("accuracy",),
        chosen_later={
            "accuracy": f"the spec's [model], else {MC_ACCURACY:g}; given, it replaces the "
            "spec's mode counts and tolerances by the measured table's choice"
        },
    )
    p.add_argument(
        "--stepping",
        choices=MC_STEPPINGS,
        default=None,
        help="how each device steps its samples (default: the spec's [model] stepping, else "
        "per-sample): per-sample (each its own adaptive steps; results independent of chunk "
        "and device count) or shared (packs of up to 128 samples as one system: faster on a "
        "CPU, each sample within the tolerance, its last digits depending on its pack-mates; "
        "a pack reaching the step limit fails as a whole). Sensitivity's local method solves "
        "one column and ignores it",
    )
    add_switches(p, {"--quiet": "no progress bar", "--no-figures": "skip the figures"})
    g = p.add_argument_group("multi-host (jax.distributed)")
    g.add_argument(
        "--distributed",
        action="store_true",
        help="call jax.distributed.initialize() first (auto-detects SLURM, Open MPI, "
        "...; or give the three options below)",
    )
    g.add_argument("--coordinator", metavar="HOST:PORT", default=None, help="address of process 0")
    add_int(g, "--num-processes", 1, None, "N")
    add_int(g, "--process-id", 0, None, "I")


def _init_distributed(args) -> None:
    if not args.distributed:
        if any(v is not None for v in (args.coordinator, args.num_processes, args.process_id)):
            raise CLIError("--coordinator, --num-processes and --process-id need --distributed")
        return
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
        raise CLIError(f"--distributed: jax.distributed.initialize() failed ({e})") from None


def prepare(args) -> tuple[Spec, dict[str, Any]]:
    """Join the multi-host run (``--distributed``), read the spec with the ``--units``
    override; returns it and the run's keywords from the shared flags (seed, chunk,
    progress, figures, echo): only the leading process prints."""
    _init_distributed(args)
    spec = load_spec(args.spec)
    if args.units is not None:
        spec = dataclasses.replace(spec, units=args.units)
    if args.accuracy is not None:
        spec = spec.replace_model(accuracy=args.accuracy)
    if args.stepping is not None:
        spec = spec.replace_model(stepping=args.stepping)
    lead = jax.process_index() == 0
    return spec, dict(
        seed=args.seed,
        chunk=args.chunk,
        progress=not args.quiet and lead,
        figures=not args.no_figures,
        echo=sys.stdout if lead else None,
    )


def add_parser(sub) -> None:
    mc = add_command(
        sub,
        NAME,
        "Monte Carlo propagation of an uncertainty spec (chunked, resumable, sharded)",
        (
            "Sample the spec's uncertain inputs (seeded; --sobol for scrambled Sobol points),\n"
            "solve every sample (vmapped, sharded over the devices, in chunks streamed to\n"
            "DIR), and summarize the outputs: statistics with Monte Carlo errors, the\n"
            "exceedance probability of the failure criterion, and figures."
        ),
        EPILOG,
    )
    add_spec_arguments(mc)
    add_int(
        mc,
        "--n",
        2,
        1000,
        "N",
        "number of samples (default: %(default)s)",
        what="at least 2 samples",
    )
    add_out(mc, "spinejax-mc", "run folder")
    add_switches(
        mc,
        {
            "--sobol": "scrambled Sobol quasi-random points (scipy.stats.qmc; N a power of 2)",
            "--resume": "continue the run in DIR (same spec, --n, --seed, --sobol, --chunk)",
        },
    )


def run(args) -> int:
    spec, shared = prepare(args)
    # an interrupt is answered by main (or the console script's signal thread) with the
    # note run_mc keeps of what is finished
    run_mc(spec, args.n, args.out, sobol=args.sobol, resume=args.resume, **shared)
    return 0
