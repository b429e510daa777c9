"""Specimens in a campaign: each with its own fixed properties, data and free parameters,
the rest shared, all fitted jointly in one compiled program.

A cadaver series holds several specimens, each with its own length, torso mass and
curvature, and its own drop tests or resonances; what a study publishes is the shared
material constant. Condition-specific parameters in the sense of PEtab / AMICI: a parameter
free at the campaign level is shared by every specimen, one free in a specimen's table is
that specimen's alone.

The model outputs of one specimen are m_s(x_shared, x_s), so the Jacobian of the joint
residuals is block-sparse: specimen s's rows depend on the shared columns and its own
columns only. ``specimen_outputs`` evaluates specimens with the same shape of data (the
same observables, series lengths, channels and pulse kinds: a *group*) as one vmapped
program, and its derivative is formed per specimen over its k_shared + k_own local columns
(forward sensitivities, ``jax.jacfwd``), then applied to the global tangent: a joint fit of
n specimens costs n local Jacobians, not n Jacobians of every specimen's parameters.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .._components.parameters import component_field, with_components
from .._errors import CampaignError
from .._inputs.forcing import Pulse
from .._inputs.properties import PROPERTY_FIELDS, Properties
from .._observables import observe
from .._solve.options import SolveOptions
from .._solve.solve import simulate
from .._solve.tangent import ForwardSensitivity
from .._units import shown_unit, user_value, written_unit


@dataclasses.dataclass(frozen=True)
class Specimen:
    """One specimen of a campaign: ``name`` (unique in the campaign, the key its data and
    free parameters name it by: ``SeriesData.specimen``, ``ScalarData.specimen``,
    ``FreeParameter.specimen``); ``properties``, its fixed properties (keys of
    ``PROPERTY_FIELDS`` -> values by the API's unit rule: ``{'M': '0.05 lbf*s**2/in'}``),
    stored in SI, on top of the campaign's base properties; ``units``: property -> the unit
    it was written in (what tables show it in; filled from ``properties``)."""

    name: str
    properties: dict[str, Any] = dataclasses.field(default_factory=dict)
    units: dict[str, str] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise CampaignError(f"specimen name: got {self.name!r}, expected a non-empty string")
        if any(c in self.name for c in "[]/"):
            raise CampaignError(
                f"specimen name {self.name!r}: expected no '[', ']' or '/' (they mark the "
                "specimen in parameter and series names)"
            )
        props, units = {}, dict(self.units)
        for k, v in self.properties.items():
            if k not in PROPERTY_FIELDS:
                raise CampaignError(
                    f"specimen {self.name!r}: unknown property {k!r}; expected one of "
                    f"{sorted(PROPERTY_FIELDS)}"
                )
            props[k] = np.float64(user_value(v, f"specimen {self.name}.{k}", PROPERTY_FIELDS[k][0]))
            if k not in units and (written := written_unit(v)) is not None:
                units[k] = f"{written:~}"
        object.__setattr__(self, "properties", props)
        object.__setattr__(self, "units", units)

    def shown(self, name: str) -> str:
        """Fixed property ``name`` in the unit it was written in: ``'0.0474 lbf * s ** 2 /
        in'``."""
        label, f = shown_unit(
            PROPERTY_FIELDS[name][0], f"1 {self.units[name]}" if name in self.units else None
        )
        return f"{self.properties[name] * f:.4g} {label}".strip()


def model_outputs(
    props: Properties,
    options: SolveOptions,
    observables: tuple[str, ...],
    pulses: tuple[Pulse, ...],
    times: tuple[Float[Array, " T"], ...],
    overrides: tuple[dict[str, Float[Array, ""]], ...],
    channels: tuple[tuple[str, ...], ...],
) -> tuple[Float[Array, " m"], Float[Array, " m"]]:
    """(predictions [SI], within the moderate-rotation theory as 1.0 / 0.0), each (m,): the
    scalar ``observables`` at ``props`` (always within), then each series' ``channels`` of a
    solve under its pulse at its ``times`` with its property ``overrides`` (within where the
    solve's ``valid`` is)."""
    out = [observe(o, props, options=options)[None] for o in observables]
    ok = [jnp.ones(len(observables))]
    for pulse, ts, over, chans in zip(pulses, times, overrides, channels, strict=True):
        r = simulate(
            props.replace(**over) if over else props,
            pulse,
            options=options,
            ts=ts,
            adjoint=ForwardSensitivity(),  # few parameters, many residuals: one augmented solve
            throw=False,
        )
        out.extend(getattr(r, ch) for ch in chans)
        ok.extend([r.valid.astype(out[-1].dtype)] * len(chans))
    return jnp.concatenate(out), jnp.concatenate(ok)


class SpecimenGroup(eqx.Module):
    """Specimens with the same shape of data, stacked: every array leaf has a leading axis
    of n specimens. ``props`` their fixed properties; ``pulses``, ``times``, ``overrides``
    per series slot; ``index`` (n, k_shared + k_own) the positions in the parameter vector
    of each specimen's local parameters (the shared ones first); static: ``names`` the local
    parameters' names (property or component path), ``n_shared``, ``observables``,
    ``channels`` per slot."""

    props: Properties
    pulses: tuple[Pulse, ...]
    times: tuple[Float[Array, "n T"], ...]
    overrides: tuple[dict[str, Float[Array, " n"]], ...]
    index: Int[Array, "n k"]
    names: tuple[str, ...] = eqx.field(static=True)
    n_shared: int = eqx.field(static=True)
    observables: tuple[str, ...] = eqx.field(static=True)
    channels: tuple[tuple[str, ...], ...] = eqx.field(static=True)

    def one(self, x: Float[Array, " k"], options: SolveOptions):
        """(predictions, within) of one specimen (this group unstacked) at its local
        parameters ``x`` [SI], shape (k,)."""
        props = self.props.replace(
            **{n: x[i] for i, n in enumerate(self.names) if component_field(n) is None}
        )
        opts = with_components(options, self.names[: self.n_shared], x[: self.n_shared])
        return model_outputs(
            props,
            opts,
            self.observables,
            self.pulses,
            self.times,
            self.overrides,
            self.channels,
        )


def _stack(trees):
    return jax.tree.map(lambda *a: jnp.stack([jnp.asarray(v) for v in a]), *trees)


@eqx.filter_custom_jvp
def specimen_outputs(x_local: Float[Array, "n k"], group: SpecimenGroup, options: SolveOptions):
    """(predictions, within), each (n, m): every specimen of ``group`` at its local
    parameters ``x_local`` [SI], vmapped. Its derivative in ``x_local`` is formed per
    specimen over its k local columns (see the module)."""
    return jax.vmap(lambda x, g: g.one(x, options))(x_local, group)


@specimen_outputs.def_jvp
def _specimen_outputs_jvp(primals, tangents):
    x_local, group, options = primals
    dx, dgroup, doptions = tangents
    if jax.tree.leaves((dgroup, doptions)):
        raise NotImplementedError(
            "a specimen's outputs are differentiated in its free parameters only"
        )

    def with_aux(x, g):
        y, ok = g.one(x, options)
        return y, (y, ok)

    J, (y, ok) = jax.vmap(jax.jacfwd(with_aux, has_aux=True))(x_local, group)
    dy = jnp.zeros_like(y) if dx is None else jnp.einsum("nmk,nk->nm", J, dx)
    return (y, ok), (dy, jnp.zeros_like(ok))


def build_groups(
    specimens: tuple[Specimen, ...],
    base: Properties,
    free: tuple[Any, ...],
    scalars: tuple[Any, ...],
    series: tuple[Any, ...],
    dtype: Any,
) -> tuple[tuple[SpecimenGroup, ...], np.ndarray]:
    """The specimens as ``SpecimenGroup``s (those of one shape of data together), and the
    permutation ``order`` (n_rows,) that takes the groups' outputs, flattened in turn, to
    the data vector's order (scalars, then each series' channels, as ``Problem``)."""
    shared = [i for i, f in enumerate(free) if not f.specimen]
    # each datum's position in the data vector
    rows, j = {}, 0
    for d in scalars:
        rows[("scalar", id(d))] = np.array([j])
        j += 1
    for s in series:
        n = len(s.times) * len(s.channels)
        rows[("series", id(s))] = np.arange(j, j + n)
        j += n
    by_shape: dict[Any, list[tuple[Specimen, list, list, list[int]]]] = {}
    for sp in specimens:
        sc = [d for d in scalars if d.specimen == sp.name]
        se = [s for s in series if s.specimen == sp.name]
        own = [i for i, f in enumerate(free) if f.specimen == sp.name]
        shape = (
            tuple(d.observable for d in sc),
            tuple(
                (
                    len(s.times),
                    tuple(s.channels),
                    tuple(sorted(s.overrides)),
                    jax.tree.structure(s.pulse),
                    tuple(np.shape(v) for v in jax.tree.leaves(s.pulse)),
                )
                for s in se
            ),
            tuple((free[i].name, free[i].bounded) for i in own),
        )
        by_shape.setdefault(shape, []).append((sp, sc, se, own))
    groups, outputs = [], []
    for members in by_shape.values():
        sp0, sc0, se0, own0 = members[0]
        names = tuple(free[i].name for i in shared) + tuple(free[i].name for i in own0)
        groups.append(
            SpecimenGroup(
                props=_stack([base.replace(**sp.properties) for sp, *_ in members]),
                pulses=tuple(_stack([m[2][k].pulse for m in members]) for k in range(len(se0))),
                times=tuple(
                    jnp.asarray(np.stack([m[2][k].times for m in members]), dtype)
                    for k in range(len(se0))
                ),
                overrides=tuple(
                    {
                        key: jnp.asarray([m[2][k].overrides[key] for m in members], dtype)
                        for key in se0[k].overrides
                    }
                    for k in range(len(se0))
                ),
                index=jnp.asarray([shared + m[3] for m in members], jnp.int32),
                names=names,
                n_shared=len(shared),
                observables=tuple(d.observable for d in sc0),
                channels=tuple(tuple(s.channels) for s in se0),
            )
        )
        for _, sc, se, _ in members:  # the group's output rows, specimen by specimen
            outputs += [rows[("scalar", id(d))] for d in sc]
            outputs += [rows[("series", id(s))] for s in se]
    flat = np.concatenate(outputs)
    order = np.empty(len(flat), np.int64)
    order[flat] = np.arange(len(flat))
    return tuple(groups), order


def check_specimens(
    specimens: tuple[Specimen, ...],
    free: tuple[Any, ...],
    scalars: tuple[Any, ...],
    series: tuple[Any, ...],
    base: Properties,
) -> None:
    """The campaign's specimens are consistent, or a ``CampaignError`` names what is not:
    unique names; every datum and per-specimen parameter names a specimen (and, with
    specimens, every datum one); each specimen has data; no parameter free at both levels;
    per-specimen parameters are properties; each specimen's properties are valid."""
    tagged = [("scalar", d.id, d.specimen) for d in scalars] + [
        ("series", s.id, s.specimen) for s in series
    ]
    tagged_free = [f for f in free if f.specimen]
    for f in free:
        if f.population and not f.specimen:
            raise CampaignError(
                f"free {f.key}: population = true on a shared parameter; a population is "
                "of per-specimen values: free it in each specimen's table"
            )
    if not specimens:
        for kind, i, sp in tagged:
            if sp:
                raise CampaignError(f"{kind} {i!r}: specimen {sp!r} is not one of the campaign's")
        if tagged_free:
            f = tagged_free[0]
            raise CampaignError(
                f"free {f.key}: specimen {f.specimen!r} is not one of the campaign's"
            )
        return
    names = [s.name for s in specimens]
    seen: set[str] = set()
    for n in names:
        if n in seen:
            raise CampaignError(f"specimen name {n!r} is used twice; expected unique names")
        seen.add(n)
    for kind, i, sp in tagged:
        if not sp:
            raise CampaignError(
                f"{kind} {i!r}: belongs to no specimen; with [[specimen]] tables every "
                "datum is a specimen's (put it in one)"
            )
        if sp not in seen:
            raise CampaignError(f"{kind} {i!r}: specimen {sp!r} is not one of {names}")
    shared = {f.name for f in free if not f.specimen}
    for f in tagged_free:
        if f.specimen not in seen:
            raise CampaignError(f"free {f.key}: specimen {f.specimen!r} is not one of {names}")
        if f.name in shared:
            raise CampaignError(
                f"free {f.key}: {f.name} is free at both levels (shared and for specimen "
                f"{f.specimen!r}); free it in the campaign (shared) or in each specimen, "
                "not both"
            )
        if component_field(f.name) is not None:
            raise CampaignError(
                f"free {f.key}: a component's parameter can be free only at the campaign "
                "level (shared); per specimen, free a property"
            )
    for name in dict.fromkeys(f.name for f in tagged_free):  # in order: the same message each run
        mine = [f for f in tagged_free if f.name == name]
        says = {f.population for f in mine}
        if len(says) > 1:
            raise CampaignError(
                f"free {name}: population = true in some specimens' tables and not in "
                f"others' ({', '.join(f.specimen for f in mine if not f.population)} "
                "without it); say it in every specimen that frees it, or in none"
            )
        if True in says:
            if len(mine) < 2:
                raise CampaignError(
                    f"free {name}: a population over one specimen ({mine[0].specimen!r}); "
                    "a population needs the parameter free in at least 2 specimens"
                )
            for f in mine:
                if f.bounded and f.lower is not None and f.lower < 0:
                    raise CampaignError(
                        f"free {f.key}: a lognormal population needs a positive parameter; "
                        f"its lower bound is {f.fmt(f.lower)}"
                    )
    for sp in specimens:
        if not any(t[2] == sp.name for t in tagged):
            raise CampaignError(
                f"specimen {sp.name!r} has no data; expected at least one series or scalar"
            )
        try:
            base.replace(**sp.properties)
        except Exception as e:
            raise CampaignError(f"specimen {sp.name!r}: {e}") from None
