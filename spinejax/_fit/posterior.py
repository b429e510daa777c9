"""Posterior sampling: NUTS (blackjax) through the differentiable model.

Two layers. ``sample_nuts`` is generic: it samples any log density over an unconstrained
vector (blackjax's ``window_adaptation`` then ``nuts``, the chains vmapped in one compiled
program, float64, ``jax.random`` keys) and reports blackjax's diagnostics (R-hat,
effective sample size). ``sample_posterior`` is the ``Problem`` level: the log density of a
fit's free parameters given its data and priors (``posterior_log_density``), sampled from
the fit's best point, summarised per parameter in SI (``Posterior``), with ``to_json`` for
result.json (``plot_posterior`` in plots.py draws the corner plot).

The posterior density (see fit/README.md, "Posterior sampling"): in the physical values x
of the free parameters,

    p(x | data) ∝ exp(-chi^2_data(x) / 2) * prior(x)

with prior(x) the campaign's normal prior (``prior_mean``, ``prior_sd``) where a parameter
has one and flat in the physical value where it has none, on the parameter's support (the
bounds for a bounded parameter, x > 0 for a log-transformed one), independent between
parameters. It is sampled in the unconstrained z of ``FreeParameter.to_z``, so the log
density adds the log-Jacobian log|dx/dz| of each transform. The normal priors already
enter ``Problem.residual_fn`` as extra residuals, so log p(z) = -chi^2(z) / 2 + sum_i
log|dx_i/dz_i|.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._errors import OptionError
from .._misc import progress as progress_bar
from .._misc import to_document
from .identify import fit
from .posterior_display import ESS_MIN as ESS_MIN
from .posterior_display import RHAT_MAX as RHAT_MAX
from .posterior_display import posterior_repr, to_arviz
from .problem import FreeParameter, Problem
from .result import FitResult, si_unit

GRADIENTS = ("reverse", "forward")
POSTERIOR_FIGURE = "posterior.png"
PRIOR_RULE = (
    "campaign normal prior where given, else flat in the physical value on its support "
    "(bounds, or x > 0); sampled in z with the log-Jacobian log|dx/dz|"
)

LogDensity = Callable[[Array], Array]


def _int_option(name: str, value: Any, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < least:
        raise OptionError(f"{name}: got {value!r}, expected an integer >= {least}")
    return int(value)


def _value_and_grad(fn: LogDensity, z: Array, gradient: str) -> tuple[Array, Array]:
    if gradient == "forward":
        # k tangents of one forward-mode pass; the primal is computed once (has_aux)
        g, v = jax.jacfwd(lambda zz: (lambda y: (y, y))(fn(zz)), has_aux=True)(z)
        return v, g
    return jax.value_and_grad(fn)(z)


def guarded(fn: LogDensity, gradient: str = "reverse") -> LogDensity:
    """``fn`` made safe for a sampler: where its value or gradient is not finite (a failed
    solve, a NaN) the value is -inf and the gradient 0, so the proposal is rejected rather
    than poisoning the chain. ``gradient='forward'`` computes the gradient in forward mode
    (k tangents; what a model solved with ``diffrax.ForwardMode`` needs), 'reverse' by
    ``jax.grad``. The result is differentiable once, by ``jax.grad``."""
    if gradient not in GRADIENTS:
        raise OptionError(f"gradient: got {gradient!r}, expected 'reverse' or 'forward'")

    def both(z):
        v, g = _value_and_grad(fn, z, gradient)
        ok = jnp.isfinite(v) & jnp.all(jnp.isfinite(g))
        return jnp.where(ok, v, -jnp.inf), jnp.where(ok, g, jnp.zeros_like(g))

    @jax.custom_vjp
    def logp(z):
        v = fn(z)
        return jnp.where(jnp.isfinite(v), v, -jnp.inf)

    def fwd(z):
        v, g = both(z)
        return v, g

    def bwd(g, ct):
        return (ct * g,)

    logp.defvjp(fwd, bwd)
    return logp


@dataclasses.dataclass(frozen=True)
class Chains:
    """What ``sample_nuts`` returns, the chains on axis 0 and the draws on axis 1.

    Fields: ``positions`` (chains, draws, k) the samples; ``logdensity`` (chains, draws);
    ``acceptance_rate`` (chains, draws) NUTS's mean acceptance probability per transition;
    ``divergent`` (chains, draws) bool; ``integration_steps`` (chains, draws) leapfrog
    steps (log-density gradients) per transition; ``step_size`` (chains,) and
    ``inverse_mass_matrix`` (chains, k) or (chains, k, k) as adapted; ``rhat`` (k,)
    (``blackjax.diagnostics.potential_scale_reduction``) and ``ess`` (k,)
    (``blackjax.diagnostics.effective_sample_size``) of ``positions``; ``seconds`` the
    wall time of the run, ``compile_seconds`` the part of it spent compiling."""

    positions: np.ndarray
    logdensity: np.ndarray
    acceptance_rate: np.ndarray
    divergent: np.ndarray
    integration_steps: np.ndarray
    step_size: np.ndarray
    inverse_mass_matrix: np.ndarray
    rhat: np.ndarray
    ess: np.ndarray
    seconds: float
    compile_seconds: float


def diagnostics(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R-hat, ESS) per column of ``samples`` (chains, draws, k), by blackjax's
    ``potential_scale_reduction`` and ``effective_sample_size`` (at least 2 chains)."""
    from blackjax.diagnostics import effective_sample_size, potential_scale_reduction

    x = jnp.asarray(samples, dtype=jnp.float64)
    with jax.numpy_dtype_promotion("standard"), jax.numpy_rank_promotion("allow"):
        # jitted: one compile each instead of a dispatch per array operation
        rhat = jax.jit(potential_scale_reduction)(x)
        ess = jax.jit(effective_sample_size)(x)
    return np.atleast_1d(np.asarray(rhat)), np.atleast_1d(np.asarray(ess))


def sample_nuts(
    logdensity_fn: LogDensity,
    initial_positions: Float[Array, "chains k"],
    *,
    num_warmup: int = 500,
    num_samples: int = 500,
    seed: int = 0,
    gradient: str = "reverse",
    dense_mass_matrix: bool = False,
    target_acceptance_rate: float = 0.8,
    max_num_doublings: int = 10,
) -> Chains:
    """Sample ``logdensity_fn`` (z of shape (k,) -> scalar log density, up to a constant)
    by NUTS, one chain per row of ``initial_positions`` (shape (chains, k), chains >= 2).

    Each chain runs blackjax's ``window_adaptation`` (Stan's warmup: step size by dual
    averaging to ``target_acceptance_rate``, a diagonal, or with ``dense_mass_matrix`` a
    dense, inverse mass matrix) for ``num_warmup`` steps, then ``num_samples`` NUTS
    transitions (trees of at most 2^``max_num_doublings`` leapfrog steps) at the adapted
    parameters. The chains are vmapped and the whole run is one jit-compiled program; the
    keys come from ``jax.random.PRNGKey(seed)``. The density is wrapped by ``guarded``: a
    non-finite value counts as -inf (rejected); ``gradient`` is 'reverse' (``jax.grad``)
    or 'forward' (forward mode, for models whose solve only supports it).

    Returns ``Chains`` (the draws, per-transition statistics, the adapted parameters and
    R-hat / ESS per component)."""
    import blackjax  # imported on use: only sampling needs it

    num_warmup = _int_option("num_warmup", num_warmup, 1)
    num_samples = _int_option("num_samples", num_samples, 4)
    max_num_doublings = _int_option("max_num_doublings", max_num_doublings, 1)
    if not (isinstance(target_acceptance_rate, float | int) and 0 < target_acceptance_rate < 1):
        raise OptionError(
            f"target_acceptance_rate: got {target_acceptance_rate!r}, expected a number in (0, 1)"
        )
    z0 = jnp.asarray(initial_positions, dtype=jnp.float64)
    if z0.ndim != 2 or z0.shape[0] < 2 or z0.shape[1] < 1:
        raise OptionError(
            f"initial_positions: got shape {tuple(z0.shape)}, expected (chains, k) with "
            "chains >= 2 (R-hat needs two chains)"
        )
    if not bool(jnp.all(jnp.isfinite(z0))):
        raise OptionError("initial_positions: not all finite")
    logp = guarded(logdensity_fn, gradient)
    n_chains = int(z0.shape[0])

    def one_chain(key, position):
        k_warm, k_draw = jax.random.split(key)
        # blackjax's annotations are looser than its objects (NamedTuple states): Any
        warmup: Any = blackjax.window_adaptation(
            blackjax.nuts,
            logp,
            is_mass_matrix_diagonal=not dense_mass_matrix,
            target_acceptance_rate=float(target_acceptance_rate),
            max_num_doublings=max_num_doublings,
        )
        (state, params), _ = warmup.run(k_warm, position, num_steps=num_warmup)
        kernel: Any = blackjax.nuts(logp, **params).step

        def step(st, k):
            st, info = kernel(k, st)
            return st, (
                st.position,
                st.logdensity,
                info.acceptance_rate,
                info.is_divergent,
                info.num_integration_steps,
            )

        _, draws = jax.lax.scan(step, state, jax.random.split(k_draw, num_samples))
        return draws, params["step_size"], params["inverse_mass_matrix"]

    keys = jax.random.split(jax.random.PRNGKey(seed), n_chains)
    t0 = time.perf_counter()
    # blackjax mixes Python scalars and int32 counters with float64 arrays: standard
    # promotion is what it is written for (the caller may run JAX in strict mode).
    with jax.numpy_dtype_promotion("standard"), jax.numpy_rank_promotion("allow"):
        program = jax.jit(jax.vmap(one_chain)).lower(keys, z0).compile()
        t1 = time.perf_counter()
        out = jax.block_until_ready(program(keys, z0))
    seconds = time.perf_counter() - t0
    compile_seconds = t1 - t0
    (pos, lp, acc, div, nsteps), step_size, imm = jax.tree.map(np.asarray, out)
    rhat, ess = diagnostics(pos)
    return Chains(
        positions=pos,
        logdensity=lp,
        acceptance_rate=acc,
        divergent=div.astype(bool),
        integration_steps=nsteps,
        step_size=step_size,
        inverse_mass_matrix=imm,
        rhat=rhat,
        ess=ess,
        seconds=seconds,
        compile_seconds=compile_seconds,
    )


def log_jacobian(f: FreeParameter, z: Array) -> Array:
    """log|dx/dz| of ``f``'s transform at unconstrained ``z`` (stable in the tails): z for
    the log transform, log(hi - lo) + log sigmoid(z) + log sigmoid(-z) for the logit."""
    if f.lower is not None and f.upper is not None:
        return math.log(f.upper - f.lower) + jax.nn.log_sigmoid(z) + jax.nn.log_sigmoid(-z)
    return z


def posterior_log_density(problem: Problem) -> LogDensity:
    """``logp(z)``: the log posterior density of ``problem`` over the unconstrained z
    (shape (k,)), up to a constant: -chi^2(z) / 2 (data and the campaign's normal priors,
    ``Problem.residual_fn``) + sum of log|dx/dz| (flat in the physical value where no
    prior is given). Differentiate it in forward mode (the solves use
    ``diffrax.ForwardMode``): ``guarded(logp, 'forward')``."""
    rfn = problem.residual_fn()
    free = problem.free

    def logp(z):
        r = rfn(z)
        jac = sum(log_jacobian(f, z[i]) for i, f in enumerate(free))
        return -0.5 * jnp.sum(r**2) + jac

    return logp


_NOT_WRITTEN = {"json": False}  # the draws, the problem, the display unit: not in result.json
_KEYED = {"json": False}  # the parameter's name: the key of its entry


@dataclasses.dataclass(frozen=True)
class ParameterPosterior:
    """The posterior of one free parameter, SI throughout.

    Fields: ``name``; ``unit`` (its SI unit, '1' if dimensionless); ``samples`` (chains,
    draws) [SI]; ``mean``, ``sd``, ``median``; ``ci_95`` the equal-tailed 95 % credible
    interval (2.5 and 97.5 % quantiles of all draws); ``rhat`` and ``ess`` of its draws;
    ``shown``: (label, factor from SI) of the campaign's unit (as ``ParameterFit.shown``)."""

    name: str = dataclasses.field(metadata=_KEYED)
    unit: str
    samples: np.ndarray = dataclasses.field(metadata=_NOT_WRITTEN)
    mean: float
    sd: float
    median: float
    ci_95: tuple[float, float]
    rhat: float
    ess: float
    shown: tuple[str, float] = dataclasses.field(default=("", 1.0), metadata=_NOT_WRITTEN)

    def in_shown_unit(self) -> dict[str, Any]:
        """mean, sd, median and the credible interval in the ``shown`` unit, with its
        label."""
        label, f = self.shown
        return dict(
            unit=label or "1",
            mean=self.mean * f,
            sd=self.sd * f,
            median=self.median * f,
            ci_95=[self.ci_95[0] * f, self.ci_95[1] * f],
        )

    def to_json(self) -> dict[str, Any]:
        """The parameter's entry of result.json's ``posterior`` block (SI, then
        ``in_campaign_unit``)."""
        return to_document(self, last={"in_campaign_unit": self.in_shown_unit()})


@dataclasses.dataclass(frozen=True)
class Posterior:
    """The result of ``sample_posterior``.

    Fields: ``problem``; ``parameters``: name -> ``ParameterPosterior`` in the problem's
    order; ``samples`` (chains, draws, k) [SI]; ``num_chains``, ``num_warmup``,
    ``num_samples`` (draws per chain after warmup); ``seed``; ``start`` ('fit' when
    started at a given ``FitResult``, 'fit (run here)' otherwise); ``divergences`` the
    number of divergent transitions after warmup; ``acceptance_rate`` their mean
    acceptance probability; ``step_size`` (chains,) adapted; ``gradients`` the total
    number of log-density gradients after warmup (all chains); ``seconds`` the wall time
    of the sampling (the fit not included), ``compile_seconds`` the part of it spent
    compiling; ``passed`` whether every R-hat <
    ``RHAT_MAX`` and every ESS > ``ESS_MIN`` and no transition diverged; ``warnings`` what
    failed, in words.

    The dict views ``mean``, ``sd``, ``ci95``, ``rhat`` and ``ess`` are keyed by name."""

    problem: Problem = dataclasses.field(metadata=_NOT_WRITTEN)
    parameters: dict[str, ParameterPosterior]
    samples: np.ndarray = dataclasses.field(metadata=_NOT_WRITTEN)
    num_chains: int
    num_warmup: int
    num_samples: int
    seed: int
    start: str
    divergences: int
    acceptance_rate: float
    step_size: np.ndarray
    gradients: int
    seconds: float
    compile_seconds: float
    passed: bool
    warnings: tuple[str, ...]

    @property
    def mean(self) -> dict[str, float]:
        """name -> posterior mean [SI]."""
        return {n: p.mean for n, p in self.parameters.items()}

    @property
    def sd(self) -> dict[str, float]:
        """name -> posterior standard deviation [SI]."""
        return {n: p.sd for n, p in self.parameters.items()}

    @property
    def ci95(self) -> dict[str, tuple[float, float]]:
        """name -> 95 % credible interval [SI]."""
        return {n: p.ci_95 for n, p in self.parameters.items()}

    @property
    def rhat(self) -> dict[str, float]:
        """name -> R-hat."""
        return {n: p.rhat for n, p in self.parameters.items()}

    @property
    def ess(self) -> dict[str, float]:
        """name -> effective sample size."""
        return {n: p.ess for n, p in self.parameters.items()}

    def __repr__(self) -> str:
        return posterior_repr(self)  # one line: the means and the verdict, not the problem

    def to_arviz(self, units: str = "campaign") -> Any:
        """The draws as an ArviZ ``InferenceData``: a variable per parameter, dims (chain,
        draw), in the campaign's unit (``units='campaign'``) or SI (``'si'``), the unit in
        its attrs. Needs ArviZ: ``pip install spinejax[arviz]``."""
        return to_arviz(self, units)

    def to_json(self) -> dict[str, Any]:
        """The ``posterior`` block of result.json (the draws themselves are left out)."""
        return to_document(
            self,
            first={"method": "NUTS (blackjax window_adaptation + nuts)", "prior": PRIOR_RULE},
            last={"thresholds": dict(rhat_max=RHAT_MAX, ess_min=ESS_MIN)},
        )


def _laplace_factor(start: FitResult) -> np.ndarray:
    """Cholesky factor of the fit's Gauss-Newton covariance in z (from its standard errors
    and correlation), or a diagonal stand-in where that is not positive definite."""
    se_z = []
    for f in start.problem.free:
        p = start.parameters[f.key]
        se = p.standard_error  # None where the fit reports none (non-identifiable)
        se_z.append(float("nan") if se is None else se / float(f.dx_dz(p.estimate)))
    se = np.asarray(se_z, dtype=float)
    corr = np.asarray(start.correlation, dtype=float)
    if np.all(np.isfinite(se)) and np.all(se > 0) and np.all(np.isfinite(corr)):
        cov = corr * np.outer(se, se)
        try:
            return np.linalg.cholesky(cov + 1e-12 * np.diag(np.diag(cov)))
        except np.linalg.LinAlgError:
            pass
    se = np.where(np.isfinite(se) & (se > 0), np.minimum(se, 1.0), 1.0)
    return np.diag(se)


def sample_posterior(
    problem: Problem,
    *,
    start: FitResult | None = None,
    num_warmup: int = 500,
    num_samples: int = 500,
    num_chains: int = 4,
    seed: int = 0,
    jitter: float = 0.1,
    progress: bool = False,
) -> Posterior:
    """Sample the posterior of ``problem``'s free parameters by NUTS through the model.

    The density is ``posterior_log_density`` (the data's chi^2, the campaign's normal
    priors, flat in the physical value where none is given; see the module docstring),
    with forward-mode gradients. The chains start at the best fit: ``start`` (a
    ``FitResult`` of this problem's parameters), or, when None, a fit run here
    (``fit(problem, multistart=1, profile=False)``, from the campaign's start). Sampling
    is in whitened coordinates u, z = z_fit + L u with L the Cholesky factor of the fit's
    Gauss-Newton covariance (a linear map, so the density is unchanged up to a constant);
    each chain starts at u ~ N(0, ``jitter``^2 I). Then ``sample_nuts``: ``num_chains``
    vmapped chains (>= 2) of ``num_warmup`` adaptation steps and ``num_samples`` draws,
    keys from ``seed``. ``progress`` shows a stage bar on stderr.

    Returns a ``Posterior``: per parameter the draws [SI], mean, sd, median, 95 % credible
    interval, R-hat and ESS; divergences, acceptance rate, run time; ``passed`` and
    ``warnings`` say whether R-hat < 1.01, ESS > 100 and no divergences hold."""
    num_chains = _int_option("num_chains", num_chains, 2)
    num_warmup = _int_option("num_warmup", num_warmup, 1)
    num_samples = _int_option("num_samples", num_samples, 4)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise OptionError(f"seed: got {seed!r}, expected an integer")
    if not (isinstance(jitter, float | int) and not isinstance(jitter, bool) and jitter >= 0):
        raise OptionError(f"jitter: got {jitter!r}, expected a number >= 0")
    stages = 2 if start is None else 1
    with progress_bar(stages, desc="posterior", enabled=progress, unit="stage") as bar:
        if start is None:
            bar.set_description("posterior: fit (start)")
            start = fit(problem, multistart=1, profile=False)
            bar.update(1)
            origin = "fit (run here)"
        else:
            if list(start.parameters) != problem.names:
                raise OptionError(
                    f"start: a fit of {list(start.parameters)}, expected one of this problem's "
                    f"free parameters {problem.names}"
                )
            origin = "fit"
        z_fit = np.asarray(start.z, dtype=float)
        if not np.all(np.isfinite(z_fit)):
            raise OptionError(f"start: its best point z = {z_fit.tolist()} is not finite")
        L = jnp.asarray(_laplace_factor(start))
        zc = jnp.asarray(z_fit)
        logp_z = posterior_log_density(problem)

        def logp_u(u):
            return logp_z(zc + L @ u)

        k = len(problem.free)
        key = jax.random.fold_in(jax.random.PRNGKey(seed), 1)  # not the samplers' keys
        u0 = jitter * jax.random.normal(key, (num_chains, k))
        bar.set_description(
            f"posterior: NUTS {num_chains} chains x ({num_warmup} + {num_samples}) steps"
        )
        chains = sample_nuts(
            logp_u,
            u0,
            num_warmup=num_warmup,
            num_samples=num_samples,
            seed=seed,
            gradient="forward",
        )
        bar.update(1)

    u = chains.positions  # (chains, draws, k)
    z = z_fit[None, None, :] + np.einsum("ij,cdj->cdi", np.asarray(L), u)
    with jax.numpy_dtype_promotion("standard"):
        x = np.stack(
            [np.asarray(f.from_z(jnp.asarray(z[..., i]))) for i, f in enumerate(problem.free)],
            axis=-1,
        )
    rhat, ess = diagnostics(x)
    params: dict[str, ParameterPosterior] = {}
    warnings: list[str] = []
    for i, f in enumerate(problem.free):
        xi = x[..., i]
        flat = xi.ravel()
        lo, hi = np.quantile(flat, [0.025, 0.975])
        params[f.key] = ParameterPosterior(
            name=f.key,
            unit=si_unit(f.name),
            samples=xi,
            mean=float(np.mean(flat)),
            sd=float(np.std(flat, ddof=1)),
            median=float(np.median(flat)),
            ci_95=(float(lo), float(hi)),
            rhat=float(rhat[i]),
            ess=float(ess[i]),
            shown=f.shown(),
        )
        if not rhat[i] < RHAT_MAX:
            warnings.append(f"{f.key}: R-hat {float(rhat[i]):.4g} >= {RHAT_MAX}")
        if not ess[i] > ESS_MIN:
            warnings.append(f"{f.key}: effective sample size {float(ess[i]):.4g} <= {ESS_MIN:g}")
    divergences = int(chains.divergent.sum())
    if divergences:
        warnings.append(f"{divergences} divergent transitions after warmup")
    if not np.all(np.isfinite(chains.logdensity)):
        warnings.append("some draws have a non-finite log density")
    return Posterior(
        problem=problem,
        parameters=params,
        samples=x,
        num_chains=num_chains,
        num_warmup=num_warmup,
        num_samples=num_samples,
        seed=seed,
        start=origin,
        divergences=divergences,
        acceptance_rate=float(np.mean(chains.acceptance_rate)),
        step_size=chains.step_size,
        gradients=int(chains.integration_steps.sum()),
        seconds=chains.seconds,
        compile_seconds=chains.compile_seconds,
        passed=not warnings,
        warnings=tuple(warnings),
    )
