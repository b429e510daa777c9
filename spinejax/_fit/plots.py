"""The figures of a fit: data against the fit, the profile likelihoods, the correlation."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._misc import new_figure
from .result import FitResult
from .uncertainty import CHI2_95_1DOF

FIGURES = ("fit.png", "profiles.png", "correlation.png")


def plot_fit(res: FitResult, path: str | Path) -> None:
    """Scalar residuals in sigma (one bar per observation) and each series channel's data
    (with sigma as error bars) against the fitted model, in SI."""
    problem = res.problem
    ns = len(problem.scalars)
    nax = (1 if ns else 0) + sum(len(s.channels) for s in problem.series)
    fig, axes = new_figure(1, max(nax, 1), (8, 4.5))
    axes = axes[0]
    k = 0
    if ns:
        ax = axes[k]
        rel = (res.data[:ns] - res.predictions[:ns]) / res.sigma[:ns]
        ax.bar(range(ns), rel)
        ax.set_xticks(
            range(ns), [d.id for d in problem.scalars], rotation=30, ha="right", fontsize=7
        )
        ax.axhline(0, color="k", lw=0.5)
        ax.set_ylabel("(data - model) / sigma")
        ax.set_title("scalar observations")
        k += 1
    off = ns
    for s in problem.series:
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
    fig.savefig(path, dpi=110)


def plot_profiles(res: FitResult, path: str | Path) -> None:
    """Delta chi^2 against each parameter [SI], with the 95 % line and the estimate."""
    names = res.problem.names
    fig, axes = new_figure(1, len(names), (3.2 * len(names), 3))
    for ax, n in zip(axes[0], names, strict=True):
        p = res.parameters[n]
        if p.profile.values:
            ax.plot(p.profile.values, p.profile.delta_chi2, "o-", ms=3)
        ax.axhline(CHI2_95_1DOF, color="r", ls="--", lw=0.8, label="95 % (3.84)")
        ax.axvline(p.estimate, color="k", lw=0.5)
        ax.set_xlabel(f"{n} [SI]")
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


def plot_all(res: FitResult, folder: str | Path) -> None:
    """Write ``FIGURES`` (fit.png, profiles.png, correlation.png) into ``folder``."""
    folder = Path(folder)
    plot_fit(res, folder / "fit.png")
    plot_profiles(res, folder / "profiles.png")
    plot_correlation(res, folder / "correlation.png")
