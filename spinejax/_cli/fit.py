"""``spinejax fit CAMPAIGN.toml --out DIR``: run a fitting campaign, write result.json and
the figures."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path
from typing import Any

from .. import __version__
from .._errors import OptionError
from .._fit import (
    DECREMENT_TOL,
    FIGURES,
    POLISH_STEPS,
    POSTERIOR_FIGURE,
    VERDICT_RULES,
    FitResult,
    Posterior,
    Problem,
    format_fit,
    format_posterior,
    load_campaign,
    plot_all,
    plot_posterior,
    sample_posterior,
    write_fit_mat,
)
from .._fit import fit as run_fit
from .._misc import staged_output, write_json
from .common import INTERRUPTED, add_command, add_out, add_switches, positive_int

NAME = "fit"
EXIT_NOT_CONVERGED = 3
RESULT = "result.json"
RESULT_MAT = "result.mat"
# --posterior defaults: 4 chains x (500 + 500) steps gave an ESS of 1366-2090 per parameter
# on the synthetic drop test (fit/README.md, "Posterior sampling")
POSTERIOR_SAMPLES = 500
POSTERIOR_WARMUP = 500
POSTERIOR_CHAINS = 4

HELP = (
    """\
Fit properties of the curved-spine model to data, with uncertainty.

A campaign (TOML; see fit/README.md) names the free parameters (start, optional bounds and
priors, with units), the scalar observations (wave speeds, resonances, static moduli, by id
from a data CSV) and measured time histories (a t_ms or t_s column and channels named as
'spinejax simulate' names them). A campaign of several specimens puts them in
[[specimen]] tables, each with its fixed properties, its data and its own free parameters
(Y0[S1]); the campaign's are shared, and population = true fits a lognormal over the
specimens' values (fit/specimens.toml). The fit is vmapped multistart Levenberg-Marquardt
through the solved model; then the Gauss-Newton covariance, profile likelihoods, a verdict
per parameter and a chi2 goodness-of-fit test.

outputs in --out:
  result.json   per parameter: estimate, unit, standard error, 95 % Wald and profile
                intervals in SI, the same in the campaign's unit (in_campaign_unit: the
                unit its start was written in, MPa for a modulus in SI), verdict
                (below) and its evidence; correlation matrix; objective, chi2, dof,
                p-value, consistent flag; converged flag and convergence (the reason, the
                chi2 still to be gained); warnings; settings; version; with specimens,
                shared_parameters, specimens (each one's properties, parameters, data)
                and populations (median, log-sd, their 95 % intervals, the Monte Carlo
                spec entry)
  result.mat    (--format mat) the same numbers, and the data, sigma and predictions
  fit.png       data against the fit, in the data files' units
  profiles.png  profile likelihoods in the campaign's units (not with --no-profile)
  correlation.png
  posterior.png (--posterior) corner plot of the NUTS draws in the campaign's units;
                result.json then has a posterior block (per parameter mean, sd, 95 %
                credible interval, R-hat, ESS; divergences, run time, warnings) and
                posterior_95 beside each parameter's profile_95 and wald_95

The terminal table shows the campaign's units.

converged: the chi2 still to be gained at the best start (the Newton decrement g^T F^-1 g,
the drop a Gauss-Newton step predicts) is at most {tol:g}, after the optimiser and up to
{polish} Gauss-Newton steps, and no parameter sits at a bound; otherwise the reason is
printed (the step limit, a bound, a nearly flat direction).

verdicts, per parameter, the first that applies:
{verdicts}

exit status: 0 converged, 3 not converged (result.json still written), 2 bad input,
1 failure while writing, 70 internal error (a bug),
"""
    + INTERRUPTED
    + """.

examples:
  spinejax fit fit/literature_soft.toml --out fit-soft
  spinejax fit fit/synthetic_drop.toml --out fit-drop --multistart 8
  spinejax fit fit/synthetic_drop.toml --out fit-drop --posterior
"""
)


def _help() -> str:
    """``HELP`` with the convergence test's numbers and every verdict's rule."""
    rules = "\n".join(
        textwrap.fill(f"{label}: {rule}", width=88, initial_indent="  ", subsequent_indent="    ")
        for label, rule in VERDICT_RULES.items()
    )
    return HELP.format(tol=DECREMENT_TOL, polish=POLISH_STEPS, verdicts=rules)


def add_parser(sub) -> None:
    p = add_command(
        sub,
        NAME,
        "fit properties to data (a TOML campaign) with uncertainty",
        _help(),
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
    p.add_argument(
        "--posterior",
        action="store_true",
        help="after the fit, sample the posterior by NUTS (blackjax) from the best fit: a "
        "posterior block and posterior_95 intervals in result.json, posterior.png (corner "
        "plot), a table with R-hat, ESS and the run time",
    )
    p.add_argument(
        "--posterior-samples",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"posterior draws per chain after warmup (default {POSTERIOR_SAMPLES})",
    )
    p.add_argument(
        "--posterior-warmup",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"adaptation steps per chain (default {POSTERIOR_WARMUP})",
    )
    p.add_argument(
        "--posterior-chains",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"chains, at least 2, run vmapped (default {POSTERIOR_CHAINS})",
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
            accuracy=o.accuracy,
            measured_error=o.measured_error,
            fixed={
                k: v
                for k, v in problem.base.as_dict().items()
                if k not in {f.name for f in problem.free}
            },
        ),
        data=[
            dict(id=d.id, observable=d.observable, value=d.value, sigma=d.sigma, source=d.source)
            | ({"specimen": d.specimen} if d.specimen else {})
            for d in problem.scalars
        ]
        + [
            dict(id=s.id, channels=sorted(s.channels), n_times=len(s.times))
            | ({"specimen": s.specimen} if s.specimen else {})
            for s in problem.series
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
    post_opts = posterior_options(args, opts)  # checked before the fit is run
    known = (RESULT, RESULT_MAT, *FIGURES, POSTERIOR_FIGURE)
    with staged_output(out, known) as tmp:
        res = run_fit(problem, progress=sys.stderr.isatty(), **opts)
        doc = result_document(res, problem, opts, spec, str(args.campaign))
        post = None
        if post_opts is not None:
            post = add_posterior(doc, res, problem, post_opts, tmp, not args.no_figures)
        write_json(tmp / RESULT, doc)
        if "mat" in args.formats:
            write_fit_mat(tmp / RESULT_MAT, res, doc)
        if not args.no_figures:
            plot_all(res, tmp)
    print_table(res)
    if post_opts is not None:
        print_posterior(post, doc["posterior"])
    if not res.converged:
        print(
            f"spinejax fit: the fit did not converge: {res.convergence} (see {out / RESULT})",
            file=sys.stderr,
        )
        return EXIT_NOT_CONVERGED
    return 0


def print_table(res: FitResult) -> None:
    """Print ``format_fit(res)``: the table of ``spinejax fit``."""
    print(format_fit(res))


def posterior_options(args, opts: dict[str, Any]) -> dict[str, Any] | None:
    """The ``sample_posterior`` settings of ``--posterior`` (None without it); the
    ``--posterior-*`` options are refused without ``--posterior``, and fewer than 2 chains."""
    given = {
        "--posterior-samples": args.posterior_samples,
        "--posterior-warmup": args.posterior_warmup,
        "--posterior-chains": args.posterior_chains,
    }
    if not args.posterior:
        extra = [k for k, v in given.items() if v is not None]
        if extra:
            raise OptionError(f"{extra[0]}: given without --posterior; add --posterior")
        return None
    chains = POSTERIOR_CHAINS if args.posterior_chains is None else args.posterior_chains
    if chains < 2:
        raise OptionError(
            f"--posterior-chains: got {chains}, expected an integer >= 2 (R-hat compares chains)"
        )
    return dict(
        num_samples=POSTERIOR_SAMPLES if args.posterior_samples is None else args.posterior_samples,
        num_warmup=POSTERIOR_WARMUP if args.posterior_warmup is None else args.posterior_warmup,
        num_chains=chains,
        seed=int(opts.get("seed", 0)),
    )


def add_posterior(
    doc: dict[str, Any],
    res: FitResult,
    problem: Problem,
    settings: dict[str, Any],
    folder: Path,
    figures: bool,
) -> Posterior | None:
    """Sample the posterior from the fit ``res`` (``sample_posterior``), add its block to
    ``doc`` (result.json) and each parameter's ``posterior_95`` beside its profile and Wald
    intervals (SI, and in ``in_campaign_unit``), and draw posterior.png into ``folder``.
    An unconverged fit gives no start: the block then says it was skipped."""
    if not res.converged:
        doc["posterior"] = dict(skipped="the fit did not converge: no best fit to start from")
        return None
    post = sample_posterior(problem, start=res, progress=sys.stderr.isatty(), **settings)
    doc["posterior"] = post.to_json()
    for name, p in post.parameters.items():
        entry = doc["parameters"][name]
        entry["posterior_95"] = list(p.ci_95)
        entry.setdefault("in_campaign_unit", {})["posterior_95"] = p.in_shown_unit()["ci_95"]
    if figures:
        plot_posterior(post, folder / POSTERIOR_FIGURE)
    return post


def print_posterior(post: Posterior | None, block: dict[str, Any]) -> None:
    """The posterior table (``format_posterior``: mean, sd, quantiles in the campaign's
    units, R-hat and ESS per parameter; divergences, acceptance, the run time and the
    verdict of the diagnostics), or why sampling was skipped."""
    if post is None:
        print(f"posterior: skipped ({block.get('skipped', '')})")
        return
    print(format_posterior(post))
