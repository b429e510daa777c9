"""A failed single solve is never silent: ``simulate(throw=True)`` raises saying why with
concrete inputs (``SolveError``, tests/test_inputs.py) and under ``jit``, ``grad`` and
``vmap`` (equinox's runtime error in the program, the same words), while a batch keeps its
per-sample ``ok`` and ``result``. Small programs only: the step-limit settings of
tests/test_inputs.py and the canonical ``TINY``."""

import equinox._errors as eqx_errors
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from canonical import TINY

import spinejax as sj

# 5 steps are too few for 10 ms (as test_inputs.test_step_limit_is_reported)
LIMITED = dict(duration="10 ms", n_axial=4, n_bending=2, max_steps=5)
STEP_LIMIT = "step limit reached: max_steps=5 steps were not enough to reach t = 10 ms"
NON_FINITE = "non-finite state: the solution became NaN/inf"


def test_step_limit_raises_under_jit_and_grad(paper):
    pulse = sj.constant(20)

    def final_force(E):
        return sj.simulate(paper.replace(E=E), pulse, **LIMITED).base_force[-1]

    with pytest.raises(Exception, match=STEP_LIMIT):
        jax.block_until_ready(jax.jit(final_force)(paper.E))
    with pytest.raises(Exception, match="step limit reached: max_steps=5"):
        jax.block_until_ready(jax.grad(final_force)(paper.E))


def _with_stroke(paper, stroke):
    # a cushion stroke of NaN: the solve itself succeeds (rigid seat), the cushion-travel
    # channel (compression / stroke) is not finite, so ok is False with diffrax's code 0
    return paper.replace(cushion_stroke=stroke)


def test_non_finite_output_raises_under_jit_and_vmap(paper):
    pulse = sj.constant(20)

    def travel(stroke):
        return sj.simulate(_with_stroke(paper, stroke), pulse, options=TINY).cushion_travel

    with pytest.raises(Exception, match=NON_FINITE):
        jax.block_until_ready(jax.jit(travel)(jnp.asarray(np.nan)))
    strokes = jnp.asarray([0.05, np.nan])
    with pytest.raises(Exception, match=NON_FINITE):  # any sample failing
        jax.block_until_ready(jax.jit(jax.vmap(travel))(strokes))


def test_a_batch_never_raises_and_flags_the_failed_sample(paper):
    pulse = sj.constant(20)

    @jax.jit
    def flags(strokes):
        r = sj.simulate_batch(_with_stroke(paper, strokes), pulse, options=TINY)
        return r.ok, r.result, r.base_force

    ok, result, force = flags(jnp.asarray([0.05, np.nan]))
    np.testing.assert_array_equal(np.asarray(ok), [True, False])
    np.testing.assert_array_equal(np.asarray(result), [0, 0])
    assert np.all(np.isfinite(np.asarray(force)))  # the forces do not read the stroke


def test_the_check_follows_equinox_mode_and_adds_no_callback_under_nan(paper, monkeypatch):
    # equinox reads EQX_ON_ERROR at import; spinejax passes equinox's mode to the check
    # (spinejax._checks.raise_if), so setting it here is what the console script's
    # EQX_ON_ERROR=nan does: the program holds no host callback and a failed solve's
    # channels are NaN, its ok and result saying why.
    pulse = sj.constant(20)

    def program():  # a new function each time: jax.jit reuses a function's trace
        def run(stroke):
            r = sj.simulate(_with_stroke(paper, stroke), pulse, options=TINY)
            return r.ok, r.result, r.base_force

        return jax.jit(run)

    bad = jnp.asarray(np.nan)
    assert "callback" in program().lower(bad).as_text()  # 'raise': the check's callback
    monkeypatch.setattr(eqx_errors, "EQX_ON_ERROR", "nan")
    run = program()
    assert "callback" not in run.lower(bad).as_text()
    ok, result, force = run(bad)
    assert not bool(ok) and int(result) == 0
    assert np.all(np.isnan(np.asarray(force)))
