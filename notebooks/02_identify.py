# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 02 — Identifying E, λ̄ and the eccentricity from data
#
# The literature the paper surveys disagrees by a factor of two (wave speed 100 vs 191 ft/s,
# first axial resonance 10 vs 44 Hz). Here we fit each camp, then both together, then a
# synthetic drop test computed by the independent finite-difference solver, and read the
# uncertainty and identifiability verdicts. `SPINEJAX_SMOKE=1` runs a reduced version.

# %%
import json
import os
from pathlib import Path

from spinejax import fit, format_fit, load_campaign

SMOKE = os.environ.get("SPINEJAX_SMOKE") == "1"
# the repository: up from this script's folder or, in Jupyter, from the working directory
# (the notebook's folder, here or in the docs), the first folder that holds fit/ and uq/
HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
ROOT = next(p for p in (HERE, *HERE.parents) if (p / "fit").is_dir() and (p / "uq").is_dir())
if SMOKE:  # said in the output, so that a page of smoke-mode results reads as one
    print(
        "smoke mode (SPINEJAX_SMOKE=1): one camp, and the drop test on a coarse model with "
        "one start and Wald intervals only; a quick run of the same code, not its results"
    )

# %% [markdown]
# ## The two literature camps, and both together

# %%
CAMPS = ("literature_soft", "literature_both", "non_identifiable")
for name in CAMPS[:1] if SMOKE else CAMPS:  # smoke: one camp runs the same code
    problem, opts, _ = load_campaign(ROOT / "fit" / f"{name}.toml")
    res = fit(problem, **opts)
    print(f"== {name}")
    print(format_fit(res))  # spinejax fit's table: warnings first, then each verdict

# %% [markdown]
# ## A synthetic drop test (data from the finite-difference solver)

# %%
problem, opts, _ = load_campaign(ROOT / "fit" / "synthetic_drop.toml")
if SMOKE:  # a coarse model, one start, Wald intervals only (no profiles)
    problem = problem.replace(n_axial=8, n_bending=4)  # SolveOptions fields by name
    opts = dict(opts, multistart=1, profile=False)
res = fit(problem, **opts)
truth = json.loads((ROOT / "data" / "synthetic_drop_truth.json").read_text())["truth_si"]
for k in problem.names:
    lo, hi = res.profile95[k] if opts.get("profile", True) else res.wald95[k]
    print(
        f"{k:<8} estimate {res.estimate[k]:.5g}  truth {truth[k]:.5g}  95 % [{lo:.5g}, {hi:.5g}]"
        f"  {res.verdict[k]}"
    )
print(f"chi2 = {res.chi2_data:.1f} for {res.dof} dof, p = {res.p_value:.2f}")
