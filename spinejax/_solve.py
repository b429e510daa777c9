"""The jitted solve: diffrax over the modal system, dimensional outputs."""

from __future__ import annotations

import math
from typing import Any

import diffrax as dfx
import equinox as eqx
import jax
import jax.core
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from ._basis import axial_roots
from ._forcing import Pulse
from ._model import (
    ModelConfig,
    accelerations,
    assemble,
    axial_force_integral,
    base_force,
    energy_terms,
    head_acceleration,
    initial_state,
    split_state,
    vector_field,
)
from ._properties import Properties, validate
from ._units import UNIT_SYSTEMS

# Moderate-rotation (von Karman) validity limits used for the flags. At a slope of 0.5 rad
# the stretching term y'^2/2 overstates the exact 1 - cos(theta) by 2 % and tan(theta)
# differs from theta by 9 % (the paper's own rest shape starts at 0.35 rad). 10 % axial strain
# is where the linear strain measure u' misstates the Green strain by 5 % and linear
# elasticity of disc tissue is no longer a fair reading (the paper's 20 G case reaches 9 %).
SLOPE_LIMIT = 0.5
STRAIN_LIMIT = 0.10

# Output channels: name -> (physical kind for units, description). The CSV column is the
# name plus the unit suffix of the chosen system ("" kinds have no suffix of their own).
CHANNELS: dict[str, tuple[str, str]] = {
    "midspan_deflection": ("length", "lateral deflection at mid-span, y - y0 (growth of the bow)"),
    "midspan_offset": ("length", "total lateral offset y at mid-span"),
    "head_displacement": ("length", "axial displacement of the head end u(L) (inertial)"),
    "base_displacement": ("length", "axial displacement of the base (seat) U_b"),
    "axial_shortening": ("length", "U_b - u(L): shortening of the column (compression > 0)"),
    "base_force": ("force", "axial force at the base P(0), compression > 0 (momentum balance)"),
    "head_force": ("force", "axial force at the head, M u_tt(L) (end-mass condition)"),
    "midspan_force": ("force", "axial force at mid-span (momentum balance of the upper half)"),
    "midspan_moment": ("moment", "bending moment EI (y'' - y0'') at mid-span"),
    "midspan_stress_axial": ("stress", "axial part of the mid-span fibre stress P/A"),
    "midspan_stress_bending": ("stress", "bending part |M_b| d / I at the more compressed fibre"),
    "midspan_stress_anterior": ("stress", "compressive stress of the concave (anterior) fibre"),
    "midspan_stress_posterior": ("stress", "compressive stress of the convex (posterior) fibre"),
    "midspan_stress_total": ("stress", "maximum compressive fibre stress at mid-span"),
    "kinetic_energy": ("energy", "kinetic energy of column and end mass (inertial frame)"),
    "strain_energy": ("energy", "axial + bending strain energy"),
    "base_work": ("energy", "work done on the column by the base, int P(0) v_b dt"),
    "max_slope": ("rad", "maximum |y'(x)| over the column"),
    "max_strain": ("strain", "maximum |axial strain| over the column"),
}


class SolveError(RuntimeError):
    """The solve failed: the reason (step limit, non-finite state, ...) is in the message."""


class Response(eqx.Module):
    """Dimensional (SI) time histories at the saved times; every channel has shape (T,)
    (or (batch, T) from the batched path). Compression positive for forces and stresses.

    ``fields_x`` [m] (X,), ``deflection_field`` (T, X) [m] (y - y0) and ``force_field``
    (T, X) [N] are filled when ``fields=True``; ``result`` is diffrax's result code
    (0 = success) and ``ok`` says the solve succeeded and stayed finite.
    """

    t: Float[Array, " T"]
    midspan_deflection: Float[Array, " T"]
    midspan_offset: Float[Array, " T"]
    head_displacement: Float[Array, " T"]
    base_displacement: Float[Array, " T"]
    axial_shortening: Float[Array, " T"]
    base_force: Float[Array, " T"]
    head_force: Float[Array, " T"]
    midspan_force: Float[Array, " T"]
    midspan_moment: Float[Array, " T"]
    midspan_stress_axial: Float[Array, " T"]
    midspan_stress_bending: Float[Array, " T"]
    midspan_stress_anterior: Float[Array, " T"]
    midspan_stress_posterior: Float[Array, " T"]
    midspan_stress_total: Float[Array, " T"]
    kinetic_energy: Float[Array, " T"]
    strain_energy: Float[Array, " T"]
    base_work: Float[Array, " T"]
    max_slope: Float[Array, " T"]
    max_strain: Float[Array, " T"]
    axial_coords: Float[Array, "T na"]
    bending_coords: Float[Array, "T nb"]
    fields_x: Float[Array, " X"] | None
    deflection_field: Float[Array, "T X"] | None
    force_field: Float[Array, "T X"] | None
    result: Int[Array, ""]
    num_steps: Int[Array, ""]
    ok: Any

    @property
    def valid(self):
        """Moderate-rotation validity at every saved time (slope and strain within limits)."""
        return (self.max_slope <= SLOPE_LIMIT) & (self.max_strain <= STRAIN_LIMIT)

    def columns(self, units: str = "si") -> dict[str, np.ndarray]:
        """The CSV columns: ``t_ms`` then every channel with its unit suffix."""
        if units not in UNIT_SYSTEMS:
            raise ValueError(f"units: got {units!r}, expected one of {sorted(UNIT_SYSTEMS)}")
        sysu = UNIT_SYSTEMS[units]
        out = {"t_ms": np.asarray(self.t) * 1e3}
        for name, (kind, _) in CHANNELS.items():
            v = np.asarray(getattr(self, name))
            if kind in sysu:
                suffix, scale = sysu[kind]
                out[f"{name}_{suffix}"] = v * scale
            elif kind == "rad":
                out[f"{name}_rad"] = v
            else:
                out[name] = v
        return out


def _solver(name: str):
    table = {
        "tsit5": dfx.Tsit5,
        "dopri5": dfx.Dopri5,
        "dopri8": dfx.Dopri8,
        "heun": dfx.Heun,
        "bosh3": dfx.Bosh3,
    }
    if name not in table:
        raise ValueError(f"solver: got {name!r}, expected one of {sorted(table)}")
    return table[name]()


def _observe(modal, pulse, tunit, aunit, t, state, xi_field):
    """Non-dimensional outputs at one saved time."""
    W, Wd, Y, Yd, aux = split_state(modal, state)
    a = pulse(t * tunit) / aunit
    Wdd, _, _ = accelerations(modal, a, W, Wd, Y, Yd)
    L = modal.L
    psi_mid, ddpsi_mid, psi_f, dpsi_f = _mode_values(modal, xi_field)
    kin, strain = energy_terms(modal, state)
    P_field = axial_force_integral(modal, a, Wdd, xi_field)
    return dict(
        midspan_y=psi_mid @ Y,
        midspan_y0=psi_mid @ modal.Yrest,
        head_u=aux[1] + modal.phiL @ W,
        base_u=aux[1],
        base_force=base_force(modal, a, Wdd),
        head_force=modal.lam * head_acceleration(modal, a, Wdd),
        midspan_force=axial_force_integral(modal, a, Wdd, jnp.asarray(0.5)),
        midspan_curv=(ddpsi_mid @ (Y - modal.Yrest)) / L**2,
        kinetic=kin,
        strain=strain,
        work=aux[2],
        max_slope=jnp.max(jnp.abs(dpsi_f @ Y)) / L,
        max_strain=jnp.max(jnp.abs(P_field)),
        y_field=psi_f @ (Y - modal.Yrest),
        P_field=P_field,
        W=W,
        Y=Y,
    )


def _mode_values(modal, xi_field):
    from ._basis import bending_basis

    dt = modal.L.dtype
    pts = (0.5,) + tuple(float(v) for v in xi_field)
    psi, dpsi, ddpsi, _, _ = bending_basis(modal.supports, modal.n_bending, pts)
    psi, dpsi, ddpsi = (jnp.asarray(v, dt) for v in (psi, dpsi, ddpsi))
    return psi[0], ddpsi[0], psi[1:], dpsi[1:]


def _tail_forces(props, n_axial, n_tail, pulse, ts_nd, tunit, aunit, xi_field):
    """Force recovery from the axial modes n_axial+1 .. n_axial+n_tail after jumps of a(t).

    A jump da at time tau gives every axial mode the acceleration -g_n da cos(w_n (t - tau))
    (g_n = b_n/m_n): the truncated modes' share of it is what makes a modal force series ring
    and converge like 1/N after a sudden onset (the residual mass a (L + lam - sum b^2/m) at
    t = 0+, and the refocused fronts at t = 2L, 4L, ...). Those modes see the nonlinear
    coupling only through the slowly varying stretching term, to which they respond
    quasi-statically with negligible acceleration; their response to the jump is linear and is
    added here in closed form to the momentum-balance forces at the base, head and mid-span
    (and the force field). Exact for the straight rod up to the modes beyond n_axial + n_tail.
    """
    dt = jnp.result_type(props.E)
    L, lam = props.L_nd, props.lam_nd
    beta = axial_roots(props.lam_bar.astype(dt), n_axial + n_tail)[n_axial:]
    sb = jnp.sin(beta)
    m = L * (0.5 - jnp.sin(2 * beta) / (4 * beta)) + lam * sb**2
    b = L * (1 - jnp.cos(beta)) / beta + lam * sb
    g = b / m
    omega = beta / L
    xi = jnp.asarray(xi_field, dt)
    # momentum-balance weights: P(x) = lam u_tt(L) + int_x^L u_tt dx'
    w_field = lam * sb[None, :] + (L / beta)[None, :] * (
        jnp.cos(xi[:, None] * beta[None, :]) - jnp.cos(beta)[None, :]
    )
    w_mid = lam * sb + (L / beta) * (jnp.cos(0.5 * beta) - jnp.cos(beta))
    zeros = jnp.zeros_like(ts_nd)
    out = [zeros, zeros, zeros, jnp.zeros((ts_nd.shape[0], xi.shape[0]), dt)]
    # Written as broadcast-multiply-sum (not matmuls) so XLA fuses the cosines into the
    # reductions: a (T, K) or (T, X, K) intermediate per sample would not fit a large batch.
    for tau, da in pulse.steps():
        s = ts_nd - jnp.asarray(tau, dt) / tunit
        amp = -(jnp.asarray(da, dt) / aunit) * g  # tail modal acceleration amplitudes (K,)
        c = jnp.where(s[:, None] >= 0, jnp.cos(omega[None, :] * s[:, None]), 0.0)  # (T, K)
        out[0] = out[0] + jnp.sum(c * (amp * b)[None, :], axis=-1)
        out[1] = out[1] + lam * jnp.sum(c * (amp * sb)[None, :], axis=-1)
        out[2] = out[2] + jnp.sum(c * (amp * w_mid)[None, :], axis=-1)
        out[3] = out[3] + jnp.sum(c[:, None, :] * (amp[None, :] * w_field)[None, :, :], axis=-1)
    return out


def _solve_core(
    props, pulse, ts, shape, rtol, atol, *, config, solver, max_steps, adjoint, n_field, fields,
    dt0, n_tail=512,
):
    dt = jnp.result_type(props.E)
    modal = assemble(props, config, shape)
    tunit = props.time_unit
    aunit = props.accel_unit
    ts_nd = ts.astype(dt) / tunit
    state0 = initial_state(modal)
    args = (modal, pulse, tunit, aunit)
    controller = dfx.PIDController(rtol=rtol, atol=atol)
    jumps = pulse.jump_times()
    if jumps:
        controller = dfx.ClipStepSizeController(
            controller, jump_ts=jnp.stack([jnp.asarray(j, dt) for j in jumps]) / tunit
        )
    sol = dfx.diffeqsolve(
        dfx.ODETerm(vector_field),
        solver,
        t0=jnp.zeros((), dt),
        t1=ts_nd[-1],
        dt0=dt0,
        y0=state0,
        args=args,
        saveat=dfx.SaveAt(ts=ts_nd),
        stepsize_controller=controller,
        adjoint=adjoint,
        max_steps=max_steps,
        throw=False,
    )
    xi_field = np.linspace(0.0, 1.0, n_field)
    obs = jax.vmap(lambda t, s: _observe(modal, pulse, tunit, aunit, t, s, xi_field))(ts_nd, sol.ys)
    if n_tail and pulse.steps():
        tail = _tail_forces(props, config.n_axial, n_tail, pulse, ts_nd, tunit, aunit, xi_field)
        obs["base_force"] = obs["base_force"] + tail[0]
        obs["head_force"] = obs["head_force"] + tail[1]
        obs["midspan_force"] = obs["midspan_force"] + tail[2]
        obs["P_field"] = obs["P_field"] + tail[3]
    r, E, F = props.r, props.E, props.force_unit
    energy = F * r
    kappa = obs["midspan_curv"] / r  # dimensional curvature change [1/m]
    sig_a = E * obs["midspan_force"]
    sig_b = E * props.d * kappa  # + on the convex side
    out = dict(
        t=ts,
        midspan_deflection=r * (obs["midspan_y"] - obs["midspan_y0"]),
        midspan_offset=r * obs["midspan_y"],
        head_displacement=r * obs["head_u"],
        base_displacement=r * obs["base_u"],
        axial_shortening=r * (obs["base_u"] - obs["head_u"]),
        base_force=F * obs["base_force"],
        head_force=F * obs["head_force"],
        midspan_force=F * obs["midspan_force"],
        midspan_moment=props.EI * kappa,
        midspan_stress_axial=sig_a,
        midspan_stress_bending=jnp.abs(sig_b),
        midspan_stress_anterior=sig_a - sig_b,
        midspan_stress_posterior=sig_a + sig_b,
        midspan_stress_total=sig_a + jnp.abs(sig_b),
        kinetic_energy=energy * obs["kinetic"],
        strain_energy=energy * obs["strain"],
        base_work=energy * obs["work"],
        max_slope=obs["max_slope"],
        max_strain=obs["max_strain"],
        axial_coords=obs["W"],
        bending_coords=obs["Y"],
    )
    finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(v)) for k, v in out.items() if k != "t"]))
    success = sol.result == dfx.RESULTS.successful
    resp = Response(
        **out,
        fields_x=props.L * jnp.asarray(xi_field, dt) if fields else None,
        deflection_field=r * obs["y_field"] if fields else None,
        force_field=F * obs["P_field"] if fields else None,
        result=jnp.asarray(sol.result._value, jnp.int32),
        num_steps=jnp.asarray(sol.stats["num_steps"]),
        ok=success & finite,
    )
    return resp


_solve_jit = eqx.filter_jit(_solve_core)


@eqx.filter_jit
def _solve_batch_jit(props, pulse, ts, shape, rtol, atol, pulse_axis, chunk, **static):
    def one(p, pu):
        return _solve_core(p, pu, ts, shape, rtol, atol, **static)

    if chunk is None:  # batched fields have one axis, shared ones none
        props_axes = jax.tree_util.tree_map(lambda v: 0 if jnp.ndim(v) == 1 else None, props)
        return jax.vmap(one, in_axes=(props_axes, pulse_axis))(props, pulse)
    # lax.map over the batched fields (chunks of `chunk` samples vmapped together)
    dyn, shared = eqx.partition(props, lambda v: jnp.ndim(v) == 1)
    xs = (dyn, pulse if pulse_axis == 0 else None)

    def body(x):
        d, pu = x
        return one(eqx.combine(d, shared), pulse if pu is None else pu)

    return jax.lax.map(body, xs, batch_size=None if chunk == 1 else chunk)


def serial_is_faster(devices=None) -> bool:
    """Whether adaptive solves run faster one sample at a time than vmapped on ``devices``
    (default: JAX's default backend): true on CPUs (see ``batch_chunk``). The one place this
    choice is made, for ``simulate_batch`` and the Monte Carlo engine alike."""
    if devices is None:
        return jax.default_backend() == "cpu"
    return all(d.platform == "cpu" for d in devices)


def batch_chunk(n: int, chunk: int | str | None = "auto") -> int | None:
    """How many samples ``simulate_batch`` solves together under vmap (None: all of them).

    'auto': one at a time on a CPU, the whole batch on an accelerator. On a CPU a vmapped
    adaptive solve is slower per sample than a single one (benchmarks/profile_solve.py):
    every sample waits for the batch's slowest, each step selects over the whole batch, and
    the per-sample axial quadrature matrices (lam_bar varies) stream from memory at every
    stage; the CPU's parallelism is better used by one solve per device (XLA_FLAGS=
    --xla_force_host_platform_device_count, as `spinejax mc` does)."""
    if chunk == "auto":
        return 1 if serial_is_faster() else None
    if chunk is None:
        return None
    if not (isinstance(chunk, int) and chunk >= 1):
        raise ValueError(f"chunk: got {chunk!r}, expected a positive integer, None or 'auto'")
    return None if chunk >= n else chunk


def _time_grid(duration, ts, n_save):
    if ts is not None:
        ts = jnp.asarray(ts)
        if ts.ndim != 1 or ts.shape[0] < 1:
            raise ValueError(f"ts: expected a 1-D array of save times [s], got shape {ts.shape}")
        if isinstance(ts, jax.core.Tracer):
            return ts
        tsn = np.asarray(ts)
        if not np.all(np.isfinite(tsn)) or np.any(tsn < 0) or np.any(np.diff(tsn) <= 0):
            raise ValueError(
                "ts: expected finite, non-negative, strictly increasing save times [s]"
            )
        return ts
    if duration is None:
        duration = 0.040
    duration = float(duration)
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration: got {duration} s, expected a positive finite time")
    if not (isinstance(n_save, int) and n_save >= 2):
        raise ValueError(f"n_save: got {n_save!r}, expected an integer >= 2")
    return jnp.linspace(0.0, duration, n_save)


def simulate(
    props: Properties,
    pulse: Pulse,
    *,
    duration: float | None = None,
    ts: Float[Array, " T"] | None = None,
    n_save: int = 401,
    n_axial: int = 32,
    n_bending: int = 32,
    supports: str = "pinned",
    n_quad: int = 0,
    initial_shape: Float[Array, " nb"] | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    solver: str = "dopri8",
    max_steps: int = 100_000,
    adjoint: dfx.AbstractAdjoint | None = None,
    fields: bool = False,
    n_field: int = 65,
    n_tail: int = 512,
    throw: bool = True,
) -> Response:
    """Solve the curved-column response to a base acceleration pulse.

    Args:
        props: ``Properties`` (SI). Scalars; for batches use ``simulate_batch``.
        pulse: base acceleration a(t) [m/s^2] (``constant``, ``half_sine``, ``trapezoid``,
            ``Tabulated``).
        duration: end time [s] (default 0.040, the paper's window), saved at ``n_save`` points;
            or ``ts``: save times [s], shape (T,).
        n_axial, n_bending: mode counts; supports: 'pinned' (paper) | 'clamped'.
        initial_shape: stress-free shape coefficients in the bending modes (shape (n_bending,)),
            y0 = Y0 sum c_j psi_j; default the half-sine (pinned) or sin^2 (clamped) with unit
            mid-span value.
        rtol, atol: step-size control of the adaptive Runge-Kutta (``solver``: 'dopri8', the
            default, 8th-order Dormand-Prince; 'tsit5', 'dopri5', 'bosh3', 'heun'). Dopri8 is
            1.2-1.8x faster than Tsit5 here and 1.4-44x more accurate at equal rtol (fewer,
            dearer steps on a step size capped by the stiffest bending mode;
            benchmarks/solvers.py).
        adjoint: diffrax adjoint; default ``RecursiveCheckpointAdjoint`` (reverse mode, for
            ``jax.grad``); use ``diffrax.ForwardMode()`` for ``jax.jacfwd``/``jvp``.
        fields: also return y(x, t) - y0 and P(x, t) on ``n_field`` stations.
        n_tail: axial modes beyond ``n_axial`` whose response to jumps of a(t) (the sudden
            onset) is added to the force outputs in closed form (0 turns it off); see
            ``_tail_forces``. It removes the 1/N ringing of the modal forces after a step.
        throw: raise ``SolveError`` on failure (only with concrete inputs, outside jit).

    Returns a ``Response`` with the channels of ``CHANNELS`` (SI) at the saved times.
    """
    options: dict[str, Any] = {k: v for k, v in locals().items() if k in _OPTIONS}
    args, static = _prepare(props, **options)
    resp = _solve_jit(props, pulse, *args, **static)
    if throw and not isinstance(resp.ok, jax.core.Tracer):
        check(resp, max_steps=max_steps)
    return resp


_OPTIONS = (
    "duration", "ts", "n_save", "n_axial", "n_bending", "supports", "n_quad", "initial_shape",
    "rtol", "atol", "solver", "max_steps", "adjoint", "fields", "n_field", "n_tail",
)


def _prepare(
    props,
    *,
    duration,
    ts,
    n_save,
    n_axial,
    n_bending,
    supports,
    n_quad,
    initial_shape,
    rtol,
    atol,
    solver,
    max_steps,
    adjoint,
    fields,
    n_field,
    n_tail,
) -> tuple[tuple, dict[str, Any]]:
    """Validate the options shared by simulate and simulate_batch (same names, same
    defaults) and split them into traced arguments and static settings."""
    validate(props)
    if not (isinstance(n_tail, int) and n_tail >= 0):
        raise ValueError(f"n_tail: got {n_tail!r}, expected an integer >= 0 (0 = off)")
    config = ModelConfig(n_axial=n_axial, n_bending=n_bending, supports=supports, n_quad=n_quad)
    tsv = _time_grid(duration, ts, n_save)
    if not (isinstance(max_steps, int) and max_steps >= 1):
        raise ValueError(f"max_steps: got {max_steps!r}, expected a positive integer")
    for name, v in (("rtol", rtol), ("atol", atol)):
        if not (isinstance(v, float | int) and 0 < v < 1):
            raise ValueError(f"{name}: got {v!r}, expected a tolerance in (0, 1)")
    if not (isinstance(n_field, int) and n_field >= 2):
        raise ValueError(f"n_field: got {n_field!r}, expected an integer >= 2")
    dt = jnp.result_type(props.E)
    args = (
        tsv,
        None if initial_shape is None else jnp.asarray(initial_shape),
        jnp.asarray(rtol, dt),
        jnp.asarray(atol, dt),
    )
    static = dict(
        config=config,
        solver=_solver(solver),
        max_steps=max_steps,
        adjoint=adjoint if adjoint is not None else dfx.RecursiveCheckpointAdjoint(),
        n_field=n_field,
        fields=fields,
        dt0=None,
        n_tail=n_tail,
    )
    return args, static


def simulate_batch(
    props: Properties,
    pulse: Pulse,
    *,
    pulse_axis: int | None = None,
    duration: float | None = None,
    ts: Float[Array, " T"] | None = None,
    n_save: int = 401,
    n_axial: int = 32,
    n_bending: int = 32,
    supports: str = "pinned",
    n_quad: int = 0,
    initial_shape: Float[Array, " nb"] | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    solver: str = "dopri8",
    max_steps: int = 100_000,
    adjoint: dfx.AbstractAdjoint | None = None,
    fields: bool = False,
    n_field: int = 65,
    n_tail: int = 512,
    chunk: int | str | None = "auto",
) -> Response:
    """``simulate`` over a batch of properties: each field of ``props`` is either a
    scalar (shared by the batch) or has one leading batch axis of size B, the same for all
    batched fields; ``pulse`` is shared, or batched too with ``pulse_axis=0``.

    Keep the fields that do not vary as scalars: quantities that depend only on them are
    then computed once for the batch (with lam_bar and L shared, every quadrature matrix is
    one matrix and the right-hand side runs as matrix-matrix products).

    ``chunk``: samples solved together under vmap, the batch going through ``lax.map`` in
    chunks of that size; None vmaps the whole batch; 'auto' (default) is 1 on a CPU and the
    whole batch on an accelerator (see ``batch_chunk``). Results do not depend on it beyond
    round-off.

    Never raises for a failed sample: each sample's ``ok`` (shape (B,)) and ``result`` say
    whether it succeeded; a failed or non-finite sample does not touch the others. Channels
    have shape (B, T). Options as for ``simulate``."""
    leaves = jax.tree_util.tree_leaves(props)
    batched = {jnp.shape(v) for v in leaves if jnp.ndim(v) != 0}
    if any(jnp.ndim(v) > 1 for v in leaves) or len(batched) != 1:
        raise ValueError(
            "props: simulate_batch expects each property either scalar or with one leading "
            "batch axis of the same size (at least one batched), got shapes "
            f"{[jnp.shape(v) for v in leaves]}"
        )
    if pulse_axis not in (None, 0):
        raise ValueError(
            f"pulse_axis: got {pulse_axis!r}, expected None (one pulse for the batch) or 0 "
            "(a pulse per sample, batch axis first)"
        )
    options: dict[str, Any] = {k: v for k, v in locals().items() if k in _OPTIONS}
    args, static = _prepare(props, **options)
    (n,) = batched.pop()
    return _solve_batch_jit(
        props, pulse, *args, pulse_axis=pulse_axis, chunk=batch_chunk(n, chunk), **static
    )


def check(resp: Response, *, max_steps: int | None = None) -> None:
    """Raise ``SolveError`` saying why when a (single, concrete) solve failed."""
    if bool(resp.ok):
        return
    code = int(resp.result)
    t = np.asarray(resp.t)
    good = np.isfinite(np.asarray(resp.midspan_deflection)) & np.isfinite(
        np.asarray(resp.base_force)
    )
    last = t[good][-1] * 1e3 if good.any() else 0.0
    if code == int(dfx.RESULTS.max_steps_reached._value):
        raise SolveError(
            f"step limit reached: max_steps={max_steps} steps were not enough to reach "
            f"t = {t[-1] * 1e3:.4g} ms (last saved time reached {last:.4g} ms); raise max_steps, "
            "loosen rtol, or shorten the duration"
        )
    if code != 0:
        raise SolveError(
            f"solve failed with diffrax result code {code} (last saved time {last:.4g} ms)"
        )
    raise SolveError(
        f"non-finite state: the solution became NaN/inf after {last:.4g} ms; the response has "
        "left the range the model can represent (check the properties and the pulse)"
    )
