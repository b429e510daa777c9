"""The optimisers: Levenberg-Marquardt on the whitened residuals (optimistix), Adam on chi^2
(optax), the Gauss-Newton polish and convergence test after either, and the vmapped
multistart around them.

LM is the default: a least-squares problem, so Gauss-Newton curvature is the right tool, and
it converges in far fewer solves. Adam minimises the same chi^2 and takes any differentiable
objective (e.g. non-Gaussian priors a user adds). Each is vmappable, so the starts (and the
profile points) run as one compiled batch.

**Converged** means one thing for every fit (the multistart, the profiles' held fits, the
coverage draws): the chi^2 still to be gained, the Newton decrement

    delta = g^T F^+ g,   g = J^T r,  F = J^T J

of the whitened residuals r (m,) and their Jacobian J (m, k) in z (the drop in chi^2 a
Gauss-Newton step predicts; exact for a linear model), is at most ``DECREMENT_TOL`` chi^2
units. Then the point is within sqrt(delta) <= 0.032 standard errors (in the metric F) of the
stationary point, whatever the optimiser's own stopping rule said. After the optimiser, at
most ``POLISH_STEPS`` Gauss-Newton steps (halved when chi^2 does not fall) bring delta below
it where the optimiser stopped short of it.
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
from .._solve.programs import Program
from .problem import Problem
from .residuals import Residuals

METHODS = ("lm", "adam")
#: The convergence test: at most this chi^2 still to be gained (the Newton decrement; see
#: the module docstring). 1e-3 puts the estimate within 0.032 standard errors of the
#: stationary point, and the profile's Delta chi^2 = 3.84 within 1e-3 of where it is; it is
#: far above the round-off of chi^2 through the solve (rtol 1e-8: the decrement at LM's end
#: is 1e-25 .. 1e-11 on the synthetic drop test) and far below one unit of chi^2.
DECREMENT_TOL = 1e-3
#: Gauss-Newton polishing evaluations after the optimiser (one jacfwd of the residuals
#: each; a step that does not lower chi^2 is quartered).
POLISH_STEPS = 4
#: Fisher eigenvalues below this fraction of the largest are a null direction: the
#: Gauss-Newton step and the decrement leave them out (a pseudo-inverse), as ``curvature``.
RCOND = 1e-12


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
) -> tuple[Float[Array, " k"], Float[Array, ""], Bool[Array, ""], Int[Array, ""]]:
    """Minimise sum(fn(z, args)^2) from ``z0`` by optimistix's Levenberg-Marquardt (rtol
    1e-9, atol 1e-12, at most ``max_steps``). Returns (z, chi^2 at z, optimistix's own
    success flag, the steps taken).

    optimistix stops when one step changes both z and every residual by less than rtol
    relative (its Cauchy test), which the round-off of a solved model can keep from ever
    happening: the fits do not rely on that flag but on the decrement (``gauss_newton``).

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
    steps = jnp.asarray(sol.stats["num_steps"], jnp.int32)
    return sol.value, jnp.sum(r**2), sol.result == optx.RESULTS.successful, steps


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


def gauss_newton(
    J: Float[Array, "m k"], r: Float[Array, " m"], free: Float[Array, " k"]
) -> tuple[Float[Array, " k"], Float[Array, ""]]:
    """The Gauss-Newton step dz = -F^+ g and the decrement delta = g^T F^+ g [chi^2 units]
    over the components with ``free`` = 1 (a held one, 0, keeps its value): g = J^T r,
    F = J^T J with the held columns zeroed, F^+ its pseudo-inverse (eigenvalues below
    ``RCOND`` of the largest dropped)."""
    Jf = J * free[None, :]
    g = Jf.T @ r
    w, V = jnp.linalg.eigh(Jf.T @ Jf)
    keep = w > RCOND * jnp.max(w)
    inv = jnp.where(keep, 1.0 / jnp.where(keep, w, 1.0), 0.0)
    dz = -(V @ (inv * (V.T @ g))) * free
    return dz, -(g @ dz)


class Batch(NamedTuple):
    """Per problem of a batch of (held) fits: ``z`` (B, k) where each ended; ``chi2`` (B,)
    the objective there; ``ok`` (B,) converged: a finite objective and a decrement at most
    ``DECREMENT_TOL``; ``residuals`` (B, m) and ``jacobian`` (B, m, k) of the whitened
    residuals there (the Gauss-Newton picture, with the held component's column included);
    ``predictions`` (B, n_rows) [SI] and ``valid`` (B, n_rows) whether each datum is within
    the moderate-rotation theory there; ``decrement`` (B,) the chi^2 still to be gained
    there (over the free components); ``steps`` (B,) the optimiser's steps (LM: those
    taken, at most ``max_steps``; Adam: ``max_steps``)."""

    z: np.ndarray
    chi2: np.ndarray
    ok: np.ndarray
    residuals: np.ndarray
    jacobian: np.ndarray
    predictions: np.ndarray
    valid: np.ndarray
    decrement: np.ndarray
    steps: np.ndarray


def _held_residual(z, args):
    """The residual with component i held at v: args = (res, mask (k,), v, data)."""
    res, mask, v, d = args
    return res(jnp.where(mask, v, z), d)


def _solve_chunk_core(res, z0, held, held_value, data, max_steps, method, learning_rate):
    k = z0.shape[-1]

    def one(z0, i, v, d):
        mask = jnp.arange(k, dtype=i.dtype) == i  # i = -1: nothing held
        free = jnp.where(mask, 0.0, 1.0).astype(z0.dtype)

        start = jnp.where(mask, v, z0)
        if method == "lm":
            z, _, _, steps = levenberg_marquardt(
                _held_residual, start, max_steps, (res, mask, v, d)
            )
        else:
            z, _, _ = adam(
                lambda z: _held_residual(z, (res, mask, v, d)), start, max_steps, learning_rate
            )
            steps = jnp.asarray(max_steps, jnp.int32)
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

        # The optimiser's end point, then Gauss-Newton polishing while the decrement is
        # above DECREMENT_TOL: one loop whose first pass evaluates the end point (so the
        # program holds one copy of the tangent solve after the optimiser). Each pass forms
        # J at its point with the held column included (the Gauss-Newton covariance of
        # multistart and coverage draws; the profile's held fits never read it, but one
        # program serves every caller: skipping it there would save one 3-column tangent
        # solve per held fit (~0.1 s) at the cost of a second compile, ~34 s on 2 cores).
        J0, (r0, p0, v0) = jax.eval_shape(lambda zz: jax.jacfwd(both, has_aux=True)(zz), z)
        zeros = jax.tree.map(lambda a: jnp.zeros(a.shape, a.dtype), (r0, J0, p0, v0))
        inf = jnp.asarray(jnp.inf, z.dtype)

        def body(s):
            z_cur, rJpv, c_cur, dz, dec, scale, it = s
            z_try = jnp.where(mask, v, z_cur + scale * dz)
            J, (r, pred, valid) = jax.jacfwd(both, has_aux=True)(z_try)
            c = jnp.sum(r**2)
            accept = (it == 0) | (c < c_cur)
            dz_new, dec_new = gauss_newton(J, r, free)

            def pick(new, old):
                return jnp.where(accept, new, old)

            rJpv = jax.tree.map(pick, (r, J, pred, valid), rJpv)
            return (
                pick(z_try, z_cur),
                rJpv,
                pick(c, c_cur),
                pick(dz_new, dz),
                pick(dec_new, dec),
                jnp.where(accept, 1.0, 0.25 * scale).astype(z.dtype),
                it + 1,
            )

        def cond(s):
            dec, it = s[4], s[6]
            more = (it <= POLISH_STEPS) & jnp.isfinite(dec) & (dec > DECREMENT_TOL)
            return (it == 0) | more

        one_ = jnp.asarray(1.0, z.dtype)
        init = (z, zeros, inf, jnp.zeros_like(z), inf, one_, jnp.asarray(0, jnp.int32))
        z, (r, J, pred, valid), c, _, dec, _, _ = jax.lax.while_loop(cond, body, init)
        ok = jnp.isfinite(c) & (dec <= DECREMENT_TOL)
        return z, c, ok, r, J, pred, valid, dec, steps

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
    out = [np.concatenate([np.asarray(p[i]) for p in parts])[:B] for i in range(9)]
    return Batch(*out)


def fit_compile_count() -> int:
    """How many programs the fits (``solve_batch``: multistart, profiles, coverage) have
    compiled in this process; a second fit of a campaign of the same shape adds none."""
    return _solve_chunk.jit._cached._cache_size()


@dataclasses.dataclass(frozen=True)
class Multistart:
    """The outcome of a multistart: ``z`` the best point (unconstrained, shape (k,)),
    ``chi2`` the objective there (data and priors), ``converged`` whether it passed the
    convergence test (``DECREMENT_TOL``), ``starts`` the number of starts, ``index`` the
    best start's, ``start`` where it started (unconstrained, (k,)), ``decrement`` the chi^2
    still to be gained there, ``steps`` the optimiser's steps from that start, ``lower``
    how far (chi^2) an unconverged start ended below the best converged one (0 when none
    did: see ``multistart``)."""

    z: Array
    chi2: float
    converged: bool
    starts: int
    index: int = 0
    start: Array | None = None
    decrement: float = float("nan")
    steps: int = 0
    lower: float = 0.0


def start_points(problem: Problem, n: int, seed: int) -> Float[Array, "n k"]:
    """``n`` starts in z: the campaign's start, then normal draws around it (sd 1 for a
    bounded parameter in logit space, 0.5 for a log-space one)."""
    k = len(problem.free)
    z0 = problem.z0()
    key = jax.random.PRNGKey(seed)
    spread = jnp.asarray([1.0 if f.bounded else 0.5 for f in problem.free])
    draws = z0[None] + spread[None, :] * jax.random.normal(key, (n - 1, k))
    return jnp.concatenate([z0[None], draws], axis=0)


def best_start(chi2: np.ndarray, ok: np.ndarray) -> tuple[int, float]:
    """The best of a batch of starts with objectives ``chi2`` (B,) and convergence flags
    ``ok`` (B,): the lowest converged one, unless an unconverged one ended more than
    ``DECREMENT_TOL`` below it (a lower basin the fit did not finish: that one is the best,
    and unconverged); with none converged, the lowest finite one. Returns (index, how far
    below the best converged start the chosen one lies, 0 when it is that one).

    So more starts can only find a lower minimum: starts that end in the same basin as a
    converged one, a round-off apart, do not change the verdict."""
    chi = np.where(np.isfinite(chi2), chi2, np.inf)
    lowest = int(np.argmin(chi))
    if not ok.any():
        return lowest, 0.0
    conv = int(np.argmin(np.where(ok, chi, np.inf)))
    if chi[conv] <= chi[lowest] + DECREMENT_TOL:
        return conv, 0.0
    return lowest, float(chi[conv] - chi[lowest])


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
    all ``n``) at a time through ``solve_batch``, and keep the best (``best_start``).
    Returns the ``Multistart`` and the whole ``Batch``."""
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
    best, lower = best_start(batch.chi2, batch.ok)
    return (
        Multistart(
            z=jnp.asarray(batch.z[best]),
            chi2=float(batch.chi2[best]),
            converged=bool(batch.ok[best]),
            starts=n,
            index=best,
            start=starts[best],
            decrement=float(batch.decrement[best]),
            steps=int(batch.steps[best]),
            lower=lower,
        ),
        batch,
    )
