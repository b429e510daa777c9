"""The jitted solve: diffrax over the modal system, dimensional outputs."""

from __future__ import annotations

from typing import Any

import diffrax as dfx
import equinox as eqx
import jax
import jax.core
import jax.numpy as jnp
import numpy as np

from ._basis import axial_roots, bending_basis
from ._errors import OptionError, PropertyError, SolveError
from ._forcing import Constant, Pulse
from ._model import (
    accelerations,
    assemble,
    axial_force_integral,
    base_force,
    bending_stress_coords,
    energy_terms,
    head_acceleration,
    initial_state,
    seat_accelerations,
    split_internal,
    split_seat,
    split_state,
    vector_field,
)
from ._options import SolveOptions
from ._packed import solve_packed
from ._properties import Properties, check_cushion, validate
from ._response import CHANNELS as CHANNELS
from ._response import SLOPE_LIMIT as SLOPE_LIMIT
from ._response import STRAIN_LIMIT as STRAIN_LIMIT
from ._response import Response
from ._stress import span_maxima
from ._tangent import integrate


def _observe(modal, pulse, tunit, aunit, t, state, xi_field):
    """Non-dimensional outputs at one saved time."""
    W, Wd, Y, Yd, aux = split_state(modal, state)
    a = pulse(t * tunit) / aunit
    dissipated, internal = split_internal(modal, state)
    seat = split_seat(modal, state)
    if seat is None:  # rigid seat: the base moves with the pulse
        Wdd, _, _ = accelerations(modal, a, W, Wd, Y, Yd, internal)
        compression = jnp.zeros_like(a)
    else:  # cushion: the pulse is the seat pan's; the base's acceleration from the state
        a, seat_force, Wdd, _, _, _ = seat_accelerations(modal, state)
        compression = seat[1] - aux[1]
    L = modal.L
    psi_mid, ddpsi_mid, psi_f, dpsi_f, ddpsi_f = _mode_values(modal, xi_field)
    kin, strain = energy_terms(modal, state)
    P_field = axial_force_integral(modal, a, Wdd, xi_field)
    Ys = bending_stress_coords(modal, state)  # M / (E I) in the modes (viscoelastic moment)
    if dissipated is None:  # elastic: no state; the balance gives modal damping's share
        dissipated = aux[2] - kin - strain
    P0 = base_force(modal, a, Wdd)
    return dict(
        seat_force=P0 if seat is None else seat_force,
        cushion_compression=compression,
        midspan_y=psi_mid @ Y,
        midspan_y0=psi_mid @ modal.Yrest,
        head_u=aux[1] + modal.phiL @ W,
        base_u=aux[1],
        base_force=P0,
        head_force=modal.lam * head_acceleration(modal, a, Wdd),
        midspan_force=axial_force_integral(modal, a, Wdd, jnp.asarray(0.5)),
        midspan_curv=(ddpsi_mid @ Ys) / L**2,
        kinetic=kin,
        strain=strain,
        work=aux[2],
        dissipated=dissipated,
        max_slope=jnp.max(jnp.abs(dpsi_f @ Y)) / L,
        max_strain=jnp.max(jnp.abs(P_field)),
        y_field=psi_f @ (Y - modal.Yrest),
        curv_field=(ddpsi_f @ Ys) / L**2,
        P_field=P_field,
        W=W,
        Y=Y,
    )


def _mode_values(modal, xi_field):
    dtype = modal.L.dtype
    pts = (0.5,) + tuple(float(v) for v in xi_field)
    psi, dpsi, ddpsi, _, _ = bending_basis(modal.supports, modal.n_bending, pts)
    psi, dpsi, ddpsi = (jnp.asarray(v, dtype) for v in (psi, dpsi, ddpsi))
    return psi[0], ddpsi[0], psi[1:], dpsi[1:], ddpsi[1:]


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
    dtype = jnp.result_type(props.E)
    L, lam = props.L_nd, props.lam_nd
    beta = axial_roots(props.lam_bar.astype(dtype), n_axial + n_tail)[n_axial:]
    sb = jnp.sin(beta)
    m = L * (0.5 - jnp.sin(2 * beta) / (4 * beta)) + lam * sb**2
    b = L * (1 - jnp.cos(beta)) / beta + lam * sb
    g = b / m
    omega = beta / L
    xi = jnp.asarray(xi_field, dtype)
    # momentum-balance weights: P(x) = lam u_tt(L) + int_x^L u_tt dx'
    w_field = lam * sb[None, :] + (L / beta)[None, :] * (
        jnp.cos(xi[:, None] * beta[None, :]) - jnp.cos(beta)[None, :]
    )
    w_mid = lam * sb + (L / beta) * (jnp.cos(0.5 * beta) - jnp.cos(beta))
    zeros = jnp.zeros_like(ts_nd)
    out = [zeros, zeros, zeros, jnp.zeros((ts_nd.shape[0], xi.shape[0]), dtype)]
    # One (T, K) table of cosines per jump, then products with the (K,) and (K, X) weights:
    # the field term as a broadcast-multiply-sum over (T, X, K) would evaluate T X K
    # cosines (13 million at 401 saves and 65 stations: most of a solve's time).
    for tau, da in pulse.steps():
        s = ts_nd - jnp.asarray(tau, dtype) / tunit
        amp = -(jnp.asarray(da, dtype) / aunit) * g  # tail modal acceleration amplitudes (K,)
        c = jnp.where(s[:, None] >= 0, jnp.cos(omega[None, :] * s[:, None]), 0.0)  # (T, K)
        ca = c * amp[None, :]
        out[0] = out[0] + ca @ b
        out[1] = out[1] + lam * (ca @ sb)
        out[2] = out[2] + ca @ w_mid
        out[3] = out[3] + ca @ w_field.T
    return out


def tail_recovery(config) -> bool:
    """Whether the closed-form tail-mode force recovery (``_tail_forces``, ``n_tail``)
    applies: the one decision, read by ``_prepare`` and ``outputs``. It is the elastic
    rod's response to a jump of the base acceleration: not for a viscoelastic column, and
    not with a seat cushion, under which the base acceleration has no jump (the spring)."""
    return config.viscoelastic == "elastic" and config.seat == "rigid"


def _solve_core(
    props,
    pulse,
    ts,
    shape,
    rtol,
    atol,
    *,
    config,
    solver,
    max_steps,
    adjoint,
    n_field,
    fields,
    dt0,
    n_tail=512,
):
    dtype = jnp.result_type(props.E)
    modal = assemble(props, config, shape)
    tunit = props.time_unit
    aunit = props.accel_unit
    ts_nd = ts.astype(dtype) / tunit
    state0 = initial_state(modal)
    args = (modal, pulse, tunit, aunit)
    jumps = pulse.jump_times()
    jump_ts = jnp.stack([jnp.asarray(j, dtype) for j in jumps]) / tunit if jumps else None
    ys, result, num_steps = integrate(
        vector_field,
        args,
        state0,
        ts_nd,
        jump_ts,
        rtol,
        atol,
        solver=solver,
        max_steps=max_steps,
        adjoint=adjoint,
        dt0=dt0,
        # a jump of a(t) after t = 0 moves with the time unit (see _tangent)
        sensitivity_ok=isinstance(pulse, Constant) or not pulse.steps(),
    )
    return outputs(
        props,
        modal,
        pulse,
        ts,
        ys,
        result,
        num_steps,
        config=config,
        n_field=n_field,
        fields=fields,
        n_tail=n_tail,
    )


def outputs(props, modal, pulse, ts, ys, result, num_steps, *, config, n_field, fields, n_tail):
    """The ``Response`` of one sample from its solved modal states ``ys`` (T, n) at the
    dimensional save times ``ts`` (T,): observations, the closed-form tail-mode forces,
    dimensional channels, span maxima, and the success flag (diffrax ``result`` and every
    output finite). Shared by the per-sample and the packed batch solves."""
    dtype = jnp.result_type(props.E)
    tunit = props.time_unit
    aunit = props.accel_unit
    ts_nd = ts.astype(dtype) / tunit
    xi_field = np.linspace(0.0, 1.0, n_field)
    obs = jax.vmap(lambda t, s: _observe(modal, pulse, tunit, aunit, t, s, xi_field))(ts_nd, ys)
    if n_tail and pulse.steps() and tail_recovery(config):
        tail = _tail_forces(props, config.n_axial, n_tail, pulse, ts_nd, tunit, aunit, xi_field)
        obs["base_force"] = obs["base_force"] + tail[0]
        obs["seat_force"] = obs["seat_force"] + tail[0]  # rigid seat: the base force
        obs["head_force"] = obs["head_force"] + tail[1]
        obs["midspan_force"] = obs["midspan_force"] + tail[2]
        obs["P_field"] = obs["P_field"] + tail[3]
    r, E, F = props.r, props.E, props.force_unit
    energy = F * r
    kappa = obs["midspan_curv"] / r  # dimensional curvature change [1/m]
    sig_a = E * obs["midspan_force"]
    sig_b = E * props.d * kappa  # + on the convex side
    x_field = props.L * jnp.asarray(xi_field, dtype)
    sig_a_field = E * obs["P_field"]
    sig_b_field = E * props.d * obs["curv_field"] / r
    out = dict(
        t=ts,
        midspan_deflection=r * (obs["midspan_y"] - obs["midspan_y0"]),
        midspan_offset=r * obs["midspan_y"],
        head_displacement=r * obs["head_u"],
        base_displacement=r * obs["base_u"],
        axial_shortening=r * (obs["base_u"] - obs["head_u"]),
        base_force=F * obs["base_force"],
        seat_force=F * obs["seat_force"],
        cushion_compression=r * obs["cushion_compression"],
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
        dissipated_energy=energy * obs["dissipated"],
        max_slope=obs["max_slope"],
        max_strain=obs["max_strain"],
        **span_maxima(sig_a_field, sig_b_field, x_field),
        base_accel=jax.vmap(pulse)(ts.astype(dtype)),
        axial_coords=obs["W"],
        bending_coords=obs["Y"],
    )
    finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(v)) for k, v in out.items() if k != "t"]))
    success = result == dfx.RESULTS.successful
    resp = Response(
        **out,
        fields_x=x_field if fields else None,
        deflection_field=r * obs["y_field"] if fields else None,
        force_field=F * obs["P_field"] if fields else None,
        stress_field=sig_a_field + jnp.abs(sig_b_field) if fields else None,
        result=jnp.asarray(result._value, jnp.int32),
        num_steps=jnp.asarray(num_steps),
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


@eqx.filter_jit
def _solve_packed_jit(
    props, pulse, ts, shape, rtol, atol, pulse_axis, *, n_field, fields, n_tail, **static
):
    ys, result, num_steps, modal, modal_axes, props_axes = solve_packed(
        props, pulse, ts, shape, rtol, atol, pulse_axis, **static
    )

    def one(p, m, pu, y):
        return outputs(
            p,
            m,
            pu,
            ts,
            y,
            result,
            num_steps,
            config=static["config"],
            n_field=n_field,
            fields=fields,
            n_tail=n_tail,
        )

    return jax.vmap(one, in_axes=(props_axes, modal_axes, pulse_axis, 0))(props, modal, pulse, ys)


#: How ``simulate_batch`` steps a batch: 'per-sample' (each sample its own adaptive solve,
#: vmapped or in chunks) or 'shared' (the batch as one system, ``_packed``).
STEPPINGS = ("auto", "per-sample", "shared")


def compile_count() -> int:
    """How many programs ``simulate`` and ``simulate_batch`` have compiled in this process.

    New property values, pulses of the same kind and new tolerances or save times of the
    same length reuse a program; new mode counts, solvers or output shapes compile a new
    one. Tests and benchmarks read this to prove that nothing recompiles."""
    return sum(f._cached._cache_size() for f in (_solve_jit, _solve_batch_jit, _solve_packed_jit))


def serial_is_faster(devices=None) -> bool:
    """Whether adaptive solves run faster one sample at a time than vmapped on ``devices``
    (default: JAX's default backend): true on CPUs (see ``batch_chunk``). The one place this
    choice is made, for ``simulate_batch`` and the Monte Carlo engine alike."""
    if devices is None:
        return jax.default_backend() == "cpu"
    return all(d.platform == "cpu" for d in devices)


#: Properties whose batching gives every sample its own axial quadrature matrices.
AXIAL_MATRIX_PROPERTIES = ("lam_bar", "L", "r")


#: The smallest batch ``default_stepping`` packs into one system (one sample gains nothing).
MIN_SHARED_BATCH = 16


def default_stepping(props: Properties | None = None, devices=None) -> str:
    """The stepping ``simulate_batch`` uses for 'auto': 'shared' (the batch as one system)
    on CPUs for a batch of at least ``MIN_SHARED_BATCH`` samples in which none of
    ``AXIAL_MATRIX_PROPERTIES`` is batched (every quadrature matrix is then one matrix for
    the batch); 'per-sample' otherwise, and on accelerators (not measured there yet).
    Measured on a 2-core CPU (``benchmarks/stepping.py``, README *Performance*): with
    lam_bar, L, r shared, shared stepping is 1.5-2.0x per-sample at batch 16 to 1,000 and
    0.8x at batch 1; with lam_bar varying it is 1.15x at 100 but 0.7x at 1,000 (the
    per-sample axial matrices stream from memory at every stage)."""
    if not serial_is_faster(devices) or props is None:
        return "per-sample"
    leaves = [v for v in jax.tree_util.tree_leaves(props) if jnp.ndim(v) == 1]
    if not leaves or jnp.shape(leaves[0])[0] < MIN_SHARED_BATCH:
        return "per-sample"
    if any(jnp.ndim(getattr(props, k)) == 1 for k in AXIAL_MATRIX_PROPERTIES):
        return "per-sample"
    return "shared"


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
        raise OptionError(f"chunk: got {chunk!r}, expected a positive integer, None or 'auto'")
    return None if chunk >= n else chunk


def _options(options: SolveOptions | None, changes: dict[str, Any]) -> SolveOptions:
    if options is not None and not isinstance(options, SolveOptions):
        raise OptionError(f"options: got {type(options).__name__}, expected a SolveOptions")
    return (
        (options or SolveOptions()).replace(**changes) if changes else (options or SolveOptions())
    )


def _prepare(props: Properties, opts: SolveOptions) -> tuple[tuple, dict[str, Any]]:
    """Split validated options into the traced arguments of the jitted solve (save times,
    shape, tolerances: new values do not recompile) and its static settings."""
    validate(props)
    if opts.viscoelastic == "sls" and not isinstance(props.sls_tau, jax.core.Tracer):
        if not np.all(np.asarray(props.sls_tau) > 0):
            raise PropertyError(
                f"sls_tau: got {np.min(np.asarray(props.sls_tau)):.6g} s, expected a positive "
                "relaxation time with viscoelastic='sls'"
            )
    if opts.seat == "cushion":
        check_cushion(props)
    dtype = jnp.result_type(props.E)
    args = (
        opts.save_times(),
        None if opts.initial_shape is None else jnp.asarray(opts.initial_shape),
        jnp.asarray(opts.rtol, dtype),
        jnp.asarray(opts.atol, dtype),
    )
    static = dict(
        config=opts.config,
        solver=opts.diffrax_solver,
        max_steps=opts.max_steps,
        adjoint=opts.diffrax_adjoint,
        n_field=opts.n_field,
        fields=opts.fields,
        dt0=None,
        n_tail=opts.n_tail if tail_recovery(opts.config) else 0,
    )
    return args, static


def simulate(
    props: Properties,
    pulse: Pulse,
    *,
    options: SolveOptions | None = None,
    throw: bool = True,
    **changes: Any,
) -> Response:
    """Solve the curved-column response to a base acceleration pulse.

    The paper's equations (1)-(4) (see the README's *The model*) in modal form, integrated
    by diffrax. Args:
        props: ``Properties`` (SI). Scalars; for batches use ``simulate_batch``.
        pulse: base acceleration a(t) [m/s^2] (``constant``, ``half_sine``, ``trapezoid``,
            ``Tabulated``).
        options: a ``SolveOptions`` (default ``SolveOptions()``: 40 ms saved at 401 points,
            32 axial / 32 bending modes, pinned ends, Dopri8 at rtol 1e-8).
        **changes: any ``SolveOptions`` field by name, applied on top of ``options``
            (``duration=0.02, n_bending=16``, ...).
        throw: raise ``SolveError`` on failure (only with concrete inputs, outside jit).

    Returns a ``Response`` with the channels of ``CHANNELS`` (SI) at the saved times, each
    of shape (T,).
    """
    opts = _options(options, changes)
    args, static = _prepare(props, opts)
    resp = _solve_jit(props, pulse, *args, **static)
    if throw and not isinstance(resp.ok, jax.core.Tracer):
        check(resp, max_steps=opts.max_steps)
    return resp


def simulate_batch(
    props: Properties,
    pulse: Pulse,
    *,
    options: SolveOptions | None = None,
    pulse_axis: int | None = None,
    chunk: int | str | None = "auto",
    stepping: str = "auto",
    **changes: Any,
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

    ``stepping``: 'per-sample' (each sample its own adaptive step sequence, as above),
    'shared' (the batch as one system under one step-size controller whose norm is the
    worst sample's, so each sample meets its tolerance; the stages are matrix-matrix
    products over the batch; ``chunk`` is then ignored; see ``_packed``), or 'auto'
    (default: ``default_stepping``).

    Never raises for a failed sample: each sample's ``ok`` (shape (B,)) and ``result`` say
    whether it succeeded; a failed or non-finite sample does not touch the others. Channels
    have shape (B, T). ``options`` and ``**changes`` as for ``simulate``."""
    leaves = jax.tree_util.tree_leaves(props)
    batched = {jnp.shape(v) for v in leaves if jnp.ndim(v) != 0}
    if any(jnp.ndim(v) > 1 for v in leaves) or len(batched) != 1:
        raise PropertyError(
            "props: simulate_batch expects each property either scalar or with one leading "
            "batch axis of the same size (at least one batched), got shapes "
            f"{[jnp.shape(v) for v in leaves]}"
        )
    if pulse_axis not in (None, 0):
        raise OptionError(
            f"pulse_axis: got {pulse_axis!r}, expected None (one pulse for the batch) or 0 "
            "(a pulse per sample, batch axis first)"
        )
    if stepping not in STEPPINGS:
        raise OptionError(f"stepping: got {stepping!r}, expected one of {list(STEPPINGS)}")
    opts = _options(options, changes)
    args, static = _prepare(props, opts)
    (n,) = batched.pop()
    chunk = batch_chunk(n, chunk)  # validated whichever stepping is used
    if (default_stepping(props) if stepping == "auto" else stepping) == "shared":
        ts, shape, rtol, atol = args
        return _solve_packed_jit(props, pulse, ts, shape, rtol, atol, pulse_axis, **static)
    return _solve_batch_jit(props, pulse, *args, pulse_axis=pulse_axis, chunk=chunk, **static)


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
