"""A posterior for a reader: ``format_posterior`` (the table ``spinejax fit --posterior``
prints), the short ``repr`` of a ``Posterior`` and its ArviZ ``InferenceData``
(``to_arviz``; ArviZ is the optional extra ``spinejax[arviz]``)."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from .._errors import OptionError

# The functions take a ``Posterior`` (posterior.py, which imports this module: its methods
# ``__repr__`` and ``to_arviz`` call these), typed Any to keep the import one-way.
Posterior = Any

# Pass marks of the diagnostics (Vehtari et al. 2021): R-hat below 1.01 and a bulk
# effective sample size above 100 for every parameter.
RHAT_MAX = 1.01
ESS_MIN = 100.0
#: The quantiles ``format_posterior`` shows, as fractions.
QUANTILES = (0.025, 0.5, 0.975)
ARVIZ_UNITS = ("campaign", "si")


def format_posterior(post: Posterior) -> str:
    """The posterior table as text: a header line (chains, draws, warmup, run time), then
    per parameter, in the campaign's unit (the unit its ``[free]`` entry names; SI where it
    names none), the posterior mean, sd, the 2.5 / 50 / 97.5 % quantiles of all draws, the
    R-hat and the bulk effective sample size; last the divergences, the acceptance rate and
    the verdict of the diagnostics (R-hat < 1.01, ESS > 100, no divergence) or what failed.
    ``spinejax fit --posterior`` prints the same table."""
    lines = [
        f"posterior (NUTS): {post.num_chains} chains x {post.num_samples} draws after "
        f"{post.num_warmup} warmup steps, {post.seconds:.0f} s "
        f"({post.compile_seconds:.0f} s compiling)",
        f"{'parameter':<10} {'unit':<6} {'mean':>11} {'sd':>10} {'2.5 %':>11} {'50 %':>11} "
        f"{'97.5 %':>11} {'R-hat':>7} {'ESS':>7}",
    ]
    for n, p in post.parameters.items():
        label, f = p.shown
        q = np.quantile(np.asarray(p.samples).ravel(), QUANTILES) * f
        lines.append(
            f"{n:<10} {label or '1':<6} {p.mean * f:>11.5g} {p.sd * f:>10.3g} {q[0]:>11.5g} "
            f"{q[1]:>11.5g} {q[2]:>11.5g} {p.rhat:>7.4f} {p.ess:>7.0f}"
        )
    verdict = (
        f"pass (R-hat < {RHAT_MAX}, ESS > {ESS_MIN:g})"
        if post.passed
        else "FAIL: " + "; ".join(post.warnings)
    )
    lines.append(
        f"divergences = {post.divergences}, acceptance = {post.acceptance_rate:.2f}, "
        f"diagnostics: {verdict}"
    )
    return "\n".join(lines)


def posterior_repr(post: Posterior) -> str:
    """``repr(post)``: one line, each parameter's mean +- sd in the campaign's unit with its
    R-hat, the draws and the verdict (not the nested problem, not the draws)."""
    parts = []
    for n, p in post.parameters.items():
        label, f = p.shown
        unit = f" {label}" if label else ""
        parts.append(f"{n}={p.mean * f:.5g} +- {p.sd * f:.3g}{unit} (R-hat {p.rhat:.3f})")
    verdict = "passed" if post.passed else f"{len(post.warnings)} warnings"
    return (
        f"Posterior({', '.join(parts)}; {post.num_chains} chains x {post.num_samples} draws, "
        f"{post.divergences} divergences, {verdict})"
    )


def to_arviz(post: Posterior, units: str = "campaign") -> Any:
    """``post``'s draws as an ArviZ ``InferenceData``: a ``posterior`` group with one
    variable per free parameter, dims (chain, draw) of shape (num_chains, num_samples), in
    the campaign's unit (``units='campaign'``, the unit ``format_posterior`` shows) or SI
    (``units='si'``). Each variable's attrs hold ``units`` (its label, '1' if
    dimensionless), ``si_unit`` and ``to_si`` (the factor from its values to SI); the
    group's attrs the sampler's settings (seed, warmup, divergences). ArviZ's ``rhat`` with
    ``method='identity'`` and ``ess`` with ``method='identity'`` are the estimators of
    ``Posterior.rhat`` / ``Posterior.ess`` (blackjax's); ArviZ's defaults (rank-normalized
    split R-hat, bulk ESS) are its own, stricter ones. Needs ArviZ:
    ``pip install spinejax[arviz]``."""
    if units not in ARVIZ_UNITS:
        raise OptionError(f"units: got {units!r}, expected one of {list(ARVIZ_UNITS)}")
    try:
        with warnings.catch_warnings():  # arviz 0.x announces its 1.0 refactor on import
            warnings.filterwarnings("ignore", "ArviZ is undergoing", FutureWarning)
            import arviz as az
    except ImportError:
        raise ImportError(
            "Posterior.to_arviz needs ArviZ, an optional dependency of spinejax: "
            "pip install spinejax[arviz]"
        ) from None
    data, var_attrs = {}, {}
    for n, p in post.parameters.items():
        label, f = p.shown if units == "campaign" else (p.unit, 1.0)
        data[n] = np.asarray(p.samples, dtype=float) * f
        var_attrs[n] = dict(units=label or "1", si_unit=p.unit, to_si=1.0 / f)
    idata: Any = az.from_dict(
        posterior=data,
        attrs=dict(
            inference_library="blackjax",
            sampler="NUTS (blackjax window_adaptation + nuts)",
            spinejax_units=units,
            num_warmup=post.num_warmup,
            seed=post.seed,
            start=post.start,
            divergences=post.divergences,
            acceptance_rate=post.acceptance_rate,
        ),
    )
    for n, attrs in var_attrs.items():
        idata.posterior[n].attrs.update(attrs)
    return idata
