"""Linearised free vibration of the curved column about its stress-free rest state.

About y = y0, w = 0 the stretching term couples the modes: the linear axial force is
P = -(w' + y0' dy'), so curvature couples axial and bending modes and moves the coupled
frequencies in both directions. The modal equations linearise to M q'' + K q = 0 with
M = diag(m_n, M_b) (M_b = L I without rotary inertia, L I + omega^2 G / L with it; with a
head-torso eccentricity e or inertia J, pinned ends, plus the rank-2 coupling of the mass's
kinetic energy: -lam e phiL dpsiL^T off the diagonal, (lam e^2 + J) dpsiL dpsiL^T in the
bending block) and K = -M d(q'')/dq, computed here by forward-mode AD of the same
accelerations the solver integrates (so the two cannot disagree).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import jax.scipy.linalg
from jaxtyping import Array, Float

from .._inputs.properties import Properties
from .dynamics import accelerations
from .modal import ModelConfig, assemble


class LinearModes(eqx.Module):
    """Coupled linear modes, sorted by frequency.

    frequencies: [Hz], shape (n_axial + n_bending,)
    axial_fraction: share of each mode's modal mass in the axial coordinates, in [0, 1]
    effective_mass: effective modal mass for axial base excitation, as a fraction of the
        total mass M + mu A L (sums to ~1 over all modes): (v_k . b)^2 / (L + lam) with v_k
        mass-normalised and b the base-motion participation vector. The mode with the
        largest share is the resonance a seat-to-head transmissibility test shows.
    vectors: mass-normalised eigenvectors over (W, Y), columns per mode
    """

    frequencies: Float[Array, " n"]
    axial_fraction: Float[Array, " n"]
    effective_mass: Float[Array, " n"]
    vectors: Float[Array, "n n"]


@eqx.filter_jit
def _linear_modes(props, config):
    modal = assemble(props, config)
    na = config.n_axial

    def acc(q):
        W, Y = q[:na], q[na:]
        Wdd, Ydd, _ = accelerations(modal, 0.0, W, jnp.zeros_like(W), Y, jnp.zeros_like(Y))
        return jnp.concatenate([Wdd, Ydd])

    q0 = jnp.concatenate([jnp.zeros(na, modal.L.dtype), modal.Yrest])
    J = jax.jacfwd(acc)(q0)
    gamma_top = None
    if modal.rot is None:  # pinned: diagonal mass (rotary inertia is diagonal too) + R
        assert modal.dpsiL is not None  # pinned ends carry the top's slope
        mass = jnp.concatenate([modal.m, modal.mb])
        s = jnp.sqrt(mass)
        n = na + config.n_bending
        # the eccentric head-torso mass's rank-2 coupling R (exact zeros at e = J = 0)
        le, c = modal.head.coupling()
        off = -le * jnp.outer(modal.phiL, modal.dpsiL)
        R = jnp.block(
            [[jnp.zeros((na, na), J.dtype), off], [off.T, c * jnp.outer(modal.dpsiL, modal.dpsiL)]]
        )
        K = -(mass[:, None] * J) - R @ J
        Ks = K / (s[:, None] * s[None, :])
        Ks = 0.5 * (Ks + Ks.T)  # symmetric up to round-off (it is a Hessian of the energy)
        # whiten the scaled mass I + R / (s s): the identity at e = J = 0, whose Cholesky
        # factor and inverse are exact, so the paper's case has the diagonal path's numbers
        Ms = jnp.eye(n, dtype=J.dtype) + R / (s[:, None] * s[None, :])
        C = jnp.linalg.cholesky(0.5 * (Ms + Ms.T))
        Ci = jax.scipy.linalg.solve_triangular(C, jnp.eye(n, dtype=C.dtype), lower=True)
        Ks = Ci @ Ks @ Ci.T
        w2, V = jnp.linalg.eigh(0.5 * (Ks + Ks.T))
        vecs = (Ci.T @ V) / s[:, None]
        gamma_top = vecs[na:].T @ (-le * modal.dpsiL)
    else:  # clamped ends: the bending mass matrix L I + omega^2 G / L (Cholesky)
        nb = config.n_bending
        Mb = modal.L * jnp.eye(nb, dtype=modal.L.dtype) + modal.rot
        Mfull = jax.scipy.linalg.block_diag(jnp.diag(modal.m), Mb)
        K = -(Mfull @ J)
        K = 0.5 * (K + K.T)
        C = jnp.linalg.cholesky(Mfull)
        Ci = jax.scipy.linalg.solve_triangular(C, jnp.eye(na + nb, dtype=C.dtype), lower=True)
        Ks = Ci @ K @ Ci.T
        w2, V = jnp.linalg.eigh(0.5 * (Ks + Ks.T))
        vecs = Ci.T @ V
    omega_nd = jnp.sqrt(jnp.maximum(w2, 0.0))
    freq = omega_nd / props.time_unit / (2 * math.pi)
    frac = jnp.sum(V[:na] ** 2, axis=0)
    gamma = vecs[:na].T @ modal.b  # the base motion's coupling: b (and -lam e dpsiL)
    if gamma_top is not None:
        gamma = gamma + gamma_top
    meff = gamma**2 / (modal.L + modal.lam)
    return LinearModes(frequencies=freq, axial_fraction=frac, effective_mass=meff, vectors=vecs)


def linear_modes(
    props: Properties, *, n_axial: int = 32, n_bending: int = 16, supports: str = "pinned"
) -> LinearModes:
    """Coupled natural frequencies [Hz] of the curved column about its rest shape (a = 0).

    For Y0 = 0 they reduce to the straight rod with end mass, f = beta c / (2 pi L) with
    beta tan beta = 1/lam_bar, and the beam's (j pi / L)^2 sqrt(EI / mu A) / (2 pi) (pinned).
    Differentiable in every property."""
    config = ModelConfig(n_axial=n_axial, n_bending=n_bending, supports=supports)
    return _linear_modes(props, config)
