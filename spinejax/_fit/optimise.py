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
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
import optimistix as optx
from jax.typing import ArrayLike
from jaxtyping import Array, Bool, Float, Int

from .._errors import OptionError
from .._programs import Program
from .problem import Problem, Residuals

METHODS = ("lm", "adam")


@eqx.filter_custom_vjp
def _materialised(z, fn, args):
    return fn(z, args)


@_materialised.def_fwd
def _materialised_fwd(perturbed, z, fn, args):
    del perturbed
    J, r = jax.jacfwd(lambda zz: (lambda y: (y, y))(fn(zz, args)), has_aux=True)(z)
    return r, J


@_materialised.def_bwd
def _materialised_bwd(J, ct, perturbed, z, fn, args):
    del perturbed, z, fn, args
    return ct @ J


def levenberg_marquardt(
    fn: Callable[..., Array], z0: Float[Array, " k"], max_steps: int, args=None
) -> tuple[Float[Array, " k"], Float[Array, ""], Bool[Array, ""]]:
    """Minimise sum(fn(z, args)^2) from ``z0`` by optimistix's Levenberg-Marquardt (rtol
    1e-9, atol 1e-12, at most ``max_steps``). Returns (z, chi^2 at z, converged flag).

    The residual's Jacobian is formed once per point tried, by ``jax.jacfwd`` (one
    forward-sensitivity solve with k tangent columns), and handed to the solver as a matrix
    (``jac="bwd"`` through a custom vjp that multiplies by it). With optimistix's default
    (``jac="fwd"``: a linearisation, applied lazily) every step re-ran the tangent solve
    twice more: once for the trust region's predicted reduction J dz, once to materialise
    J for the damped step's QR."""
    solver = optx.LevenbergMarquardt(rtol=1e-9, atol=1e-12)
    sol = optx.least_squares(
        lambda z, a: _materialised(z, fn, a),
        solver,
        z0,
        args=args,
        max_steps=max_steps,
        throw=False,
        options={"jac": "bwd"},
    )
    r = fn(sol.value, args)
    return sol.value, jnp.sum(r**2), sol.result == optx.RESULTS.successful


def adam(
    rfn: Callable[..., Array], z0: Float[Array, " k"], steps: int, learning_rate: float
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


class Batch(NamedTuple):
    """Per problem of a batch of (held) fits: ``z`` (B, k) where each ended; ``chi2`` (B,)
    the objective there; ``ok`` (B,) converged to a finite objective; ``residuals`` (B, m)
    and ``jacobian`` (B, m, k) of the whitened residuals there (the Gauss-Newton picture,
    with the held component's column included); ``predictions`` (B, n_rows) [SI] and
    ``valid`` (B, n_rows) whether each datum is within the moderate-rotation theory there."""

    z: np.ndarray
    chi2: np.ndarray
    ok: np.ndarray
    residuals: np.ndarray
    jacobian: np.ndarray
    predictions: np.ndarray
    valid: np.ndarray


def _held_residual(z, args):
    """The residual with component i held at v: args = (res, mask (k,), v, data)."""
    res, mask, v, d = args
    return res(jnp.where(mask, v, z), d)


def _solve_chunk_core(res, z0, held, held_value, data, max_steps, method, learning_rate):
    k = z0.shape[-1]

    def one(z0, i, v, d):
        mask = jnp.arange(k, dtype=i.dtype) == i  # i = -1: nothing held

        start = jnp.where(mask, v, z0)
        if method == "lm":
            z, c, ok = levenberg_marquardt(_held_residual, start, max_steps, (res, mask, v, d))
        else:
            z, c, ok = adam(
                lambda z: _held_residual(z, (res, mask, v, d)), start, max_steps, learning_rate
            )
        z = jnp.where(mask, v, z)

        def both(zz):
            # the validity flags come with the problem's own model (a Residuals); any other
            # residual object (a test's linear model) is valid everywhere
            if isinstance(res, Residuals):
                pred, valid = res.predict(zz)
            else:
                pred = res.predictions(zz)
                valid = jnp.ones(pred.shape, bool)
            r = res.whiten(zz, pred, d)
            return r, (r, pred, valid)

        # J at the end point with the held column included (the Gauss-Newton covariance of
        # multistart and coverage draws). The profile's held fits never read it, but one
        # program serves every caller: skipping it there would save one 3-column tangent
        # solve per held fit (~0.1 s) at the cost of a second compile (~34 s on 2 cores).
        J, (r, pred, valid) = jax.jacfwd(both, has_aux=True)(z)
        return z, c, ok & jnp.isfinite(c), r, J, pred, valid

    return jax.vmap(one)(z0, held, held_value, data)


# one program per campaign shape, stored and reused across runs inside program_cache
_solve_chunk = Program("fit_batch", _solve_chunk_core)


def solve_batch(
    res: Residuals,
    z0: Float[ArrayLike, "B k"],
    *,
    held: Int[ArrayLike, " B"] | None = None,
    held_value: Float[ArrayLike, " B"] | None = None,
    data: Float[ArrayLike, "B n"] | None = None,
    chunk: int,
    max_steps: int,
    method: str = "lm",
    learning_rate: float = 0.05,
) -> Batch:
    """Minimise sum(res(z, data_b)^2) for every problem b of a batch, from ``z0[b]``, with
    component ``held[b]`` of z held at ``held_value[b]`` (-1: none; the profile
    likelihoods), against ``data[b]`` [SI] (default the problem's own; the coverage
    study's noise draws).

    The batch runs ``chunk`` problems at a time through one compiled, vmapped program
    (padded to whole chunks), so every call with a campaign of the same shape (its names,
    data length and ``chunk``) reuses it: multistart, profiles, interval refinement and
    coverage draws alike. ``method``: 'lm' (optimistix Levenberg-Marquardt) or 'adam'."""
    if method not in METHODS:
        raise OptionError(f"method: got {method!r}, expected 'lm' or 'adam'")
    # fixed dtypes (no weak types): every caller hits the same compiled program. The chunks
    # are cut on the host: an eager slice of a jax array compiles a program for each start
    # (73 of them, 17 s of a 64 s drop campaign on 2 cores)
    dtype = np.dtype(res.data.dtype)
    z0 = np.asarray(z0, dtype)
    B = z0.shape[0]
    held = np.asarray(np.full(B, -1) if held is None else held, np.int32)
    held_value = np.asarray(np.zeros(B) if held_value is None else held_value, dtype)
    data = np.asarray(
        np.broadcast_to(np.asarray(res.data), (B, res.data.shape[0])) if data is None else data,
        dtype,
    )
    pad = -B % chunk
    z0, held, held_value, data = (
        np.concatenate([a, np.repeat(a[-1:], pad, 0)]) for a in (z0, held, held_value, data)
    )
    parts = [
        _solve_chunk(
            res,
            z0[j : j + chunk],
            held[j : j + chunk],
            held_value[j : j + chunk],
            data[j : j + chunk],
            max_steps,
            method,
            float(learning_rate),
        )
        for j in range(0, B + pad, chunk)
    ]
    out = [np.concatenate([np.asarray(p[i]) for p in parts])[:B] for i in range(7)]
    return Batch(*out)


def fit_compile_count() -> int:
    """How many programs the fits (``solve_batch``: multistart, profiles, coverage) have
    compiled in this process; a second fit of a campaign of the same shape adds none."""
    return _solve_chunk.jit._cached._cache_size()


@dataclasses.dataclass(frozen=True)
class Multistart:
    """The outcome of a multistart: ``z`` the best point (unconstrained, shape (k,)),
    ``chi2`` the objective there (data and priors), ``converged`` whether any start
    converged to a finite objective, ``starts`` the number of starts, ``index`` the best
    start's, ``start`` where it started (unconstrained, (k,))."""

    z: Array
    chi2: float
    converged: bool
    starts: int
    index: int = 0
    start: Array | None = None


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
    res: Residuals,
    *,
    n: int,
    seed: int,
    max_steps: int,
    method: str = "lm",
    learning_rate: float = 0.05,
    chunk: int | None = None,
) -> tuple[Multistart, Batch]:
    """Run ``method`` ('lm' or 'adam') from ``n`` starts (``start_points``), ``chunk`` (default
    all ``n``) at a time through ``solve_batch``, and keep the lowest finite objective of
    the converged ones. Returns the ``Multistart`` and the whole ``Batch``."""
    if not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
        raise OptionError(f"multistart: got {n!r}, expected an integer >= 1")
    if method not in METHODS:
        raise OptionError(f"method: got {method!r}, expected 'lm' or 'adam'")
    starts = start_points(problem, n, seed)
    batch = solve_batch(
        res,
        starts,
        chunk=chunk or n,
        max_steps=max_steps,
        method=method,
        learning_rate=learning_rate,
    )
    chis_np = np.where(batch.ok, batch.chi2, np.inf)
    best = int(np.argmin(chis_np))
    return (
        Multistart(
            z=jnp.asarray(batch.z[best]),
            chi2=float(batch.chi2[best]),
            converged=bool(np.isfinite(chis_np[best])),
            starts=n,
            index=best,
            start=starts[best],
        ),
        batch,
    )
