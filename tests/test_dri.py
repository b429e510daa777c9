"""The Dynamic Response Index against closed-form damped-oscillator responses.

Tolerances: the DRI is solved with rtol = 1e-10 (Tsit5, local error control), whose global
error over the few periods integrated is ~1e-9 relative; the peak is refined by Newton's
method on the 4th-order dense interpolant, converging to the interpolant's own accuracy
(~1e-10). A relative tolerance of 1e-6 therefore leaves three orders of margin for the
numerics while any modelling slip (a wrong damping term, a missing factor omega^2, a peak
clipped by too short a window) changes the index by 1e-3 or far more.
"""

from __future__ import annotations

import math

import jax
import numpy as np
import pytest
from scipy import integrate, optimize

import spinejax as sj
from spinejax import dri
from spinejax._dri import OMEGA, ZETA

G0 = 9.80665
RTOL = 1e-6


def step_dri(A, zeta=ZETA):
    """Peak of the unit-step response x = 1 - e^{-zeta tau}(cos + zeta/sqrt(1-zeta^2) sin),
    reached at the first overshoot omega_d t = pi: 1 + exp(-zeta pi / sqrt(1 - zeta^2))."""
    return A * (1.0 + math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta**2)))


def half_sine_response(t, a0, T, omega=OMEGA, zeta=ZETA):
    """Closed-form delta(t), delta'(t) for a(t) = a0 sin(pi t / T) on [0, T], 0 after.

    During the pulse the Duhamel integral
        delta(t) = (1/omega_d) int_0^t a(s) e^{-zeta omega (t-s)} sin(omega_d (t-s)) ds
    evaluates to the steady-state harmonic response plus the free vibration that cancels
    its initial displacement and velocity (Omega = pi / T, D = (w^2-Om^2)^2 + (2 z w Om)^2):
        delta_p = a0 [(w^2 - Om^2) sin(Om t) - 2 z w Om cos(Om t)] / D
        delta_h = e^{-z w t} (C1 cos(w_d t) + C2 sin(w_d t)),
        C1 = -delta_p(0) = 2 z w Om a0 / D,  C2 = (z w C1 - delta_p'(0)) / w_d.
    After the pulse (s = t - T) it is the free vibration from the state at T:
        delta = e^{-z w s} (d_T cos(w_d s) + (v_T + z w d_T) / w_d sin(w_d s)).
    """
    t = np.asarray(t, dtype=float)
    w, z, Om = omega, zeta, math.pi / T
    wd = w * math.sqrt(1 - z * z)
    D = (w * w - Om * Om) ** 2 + (2 * z * w * Om) ** 2
    p_s, p_c = a0 * (w * w - Om * Om) / D, -a0 * 2 * z * w * Om / D
    C1 = -p_c
    C2 = (z * w * C1 - p_s * Om) / wd

    def during(t):
        e = np.exp(-z * w * t)
        c, s = np.cos(wd * t), np.sin(wd * t)
        d = p_s * np.sin(Om * t) + p_c * np.cos(Om * t) + e * (C1 * c + C2 * s)
        v = Om * (p_s * np.cos(Om * t) - p_c * np.sin(Om * t)) + e * (
            (-z * w * C1 + wd * C2) * c + (-z * w * C2 - wd * C1) * s
        )
        return d, v

    dT, vT = during(T)
    B = (vT + z * w * dT) / wd

    def after(s):
        e = np.exp(-z * w * s)
        c, sn = np.cos(wd * s), np.sin(wd * s)
        d = e * (dT * c + B * sn)
        v = e * ((-z * w * dT + wd * B) * c + (-z * w * B - wd * dT) * sn)
        return d, v

    d1, v1 = during(np.minimum(t, T))
    d2, v2 = after(np.maximum(t - T, 0.0))
    inside = t <= T
    return np.where(inside, d1, d2), np.where(inside, v1, v2)


def closed_form_dri(a0, T, omega=OMEGA, zeta=ZETA):
    """omega^2 max delta / g from the closed form: dense scan, then the root of delta'."""
    wd = omega * math.sqrt(1 - zeta**2)
    t = np.linspace(0.0, T + 3 * 2 * math.pi / wd, 200_001)
    d, _ = half_sine_response(t, a0, T, omega, zeta)
    i = int(np.argmax(d))
    vel = lambda s: float(half_sine_response(s, a0, T, omega, zeta)[1])  # noqa: E731
    tp = optimize.brentq(vel, t[i - 1], t[i + 1], xtol=1e-15, rtol=1e-15)
    return omega**2 * float(half_sine_response(tp, a0, T, omega, zeta)[0]) / G0


def test_half_sine_closed_form_is_the_duhamel_integral():
    """The closed form above is checked against direct quadrature of the Duhamel integral,
    so the DRI tests below rest on an independently verified reference."""
    a0, T = 15 * G0, 0.030
    wd = OMEGA * math.sqrt(1 - ZETA**2)

    def duhamel(t):
        f = lambda s: (  # noqa: E731
            a0
            * math.sin(math.pi * s / T)
            * math.exp(-ZETA * OMEGA * (t - s))
            * math.sin(wd * (t - s))
            / wd
        )
        return integrate.quad(f, 0.0, min(t, T), epsabs=1e-14, epsrel=1e-12, limit=200)[0]

    for t in (0.004, 0.017, 0.030, 0.045, 0.120):
        d, _ = half_sine_response(t, a0, T)
        assert float(d) == pytest.approx(duhamel(t), rel=1e-9, abs=1e-14)


@pytest.mark.parametrize("gz", [10.0, 20.0])
def test_constant_step_matches_closed_form(gz):
    value, t, delta = dri(sj.constant(gz), duration="40 ms")
    assert float(value) == pytest.approx(step_dri(gz), rel=RTOL)
    assert float(value) == pytest.approx(1.4857481277 * gz, rel=1e-9)
    # the returned history is the step response itself
    w, z = OMEGA, ZETA
    wd = w * math.sqrt(1 - z * z)
    t = np.asarray(t)
    exact = (
        gz
        * G0
        / w**2
        * (1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t)))
    )
    np.testing.assert_allclose(np.asarray(delta), exact, rtol=RTOL, atol=RTOL * exact.max())


def test_constant_window_always_contains_the_first_overshoot():
    """The first overshoot is at pi / omega_d = 61 ms: a 10 ms or a 40 ms request still
    integrates a full damped period; a longer request is honoured."""
    for duration in (0.010, 0.040, 0.5):
        value, t, _ = dri(sj.constant(10.0), duration=np.float64(duration))
        assert float(value) == pytest.approx(step_dri(10.0), rel=RTOL)
        period = 2 * math.pi / (OMEGA * math.sqrt(1 - ZETA**2))
        assert float(t[-1]) >= max(duration, period) * (1 - 1e-12)


@pytest.mark.parametrize(
    "gz, ms",
    [
        (20.0, 10.0),  # short pulse: the peak comes after the pulse, in free vibration
        (15.0, 59.4),  # near resonance (T = pi / omega)
        (10.0, 250.0),  # long pulse: quasi-static, peak during the pulse
    ],
)
def test_half_sine_matches_closed_form(gz, ms):
    value, t, delta = dri(sj.half_sine(gz, f"{ms} ms"))
    assert float(value) == pytest.approx(closed_form_dri(gz * G0, ms * 1e-3), rel=RTOL)
    exact, _ = half_sine_response(np.asarray(t), gz * G0, ms * 1e-3)
    np.testing.assert_allclose(np.asarray(delta), exact, rtol=0, atol=RTOL * np.max(exact))
    # the window runs three damped periods past the end of the pulse
    assert float(t[-1]) == pytest.approx(
        ms * 1e-3 + 3 * 2 * math.pi / (OMEGA * math.sqrt(1 - ZETA**2)), rel=1e-12
    )


@pytest.mark.verification  # a reverse-mode program of the DRI
def test_differentiable_in_amplitude_and_jittable():
    # The model is linear: DRI = A * DRI(1 m/s^2), so dDRI/dA = DRI(1 m/s^2) exactly.
    f = lambda A: dri(sj.Constant(amplitude=A))[0]  # noqa: E731
    A = 12.0 * G0
    value, grad = jax.jit(jax.value_and_grad(f))(A)
    assert float(value) == pytest.approx(step_dri(12.0), rel=RTOL)
    assert float(grad) * G0 == pytest.approx(step_dri(1.0), rel=RTOL)


def test_model_parameters_are_honoured():
    # a stiffer, more damped model: step DRI depends only on zeta
    value, _, _ = dri(sj.constant(10.0), omega="80 rad/s", zeta=0.4)
    assert float(value) == pytest.approx(step_dri(10.0, zeta=0.4), rel=RTOL)
    # the unit rule: Hz is cycles per second (2 pi rad each); a bare number is refused
    _, t_hz, _ = dri(sj.constant(10.0), omega=f"{80 / (2 * math.pi)} Hz", zeta=0.4)
    _, t_rad, _ = dri(sj.constant(10.0), omega=np.float64(80.0), zeta=0.4)
    np.testing.assert_allclose(np.asarray(t_hz), np.asarray(t_rad), rtol=1e-12)
    with pytest.raises(sj.UnitError, match=r"^omega: got the bare number 80.0"):
        dri(sj.constant(10.0), omega=80.0)
