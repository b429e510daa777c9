"""Tsit5 against Dopri8 (the default) on the cases a user runs: time, steps and error against a
rtol 1e-12 Dopri8 solve, and the cost of a reverse-mode gradient. The evidence behind the
default solver.

    python benchmarks/solvers.py [--out benchmarks/results]

Writes solvers.json to --out.
"""

from __future__ import annotations

import sys
from pathlib import Path

import jax
import jax.numpy as jnp

import spinejax as sj

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench import machine, script_parser, timeit, write_results  # noqa: E402

SOLVERS = ("tsit5", "dopri8")


def _err(a, b):
    return float(jnp.max(jnp.abs(a - b)) / jnp.max(jnp.abs(b)))


def accuracy_and_time(p):
    pinned, clamped = sj.SolveOptions(), sj.SolveOptions(supports="clamped")
    cases = {
        "20G pinned": (sj.constant(20), pinned),
        "10G pinned": (sj.constant(10), pinned),
        "20G clamped": (sj.constant(20), clamped),
        "half-sine 20G 10ms": (sj.half_sine(20, "10 ms"), pinned),
    }
    rows = []
    for name, (pulse, base) in cases.items():
        ref = sj.simulate(p, pulse, options=base, solver="dopri8", rtol=1e-12, atol=1e-14)
        for rtol in (1e-6, 1e-8, 1e-10):
            for s in SOLVERS:
                o = base.replace(solver=s, rtol=rtol, atol=rtol * 1e-2)
                r = sj.simulate(p, pulse, options=o)
                t = timeit(lambda o=o: sj.simulate(p, pulse, options=o).ok, repeat=5)
                rows.append(
                    dict(
                        case=name,
                        rtol=rtol,
                        solver=s,
                        time_s=t,
                        steps=int(r.num_steps),
                        err_deflection=_err(r.midspan_deflection, ref.midspan_deflection),
                        err_stress=_err(r.midspan_stress_total, ref.midspan_stress_total),
                    )
                )
                print(
                    f"{name:18s} rtol {rtol:g} {s:6s} {t * 1e3:6.1f} ms {rows[-1]['steps']:5d} "
                    f"steps, deflection {rows[-1]['err_deflection']:.1e}, stress "
                    f"{rows[-1]['err_stress']:.1e}"
                )
    return rows


def gradient_cost(p):
    pulse = sj.constant(20)
    out = {}
    for s in SOLVERS:

        def loss(E, lam, y0, s=s):
            r = sj.simulate(p.replace(E=E, lam_bar=lam, Y0=y0), pulse, solver=s)
            return jnp.mean((r.midspan_stress_total / 1e6) ** 2)

        g = jax.jit(jax.grad(loss, argnums=(0, 1, 2)))
        f = jax.jit(loss)
        out[s] = dict(
            forward_s=timeit(lambda f=f: f(p.E, p.lam_bar, p.Y0), repeat=7),
            grad_s=timeit(lambda g=g: g(p.E, p.lam_bar, p.Y0), repeat=7),
        )
        print(
            f"{s}: forward {out[s]['forward_s'] * 1e3:.1f} ms, gradient "
            f"{out[s]['grad_s'] * 1e3:.1f} ms"
        )
    return out


def main(argv=None):
    args = script_parser(__doc__ or "").parse_args(argv)
    p = sj.Properties.paper_1970()
    res = {
        "machine": machine(),
        "accuracy_time": accuracy_and_time(p),
        "gradient": gradient_cost(p),
    }
    rows = res["accuracy_time"]
    pairs = [
        (a, b)
        for a in rows
        for b in rows
        if a["solver"] == "tsit5"
        and b["solver"] == "dopri8"
        and (a["case"], a["rtol"]) == (b["case"], b["rtol"])
    ]
    speed = [a["time_s"] / b["time_s"] for a, b in pairs]
    acc = [a[k] / b[k] for a, b in pairs for k in ("err_deflection", "err_stress")]
    res["summary"] = dict(
        speedup_min=min(speed),
        speedup_max=max(speed),
        accuracy_gain_min=min(acc),
        accuracy_gain_max=max(acc),
    )
    print(
        "dopri8 vs tsit5: speed-up {speedup_min:.2f}-{speedup_max:.2f}x, error ratio "
        "{accuracy_gain_min:.1f}-{accuracy_gain_max:.0f}x".format(**res["summary"])
    )
    write_results(args.out, "solvers.json", res)


if __name__ == "__main__":
    main()
