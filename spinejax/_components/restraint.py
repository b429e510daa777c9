"""The lateral restraint along the column (a harness, a seat back), as one component.

The built-in ``LinearRestraint`` is a distributed spring and dashpot per unit length of
column, acting on its lateral displacement from the stress-free bow (the properties
``restraint_stiffness`` k_r and ``restraint_damping`` c_r, both 0 in the paper: no restraint),

    q(x, t) = -k_r (y - y0) - c_r y_t,

whose generalised force on the bending modes (Galerkin, int q psi_j dx with
int psi_i psi_j dx = L delta_ij for the pinned modes) is -k_r L (Y - Y_rest) - c_r L Y'.
Non-dimensional: force A E, length r, time r/c (k_r r^2 / (A E), c_r c r / (A E)).

The contract (``modal``: the assembled ``Modal``; Y, Y' its bending coordinates and rates):
``force(modal, Y, Yd)`` the restraint's generalised force on the bending modes, restoring
(the model subtracts it); ``stored_energy(modal, Y)`` whose gradient in Y is the force's
elastic part; ``dissipated_power(modal, Y, Yd)`` = (force - its elastic part) . Y', so that
the model's energy balance holds; ``stiffness()`` its stiffness per unit length on the
straight column, the bending damping ratios' reference (``Modal.omega_b``); ``prepare(props)``
and ``check(props)`` as the material's. The exact kinematics models no restraint: it needs
the built-in one with both properties 0.
"""

from __future__ import annotations

from typing import Any, ClassVar

import jax.numpy as jnp
from jaxtyping import Array, Float

from .base import Component, component, set_by_prepare


class Restraint(Component):
    """The interface of a lateral restraint (see the module docstring for the contract)."""

    def stiffness(self) -> Any:
        """Its stiffness per unit length on the straight column (non-dimensional)."""
        return 0.0

    def force(self, modal, Y, Yd) -> Any:
        """Its generalised force on the bending modes, restoring (n_bending,)."""
        raise NotImplementedError(f"{type(self).__name__}: a restraint has a force")

    def stored_energy(self, modal, Y) -> Any:
        """The energy its springs store."""
        raise NotImplementedError(f"{type(self).__name__}: a restraint stores energy")

    def dissipated_power(self, modal, Y, Yd) -> Any:
        """The power it dissipates, (force - its elastic part) . Y'."""
        raise NotImplementedError(f"{type(self).__name__}: a restraint dissipates")


class LinearRestraint(Restraint):
    """A distributed linear spring and dashpot along the column (``k``, ``c``: the
    non-dimensional ``restraint_stiffness`` and ``restraint_damping``, set by ``prepare``:
    give the properties; both 0, the default, is the paper's unrestrained column)."""

    name: ClassVar[str] = "linear"
    k: Float[Array, ""] = set_by_prepare()
    c: Float[Array, ""] = set_by_prepare()

    def prepare(self, props) -> LinearRestraint:
        F = props.force_unit
        return self.with_prepared(
            props,
            k=props.restraint_stiffness * props.r**2 / F,
            c=props.restraint_damping * props.wave_speed * props.r / F,
        )

    def stiffness(self):
        return self.k

    def force(self, modal, Y, Yd):
        # the dashpot first: with both 0 the sums the model made before are bit for bit
        return self.c * modal.L * Yd + self.k * modal.L * (Y - modal.Yrest)

    def stored_energy(self, modal, Y):
        return 0.5 * self.k * modal.L * jnp.sum((Y - modal.Yrest) ** 2)

    def dissipated_power(self, modal, Y, Yd):
        del Y
        return jnp.sum(self.c * modal.L * Yd**2)


#: The restraints by the names files and the command line use.
RESTRAINTS: dict[str, type[Restraint]] = {r.name: r for r in (LinearRestraint,)}


def restraint(value: Any) -> Any:
    """A restraint from its name ('linear') or a ``Restraint`` as it is (``component``)."""
    return component(value, Restraint, RESTRAINTS)
