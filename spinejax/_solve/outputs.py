"""From solved modal states to the dimensional ``Response``: the observations at each saved
time (forces by momentum balance, the moment with the head's end moment recovered, energies,
span-wise fields), the closed-form force recovery of the truncated axial modes after a jump
of the base acceleration, and the success flag. Shared by the per-sample and the packed
batch solves (``_solve.solve``, ``_solve.packed``)."""

from __future__ import annotations

import diffrax as dfx
import jax
import jax.numpy as jnp
import numpy as np

from .._basis import axial_roots, bending_basis
from .._model.dynamics import (
    accelerations,
    axial_force_integral,
    base_force,
    bending_stress_coords,
    energy_terms,
    head_acceleration,
    head_moment,
    seat_accelerations,
    split_internal,
    split_seat,
    split_state,
)
from .._outputs.response import Response
from .._outputs.stress import span_maxima
from .options import SolveOptions


def _observe(modal, pulse, tunit, aunit, t, state, xi_field):
    """Non-dimensional outputs at one saved time."""
    W, Wd, Y, Yd, aux = split_state(modal, state)
    a = pulse(t * tunit) / aunit
    dissipated, internal = split_internal(modal, state)
    seat = split_seat(modal, state)
    if seat is None:  # rigid seat: the base moves with the pulse
        Wdd, Ydd, _ = accelerations(modal, a, W, Wd, Y, Yd, internal)
        compression = jnp.zeros_like(a)
    else:  # cushion: the pulse is the seat pan's; the base's acceleration from the state
        a, seat_force, Wdd, Ydd, _, _ = seat_accelerations(modal, state)
        compression = seat[1] - aux[1]
    L = modal.L
    psi_mid, ddpsi_mid, psi_f, dpsi_f, ddpsi_f, top_mid, top_f = _mode_values(modal, xi_field)
    kin, strain = energy_terms(modal, state)
    P_field = axial_force_integral(modal, a, Wdd, Ydd, xi_field)
    Ys = bending_stress_coords(modal, state)  # M / (E I) in the modes (viscoelastic moment)
    # the head-torso mass's moment at the top (pinned ends; 0 otherwise): the sine series of
    # the curvature says 0 there, so the moment is recovered as M_e xi + the series of the
    # remainder (which vanishes at both ends): see _mode_values
    Me = head_moment(modal, a, Wdd, Ydd)
    if dissipated is None:  # elastic: no state; the balance gives modal damping's share
        dissipated = aux[2] - kin - strain
    P0 = base_force(modal, a, Wdd, Ydd)
    return dict(
        seat_force=P0 if seat is None else seat_force,
        cushion_compression=compression,
        midspan_y=psi_mid @ Y,
        midspan_y0=psi_mid @ modal.Yrest,
        head_u=aux[1] + modal.phiL @ W,
        base_u=aux[1],
        base_force=P0,
        head_force=modal.lam * head_acceleration(modal, a, Wdd, Ydd),
        midspan_force=axial_force_integral(modal, a, Wdd, Ydd, jnp.asarray(0.5)),
        midspan_curv=(ddpsi_mid @ Ys) / L**2 + Me * top_mid,
        kinetic=kin,
        strain=strain,
        work=aux[2],
        dissipated=dissipated,
        max_slope=jnp.max(jnp.abs(dpsi_f @ Y)) / L,
        max_strain=jnp.max(jnp.abs(P_field)),
        dy_field=psi_f @ (Y - modal.Yrest),
        curv_field=(ddpsi_f @ Ys) / L**2 + Me * top_f,
        P_field=P_field,
        axial_coords=W,
        bending_coords=Y,
    )


def _mode_values(modal, xi_field):
    """The bending modes at mid-span and the field stations, and the top moment's shape
    xi - sum_j h_j psi_j(xi) there (h_j = int xi psi_j dxi, the sine coefficients of xi;
    pinned ends, zeros for clamped): the curvature with a moment M_e at the top is
    M_e xi + sum_j (kappa_j - M_e h_j) psi_j, whose series part vanishes at both ends and
    converges fast, where the plain series sum_j kappa_j psi_j is 0 at the top (the sines'
    own end condition) and converges like 1/n near it."""
    dtype = modal.L.dtype
    pts = (0.5,) + tuple(float(v) for v in xi_field)
    psi, dpsi, ddpsi, _, _ = bending_basis(modal.supports, modal.n_bending, pts)
    if modal.supports == "pinned":
        j = np.arange(1, modal.n_bending + 1)
        h = np.sqrt(2.0) * (-1.0) ** (j + 1) / (j * np.pi)
        top = np.asarray(pts) - psi @ h
    else:
        top = np.zeros(len(pts))
    psi, dpsi, ddpsi, top = (jnp.asarray(v, dtype) for v in (psi, dpsi, ddpsi, top))
    return psi[0], ddpsi[0], psi[1:], dpsi[1:], ddpsi[1:], top[0], top[1:]


def _tail_forces(props, n_axial, n_tail, pulse, ts_nd, tunit, aunit, xi_field):
    """Force recovery from the axial modes n_axial+1 .. n_axial+n_tail after jumps of a(t).

    A jump da at time tau gives every axial mode the acceleration -g_n da h(t - tau)
    (g_n = b_n/m_n), h(s) = e^(-zeta w s) (cos w_d s - (zeta w / w_d) sin w_d s) with
    w_d = w sqrt(1 - zeta^2): the unit step response's acceleration of the modal equation
    q'' + 2 zeta w q' + w^2 q = -g a (zeta = ``zeta_axial``, every axial mode's ratio, as in
    ``rates``; cos(w s) undamped). The truncated modes' share of it is what makes a modal
    force series ring and converge like 1/N after a sudden onset (the residual mass
    a (L + lam - sum b^2/m) at t = 0+, and the refocused fronts at t = 2L, 4L, ...). Those
    modes see the nonlinear coupling only through the slowly varying stretching term, to
    which they respond quasi-statically with negligible acceleration; their response to the
    jump is linear and is added here in closed form to the momentum-balance forces at the
    base, head and mid-span (and the force field). Exact for the straight rod up to the
    modes beyond n_axial + n_tail.
    """
    dtype = jnp.result_type(props.E)
    L, lam = props.L_nd, props.lam_nd
    beta = axial_roots(props.lam_bar.astype(dtype), n_axial + n_tail)[n_axial:]
    sb = jnp.sin(beta)
    m = L * (0.5 - jnp.sin(2 * beta) / (4 * beta)) + lam * sb**2
    b = L * (1 - jnp.cos(beta)) / beta + lam * sb
    g = b / m
    omega = beta / L
    zeta = props.zeta_axial.astype(dtype)
    omega_d = omega * jnp.sqrt(1.0 - zeta**2)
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

        def undamped(s):
            return jnp.cos(omega[None, :] * s[:, None])

        def damped(s):
            sk = jnp.maximum(s, 0.0)[:, None]
            return jnp.exp(-zeta * omega[None, :] * sk) * (
                jnp.cos(omega_d[None, :] * sk)
                - (zeta * omega / omega_d)[None, :] * jnp.sin(omega_d[None, :] * sk)
            )

        # the undamped table as its own expression, and only it where zeta = 0 (a cond: one
        # table of cosines, not four transcendental tables; under vmap over a batched zeta
        # both are computed): the phases w s reach ~4e4 rad, where the damped form's extra
        # products change the last bits differently from one compiled program to another
        # (a jvp's and the plain solve's disagreed by 1e-10 of peak)
        h = jax.lax.cond(zeta == 0, undamped, damped, s)
        c = jnp.where(s[:, None] >= 0, h, 0.0)  # (T, K)
        ca = c * amp[None, :]
        out[0] = out[0] + ca @ b
        out[1] = out[1] + lam * (ca @ sb)
        out[2] = out[2] + ca @ w_mid
        out[3] = out[3] + ca @ w_field.T
    return out


def tail_recovery(opts: SolveOptions) -> bool:
    """Whether the closed-form tail-mode force recovery (``_tail_forces``, ``n_tail``)
    applies: the one decision, read by ``_prepare`` and ``outputs``. It is the linear
    elastic rod's response to a jump of the base acceleration: not for another material
    (``Material.linear_elastic``), and
    not with a seat cushion, under which the base acceleration has no jump (the spring), and
    not for the exact-kinematics chain, which has no modal series to complete."""
    return (
        opts.material.linear_elastic
        and opts.seat.rigid
        and opts.kinematics.modal  # the modal series it completes
    )


def outputs(props, modal, pulse, ys, result, num_steps, opts: SolveOptions):
    """The ``Response`` of one sample from its solved modal states ``ys`` (T, n) at the
    dimensional save times ``opts.ts`` (T,) (``opts`` as ``_solve.solve._prepare`` makes them):
    observations, the closed-form tail-mode forces, dimensional channels, span maxima, and
    the success flag (diffrax ``result`` and every output finite). Shared by the per-sample
    and the packed batch solves."""
    dtype = jnp.result_type(props.E)
    tunit = props.time_unit
    aunit = props.accel_unit
    ts, config, n_tail = opts.save_times(), opts.config, opts.n_tail
    ts_nd = ts.astype(dtype) / tunit
    xi_field = np.linspace(0.0, 1.0, opts.n_field)
    obs = jax.vmap(lambda t, s: _observe(modal, pulse, tunit, aunit, t, s, xi_field))(ts_nd, ys)
    if n_tail and pulse.steps() and tail_recovery(opts):
        tail = _tail_forces(props, config.n_axial, n_tail, pulse, ts_nd, tunit, aunit, xi_field)
        obs["base_force"] = obs["base_force"] + tail[0]
        obs["seat_force"] = obs["seat_force"] + tail[0]  # rigid seat: the base force
        obs["head_force"] = obs["head_force"] + tail[1]
        obs["midspan_force"] = obs["midspan_force"] + tail[2]
        obs["P_field"] = obs["P_field"] + tail[3]
    obs["midspan_dy"] = obs["midspan_y"] - obs["midspan_y0"]
    x_field = props.L * jnp.asarray(xi_field, dtype)
    return build_response(
        props, pulse, ts, obs, result, num_steps, opts, kinematics="moderate", x_field=x_field
    )


def build_response(
    props,
    pulse,
    ts,
    obs: dict,
    result,
    num_steps,
    opts: SolveOptions,
    *,
    kinematics: str,
    x_field,
    stations=None,
    on_field=None,
    to_x=None,
) -> Response:
    """The ``Response`` of one solve, for both kinematics, from its non-dimensional
    observations ``obs`` at the save times ``ts`` [s] (T,): the dimensional channels
    (lengths per r, forces per A E, energies per A E r, stresses sigma = E P (axial) and
    E d kappa (bending, + on the convex side)), the span maxima and, with ``opts.fields``,
    the span fields at ``x_field`` [m].

    ``obs`` keys, each (T,) unless said: midspan_dy, midspan_y, head_u, base_u, base_force,
    seat_force, cushion_compression, head_force, midspan_force, midspan_curv (per r),
    kinetic, strain, work, dissipated, max_slope, max_strain; at the span stations (T, S):
    P_field, curv_field, dy_field; axial_coords, bending_coords (the solver's coordinates).
    The stations are ``x_field`` itself (the modal model), or the rest arc length
    ``stations`` [m] (the exact chain's nodes), the maxima then mapped to x by ``to_x`` and
    the fields interpolated onto ``x_field`` by ``on_field`` ((T, S) -> (T, len(x_field)))."""
    r, E, F = props.r, props.E, props.force_unit
    energy = F * r
    kappa = obs["midspan_curv"] / r  # dimensional curvature change [1/m]
    sig_a = E * obs["midspan_force"]
    sig_b = E * props.d * kappa
    sig_a_field = E * obs["P_field"]
    sig_b_field = E * props.d * obs["curv_field"] / r
    maxima = span_maxima(sig_a_field, sig_b_field, x_field if stations is None else stations)
    if to_x is not None:
        for name in [k for k in maxima if k.endswith("_x")]:
            maxima[name] = to_x(maxima[name])
    out = dict(
        t=ts,
        midspan_deflection=r * obs["midspan_dy"],
        midspan_offset=r * obs["midspan_y"],
        head_displacement=r * obs["head_u"],
        base_displacement=r * obs["base_u"],
        axial_shortening=r * (obs["base_u"] - obs["head_u"]),
        base_force=F * obs["base_force"],
        seat_force=F * obs["seat_force"],
        cushion_compression=r * obs["cushion_compression"],
        cushion_travel=r * obs["cushion_compression"] / props.cushion_stroke,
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
        **maxima,
        base_accel=jax.vmap(pulse)(ts.astype(jnp.result_type(props.E))),
        axial_coords=obs["axial_coords"],
        bending_coords=obs["bending_coords"],
    )
    fields = None
    if opts.fields:
        on = (lambda v: v) if on_field is None else on_field
        fields = dict(
            fields_x=x_field,
            deflection_field=r * on(obs["dy_field"]),
            force_field=F * on(obs["P_field"]),
            stress_field=on(sig_a_field + jnp.abs(sig_b_field)),
        )
    return make_response(out, fields, result, num_steps, kinematics)


FIELD_NAMES = ("fields_x", "deflection_field", "force_field", "stress_field")


def make_response(
    channels: dict, fields: dict | None, result, num_steps, kinematics: str
) -> Response:
    """The ``Response`` of one solve: its ``channels`` (every name of ``CHANNELS`` and
    ``t``), the span ``fields`` (``fields_x``, ``deflection_field``, ``force_field``,
    ``stress_field``; None: not kept), the diffrax ``result`` and step count; ``ok`` when
    the solve succeeded and every channel is finite."""
    finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(v)) for k, v in channels.items() if k != "t"]))
    return Response(
        **channels,
        **(fields or dict.fromkeys(FIELD_NAMES)),
        result=jnp.asarray(result._value, jnp.int32),
        num_steps=jnp.asarray(num_steps),
        ok=(result == dfx.RESULTS.successful) & finite,
        kinematics=kinematics,
    )
