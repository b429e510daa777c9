"""Dynamic Response Index (DRI): the Stech-Payne single-degree-of-freedom spine model.

The seat (base) acceleration a(t) [m/s^2] drives the spinal compression delta(t) [m] of a
mass on a damped spring:

    delta'' + 2 zeta omega delta' + omega^2 delta = a(t),    delta(0) = delta'(0) = 0,

with omega = 52.9 rad/s (8.42 Hz) and zeta = 0.224, and

    DRI = omega^2 max_t delta(t) / g,    g = 9.80665 m/s^2.

The DRI is expressed in G: a slowly applied, sustained acceleration of A G gives DRI -> A.

Implementation
--------------
The equation is integrated in the scaled variables tau = omega t and x = omega^2 delta / g
(x is the "instantaneous DRI", of order the pulse's G level), so one pair of tolerances suits
every pulse amplitude and frequency:

    x'' + 2 zeta x' + x = a(tau / omega) / g.

``diffrax`` (Tsit5, PID step control, the pulse's corner times passed to the controller) is used
so the index is jittable and differentiable (in the pulse amplitude, omega and zeta). The peak
is located on the saved grid and then refined by Newton's method on x'(tau) = 0 with diffrax's
dense (4th-order) interpolant, so it does not depend on the sampling density.

How long to integrate
---------------------
The peak must be inside the window.

* A sustained pulse (``Constant``, or any pulse that says nothing about where it ends) is
  integrated over ``max(duration, T_d)``, T_d = 2 pi / omega_d the damped period
  (omega_d = omega sqrt(1 - zeta^2), T_d = 0.1216 s for the standard model). The step
  response's global maximum is its first overshoot at T_d / 2 (61 ms), and later maxima are
  smaller, so a full period always contains it, however short ``duration`` is. The DRI of a
  constant pulse is therefore the step-response value A (1 + exp(-zeta pi / sqrt(1-zeta^2)))
  = 1.486 A, not the value reached by the end of a short window.
* A pulse that ends (``HalfSine``, ``Trapezoid``, ``Tabulated``) is integrated until
  ``max(duration, t_end + 3 T_d)``. After the pulse the motion is a decaying free vibration;
  its largest maximum comes within one damped period of t_end, so three periods leave a
  wide margin.
"""

from __future__ import annotations

import math
from typing import Any

import diffrax as dfx
import jax
import jax.core
import jax.numpy as jnp
import numpy as np

from ._checks import nan_checks
from ._errors import SolveError, UnitError
from ._inputs.forcing import Pulse, pulse_end
from ._solve.programs import Program
from ._units import (
    G0,
    SI_PATH_HINT,
    bare_number_message,
    is_bare_number,
    user_value,
    written_unit,
)

OMEGA = 52.9  # rad/s, natural frequency of the Stech-Payne model
ZETA = 0.224  # damping ratio of the Stech-Payne model
FREE_PERIODS = 3  # damped periods integrated after a finite pulse ends


def _field(tau, y, args):
    pulse, omega, zeta = args
    x, v = y
    f = pulse(tau / omega) / G0
    return (v, f - 2.0 * zeta * v - x)


@nan_checks()  # its save times are a linspace from 0 to t1 (_checks)
def _dri_core(pulse, duration, omega, zeta, rtol, atol, *, n_save, newton_steps, max_steps):
    dtype = jnp.result_type(float)
    omega = jnp.asarray(omega, dtype)
    zeta = jnp.asarray(zeta, dtype)
    period = 2.0 * math.pi / (omega * jnp.sqrt(1.0 - zeta**2))
    end = pulse_end(pulse)
    if end is None:
        t1 = jnp.maximum(duration, period)
    else:
        t1 = jnp.maximum(duration, end + FREE_PERIODS * period)
    tau1 = omega * t1
    taus = jnp.linspace(0.0, 1.0, n_save) * tau1
    controller = dfx.PIDController(rtol=rtol, atol=atol)
    jumps = pulse.jump_array(dtype)
    if end is not None:
        at_end = jnp.ravel(jnp.asarray(end, dtype))
        jumps = at_end if jumps is None else jnp.sort(jnp.concatenate([jumps, at_end]))
    if jumps is not None:
        controller = dfx.ClipStepSizeController(controller, jump_ts=omega * jumps)
    args = (pulse, omega, zeta)
    sol = dfx.diffeqsolve(
        dfx.ODETerm(_field),
        dfx.Tsit5(),
        t0=jnp.zeros((), dtype),
        t1=tau1,
        dt0=None,
        y0=(jnp.zeros((), dtype), jnp.zeros((), dtype)),
        args=args,
        saveat=dfx.SaveAt(ts=taus, dense=True),
        stepsize_controller=controller,
        max_steps=max_steps,
        throw=False,
    )
    assert sol.ys is not None  # SaveAt(ts=...) always saves
    x, _ = sol.ys
    i = jnp.argmax(x)
    lo = taus[jnp.maximum(i - 1, 0)]
    hi = taus[jnp.minimum(i + 1, n_save - 1)]

    # Newton on x'(tau) = 0 inside the bracket of the sampled maximum; x'' from the ODE.
    # Stays at the end point when the maximum is there (x' > 0 at the window's end).
    def newton(_, tau):
        xs, vs = sol.evaluate(tau)
        acc = _field(tau, (xs, vs), args)[1]
        step = jnp.where(acc < 0, vs / jnp.where(acc < 0, acc, -1.0), 0.0)
        return jnp.clip(tau - step, lo, hi)

    tau_pk = jax.lax.fori_loop(0, newton_steps, newton, taus[i])
    x_pk = sol.evaluate(tau_pk)[0]
    value = jnp.maximum(x_pk, x[i])
    ok = sol.result == dfx.RESULTS.successful
    return value, taus / omega, x * G0 / omega**2, ok


_dri_program = Program("dri", _dri_core)


def _angular(omega: Any) -> Any:
    """An angular frequency [rad/s] by the unit rule: a quantity in rad/s or in Hz (x 2 pi:
    pint takes a radian for 1, so it would read 8.42 Hz as 8.42 rad/s), or an array."""
    if is_bare_number(omega) and float(omega) != 0.0:
        raise UnitError(bare_number_message(omega, "omega", "angular_frequency") + SI_PATH_HINT)
    v = user_value(omega, "omega", "frequency")
    written = written_unit(omega)
    if written is not None and "hertz" in str(written):
        return v * (2 * math.pi)
    return v


def dri(
    pulse: Pulse,
    *,
    duration: Any = np.float64(0.040),
    omega: Any = np.float64(OMEGA),
    zeta: float = ZETA,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    n_save: int = 2001,
    newton_steps: int = 6,
    max_steps: int = 100_000,
):
    """Dynamic Response Index of the base acceleration ``pulse``.

    Args:
        pulse: base acceleration a(t) [m/s^2] (``sj.constant``, ``sj.half_sine``, ...).
        duration: shortest integration window, with its unit (``'40 ms'``) or an array in
            seconds (the API's unit rule; default 40 ms); the window is lengthened so the peak is
            always inside it (see the module docstring: ``max(duration, T_d)`` for a sustained
            pulse, ``max(duration, t_end + 3 T_d)`` for one that ends).
        omega, zeta: natural (angular) frequency and damping ratio of the model (defaults:
            Stech-Payne, 52.9 rad/s and 0.224). ``omega`` follows the unit rule: ``'52.9
            rad/s'``, ``'8.42 Hz'`` (cycles per second, 2 pi of them a radian each) or an
            array in rad/s.
        rtol, atol: step-size control; atol applies to x = omega^2 delta / g [G] and its
            tau-derivative.
        n_save: samples of delta returned (and used to bracket the peak).
        newton_steps, max_steps: peak-refinement iterations; the solver's step limit.

    Returns:
        ``(dri_value, t, delta)``: the index [G] (a JAX scalar, differentiable), the sample
        times [s] and the spinal compression delta(t) [m] at them.

    Jittable and differentiable in the pulse's leaves (amplitude, durations), omega and zeta.
    Outside a trace a failed solve raises ``SolveError`` (a ``RuntimeError``).
    """
    value, t, delta, ok = _dri_program(
        pulse,
        jnp.asarray(user_value(duration, "duration", "time"), float),
        jnp.asarray(_angular(omega), float),
        jnp.asarray(zeta, float),
        jnp.asarray(rtol, float),
        jnp.asarray(atol, float),
        n_save=int(n_save),
        newton_steps=int(newton_steps),
        max_steps=int(max_steps),
    )
    if not isinstance(ok, jax.core.Tracer) and not bool(ok):
        raise SolveError("DRI: the single-degree-of-freedom solve failed (step limit)")
    return value, t, delta


__all__ = ["dri", "pulse_end", "OMEGA", "ZETA"]
