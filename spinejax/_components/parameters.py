"""A component's parameters by path (``'material.beta'``): how a fit, a gradient or a file
names a parameter of a model component, beside the ``Properties`` it names by their own
names."""

from __future__ import annotations

import dataclasses
from typing import Any

import equinox as eqx

from .._errors import CampaignError
from .._inputs.properties import PROPERTY_FIELDS

#: The model components whose parameters a fit may free, by path: ``'material.beta'`` is
#: the field ``beta`` of ``SolveOptions.material`` (a law of one's own, ``ElasticLaw``),
#: ``'seat.d_lock'`` a field of ``SolveOptions.seat``.
COMPONENTS = ("material", "seat", "restraint")


def component_field(name: str) -> tuple[str, str] | None:
    """(component, field) of a component parameter's name ``'material.beta'``; None for a
    property's name."""
    head, dot, field = name.partition(".")
    return (head, field) if dot and head in COMPONENTS else None


def parameter_kind(name: str) -> str:
    """The unit kind of a free parameter: its property's, or 'dimensionless' for a
    component's (a component's parameters are plain numbers in the units its docstring
    gives: the laws are written non-dimensionally, docs/components.md)."""
    return "dimensionless" if component_field(name) else PROPERTY_FIELDS[name][0]


def check_component_parameter(name: str, options: Any) -> None:
    """Refuse a component parameter that the options' component does not have as a
    parameter (a pytree leaf), naming what it has."""
    path = component_field(name)
    if path is None:
        return
    comp = getattr(options, path[0])
    fields = [
        f.name
        for f in dataclasses.fields(comp)
        if not f.metadata.get("static", False)
        and not f.metadata.get("prepared", False)  # set from the properties: name those
        and eqx.is_array(getattr(comp, f.name))
    ]
    if path[1] not in fields:
        raise CampaignError(
            f"free parameter {name!r}: {type(comp).__name__} has no parameter "
            f"{path[1]!r}; expected one of {[f'{path[0]}.{n}' for n in fields]} (the "
            f"{path[0]} is options.{path[0]}: the law of one's own goes there)"
        )


def with_components(options: Any, names, values) -> Any:
    """``options`` with the component parameters among ``names`` set to ``values`` (the
    others, properties, are skipped): ``eqx.tree_at``, so a traced value stays traced."""
    for n, v in zip(names, values, strict=True):
        path = component_field(n)
        if path is not None:
            options = eqx.tree_at(lambda o, p=path: getattr(getattr(o, p[0]), p[1]), options, v)
    return options
