"""What a fit is asked: the free parameters, the data, and the model that predicts them.

The objective is chi^2(theta) = sum_i ((m_i(theta) - d_i) / sigma_i)^2 (+ prior terms), with
m_i an observable of the model (``observe``) or a channel of a solve at the measured times.
Free parameters live in an unconstrained space z (``residuals``: log or logit); the
physical values stay physical everywhere else. A campaign of several specimens:
``specimens``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._components.parameters import (
    COMPONENTS,
    check_component_parameter,
    component_field,
    parameter_kind,
    with_components,
)
from .._errors import CampaignError
from .._inputs.forcing import Pulse
from .._inputs.properties import PROPERTY_FIELDS, Properties
from .._observables import FIT_OPTIONS, OBSERVABLES
from .._outputs.response import CHANNELS
from .._solve.options import OPTION_NAMES, SolveOptions
from .._units import shown_unit, user_value, written_unit
from .residuals import Residuals, from_unconstrained, to_unconstrained
from .specimens import Specimen, build_groups, check_specimens


def _set_si(obj: Any, attr: str, field: str, kind: str) -> None:
    """Put ``obj.attr`` in SI by the API's unit rule (``user_value``: a unit string or pint
    Quantity converted, an array taken as SI, a bare Python number refused for a dimensional
    kind): a scalar becomes a NumPy float64, which passes the rule again (``replace``)."""
    v = getattr(obj, attr)
    if v is not None:
        v = user_value(v, field, kind)
        object.__setattr__(obj, attr, np.float64(v) if np.ndim(v) == 0 else np.asarray(v, float))


@dataclasses.dataclass(frozen=True)
class FreeParameter:
    """A free property.

    Fields: ``name`` (a key of ``PROPERTY_FIELDS``, or a component's parameter by its path,
    ``'material.beta'``: the field ``beta`` of the options' material, checked by the
    ``Problem``); ``start``; optional ``lower`` and
    ``upper`` bounds (both or neither: the logit transform; without them the property is
    fitted in log space and must be positive); optional normal prior ``prior_mean`` /
    ``prior_sd`` on the physical value; ``unit``, the unit tables, figures and error
    messages show it in (a pint spelling such as ``'psi'``; '' for SI, MPa for a modulus;
    default: the unit ``start`` was written in); ``specimen``: '' for a parameter shared by
    the campaign, else the ``Specimen`` whose own it is (its ``key`` is then
    ``'Y0[S1]'``); ``population``: a specimen's parameter whose values over the
    specimens are drawn from one lognormal population, fitted after the joint fit
    (``FitResult.populations``; every specimen freeing it must say so, at least two). The values
    follow the API's unit rule
    (``'8000 psi'``, a pint Quantity, or an array in SI; a bare Python number only for a
    dimensionless property such as ``lam_bar``) and are stored in SI.
    Bad values raise ``CampaignError`` (``UnitError`` for a missing or wrong unit)."""

    name: str
    start: float
    lower: float | None = None
    upper: float | None = None
    prior_mean: float | None = None
    prior_sd: float | None = None
    unit: str = ""
    specimen: str = ""
    population: bool = False

    @property
    def key(self) -> str:
        """The parameter's name in results and tables: ``name``, or ``'name[specimen]'``
        for a specimen's own."""
        return f"{self.name}[{self.specimen}]" if self.specimen else self.name

    def shown(self) -> tuple[str, float]:
        """(label, factor from SI) of the unit this parameter is shown in."""
        return shown_unit(parameter_kind(self.name), f"1 {self.unit}" if self.unit else None)

    def fmt(self, v: float) -> str:
        """SI value ``v`` written in the shown unit: ``'7428 psi'``."""
        label, factor = self.shown()
        return f"{v * factor:.6g} {label}".strip()

    def __post_init__(self):
        if self.name not in PROPERTY_FIELDS and component_field(self.name) is None:
            raise CampaignError(
                f"free parameter {self.name!r}: unknown property; expected one of "
                f"{sorted(PROPERTY_FIELDS)} or a component's parameter "
                f"({', '.join(c + '.NAME' for c in COMPONENTS)})"
            )
        if not self.unit and (written := written_unit(self.start)) is not None:
            object.__setattr__(self, "unit", f"{written:~}")
        kind = parameter_kind(self.name)
        for attr in ("start", "lower", "upper", "prior_mean", "prior_sd"):
            _set_si(self, attr, f"{self.key}.{attr}", kind)
        if (self.lower is None) != (self.upper is None):
            raise CampaignError(f"{self.key}: give both bounds or neither")
        if not math.isfinite(self.start):
            raise CampaignError(f"{self.key}: start {self.start} is not finite")
        f = self.fmt
        if self.lower is not None and self.upper is not None:
            if not self.lower < self.upper:
                raise CampaignError(
                    f"{self.key}: lower bound {f(self.lower)} >= upper bound {f(self.upper)}"
                )
            if not self.lower < self.start < self.upper:
                raise CampaignError(
                    f"{self.key}: start {f(self.start)} is outside the bounds "
                    f"({f(self.lower)}, {f(self.upper)})"
                )
        elif self.start <= 0:
            raise CampaignError(
                f"{self.key}: start {f(self.start)} must be positive (log transform); give "
                "bounds for a parameter that can be zero or negative"
            )
        if (self.prior_mean is None) != (self.prior_sd is None):
            raise CampaignError(f"{self.key}: give both prior_mean and prior_sd or neither")
        if self.prior_sd is not None and not self.prior_sd > 0:
            raise CampaignError(f"{self.key}: prior sd {f(self.prior_sd)} must be positive")

    @property
    def bounded(self) -> bool:
        """Whether the parameter has bounds (logit transform) or not (log transform)."""
        return self.lower is not None

    def to_z(self, x):
        """Physical value(s) [SI] -> unconstrained z."""
        return to_unconstrained(x, self.bounded, self.lower, self.upper)

    def from_z(self, z):
        """Unconstrained z -> physical value(s) [SI]."""
        return from_unconstrained(z, self.bounded, self.lower, self.upper)

    def dx_dz(self, x):
        """dx/dz at physical value ``x`` (the delta method's factor)."""
        if self.lower is not None and self.upper is not None:
            lo, hi = self.lower, self.upper
            return (x - lo) * (hi - x) / (hi - lo)
        return x


@dataclasses.dataclass(frozen=True)
class ScalarData:
    """One scalar observation: ``id``; ``observable`` (a key of ``OBSERVABLES``); ``value``
    and ``sigma`` (> 0), by the API's unit rule (``'150 ft/s'``, a pint Quantity, or an
    array in the observable's SI unit), stored in SI; ``source`` (free text); ``unit`` the
    unit the data file wrote it in (messages show it; '' for SI); ``specimen`` the
    ``Specimen`` it was measured on ('' in a campaign without specimens)."""

    id: str
    observable: str
    value: float
    sigma: float
    source: str = ""
    unit: str = ""
    specimen: str = ""

    def __post_init__(self):
        if self.observable not in OBSERVABLES:
            raise CampaignError(
                f"data {self.id!r}: unknown observable {self.observable!r}; expected one of "
                f"{sorted(OBSERVABLES)}"
            )
        kind = OBSERVABLES[self.observable][0]
        for attr in ("value", "sigma"):
            _set_si(self, attr, f"data {self.id}.{attr}", kind)
        if not (math.isfinite(self.value) and math.isfinite(self.sigma)):
            raise CampaignError(
                f"data {self.id!r}: value {self.value} or sigma {self.sigma} is not finite"
            )
        if not self.sigma > 0:
            raise CampaignError(f"data {self.id!r}: sigma = {self.sigma} must be > 0")


@dataclasses.dataclass(frozen=True)
class SeriesData:
    """A measured time history under one pulse.

    Fields: ``id``; ``pulse`` (the experiment's base acceleration); ``times``, shape (T,),
    strictly increasing; ``channels``: channel name (a key of ``CHANNELS``) -> values, shape
    (T,); ``sigmas``: channel -> sigma (> 0); ``overrides``: properties of this specimen
    only. Every value follows the API's unit rule (arrays are SI: ``times`` in s, a force
    channel in N; a pint Quantity or a unit string is converted: ``sigmas={'base_force':
    '50 lbf'}``; a bare Python number is refused for a dimensional value); ``columns``:
    channel -> the data file's column name (its unit suffix, e.g. ``base_force_lbf``, is the
    unit figures show it in; SI when absent);
    ``t_max`` [s]: samples at or after it stay in the data vector but are not fitted
    (weight 0; ``fit(valid_only=True)`` sets it where the theory ends), None: all used;
    ``specimen`` the ``Specimen`` it was measured on ('' in a campaign without specimens:
    then ``overrides`` say what differs)."""

    id: str
    pulse: Pulse
    times: np.ndarray
    channels: dict[str, np.ndarray]
    sigmas: dict[str, float]
    overrides: dict[str, float] = dataclasses.field(default_factory=dict)
    columns: dict[str, str] = dataclasses.field(default_factory=dict)
    t_max: float | None = None
    specimen: str = ""

    @property
    def used(self) -> np.ndarray:
        """(T,) whether each sample is fitted (before ``t_max``)."""
        t = np.asarray(self.times)
        return np.ones(t.shape, bool) if self.t_max is None else t < self.t_max

    def __post_init__(self):
        _set_si(self, "times", f"series {self.id}.times", "time")
        _set_si(self, "t_max", f"series {self.id}.t_max", "time")
        where = f"series {self.id}"
        chans = {
            ch: user_value(v, f"{where}.channels.{ch}", CHANNELS[ch][0]) if ch in CHANNELS else v
            for ch, v in self.channels.items()
        }
        sig = {
            ch: np.float64(user_value(v, f"{where}.sigmas.{ch}", CHANNELS[ch][0]))
            if ch in CHANNELS and v is not None
            else v
            for ch, v in self.sigmas.items()
        }
        over = {
            k: user_value(v, f"{where}.overrides.{k}", PROPERTY_FIELDS[k][0])
            if k in PROPERTY_FIELDS
            else v
            for k, v in self.overrides.items()
        }
        object.__setattr__(self, "channels", chans)
        object.__setattr__(self, "sigmas", sig)
        object.__setattr__(self, "overrides", over)
        t = np.asarray(self.times)
        if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise CampaignError(f"series {self.id!r}: times must be finite and strictly increasing")
        for ch, v in self.channels.items():
            if ch not in CHANNELS:
                raise CampaignError(
                    f"series {self.id!r}: unknown channel {ch!r}; "
                    f"expected one of {sorted(CHANNELS)}"
                )
            if np.shape(v) != t.shape:
                raise CampaignError(
                    f"series {self.id!r}, channel {ch}: got {np.size(v)} values of shape "
                    f"{np.shape(v)} for {t.size} times, expected one value per time "
                    f"(shape {t.shape})"
                )
            if not np.all(np.isfinite(v)):
                bad = int(np.flatnonzero(~np.isfinite(np.asarray(v, dtype=float)))[0])
                raise CampaignError(
                    f"series {self.id!r}, channel {ch}: got {np.asarray(v).flat[bad]} at "
                    f"t = {t[bad]:.6g} s (sample {bad}), expected finite values"
                )
            s = self.sigmas.get(ch)
            if s is None or not (math.isfinite(s) and s > 0):
                raise CampaignError(f"series {self.id!r}, channel {ch}: sigma {s!r} must be > 0")
        for k in self.overrides:
            if k not in PROPERTY_FIELDS:
                raise CampaignError(
                    f"series {self.id!r}: override of unknown property {k!r}; expected one of "
                    f"{sorted(PROPERTY_FIELDS)}"
                )


@dataclasses.dataclass(frozen=True)
class Problem:
    """A weighted least-squares problem through the solved model.

    Fields: ``base`` (the fixed properties, SI); ``free`` (the ``FreeParameter``s, at least
    one, no repeats); ``scalars`` and ``series`` (the data, at least one of them);
    ``options``: the ``SolveOptions`` of every model evaluation (mode counts, supports,
    tolerances, solver; default ``FIT_OPTIONS``: 16 axial, 8 bending modes, pinned; the save
    times come from each series); ``name``; ``specimens``: the ``Specimen``s of a campaign
    of several (each datum's ``specimen`` names its own; a ``FreeParameter`` with a
    ``specimen`` is that specimen's alone, one without is shared), () for one specimen."""

    base: Properties
    free: tuple[FreeParameter, ...]
    scalars: tuple[ScalarData, ...] = ()
    series: tuple[SeriesData, ...] = ()
    options: SolveOptions = FIT_OPTIONS
    name: str = "fit"
    specimens: tuple[Specimen, ...] = ()

    def __post_init__(self):
        if not self.free:
            raise CampaignError("a fit needs at least one free parameter")
        if not self.scalars and not self.series:
            raise CampaignError("a fit needs data: scalar observations or time series")
        check_specimens(self.specimens, self.free, self.scalars, self.series, self.base)
        names = self.names
        if len(set(names)) != len(names):
            raise CampaignError(f"free parameters repeated: {names}")
        for f in self.free:
            check_component_parameter(f.name, self.options)

    def replace(self, **changes: Any) -> Problem:
        """A copy with some fields changed; ``SolveOptions`` field names (``n_axial=8``,
        ``rtol=1e-6``, ...) change ``options``."""
        solve = {k: changes.pop(k) for k in list(changes) if k in OPTION_NAMES}
        if solve:
            changes["options"] = changes.get("options", self.options).replace(**solve)
        return dataclasses.replace(self, **changes)

    def with_data(self, data: np.ndarray) -> Problem:
        """A copy measured as ``data`` [SI], shape (n_rows,), in the order of
        ``data_vector`` (scalars, then each series' channels): the same shape of problem,
        so its fits reuse the compiled programs (a noise draw of a coverage study)."""
        d = np.asarray(data, float)
        n_rows = len(self.data_vector()[0])
        if d.shape != (n_rows,) or not np.all(np.isfinite(d)):
            raise CampaignError(
                f"data: got shape {d.shape}{'' if np.all(np.isfinite(d)) else ' with NaN'}, "
                f"expected ({n_rows},) finite values (the data vector)"
            )
        scalars = tuple(
            dataclasses.replace(s, value=np.float64(v))
            for s, v in zip(self.scalars, d[: len(self.scalars)], strict=True)
        )
        j, series = len(self.scalars), []
        for s in self.series:
            n = len(s.times)
            chans = {ch: d[j + i * n : j + (i + 1) * n].copy() for i, ch in enumerate(s.channels)}
            series.append(dataclasses.replace(s, channels=chans))
            j += n * len(s.channels)
        return dataclasses.replace(self, scalars=scalars, series=tuple(series))

    @property
    def names(self) -> list[str]:
        """The free parameters' keys (``FreeParameter.key``: ``'E'``, ``'Y0[S1]'``), in
        order (the order of z)."""
        return [f.key for f in self.free]

    @property
    def n_data(self) -> int:
        """Number of fitted data: scalars plus every used sample of every series channel."""
        return len(self.scalars) + sum(int(s.used.sum()) * len(s.channels) for s in self.series)

    def weights(self) -> np.ndarray:
        """(n_rows,) 1 for a fitted datum, 0 for a sample past its series' ``t_max``, in the
        order of ``data_vector``."""
        w = [np.ones(len(self.scalars))]
        for s in self.series:
            w += [s.used.astype(float)] * len(s.channels)
        return np.concatenate(w)

    def props(self, z: Float[Array, " k"], specimen: str | None = None) -> Properties:
        """The properties at unconstrained parameters ``z`` (shape (k,)); in a campaign of
        several specimens, ``specimen``'s (its fixed properties, the shared parameters and
        its own)."""
        if self.specimens and specimen is None:
            raise CampaignError(
                "props: this campaign has several specimens, each with its own properties; "
                f"name one: props(z, specimen=...) with one of {[s.name for s in self.specimens]}"
            )
        base = self.base
        if specimen is not None:
            sp = next((s for s in self.specimens if s.name == specimen), None)
            if sp is None:
                raise CampaignError(
                    f"props: specimen {specimen!r} is not one of {[s.name for s in self.specimens]}"
                )
            base = base.replace(**sp.properties)
        vals = {
            f.name: f.from_z(z[i])
            for i, f in enumerate(self.free)
            if component_field(f.name) is None and f.specimen in ("", specimen or "")
        }
        return base.replace(**vals)

    def solve_options(self, z: Float[Array, " k"]) -> SolveOptions:
        """The solve options at ``z`` (shape (k,)): the components' free parameters set."""
        x = [f.from_z(z[i]) for i, f in enumerate(self.free)]
        return with_components(self.options, self.names, x)

    def z0(self) -> Float[Array, " k"]:
        """The starts in the unconstrained space, shape (k,)."""
        return jnp.stack([f.to_z(jnp.asarray(f.start)) for f in self.free])

    def predictions(self, z: Float[Array, " k"]) -> Float[Array, " n"]:
        """Model predictions [SI], shape (n_data,), in the order of ``data_vector``."""
        return self.residuals().predictions(z)

    def data_vector(self) -> tuple[np.ndarray, np.ndarray]:
        """(data, sigma) [SI], each of shape (n_data,): scalars first, then each series'
        channels in order."""
        vals, sig = [], []
        for d in self.scalars:
            vals.append([d.value])
            sig.append([d.sigma])
        for s in self.series:
            for ch, v in s.channels.items():
                vals.append(np.asarray(v))
                sig.append(np.full(len(v), s.sigmas[ch]))
        return np.concatenate(vals), np.concatenate(sig)

    def residuals(self, data: np.ndarray | None = None) -> Residuals:
        """The whitened residuals as a ``Residuals`` pytree (against ``data`` [SI], shape
        (n_data,), instead of the problem's own when given)."""
        d, s = self.data_vector()
        dtype = jnp.result_type(self.base.E)

        def arr(v):
            return jnp.asarray(v, dtype)

        priors = tuple(i for i, f in enumerate(self.free) if f.prior_sd is not None)
        groups, order = (
            build_groups(self.specimens, self.base, self.free, self.scalars, self.series, dtype)
            if self.specimens
            else ((), np.zeros(0, np.int64))
        )
        own = self.specimens != ()
        return Residuals(
            base=self.base,
            lower=arr([f.lower if f.bounded else 0.0 for f in self.free]),
            upper=arr([f.upper if f.bounded else 1.0 for f in self.free]),
            prior_mean=arr([self.free[i].prior_mean for i in priors]),
            prior_sd=arr([self.free[i].prior_sd for i in priors]),
            data=arr(d if data is None else data),
            sigma=arr(s),
            weight=arr(self.weights()),
            pulses=() if own else tuple(sd.pulse for sd in self.series),
            times=() if own else tuple(arr(sd.times) for sd in self.series),
            overrides=()
            if own
            else tuple({k: arr(v) for k, v in sd.overrides.items()} for sd in self.series),
            options=self.options,
            groups=groups,
            order=jnp.asarray(order, jnp.int32),
            names=tuple(f.name for f in self.free),
            bounded=tuple(f.bounded for f in self.free),
            observables=() if own else tuple(d.observable for d in self.scalars),
            channels=() if own else tuple(tuple(sd.channels) for sd in self.series),
            priors=priors,
        )

    def residual_fn(self, data: np.ndarray | None = None) -> Callable[..., Array]:
        """``fn(z, data_override=None)`` -> whitened residuals: (prediction - data) / sigma,
        shape (n_data,), then (x - prior_mean) / prior_sd per parameter with a prior (the
        ``Residuals`` pytree, see ``residuals``)."""
        return self.residuals(data)
