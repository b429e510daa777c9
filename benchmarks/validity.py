"""How far the moderate-rotation model drifts from exact kinematics (issue 15, item 5).

Runs the paper's cases (constant 10 G and 20 G, 40 ms, pinned, the paper's constants) with
spinejax (default options) and with the geometrically exact planar elastica of
tests/reference_elastica.py (independent numpy/scipy code, exact rotations and stretch), and
measures the model's error on the headline outputs against three candidate validity
criteria: the maximum slope (what ``Response.valid`` reads), the slope change from the bow,
and the maximum axial strain.

    .venv/bin/python benchmarks/validity.py [--n-cells 256] [--quick]

Writes benchmarks/results/validity.json (the summary), validity.npz beside it (the time
series, SI) and docs/validity.png. About 6 minutes on one core
(the 256-cell elastica is ~45 s per 40 ms case; four cases, their 128-cell checks, two
linear runs and two model variants).

Error measure: |model - elastica| / (running peak of |elastica| up to that time), per saved
time (the pointwise relative error is meaningless where a channel crosses zero); for the
location of the maximum stress, |dx| / L. The elastica's own discretisation error is
measured the same way (n_cells against n_cells / 2) and reported beside it.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import spinejax as sj

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(HERE))
from bench import machine  # noqa: E402
from reference_elastica import elastica_solve  # noqa: E402  # pyright: ignore[reportMissingImports]

CHANNELS = (
    "midspan_deflection",
    "base_force",
    "head_force",
    "midspan_force",
    "midspan_moment",
    "midspan_stress_total",
    "midspan_stress_anterior",
    "max_stress",
)
HEADLINE = ("midspan_deflection", "base_force", "midspan_stress_total", "max_stress")
CRITERIA = {
    "slope": "model max |y'| [rad] (what Response.valid reads)",
    "slope_exact": "elastica max |theta| [rad]",
    "slope_change": "model max |y' - y0'| [rad]",
    "strain": "model max axial strain [-]",
}
SLOPE_BINS = (0.0, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.4, 1.7)
TAUS = (0.01, 0.02, 0.05, 0.10)


def to_si(el: dict, p) -> dict:
    """The elastica's non-dimensional outputs in the model's SI units."""
    r, F, E = float(p.r), float(p.force_unit), float(p.E)
    out = {
        "midspan_deflection": el["midspan_deflection"] * r,
        "midspan_moment": el["midspan_moment"] * F * r,
        "max_stress_x": el["max_stress_x"] * r,
        "max_slope": el["max_slope"],
        "max_slope_change": el["max_slope_change"],
        "max_strain": el["max_strain"],
    }
    for k in ("base_force", "head_force", "midspan_force"):
        out[k] = el[k] * F
    for k in ("midspan_stress_total", "midspan_stress_anterior", "max_stress"):
        out[k] = el[k] * E
    return out


def model_slope_change(resp, p) -> np.ndarray:
    """max_x |y' - y0'| of the model from its bending coordinates (pinned sine modes
    sqrt(2) sin(j pi x / L), exact derivative), on 1025 stations."""
    Y = np.asarray(resp.bending_coords)
    nb = Y.shape[1]
    Yrest = np.zeros(nb)
    Yrest[0] = float(p.Y0_nd) / np.sqrt(2.0)
    xi = np.linspace(0.0, 1.0, 1025)
    j = np.arange(1, nb + 1) * np.pi
    dpsi = np.sqrt(2.0) * np.cos(np.outer(xi, j)) * j / float(p.L_nd)
    return np.max(np.abs((Y - Yrest) @ dpsi.T), axis=1)


def errors(model: dict, ref: dict, L: float) -> dict:
    """Per-time errors: relative to the running peak of |ref|; |dx| / L for the location.
    NaN at the start-up, while a channel's running peak is below 10 % of its window
    maximum (a channel that is still ~0 is not a validity question)."""
    out = {}
    for k in CHANNELS:
        run = np.maximum.accumulate(np.abs(ref[k]))
        live = run >= 0.1 * run[-1]
        with np.errstate(invalid="ignore", divide="ignore"):
            out[k] = np.where(live, np.abs(model[k] - ref[k]) / run, np.nan)
    out["max_stress_x"] = np.abs(model["max_stress_x"] - ref["max_stress_x"]) / L
    return out


def first_crossing(err, crit, tau):
    """The criterion's value at the first (live) time the error passes tau; None if never."""
    idx = np.nonzero(np.nan_to_num(err, nan=0.0) > tau)[0]
    return None if idx.size == 0 else float(crit[idx[0]])


def _fin(x):
    """A float for JSON, None for NaN (start-up times, where no error is defined)."""
    x = float(x)
    return None if np.isnan(x) else x


def nanmax(v):
    v = np.asarray(v)
    return None if np.all(np.isnan(v)) else float(np.nanmax(v))


def run_case(p, gz, n_cells, coarse=True):
    t0 = time.perf_counter()
    resp = sj.simulate(p, sj.constant(gz))
    t_model = time.perf_counter() - t0
    ts = np.asarray(resp.t)
    t_nd = ts / float(p.time_unit)
    args = (float(p.L_nd), float(p.lam_nd), float(p.Y0_nd), gz * sj.G0 / float(p.accel_unit))
    d_r = float(p.d / p.r)
    els = {}
    timings = {}
    for n in (n_cells, n_cells // 2) if coarse else (n_cells,):
        t0 = time.perf_counter()
        els[n] = to_si(elastica_solve(*args, t_nd, n_cells=n, d_over_r=d_r, rtol=1e-9), p)
        timings[n] = time.perf_counter() - t0
    model = {k: np.asarray(getattr(resp, k)) for k in CHANNELS + ("max_stress_x",)}
    crit = {
        "slope": np.asarray(resp.max_slope),
        "slope_exact": els[n_cells]["max_slope"],
        "slope_change": model_slope_change(resp, p),
        "strain": np.asarray(resp.max_strain),
    }
    return dict(ts=ts, model=model, els=els, crit=crit, t_model=t_model, t_el=timings, args=args)


def summarize(case, n_cells, L):
    ref = case["els"][n_cells]
    err = errors(case["model"], ref, L)
    disc = errors(case["els"][n_cells // 2], ref, L) if (n_cells // 2) in case["els"] else None
    crit = case["crit"]
    t_ms = case["ts"] * 1e3
    s = crit["slope"]
    above = np.nonzero(s > 0.5)[0]
    i05 = int(above[0]) if above.size else None
    out = {
        "t_ms_slope_0.5": None if i05 is None else float(t_ms[i05]),
        "slope_at_40ms": float(s[-1]),
        "slope_exact_at_40ms": float(crit["slope_exact"][-1]),
        "slope_change_at_40ms": float(crit["slope_change"][-1]),
        "max_strain_window": float(np.max(crit["strain"])),
        "elastica_max_strain_window": float(np.max(ref["max_strain"])),
        "channels": {},
    }
    for k in CHANNELS + ("max_stress_x",):
        e = err[k]
        c = {
            "error_at_40ms": _fin(e[-1]),
            "max_error_window": nanmax(e),
            "elastica_discretisation_error_max": None if disc is None else nanmax(disc[k]),
            "elastica_discretisation_error_at_40ms": None if disc is None else _fin(disc[k][-1]),
        }
        if i05 is not None:
            c["error_at_slope_0.5"] = _fin(e[i05])
            c["max_error_slope_le_0.5"] = nanmax(e[: i05 + 1])
            c["max_error_slope_gt_0.5"] = nanmax(e[i05:])
        bins = {}
        for lo, hi in zip(SLOPE_BINS[:-1], SLOPE_BINS[1:]):
            m = (s > lo) & (s <= hi)
            if m.any() and nanmax(e[m]) is not None:
                bins[f"{lo:.1f}-{hi:.1f}"] = nanmax(e[m])
        c["max_error_by_slope_bin"] = bins
        if k != "max_stress_x":
            c["threshold"] = {
                f"{tau:g}": {name: first_crossing(e, crit[name], tau) for name in CRITERIA}
                for tau in TAUS
            }
        out["channels"][k] = c
    out["channels"]["max_stress_x"]["abs_error_at_40ms_in"] = float(
        abs(case["model"]["max_stress_x"][-1] - ref["max_stress_x"][-1]) / 0.0254
    )
    out["max_stress_x_at_40ms_in"] = {
        "model": float(case["model"]["max_stress_x"][-1] / 0.0254),
        "elastica": float(ref["max_stress_x"][-1] / 0.0254),
    }
    return out, err


def variants(p, gz, n_cells, ts):
    """Model-definition sensitivity of the exact rod at O(b^2) and O(strain): the column's
    mass as mu A L (density 'chord') and the bending strain per deformed length."""
    t_nd = ts / float(p.time_unit)
    args = (float(p.L_nd), float(p.lam_nd), float(p.Y0_nd), gz * sj.G0 / float(p.accel_unit))
    d_r = float(p.d / p.r)
    out = {}
    for name, kw in (
        ("chord_density", {"density": "chord"}),
        ("deformed_curvature", {"bending": "deformed"}),
    ):
        out[name] = to_si(
            elastica_solve(*args, t_nd, n_cells=n_cells, d_over_r=d_r, rtol=1e-9, **kw), p
        )
    return out


def linear_floor(p, n_cells):
    """The bow alone: the same comparison at 0.2 G (linear response, slope change < 1e-2 rad),
    where the model's error is that of the rest geometry, O(b^2) with b = pi Y0 / L."""
    case = run_case(p, 0.2, n_cells, coarse=False)
    err = errors(case["model"], case["els"][n_cells], float(p.L))
    out = {
        k: {"max_error_window": nanmax(err[k]), "error_at_40ms": _fin(err[k][-1])} for k in CHANNELS
    }
    out["max_slope_change"] = float(np.max(case["crit"]["slope_change"]))
    return out, err, case


#: The cases: name -> (bow Y0 [in], level [G]). The paper's bow (b = pi Y0 / L = 0.35 rad)
#: at the paper's two levels, and a quarter of it (b = 0.087 rad) at 20 G and 30 G, where the
#: rest geometry's own O(b^2) error is ~16x smaller, so that the error of the large
#: rotations shows alone.
CASES = {
    "paper_20G": (2.0, 20.0),
    "paper_10G": (2.0, 10.0),
    "small_bow_20G": (0.5, 20.0),
    "small_bow_30G": (0.5, 30.0),
}
LABELS = {
    "midspan_deflection": "mid-span deflection",
    "base_force": "base force",
    "midspan_stress_total": "mid-span stress (max fibre)",
    "max_stress": "column max stress",
}


def plot(cases, errs, floors, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(16, 9))
    colors = dict(zip(HEADLINE, ("C0", "C1", "C2", "C3")))
    style = {"paper_20G": "-", "paper_10G": "--", "small_bow_20G": "-", "small_bow_30G": "--"}
    panels = [
        (axes[0, 0], ("paper_20G", "paper_10G"), "slope", "model max slope |y'| [rad]"),
        (axes[0, 1], ("paper_20G", "paper_10G"), None, "time [ms]"),
        (axes[0, 2], ("paper_20G", "paper_10G"), "slope_change", "model max |y' - y0'| [rad]"),
        (axes[1, 0], ("small_bow_20G", "small_bow_30G"), "slope", "model max slope |y'| [rad]"),
        (axes[1, 1], ("small_bow_20G", "small_bow_30G"), None, "time [ms]"),
        (axes[1, 2], tuple(CASES), "strain", "model max axial strain [-]"),
    ]
    for ax, names, ck, xl in panels:
        for name in names:
            case = cases[name]
            x = case["ts"] * 1e3 if ck is None else case["crit"][ck]
            ls = style[name] if ck != "strain" else ("-" if "20G" in name else "--")
            for k in HEADLINE:
                lw = 0.8 if (ck == "strain" and name.startswith("small")) else 1.3
                ax.semilogy(
                    x, errs[name][k], ls, color=colors[k], lw=lw, label=f"{LABELS[k]}, {name}"
                )
            if ck is None:
                i = np.nonzero(case["crit"]["slope"] > 0.5)[0]
                if i.size:
                    ax.axvline(x[i[0]], color="k", ls=style[name], lw=0.8)
                    ax.text(
                        x[i[0]],
                        1.5e-4,
                        f" slope 0.5 rad ({name})",
                        rotation=90,
                        va="bottom",
                        fontsize=7,
                    )
                fl = floors["paper" if name.startswith("paper") else "small_bow"]
                if name in ("paper_20G", "small_bow_20G"):
                    for k in HEADLINE:
                        ax.semilogy(x, fl[k], ":", color=colors[k], lw=1.0)
        if ck == "slope":
            ax.axvline(0.5, color="k", lw=0.8)
        for tau in (0.01, 0.05, 0.10):
            ax.axhline(tau, color="0.6", lw=0.6, ls=":")
        ax.set_xlabel(xl)
        ax.set_ylabel("|model - elastica| / running peak")
        ax.set_ylim(1e-4, 2)
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_title("paper's bow (b = 0.35 rad): 20 G solid, 10 G dashed", fontsize=9)
    axes[0, 1].set_title("dotted: the same at 0.2 G (linear: the bow's own error)", fontsize=9)
    axes[1, 0].set_title("quarter bow (b = 0.087 rad): 20 G solid, 30 G dashed", fontsize=9)
    axes[1, 1].set_title("dotted: quarter bow at 0.2 G (linear)", fontsize=9)
    axes[1, 2].set_title("all four cases (20 G solid; thin: quarter bow)", fontsize=9)
    h, lab = axes[0, 0].get_legend_handles_labels()
    axes[0, 0].legend(h, lab, fontsize=6, ncol=2, loc="lower right")
    h, lab = axes[1, 0].get_legend_handles_labels()
    axes[1, 0].legend(h, lab, fontsize=6, ncol=2, loc="lower right")
    fig.suptitle(
        "Moderate-rotation model (spinejax defaults) vs geometrically exact elastica "
        "(tests/reference_elastica.py), pinned, 40 ms"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def _git_state() -> dict:
    """HEAD and whether spinejax/ had uncommitted changes when this ran (provenance)."""
    import subprocess

    def git(*args):
        try:
            return subprocess.run(
                ["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=10
            ).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return None

    status = git("status", "--porcelain", "--", "spinejax")
    return {"head": git("rev-parse", "HEAD"), "spinejax_dirty": bool(status)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-cells", type=int, default=256)
    ap.add_argument("--quick", action="store_true", help="64 cells (smoke run)")
    ap.add_argument("--out", default=str(HERE / "results" / "validity.json"))
    ap.add_argument("--fig", default=str(ROOT / "docs" / "validity.png"))
    a = ap.parse_args(argv)
    n = 64 if a.quick else a.n_cells
    t_start = time.perf_counter()
    cases, errs, summary = {}, {}, {}
    props = {}
    for name, (y0_in, gz) in CASES.items():
        p = sj.Properties.paper_1970(Y0=f"{y0_in} in")
        props[name] = p
        cases[name] = run_case(p, gz, n)
        summary[name], errs[name] = summarize(cases[name], n, float(p.L))
        summary[name]["Y0_in"], summary[name]["gz"] = y0_in, gz
        summary[name]["bow_slope_b"] = float(np.pi * p.Y0 / p.L)
        summary[name]["elastica_seconds"] = {str(k): v for k, v in cases[name]["t_el"].items()}
        print(f"{name} done: elastica {cases[name]['t_el']}", flush=True)
    floors, floor_err = {}, {}
    for key, case_name in (("paper", "paper_20G"), ("small_bow", "small_bow_20G")):
        floors[key], floor_err[key], _ = linear_floor(props[case_name], n // 2)
    # model-definition sensitivity (paper, 20 G): the model against each variant of the
    # exact rod, and the variant against the default one
    var = variants(props["paper_20G"], 20.0, n // 2, cases["paper_20G"]["ts"])
    L = float(props["paper_20G"].L)
    sens = {}
    for name, ref in var.items():
        e = errors(cases["paper_20G"]["model"], ref, L)
        e_base = errors(cases["paper_20G"]["els"][n // 2], ref, L)
        sens[name] = {
            k: {
                "model_error_at_40ms": _fin(e[k][-1]),
                "variant_vs_default_at_40ms": _fin(e_base[k][-1]),
                "variant_vs_default_max": nanmax(e_base[k]),
            }
            for k in CHANNELS
        }
    # consistency of each criterion across load levels: a good criterion gives the same
    # threshold at both levels of a bow
    consistency = {}
    for k in HEADLINE:
        consistency[k] = {}
        for tau in TAUS:
            consistency[k][f"{tau:g}"] = {
                crit: {
                    name: summary[name]["channels"][k]["threshold"][f"{tau:g}"][crit]
                    for name in CASES
                }
                for crit in CRITERIA
            }
    # the spread (max / min over the cases) of each criterion's threshold value: the most
    # consistent criterion has the smallest spread. Only (channel, tau) pairs that every case
    # passes after its start-up (criterion above the rest value) are counted.
    spread = {}
    for k in HEADLINE:
        for tau in TAUS:
            row = consistency[k][f"{tau:g}"]
            vals = {c: [v for v in row[c].values()] for c in CRITERIA}
            if any(v is None for vs in vals.values() for v in vs):
                continue
            spread[f"{k} {tau:g}"] = {
                c: float(max(v) / max(min(v), 1e-12)) for c, v in vals.items()
            }
    result = {
        "what": "spinejax (moderate rotation, default options) vs the exact elastica "
        "(tests/reference_elastica.py, Reissner bending strain, arc-length density), pinned, "
        "paper's constants with the bow Y0 and level of each case, 40 ms",
        "error_measure": "|model - elastica| / running peak of |elastica|, counted once the "
        "running peak passes 10 % of the window's (location: |dx| / L)",
        "n_cells": n,
        "criteria": CRITERIA,
        "cases": summary,
        "linear_floor_0.2G": floors,
        "criterion_consistency": consistency,
        "criterion_spread": spread,
        "model_definition_sensitivity_paper_20G": sens,
        "seconds": time.perf_counter() - t_start,
        "spinejax_version": sj.__version__,
        "git": _git_state(),
        "machine": machine(),
    }
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(result, indent=1, allow_nan=False))
    plot(cases, errs, floor_err, a.fig)
    series = {}
    for name, case in cases.items():
        series[f"{name}/t"] = case["ts"]
        for k in CHANNELS + ("max_stress_x",):
            series[f"{name}/model/{k}"] = case["model"][k]
            series[f"{name}/elastica/{k}"] = case["els"][n][k]
        for k, v in case["crit"].items():
            series[f"{name}/criterion/{k}"] = v
    np.savez_compressed(Path(a.out).with_suffix(".npz"), **series)
    print(
        json.dumps(
            {
                g: {k: c["channels"][k].get("error_at_slope_0.5") for k in HEADLINE}
                for g, c in summary.items()
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
