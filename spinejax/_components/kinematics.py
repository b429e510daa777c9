"""The kinematics, as one component: how the column's shape is described and integrated.

``Moderate`` (the paper's): the moderate-rotation theory, the modal Galerkin series of
``_model.modal`` and ``_model.dynamics`` (axial strain eps = w' + (y'^2 - y0'^2) / 2, curvature y'',
valid while |y'| stays small: ``Response.valid``). ``Exact``: the planar extensible elastica
of ``_solve.exact`` on ``SolveOptions.n_segments`` straight segments (finite rotations, exact
stretch), the paper's linear elastic pinned column on a rigid seat, without the modal
model's refinements; docs/refinements.md, *Exact kinematics*.

The contract: ``modal`` (whether the state is the modal series: the closed-form tail
recovery of the forces, the accuracy table, an initial shape in the bending modes and the
batch-as-one-system path need it); ``check_options(options)``, the combinations of the
other options and components it cannot run with, refused naming them (``OptionError``);
``check(props)``, the properties it cannot run with (``PropertyError``). The kinematics has
no parameters: its discretisation is an option of the solve (the mode counts, ``n_segments``).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax.core
import numpy as np

from .._errors import OptionError, PropertyError
from .._inputs.properties import property_unit
from .base import Component, component
from .restraint import LinearRestraint

_WHERE = "docs/refinements.md, Exact kinematics"


class Kinematics(Component):
    """The interface of a kinematics (see the module docstring for the contract)."""

    #: Whether the solve's state is the modal series of ``_model.modal``.
    modal: ClassVar[bool] = True

    def check_options(self, options: Any) -> None:
        """Refuse the options it cannot run with (``OptionError``, naming the option)."""
        del options


class Moderate(Kinematics):
    """The paper's moderate-rotation kinematics: the modal Galerkin model (default)."""

    name: ClassVar[str] = "moderate"

    def check_options(self, options) -> None:
        default = next(f for f in dataclasses.fields(options) if f.name == "n_segments").default
        if options.n_segments != default:
            raise OptionError(
                f"n_segments: got {options.n_segments!r} with kinematics='moderate', where it "
                "is unused; expected kinematics='exact' (the chain's segments) or the default"
            )


#: Properties the exact chain does not model: they must be 0 there (the modal model's
#: refinements: damping, rotary and head inertia, the head's offset, the restraint).
EXACT_ZERO = (
    "zeta_axial",
    "zeta_bending",
    "rotary_inertia",
    "head_offset",
    "head_inertia",
    "restraint_stiffness",
    "restraint_damping",
)


class Exact(Kinematics):
    """The planar extensible elastica on ``n_segments`` segments (``_solve.exact``): the paper's
    elastic pinned column on a rigid seat from the half-sine bow; 5-50x slower than the
    modal model. Past 0.5 rad the moderate-rotation base force is off by up to 35 %
    (docs/model.md)."""

    name: ClassVar[str] = "exact"
    modal: ClassVar[bool] = False

    def check_options(self, options) -> None:
        for name, ok, want in (
            ("material", options.material.linear_elastic, "elastic"),
            ("seat", options.seat.rigid, "rigid"),
            ("restraint", type(options.restraint) is LinearRestraint, "linear"),
            ("supports", options.supports == "pinned", "pinned"),
        ):
            if not ok:
                got = getattr(options, name)
                got = got if isinstance(got, str) else got.label
                raise OptionError(
                    f"{name}: got {got!r} with kinematics='exact', expected {want!r} (the "
                    "exact-kinematics chain is the paper's elastic pinned column on a rigid "
                    f"seat, unrestrained; {_WHERE})"
                )
        if options.n_segments % 2:
            raise OptionError(
                f"n_segments: got {options.n_segments!r}, expected an even integer >= 4 (the "
                "chain's mid-span is a node)"
            )
        if options.accuracy is not None:
            raise OptionError(
                f"accuracy: got {options.accuracy:g} with kinematics='exact', expected None "
                "(the accuracy table is the modal model's; the chain's discretisation is "
                "n_segments)"
            )
        if options.initial_shape is not None:
            raise OptionError(
                "initial_shape: given with kinematics='exact', expected None (the exact chain "
                "starts from the half-sine bow of Y0)"
            )

    def check(self, props) -> None:
        for name in EXACT_ZERO:
            v = getattr(props, name)
            if isinstance(v, jax.core.Tracer) or not np.any(np.asarray(v) != 0):
                continue
            got = np.asarray(v)[np.flatnonzero(np.asarray(v) != 0)[0]] if np.ndim(v) else v
            unit = property_unit(name)
            raise PropertyError(
                f"{name}: got {float(got):.6g}{' ' + unit if unit else ''} with "
                "kinematics='exact', "
                "expected 0 (the exact-kinematics chain is the paper's undamped elastic "
                f"column; {_WHERE})"
            )


#: The kinematics by the names files and the command line use.
KINEMATICS: dict[str, type[Kinematics]] = {k.name: k for k in (Moderate, Exact)}


def kinematics(value: Any) -> Any:
    """A kinematics from its name ('moderate', 'exact') or a ``Kinematics`` as it is."""
    return component(value, Kinematics, KINEMATICS)
