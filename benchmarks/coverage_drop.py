"""Coverage of the fits' intervals counting every fit (issue 32): noise replicates of the
synthetic drop test, each fitted exactly as `spinejax fit fit/synthetic_drop.toml
--multistart M` fits it (the campaign's starts, model, profile points and seed; the
command line's environment), at several M.

    .venv/bin/python benchmarks/coverage_drop.py [--draws 40] [--multistart 1 2 8]
        [--case synthetic_drop | 12g_25ms_to_60ms] [--no-profile]

The noise-free data are data/synthetic_drop_clean.csv (the independent finite-difference
solver at the truth of data/synthetic_drop_truth.json), or with ``--case 12g_25ms_to_60ms``
the replicate set of the convergence tests (a 12 G, 25 ms half-sine recorded to 60 ms); each
replicate adds Gaussian noise of the case's sigmas (``coverage_study``'s draws, seed 0).
Resumable: every finished fit is a line of benchmarks/results/coverage_drop_m{M}.jsonl
(coverage_{case}[_wald]_m{M}.jsonl for the other case or --no-profile), and a rerun fits
only the rest; the draws are taken round-robin over M so that a partial run covers every M.
Writes benchmarks/results/coverage_drop.json: per M the convergence rate, the coverage of
each parameter's profile and Wald intervals with its Monte Carlo s.e. (every replicate
counted: an unconverged fit or a missing interval is a miss), the verdicts, the consistent
fits (p > 0.01) warned "not reproduced", and the seconds per fit. About 40 s a fit on one
free core (16 axial / 8 bending modes, 15 profile points per parameter).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
from spinejax_cli import configure_environment  # noqa: E402

configure_environment()  # as `spinejax fit` runs: before JAX starts

import numpy as np  # noqa: E402

import spinejax as sj  # noqa: E402
from spinejax._cli.main import enable_compilation_cache  # noqa: E402
from spinejax._misc import write_json  # noqa: E402
from spinejax._solve.programs import program_cache  # noqa: E402

META = json.loads((ROOT / "data" / "synthetic_drop_truth.json").read_text())
#: The noise-free FD data of each case (at the truth of data/synthetic_drop_truth.json), the
#: pulse and the sigmas: the campaign's own, and the replicate set of the convergence tests
#: (tests/test_fit.py: 12 G, 25 ms, recorded to 60 ms).
CASES = {
    "synthetic_drop": dict(
        clean=ROOT / "data" / "synthetic_drop_clean.csv",
        pulse=META["pulse"],
        gz=META["gz"],
        sigma=META["sigma"],
    ),
    "12g_25ms_to_60ms": dict(
        clean=ROOT / "tests" / "data" / "drop_12g_25ms_to_60ms_clean.csv",
        pulse="half-sine:25",
        gz=12.0,
        sigma={
            "base_force_lbf": "12.4762 lbf",
            "head_force_lbf": "7.05294 lbf",
            "midspan_deflection_in": "0.0360234 in",
        },
    ),
}


def case_problem(problem: sj.Problem, case: str) -> tuple[sj.Problem, np.ndarray]:
    """The campaign with the case's pulse and sigmas, and the case's noise-free data in the
    order of its data vector [SI]."""
    c = CASES[case]
    clean = sj.read_series(c["clean"], c["sigma"], c["pulse"], c["gz"], id=problem.series[0].id)
    problem = problem.replace(series=(clean,))
    return problem, problem.data_vector()[0]


def summary(study: sj.CoverageStudy) -> dict:
    """What docs/identification.md quotes from one multistart setting."""
    fits = study.draws
    return dict(
        n_draws=study.n_draws,
        n_converged=study.n_converged,
        convergence_rate=study.convergence_rate,
        coverage={
            n: dict(
                profile=p.profile_coverage,
                profile_mc_se=p.profile_mc_standard_error,
                wald=p.coverage,
                wald_mc_se=p.mc_standard_error,
                mean_estimate=p.mean_estimate,
                truth=p.truth,
            )
            for n, p in study.parameters.items()
        },
        verdict_counts=study.verdict_counts,
        consistent_warned_not_reproduced=sum(
            1 for r in fits if (r.p_value or 0) > 0.01 and r.not_reproduced
        ),
        unconverged=[dict(draw=r.draw, convergence=r.convergence) for r in fits if not r.converged],
        seconds_per_fit=float(np.nanmedian([r.seconds for r in fits])),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--draws", type=int, default=40)
    ap.add_argument("--multistart", type=int, nargs="+", default=[1, 2, 8])
    ap.add_argument("--out", type=Path, default=HERE / "results")
    ap.add_argument("--case", choices=tuple(CASES), default="synthetic_drop")
    ap.add_argument("--no-profile", action="store_true", help="Wald intervals only")
    args = ap.parse_args()
    problem, opts, _ = sj.load_campaign(ROOT / "fit" / "synthetic_drop.toml")
    problem, clean = case_problem(problem, args.case)
    if args.no_profile:
        opts["profile"] = False
    stem = "coverage_drop" if args.case == "synthetic_drop" else f"coverage_{args.case}"
    stem += "_wald" if args.no_profile else ""
    meta = META
    args.out.mkdir(parents=True, exist_ok=True)
    studies: dict[int, sj.CoverageStudy] = {}
    programs = enable_compilation_cache()  # the command line's caches, as `spinejax fit`
    with program_cache(programs) if programs else contextlib.nullcontext():
        for d in range(1, args.draws + 1):
            for m in args.multistart:
                studies[m] = sj.coverage_study(
                    problem,
                    {k: np.float64(v) for k, v in meta["truth_si"].items()},
                    clean,
                    n_draws=d,
                    fit_options=dict(opts, multistart=m),
                    record=args.out / f"{stem}_m{m}.jsonl",
                )
            doc = dict(
                campaign="fit/synthetic_drop.toml",
                case=args.case,
                data=str(CASES[args.case]["clean"].relative_to(ROOT)),
                fit_options=opts,
                truth={k: np.float64(v) for k, v in meta["truth_si"].items()},
                multistart={str(m): summary(s) for m, s in studies.items()},
            )
            write_json(args.out / f"{stem}.json", doc)
            rates = ", ".join(f"M={m}: {s.n_converged}/{s.n_draws}" for m, s in studies.items())
            print(f"{d} draws: converged {rates}", flush=True)


if __name__ == "__main__":
    main()
