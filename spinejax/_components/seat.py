"""The seat under the column, as one component: what carries the column's base.

``Rigid`` (the paper's): the base moves with the pulse. ``Cushion``: the pulse is the seat
pan's acceleration a_s = U_s''; the base (mass m_p) is a degree of freedom on the cushion,

    F_c = force(d, d_t),  d = U_s - U_b (compression > 0),    m_p U_b'' = F_c - P(0),

linear by default (F_c = k_c d + c_c d_t, the properties ``cushion_stiffness``,
``cushion_damping``, ``base_mass``). A cushion law of one's own (a stiffening foam, say) is a
subclass of ``Cushion`` overriding ``force`` and ``stored_energy`` (and
``dissipated_power``; docs/components.md). Non-dimensional: force A E, length r, time r/c
(k_c r / (A E), c_c c / (A E), m_p / (mu A r)).

The contract: ``n_states`` (the seat's states after all the others: (V_s, U_s) for a
cushion, none for the rigid seat); ``force(d, v)`` the force on the base; ``stored_energy(d)``
with force = d stored / d d + the damping part; ``dissipated_power(d, v)`` = (force -
d stored / d d) v, so that the model's energy balance holds; ``prepare(props)`` and
``check(props)`` as the material's. The exact kinematics and the closed-form tail recovery
of the forces (``n_tail``) need the rigid seat.
"""

from __future__ import annotations

from typing import Any, ClassVar

import jax.core
import numpy as np
from jaxtyping import Array, Float

from .._errors import PropertyError
from .base import Component, component, set_by_prepare


class Seat(Component):
    """The interface of a seat (see the module docstring for the contract)."""

    #: States after all the others' (0: the base moves with the pulse).
    n_states: ClassVar[int] = 0

    @property
    def rigid(self) -> bool:
        """Whether the base moves with the pulse (no seat states)."""
        return self.n_states == 0

    # A seat with states (``n_states`` 2) carries the base on a force law:
    def base_mass(self) -> Any:
        """The base's mass on the seat (non-dimensional, m_p / (mu A r))."""
        raise NotImplementedError(f"{type(self).__name__}: a seat with states has a base mass")

    def force(self, d, v) -> Any:
        """The force on the base (compression > 0) at compression ``d``, rate ``v``."""
        raise NotImplementedError(f"{type(self).__name__}: a seat with states has a force law")

    def stored_energy(self, d) -> Any:
        """The energy the seat stores at compression ``d``."""
        raise NotImplementedError(f"{type(self).__name__}: a seat with states stores energy")

    def dissipated_power(self, d, v) -> Any:
        """The power the seat dissipates, (force - d stored / d d) v."""
        raise NotImplementedError(f"{type(self).__name__}: a seat with states dissipates")


class Rigid(Seat):
    """The paper's rigid seat: the column's base moves with the pulse."""

    name: ClassVar[str] = "rigid"


class Cushion(Seat):
    """A cushion between the seat pan and a base mass: F_c = k d + c d_t, d = U_s - U_b, on
    a base mass m_p (``k``, ``c``, ``mass``: the non-dimensional values of the properties
    ``cushion_stiffness``, ``cushion_damping``, ``base_mass``, set by ``prepare``: give the
    properties). It needs k > 0 (without it the base is not supported) and m_p > 0 (without
    it the base's effective mass is only the truncated axial modes' residual, which tends to
    0 as modes are added: a stiff system; docs/refinements.md)."""

    name: ClassVar[str] = "cushion"
    n_states: ClassVar[int] = 2
    k: Float[Array, ""] = set_by_prepare()
    c: Float[Array, ""] = set_by_prepare()
    mass: Float[Array, ""] = set_by_prepare()

    def prepare(self, props) -> Cushion:
        F = props.force_unit
        return self.with_prepared(
            props,
            k=props.cushion_stiffness * props.r / F,
            c=props.cushion_damping * props.wave_speed / F,
            mass=props.base_mass / (props.mu * props.A * props.r),
        )

    def check(self, props) -> None:
        where = "docs/refinements.md, Seat cushion"
        for name, unit in (("cushion_stiffness", "N/m"), ("base_mass", "kg")):
            v = getattr(props, name)
            if isinstance(v, jax.core.Tracer):
                continue
            if not np.all(np.asarray(v) > 0):
                raise PropertyError(
                    f"{name}: got {np.min(np.asarray(v)):.6g} {unit}, expected a positive "
                    f"value with seat='cushion' ({where})"
                )

    def base_mass(self):
        return self.mass

    def force(self, d, v):
        """The cushion's force on the base (compression > 0) at compression ``d`` and its
        rate ``v``."""
        return self.k * d + self.c * v

    def stored_energy(self, d):
        """The energy the cushion stores at compression ``d``."""
        return 0.5 * self.k * d**2

    def dissipated_power(self, d, v):
        """The power the cushion dissipates: (force - d stored / d d) v."""
        del d
        return self.c * v**2


#: The seats files and the command line choose by name.
SEATS: dict[str, type[Seat]] = {s.name: s for s in (Rigid, Cushion)}


def seat(value: Any) -> Any:
    """A seat from a name ('rigid', 'cushion') or a ``Seat`` as it is (``component``)."""
    return component(value, Seat, SEATS)
