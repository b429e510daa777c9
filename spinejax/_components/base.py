"""What every model component shares (``Component``), and the two helpers the component
files use: ``component`` (a component from its name or as it is) and ``set_by_prepare`` (a
field a built-in reads from the ``Properties``)."""

from __future__ import annotations

from typing import Any, ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np


class Component(eqx.Module):
    """A model component: an ``eqx.Module`` whose fields are its parameters (pytree leaves:
    a new value recompiles nothing, a gradient or a fit reaches them), chosen in files and
    on the command line by ``name``; ``prepare`` makes the non-dimensional copy the solve
    uses from the ``Properties``, ``check`` refuses properties it cannot run with."""

    #: The name files and the command line choose it by ('' for one of one's own: its
    #: class name is shown).
    name: ClassVar[str] = ""

    @property
    def label(self) -> str:
        """The name a report shows: ``name``, or the class name for one of one's own."""
        # a subclass of a built-in is one's own: its class name, not the built-in's name
        return (self.name if "name" in type(self).__dict__ else "") or type(self).__name__

    def prepare(self, props: Any) -> Any:
        """The non-dimensional copy the solve uses (default: this one, for a component whose
        parameters are already non-dimensional)."""
        del props
        return self

    def check(self, props: Any) -> None:
        """Refuse properties it cannot run with (``PropertyError``); skipped for traced
        values. Default: nothing to check."""
        del props

    def with_prepared(self, props: Any, **values: Any) -> Any:
        """A copy with the fields ``values`` (``set_by_prepare`` ones, non-dimensional) set
        in the properties' dtype: ``eqx.tree_at``, not a new instance, so that a subclass
        keeps its own fields."""
        dtype = jnp.result_type(props.E)
        names = tuple(values)
        return eqx.tree_at(
            lambda s: tuple(getattr(s, n) for n in names),
            self,
            tuple(jnp.asarray(v).astype(dtype) for v in values.values()),
        )


def set_by_prepare() -> Any:
    """A field that ``prepare`` sets from the properties (the built-in components read
    their constants from ``Properties``, so that files, Monte Carlo and fits name them
    there): 0 until then (a number equal to itself, so that equal options compare equal
    and a cache keyed by them hits), and not a parameter a fit may free
    (``metadata['prepared']``)."""
    return eqx.field(default=np.float64(0.0), metadata=dict(prepared=True))


def component(value: Any, kind: type[eqx.Module], by_name: dict[str, Any]) -> Any:
    """A component of ``kind`` from its name (a key of ``by_name``) or as it is; any other
    value is returned for the options' check to refuse, naming it. Python numbers among a
    component's parameters become float64 arrays, so that a new value is a new leaf of the
    same program, not a new program."""
    if isinstance(value, str) and value in by_name:
        return by_name[value]()
    if isinstance(value, kind):
        return jax.tree.map(
            lambda v: (
                np.float64(v) if isinstance(v, float | int) and not isinstance(v, bool) else v
            ),
            value,
        )
    return value
