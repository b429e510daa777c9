"""Test helpers: tree comparison and a finite-difference JVP."""

import jax
import jax.numpy as jnp
import numpy as np


def tree_allclose(x, y, *, rtol=1e-8, atol=1e-12):
    lx, ly = jax.tree_util.tree_leaves(x), jax.tree_util.tree_leaves(y)
    if len(lx) != len(ly):
        return False
    return all(
        np.allclose(np.asarray(a), np.asarray(b), rtol=rtol, atol=atol) for a, b in zip(lx, ly)
    )


def finite_difference_jvp(fn, x, t, *, scale=None):
    """Central difference (fn(x + eps t) - fn(x - eps t)) / (2 eps), eps = sqrt(eps_mach) * scale.

    Central differences have truncation error O(eps^2) and round-off O(eps_mach / eps); with
    eps = sqrt(eps_mach) * scale both are ~1e-8 relative for smooth fn of unit scale."""
    x = jnp.asarray(x)
    if scale is None:
        scale = max(float(jnp.max(jnp.abs(x))), 1.0)
    eps = float(np.sqrt(np.finfo(np.float64).eps)) * scale
    return (fn(x + eps * t) - fn(x - eps * t)) / (2 * eps)
