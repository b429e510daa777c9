"""The batch as one system: a (B, n) state under one step-size controller.

``simulate_batch(..., stepping="shared")``. Instead of B adaptive solves (a vmapped while
loop, each sample with its own step sequence), the batch is one diffrax system whose
right-hand side is the per-sample one vmapped over the batch: every stage is then a few
matrix-matrix products over the batch (the quadrature matrices that do not depend on a
batched property stay one matrix, see ``assemble_batch``), diffrax's per-step bookkeeping is
paid once for the batch, and there is no per-sample select in the loop.

Time is dimensional (seconds) here, since each sample's time unit r/c depends on its
properties; each sample's state stays non-dimensional. The error norm is the largest
per-sample RMS, so every sample meets the tolerance it would meet alone (the shared steps are
at most each sample's own). A sample whose state becomes non-finite is frozen (its right-hand
side is zero from then on) and left out of the norm, so it neither stalls nor poisons the
others; it is reported by its ``ok`` flag like any failed sample. What is shared: the step
count and the step limit (``max_steps`` counts the batch's steps), and ``result``.
"""

from __future__ import annotations

from typing import Any

import diffrax as dfx
import equinox as eqx
import jax
import jax.extend
import jax.numpy as jnp

from .._checks import nan_checks
from .._inputs.properties import Properties
from .._model.dynamics import Modal, initial_state, vector_field
from .._model.modal import assemble
from .options import SolveOptions


def _depends_on(fn, dyn: Any) -> list[bool]:
    """For each output leaf of ``fn(dyn)``, whether it depends on ``dyn`` (a dependence
    walk over the jaxpr; an equation with any dependent input makes all its outputs
    dependent, so the answer errs on the side of "depends")."""
    closed = jax.make_jaxpr(lambda d: jax.tree_util.tree_leaves(fn(d)))(dyn)
    jaxpr = closed.jaxpr
    dep = set(jaxpr.invars)
    for eqn in jaxpr.eqns:
        if any(not isinstance(v, jax.extend.core.Literal) and v in dep for v in eqn.invars):
            dep.update(eqn.outvars)
    return [not isinstance(v, jax.extend.core.Literal) and v in dep for v in jaxpr.outvars]


def assemble_batch(
    props: Properties, config, shape, **components
) -> tuple[Modal, Modal, Properties]:
    """The modal systems of a batch of properties (fields scalar or with one batch axis):
    returns (modal, modal_axes, props_axes), where a leaf of ``modal`` has a leading batch
    axis (its axis 0 in ``modal_axes``) only if it depends on a batched property; the
    others (e.g. every axial matrix when lam_bar, L and r are shared) are one array for
    the whole batch, so the vmapped right-hand side multiplies them as matrices."""
    props_axes = jax.tree_util.tree_map(lambda v: 0 if jnp.ndim(v) == 1 else None, props)
    dyn, static = eqx.partition(props, lambda v: jnp.ndim(v) == 1)
    first = jax.tree_util.tree_map(lambda v: v[0], dyn)

    def build(d):
        return assemble(eqx.combine(d, static), config, shape, **components)

    batched = _depends_on(build, first)
    shared_modal = build(first)
    all_modal = jax.vmap(build)(dyn)
    leaves_s, treedef = jax.tree_util.tree_flatten(shared_modal)
    leaves_b = jax.tree_util.tree_leaves(all_modal)
    modal = jax.tree_util.tree_unflatten(
        treedef, [b if m else s for s, b, m in zip(leaves_s, leaves_b, batched, strict=True)]
    )
    axes = jax.tree_util.tree_unflatten(treedef, [0 if m else None for m in batched])
    return modal, axes, props_axes


def _worst_sample_rms(err) -> jax.Array:
    """The error norm of the packed system: the largest per-sample RMS of the scaled error
    (non-finite samples left out: they are frozen, see the module docstring)."""
    rms = jnp.sqrt(jnp.mean(err**2, axis=-1))
    return jnp.max(jnp.where(jnp.isfinite(rms), rms, 0.0))


def solve_packed(props, pulse, opts: SolveOptions, pulse_axis):
    """Integrate a batch as one (B, n) system (see the module docstring) under the solve's
    options ``opts`` (as ``_solve.solve._prepare`` makes them). Returns (ys of shape (B, T, n),
    non-dimensional per sample; diffrax result; number of steps; modal; modal_axes;
    props_axes)."""
    dtype = jnp.result_type(props.E)
    ts = opts.save_times()  # the array _prepare made
    modal, modal_axes, props_axes = assemble_batch(
        props, opts.config, opts.initial_shape, **opts.components
    )
    tunit, aunit = props.time_unit, props.accel_unit
    unit_axis = 0 if jnp.ndim(tunit) == 1 else None

    def rhs_one(m, pu, u, tu, au, t):
        return vector_field(t / tu, u, (m, pu, tu, au)) / tu

    def field(t, U, args):
        m, pu, tu, au = args
        dU = jax.vmap(rhs_one, in_axes=(modal_axes, pulse_axis, 0, unit_axis, unit_axis, None))(
            m, pu, U, tu, au, t
        )
        alive = jnp.all(jnp.isfinite(U), axis=-1, keepdims=True)
        return jnp.where(alive, dU, 0.0)

    U0 = jax.vmap(initial_state, in_axes=(modal_axes,))(modal)
    controller = dfx.PIDController(rtol=opts.rtol, atol=opts.atol, norm=_worst_sample_rms)
    jt = pulse.jump_array(dtype)
    if jt is not None:
        controller = dfx.ClipStepSizeController(controller, jump_ts=jt)
    with nan_checks():  # the save times are checked on the host (_checks)
        sol = dfx.diffeqsolve(
            dfx.ODETerm(field),
            opts.diffrax_solver,
            t0=jnp.zeros((), dtype),
            t1=ts[-1].astype(dtype),
            dt0=None,
            y0=U0,
            args=(modal, pulse, tunit, aunit),
            saveat=dfx.SaveAt(ts=ts.astype(dtype)),
            stepsize_controller=controller,
            adjoint=opts.diffrax_adjoint,
            max_steps=opts.max_steps,
            throw=False,
        )
    assert sol.ys is not None  # saved at ts
    ys = jnp.moveaxis(sol.ys, 0, 1)
    return ys, sol.result, sol.stats["num_steps"], modal, modal_axes, props_axes
