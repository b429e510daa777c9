"""What a design says: the check of its predicted SEs against refits of simulated noisy
experiments (``spread_check``), the terminal table, design.csv and design.png."""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import CampaignError
from .._misc import new_figure
from .design import Design, DesignResult, SetScore, _null_directions, candidate_jacobians, score
from .optimise import solve_batch


@dataclasses.dataclass(frozen=True)
class SpreadCheck:
    """Predicted against empirical spread: ``ids`` the candidate set; ``n_draws`` noisy
    experiments, ``n_converged`` of them refitted to convergence (only those count);
    ``predicted``: name -> relative SE from F_S (no priors); ``empirical``: name -> the
    sample sd of ln(estimate) over the converged refits; ``ratio`` empirical / predicted."""

    ids: tuple[str, ...]
    n_draws: int
    n_converged: int
    predicted: dict[str, float]
    empirical: dict[str, float]

    @property
    def ratio(self) -> dict[str, float]:
        """name -> empirical / predicted (1 where the linearisation holds)."""
        return {n: self.empirical[n] / self.predicted[n] for n in self.predicted}


def spread_check(
    design: Design, ids: list[str] | tuple[str, ...], *, n_draws: int = 50, seed: int = 0
) -> SpreadCheck:
    """Simulate ``n_draws`` experiments of the candidate set ``ids``: Gaussian noise (each
    datum's sigma) added to the model's own predictions at the nominal point, each refitted
    by Levenberg-Marquardt (``optimise.solve_batch``: one vmapped batch, started at the
    nominal point, at most 100 steps); compare the sd of ln(estimate) with the predicted
    relative SE of the same set without priors (the priors' means would have to be drawn
    too). Agreement is expected where the problem is close to linear over +-2 SE."""
    if isinstance(n_draws, bool) or not isinstance(n_draws, int) or n_draws < 2:
        raise CampaignError(f"n_draws: got {n_draws!r}, expected an integer >= 2")
    unknown = [i for i in ids if i not in {c.id for c in design.candidates}]
    if unknown or not ids:
        raise CampaignError(f"ids: got {list(ids)!r}, expected candidate ids of the design")
    free = tuple(dataclasses.replace(f, prior_mean=None, prior_sd=None) for f in design.free)
    sub = design.replace(
        free=free, candidates=tuple(c for c in design.candidates if c.id in ids), use_priors=False
    )
    problem, order = sub.problem()
    preds, jacs = candidate_jacobians(sub)
    J = np.concatenate([jacs[c.id] for c in sub.candidates])
    _, _, se, _ = score((J.T @ J)[None])
    z0 = problem.z0()
    clean = jnp.asarray(np.concatenate([preds[cid] for cid, _ in order]))
    _, s = problem.data_vector()
    noise = jax.random.normal(jax.random.PRNGKey(seed), (n_draws, s.size)) * jnp.asarray(s)[None]
    fits = solve_batch(
        problem.residuals(np.asarray(clean)),
        jnp.broadcast_to(z0, (n_draws, z0.shape[0])),
        data=clean[None, :] + noise,
        chunk=n_draws,
        max_steps=100,
    )
    ok, zs = np.asarray(fits.ok), np.asarray(fits.z)
    lnx = np.log(np.stack([np.asarray(f.from_z(zs[:, i])) for i, f in enumerate(free)], axis=1))
    emp = np.std(lnx[ok], axis=0, ddof=1) if ok.sum() > 1 else np.full(len(free), np.nan)
    return SpreadCheck(
        ids=tuple(ids),
        n_draws=n_draws,
        n_converged=int(ok.sum()),
        predicted={f.key: float(se[0, i]) for i, f in enumerate(free)},
        empirical={f.key: float(emp[i]) for i, f in enumerate(free)},
    )


def _pct(v: float) -> str:
    return "inf" if not math.isfinite(v) else f"{100 * v:.3g}"


def format_design(res: DesignResult) -> str:
    """The terminal table: the nominal point, each candidate alone, the best set of each
    size, all together, the recommendation and the parameters no set identifies. Relative
    SEs in %, log det of F in ln x (dimensionless)."""
    d = res.design
    names = d.names
    nominal = ", ".join(f"{f.key} = {f.fmt(f.start)}" for f in d.free)
    lines = [
        f"{d.name}: nominal {nominal}; target relative SE {_pct(d.target_relative_se)} %",
        f"Fisher information in ln x (relative SE = sqrt(diag F^-1)); search: {res.search}",
        "",
    ]
    width = max(12, *(len(c.id) for c in d.candidates))
    head = f"{'set':<{width}} {'n data':>6} {'log det F':>10} {'rank':>5}"
    head += "".join(f" {n + ' [%]':>12}" for n in names)

    def row(label: str, s: SetScore) -> str:
        ld = "-inf" if not math.isfinite(s.log_det) else f"{s.log_det:.4g}"
        out = f"{label:<{width}} {s.n_data:>6} {ld:>10} {f'{s.rank}/{len(names)}':>5}"
        return out + "".join(f" {_pct(s.relative_se[n]):>12}" for n in names)

    lines.append("candidates")
    for c in d.candidates:
        lines.append(f"  {c.id:<{width}} {c.describe()}; sigma {c.shown_sigma()}")
    lines += ["", "each candidate alone (predicted relative SE of each free parameter)", head]
    for s in res.singles:
        lines.append(row(s.ids[0], s))
    lines += ["", "best set of each size (D-optimality)"]
    for size, s in res.best_of_size().items():
        lines.append(f"  {size}: " + " + ".join(s.ids))
        lines.append(row(f"  (size {size})", s))
    lines += ["", row("all together", res.full), ""]
    if res.recommended is None:
        name, worst = res.full.worst
        lines.append(
            f"recommended: none meets the target; all together leave {name} at "
            f"{_pct(worst)} % (> {_pct(d.target_relative_se)} %)"
        )
    else:
        r = res.recommended
        name, worst = r.worst
        what = " + ".join(r.ids) or "the priors alone"
        lines.append(
            f"recommended: {what} ({r.n_data} data): worst relative SE {_pct(worst)} % "
            f"({name}) <= {_pct(d.target_relative_se)} %"
        )
    if res.unidentifiable:
        for n, why in res.unidentifiable.items():
            lines.append(f"not identifiable by any combination: {n}: {why}")
    else:
        lines.append("every free parameter is identifiable by some combination")
    return "\n".join(lines)


def format_set(res: DesignResult, ids: list[str] | tuple[str, ...]) -> str:
    """One line for the set ``ids``: its rank and the predicted relative SE of each
    parameter [%], then, where it leaves a null direction, which parameters it loads on."""
    s = res.score_set(ids)
    se = ", ".join(f"{n} {_pct(v)} %" for n, v in s.relative_se.items())
    line = f"set {' + '.join(ids)}: rank {s.rank}/{len(s.relative_se)}; relative SE {se}"
    f_set = sum((res.fisher[i] for i in ids), res.prior_fisher)
    for text, loads in _null_directions(res.design, f_set):
        w = ", ".join(f"{n} {v:.3g}" for n, v in loads.items())
        line += f"\n  not identifiable: {', '.join(loads)} (loadings {w}): {text}"
    return line


def write_design_csv(path: str | Path, res: DesignResult) -> None:
    """design.csv: one row per scored set (the ranking's order): ``set`` (ids joined by
    '+'), ``size``, ``n_data``, ``log_det`` (ln x), ``rank``, ``meets_target`` (0/1),
    ``worst``, then ``rel_se_<name>`` per free parameter (inf when not identifiable)."""
    names = res.design.names
    target = res.design.target_relative_se
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["set", "size", "n_data", "log_det", "rank", "meets_target", "worst"]
            + [f"rel_se_{n}" for n in names]
        )
        for s in res.ranking:
            w.writerow(
                [
                    "+".join(s.ids),
                    len(s.ids),
                    s.n_data,
                    repr(s.log_det),
                    s.rank,
                    int(s.meets(target)),
                    s.worst[0],
                ]
                + [repr(s.relative_se[n]) for n in names]
            )


def plot_design(res: DesignResult, path: str | Path) -> None:
    """design.png: predicted relative SE [%] of each free parameter (log scale; a parameter
    not identified drawn at the top, hatched) for each candidate alone, the best set of
    each size and all together, with the target as a line."""
    from matplotlib.patches import Patch  # matplotlib loads only when a figure is drawn

    d = res.design
    sets = [(s.ids[0], s) for s in res.singles]
    n = len(d.candidates)
    sets += [(f"best {k}", s) for k, s in res.best_of_size().items() if 1 < k < n]
    if n > 1:
        sets.append(("all", res.full))
    finite = [v for _, s in sets for v in s.relative_se.values() if math.isfinite(v)]
    top = 100 * max(finite + [d.target_relative_se]) * 3
    fig, axes = new_figure(1, 1, (max(6.0, 0.9 * len(sets) + 2), 4.2))
    ax = axes[0, 0]
    k = len(d.names)
    w = 0.8 / k
    handles = []
    for i, name in enumerate(d.names):
        vals = np.array([100 * s.relative_se[name] for _, s in sets])
        inf = ~np.isfinite(vals)
        x = np.arange(len(sets)) + (i - (k - 1) / 2) * w
        bars = ax.bar(x, np.where(inf, top, vals), w, color=f"C{i}")
        handles.append(Patch(color=f"C{i}", label=name))
        for b, bad in zip(bars, inf):
            if bad:
                b.set_hatch("//")
                b.set_alpha(0.4)
    handles.append(ax.axhline(100 * d.target_relative_se, color="k", ls="--", lw=1, label="target"))
    ax.set_yscale("log")
    ax.set_ylim(top=top * 1.05)
    ax.set_xticks(
        range(len(sets)), [label for label, _ in sets], rotation=30, ha="right", fontsize=7
    )
    ax.set_ylabel("predicted relative SE [%] (hatched: not identifiable)")
    rec = res.recommended
    said = "none meets the target" if rec is None else " + ".join(rec.ids) or "the priors"
    ax.set_title(f"{d.name}: recommended {said}", fontsize=9)
    ax.legend(handles=handles, fontsize=7)
    fig.savefig(path, dpi=110)
