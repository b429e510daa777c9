"""``spinejax fit CAMPAIGN.toml --out DIR``: run a fitting campaign, write result.json and
the figures."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from .. import __version__
from .._fit import FIGURES, FitResult, Problem, load_campaign, plot_all
from .._fit import fit as run_fit
from .._misc import staged_output, write_json
from .common import add_command, add_out, add_switches, positive_int

NAME = "fit"
EXIT_NOT_CONVERGED = 3
RESULT = "result.json"

HELP = """\
Fit properties of the curved-spine model to data, with uncertainty.

A campaign (TOML; see fit/README.md) names the free parameters (start, optional bounds and
priors, with units), the scalar observations (wave speeds, resonances, static moduli, by id
from a data CSV) and measured time histories (a t_ms column and channels named as
'spinejax simulate' names them). The fit is vmapped multistart Levenberg-Marquardt through
the solved model; then the Gauss-Newton covariance, profile likelihoods, a verdict per
parameter and a chi2 goodness-of-fit test.

outputs in --out:
  result.json   per parameter: estimate, unit, standard error, 95 % Wald and profile
                intervals, verdict (identifiable | practically non-identifiable |
                structurally non-identifiable) and its evidence; correlation matrix;
                objective, chi2, dof, p-value, consistent flag; converged flag; settings;
                version
  fit.png       data against the fit;  profiles.png  profile likelihoods;
  correlation.png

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
        {"--no-profile": "skip the profile likelihoods", "--no-figures": "write result.json only"},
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
    with staged_output(out, (RESULT, *FIGURES)) as tmp:
        res = run_fit(problem, progress=sys.stderr.isatty(), **opts)
        write_json(tmp / RESULT, result_document(res, problem, opts, spec, str(args.campaign)))
        if not args.no_figures:
            plot_all(res, tmp)
    print_table(res)
    if not res.converged:
        print(f"spinejax fit: the fit did not converge (see {out / RESULT})", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    return 0


def print_table(res: FitResult) -> None:
    """The estimates, standard errors, profile intervals and verdicts, and the chi^2 test."""
    print(f"{'parameter':<10} {'estimate':>12} {'std err':>11} {'95 % profile':>26}  verdict")
    for n, p in res.parameters.items():
        lo, hi = p.profile.interval
        if lo is not None and hi is not None:
            iv = f"[{lo:.4g}, {hi:.4g}]"
        else:
            iv = (
                f"[{'open' if lo is None else f'{lo:.4g}'}, "
                f"{'open' if hi is None else f'{hi:.4g}'}]"
            )
        print(f"{n:<10} {p.estimate:>12.5g} {p.standard_error:>11.3g} {iv:>26}  {p.verdict.label}")
    pv = "n/a (dof <= 0)" if res.p_value is None else f"{res.p_value:.3g}"
    print(f"chi2 = {res.chi2_data:.4g}, dof = {res.dof}, p = {pv}, converged = {res.converged}")
