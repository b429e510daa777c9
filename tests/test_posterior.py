"""Posterior sampling (NUTS, blackjax): the generic sampler against a linear-Gaussian problem
with an analytic posterior; the synthetic drop test through ``spinejax fit --posterior``
(the truth inside the 95 % credible intervals); the guards and the bad inputs."""

import json
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from blackjax.diagnostics import effective_sample_size
from helpers import run_runtime_bound

from spinejax import OptionError, sample_nuts
from spinejax._cli import main
from spinejax._fit.posterior import guarded

ROOT = Path(__file__).resolve().parents[1]
PSI = 6894.757293168361


def _mc_error(series: np.ndarray) -> float:
    """Monte Carlo standard error of the mean of ``series`` (chains, draws): its sd over the
    square root of its own effective sample size (blackjax's, the chains pooled)."""
    ess = float(effective_sample_size(jnp.asarray(series), 0, 1))
    return float(np.std(series, ddof=1)) / math.sqrt(ess)


@pytest.mark.verification  # NUTS
def test_linear_gaussian_posterior_matches_the_analytic_one():
    # r(z) = (A z - d) / sigma with a flat prior in z: the posterior is exactly normal, with
    # covariance S = (A^T W A)^-1 and mean S A^T W d (W = diag(1 / sigma^2)). A column is
    # made correlated with another (posterior correlation ~ -0.8), so the adapted mass
    # matrix matters.
    rng = np.random.default_rng(0)
    n, k = 12, 3
    A = rng.normal(size=(n, k))
    A[:, 1] += 0.8 * A[:, 0]
    sigma = rng.uniform(0.5, 1.5, n)
    d = 2.0 * rng.normal(size=n)
    W = np.diag(sigma**-2)
    cov = np.linalg.inv(A.T @ W @ A)
    mean = cov @ A.T @ W @ d
    Aj, dj, sj = jnp.asarray(A), jnp.asarray(d), jnp.asarray(sigma)

    def logp(z):
        return -0.5 * jnp.sum(((Aj @ z - dj) / sj) ** 2)

    start = jnp.asarray(mean)[None, :] + 0.1 * jnp.asarray(rng.normal(size=(4, k)))
    ch = sample_nuts(logp, start, num_warmup=300, num_samples=500, seed=1)
    x = ch.positions  # (4, 500, 3)
    assert x.shape == (4, 500, k) and x.dtype == np.float64
    assert ch.divergent.sum() == 0
    assert np.all(ch.rhat < 1.01) and np.all(ch.ess > 400), (ch.rhat, ch.ess)
    # Each estimate is compared with the analytic value in units of its own Monte Carlo
    # standard error: sd / sqrt(ESS) of the series it averages (x_i for a mean, the centred
    # product (x_i - m_i)(x_j - m_j) for a covariance entry), the ESS from the draws
    # (NUTS's ESS for second moments is lower than for means, so each gets its own). Within
    # 4 standard errors: 9 checks of a normal estimate, a false alarm about once in 2000
    # seeds (the seed is fixed).
    m = x.reshape(-1, k).mean(axis=0)
    for i in range(k):
        se = _mc_error(x[..., i])
        assert abs(m[i] - mean[i]) <= 4 * se, (i, m[i], mean[i], se)
    c = x - m
    for i in range(k):
        for j in range(i, k):
            prod = c[..., i] * c[..., j]
            se = _mc_error(prod)
            est = float(prod.mean()) * prod.size / (prod.size - 1)
            assert abs(est - cov[i, j]) <= 4 * se, (i, j, est, cov[i, j], se)


def test_guard_turns_a_failed_density_into_minus_infinity():
    # A log density that is NaN for z < 0 (a failed solve): value -inf, gradient 0, in both
    # gradient modes, and the finite side untouched.
    def logp(z):
        return jnp.where(z[0] < 0, jnp.nan, -0.5 * jnp.sum(z**2))

    for mode in ("reverse", "forward"):
        g = guarded(logp, mode)
        v, dv = jax.value_and_grad(g)(jnp.array([-1.0, 2.0]))
        assert float(v) == -math.inf and np.all(np.asarray(dv) == 0.0)
        v, dv = jax.value_and_grad(g)(jnp.array([1.0, 2.0]))
        assert float(v) == -2.5 and np.allclose(np.asarray(dv), [-1.0, -2.0])


def test_bad_sampler_input_names_the_field():
    with pytest.raises(OptionError, match="initial_positions"):
        sample_nuts(lambda z: -jnp.sum(z**2), jnp.zeros((1, 2)))  # one chain: no R-hat
    with pytest.raises(OptionError, match="num_samples"):
        sample_nuts(lambda z: -jnp.sum(z**2), jnp.zeros((2, 2)), num_samples=0)
    with pytest.raises(OptionError, match="gradient"):
        guarded(lambda z: -jnp.sum(z**2), "sideways")


def _small_drop_campaign(tmp_path: Path) -> Path:
    """fit/synthetic_drop.toml with 8 axial / 4 bending modes (they differ from the FD data
    by < 0.1 sigma) and two starts."""
    text = (ROOT / "fit" / "synthetic_drop.toml").read_text()
    text = text.replace('"../data/synthetic_drop.csv"', repr(str(ROOT / "data/synthetic_drop.csv")))
    text = text.replace("n_axial = 16", "n_axial = 8").replace("n_bending = 8", "n_bending = 4")
    text = text.replace("multistart = 4", "multistart = 2")
    path = tmp_path / "drop.toml"
    path.write_text(text)
    return path


@pytest.mark.verification  # NUTS
def test_cli_posterior_covers_the_synthetic_drop_truth(tmp_path):
    # The shipped synthetic drop test (FD-generated data, 2 % noise) through
    # `spinejax fit --posterior`: the truth (data/synthetic_drop_truth.json) must lie inside
    # each 95 % credible interval. Cost: one forward-mode log-density gradient of this model
    # is ~10-25 ms; 2 vmapped chains x (100 + 200) NUTS steps of ~5 gradients each, and one
    # compile of the program, keep the sampling near a minute (at 120 draws per chain R-hat
    # of E was 1.012, at the 1.01 mark; 200 give it and ESS > 100 room). The run is the
    # console command in its own process, at XLA's default compile flags: it is
    # runtime-bound, 121 s there against 234 s in-process under the suite's, alone on the
    # CI VM (helpers.run_runtime_bound).
    campaign = _small_drop_campaign(tmp_path)
    out = tmp_path / "out"
    argv = ["fit", str(campaign), "--out", str(out), "--no-profile"]
    post = ["--posterior", "--posterior-chains", "2", "--posterior-warmup", "100"]
    proc = run_runtime_bound("-m", "spinejax_cli", *argv, *post, "--posterior-samples", "200")
    doc = json.loads((out / "result.json").read_text())
    block = doc["posterior"]
    assert block["num_chains"] == 2 and block["num_samples"] == 200
    assert block["passed"] and block["divergences"] == 0, block["warnings"]
    truth = json.loads((ROOT / "data" / "synthetic_drop_truth.json").read_text())["truth_si"]
    for n, t in truth.items():
        p = block["parameters"][n]
        lo, hi = p["ci_95"]
        assert lo <= t <= hi, (n, lo, t, hi)
        assert p["rhat"] < 1.01 and p["ess"] > 100
        # beside the Wald interval in result.json, SI and campaign unit alike
        entry = doc["parameters"][n]
        assert entry["posterior_95"] == [lo, hi]
        wlo, whi = entry["wald_95"]
        # a well-determined, nearly linear problem: the credible and Wald intervals agree
        # to within the quantiles' Monte Carlo error (~10 % of the width at ESS ~200)
        assert 0.75 < (hi - lo) / (whi - wlo) < 1.33, (n, lo, hi, wlo, whi)
    e = doc["parameters"]["E"]
    shown = e["in_campaign_unit"]["posterior_95"]
    assert math.isclose(shown[0] * PSI, e["posterior_95"][0], rel_tol=1e-12)
    assert (out / "posterior.png").stat().st_size > 10_000
    table = proc.stdout
    assert "R-hat" in table and "ESS" in table and "diagnostics: pass" in table
    # bad --posterior input is refused before anything is fitted (exit 2)
    assert main([*argv, *post[:1], "--posterior-chains", "1"]) == 2
    assert main([*argv, "--posterior-samples", "10"]) == 2
