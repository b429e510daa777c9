"""Does integrating the linear part exactly take the stiffest mode off the step size?

    python benchmarks/lawson.py [--out benchmarks/results]

A trial of issue 13's first direction, kept because its answer is a measurement. In modal
coordinates the linear stiffness is diagonal (q'' + w^2 q = N(q, q', t) per mode), so the
integrating-factor (Lawson) change of variables q = cos(wt) A + sin(wt)/w B,
q' = -w sin(wt) A + cos(wt) B turns the system into A' = -sin(wt)/w N, B' = cos(wt) N, whose
right-hand side has no linear stiffness left. Measured here, on the paper's 20 G, 40 ms case
(undamped, so the transform is exact and bounded), against the plain modal system, with the
same diffrax solvers and PID controller: accepted steps, wall time per solve, and the error of
the bending coordinates against a plain Dopri8 solve at rtol 1e-11 (relative to the largest
deflection). Writes lawson.json to --out.
"""

from __future__ import annotations

import sys
from pathlib import Path

import diffrax as dfx
import jax
import jax.numpy as jnp

import spinejax as sj
from spinejax import assemble

# The model's right-hand side and its pieces are internals on purpose: the trial transforms
# them directly.
from spinejax._model.dynamics import (
    accelerations,
    base_force,
    initial_state,
    split_state,
    vector_field,
)

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench import machine, script_parser, timeit, write_results  # noqa: E402


def lawson_system(modal, pulse, tunit, aunit):
    """(vector field in (A, B, aux), v0, map back to (W, Y)) of the transformed system."""
    na, nb = modal.beta.shape[0], modal.n_bending
    wa, wb = modal.omega_a, modal.omega_b
    w = jnp.concatenate([wa, wb])

    def to_u(t, v):
        A, B, aux = v[: na + nb], v[na + nb : 2 * (na + nb)], v[2 * (na + nb) :]
        c, s = jnp.cos(w * t), jnp.sin(w * t)
        q, qd = c * A + s / w * B, -w * s * A + c * B
        return q[:na], qd[:na], q[na:] + modal.Yrest, qd[na:], aux

    def field(t, v, args):
        W, Wd, Y, Yd, aux = to_u(t, v)
        a = pulse(t * tunit) / aunit
        Wdd, Ydd, _ = accelerations(modal, a, W, Wd, Y, Yd)
        N = jnp.concatenate([Wdd + wa**2 * W, Ydd + wb**2 * (Y - modal.Yrest)])
        c, s = jnp.cos(w * t), jnp.sin(w * t)
        vb = aux[0]
        return jnp.concatenate(
            [-s / w * N, c * N, jnp.stack([a, vb, base_force(modal, a, Wdd, Ydd) * vb])]
        )

    W, Wd, Y, Yd, aux = split_state(modal, initial_state(modal))
    v0 = jnp.concatenate([W, Y - modal.Yrest, Wd, Yd, aux])
    return field, v0, lambda t, v: to_u(t, v)[2]


def main() -> None:
    args = script_parser(__doc__).parse_args()
    props = sj.Properties.paper_1970()
    pulse = sj.constant(20.0)
    rows = []
    for nb in (32, 16):
        opts = sj.SolveOptions(n_bending=nb)
        modal = assemble(props, opts.config)
        tunit, aunit = props.time_unit, props.accel_unit
        ts = opts.save_times() / tunit

        def solve(field, y0, rtol, solver):
            return dfx.diffeqsolve(
                dfx.ODETerm(field), solver, 0.0, ts[-1], None, y0, None,
                saveat=dfx.SaveAt(ts=ts),
                stepsize_controller=dfx.PIDController(rtol=rtol, atol=1e-12),
                max_steps=100_000,
            )  # fmt: skip

        plain = (
            lambda t, y, a: vector_field(t, y, (modal, pulse, tunit, aunit)),
            initial_state(modal),
        )
        na = opts.n_axial
        ref = jax.jit(lambda: solve(*plain, 1e-11, dfx.Dopri8()))()
        ref_y = ref.ys[:, 2 * na : 2 * na + nb]
        scale = float(jnp.max(jnp.abs(ref_y - modal.Yrest)))
        lfield, v0, back = lawson_system(modal, pulse, tunit, aunit)
        for rtol in (1e-6, 1e-8):
            for name, solver in (("Dopri8", dfx.Dopri8()), ("Tsit5", dfx.Tsit5())):
                for kind in ("plain", "lawson"):
                    if kind == "plain":
                        f = jax.jit(lambda s=solver, r=rtol: solve(*plain, r, s))
                        get = lambda sol: sol.ys[:, 2 * na : 2 * na + nb]  # noqa: E731
                    else:
                        f = jax.jit(lambda s=solver, r=rtol: solve(lfield, v0, r, s))
                        get = lambda sol: jax.vmap(back)(ts, sol.ys)  # noqa: E731
                    sec = timeit(f)
                    sol = f()
                    err = float(jnp.max(jnp.abs(get(sol) - ref_y))) / scale
                    steps = int(sol.stats["num_steps"])
                    rows.append(
                        dict(n_bending=nb, rtol=rtol, solver=name, system=kind, steps=steps,
                             ms=1e3 * sec, error=err)
                    )  # fmt: skip
                    print(
                        f"{nb:3d} bending  rtol {rtol:g}  {name:6s} {kind:6s} steps {steps:5d}"
                        f"  {1e3 * sec:7.1f} ms  error {err:.1e}"
                    )
    write_results(args.out, "lawson.json", dict(machine=machine(), rows=rows))


if __name__ == "__main__":
    main()
