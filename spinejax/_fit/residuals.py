"""The whitened residuals of a fit as a pytree (``Residuals``), and the transforms between
a parameter's physical value and the unconstrained space the optimisers work in.

Free parameters live in an unconstrained space z: log(x) for a positive property, or
logit((x - lo) / (hi - lo)) when bounds are given (dynamax's to/from_unconstrained); the
physical values stay physical everywhere else.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from .._components.parameters import component_field, with_components
from .._inputs.forcing import Pulse
from .._inputs.properties import Properties
from .._solve.options import SolveOptions
from .specimens import SpecimenGroup, model_outputs, specimen_outputs


def from_unconstrained(z, bounded: bool, lower, upper):
    """x(z): lower + (upper - lower) sigmoid(z) when ``bounded``, else exp(z) [SI]."""
    return lower + (upper - lower) * jax.nn.sigmoid(z) if bounded else jnp.exp(z)


def to_unconstrained(x, bounded: bool, lower, upper):
    """z(x), the inverse of ``from_unconstrained``: logit((x - lower) / (upper - lower)) or
    log(x)."""
    if bounded:
        u = (x - lower) / (upper - lower)
        return jnp.log(u) - jnp.log1p(-u)
    return jnp.log(x)


class Residuals(eqx.Module):
    """The whitened residuals of a ``Problem`` as a pytree: every value (fixed properties,
    bounds, priors, data, sigmas, save times, pulse parameters) is an array leaf and only
    what shapes the program (the names, transforms, observables and channels) is static, so
    the fit's compiled programs take a new campaign of the same shape (other data, starts,
    bounds or fixed values) without recompiling.

    With specimens (``Problem.specimens``), ``groups`` hold them (``SpecimenGroup``s; the
    series fields are then empty) and ``order`` takes their outputs to the data vector's
    order.

    ``res(z)`` -> r, shape (n_rows + n_priors,): w_i (m_i(theta(z)) - d_i) / sigma_i (w_i 0
    for a sample past its series' ``t_max``, else 1), then
    (x_j - prior_mean_j) / prior_sd_j for each parameter with a prior; ``res(z, data)``
    the same against other data [SI], shape (n_rows,)."""

    base: Properties
    lower: Float[Array, " k"]
    upper: Float[Array, " k"]
    prior_mean: Float[Array, " p"]
    prior_sd: Float[Array, " p"]
    data: Float[Array, " n"]
    sigma: Float[Array, " n"]
    weight: Float[Array, " n"]
    pulses: tuple[Pulse, ...]
    times: tuple[Float[Array, " T"], ...]
    overrides: tuple[dict[str, Float[Array, ""]], ...]
    options: SolveOptions
    groups: tuple[SpecimenGroup, ...]
    order: Int[Array, " n"]
    names: tuple[str, ...] = eqx.field(static=True)
    bounded: tuple[bool, ...] = eqx.field(static=True)
    observables: tuple[str, ...] = eqx.field(static=True)
    channels: tuple[tuple[str, ...], ...] = eqx.field(static=True)
    priors: tuple[int, ...] = eqx.field(static=True)

    def values(self, z: Float[Array, " k"]) -> Float[Array, " k"]:
        """The physical values [SI] at ``z``, shape (k,)."""
        return jnp.stack(
            [
                from_unconstrained(z[i], b, self.lower[i], self.upper[i])
                for i, b in enumerate(self.bounded)
            ]
        )

    def props(self, z: Float[Array, " k"]) -> Properties:
        """The properties at ``z``."""
        x = self.values(z)
        return self.base.replace(
            **{n: x[i] for i, n in enumerate(self.names) if component_field(n) is None}
        )

    def solve_options(self, z: Float[Array, " k"]) -> SolveOptions:
        """The solve options at ``z``: its components' free parameters set."""
        return with_components(self.options, self.names, self.values(z))

    def predictions(self, z: Float[Array, " k"]) -> Float[Array, " n"]:
        """Model predictions [SI], shape (n_rows,), in the order of the data vector."""
        return self.predict(z)[0]

    def predict(self, z: Float[Array, " k"]) -> tuple[Float[Array, " n"], Bool[Array, " n"]]:
        """(predictions [SI], within the moderate-rotation theory), each (n_rows,): a
        scalar is always 'within'; a series sample is when its solve's ``valid`` is. With
        specimens, every specimen group is one vmapped evaluation (``specimen_outputs``)."""
        if self.groups:
            x = self.values(z)
            outs = [specimen_outputs(x[g.index], g, self.options) for g in self.groups]
            pred = jnp.concatenate([y.reshape(-1) for y, _ in outs])[self.order]
            ok = jnp.concatenate([w.reshape(-1) for _, w in outs])[self.order]
            return pred, ok > 0.5
        pred, ok = model_outputs(
            self.props(z),
            self.solve_options(z),
            self.observables,
            self.pulses,
            self.times,
            self.overrides,
            self.channels,
        )
        return pred, ok > 0.5

    def __call__(self, z: Float[Array, " k"], data: Float[Array, " n"] | None = None):
        return self.whiten(z, self.predictions(z), data)

    def whiten(
        self, z: Float[Array, " k"], pred: Float[Array, " n"], data: Float[Array, " n"] | None
    ) -> Float[Array, " m"]:
        """The residual vector from the predictions ``pred`` at ``z`` (see the class)."""
        d = self.data if data is None else data
        r = self.weight * (pred - d) / self.sigma
        if self.priors:
            x = self.values(z)[jnp.asarray(self.priors)]
            r = jnp.concatenate([r, (x - self.prior_mean) / self.prior_sd])
        return r
