"""The five-specimen campaign (fit/specimens.toml): its fit against the truth, what the
joint fit costs against fits of the same data without specimens, and the coverage of its
intervals over noise draws.

    python benchmarks/specimens.py [--out benchmarks/results] [--draws 200]

Fits, each with the campaign's own settings (4 starts, 9 profile points per parameter),
twice in this one process (the first includes tracing and compiling, the second reuses
the programs):

- *joint*: the campaign: E and lam_bar shared, each specimen's Y0 its own (7 parameters),
  its torso mass M fixed, Y0's lognormal population fitted;
- *pooled*: the same 915 data as one specimen: the 5 drop tests as 5 series with their M as
  overrides and one Y0 for all (3 parameters): the single-specimen fit of the same data
  size that issue 28's goal compares against (a model the data reject: the specimens'
  curvatures differ);
- *separate*: five single-specimen fits, one a specimen (E, lam_bar, Y0 each): what a
  campaign without specimens does, with five E's and no shared estimate.

and the joint and pooled fits without profiles (the estimation alone), best of 3 warm.

Then the coverage of the joint fit's 95 % Wald intervals over ``--draws`` noise draws on the
noise-free FD data, at 8 axial / 4 bending modes (the estimates within 0.25 standard
errors of the truth on the noise-free data). Writes ``specimens.json``; ``docs/tables.py``
writes the tables from it.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

import spinejax as sj

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from bench import machine, script_parser, write_results  # noqa: E402


def truth_and_clean(prob: sj.Problem, meta: dict) -> tuple[dict, np.ndarray]:
    """The truth by parameter key [SI] and the noise-free data vector of ``prob``."""
    truth = {
        k: float(getattr(sj.Properties.paper_1970(**{k: v}), k)) for k, v in meta["shared"].items()
    }
    vec = []
    for sp in meta["specimens"]:
        truth[f"Y0[{sp['name']}]"] = float(sj.Properties.paper_1970(Y0=sp["truth"]["Y0"]).Y0)
        c = sj.read_series(
            ROOT / "data" / "specimens" / f"{sp['name']}_clean.csv",
            sp["sigma"],
            meta["pulse"],
            meta["gz"],
        )
        s = next(x for x in prob.series if x.specimen == sp["name"])
        vec += [c.channels[ch] for ch in s.channels]
    return truth, np.concatenate(vec)


def without_specimens(prob: sj.Problem) -> tuple[sj.Problem, list[sj.Problem]]:
    """(the pooled problem, the five separate ones): see the module."""
    y0 = next(f for f in prob.free if f.name == "Y0")
    shared = tuple(f for f in prob.free if not f.specimen) + (
        dataclasses.replace(y0, specimen="", population=False),
    )
    props = {sp.name: sp.properties for sp in prob.specimens}
    pooled = sj.Problem(
        prob.base,
        shared,
        series=tuple(
            dataclasses.replace(s, specimen="", overrides={**props[s.specimen], **s.overrides})
            for s in prob.series
        ),
        options=prob.options,
        name="pooled",
    )
    separate = [
        sj.Problem(
            prob.base.replace(**sp.properties),
            shared,
            series=tuple(
                dataclasses.replace(s, specimen="") for s in prob.series if s.specimen == sp.name
            ),
            options=prob.options,
            name=sp.name,
        )
        for sp in prob.specimens
    ]
    return pooled, separate


def timed(fn) -> tuple[float, float, object]:
    """(first call [s], second call [s], the second's result)."""
    t0 = time.perf_counter()
    fn()
    t1 = time.perf_counter()
    out = fn()
    return t1 - t0, time.perf_counter() - t1, out


def main(argv: list[str] | None = None) -> None:
    parser = script_parser(__doc__ or "")
    parser.add_argument("--draws", type=int, default=200, help="coverage noise draws")
    args = parser.parse_args(argv)
    prob, opts, _ = sj.load_campaign(ROOT / "fit" / "specimens.toml")
    meta = json.loads((ROOT / "data" / "specimens" / "truth.json").read_text())
    truth, clean = truth_and_clean(prob, meta)
    pooled, separate = without_specimens(prob)

    cost = {}
    first, second, joint = timed(lambda: sj.fit(prob, **opts))
    cost["joint"] = dict(first_s=first, second_s=second, parameters=len(prob.free))
    print(f"joint: {first:.1f} s, then {second:.1f} s", flush=True)
    first, second, pool = timed(lambda: sj.fit(pooled, **opts))
    cost["pooled"] = dict(
        first_s=first,
        second_s=second,
        parameters=len(pooled.free),
        chi2=pool.chi2_data,
        dof=pool.dof,
        p_value=pool.p_value,
    )
    print(f"pooled: {first:.1f} s, then {second:.1f} s", flush=True)
    first, second, _ = timed(lambda: [sj.fit(p, **opts) for p in separate])
    cost["separate"] = dict(first_s=first, second_s=second, parameters=3 * len(separate))
    print(f"separate: {first:.1f} s, then {second:.1f} s", flush=True)
    # the estimation alone (starts, curvature, populations; no profiles): best of 3 warm
    bare = dict(opts, profile=False)
    for name, p in (("joint", prob), ("pooled", pooled)):
        sj.fit(p, **bare)
        runs = []
        for _ in range(3):
            t0 = time.perf_counter()
            sj.fit(p, **bare)
            runs.append(time.perf_counter() - t0)
        cost[name]["no_profiles_s"] = min(runs)
        print(f"{name} without profiles: {min(runs):.2f} s", flush=True)

    small = prob.replace(n_axial=8, n_bending=4)
    t0 = time.perf_counter()
    cov = sj.coverage_study(
        small,
        {k: np.float64(v) for k, v in truth.items()},
        clean,
        n_draws=args.draws,
        seed=11,
        profile=False,
        chunk=2,
        max_steps=200,
    )
    print(f"coverage: {time.perf_counter() - t0:.1f} s", flush=True)
    write_results(
        args.out,
        "specimens.json",
        dict(
            machine=machine(),
            truth=truth,
            population_truth=meta["population"],
            fit=joint.to_json(),
            cost=cost,
            coverage=cov.to_json(),
            coverage_modes="8/4",
        ),
    )


if __name__ == "__main__":
    main()
