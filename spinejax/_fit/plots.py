"""The figures of a fit: data against the fit, the profile likelihoods, the correlation."""

from __future__ import annotations

import contextlib
import logging
import warnings
from pathlib import Path

import numpy as np

from .._misc import new_figure
from .._outputs.response import CHANNELS
from .._units import display_unit
from .data_files import channel_column
from .posterior import Posterior
from .profiles import CHI2_95_1DOF
from .result import FitResult

FIGURES = ("fit.png", "profiles.png", "correlation.png")


def plot_fit(res: FitResult, path: str | Path) -> None:
    """The scalar observations, each measured value +- sigma and the fitted model's value
    divided by the measured value's size (so that wave speeds, frequencies and moduli share one
    axis), the residual in sigma written beside each; an exactly determined fit (dof <= 0:
    no residual degrees of freedom) says so on that panel. Then each series channel's data
    (with sigma as error bars) against the fitted model, in the unit of the data file's
    column (SI for a series built without one)."""
    problem = res.problem
    ns = len(problem.scalars)
    nax = (1 if ns else 0) + sum(len(s.channels) for s in problem.series)
    fig, axes = _grid(nax, max([len(s.channels) for s in problem.series] or [1]), (8, 4.5))
    k = 0
    if ns:
        ax = axes[k]
        d, m, sg = res.data[:ns], res.predictions[:ns], res.sigma[:ns]
        scale = np.where(d != 0, np.abs(d), sg)  # a measured 0 is shown in sigma
        x = np.arange(ns)
        ax.errorbar(x, d / scale, yerr=sg / scale, fmt="o", ms=4, label="measured +- sigma")
        ax.plot(x, m / scale, "x", color="C3", ms=8, mew=2, label="model")
        for i in range(ns):
            ax.annotate(
                f"{(m[i] - d[i]) / sg[i]:+.2g} sigma",
                (x[i], m[i] / scale[i]),
                xytext=(6, 0),
                textcoords="offset points",
                fontsize=7,
                va="center",
            )
        ax.set_xticks(x, [o.id for o in problem.scalars], rotation=30, ha="right", fontsize=7)
        ax.set_xlim(-0.5, ns - 0.5)
        ax.set_ylabel("value / |measured|")
        ax.set_title("scalar observations")
        if res.dof <= 0:
            what = (
                "the model passes through the data"
                if res.consistent
                else "the model cannot match them"
            )
            ax.text(
                0.5,
                0.02,
                f"dof = {res.dof}: as many parameters as data, no residual\n"
                f"degrees of freedom (no chi2 test); {what}",
                transform=ax.transAxes,
                ha="center",
                va="bottom",
                fontsize=7,
            )
        ax.legend(fontsize=7, loc="upper right")
        k += 1
    off = ns
    for s in problem.series:
        for ch, v in s.channels.items():
            ax = axes[k]
            m = res.predictions[off : off + len(v)]
            label, f = _column_unit(s.columns.get(ch), ch)
            ax.errorbar(
                s.times * 1e3, v * f, yerr=s.sigmas[ch] * f, fmt=".", ms=3, lw=0.5, label="data"
            )
            ax.plot(s.times * 1e3, m * f, "-", label="fit")
            ax.set_xlabel("t [ms]")
            ax.set_ylabel(f"{ch} [{label}]")
            ax.set_title(f"{s.id}: {ch}", fontsize=8)
            ax.legend(fontsize=7)
            off += len(v)
            k += 1
    for ax in axes[k:]:
        ax.set_axis_off()
    fig.savefig(path, dpi=110)


def _grid(n: int, per_row: int, small: tuple[float, float]):
    """A figure of ``n`` panels and its axes, flat: one row of them at size ``small`` when
    n <= 4, else rows of ``per_row`` (a specimen campaign: a series to a row)."""
    if n <= 4:
        fig, axes = new_figure(1, max(n, 1), small)
    else:
        rows = -(-n // per_row)
        fig, axes = new_figure(rows, per_row, (3.3 * per_row, 2.5 * rows + 0.4))
    return fig, list(axes.flat)


def _column_unit(column: str | None, ch: str) -> tuple[str, float]:
    """(label, factor from SI) of a data column's unit suffix; SI without a column."""
    if column is None:
        return display_unit(CHANNELS[ch][0], "si")[0] or "SI", 1.0
    _, to_si = channel_column(column)
    return column[len(ch) + 1 :].replace("_", " "), 1.0 / to_si


def plot_profiles(res: FitResult, path: str | Path) -> None:
    """Delta chi^2 against each parameter in the campaign's unit, with the 95 % line, the
    estimate and the interval's ends."""
    names = res.problem.names
    if len(names) <= 4:
        fig, axes = new_figure(1, len(names), (3.2 * len(names), 3))
    else:
        rows = -(-len(names) // 4)
        fig, axes = new_figure(rows, 4, (12.8, 2.9 * rows))
    axes = list(axes.flat)
    for ax in axes[len(names) :]:
        ax.set_axis_off()
    for ax, n in zip(axes, names, strict=False):
        p = res.parameters[n]
        label, f = p.shown
        if p.profile.values:
            ax.plot(np.asarray(p.profile.values) * f, p.profile.delta_chi2, "o-", ms=3)
        for end in p.profile.interval:
            if end is not None:
                ax.axvline(end * f, color="r", lw=0.5, ls=":")
        ax.axhline(CHI2_95_1DOF, color="r", ls="--", lw=0.8, label="95 % (3.84)")
        ax.axvline(p.estimate * f, color="k", lw=0.5)
        ax.set_xlabel(f"{n} [{label}]" if label else n)
        ax.set_ylabel("Delta chi2")
        ax.set_title(p.verdict.label, fontsize=8)
        ax.legend(fontsize=7)
    fig.savefig(path, dpi=110)


def plot_correlation(res: FitResult, path: str | Path) -> None:
    """The parameter correlation matrix, with its values written in."""
    names = res.problem.names
    corr = np.asarray(res.correlation)
    fig, axes = new_figure(1, 1, (4, 3.5))
    ax = axes[0, 0]
    im = ax.imshow(corr, vmin=-1, vmax=1, cmap="RdBu_r")
    ax.set_xticks(range(len(names)), names)
    ax.set_yticks(range(len(names)), names)
    for i in range(len(names)):
        for j in range(len(names)):
            ax.text(j, i, f"{float(corr[i, j]):.2f}", ha="center", va="center", fontsize=8)
    fig.colorbar(im, ax=ax)
    ax.set_title("parameter correlation")
    fig.savefig(path, dpi=110)


def plot_all(res: FitResult, folder: str | Path) -> list[str]:
    """Write ``FIGURES`` into ``folder``: fit.png, profiles.png (only when profiles were
    computed) and correlation.png. Returns the names written."""
    folder = Path(folder)
    written = ["fit.png"]
    plot_fit(res, folder / "fit.png")
    if any(p.profile.values for p in res.parameters.values()):
        plot_profiles(res, folder / "profiles.png")
        written.append("profiles.png")
    plot_correlation(res, folder / "correlation.png")
    return [*written, "correlation.png"]


@contextlib.contextmanager
def _corner_warnings():
    """corner writes its warnings to the root logger (``logging.warning``: "Too few points
    to create valid contours"), which a notebook shows as a bare 'WARNING:root:' line or
    not at all: they are taken off the root logger while corner draws and raised as one
    ``UserWarning`` each, naming plot_posterior and what to do."""
    seen: list[str] = []

    def keep(record: logging.LogRecord) -> bool:
        seen.append(record.getMessage())
        return False  # not logged

    root = logging.getLogger()
    root.addFilter(keep)
    try:
        yield
    finally:
        root.removeFilter(keep)
    for msg in dict.fromkeys(seen):  # each once
        hint = " (too few draws for the 2-D densities: sample more)" if "few" in msg else ""
        warnings.warn(f"plot_posterior: corner: {msg}{hint}", UserWarning, stacklevel=4)


def plot_posterior(post: Posterior, path: str | Path) -> None:
    """The corner plot of the draws (``corner``) in the campaign's units: each parameter's
    histogram with its 2.5, 50 and 97.5 % quantiles, and each pair's 2-D density."""
    import corner
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    names = list(post.parameters)
    k = len(names)
    cols, labels = [], []
    for n in names:
        p = post.parameters[n]
        label, f = p.shown
        cols.append(np.asarray(p.samples).ravel() * f)
        labels.append(f"{n} [{label}]" if label else n)
    size = max(2.6 * k, 3.0)
    fig = Figure(figsize=(size, size))
    FigureCanvasAgg(fig)
    fig.subplots(k, k, squeeze=False)
    with _corner_warnings():
        corner.corner(
            np.column_stack(cols),
            labels=labels,
            quantiles=[0.025, 0.5, 0.975],
            show_titles=True,
            title_fmt=".4g",
            fig=fig,
        )
    fig.text(  # in the empty upper-right triangle, clear of the titles
        0.97,
        0.97,
        f"NUTS: {post.num_chains} chains x {post.num_samples} draws\n"
        f"max R-hat {max(post.rhat.values()):.3f}, min ESS {min(post.ess.values()):.0f}\n"
        f"dashed: 2.5, 50, 97.5 %",
        ha="right",
        va="top",
        fontsize=9,
    )
    fig.savefig(path, dpi=110)
