"""`spinejax fit CAMPAIGN.toml --out DIR`: run a fitting campaign, write result.json and figures."""

from __future__ import annotations

import json
import math
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

EXIT_NOT_CONVERGED = 3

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


def add_parsers(sub) -> None:
    import argparse

    p = sub.add_parser(
        "fit",
        help="fit properties to data (a TOML campaign) with uncertainty",
        description=HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("campaign", help="campaign TOML file, e.g. fit/literature_soft.toml")
    p.add_argument("--out", default="spinejax-fit", help="output folder (default spinejax-fit)")
    p.add_argument("--multistart", type=int, default=None, help="number of starts (override)")
    p.add_argument("--seed", type=int, default=None, help="seed of the multistart draws")
    p.add_argument("--no-profile", action="store_true", help="skip the profile likelihoods")
    p.add_argument("--no-figures", action="store_true", help="write result.json only")


def run(args) -> int:
    from . import __version__
    from ._campaign import load_campaign
    from ._fit import fit

    problem, opts, spec = load_campaign(args.campaign)
    if args.multistart is not None:
        if args.multistart < 1:
            raise ValueError(f"--multistart: got {args.multistart}, expected >= 1")
        opts["multistart"] = args.multistart
    if args.seed is not None:
        opts["seed"] = args.seed
    if args.no_profile:
        opts["profile"] = False
    out = Path(args.out)
    if out.exists() and any(out.iterdir()) and not (out / "result.json").exists():
        raise ValueError(f"--out {str(out)!r} exists and holds files that are not a fit result")
    res = fit(problem, progress=sys.stderr.isatty(), **opts)
    doc = res.to_json()
    doc.update(
        campaign=str(args.campaign),
        name=problem.name,
        description=spec.get("description", ""),
        settings=dict(
            opts,
            n_axial=problem.n_axial,
            n_bending=problem.n_bending,
            supports=problem.supports,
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
    parent = out.parent if str(out.parent) else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=parent))
    try:
        (tmp / "result.json").write_text(json.dumps(_clean(doc), indent=2) + "\n")
        if not args.no_figures:
            _figures(res, tmp)
        if out.exists():
            shutil.rmtree(out)
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _print_table(res)
    if not res.converged:
        print(
            f"{'spinejax fit'}: the fit did not converge (see {out / 'result.json'})",
            file=sys.stderr,
        )
        return EXIT_NOT_CONVERGED
    return 0


def _clean(x):
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _print_table(res) -> None:
    print(f"{'parameter':<10} {'estimate':>12} {'std err':>11} {'95 % profile':>26}  verdict")
    for n in res.problem.names:
        lo, hi = res.profile95[n]
        iv = (
            f"[{lo:.4g}, {hi:.4g}]"
            if lo is not None and hi is not None
            else (
                f"[{'open' if lo is None else f'{lo:.4g}'}, "
                f"{'open' if hi is None else f'{hi:.4g}'}]"
            )
        )
        print(f"{n:<10} {res.estimate[n]:>12.5g} {res.se[n]:>11.3g} {iv:>26}  {res.verdict[n]}")
    p = "n/a (dof <= 0)" if res.p_value is None else f"{res.p_value:.3g}"
    print(f"chi2 = {res.chi2_data:.4g}, dof = {res.dof}, p = {p}, converged = {res.converged}")


def _figures(res, folder: Path) -> None:
    from matplotlib.figure import Figure

    names = res.problem.names
    # data against fit
    fig = Figure(figsize=(8, 4.5), constrained_layout=True)
    ns = len(res.problem.scalars)
    series = res.problem.series
    nax = (1 if ns else 0) + sum(len(s.channels) for s in series)
    axes = fig.subplots(1, max(nax, 1), squeeze=False)[0]
    k = 0
    if ns:
        ax = axes[k]
        rel = (res.data[:ns] - res.predictions[:ns]) / res.sigma[:ns]
        ax.bar(range(ns), rel)
        ax.set_xticks(
            range(ns), [d.id for d in res.problem.scalars], rotation=30, ha="right", fontsize=7
        )
        ax.axhline(0, color="k", lw=0.5)
        ax.set_ylabel("(data - model) / sigma")
        ax.set_title("scalar observations")
        k += 1
    off = ns
    for s in series:
        for ch, v in s.channels.items():
            ax = axes[k]
            m = res.predictions[off : off + len(v)]
            ax.errorbar(s.times * 1e3, v, yerr=s.sigmas[ch], fmt=".", ms=3, lw=0.5, label="data")
            ax.plot(s.times * 1e3, m, "-", label="fit")
            ax.set_xlabel("t [ms]")
            ax.set_ylabel(f"{ch} [SI]")
            ax.set_title(f"{s.id}: {ch}", fontsize=8)
            ax.legend(fontsize=7)
            off += len(v)
            k += 1
    fig.savefig(folder / "fit.png", dpi=110)
    # profiles
    fig = Figure(figsize=(3.2 * len(names), 3), constrained_layout=True)
    axes = fig.subplots(1, len(names), squeeze=False)[0]
    for ax, n in zip(axes, names):
        pr = res.profiles[n]
        if pr["value"]:
            ax.plot(pr["value"], pr["delta_chi2"], "o-", ms=3)
        ax.axhline(3.841, color="r", ls="--", lw=0.8, label="95 % (3.84)")
        ax.axvline(res.estimate[n], color="k", lw=0.5)
        ax.set_xlabel(f"{n} [SI]")
        ax.set_ylabel("Delta chi2")
        ax.set_title(res.verdict[n], fontsize=8)
        ax.legend(fontsize=7)
    fig.savefig(folder / "profiles.png", dpi=110)
    fig = Figure(figsize=(4, 3.5), constrained_layout=True)
    ax = fig.subplots()
    im = ax.imshow(np.asarray(res.correlation), vmin=-1, vmax=1, cmap="RdBu_r")
    ax.set_xticks(range(len(names)), names)
    ax.set_yticks(range(len(names)), names)
    for i in range(len(names)):
        for j in range(len(names)):
            ax.text(
                j, i, f"{float(res.correlation[i, j]):.2f}", ha="center", va="center", fontsize=8
            )
    fig.colorbar(im, ax=ax)
    ax.set_title("parameter correlation")
    fig.savefig(folder / "correlation.png", dpi=110)
