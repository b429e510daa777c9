"""The forward-sensitivity Jacobian (``sj.ForwardSensitivity``): against central differences
of tightly converged solves, against forward-mode autodiff through the solver
(``diffrax.ForwardMode``), the fallback for a pulse with a moving jump, and the batch paths.

Small models (8 axial / 4 bending modes, 20 ms) keep each compile to seconds; the sensitivity
equations do not depend on the mode counts."""

import functools

import diffrax as dfx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import spinejax as sj

OPTS = sj.SolveOptions(duration="20 ms", n_save=81, n_axial=8, n_bending=4, rtol=1e-10, atol=1e-12)
CHANNELS = ("base_force", "head_force", "midspan_deflection", "midspan_stress_total")
_T = np.linspace(0.0, 0.015, 61)  # s: a measured pulse's samples, 0.25 ms apart
PULSES = {
    "constant": sj.constant(20.0),  # the paper's: a jump at t = 0, a fixed time
    "half-sine": sj.half_sine(10.0, "15 ms"),  # a slope jump at 15 ms, which moves with r/c
    # the same half-sine as a measured table: a slope jump at each of its 61 samples,
    # instants fixed in seconds that move with r/c, and no jump of a(t) (it starts and
    # ends at zero), so the sensitivity equations apply (Tabulated.jumps_after_start)
    "table": sj.Tabulated.from_arrays(_T, 10 * sj.G0 * np.sin(np.pi * _T / _T[-1])),
}


def _fn(paper, pulse, adjoint, rtol=None):
    tol = {} if rtol is None else dict(rtol=rtol, atol=rtol * 1e-2)
    opts = OPTS.replace(adjoint=adjoint, **tol)

    def f(th):
        q = paper.replace(E=th[0], lam_bar=th[1], Y0=th[2])
        r = sj.simulate(q, pulse, options=opts, throw=False)
        return jnp.stack([getattr(r, c) for c in CHANNELS])

    return f


def _jacobian_and_value(f):
    """``jax.jacfwd(f)`` that also returns ``f``'s value: jacfwd is a jvp vmapped over the
    basis directions, and its primal output (here the aux) is ``f``'s, so one compiled
    program gives both (the tests below share the fixture's programs instead of compiling
    their own)."""

    def f_and_value(th):
        y = f(th)
        return y, y

    return jax.jit(jax.jacfwd(f_and_value, has_aux=True))


def _theta(paper):
    return jnp.stack([paper.E, paper.lam_bar, paper.Y0])


def _rel(a, b):
    """Largest |a - b| per (channel, parameter), relative to that Jacobian column's peak."""
    scale = np.max(np.abs(b), axis=1)
    return np.max(np.abs(a - b), axis=1) / scale


@functools.cache
def _jacobians(pulse_name):
    """(sensitivity Jacobian, ForwardMode's (half-sine only) or None, 4th-order central
    differences, the jacfwd program, its value) for one pulse, once per process."""
    paper = sj.Properties.paper_1970()
    pulse = PULSES[pulse_name]
    th = _theta(paper)
    program = _jacobian_and_value(_fn(paper, pulse, sj.ForwardSensitivity()))
    sens, value = program(th)
    fm = None
    if pulse_name == "half-sine":  # one pulse is enough for the comparison (compile time)
        fm = np.asarray(jax.jit(jax.jacfwd(_fn(paper, pulse, dfx.ForwardMode())))(th))
    # fourth-order central differences of solves at rtol 1e-12, truncation O(h^4), plus
    # the solver's noise (its step choices move with the parameters) amplified by 1/h.
    # A step of 1e-4 of E and lam_bar: they move the time unit, so the constant pulse's
    # wave front sweeps across the saved times and their columns are sharply curved
    # (at 1e-3 the truncation reaches 7e-4 of a column's peak). Y0 only scales the bow,
    # a smooth dependence: 1e-3 there, because at 1e-4 the noise reached 1.4e-6 (XLA's
    # default compile) to 4.8e-6 (LLVM -O0: other round-off, so other step
    # choices) of the head force's Y0 column, while the sensitivity Jacobian itself moved
    # by 3e-11 between the two; at 1e-3 it is <= 3.4e-7 under both. (The two-point rule
    # would need h ~ 1e-5 for E and lam_bar, and its noise there is worse still.)
    f_tight = jax.jit(_fn(paper, pulse, None, rtol=1e-12))
    cols = []
    for i in range(3):
        h = (1e-4, 1e-4, 1e-3)[i] * th[i]
        e = jnp.zeros(3).at[i].set(h)
        f1, f2 = f_tight(th + e) - f_tight(th - e), f_tight(th + 2 * e) - f_tight(th - 2 * e)
        cols.append((8 * f1 - f2) / (12 * h))
    return np.asarray(sens), fm, np.asarray(jnp.stack(cols, -1)), program, np.asarray(value)


@pytest.fixture(scope="module")
def jacobians():
    """``jacobians(pulse_name)``: that pulse's Jacobians (``_jacobians``), computed when a
    test first needs them (the fast tier needs only the constant pulse's)."""
    return _jacobians


@pytest.mark.parametrize(
    "pulse",
    [
        "constant",
        pytest.param("half-sine", marks=pytest.mark.verification),  # a second set of programs
        pytest.param("table", marks=pytest.mark.verification),  # and a third
    ],
)
def test_sensitivity_jacobian_matches_central_differences(jacobians, pulse, measured):
    # The sensitivity equations ride on the state's step sequence (rtol 1e-10) without an error
    # control of their own, so the tangent's error is of the order of the state's, grown by the ~100
    # steps; 2e-6 of each column's peak bounds that and the central difference's own error
    # (measured: up to 1.0e-6 at these settings; the record has this run's; the largest is the
    # half-sine's head force in lam_bar, as large under either compile, see above).
    sens, _, fd, _, _ = jacobians(pulse)
    measured(f"sensitivity_vs_central_difference_{pulse}", np.max(_rel(sens, fd)), tol=2e-6)


@pytest.mark.verification  # a further Jacobian program each
def test_sensitivity_agrees_with_forward_mode_autodiff(jacobians, measured):
    # ForwardMode differentiates the discrete solve, including the adaptive step choice,
    # whose derivative is noise of the order of the tolerance: the two agree to that
    # (measured up to 3.4e-6 of a column's peak at rtol 1e-10, where the sensitivity is
    # within 2e-6 of the converged central difference).
    sens, fm, _, _, _ = jacobians("half-sine")
    measured("sensitivity_vs_forward_mode", np.max(_rel(sens, fm)), tol=1e-5)


def test_forward_sensitivity_takes_the_forward_solves_steps(paper, jacobians):
    # The step size is controlled on the state alone, so the augmented solve steps exactly
    # as the forward solve does: the primal outputs of jvp are the forward solve's. (The
    # fixture's jacfwd is that jvp, along the three basis directions; its primal output is
    # kept, so no jvp program of its own is compiled here.)
    pulse = PULSES["constant"]
    f = _fn(paper, pulse, sj.ForwardSensitivity())
    th = _theta(paper)
    y = jacobians("constant")[4]
    # (another step sequence at rtol 1e-10 would differ by ~1e-10; measured 2e-12 of the
    # channels' peaks: round-off from a differently fused program)
    y, y0 = np.asarray(y), np.asarray(jax.jit(f)(th))
    assert np.all(np.max(np.abs(y - y0), axis=1) < 1e-11 * np.max(np.abs(y0), axis=1))


@pytest.mark.verification  # a further Jacobian program each
def test_moving_jump_falls_back_to_forward_mode(paper):
    # A tabulated pulse jumps at its ends, which move with r/c: the sensitivity equations
    # would miss that impulse, so ForwardSensitivity acts as ForwardMode (identical Jacobian).
    t = np.linspace(0.002, 0.012, 11)
    pulse = sj.Tabulated.from_arrays(t, 9.80665 * 10 * np.ones_like(t))
    # the decision is the pulse's: only a jump at t = 0 (the paper's onset) stays put
    assert pulse.jumps_after_start() and not PULSES["constant"].jumps_after_start()
    assert not PULSES["half-sine"].jumps_after_start()  # a slope jump: no impulse
    # nor do a table's slope jumps, when it starts and ends at zero; a table that starts
    # late at a nonzero value jumps there, and a traced table counts as jumping (its values
    # are unknown when the program is built)
    assert not PULSES["table"].jumps_after_start()
    late = sj.Tabulated.from_arrays(t, 9.80665 * 10 * np.r_[np.ones(10), 0.0])
    assert late.jumps_after_start()
    assert jax.jit(lambda p: jnp.asarray(p.jumps_after_start()))(PULSES["table"])
    # Identical Jacobian, shown as identical programs: the two jaxprs are equal, so they
    # compile to one XLA program and give bit-for-bit the same Jacobian (a stronger form of
    # comparing the values to rtol 1e-12, without compiling the second program, ~20 s).
    th = _theta(paper)
    traced = jax.jit(jax.jacfwd(_fn(paper, pulse, sj.ForwardSensitivity()))).trace(th)
    fm = jax.make_jaxpr(jax.jacfwd(_fn(paper, pulse, dfx.ForwardMode())))(th)
    assert str(traced.jaxpr) == str(fm)
    a = np.asarray(traced.lower().compile()(th))
    assert np.all(np.isfinite(a)) and np.all(np.max(np.abs(a), axis=1) > 0)


@pytest.mark.verification  # a further Jacobian program each
def test_vmap_of_sensitivity_jacobian(paper, jacobians):
    # A batch of Jacobians (the fits' multistart) is the per-sample Jacobians, to what
    # vmapping a solve changes: the batched loop's fused arithmetic moves the last bits of
    # the error estimate and so the accepted steps (values 2e-9 apart at rtol 1e-10, the
    # Jacobians 2.5e-8).
    pulse = PULSES["half-sine"]
    jf = jax.jacfwd(_fn(paper, pulse, sj.ForwardSensitivity()))
    ths = jnp.stack([_theta(paper) * s for s in (0.9, 1.1)])
    batch = jax.jit(jax.vmap(jf))(ths)
    one = jacobians("half-sine")[3]  # the fixture's compiled jacfwd of this pulse
    for i in range(2):
        assert np.all(_rel(np.asarray(batch[i]), np.asarray(one(ths[i])[0])) < 1e-7)
