"""The head-torso mass on the column's top, as one component.

The built-in ``PointMass`` is the paper's rigid body: its mass ratio lam_bar = M / (mu A L)
(the property ``lam_bar``), its mass centre at the lateral offset e from the column's top
(``head_offset``, 0 in the paper) and its moment of inertia J about that centre
(``head_inertia``, 0 in the paper). With the top's axial acceleration a_top = a + w_tt(L) and
rotation theta = y'(L), the mass centre's axial acceleration is a_top - e theta_tt (moderate
rotations); its kinetic energy

    T = 1/2 lam (v_top - e theta_t)^2 + 1/2 J theta_t^2

adds, beyond a point mass lam at the top, -lam e v_top theta_t + (lam e^2 + J) theta_t^2 / 2:
a rank-2 coupling of the axial and bending mass matrices with the coefficients
(lam e, lam e^2 + J) (``coupling``), solved in closed form in ``_model.dynamics``. It puts
the axial force lam (a_top - e theta_tt) and the moment M_e = lam e (a_top - e theta_tt) -
J theta_tt on the top (pinned ends; the clamp reacts the moment). Non-dimensional: mass
mu A r, length r, inertia mu A r^3. ``_model.modal``'s docstring has the equations.

Why it is one component and not a choice of several: lam_bar is the axial basis's boundary
condition (the modes phi_n(x) = sin(beta_n x / L) with beta tan beta = 1 / lam_bar are the
rod's with this end mass), so another head would need another basis, not another law;
and e and J enter only the mass matrix's rank-2 term above. Its constants are therefore
properties (files, fits and Monte Carlo name them there), and the solve has this one head:
``_model.modal.assemble`` prepares it from the properties. The exact kinematics carries
the point mass lam_bar at its chain's top and refuses e and J (``Exact.check``).
"""

from __future__ import annotations

from typing import Any

from jaxtyping import Array, Float

from .base import Component, set_by_prepare


class PointMass(Component):
    """The head-torso mass as a rigid body on the column's top (see the module docstring):
    ``ratio`` lam (the mass, unit mu A r: lam_bar L / r), ``offset`` e / r, ``inertia``
    J / (mu A r^3), set by ``prepare`` from the properties ``lam_bar``, ``head_offset`` and
    ``head_inertia``."""

    ratio: Float[Array, ""] = set_by_prepare()
    offset: Float[Array, ""] = set_by_prepare()
    inertia: Float[Array, ""] = set_by_prepare()

    def prepare(self, props) -> PointMass:
        return self.with_prepared(
            props,
            ratio=props.lam_nd,
            offset=props.head_offset_nd,
            inertia=props.head_inertia_nd,
        )

    def coupling(self) -> tuple[Any, Any]:
        """(lam e, lam e^2 + J): the coefficients of its rank-2 mass coupling (exact zeros
        at e = J = 0, so that the mass solve is then the diagonal one bit for bit)."""
        le = self.ratio * self.offset
        return le, le * self.offset + self.inertia

    def acceleration(self, top, theta) -> Any:
        """The mass centre's axial acceleration a_top - e theta_tt from the top's axial
        acceleration ``top`` = a + w_tt(L) and rotational acceleration ``theta``."""
        return top - self.offset * theta

    def moment(self, top, theta) -> Any:
        """M_e = lam e (a_top - e theta_tt) - J theta_tt: the moment it puts on the top."""
        return self.coupling()[0] * self.acceleration(top, theta) - self.inertia * theta

    def kinetic_energy(self, v_top, theta_t) -> Any:
        """Its kinetic energy beyond a point mass lam at the top:
        theta_t (-lam e v_top + (lam e^2 + J) theta_t / 2)."""
        le, c = self.coupling()
        return theta_t * (-le * v_top + 0.5 * c * theta_t)
