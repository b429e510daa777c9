"""The univariate distributions of a spec's inputs, the seeded uniforms they are drawn from,
and the Gaussian copula that correlates them."""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._errors import OptionError

# Uniforms are kept in [EPS, 1 - EPS]: every inverse CDF stays finite, and the parser checks
# the joint limits of the properties at these quantiles.
EPS = 1e-12

# name -> (required parameters, optional parameters); lognormal is checked on its own.
DIST_KEYS: dict[str, tuple[set[str], set[str]]] = {
    "normal": ({"mean", "sd"}, {"low", "high"}),
    "truncnormal": ({"mean", "sd"}, {"low", "high"}),
    "lognormal": (set(), set()),  # {median, gsd} or {mean, sd}, optional {low, high}
    "uniform": ({"low", "high"}, set()),
    "triangular": ({"low", "mode", "high"}, set()),
}
DIST_ALIASES = {
    "truncated_normal": "truncnormal",
    "truncated-normal": "truncnormal",
    "log-normal": "lognormal",
    "gaussian": "normal",
    "triang": "triangular",
}


@dataclass(frozen=True)
class Dist:
    """A univariate distribution of one input.

    ``kind``: 'normal', 'truncnormal', 'lognormal' (parameters median, gsd, and optional
    low / high: truncated there), 'uniform' or 'triangular'; ``params``: (name, value)
    pairs in SI (G for the G level; gsd is a ratio).
    """

    kind: str
    params: tuple[tuple[str, float], ...]

    @property
    def p(self) -> dict[str, float]:
        """The parameters as a dict."""
        return dict(self.params)

    @functools.cached_property
    def frozen(self):
        """The scipy.stats frozen distribution."""
        from scipy import stats

        p = self.p
        if self.kind == "lognormal" and ("low" in p or "high" in p):
            # truncated: a truncated normal of ln x (ppf and cdf map through exp / log)
            m, sd = math.log(p["median"]), math.log(p["gsd"])
            lo, hi = math.log(p.get("low", 0.0) or 1e-300), math.log(p.get("high", math.inf))
            return stats.truncnorm(a=(lo - m) / sd, b=(hi - m) / sd, loc=m, scale=sd)
        if self.kind == "lognormal":
            return stats.lognorm(s=math.log(p["gsd"]), scale=p["median"])
        if self.kind == "uniform":
            return stats.uniform(loc=p["low"], scale=p["high"] - p["low"])
        if self.kind == "triangular":
            w = p["high"] - p["low"]
            return stats.triang(c=(p["mode"] - p["low"]) / w, loc=p["low"], scale=w)
        if self.kind == "normal":
            return stats.norm(loc=p["mean"], scale=p["sd"])
        if self.kind == "truncnormal":
            lo, hi = p.get("low", -math.inf), p.get("high", math.inf)
            return stats.truncnorm(
                a=(lo - p["mean"]) / p["sd"],
                b=(hi - p["mean"]) / p["sd"],
                loc=p["mean"],
                scale=p["sd"],
            )
        raise AssertionError(self.kind)

    @property
    def _in_logs(self) -> bool:
        """A truncated lognormal, held as its logarithm's truncated normal."""
        return self.kind == "lognormal" and ("low" in self.p or "high" in self.p)

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Inverse CDF of uniforms ``u`` (any shape)."""
        x = np.asarray(self.frozen.ppf(u), dtype=float)
        return np.exp(x) if self._in_logs else x

    def cdf(self, x):
        return self.frozen.cdf(np.log(x)) if self._in_logs else self.frozen.cdf(x)

    def median(self) -> float:
        return float(self.ppf(np.asarray(0.5)))

    def support(self) -> tuple[float, float, bool, bool]:
        """(low, high, low attained, high attained) of the support."""
        p = self.p
        if self.kind == "lognormal":
            lo, hi = p.get("low", 0.0), p.get("high", math.inf)
            return lo, hi, "low" in p, "high" in p
        if self.kind == "normal":
            return -math.inf, math.inf, False, False
        if self.kind == "truncnormal":
            lo, hi = p.get("low", -math.inf), p.get("high", math.inf)
            return lo, hi, math.isfinite(lo), math.isfinite(hi)
        return p["low"], p["high"], True, True

    def describe(self, unit: str = "", factor: float = 1.0) -> str:
        """E.g. 'lognormal(median=1e4 psi, gsd=1.3)', values times ``factor`` in ``unit``."""

        def fmt(k, v):
            if k == "gsd":
                return f"{k}={v:g}"
            return f"{k}={v * factor:.6g}{(' ' + unit) if unit else ''}"

        return f"{self.kind}(" + ", ".join(fmt(k, v) for k, v in self.params) + ")"


def sample_unit(n: int, d: int, *, seed: int = 0, sobol: bool = False) -> np.ndarray:
    """(n, d) uniforms in [EPS, 1 - EPS]; the same (n, d, seed, sobol) always gives the
    same array. Sobol: scrambled (Owen), first n points of the sequence; powers of 2 keep its
    balance properties."""
    if not (isinstance(n, int | np.integer) and n >= 2):
        raise OptionError(f"--n: got {n!r}, expected at least 2 samples")
    if d == 0:
        return np.zeros((n, 0))
    if sobol:
        from scipy.stats import qmc

        eng = qmc.Sobol(d, scramble=True, rng=np.random.default_rng(seed))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "n is not a power of 2": documented
            u = eng.random(n)
    else:
        u = np.random.default_rng(seed).random((n, d))
    return np.clip(u, EPS, 1 - EPS)


def gaussian_copula(u: np.ndarray, correlation: np.ndarray) -> np.ndarray:
    """Independent uniforms (n, D) -> uniforms (n, D) whose normal scores have the
    ``correlation`` (D, D) (the marginals stay uniform)."""
    from scipy.stats import norm

    chol = np.linalg.cholesky(correlation)
    z = norm.ppf(np.clip(u, EPS, 1 - EPS)) @ chol.T
    return norm.cdf(z)


def correlation_matrix(m: Any, k: int, error: Callable[[str], Exception]) -> np.ndarray:
    """``m`` as a (k, k) correlation matrix (finite entries in [-1, 1], unit diagonal,
    symmetric, positive definite: a Gaussian copula's); ``error(message)`` is raised
    otherwise."""
    try:
        mat = np.asarray(m, dtype=float)
    except (TypeError, ValueError):
        raise error("expected a square table of numbers") from None
    if mat.shape != (k, k):
        raise error(f"expected shape ({k}, {k}) for {k} names, got {mat.shape}")
    if not np.all(np.isfinite(mat)) or np.any(np.abs(mat) > 1):
        raise error("entries must be finite and in [-1, 1]")
    if not np.allclose(np.diag(mat), 1.0, rtol=0, atol=1e-12):
        raise error("the diagonal must be 1")
    if not np.allclose(mat, mat.T, rtol=0, atol=1e-12):
        raise error("the matrix must be symmetric")
    try:
        np.linalg.cholesky(mat)
    except np.linalg.LinAlgError:
        raise error("the matrix is not positive definite") from None
    return mat
