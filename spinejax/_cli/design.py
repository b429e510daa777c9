"""``spinejax design CAMPAIGN.toml --out DIR``: rank candidate measurements by their Fisher
information and recommend the smallest experiment; write design.json, design.csv and the
figure."""

from __future__ import annotations

from .. import __version__
from .._fit import (
    design_experiment,
    format_design,
    format_set,
    load_design,
    plot_design,
    write_design_csv,
)
from .._misc import staged_output, write_json
from .common import INTERRUPTED, CLIError, add_command, add_out, add_switches, positive_float

NAME = "design"
FILES = ("design.json", "design.csv", "design.png")

HELP = (
    """\
Experiment design: which candidate measurements identify the free parameters, and how well.

A design file (TOML; see fit/README.md, Experiment design) is a campaign's preset, [fixed],
[model] and [free.NAME] tables (the nominal point: each start) with a [design] table
(target_relative_se, search, use_priors) and [[candidate]] tables: a scalar observable
with its sigma, or a time-history channel under a pulse (shape, G level), sampled over a
window at a rate, with its sigma (units required, as in campaigns).

Each candidate's Fisher information F = J^T J (whitened predictions, derivatives in ln x,
forward mode through the solve) is computed once; sets add their F. The table ranks each
candidate and the best set of each size by D-optimality (log det F) and gives the predicted
relative SE of every free parameter, sqrt(diag F^-1); the recommendation is the set of
fewest candidates that brings every parameter to the target relative SE. A parameter no
combination identifies is named, with the Fisher eigenvalue of its null direction.

outputs in --out:
  design.json   nominal point, candidates and their F, singles, best set of each size,
                ranking, all together, recommendation, non-identifiable parameters
  design.csv    every set scored: size, n_data, log det F, rank, meets_target, relative SEs
  design.png    predicted relative SE per parameter per set, with the target

examples:
  spinejax design fit/design_wave_resonance.toml --out design-out
  spinejax design fit/design_wave_resonance.toml --target 0.02 --set wave_speed+resonance

exit status: 0 success (also when no set meets the target: the table says so), 2 bad
input, 1 failure while writing, 70 internal error,
"""
    + INTERRUPTED
    + ".\n"
)


def add_parser(sub) -> None:
    p = add_command(
        sub, NAME, "rank candidate measurements by Fisher information (experiment design)", HELP
    )
    p.add_argument("campaign", help="design TOML file, e.g. fit/design_wave_resonance.toml")
    add_out(p, "spinejax-design")
    p.add_argument(
        "--target",
        type=positive_float("a relative SE > 0, e.g. 0.05"),
        default=None,
        metavar="REL",
        help="target relative SE of every free parameter (overrides [design])",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        dest="sets",
        metavar="ID+ID",
        help="also score this set of candidate ids (repeatable)",
    )
    add_switches(p, {"--no-figures": "write design.json and design.csv only"})


def run(args) -> int:
    design = load_design(args.campaign)
    if args.target is not None:
        design = design.replace(target_relative_se=args.target)
    known = [c.id for c in design.candidates]
    sets = []
    for text in args.sets:
        ids = [i.strip() for i in text.split("+") if i.strip()]
        bad = [i for i in ids if i not in known]
        if bad or not ids:
            raise CLIError(
                f"--set {text!r}: unknown candidates {bad}; expected ids joined by '+' "
                f"among {known}"
            )
        sets.append(ids)
    with staged_output(args.out, FILES) as tmp:
        res = design_experiment(design)
        doc = res.to_json()
        doc.update(campaign=str(args.campaign), version=__version__)
        doc["asked"] = [res.score_set(ids).to_json() for ids in sets]
        write_json(tmp / "design.json", doc)
        write_design_csv(tmp / "design.csv", res)
        if not args.no_figures:
            plot_design(res, tmp / "design.png")
    print(format_design(res))
    for ids in sets:
        print(format_set(res, ids))
    return 0
