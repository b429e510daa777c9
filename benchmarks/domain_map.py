"""The model's domain, measured: for half-sine seat pulses of 50-200 ms at 10-30 G (and the
paper's constant pulse), when each kinematics leaves its theory and which limit it hits.

    .venv/bin/python benchmarks/domain_map.py [--out benchmarks/results]
    .venv/bin/python benchmarks/domain_map.py --plot-only   # redraw from the stored JSON

The paper's column (its table, pinned ends, rigid seat), each run lasting the pulse plus
20 ms (the constant pulse: 100 ms), saved every 0.2 ms:
- moderate rotation (the modal model, ``accuracy=3e-3``): its theory holds while the slope
  |y'| <= 0.5 rad and the axial strain <= 10 % (``Response.valid``);
- exact kinematics (the elastica, 64 segments, rtol 1e-6): while the tangent's angle
  |theta| <= pi/2 (past it the column folds back towards the seat) and the strain <= 10 %.
  64 segments at rtol 1e-6 put the exit within one saved interval (0.11 ms) of 128 segments
  at rtol 1e-8 (constant 20 G, half-sines of 100 ms at 20 G and 50 ms at 10 G: checked).
Writes ``domain_map.json`` (each case: the first time outside the theory [ms] or None, the
limit hit first: slope, fold (exact) or strain, the solve's success) and draws
``docs/figures/domain_map.png`` from it; docs/model.md's tables are written from the JSON by
docs/tables.py.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

DURATIONS_MS = (50, 75, 100, 125, 150, 175, 200)
LEVELS_G = (10, 15, 20, 25, 30)
CONSTANT_RUN_MS = 100.0
N_SAVE = 1101  # one shape for every run: the durations are traced, nothing recompiles
FIGURE = Path(__file__).resolve().parents[1] / "docs" / "figures" / "domain_map.png"

KINEMATICS = {
    "moderate": dict(accuracy=3e-3),
    "exact": dict(kinematics="exact", n_segments=64, rtol=1e-6, atol=1e-8),
}


def exit_of(r, strain_limit: float) -> tuple[float | None, str]:
    """(first saved time outside the theory [ms] or None, the limit crossed first there)."""
    t_ms = np.asarray(r.t) * 1e3
    valid = np.asarray(r.valid)
    if valid.all():
        return None, "none"
    i = int(np.argmin(valid))
    slope = float(np.asarray(r.max_slope)[i]) > r.slope_limit
    strain = float(np.asarray(r.max_strain)[i]) > strain_limit
    limit = "slope" if slope else "strain" if strain else "failed solve"
    if limit == "slope" and r.kinematics == "exact":
        limit = "fold"  # the exact chain's angle past a quarter turn
    return float(t_ms[i]), limit


def measure() -> dict:
    from bench import commit, machine

    import spinejax as sj

    props = sj.Properties.paper_1970()
    cases = [("constant", None, g) for g in LEVELS_G]
    cases += [("half-sine", d, g) for d in DURATIONS_MS for g in LEVELS_G]
    rows = []
    for kin, kw in KINEMATICS.items():
        for shape, dur, gz in cases:
            pulse = sj.constant(gz) if dur is None else sj.half_sine(gz, f"{dur} ms")
            run_ms = CONSTANT_RUN_MS if dur is None else dur + 20.0
            t0 = time.perf_counter()
            r = sj.simulate(props, pulse, duration=f"{run_ms} ms", n_save=N_SAVE, throw=False, **kw)
            t_exit, limit = exit_of(r, sj.STRAIN_LIMIT)
            rows.append(
                dict(
                    kinematics=kin,
                    pulse=shape,
                    duration_ms=dur,
                    gz=gz,
                    run_ms=run_ms,
                    exit_ms=t_exit,
                    limit=limit,
                    ok=bool(np.asarray(r.ok)),
                )
            )
            print(
                f"{kin:<9} {shape:<9} {dur or '-':>4} ms {gz:>2} G: "
                + (f"leaves at {t_exit:6.1f} ms ({limit})" if t_exit is not None else "inside")
                + f"  [{time.perf_counter() - t0:.1f} s]",
                flush=True,
            )
    return dict(machine=machine(), commit=commit(), rows=rows)


def plot(doc: dict, path: Path = FIGURE) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = ["const", *(str(d) for d in DURATIONS_MS)]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    for ax, kin in zip(axes, KINEMATICS, strict=True):
        grid = np.full((len(LEVELS_G), len(cols)), np.nan)
        marks = {}
        for r in doc["rows"]:
            if r["kinematics"] != kin:
                continue
            j = 0 if r["duration_ms"] is None else 1 + DURATIONS_MS.index(r["duration_ms"])
            i = LEVELS_G.index(r["gz"])
            grid[i, j] = np.nan if r["exit_ms"] is None else r["exit_ms"]
            marks[i, j] = r
        ax.set_facecolor("0.85")  # a run that stays inside its theory throughout: grey
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis_r", vmin=0, vmax=120)
        for (i, j), r in marks.items():
            inside = r["exit_ms"] is None
            text = "inside" if inside else f"{r['exit_ms']:.0f}\n{r['limit']}"
            ax.text(
                j, i, text, ha="center", va="center", fontsize=6.5, color="k" if inside else "w"
            )
        ax.set_xticks(range(len(cols)), cols)
        ax.set_yticks(range(len(LEVELS_G)), [str(g) for g in LEVELS_G])
        ax.set_xlabel("half-sine duration [ms]")
        ax.set_title(
            {
                "moderate": "moderate rotation: |y'| <= 0.5 rad, strain <= 10 %",
                "exact": "exact kinematics: |theta| <= pi/2, strain <= 10 %",
            }[kin],
            fontsize=9,
        )
    axes[0].set_ylabel("peak [G]")
    fig.colorbar(im, ax=axes, label="first time outside the theory [ms]")
    fig.suptitle(
        "When the paper's column leaves each theory, in ms from the pulse's start (pinned, rigid"
        " seat; const: the paper's constant pulse; grey: inside throughout)",
        fontsize=9,
    )
    fig.savefig(path, dpi=110, bbox_inches="tight")
    print("wrote", path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--plot-only", action="store_true", help="redraw from the stored JSON")
    a = ap.parse_args()
    path = Path(a.out) / "domain_map.json"
    if a.plot_only:
        doc = json.loads(path.read_text())
    else:
        from bench import write_results

        doc = measure()
        write_results(a.out, "domain_map.json", doc)
    plot(doc)


if __name__ == "__main__":
    main()
