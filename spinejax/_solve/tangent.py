"""Forward sensitivities: the Jacobian of a solve from the sensitivity equations.

For y' = f(t, y, theta) the tangent s = dy/dtheta obeys

    s' = f_y(t, y, theta) s + f_theta(t, y, theta),     s(0) = dy(0)/dtheta,

and ``ForwardSensitivity`` integrates it beside the state in one ``diffeqsolve``: one step
sequence for both, the step size controlled on the state alone (so the steps are the forward
solve's), each stage's tangent the jvp of the same right-hand side. Only the solver's
arguments that move with theta carry a tangent (the others, e.g. the property-independent
bending matrix, are symbolic zeros and cost nothing). Under ``jax.jacfwd`` the k tangent
directions become k columns of one tangent state, while the state and the step-size control
are computed once.

What it buys, measured (docs/performance.md): accuracy, not speed. Its Jacobians agree with
central differences 5-10x more closely than ``ForwardMode``'s, whose derivative of the
adaptive step choice is noise of the order of rtol; but a 3-column Jacobian costs about what
``ForwardMode``'s does (11.2x against 11.0x a solve at 32 / 32 modes), because the tangent
right-hand side (the jvp of the right-hand side in 3 directions, the lam_bar direction moving
every axial quadrature matrix) costs ~6x the right-hand side however the columns are carried.
Inside the fits, where the Jacobian is materialised and factorised, it was ~20 % faster.

Compared with ``diffrax.ForwardMode`` (forward-mode autodiff through the solver's own
numerics: every stage combination, error estimate and controller decision gets a tangent),
this differentiates the ODE and then discretises it ('optimise then discretise'): the tangent
is the derivative of the exact solution, to the accuracy of the state's step sequence
(``tests/test_tangent.py`` checks it against ``jacfwd`` through ``ForwardMode`` and against
central differences). It is wired in as a jvp rule (``jax.custom_jvp``), so ``jax.jvp``,
``jax.jacfwd``, ``jax.linearize`` and optimistix's Levenberg-Marquardt use it unchanged;
reverse mode (``jax.grad``) is not available through it (the tangent loop cannot be
transposed), as with ``ForwardMode``.

The save times t_i / (r/c) move with the properties that set the time unit: their tangent
adds f(t_i, y_i) dt_i. A jump of a(t) at a time that moves with the properties would put an
impulse into the tangent that the sensitivity equations do not carry; the one pulse with a
jump at t = 0 (``Constant``) has it at a fixed time, and a pulse with a jump after t = 0
(``Pulse.jumps_after_start``: a ``Tabulated`` that starts late or ends at a nonzero value)
falls back to ``ForwardMode``. A slope jump puts no impulse into the tangent: the analytic
pulses' ends and a table's samples are step ends, so the tangent is integrated to the same
order as the state.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import diffrax as dfx
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jax.custom_derivatives import SymbolicZero

from .._checks import nan_checks


class ForwardSensitivity(dfx.ForwardMode):
    """Forward-mode derivatives of a solve from the forward sensitivity equations.

    Pass it as ``adjoint=`` (``simulate``, ``SolveOptions``) for ``jax.jacfwd``/``jvp``: a
    Jacobian of every saved output with respect to a few properties is one augmented solve
    (the state and one tangent column per property, stepped together) instead of forward-mode
    autodiff through the solver's numerics (``diffrax.ForwardMode``). It is the more
    accurate of the two (it differentiates the ODE, not the step-size choice) at about the
    same cost (see the module docstring for the numbers); the fits use it. Where spinejax
    cannot apply it (the batch-as-one-system path, ``simulate_batch(stepping="shared")``, or
    a pulse with a jump after t = 0) it acts as ``diffrax.ForwardMode``, whose subclass it
    is; it gives no reverse mode (``jax.grad``: use the default
    ``RecursiveCheckpointAdjoint``).
    """


def _is_zero(x: Any) -> bool:
    return isinstance(x, SymbolicZero)


def _diffeqsolve(
    field, args, y0, ts_nd, jump_ts, rtol, atol, norm, *, solver, max_steps, dt0, adjoint
):
    controller = dfx.PIDController(rtol=rtol, atol=atol, norm=norm)
    if jump_ts is not None:
        controller = dfx.ClipStepSizeController(controller, jump_ts=jump_ts)
    with nan_checks():  # the save times are checked on the host (_checks)
        sol = dfx.diffeqsolve(
            dfx.ODETerm(field),
            solver,
            t0=jnp.zeros((), ts_nd.dtype),
            t1=ts_nd[-1],
            dt0=dt0,
            y0=y0,
            args=args,
            saveat=dfx.SaveAt(ts=ts_nd),
            stepsize_controller=controller,
            adjoint=adjoint,
            max_steps=max_steps,
            throw=False,
        )
    return sol.ys, sol.result, sol.stats["num_steps"]


def integrate(field: Callable, args: Any, y0: jax.Array, opts: Any, *, pulse, tunit):
    """Solve y' = field(t, y, args) in non-dimensional time (t [s] / ``tunit``) from ``y0``
    and save at the save times of ``opts`` (``_solve.solve._prepare``'s copy of a
    ``SolveOptions``: its save times, tolerances, solver, step limit and adjoint; the one
    prelude of the modal and the exact-kinematics solves): (ys (T, n), diffrax result,
    step count). The steps are clipped at the ``pulse``'s jump times. With a
    ``ForwardSensitivity`` adjoint (and a pulse with no jump after t = 0), the jvp of the
    saved states is the sensitivity equations' (module docstring); otherwise it is
    diffrax's own through ``adjoint``."""
    ts_nd = opts.save_times().astype(y0.dtype) / tunit
    rtol, atol, adjoint = opts.rtol, opts.atol, opts.diffrax_adjoint
    jumps = pulse.jump_array(ts_nd.dtype)
    jump_ts = None if jumps is None else jumps / tunit
    sensitivity_ok = not pulse.jumps_after_start()
    loop = dict(solver=opts.diffrax_solver, max_steps=opts.max_steps, dt0=None)
    if not (isinstance(adjoint, ForwardSensitivity) and sensitivity_ok):
        return _diffeqsolve(
            field, args, y0, ts_nd, jump_ts, rtol, atol, optx.rms_norm, adjoint=adjoint, **loop
        )
    plain = dfx.ForwardMode()  # the inner loops are never differentiated: the cheapest loop
    flat, treedef = jax.tree_util.tree_flatten(dfx.RESULTS.successful)
    assert len(flat) == 1

    @jax.custom_jvp
    def states(args, y0, ts_nd, jump_ts, rtol, atol):
        ys, result, steps = _diffeqsolve(
            field, args, y0, ts_nd, jump_ts, rtol, atol, optx.rms_norm, adjoint=plain, **loop
        )
        return ys, jax.tree_util.tree_leaves(result)[0], steps

    def rule(primals, tangents):
        args, y0, ts_nd, jump_ts, rtol, atol = primals
        dargs, dy0, dts, _, _, _ = tangents
        moving = jax.tree_util.tree_map(lambda t: not _is_zero(t), dargs, is_leaf=_is_zero)
        dyn, stat = eqx.partition(args, moving)
        ddyn = eqx.filter(dargs, moving, is_leaf=_is_zero)
        s0 = jnp.zeros_like(y0) if _is_zero(dy0) else dy0

        def aug(t, z, a):
            (y, s), (d, dd) = z, a
            return jax.jvp(lambda yy, dv: field(t, yy, eqx.combine(dv, stat)), (y, d), (s, dd))

        both, result, steps = _diffeqsolve(
            aug,
            (dyn, ddyn),
            (y0, s0),
            ts_nd,
            jump_ts,
            rtol,
            atol,
            lambda e: optx.rms_norm(e[0]),  # control the state; the tangent rides along
            adjoint=plain,
            **loop,
        )
        ys, ss = both  # pyright: ignore[reportGeneralTypeIssues]  (saved: SaveAt(ts=...))
        if not _is_zero(dts):  # the nondimensional save times move with the time unit
            fs = jax.vmap(lambda t, y: field(t, y, args))(ts_nd, ys)
            ss = ss + fs * dts[:, None]
        code = jax.tree_util.tree_leaves(result)[0]
        f0 = np.zeros((), jax.dtypes.float0)
        return (ys, code, steps), (ss, np.zeros(code.shape, jax.dtypes.float0), f0)

    states.defjvp(rule, symbolic_zeros=True)
    # every traced input is an argument: a custom_jvp function must not close over tracers
    ys, code, steps = states(args, y0, ts_nd, jump_ts, rtol, atol)
    return ys, jax.tree_util.tree_unflatten(treedef, [code]), steps
