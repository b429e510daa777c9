"""``spinejax sensitivity``: local (AD), Sobol or Morris sensitivities of an uncertainty
spec (the spec flags are those of ``spinejax mc``)."""

from __future__ import annotations

from .._sensitivity import METHODS, run_sensitivity
from .common import EXIT_STATUS, add_command, add_int, add_out
from .mc import SPEC_HELP, add_spec_arguments, prepare

NAME = "sensitivity"

EPILOG = (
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
    + SPEC_HELP
    + """
examples:
  spinejax sensitivity uq/paper_20g.toml --out sens-local
  spinejax sensitivity uq/paper_20g.toml --method sobol --n 512 --out sens-sobol
  spinejax sensitivity uq/paper_20g.toml --method morris --n 30 --out sens-morris

"""
    + EXIT_STATUS
)


def add_parser(sub) -> None:
    se = add_command(
        sub,
        NAME,
        "local (AD), Sobol or Morris sensitivities of an uncertainty spec",
        (
            "Sensitivity of the spec's outputs to its inputs: local normalized derivatives\n"
            "at the nominal point (forward-mode AD), global Sobol indices with bootstrap\n"
            "confidence intervals, or Morris screening."
        ),
        EPILOG,
    )
    add_spec_arguments(se)
    add_out(se, "spinejax-sensitivity", "output folder")
    se.add_argument(
        "--method", choices=METHODS, default="local", help="analysis (default: %(default)s)"
    )
    add_int(
        se,
        "--n",
        2,
        None,
        "N",
        "sobol: base samples (default 256); morris: trajectories (default 20)",
        what="at least 2",
    )
    add_int(
        se, "--bootstrap", 0, 1000, "B", "bootstrap resamples of the CIs (default: %(default)s)"
    )


def run(args) -> int:
    spec, shared = prepare(args)
    run_sensitivity(spec, args.out, method=args.method, n=args.n, n_boot=args.bootstrap, **shared)
    return 0
