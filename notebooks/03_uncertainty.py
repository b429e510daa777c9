# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 03 - Uncertainty: how sure is the paper's 20 G answer?
#
# The 1970 paper solved one "compromised set of constants". The literature it quotes spans a
# factor of two in wave speed (100 to 191 ft/s) and of four in the disc and vertebra moduli,
# so the honest question is how much its answers move over that spread, and which property
# moves them. This notebook
#
# 1. reads the shipped spec `uq/paper_20g.toml` (the paper's case with every property
#    uncertain, medians at the paper's table),
# 2. computes local sensitivities d ln(output) / d ln(property) at the paper's point by
#    forward-mode AD through the solve, as numbers and as time histories,
# 3. propagates the distributions by Monte Carlo (peak fibre stress, its bending share, the
#    forces, the probability that the stress exceeds an uncertain strength), and
# 4. ranks the properties globally with Sobol indices.
#
# The same runs are available from the shell: `spinejax sensitivity uq/paper_20g.toml` and
# `spinejax mc uq/paper_20g.toml --n 4096 --out mc20`; see `docs/uncertainty.md`.
#
# **Smoke mode.** With `SPINEJAX_SMOKE=1` the notebook runs with few modes, a 10 ms window and
# small sample sizes (under a minute on two CPU cores); the numbers are then only a check that
# everything runs. Without it, it uses the spec as shipped (32 / 16 modes, 40 ms).

# %%
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from spinejax import (
    format_summary,
    load_spec,
    local_sensitivity,
    plot_global,
    plot_local_series,
    run_mc,
    sobol_analysis,
)

SMOKE = os.environ.get("SPINEJAX_SMOKE") == "1"
# the repository: up from this script's folder or, in Jupyter, from the working directory
# (the notebook's folder, here or in the docs), the first folder that holds fit/ and uq/
HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
ROOT = next(p for p in (HERE, *HERE.parents) if (p / "fit").is_dir() and (p / "uq").is_dir())
OUT = Path(os.environ.get("SPINEJAX_NB_OUT") or tempfile.mkdtemp(prefix="spinejax-nb03-"))
OUT.mkdir(parents=True, exist_ok=True)

spec = load_spec(ROOT / "uq" / "paper_20g.toml")
if SMOKE:
    spec = spec.replace_model(n_axial=6, n_bending=3, duration="10 ms", n_save=41, rtol=1e-7)
N_MC = 64 if SMOKE else 4096
N_SOBOL = 16 if SMOKE else 512
CHUNK = 64 if SMOKE else 512  # one chunk shape: one compile for the Monte Carlo and Sobol
T0 = time.time()
print(f"smoke mode: {SMOKE}; outputs in {OUT}")
print(f"model: {spec.model}")


def show(path):
    """Display a PNG inline under Jupyter; print its path in a plain run."""
    try:
        from IPython import get_ipython
        from IPython.display import Image, display

        if get_ipython() is not None:
            display(Image(filename=str(path)))
            return
    except ImportError:
        pass
    print(f"figure: {path}")


# %% [markdown]
# ## The inputs
#
# Each uncertain property with its distribution (display units), and the failure criterion.

# %%
for inp in spec.inputs:
    label, f = inp.display_unit(spec.units)
    print(
        f"{inp.name:>9}: {inp.dist.describe(label, f):<70} median {inp.dist.median() * f:.4g} "
        f"{label}"
    )
print(f"failure: {spec.failure.output} > strength")

# %% [markdown]
# ## Local sensitivities at the paper's point
#
# `local_sensitivity` differentiates the whole solve with `jax.jacfwd` (diffrax's
# `ForwardMode`): one forward solve carries the tangents of every input. The elasticity
# d ln(output) / d ln(input) says by how many per cent the output moves for one per cent
# change of the input. Only what the spec makes uncertain is differentiated (its fixed
# values are held); `d` (the extreme-fibre distance, not in the paper) follows r as
# d = sqrt(3) r, as in the Monte Carlo, so it has no column of its own.

# %%
t = time.time()
loc = local_sensitivity(spec)
print(f"local sensitivities in {time.time() - t:.1f} s")
names = loc.inputs
outs = [
    "peak_max_stress",
    "peak_stress_total",
    "bending_share",
    "peak_base_force",
    "peak_head_force",
    "peak_deflection",
]
print(f"{'':>20}" + "".join(f"{n:>9}" for n in names))
for o in outs:
    e = loc.elasticity[o]
    print(
        f"{o:>20}" + "".join(f"{e[n]:>+9.2f}" if e[n] is not None else f"{'-':>9}" for n in names)
    )

# %% [markdown]
# The time histories p dy(t)/dp / max|y| show *when* a property matters: E and the mass
# terms set the axial wave (its arrival and reflections), Y0 and r the growth of the bow.

# %%
show(plot_local_series(spec, loc, OUT / "local_timeseries.png"))

# %% [markdown]
# ## Monte Carlo
#
# `run_mc` samples the inputs (seeded), solves every sample (vmapped and sharded over the
# devices, chunk by chunk, each chunk saved to parquet so an interrupted run resumes), and
# summarizes. Statistics are over the successful solves; samples that leave the model's
# validity range (slope 0.5 rad, strain 10 %) are counted. At 20 G, as the paper's own case
# shows, every sample leaves that range before 40 ms: the numbers are the model's, over the
# paper's window, and `uq/paper_20g_valid.toml` repeats them with each peak taken only while the
# sample is still inside the theory.

# %%
t = time.time()
mc = run_mc(spec, N_MC, OUT / "mc", seed=1, chunk=CHUNK, progress=False)
summary = mc.summary
print(f"{N_MC} samples in {time.time() - t:.1f} s")
print(format_summary(summary))
c = summary.counts
print(
    f"failed: {c['failed']} {c['failed_by_reason']}; outside validity: {c['invalid']} "
    f"{c['invalid_by_reason']}"
)

# %%
st = summary.outputs["peak_max_stress"].stats
q = st["quantiles"]
print(
    f"peak fibre stress, the column's maximum: mean {st['mean']:.0f} +- {st['mean_se']:.0f} "
    "psi (MC SE), "
    f"90 % of samples between {q['q05']['value']:.0f} and {q['q95']['value']:.0f} psi"
)
ex = summary.exceedance
print(ex.headline)  # says whether it is a bound (censored peaks) and gives the interval
show(OUT / "mc" / "histograms.png")
show(OUT / "mc" / "ecdf.png")

# %% [markdown]
# ## Which property matters: Sobol indices
#
# Saltelli's design with Jansen's estimators: S1 is the share of the output's variance that
# an input explains alone, ST the share it takes part in (interactions included), both with
# bootstrap 95 % intervals. The failure strength changes no model output, so its rows are not
# solved again.

# %%
t = time.time()
sob = sobol_analysis(spec, N_SOBOL, seed=2, n_boot=500, chunk=CHUNK)
print(
    f"Sobol: {sob.evaluations} solves in {time.time() - t:.1f} s "
    f"({sob.base_rows_dropped_failed} base rows dropped for failed solves)"
)
for o in ("peak_max_stress", "peak_stress_total", "peak_base_force", "load_ratio"):
    v = sob.outputs[o]
    if v.indices is None:
        print(o, v.note)
        continue
    ind = v.indices
    row = ", ".join(
        f"{k} {ind[k].ST:.2f} [{ind[k].ST_ci[0]:.2f}, {ind[k].ST_ci[1]:.2f}]"
        for k in v.ranking_by_ST[:4]
    )
    print(f"{o:>18}  ST: {row}")

# %%
show(plot_global(spec, sob, OUT / "sobol.png"))

# %% [markdown]
# ## Three rankings side by side
#
# The local elasticity scaled by each input's spread (sd of ln x) is a first-order estimate of
# its contribution; the Monte Carlo's rank correlations and the Sobol totals are global. Where
# they disagree the response is nonlinear over the spread (the 20 G case is: dynamic
# buckling bounded only by stretching).

# %%
rc = summary.rank_correlations["peak_max_stress"]
xs = {}
df = mc.samples  # the sample table, as in samples.parquet
for k in rc:
    xs[k] = float(np.std(np.log(df[k])))
ind = sob.outputs["peak_max_stress"].indices or {}
print(f"{'input':>8}{'elast x sd(ln)':>16}{'Spearman':>10}{'Sobol ST':>10}")
for k in sorted(rc, key=lambda k: -abs(rc[k] or 0)):
    e = loc.elasticity["peak_max_stress"].get(k)
    lin = e * xs[k] if e is not None else float("nan")
    stv = ind[k].ST if k in ind else float("nan")
    print(f"{k:>8}{lin:>+16.3f}{rc[k]:>+10.2f}{stv:>10.2f}")
print(f"total time {time.time() - T0:.1f} s")
