"""The population a per-specimen parameter is drawn from: a lognormal, its median and
spread fitted with intervals, from the joint fit of the specimens.

Method (marginal, two-stage, under the fit's Gaussian approximation). The joint fit gives
each specimen's estimate x_s and, from its Gauss-Newton covariance, the covariance C of
u_s = ln x_s (n, n; the shared parameters' uncertainty enters through the correlations).
The population says ln x_s ~ N(m, tau^2) independently; with the fit's likelihood Gaussian
in u (the same Laplace approximation its Wald intervals make) the random effects integrate
out exactly:

    u ~ N(m 1, V),   V = tau^2 I + C.

- tau (the log-sd; the geometric sd is exp(tau)) by restricted maximum likelihood (REML),
  which removes the downward bias of maximum likelihood at few specimens;
- its 95 % interval by the Q-profile method (Viechtbauer 2007, Stat. Med. 26:37): the
  generalised Q(tau) = (u - m_hat 1)^T V^-1 (u - m_hat 1) is chi^2 with n - 1 degrees of
  freedom at the true tau, so {tau: chi2_{0.025} <= Q(tau) <= chi2_{0.975}} covers it at
  95 % exactly under the model;
- the median exp(m) with the Knapp-Hartung interval m_hat +- t_{n-1, 0.975} sqrt(q /
  (1^T V^-1 1)), q = max(Q(tau_hat) / (n - 1), 1) (Knapp & Hartung 2003, Stat. Med.
  22:2693; the floor at 1 is the modification of Roever, Knapp & Friede 2015, BMC Med. Res.
  Methodol. 15:99, which keeps it from being narrower than the known-variance interval):
  the t reference keeps its coverage at five specimens, where a normal one does not.
  Measured by simulation (2,000 data sets of 5): 0.943-0.99 for the median, 0.942-0.948
  for tau, over tau / sigma_s from 0.5 to 30.

Why not the hierarchical posterior by NUTS: it would cost thousands of joint solves, and
under the same Gaussian approximation gives the same answer; this needs none beyond the fit.
The closed-form coverage of both intervals is tested (tests/test_specimens.py).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .._errors import CampaignError

LEVEL = 0.95
METHOD = (
    "marginal (two-stage) under the fit's Gaussian approximation: ln x_s ~ N(m, tau^2 + C); "
    "tau by REML with a Q-profile interval, the median's interval Knapp-Hartung t"
)


@dataclasses.dataclass(frozen=True)
class PopulationFit:
    """The fitted population of per-specimen parameter ``name`` over ``specimens``:
    lognormal with ``median`` [SI] and ``log_sd`` tau (the sd of ln x; the geometric sd is
    exp(tau)), their 95 % intervals ``median_95`` [SI] and ``log_sd_95``, ``n`` the
    number of specimens, ``method`` in words, ``shown`` (label, factor from SI) of the
    campaign's unit."""

    name: str
    specimens: tuple[str, ...]
    median: float
    median_95: tuple[float, float]
    log_sd: float
    log_sd_95: tuple[float, float]
    shown: tuple[str, float] = ("", 1.0)
    method: str = METHOD

    @property
    def gsd(self) -> float:
        """The geometric standard deviation exp(tau)."""
        return math.exp(self.log_sd)

    def mc_entry(self) -> str:
        """The population as a Monte Carlo spec's ``[properties]`` entry (plug-in values):
        ``Y0 = {dist = "lognormal", median = "1.4 in", gsd = 1.2}``."""
        label, f = self.shown
        med = f"{self.median * f:.6g} {label}".strip()
        return f'{self.name} = {{dist = "lognormal", median = "{med}", gsd = {self.gsd:.6g}}}'

    def to_json(self) -> dict[str, Any]:
        label, f = self.shown
        return dict(
            law="lognormal",
            specimens=list(self.specimens),
            median=self.median,
            median_95=list(self.median_95),
            log_sd=self.log_sd,
            log_sd_95=list(self.log_sd_95),
            gsd=self.gsd,
            in_campaign_unit=dict(
                unit=label,
                median=self.median * f,
                median_95=[v * f for v in self.median_95],
            ),
            mc_entry=self.mc_entry(),
            method=self.method,
        )


def _parts(u: np.ndarray, C: np.ndarray, tau: float):
    n = len(u)
    V = tau**2 * np.eye(n) + C
    Vi = np.linalg.inv(V)
    one = np.ones(n)
    s = float(one @ Vi @ one)
    m = float(one @ Vi @ u) / s
    r = u - m
    return V, Vi, s, m, float(r @ Vi @ r)


def _reml(u: np.ndarray, C: np.ndarray, tau: float) -> float:
    """The restricted log-likelihood at tau (up to a constant); -inf where V is singular
    (tau = 0 with estimates known exactly)."""
    try:
        V, _, s, _, q = _parts(u, C, tau)
    except np.linalg.LinAlgError:
        return -math.inf
    return -0.5 * (np.linalg.slogdet(V)[1] + math.log(s) + q)


def _q(u: np.ndarray, C: np.ndarray, tau: float) -> float:
    """The generalised Q statistic at tau; +inf where V is singular."""
    try:
        return _parts(u, C, tau)[4]
    except np.linalg.LinAlgError:
        return math.inf


def population_estimate(
    u: np.ndarray, C: np.ndarray, level: float = LEVEL
) -> tuple[float, tuple[float, float], float, tuple[float, float]]:
    """(m_hat, its interval, tau_hat, its interval) for ln-values ``u`` (n,) with
    covariance ``C`` (n, n), by the module's method at ``level``."""
    from scipy import optimize, stats  # here, not at import: scipy.stats costs ~1 s to load

    u = np.asarray(u, float)
    C = np.asarray(C, float)
    n = len(u)
    if n < 2:
        raise CampaignError(f"a population needs at least 2 specimens, got {n}")
    spread = float(np.std(u, ddof=1)) + math.sqrt(float(np.max(np.diag(C))))
    hi = 10.0 * spread + 1e-12
    # REML: a grid for the global maximum on [0, hi], then bounded refinement
    grid = np.linspace(0.0, hi, 201)
    ll = np.array([_reml(u, C, t) for t in grid])
    i = int(np.argmax(ll))
    lo_b, hi_b = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    if i == 0 and math.isfinite(ll[0]) and ll[0] >= _reml(u, C, grid[1] / 2):
        tau = 0.0
    else:
        best: Any = optimize.minimize_scalar(
            lambda t: -_reml(u, C, t),
            bounds=(lo_b, hi_b),
            method="bounded",
            options={"xatol": 1e-10 * hi},
        )
        tau = float(best.x)
    # Q-profile: Q(tau) falls from Q(0) to 0 as tau grows
    alpha = 1.0 - level
    q_hi, q_lo = stats.chi2.ppf(1 - alpha / 2, n - 1), stats.chi2.ppf(alpha / 2, n - 1)

    def Q(t):
        return _q(u, C, t)

    def solve(target):
        if Q(0.0) <= target:
            return 0.0
        top = hi
        while Q(top) > target:
            top *= 2.0
        root: Any = optimize.brentq(lambda t: Q(t) - target, 0.0, top, xtol=1e-12)
        return float(root)

    tau_95 = (solve(q_hi), solve(q_lo))
    _, _, s, m, q = _parts(u, C, tau)
    se = math.sqrt(max(q / (n - 1), 1.0) / s)
    t = float(stats.t.ppf(1 - alpha / 2, n - 1))
    return m, (m - t * se, m + t * se), tau, tau_95


def fit_population(
    name: str,
    specimens: tuple[str, ...],
    x: np.ndarray,
    C_z: np.ndarray,
    dx_dz: np.ndarray,
    shown: tuple[str, float] = ("", 1.0),
) -> PopulationFit:
    """The ``PopulationFit`` of ``name`` from the specimens' estimates ``x`` [SI] (n,), the
    covariance of their unconstrained values ``C_z`` (n, n) and dx/dz at ``x`` (n,): C of
    u = ln x is D C_z D, D = diag(dx/dz / x)."""
    x = np.asarray(x, float)
    d = np.asarray(dx_dz, float) / x
    C = d[:, None] * np.asarray(C_z, float) * d[None, :]
    m, (m_lo, m_hi), tau, tau_95 = population_estimate(np.log(x), C)
    return PopulationFit(
        name=name,
        specimens=tuple(specimens),
        median=math.exp(m),
        median_95=(math.exp(m_lo), math.exp(m_hi)),
        log_sd=tau,
        log_sd_95=tau_95,
        shown=shown,
    )
