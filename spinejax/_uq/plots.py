"""The figures of a Monte Carlo run (matplotlib's Agg canvas, no pyplot)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._misc import new_figure
from .spec import Spec
from .statistics import McSummary


def axis_label(name: str, unit: str) -> str:
    """'name [unit]', or the name alone for a dimensionless quantity."""
    return f"{name} [{unit}]" if unit else name


def plot_all(spec: Spec, df, summary: McSummary, out_dir: str | Path) -> list[Path]:
    """histograms.png, ecdf.png and scatter.png of a finished run; returns the paths."""
    out_dir = Path(out_dir)
    return [
        plot_histograms(spec, df, summary, out_dir / "histograms.png"),
        plot_ecdf(spec, df, summary, out_dir / "ecdf.png"),
        plot_scatter(spec, df, summary, out_dir / "scatter.png"),
    ]


def plot_histograms(spec: Spec, df, summary: McSummary, path) -> Path:
    """A histogram of every output (valid and invalid samples stacked), with the median
    and the 5 % / 95 % quantiles."""
    names = list(spec.outputs)
    ncols = min(3, len(names))
    nrows = -(-len(names) // ncols)
    fig, axes = new_figure(nrows, ncols, (4.2 * ncols, 3.2 * nrows))
    ok = df["ok"].to_numpy(bool)
    valid = df["valid"].to_numpy(bool)
    for ax, name in zip(axes.flat, names):
        e = summary.outputs[name]
        x = df[name].to_numpy(float) * e.si_to_unit
        good = ok & np.isfinite(x)
        data = [x[good & valid], x[good & ~valid]]
        if good.sum() and np.ptp(x[good]) > 0:
            ax.hist(
                data,
                bins=min(50, max(10, int(np.sqrt(good.sum())))),
                stacked=True,
                color=["tab:blue", "tab:orange"],
                label=["valid throughout", "left validity range"],
            )
        else:
            ax.axvline(x[good][0] if good.any() else 0.0, color="tab:blue")
        st = e.stats
        if "quantiles" in st:
            for q, ls in (("q05", ":"), ("q50", "--"), ("q95", ":")):
                ax.axvline(st["quantiles"][q]["value"], color="k", ls=ls, lw=1)
        if spec.failure is not None and name == spec.failure.output:
            _strength_marks(ax, spec, df, ok, e.si_to_unit)
        ax.set_xlabel(axis_label(name, e.unit))
        ax.set_ylabel("samples")
    for ax in list(axes.flat)[len(names) :]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7)
    if spec.failure is not None and spec.failure.output in names[1:]:  # its strength marks
        axes.flat[names.index(spec.failure.output)].legend(fontsize=7)
    c = summary.counts
    fig.suptitle(
        f"{spec.title}: {c['ok']} of {c['total']} samples ok, {c['invalid']} left the "
        "validity range (dashed: median, dotted: 5 % / 95 %)",
        fontsize=9,
    )
    fig.savefig(path, dpi=110)
    return Path(path)


def _strength_marks(ax, spec: Spec, df, ok, factor: float) -> None:
    """The failure strength on the histogram of its output: a red line at a fixed strength,
    a red band over the 5-95 % range of a sampled one (with its median)."""
    assert spec.failure is not None
    if spec.failure.strength is not None:
        ax.axvline(spec.failure.strength * factor, color="tab:red", lw=1.5, label="strength")
        return
    s = df.loc[ok, "strength"].to_numpy(float) * factor
    if s.size:
        lo, mid, hi = np.quantile(s, [0.05, 0.5, 0.95])
        ax.axvspan(lo, hi, color="tab:red", alpha=0.15, lw=0, label="strength, 5-95 %")
        ax.axvline(mid, color="tab:red", lw=1.5, label="strength, median")


def plot_ecdf(spec: Spec, df, summary: McSummary, path) -> Path:
    """The ECDF of the failure output (else the first output) against the strength."""
    name = spec.failure.output if spec.failure is not None else spec.outputs[0]
    e = summary.outputs[name]
    f = e.si_to_unit
    ok = df["ok"].to_numpy(bool)
    x = np.sort(df.loc[ok, name].to_numpy(float) * f)
    x = x[np.isfinite(x)]
    fig, axes = new_figure(1, 1, (6.0, 4.0))
    ax = axes[0, 0]
    if x.size:
        ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=f"ECDF of {name}")
    ex = summary.exceedance
    if spec.failure is not None and ex is not None:
        if spec.failure.strength is not None:
            ax.axvline(spec.failure.strength * f, color="tab:red", label="strength")
        else:
            s = np.sort(df.loc[ok, "strength"].to_numpy(float) * f)
            ax.step(
                s,
                np.arange(1, s.size + 1) / max(s.size, 1),
                where="post",
                color="tab:red",
                label="ECDF of the strength",
            )
        if ex.probability is not None:
            ax.set_title(
                f"P({ex.criterion}) = {ex.probability:.3g} "
                f"(95 % CI {ex.ci[0]:.3g} to {ex.ci[1]:.3g})",
                fontsize=9,
            )
    ax.set_xlabel(axis_label(name, e.unit))
    ax.set_ylabel("cumulative probability")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    return Path(path)


def plot_scatter(
    spec: Spec, df, summary: McSummary, path, n_inputs: int = 3, n_outputs: int = 4
) -> Path:
    """Each output against the inputs it follows most (by Spearman rank correlation)."""
    rc = summary.rank_correlations
    outs = [o for o in spec.outputs if any(v is not None for v in rc[o].values())][:n_outputs]
    ok = df["ok"].to_numpy(bool)
    valid = df["valid"].to_numpy(bool)
    ncols = max(1, min(n_inputs, spec.dim))
    fig, axes = new_figure(max(len(outs), 1), ncols, (3.6 * ncols, 2.9 * max(len(outs), 1)))
    if not outs:
        axes[0, 0].text(0.5, 0.5, "no output varies", ha="center", va="center")
    for r, name in enumerate(outs):
        e = summary.outputs[name]
        y = df[name].to_numpy(float) * e.si_to_unit
        row = {k: v for k, v in rc[name].items() if v is not None}
        ranked = sorted(row, key=lambda k: -abs(row[k]))[:ncols]
        for c in range(ncols):
            ax = axes[r, c]
            if c >= len(ranked):
                ax.set_visible(False)
                continue
            inp = spec.input(ranked[c])
            label, fx = inp.display_unit(spec.units)
            xv = df[inp.name].to_numpy(float) * fx
            ax.scatter(xv[ok & valid], y[ok & valid], s=4, alpha=0.5, color="tab:blue")
            ax.scatter(xv[ok & ~valid], y[ok & ~valid], s=4, alpha=0.5, color="tab:orange")
            ax.set_xlabel(axis_label(inp.name, label))
            ax.set_ylabel(axis_label(name, e.unit), fontsize=8)
            ax.set_title(f"Spearman {row[inp.name]:+.2f}", fontsize=8)
    fig.suptitle(
        "outputs against the inputs they follow most (orange: left the validity range)",
        fontsize=9,
    )
    fig.savefig(path, dpi=110)
    return Path(path)
