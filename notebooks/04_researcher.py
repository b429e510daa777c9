# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 04 — A drop test of my own: from numpy arrays to a posterior and a gradient
#
# Written as a researcher with their own measurements would use spinejax: the drop tower's
# recorded seat acceleration and base load cell are plain numpy arrays (here made with the
# library and 2 % noise added, so the truth is known), fitted for the column's modulus E,
# with the table, a DataFrame of the fitted response, an ArviZ summary of a short posterior
# and the gradient of a peak load. Only public `sj.` names. `SPINEJAX_SMOKE=1` runs a
# coarse model and a very short posterior (a check that everything runs, not an answer).

# %%
import os

import jax
import numpy as np

import spinejax as sj

SMOKE = os.environ.get("SPINEJAX_SMOKE") == "1"
PSI = 6894.757293168361  # Pa, for printing only
# the model's resolution: coarse and loose in smoke mode
MODES = dict(n_axial=4, n_bending=2, rtol=1e-6) if SMOKE else dict(n_axial=16, n_bending=8)
if SMOKE:  # said in the output, so that a page of smoke-mode results reads as one
    print(
        "smoke mode (SPINEJAX_SMOKE=1): 4 axial / 2 bending modes, no profiles, 10 NUTS "
        "draws; a quick run of the same code, not its results"
    )

# %% [markdown]
# ## The measurements (here: made up, with known truth)
#
# A 15 G, 25 ms half-sine seat pulse, recorded at 1 kHz, in SI (seconds, m/s²), and the
# base load cell's force in newtons at 4 kHz. Arrays are SI by contract everywhere in
# spinejax.

# %%
t_pulse = np.linspace(0.0, 0.030, 31)  # s
a_seat = np.where(t_pulse < 0.025, 15 * 9.80665 * np.sin(np.pi * t_pulse / 0.025), 0.0)
pulse = sj.Tabulated.from_arrays(t_pulse, a_seat)  # m/s^2, used at its own amplitude

truth = sj.Properties.paper_1970(E="9000 psi")  # what the "specimen" really is
record = sj.SolveOptions(duration="20 ms", n_save=81, **MODES)
r_true = sj.simulate(truth, pulse, options=record)
rng = np.random.default_rng(7)
t = np.asarray(r_true.t)  # s, shape (81,)
clean = np.asarray(r_true.base_force)  # N
sigma = 0.02 * np.max(np.abs(clean))  # the load cell's noise, N
force = clean + sigma * rng.standard_normal(t.shape)
print(f"{t.size} samples over {t[-1] * 1e3:.0f} ms, peak base force {force.max():.1f} N")

# %% [markdown]
# ## The fit: E from the base force
#
# The rest of the column is the paper's table; E starts at 6000 psi. `format_fit` is the
# table `spinejax fit` prints: estimate, standard error, interval and verdict in psi.

# %%
guess = sj.Properties.paper_1970(E="6000 psi")
problem = sj.Problem(
    base=guess,
    free=(sj.FreeParameter("E", start="6000 psi"),),  # shown in the unit it is written in
    series=(
        sj.SeriesData(
            id="drop-1",
            pulse=pulse,
            times=t,
            channels={"base_force": force},
            sigmas={"base_force": sigma},
        ),
    ),
    options=sj.FIT_OPTIONS.replace(**MODES),
)
res = sj.fit(problem, multistart=1, profile=not SMOKE)
print(sj.format_fit(res))
print(f"truth: E = {float(truth.E) / PSI:.0f} psi")
res

# %% [markdown]
# ## The fitted response as a DataFrame
#
# `Response.to_dataframe` gives the CLI's CSV columns, each named with its unit.

# %%
best = problem.props(res.z)  # the Properties at the best fit (res.estimate: the SI numbers)
fitted = sj.simulate(best, pulse, options=record)
df = fitted.to_dataframe("imperial")
df["measured_base_force_lbf"] = force / 4.4482216152605
print(df[["t_ms", "base_force_lbf", "measured_base_force_lbf", "midspan_deflection_in"]][::10])

# %% [markdown]
# ## A short posterior, summarised by ArviZ
#
# NUTS through the model from the best fit (`sample_posterior`); `format_posterior` is the
# table `spinejax fit --posterior` prints, and `to_arviz()` an ArviZ InferenceData (in psi,
# the unit in each variable's attrs; `pip install spinejax[arviz]`). The smoke run's chains
# are far too short for R-hat or ESS to pass: it only shows the calls.

# %%
draws = dict(num_warmup=10, num_samples=10) if SMOKE else dict(num_warmup=300, num_samples=500)
post = sj.sample_posterior(problem, start=res, num_chains=2, **draws)
print(sj.format_posterior(post))
try:
    import arviz as az

    print(az.summary(post.to_arviz(), kind="all", round_to=4))
except ImportError:
    print("ArviZ is not installed: pip install spinejax[arviz]")

# %% [markdown]
# ## The gradient of a peak
#
# How much does the peak base force move per psi of E? `jax.grad` through the solve (the
# default reverse-mode adjoint), checked against a central difference (which agrees to the
# solver's tolerance over the step: ~1e-3 in smoke mode's loose rtol).

# %%


def peak_force(E):
    return sj.simulate(best.replace(E=E), pulse, options=record).base_force.max()


dF_dE = float(jax.grad(peak_force)(best.E))  # N / Pa
h = 1e-3 * float(best.E)
fd = (float(peak_force(best.E + h)) - float(peak_force(best.E - h))) / (2 * h)
print(f"d(peak base force)/dE = {dF_dE * PSI:.5g} N/psi (central difference {fd * PSI:.5g})")
