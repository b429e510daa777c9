"""``spinejax fit CAMPAIGN.toml --out DIR``: run a fitting campaign, write result.json and
the figures."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from .. import __version__
from .._fit import FIGURES, FitResult, Problem, load_campaign, plot_all, write_fit_mat
from .._fit import fit as run_fit
from .._misc import staged_output, write_json
from .common import add_command, add_out, add_switches, positive_int

NAME = "fit"
EXIT_NOT_CONVERGED = 3
RESULT = "result.json"
RESULT_MAT = "result.mat"

HELP = """\
Fit properties of the curved-spine model to data, with uncertainty.

A campaign (TOML; see fit/README.md) names the free parameters (start, optional bounds and
priors, with units), the scalar observations (wave speeds, resonances, static moduli, by id
from a data CSV) and measured time histories (a t_ms or t_s column and channels named as
'spinejax simulate' names them). The fit is vmapped multistart Levenberg-Marquardt through
the solved model; then the Gauss-Newton covariance, profile likelihoods, a verdict per
parameter and a chi2 goodness-of-fit test.

outputs in --out:
  result.json   per parameter: estimate, unit, standard error, 95 % Wald and profile
                intervals in SI, the same in the campaign's unit (in_campaign_unit: the
                unit its start was written in, MPa for a modulus in SI), verdict
                (identifiable | practically non-identifiable | structurally
                non-identifiable) and its evidence; correlation matrix; objective, chi2,
                dof, p-value, consistent flag; converged flag; settings; version
  result.mat    (--format mat) the same numbers, and the data, sigma and predictions
  fit.png       data against the fit, in the data files' units
  profiles.png  profile likelihoods in the campaign's units (not with --no-profile)
  correlation.png

The terminal table shows the campaign's units.

exit status: 0 converged, 3 not converged (result.json still written), 2 bad input,
1 failure while writing.

examples:
  spinejax fit fit/literature_soft.toml --out fit-soft
  spinejax fit fit/synthetic_drop.toml --out fit-drop --multistart 8
"""


def add_parser(sub) -> None:
    p = add_command(
        sub,
        NAME,
        "fit properties to data (a TOML campaign) with uncertainty",
        HELP,
    )
    p.add_argument("campaign", help="campaign TOML file, e.g. fit/literature_soft.toml")
    add_out(p, "spinejax-fit")
    p.add_argument(
        "--multistart", type=positive_int, default=None, help="number of starts (override)"
    )
    p.add_argument("--seed", type=int, default=None, help="seed of the multistart draws")
    add_switches(
        p,
        {
            "--no-profile": "skip the profile likelihoods (no profiles.png; Wald intervals)",
            "--no-figures": "write result.json only",
        },
    )
    p.add_argument(
        "--format",
        action="append",
        choices=("mat",),
        default=[],
        dest="formats",
        help="also write this format: mat writes result.mat for MATLAB (result.json is "
        "always written)",
    )


def result_document(
    res: FitResult, problem: Problem, opts: dict[str, Any], spec: dict[str, Any], campaign: str
) -> dict[str, Any]:
    """The content of result.json: the fit's ``to_json`` plus the campaign, its settings,
    the data used and the version."""
    doc = res.to_json()
    o = problem.options
    doc.update(
        campaign=campaign,
        name=problem.name,
        description=spec.get("description", ""),
        settings=dict(
            opts,
            n_axial=o.n_axial,
            n_bending=o.n_bending,
            supports=o.supports,
            fixed={k: v for k, v in problem.base.as_dict().items() if k not in problem.names},
        ),
        data=[
            dict(id=d.id, observable=d.observable, value=d.value, sigma=d.sigma, source=d.source)
            for d in problem.scalars
        ]
        + [
            dict(id=s.id, channels=sorted(s.channels), n_times=len(s.times)) for s in problem.series
        ],
        version=__version__,
    )
    return doc


def run(args) -> int:
    problem, opts, spec = load_campaign(args.campaign)
    if args.multistart is not None:
        opts["multistart"] = args.multistart
    if args.seed is not None:
        opts["seed"] = args.seed
    if args.no_profile:
        opts["profile"] = False
    out = Path(args.out)
    with staged_output(out, (RESULT, RESULT_MAT, *FIGURES)) as tmp:
        res = run_fit(problem, progress=sys.stderr.isatty(), **opts)
        doc = result_document(res, problem, opts, spec, str(args.campaign))
        write_json(tmp / RESULT, doc)
        if "mat" in args.formats:
            write_fit_mat(tmp / RESULT_MAT, res, doc)
        if not args.no_figures:
            plot_all(res, tmp)
    print_table(res)
    if not res.converged:
        print(f"spinejax fit: the fit did not converge (see {out / RESULT})", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    return 0


def print_table(res: FitResult) -> None:
    """The estimates, standard errors, 95 % intervals (profile, or Wald when profiles were
    skipped) and verdicts in the campaign's units, and the chi^2 test."""
    profiled = any(p.profile.values for p in res.parameters.values())
    kind = "profile" if profiled else "Wald"
    print(
        f"{'parameter':<10} {'unit':<6} {'estimate':>11} {'std err':>10} "
        f"{'95 % ' + kind:>24}  verdict"
    )
    for n, p in res.parameters.items():
        v = p.in_shown_unit()
        lo, hi = v["profile_95"] if profiled else v["wald_95"]
        iv = f"[{'open' if lo is None else f'{lo:.4g}'}, {'open' if hi is None else f'{hi:.4g}'}]"
        print(
            f"{n:<10} {v['unit']:<6} {v['estimate']:>11.5g} {v['standard_error']:>10.3g} "
            f"{iv:>24}  {p.verdict.label}"
        )
    pv = "n/a (dof <= 0)" if res.p_value is None else f"{res.p_value:.3g}"
    print(f"chi2 = {res.chi2_data:.4g}, dof = {res.dof}, p = {pv}, converged = {res.converged}")
