"""The column's material: the constitutive law of its section, as one component.

A material turns the column's strains into its section resultants, on the modal model's
quadrature, and says what it stores and dissipates. The solve composes it with the rest of
the model (``SolveOptions.material``); the three laws of the paper's discussion are here
(``Elastic``, the paper's; ``KelvinVoigt``; ``SLS``), and a law of one's own is one class
(``ElasticLaw``: write its stored energy per unit length, docs/components.md).

The contract (non-dimensional: force unit A E, length r, time r/c; the quadrature points
x_q with weights w_q, ``Modal``):

* ``forces(modal, W, Wd, Y, Yd, dy, f, internal)`` -> (P, Fa, Fb, power, rates): the axial
  force P(x_q) (compression > 0) that the bending equation's geometric term int P y' psi_j'
  reads; the generalised forces of the stresses on the axial modes, Fa_n = -int N phi_n' dx
  (N = -P, the axial stress resultant), and on the bending modes, Fb_j = -(the moment's
  generalised force; the geometric term int P y' psi_j' is added by the model, from P); the
  dissipated power and the rates of the law's internal states (None,
  None for a law without them). The strains: eps(x_q) = w' + f with f = (y'^2 - y0'^2) / 2
  (``dy`` = y'(x_q), ``f`` given), the curvature change in the bending coordinates Y - Y_rest.
* ``stored_energy(modal, W, Y, dy, f, internal)``: the energy the law stores (the free
  energy for a law with internal states), whose variation the forces are: then the discrete
  system conserves energy, or dissipates exactly ``power``.
* ``moment_coords(modal, Y, Yd, internal)``: the bending moment M / (E I) in the modes
  psi_j'' / L^2 (the stress outputs read it).
* ``n_internal(n_axial, n_bending)``: the internal states after the base's (a dissipation
  state first, when there are any).
* ``prepare(props)``: the non-dimensional copy the solve uses, reading what it needs from
  the ``Properties`` (``check(props)`` refuses what the law cannot run with).

The exact kinematics (``_solve.exact``) models the paper's linear elastic chain only, and the
closed-form tail recovery of the forces (``n_tail``) is the linear elastic rod's: both need
``linear_elastic`` (only ``Elastic`` has it).
"""

from __future__ import annotations

from typing import Any, ClassVar

import equinox as eqx
import jax
import jax.core
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._errors import PropertyError
from .base import Component, component, set_by_prepare


class Material(Component):
    """The interface of a column material (see the module docstring for the contract).
    Parameters are the module's fields, pytree leaves: a change of value recompiles nothing,
    and a fit or a gradient reaches them (``FreeParameter('material.NAME', ...)``)."""

    #: True only for the paper's linear elastic law: the tail recovery and the exact chain.
    linear_elastic: ClassVar[bool] = False

    def n_internal(self, n_axial: int, n_bending: int) -> int:
        """Internal states of the law (0: none, and no dissipation state)."""
        del n_axial, n_bending
        return 0

    def forces(self, modal, W, Wd, Y, Yd, dy, f, internal):
        raise NotImplementedError

    def stored_energy(self, modal, W, Y, dy, f, internal):
        raise NotImplementedError

    def moment_coords(self, modal, Y, Yd, internal):
        """M / (E I) in the modes: the curvature change Y - Y_rest (a linear elastic
        moment; a law with a rate or a memory in bending overrides it)."""
        del Yd, internal
        return Y - modal.Yrest


def _elastic_energy(modal, W, Y, f):
    """The linear elastic column's stored energy: sum k W^2 / 2 (exact) + int (w' f + f^2 /
    2) dx (quadrature) + sum kb (Y - Y_rest)^2 / 2."""
    Yb = Y - modal.Yrest
    return (
        0.5 * jnp.sum(modal.k * W**2)
        + jnp.sum(modal.wq * ((modal.dphi @ W) * f + 0.5 * f**2))
        + 0.5 * jnp.sum(modal.kb * Yb**2)
    )


class Elastic(Material):
    """The paper's linear elastic column: sigma = E eps, M = E I (y - y0)''. Its axial
    stiffness term is the modal k_n W_n (exact), the rest by quadrature."""

    name: ClassVar[str] = "elastic"
    linear_elastic: ClassVar[bool] = True

    def forces(self, modal, W, Wd, Y, Yd, dy, f, internal):
        del Wd, Yd, internal
        P = -(modal.dphi @ W + f)
        Fa = -modal.k * W - modal.dphiT @ (modal.wq * f)
        Fb = -modal.kb * (Y - modal.Yrest)
        return P, Fa, Fb, None, None

    def stored_energy(self, modal, W, Y, dy, f, internal):
        del dy, internal
        return _elastic_energy(modal, W, Y, f)


class KelvinVoigt(Material):
    """Kelvin-Voigt: sigma = E (eps + tau eps_t) on the axial strain and on the curvature,
    tau = the property ``kv_tau`` [s] (the field ``tau`` is its non-dimensional value, set by
    ``prepare``: give the property, not the field). Its dissipated power
    tau (sum k W'^2 + int (2 w_t' + f_t) f_t + sum kb Y'^2) is integrated along as a
    state."""

    name: ClassVar[str] = "kelvin_voigt"
    tau: Float[Array, ""] = set_by_prepare()

    def prepare(self, props) -> KelvinVoigt:
        tau = (props.kv_tau / props.time_unit).astype(jnp.result_type(props.E))
        return eqx.tree_at(lambda m: m.tau, self, tau)  # a subclass keeps its own fields

    def n_internal(self, n_axial, n_bending):
        return 1

    def forces(self, modal, W, Wd, Y, Yd, dy, f, internal):
        tau = self.tau
        dwt = modal.dphi @ Wd
        ft = dy * ((modal.dpsi_xi @ Yd) / modal.L)
        P = -(modal.dphi @ W + f + tau * (dwt + ft))
        Fa = -modal.k * (W + tau * Wd) - modal.dphiT @ (modal.wq * (f + tau * ft))
        Fb = -modal.kb * ((Y - modal.Yrest) + tau * Yd)
        power = tau * (
            jnp.sum(modal.k * Wd**2)
            + jnp.sum(modal.wq * (2 * dwt + ft) * ft)
            + jnp.sum(modal.kb * Yd**2)
        )
        return P, Fa, Fb, power, jnp.zeros((0,), W.dtype)

    def stored_energy(self, modal, W, Y, dy, f, internal):
        del dy, internal
        return _elastic_energy(modal, W, Y, f)

    def moment_coords(self, modal, Y, Yd, internal):
        return (Y - modal.Yrest) + self.tau * Yd


class SLS(Material):
    """The standard linear solid: N = eps - g q, tau q_t + q = eps (g = 1 - E_inf / E), the
    properties ``sls_tau`` [s] and ``sls_ratio`` = E_inf / E (the fields ``tau``, ``g`` are
    their non-dimensional values, set by ``prepare``: give the properties). The internal strain
    q is kept in the axial strain modes phi_n' (orthogonal: int phi_n' phi_m' dx = k_n
    delta_nm): Z_n = int q phi_n' dx obeys tau Z_n' + Z_n = S_n = int eps phi_n' dx, the
    projection commuting with the pointwise-in-x hereditary law, so the axial equation (which
    needs only int q phi_n') is exact; the bending coupling int P y' psi_j' uses the projected q
    = sum Z_n phi_n' / k_n (converging with n_axial). The bending part is linear and diagonal in
    the modes: tau Q_j' + Q_j = Y_j - Y_rest,j, moment force +g kb Q. The hereditary integral is
    these first-order ODEs in the solver's own steps (no convolution history is stored).
    Dissipated power g tau (sum Z'^2 / k + kb Q'^2); free energy psi = strain - g sum (S Z -
    Z^2/2) / k - g sum kb (Yb Q - Q^2/2)."""

    name: ClassVar[str] = "sls"
    tau: Float[Array, ""] = set_by_prepare()
    g: Float[Array, ""] = set_by_prepare()

    def prepare(self, props) -> SLS:
        dtype = jnp.result_type(props.E)
        values = (
            (props.sls_tau / props.time_unit).astype(dtype),
            (1 - props.sls_ratio).astype(dtype),
        )
        return eqx.tree_at(lambda m: (m.tau, m.g), self, values)

    def check(self, props) -> None:
        v = props.sls_tau
        if not isinstance(v, jax.core.Tracer) and not np.all(np.asarray(v) > 0):
            raise PropertyError(
                f"sls_tau: got {np.min(np.asarray(v)):.6g} s, expected a positive value "
                "with material='sls' (docs/refinements.md, SLS)"
            )

    def n_internal(self, n_axial, n_bending):
        return 1 + n_axial + n_bending

    def _internal(self, modal, Y, internal):
        """(Z, Q): the axial and bending internal strains, zero when not given (the
        instantaneous response)."""
        na = modal.beta.shape[0]
        if internal is None:
            return jnp.zeros(na, Y.dtype), jnp.zeros_like(Y)
        return internal[:na], internal[na:]

    def forces(self, modal, W, Wd, Y, Yd, dy, f, internal):
        Z, Q = self._internal(modal, Y, internal)
        g, tau = self.g, self.tau
        Yb = Y - modal.Yrest
        S = modal.k * W + modal.dphiT @ (modal.wq * f)
        P = -(modal.dphi @ (W - g * Z / modal.k) + f)
        Fa = -S + g * Z
        Fb = -modal.kb * (Yb - g * Q)
        Zd = (S - Z) / tau
        Qd = (Yb - Q) / tau
        power = g * tau * (jnp.sum(Zd**2 / modal.k) + jnp.sum(modal.kb * Qd**2))
        return P, Fa, Fb, power, jnp.concatenate([Zd, Qd])

    def stored_energy(self, modal, W, Y, dy, f, internal):
        Z, Q = self._internal(modal, Y, internal)
        Yb = Y - modal.Yrest
        S = modal.k * W + modal.dphiT @ (modal.wq * f)
        strain = _elastic_energy(modal, W, Y, f)
        return strain - self.g * (
            jnp.sum((S * Z - 0.5 * Z**2) / modal.k) + jnp.sum(modal.kb * (Yb * Q - 0.5 * Q**2))
        )

    def moment_coords(self, modal, Y, Yd, internal):
        _, Q = self._internal(modal, Y, internal)
        return (Y - modal.Yrest) - self.g * Q


class ElasticLaw(Material):
    """A rate-independent (hyperelastic) axial law of one's own: subclass it, give the
    law's parameters as fields and write ``energy(eps)``, the stored energy per unit length
    of the axial strain eps = w' + (y'^2 - y0'^2) / 2, non-dimensional (unit A E: for
    sigma = E g(eps), energy = int_0^eps g). The axial stress resultant N = d energy / d eps
    is its derivative (``axial_force``; override it to write it by hand), the bending moment
    stays the paper's linear E I (y - y0)''.

    Every integral is the model's quadrature (``n_quad``; the default is exact for the
    modes of the paper's quadratic f, so a law of higher degree in eps converges with it:
    check yours under refinement). The exact kinematics and the closed-form tail recovery
    (``n_tail``) are the linear rod's: refused, and off, with a law of one's own.

    Example, the strain-stiffening disc sigma = E eps (1 + beta eps)::

        class StrainStiffening(sj.ElasticLaw):
            beta: float = 0.0

            def energy(self, eps):
                return eps**2 / 2 + self.beta * eps**3 / 3
    """

    def energy(self, eps: Float[Array, " q"]) -> Float[Array, " q"]:
        """Stored energy per unit length [A E r / r] at the strains ``eps``, elementwise."""
        raise NotImplementedError(
            f"{type(self).__name__}.energy: a material law needs its stored energy per unit "
            "length as a function of the axial strain (ElasticLaw)"
        )

    def axial_force(self, eps: Float[Array, " q"]) -> Float[Array, " q"]:
        """N(eps) = d energy / d eps, elementwise (unit A E)."""
        return jax.vmap(jax.grad(lambda e: self.energy(e)))(eps)

    def _strain(self, modal, W, f):
        return modal.dphi @ W + f

    def forces(self, modal, W, Wd, Y, Yd, dy, f, internal):
        del Wd, Yd, internal
        N = self.axial_force(self._strain(modal, W, f))
        P = -N
        Fa = -modal.dphiT @ (modal.wq * N)
        Fb = -modal.kb * (Y - modal.Yrest)
        return P, Fa, Fb, None, None

    def stored_energy(self, modal, W, Y, dy, f, internal):
        del dy, internal
        Yb = Y - modal.Yrest
        return jnp.sum(modal.wq * self.energy(self._strain(modal, W, f))) + 0.5 * jnp.sum(
            modal.kb * Yb**2
        )


#: The materials files and the command line choose by name.
MATERIALS: dict[str, type[Material]] = {m.name: m for m in (Elastic, KelvinVoigt, SLS)}


def material(value: Any) -> Any:
    """A material from a name ('elastic', 'kelvin_voigt', 'sls') or a ``Material`` as it
    is (``component``)."""
    return component(value, Material, MATERIALS)
