"""The optimisers: Levenberg-Marquardt on the whitened residuals (optimistix), Adam on chi^2
(optax), and the vmapped multistart around them.

LM is the default: a least-squares problem, so Gauss-Newton curvature is the right tool, and
it converges in far fewer solves. Adam minimises the same chi^2 and takes any differentiable
objective (e.g. non-Gaussian priors a user adds). Each returns (z, chi^2, ok) and is
vmappable, so the starts (and the profile points) run as one compiled batch.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
import optimistix as optx
from jaxtyping import Array, Bool, Float

from .._errors import OptionError
from .problem import Problem

METHODS = ("lm", "adam")

Residuals = Callable[..., Array]


def levenberg_marquardt(
    fn: Residuals, z0: Float[Array, " k"], max_steps: int, args=None
) -> tuple[Float[Array, " k"], Float[Array, ""], Bool[Array, ""]]:
    """Minimise sum(fn(z, args)^2) from ``z0`` by optimistix's Levenberg-Marquardt (rtol
    1e-9, atol 1e-12, at most ``max_steps``). Returns (z, chi^2 at z, converged flag)."""
    solver = optx.LevenbergMarquardt(rtol=1e-9, atol=1e-12)
    sol = optx.least_squares(
        lambda z, a: fn(z, a), solver, z0, args=args, max_steps=max_steps, throw=False
    )
    r = fn(sol.value, args)
    return sol.value, jnp.sum(r**2), sol.result == optx.RESULTS.successful


def adam(
    rfn: Residuals, z0: Float[Array, " k"], steps: int, learning_rate: float
) -> tuple[Float[Array, " k"], Float[Array, ""], Bool[Array, ""]]:
    """optax Adam on chi^2(z) = sum(rfn(z)^2): ``steps`` iterations at ``learning_rate`` in a
    lax.scan (vmappable). Returns (z, chi^2 at z, chi^2 finite)."""
    opt = optax.adam(learning_rate)

    def loss(z):
        return jnp.sum(rfn(z) ** 2)

    def step(carry, _):
        z, state = carry
        g = jax.grad(loss)(z)
        upd, state = opt.update(g, state, z)
        return (optax.apply_updates(z, upd), state), None

    # optax's bias correction raises a Python-float decay to an int32 step count, which
    # JAX's strict dtype promotion rejects; standard promotion is what optax is written for.
    with jax.numpy_dtype_promotion("standard"):
        (z, _), _ = jax.lax.scan(step, (z0, opt.init(z0)), None, length=steps)
    z = jnp.asarray(z)
    c = loss(z)
    return z, c, jnp.isfinite(c)


@dataclasses.dataclass(frozen=True)
class Multistart:
    """The outcome of a multistart: ``z`` the best point (unconstrained, shape (k,)),
    ``chi2`` the objective there (data and priors), ``converged`` whether any start
    converged to a finite objective, ``starts`` the number of starts."""

    z: Array
    chi2: float
    converged: bool
    starts: int


def start_points(problem: Problem, n: int, seed: int) -> Float[Array, "n k"]:
    """``n`` starts in z: the campaign's start, then normal draws around it (sd 1 for a
    bounded parameter in logit space, 0.5 for a log-space one)."""
    k = len(problem.free)
    z0 = problem.z0()
    key = jax.random.PRNGKey(seed)
    spread = jnp.asarray([1.0 if f.bounded else 0.5 for f in problem.free])
    draws = z0[None] + spread[None, :] * jax.random.normal(key, (n - 1, k))
    return jnp.concatenate([z0[None], draws], axis=0)


def multistart(
    problem: Problem,
    rfn: Residuals,
    *,
    n: int,
    seed: int,
    max_steps: int,
    method: str = "lm",
    learning_rate: float = 0.05,
) -> Multistart:
    """Run ``method`` ('lm' or 'adam') from ``n`` starts (``start_points``) at once (one
    vmapped, compiled batch) and keep the lowest finite objective of the converged ones."""
    if not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
        raise OptionError(f"multistart: got {n!r}, expected an integer >= 1")
    if method not in METHODS:
        raise OptionError(f"method: got {method!r}, expected 'lm' or 'adam'")
    starts = start_points(problem, n, seed)
    if method == "lm":

        def one(s):
            return levenberg_marquardt(lambda z, a: rfn(z), s, max_steps)
    else:

        def one(s):
            return adam(rfn, s, max_steps, learning_rate)

    zs, chis, oks = eqx.filter_jit(jax.vmap(one))(starts)
    chis_np = np.where(np.asarray(oks) & np.isfinite(np.asarray(chis)), np.asarray(chis), np.inf)
    best = int(np.argmin(chis_np))
    return Multistart(
        z=zs[best],
        chi2=float(chis[best]),
        converged=bool(np.isfinite(chis_np[best])),
        starts=n,
    )
