"""Modal bases and quadrature, on the unit coordinate xi = x / L in [0, 1].

Axial: the eigenfunctions of the straight rod with an end mass,
    phi_n(xi) = sin(beta_n xi),   beta_n tan beta_n = 1 / lam_bar,
which satisfy u(0) = 0 and the end-mass condition exactly for the linear rod; they depend
on lam_bar, and beta_n is found by a fixed number of safeguarded Newton steps whose last one
carries the implicit-function derivative, so d beta / d lam_bar is exact.

Bending: the pinned modes sqrt(2) sin(j pi xi), or for clamped ends the exact
clamped-clamped beam modes (cos k cosh k = 1), both orthonormal on [0, 1], so the bending
mass matrix is L times the identity and the stiffness is diagonal (j pi)^4 or k_j^4.
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._errors import OptionError

SUPPORTS = ("pinned", "clamped")


def _newton_step(eps, k, c):
    beta = k * jnp.pi + eps
    h = eps - jnp.arctan2(c, beta)
    return eps - h / (1.0 + c / (beta**2 + c**2))


def _newton_roots(lam_bar, k, iters):
    c = 1.0 / lam_bar
    # beta = k pi + eps, eps in (0, pi/2):  h(eps) = eps - atan2(c, k pi + eps) = 0.
    # h is increasing (h' = 1 + c / (beta^2 + c^2) >= 1) and concave, so every Newton iterate
    # after the first lies below the root and they increase to it; the start is within a few
    # per cent of the root (k = 0: sqrt(c) for small c, pi/2 for large c; k >= 1: the
    # one-term asymptote).
    eps = jnp.where(
        k == 0,
        jnp.sqrt(c / (1.0 + 4.0 * c / jnp.pi**2)),
        jnp.arctan2(c, k * jnp.pi),
    )
    for _ in range(iters):
        eps = _newton_step(eps, k, c)
    return eps


# jitted: outside a trace (a property table's frequency, the CLI's summary) its ~12
# elementwise steps would each compile a program of their own
@functools.partial(jax.jit, static_argnums=1)
def axial_roots(lam_bar: Float[Array, ""], n: int) -> Float[Array, " n"]:
    """The first ``n`` roots of beta tan beta = 1/lam_bar, beta_k in ((k-1) pi, (k-1/2) pi).

    Solved as beta = k pi + eps with eps - atan(1 / (lam_bar beta)) = 0: a monotone, concave
    scalar equation on which Newton's method converges from any start. Eight iterations from
    the asymptotic start reach round-off (3 suffice) for every root and every lam_bar in
    [1e-4, 1e4] (tests/test_model_linear.py checks all 544 roots of the default force
    recovery against brentq), with no data-dependent loop: as a bisection while loop
    (previously via optimistix) the 544 roots cost 5 ms per solve, more than the solve's whole
    output stage.

    Differentiable in ``lam_bar``: the iterations run on a stopped gradient and two last
    Newton steps carry it. The Newton map has zero derivative in eps at the root, so one step
    gives the implicit-function first derivative exactly and two give the second derivative
    exactly too (tested)."""
    lam_bar = jnp.asarray(lam_bar)
    k = jnp.arange(n, dtype=lam_bar.dtype)
    eps = jax.lax.stop_gradient(_newton_roots(jax.lax.stop_gradient(lam_bar), k, 8))
    c = 1.0 / lam_bar
    eps = _newton_step(_newton_step(eps, k, c), k, c)
    return k * jnp.pi + eps


def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def default_quadrature(n_axial: int, n_bending: int) -> int:
    """Default Gauss-Legendre node count: n_axial + 2 n_bending + 16.

    Every term uses the same rule, so the discrete system stays exactly Lagrangian (energy
    conserving) whatever the count; the count only sets how closely the nonlinear integrals
    match their exact values. The integrands' highest wavenumbers ((n_axial + 2 n_bending) pi
    and 4 n_bending pi) carry only the tiny high-mode amplitudes: on the paper's 20 G case this
    rule differs from a 4x finer one by < 3e-12 of peak (32/16, 16/8, 8/4, clamped, 64/24
    measured), at half the cost of a rule exact for the top wavenumber."""
    return n_axial + 2 * n_bending + 16


@functools.lru_cache(maxsize=64)
def bending_basis(supports: str, n: int, xi: tuple[float, ...]):
    """Orthonormal bending modes on [0, 1] evaluated at ``xi``.

    Returns (psi, dpsi, ddpsi, kappa, shape0) as NumPy arrays: psi[q, j] and its first and
    second xi-derivatives, ``kappa[j]`` with int psi_j'' psi_k'' dxi = kappa_j delta_jk
    (int psi_j psi_k dxi = delta_jk), and ``shape0[j]``, the coefficients of the default
    stress-free shape with unit mid-span offset: sin(pi xi) (pinned) or sin^2(pi xi) (clamped).
    """
    if supports not in SUPPORTS:
        raise OptionError(f"supports: got {supports!r}, expected one of {SUPPORTS}")
    if n < 1:
        raise OptionError(f"n_bending: got {n}, expected >= 1")
    x = np.asarray(xi)
    if supports == "pinned":
        j = np.arange(1, n + 1) * np.pi
        s2 = math.sqrt(2.0)
        psi = s2 * np.sin(np.outer(x, j))
        dpsi = s2 * np.cos(np.outer(x, j)) * j
        ddpsi = -s2 * np.sin(np.outer(x, j)) * j**2
        kappa = j**4
        shape0 = np.zeros(n)
        shape0[0] = 1.0 / s2
        return psi, dpsi, ddpsi, kappa, shape0

    psi, dpsi, ddpsi = _clamped_modes(n, x)
    kappa = clamped_roots(n) ** 4
    # Default shape sin^2(pi xi): project on the orthonormal modes with a fine Gauss rule.
    xq, wq = gauss_legendre(8 * n + 64)
    shape0 = _clamped_modes(n, xq)[0].T @ (wq * np.sin(np.pi * xq) ** 2)
    # Scale the truncated projection so that Y0 stays the exact mid-span offset.
    shape0 = shape0 / (_clamped_modes(n, np.array([0.5]))[0][0] @ shape0)
    return psi, dpsi, ddpsi, kappa, shape0


def _clamped_modes(n: int, x: np.ndarray):
    """The exact clamped-clamped beam modes, cos k cosh k = 1, orthonormal on [0, 1]:
        phi = cosh(k xi) - cos(k xi) - s (sinh(k xi) - sin(k xi)),
        s = (cosh k - cos k) / (sinh k - sin k),
    evaluated without the cancellation of cosh against s sinh (which loses every digit by
    k ~ 35): cosh z - s sinh z = ((1 + s) e^-z + (1 - s) e^z) / 2, with
    (1 - s) e^z = (cos k - sin k - e^-k) e^(z - k) / D and D = (1 - e^-2k)/2 - sin k e^-k.
    Signs: symmetric modes positive at mid-span, antisymmetric ones rising from x = 0."""
    k = clamped_roots(n)

    def at(X):
        z = k * X
        ek = np.exp(-k)
        D = 0.5 * (1 - ek**2) - np.sin(k) * ek
        num = np.cos(k) - np.sin(k) - ek
        one_minus_s = num * ek / D
        s_ = 1.0 - one_minus_s
        grow = num * np.exp(z - k) / D
        decay = (2.0 - one_minus_s) * np.exp(-z)
        C = 0.5 * (decay + grow)
        dC = 0.5 * (-decay + grow)
        return (
            C - np.cos(z) + s_ * np.sin(z),
            k * (dC + np.sin(z) + s_ * np.cos(z)),
            k**2 * (C + np.cos(z) - s_ * np.sin(z)),
        )

    mid, quarter = at(np.array([[0.5]]))[0][0], at(np.array([[0.25]]))[0][0]
    sgn = np.where(np.abs(mid) > 1e-6, np.sign(mid), np.sign(quarter))
    return tuple(v * sgn for v in at(np.asarray(x, dtype=float)[:, None]))


@functools.lru_cache(maxsize=8)
def _clamped_roots_cached(n: int) -> tuple[float, ...]:
    from scipy.optimize import brentq

    g = lambda b: np.cos(b) - 1.0 / np.cosh(b)  # noqa: E731  (cos k cosh k = 1, no overflow)
    out = []
    for j in range(1, n + 1):
        c = (j + 0.5) * np.pi
        out.append(brentq(g, c - 0.5, c + 0.5, xtol=1e-15, rtol=1e-15))  # pyright: ignore[reportArgumentType]
    return tuple(out)


def clamped_roots(n: int) -> np.ndarray:
    """k_j of cos k cosh k = 1 (4.7300..., 7.8532..., ...)."""
    return np.asarray(_clamped_roots_cached(n))


def bending_modes_at(supports: str, n: int, xi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(psi, psi', psi'') at arbitrary points xi (NumPy), same normalisation as bending_basis."""
    psi, dpsi, ddpsi, _, _ = bending_basis(supports, n, tuple(float(v) for v in np.ravel(xi)))
    return psi, dpsi, ddpsi


@functools.lru_cache(maxsize=32)
def bending_slope_gram(supports: str, n: int) -> np.ndarray:
    """G[j, k] = int_0^1 psi_j'(xi) psi_k'(xi) dxi of the orthonormal bending modes (NumPy):
    the shape of the rotary-inertia mass matrix. Diagonal (j pi)^2 for pinned ends; for
    clamped ends a full matrix (symmetric and antisymmetric modes decouple), by a Gauss rule
    of 8 n + 64 points (the integrands' wavenumbers are below 2 (n + 1/2) pi: round-off)."""
    if supports == "pinned":
        return np.diag((np.arange(1, n + 1) * np.pi) ** 2)
    xq, wq = gauss_legendre(8 * n + 64)
    dpsi = _clamped_modes(n, xq)[1]
    G = dpsi.T @ (wq[:, None] * dpsi)
    return 0.5 * (G + G.T)
