"""Morris elementary-effects screening through SALib (the better tool for it), on the
inputs' quantile scale."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._errors import OptionError
from .._misc import to_document
from .._uq import Engine, Spec, censoring_caveat
from .common import analysed_outputs, evaluate_design, require_independent

MORRIS_RANGE = (0.005, 0.995)  # the quantile range Morris' [0, 1] grid is mapped onto
MORRIS_NOTE = (
    "mu_star: mean |elementary effect| per unit of each input's quantile range "
    f"{MORRIS_RANGE[0]:g} to {MORRIS_RANGE[1]:g}, in the output's SI unit"
)
_OMIT_NONE = {"json_omit_none": True}


@dataclass(frozen=True)
class MorrisIndex:
    """One input's Morris statistics for one output, in the output's SI unit per unit of
    the input's quantile range: mean |effect| ``mu_star`` (with its bootstrap half-width
    ``mu_star_conf``), mean effect ``mu``, spread ``sigma``, and ``mu_star_relative``
    (mu_star over the largest mu_star of the output)."""

    mu_star: float
    mu_star_conf: float
    mu: float
    sigma: float
    mu_star_relative: float

    def to_json(self) -> dict[str, Any]:
        return to_document(self)


@dataclass(frozen=True)
class MorrisOutput:
    """One output's screening: ``indices`` by input (None when undefined, ``note`` says
    why) and the inputs ranked by mu_star."""

    indices: dict[str, MorrisIndex] | None = field(default=None, metadata=_OMIT_NONE)
    ranking_by_mu_star: list[str] | None = field(default=None, metadata=_OMIT_NONE)
    note: str | None = field(default=None, metadata=_OMIT_NONE)

    def to_json(self) -> dict[str, Any]:
        return to_document(self)


@dataclass(frozen=True)
class MorrisResult:
    """Morris screening of every output of a spec (``morris_analysis``).

    ``outputs``: ``MorrisOutput`` by output name; ``samples``: the evaluated trajectories
    (pandas DataFrame with a ``trajectory`` column); ``run``: devices, seconds, spec and
    model when it came from ``run_sensitivity``. ``to_json()`` is sensitivity.json."""

    trajectories: int
    trajectories_used: int
    trajectories_dropped_failed: int
    levels: int
    evaluations: int
    inputs: list[str]
    seed: int
    confidence: float
    outputs: dict[str, MorrisOutput]
    caveats: tuple[str, ...] = ()
    samples: Any = field(default=None, repr=False, compare=False, metadata={"json": False})
    run: dict[str, Any] = field(default_factory=dict, metadata={"json_flatten": True})

    method = "morris"

    def to_json(self) -> dict[str, Any]:
        return to_document(
            self,
            first={"method": self.method},
            last={"quantile_range": list(MORRIS_RANGE), "note": MORRIS_NOTE},
        )


def morris_analysis(
    spec: Spec,
    r: int = 20,
    *,
    seed: int = 0,
    levels: int = 4,
    n_boot: int = 1000,
    conf: float = 0.95,
    chunk: int = 256,
    progress: bool = False,
    engine: Engine | None = None,
) -> MorrisResult:
    """Morris screening (SALib) with r trajectories on the quantile scale: the unit grid is
    mapped onto the quantiles ``MORRIS_RANGE`` of each input, so an elementary effect is the
    change of the output per unit of that range. Trajectories with a failed solve are left
    out (counted)."""
    from SALib.analyze import morris as morris_analyze
    from SALib.sample import morris as morris_sample

    require_independent(spec, "morris")
    if not (isinstance(r, int) and r >= 2):
        raise OptionError(f"--n: got {r!r}, expected at least 2 Morris trajectories")
    d = spec.dim
    problem = {"num_vars": d, "names": spec.names, "bounds": [[0.0, 1.0]] * d}
    grid = morris_sample.sample(problem, N=r, num_levels=levels, seed=seed)
    lo, hi = MORRIS_RANGE
    x = spec.transform(lo + (hi - lo) * grid, correlated=False)
    df = evaluate_design(spec, x, chunk=chunk, progress=progress, engine=engine)
    df.insert(1, "trajectory", np.repeat(np.arange(r), d + 1))
    ok = df["ok"].to_numpy(bool).reshape(r, d + 1).all(axis=1)
    keep = np.repeat(ok, d + 1)
    outputs: dict[str, MorrisOutput] = {}
    for name in analysed_outputs(spec):
        y = df[name].to_numpy(float)[keep]
        if ok.sum() < 2 or not np.all(np.isfinite(y)) or np.ptp(y) <= 1e-12 * np.max(np.abs(y)):
            outputs[name] = MorrisOutput(note="too few trajectories, or the output is constant")
            continue
        s = morris_analyze.analyze(
            problem,
            grid[keep],
            y,
            num_resamples=n_boot,
            conf_level=conf,
            num_levels=levels,
            seed=seed,
        )
        top = max(float(v) for v in s["mu_star"]) or 1.0
        entry = {
            inp: MorrisIndex(
                mu_star=float(s["mu_star"][i]),
                mu_star_conf=float(s["mu_star_conf"][i]),
                mu=float(s["mu"][i]),
                sigma=float(s["sigma"][i]),
                mu_star_relative=float(s["mu_star"][i]) / top,
            )
            for i, inp in enumerate(spec.names)
        }
        outputs[name] = MorrisOutput(
            indices=entry,
            ranking_by_mu_star=sorted(spec.names, key=lambda k: -entry[k].mu_star),
        )
    return MorrisResult(
        trajectories=r,
        trajectories_used=int(ok.sum()),
        trajectories_dropped_failed=int((~ok).sum()),
        levels=levels,
        evaluations=len(x),
        inputs=spec.names,
        seed=seed,
        confidence=conf,
        outputs=outputs,
        samples=df,
        caveats=tuple(c for c in [censoring_caveat(df, spec.outputs)] if c),
    )
