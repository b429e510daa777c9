"""The figures of the sensitivity analyses (matplotlib's Agg canvas, no pyplot)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._misc import new_figure
from .._uq import Spec
from .common import output_unit
from .local import LocalSensitivity
from .morris import MorrisResult
from .sobol import SobolResult


def plot_local(spec: Spec, res: LocalSensitivity, path) -> Path:
    """Bar charts of the elasticities of every output (red: inputs uncertain in the spec)."""
    outs = list(res.elasticity)
    ncols = min(3, len(outs))
    nrows = -(-len(outs) // ncols)
    fig, axes = new_figure(nrows, ncols, (4.3 * ncols, 3.0 * nrows))
    for ax, o in zip(axes.flat, outs):
        e = res.elasticity[o]
        names = list(res.ranking[o])[::-1]
        vals = [e[n] for n in names]
        colors = ["tab:red" if n in res.uncertain else "tab:gray" for n in names]
        ax.barh(names, vals, color=colors)
        ax.axvline(0, color="k", lw=0.6)
        ax.set_title(o, fontsize=9)
        ax.set_xlabel("d ln(output) / d ln(input)", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(outs) :]:
        ax.set_visible(False)
    fig.suptitle(
        f"{spec.title}: local sensitivities at the nominal point (red: uncertain in the spec)",
        fontsize=9,
    )
    fig.savefig(path, dpi=110)
    return Path(path)


def plot_local_series(spec: Spec, res: LocalSensitivity, path, top: int = 5) -> Path:
    """The sensitivity time histories p dy(t)/dp / max|y| of each channel (the ``top``
    inputs by their largest magnitude)."""
    chans = res.channels
    fig, axes = new_figure(len(chans), 1, (7.5, 2.2 * len(chans)))
    t_ms = res.t * 1e3
    for ax, c in zip(axes[:, 0], chans):
        s = res.series_sensitivity[c]
        order = np.argsort(-np.max(np.abs(s), axis=0))[:top]
        for j in order:
            ax.plot(t_ms, s[:, j], label=res.inputs[j], lw=1)
        ax.set_ylabel(c.replace("midspan_", ""), fontsize=7)
        ax.axhline(0, color="k", lw=0.5)
        ax.legend(fontsize=6, ncol=top, loc="upper left")
    axes[-1, 0].set_xlabel("t [ms]")
    fig.suptitle("p dy(t)/dp / max|y|: the sensitivity time histories", fontsize=9)
    fig.savefig(path, dpi=110)
    return Path(path)


def plot_global(spec: Spec, res: SobolResult | MorrisResult, path) -> Path:
    """Sobol S1 and ST with their bootstrap intervals, or Morris mu* (display unit), of
    every output that has indices."""
    outs = [o for o, v in res.outputs.items() if v.indices is not None]
    ncols = min(3, max(len(outs), 1))
    nrows = max(1, -(-len(outs) // ncols))
    fig, axes = new_figure(nrows, ncols, (4.3 * ncols, 3.0 * nrows))
    names = res.inputs
    yy = np.arange(len(names))
    for ax, o in zip(axes.flat, outs):
        if isinstance(res, SobolResult):
            ind = res.outputs[o].indices
            assert ind is not None
            for off, key, color in ((-0.2, "S1", "tab:blue"), (0.2, "ST", "tab:orange")):
                v = np.array([getattr(ind[n], key) for n in names], dtype=float)
                ci = np.array([getattr(ind[n], f"{key}_ci") for n in names], dtype=float)
                err = np.abs(np.stack([v - ci[:, 0], ci[:, 1] - v]))
                ax.barh(
                    yy + off,
                    v,
                    height=0.4,
                    color=color,
                    label=key,
                    xerr=err,
                    error_kw={"lw": 0.8},
                )
            ax.set_xlim(-0.05, 1.05)
            ax.set_xlabel("Sobol index (95 % bootstrap CI)", fontsize=8)
        else:
            mind = res.outputs[o].indices
            assert mind is not None
            label, factor, _ = output_unit(spec, o)
            v = np.array([mind[n].mu_star for n in names]) * factor
            conf = np.array([mind[n].mu_star_conf for n in names]) * factor
            ax.barh(yy, v, xerr=conf, color="tab:green", label="mu*")
            ax.set_xlabel(f"Morris mu* [{label or '-'}]", fontsize=8)
        ax.set_yticks(yy, names, fontsize=7)
        ax.set_title(o, fontsize=9)
    for ax in list(axes.flat)[len(outs) :]:
        ax.set_visible(False)
    if outs:
        axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"{spec.title}: {res.method} sensitivity", fontsize=9)
    fig.savefig(path, dpi=110)
    return Path(path)
