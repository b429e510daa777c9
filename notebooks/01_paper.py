# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 01 — The 1970 curved-spine paper, reproduced
#
# The paper's figures are lost from our copy, so we recompute Figs. 2–4 from its equations
# (1)–(4) and its table of constants, and set the numbers beside its claims
# (docs/paper_comparison.md has the full discussion). Set `SPINEJAX_SMOKE=1` for a fast run
# with fewer modes (what CI does).

# %%
import os
import tempfile
from pathlib import Path

import numpy as np

import spinejax as sj

SMOKE = os.environ.get("SPINEJAX_SMOKE") == "1"
# one options object for every solve: 40 ms, 401 saved times, pinned ends by default
options = sj.SolveOptions(n_axial=8, n_bending=6) if SMOKE else sj.SolveOptions()
props = sj.Properties.paper_1970()
if SMOKE:  # said in the output, so that a page of smoke-mode numbers reads as one
    print(
        "smoke mode (SPINEJAX_SMOKE=1): 8 axial / 6 bending modes; the numbers below differ "
        "by a few per cent from the converged ones (32/32) of docs/paper_comparison.md"
    )
print(f"c = sqrt(E/mu) = {float(props.wave_speed) / 0.3048:.1f} ft/s (paper: 120 ft/s)")
print(
    f"lumped spring-mass frequency = {float(props.lumped_axial_frequency()):.2f} Hz"
    " (paper: 13.5 Hz)"
)
print(f"continuum rod first axial mode = {float(props.axial_frequency()):.2f} Hz")

# %% [markdown]
# ## The 10 G and 20 G responses, curved and straight

# %%
runs = {}
for gz in (10, 20):
    runs[gz, "curved"] = sj.simulate(props, sj.constant(gz), options=options)
    runs[gz, "straight"] = sj.simulate(props.replace(Y0=0.0), sj.constant(gz), options=options)

# The headline stress is the largest compressive fibre stress over the whole column (either
# fibre, `max_stress`, with where it is, `max_stress_x`), within the theory (`valid`); the
# mid-span value the paper discusses is beside it.
for (gz, kind), r in runs.items():
    c = r.columns("imperial")
    ok = np.asarray(r.valid)
    i = int(np.argmax(np.where(ok, c["max_stress_psi"], -np.inf)))
    print(
        f"{gz:>2} G {kind:<8} peak base force {c['base_force_lbf'].max():7.0f} lbf, "
        f"fibre stress over the column (in theory) {c['max_stress_psi'][i]:6.0f} psi at "
        f"x = {c['max_stress_x_in'][i]:.2f} in, {c['t_ms'][i]:.1f} ms; mid-span peak "
        f"{c['midspan_stress_total_psi'].max():6.0f} psi; "
        f"deflection at 40 ms {c['midspan_deflection_in'][-1]:.2f} in"
    )

# %% [markdown]
# ## Figures 2–4

# %%
# (Jupyter shows the figure under the cell; a script without a display draws with Agg)
import matplotlib.pyplot as plt

fig, ax = plt.subplots(1, 3, figsize=(13, 3.6), constrained_layout=True)
for gz in (10, 20):
    c = runs[gz, "curved"].columns("imperial")
    ax[0].plot(c["t_ms"], c["midspan_deflection_in"], label=f"{gz} G deflection")
    ax[0].plot(c["t_ms"], c["axial_shortening_in"], "--", label=f"{gz} G shortening")
for kind, ls in (("curved", "-"), ("straight", ":")):
    c = runs[20, kind].columns("imperial")
    ax[1].plot(c["t_ms"], c["base_force_lbf"], ls, label=f"base, {kind}")
    ax[1].plot(c["t_ms"], c["head_force_lbf"], ls, label=f"head, {kind}")
c = runs[20, "curved"].columns("imperial")
for k, label in (
    ("anterior", "anterior (concave) fibre"),
    ("axial", "axial part P/A"),
    ("bending", "bending part |M| d / I"),
):
    ax[2].plot(c["t_ms"], c[f"midspan_stress_{k}_psi"], label=label)
titles = [
    "Fig. 2 mid-span deflection [in]",
    "Fig. 3 axial force, 20 G [lbf]",
    "Fig. 4 anterior mid-span fibre stress, 20 G [psi]",
]
for a, t in zip(ax, titles):
    a.set_title(t)
    a.set_xlabel("t [ms]")
    a.legend(fontsize=7)
# a copy on disk: in SPINEJAX_NB_OUT (made if missing), else the system's temporary folder
out = Path(os.environ.get("SPINEJAX_NB_OUT") or tempfile.gettempdir())
out.mkdir(parents=True, exist_ok=True)
fig.savefig(out / "01_paper.png", dpi=90)

# %% [markdown]
# ## Validity
# The slope leaves the moderate-rotation range (`sj.SLOPE_LIMIT` = 0.5 rad) well inside the
# 40 ms window at 20 G: results after that time are flagged in `Response.valid` and in the
# CLI's summary.

# %%
r = runs[20, "curved"]
t_bad = np.asarray(r.t)[~np.asarray(r.valid)]
print(f"slope limit {sj.SLOPE_LIMIT} rad, axial strain limit {sj.STRAIN_LIMIT:.0%}")
print("first invalid time at 20 G:", f"{t_bad[0] * 1e3:.1f} ms" if t_bad.size else "none")

# %% [markdown]
# ## The numbers of docs/paper_comparison.md, and the DRI
# `sj.paper_numbers` turns the four responses into the per-level table that
# `spinejax paper` writes to `paper_summary.json`, with the Stech-Payne DRI (`sj.dri`) of
# each pulse.

# %%
curved = {float(gz): runs[gz, "curved"] for gz in (10, 20)}
straight = {float(gz): runs[gz, "straight"] for gz in (10, 20)}
numbers = sj.paper_numbers(curved, straight, props, "imperial")
for level, n in numbers.items():
    b = n["base_force_max"]
    print(
        f"{level}: base force max {b['curved']:.0f} {b['unit']} curved vs "
        f"{b['straight']:.0f} straight; bending share at 40 ms "
        f"{n['bending_share']['at_end']['share']:.0%}; DRI {n['dri']['value']:.2f} G"
    )
