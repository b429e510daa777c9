"""Modal bases and quadrature, on the unit coordinate xi = x / L in [0, 1].

Axial: the eigenfunctions of the straight rod with an end mass,
    phi_n(xi) = sin(beta_n xi),   beta_n tan beta_n = 1 / lam_bar,
which satisfy u(0) = 0 and the end-mass condition exactly for the linear rod; they depend
on lam_bar, and beta_n is found by bisection (optimistix) with implicit differentiation,
so d beta / d lam_bar is exact.

Bending: the pinned modes sqrt(2) sin(j pi xi), or for clamped ends the Galerkin
eigenvectors of the clamped beam in the admissible basis sin(pi xi) sin(j pi xi)
(orthonormalised, so the bending mass matrix is the identity times L).
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jaxtyping import Array, Float

SUPPORTS = ("pinned", "clamped")


def _root_fn(beta, lam_bar):
    # beta sin(beta) - cos(beta) / lam_bar: the same roots as beta tan beta = 1/lam_bar
    # without the poles of tan.
    return beta * jnp.sin(beta) - jnp.cos(beta) / lam_bar


def axial_roots(lam_bar: Float[Array, ""], n: int) -> Float[Array, " n"]:
    """The first ``n`` roots of beta tan beta = 1/lam_bar, beta_k in ((k-1) pi, (k-1/2) pi).

    Differentiable in ``lam_bar`` (implicit function theorem, via optimistix)."""
    lam_bar = jnp.asarray(lam_bar)
    k = jnp.arange(n, dtype=lam_bar.dtype)
    lo = k * jnp.pi
    hi = (k + 0.5) * jnp.pi

    def one(lo_k, hi_k):
        sol = optx.root_find(
            _root_fn,
            optx.Bisection(rtol=1e-15, atol=1e-15, flip="detect"),
            0.5 * (lo_k + hi_k),
            args=lam_bar,
            options=dict(lower=lo_k, upper=hi_k),
            max_steps=200,
            throw=False,
        )
        return sol.value

    return jax.vmap(one)(lo, hi)


def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def default_quadrature(n_axial: int, n_bending: int) -> int:
    """Nodes enough to integrate the cubic bending nonlinearity exactly to round-off.

    The highest wavenumber in the integrands is about (n_axial + 4 n_bending) pi; Gauss-Legendre
    resolves e^{i k xi} on [0, 1] to round-off with about k/2 + 20 nodes."""
    kmax = (n_axial + 4 * n_bending + 2) * math.pi
    return int(math.ceil(kmax / 2 + 24))


@functools.lru_cache(maxsize=64)
def bending_basis(supports: str, n: int, xi: tuple[float, ...]):
    """Orthonormal bending modes on [0, 1] evaluated at ``xi``.

    Returns (psi, dpsi, ddpsi, kappa, shape0) as NumPy arrays: psi[q, j] and its first and
    second xi-derivatives, ``kappa[j]`` with int psi_j'' psi_k'' dxi = kappa_j delta_jk
    (int psi_j psi_k dxi = delta_jk), and ``shape0[j]``, the coefficients of the default
    stress-free shape with unit mid-span offset: sin(pi xi) (pinned) or sin^2(pi xi) (clamped).
    """
    if supports not in SUPPORTS:
        raise ValueError(f"supports: got {supports!r}, expected one of {SUPPORTS}")
    if n < 1:
        raise ValueError(f"n_bending: got {n}, expected >= 1")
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

    # Clamped: admissible functions g_j = sin(pi xi) sin(j pi xi)
    #   = (cos((j-1) pi xi) - cos((j+1) pi xi)) / 2, each with g = g' = 0 at both ends.
    def raw(xx, deriv):
        jm = (np.arange(1, n + 1) - 1) * np.pi
        jp = (np.arange(1, n + 1) + 1) * np.pi
        X = np.asarray(xx)[:, None]
        if deriv == 0:
            return 0.5 * (np.cos(X * jm) - np.cos(X * jp))
        if deriv == 1:
            return 0.5 * (-jm * np.sin(X * jm) + jp * np.sin(X * jp))
        return 0.5 * (-(jm**2) * np.cos(X * jm) + jp**2 * np.cos(X * jp))

    # Exact (to round-off) Gram matrices from a fine Gauss rule, then the generalised
    # eigenproblem K v = kappa M v gives the clamped-beam Galerkin modes.
    xq, wq = gauss_legendre(4 * n + 40)
    G0 = raw(xq, 0)
    G2 = raw(xq, 2)
    Mg = G0.T @ (wq[:, None] * G0)
    Kg = G2.T @ (wq[:, None] * G2)
    import scipy.linalg

    kappa, V = scipy.linalg.eigh(Kg, Mg)
    # Sign convention: positive mid-span value (or positive slope at 0 for antisymmetric modes).
    mid = raw(np.array([0.5]), 0) @ V
    slope = raw(np.array([0.25]), 0) @ V
    sgn = np.where(np.abs(mid[0]) > 1e-8, np.sign(mid[0]), np.sign(slope[0]))
    V = V * sgn
    # sin^2(pi xi) is g_1 exactly: its coefficients in the eigenbasis are V^{-1} e_1.
    e1 = np.zeros(n)
    e1[0] = 1.0
    shape0 = np.linalg.solve(V, e1)
    return raw(x, 0) @ V, raw(x, 1) @ V, raw(x, 2) @ V, kappa, shape0


def bending_modes_at(supports: str, n: int, xi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(psi, psi', psi'') at arbitrary points xi (NumPy), same normalisation as bending_basis."""
    psi, dpsi, ddpsi, _, _ = bending_basis(supports, n, tuple(float(v) for v in np.ravel(xi)))
    return psi, dpsi, ddpsi
