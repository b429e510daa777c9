"""Where the time of a solve goes (the profile behind docs/performance.md's "what bounds it").

    python benchmarks/profile_solve.py [--trace] [--out benchmarks/results]

Measures, on the paper's 20 G, 40 ms case at the defaults (32 axial / 32 bending, rtol 1e-8):
  1. the right-hand side alone: one evaluation, and per sample under vmap with the axial
     quadrature matrix per sample (lam_bar varies) or shared (lam_bar fixed);
  2. diffrax's own cost per step: the same loop (Dopri8, PID, same state size, 41 saves) on a
     trivial linear right-hand side, state as one flat array or as five arrays, single and
     vmapped;
  3. the split of a single solve: the bare diffeqsolve vs assembly and output recovery;
  4. accepted steps against rtol and the number of bending modes (where the step is set by
     stability on the stiffest bending mode rather than by accuracy);
  5. what bounds the derivatives: the right-hand side's tangent (jvp) and cotangent (vjp) per
     direction against one evaluation, and the Jacobian of the saved states with respect to
     (E, lam_bar, Y0) by diffrax.ForwardMode against a hand-built forward-sensitivity ODE
     (state and three tangents in one diffeqsolve, error control on the state only) that
     shares one step sequence and loop among the four: if the loop were the bound, that
     variant would be much cheaper;
  6. with --trace: the XLA ops that take the time in a vmapped solve (jax.profiler).
Writes profile.json to --out.
"""

from __future__ import annotations

import collections
import gzip
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import diffrax as dfx
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

import spinejax as sj
from spinejax import assemble

# The model's right-hand side and rest state are internals on purpose: this profile times
# them alone and runs diffeqsolve on them without simulate's assembly and output recovery.
from spinejax._model.dynamics import initial_state, vector_field

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench import batch_of, machine, script_parser, timeit, write_results  # noqa: E402

# simulate's defaults (32 axial / 32 bending modes, Dopri8, rtol 1e-8): the bare solves below
# use the same discretisation, solver, tolerances and step limit.
DEFAULTS = sj.SolveOptions()


def _rhs_loop(args, n=100):
    def loop(y):
        return jax.lax.fori_loop(0, n, lambda i, y: y + 1e-12 * vector_field(0.1, y, args), y)

    return loop


def rhs_cost(p, pulse):
    cfg = DEFAULTS.config
    out = {}
    m = assemble(p, cfg)
    y = initial_state(m) + 1e-4
    args = (m, pulse, p.time_unit, p.accel_unit)
    f = jax.jit(_rhs_loop(args))
    out["single_us"] = timeit(lambda: f(y), repeat=10) / 100 * 1e6
    for B in (100, 1000):
        yb = jnp.tile(y, (B, 1))
        for shared in (False, True):
            b = batch_of(p, B, shared=shared)

            def one(q, y):
                mq = assemble(q, cfg)
                return _rhs_loop((mq, pulse, q.time_unit, q.accel_unit))(y)

            axes = jax.tree_util.tree_map(lambda v: 0 if jnp.ndim(v) == 1 else None, b)
            g = jax.jit(jax.vmap(one, in_axes=(axes, 0)))
            t = timeit(lambda g=g, b=b: g(b, yb), repeat=5) / 100 / B * 1e6
            out[f"batch{B}_{'shared' if shared else 'per_sample'}_us_per_sample"] = t
    return out


def solver_overhead(n_state=131, n_steps_T=20.0):
    """Per-step cost of diffrax's loop with a right-hand side that costs nothing."""
    w = jnp.linspace(0.1, 8.66, n_state // 2)
    n = w.shape[0]

    def vf_flat(t, y, a):
        return jnp.concatenate([y[n:], -(a**2) * y[:n]])

    def vf_tuple(t, y, a):
        q1, q2, v1, v2, aux = y
        h = n // 2
        return (v1, v2, -(a[:h] ** 2) * q1, -(a[h:] ** 2) * q2, aux * 0)

    def solve(s, flat):
        h = n // 2
        y0 = (
            jnp.concatenate([jnp.full(n, 1e-3), jnp.zeros(n)])
            if flat
            else (
                jnp.full(h, 1e-3),
                jnp.full(n - h, 1e-3),
                jnp.zeros(h),
                jnp.zeros(n - h),
                jnp.zeros(3),
            )
        )
        ctrl = dfx.ClipStepSizeController(
            dfx.PIDController(rtol=1e-8, atol=1e-10), jump_ts=jnp.array([0.0])
        )
        sol = dfx.diffeqsolve(
            dfx.ODETerm(vf_flat if flat else vf_tuple),
            dfx.Dopri8(),
            0.0,
            n_steps_T,
            None,
            y0,
            args=w * s,
            saveat=dfx.SaveAt(ts=jnp.linspace(0, n_steps_T, 41)),
            stepsize_controller=ctrl,
            max_steps=100_000,
            throw=False,
        )
        return sol.stats["num_steps"]

    out = {}
    for B in (1, 100, 1000):
        s = jnp.asarray(np.random.default_rng(0).uniform(0.9, 1.1, B))
        for flat in (True, False):
            f = jax.jit(jax.vmap(lambda s, flat=flat: solve(s, flat)))
            t = timeit(lambda f=f: f(s), repeat=2)
            steps = int(f(s).max())
            out[f"batch{B}_{'flat' if flat else 'five_arrays'}_us_per_sample_step"] = (
                t / B / steps * 1e6
            )
    return out


def _theta_args(p, pulse, ts, theta):
    q = p.replace(E=theta[0], lam_bar=theta[1], Y0=theta[2])
    return (assemble(q, DEFAULTS.config), pulse, q.time_unit, q.accel_unit), ts / q.time_unit


def _bare_solve(y0, args, ts_nd, rhs, norm, adjoint=None):
    ctrl = dfx.ClipStepSizeController(
        dfx.PIDController(rtol=DEFAULTS.rtol, atol=DEFAULTS.atol, norm=norm), jump_ts=jnp.zeros(1)
    )
    return dfx.diffeqsolve(
        dfx.ODETerm(rhs),
        DEFAULTS.diffrax_solver,
        0.0,
        ts_nd[-1],
        None,
        y0,
        args=args,
        saveat=dfx.SaveAt(ts=ts_nd),
        stepsize_controller=ctrl,
        max_steps=DEFAULTS.max_steps,
        throw=False,
        adjoint=adjoint or DEFAULTS.diffrax_adjoint,
    )


def split_single(p, pulse):
    cfg = DEFAULTS.config

    def bare(q):
        m = assemble(q, cfg)
        ts_nd = jnp.linspace(0, 0.04 / q.time_unit, 401)
        args = (m, pulse, q.time_unit, q.accel_unit)
        return _bare_solve(initial_state(m), args, ts_nd, vector_field, optx.rms_norm).ys

    f = jax.jit(bare)
    t_bare = timeit(lambda: f(p), repeat=7)
    t_full = timeit(lambda: sj.simulate(p, pulse).ok, repeat=7)
    t_notail = timeit(lambda: sj.simulate(p, pulse, n_tail=0).ok, repeat=7)
    return dict(diffeqsolve_s=t_bare, simulate_s=t_full, simulate_no_tail_s=t_notail)


def step_counts(p, pulse):
    rows = []
    for nb in (8, 16, 24, 32):
        omega = float(assemble(p, DEFAULTS.replace(n_bending=nb).config).omega_b.max())
        for rtol in (1e-6, 1e-8):
            r = sj.simulate(p, pulse, n_bending=nb, rtol=rtol, atol=rtol * 1e-2, n_save=41)
            rows.append(dict(n_bending=nb, rtol=rtol, steps=int(r.num_steps), omega_max_nd=omega))
    T = 0.040 / float(p.time_unit)
    for r in rows:
        # radians the stiffest bending mode turns through in 40 ms: an explicit method's
        # steps must grow with it once stability, not accuracy, sets the step
        r["stiffest_mode_radians"] = T * r["omega_max_nd"]
    return rows


def _moving(args, tans):
    """Filter spec of the solver arguments ``args`` that move with theta (``tans``: their
    tangents, one per direction, concrete). The others (the property-independent bending
    matrix, the quadrature weights, L, and for E every modal matrix) have a zero tangent in
    every direction; passed as dense zeros they would be multiplied out like any other
    array, which jax.jacfwd's symbolic zeros avoid."""
    return jax.tree_util.tree_map(
        lambda a, *t: bool(eqx.is_inexact_array(a) and any(bool(jnp.any(x != 0)) for x in t)),
        args,
        *tans,
    )


def _sensitivity_jacobian(p, pulse, ts, theta, moving):
    """Saved states and their Jacobian in theta from one augmented solve: y' = f(y, theta),
    S_i' = f_y S_i + f_theta e_i, each tangent its own jvp (unrolled; XLA merges the
    repeated primal), error control on y alone so the steps are the forward solve's.
    ``moving``: ``_moving(...)``, so that only arguments with a tangent carry one."""
    k = theta.shape[0]
    (args, ts_nd), lin = jax.linearize(lambda t: _theta_args(p, pulse, ts, t), theta)
    dirs = [lin(e) for e in jnp.eye(k, dtype=theta.dtype)]
    dyn, stat = eqx.partition(args, moving)
    ddyn = [eqx.filter(d[0], moving) for d in dirs]

    def y0_of(d):
        return initial_state(eqx.combine(d, stat)[0])

    S0 = [jax.jvp(y0_of, (dyn,), (dd,))[1] for dd in ddyn]

    def aug(t, z, a):
        (y, S), (d, dd) = z, a

        def f(yy, ddd):
            return vector_field(t, yy, eqx.combine(ddd, stat))

        outs = [jax.jvp(f, (y, d), (S[i], dd[i])) for i in range(k)]
        return outs[0][0], [o[1] for o in outs]

    sol = _bare_solve((y0_of(dyn), S0), (dyn, ddyn), ts_nd, aug, lambda e: optx.rms_norm(e[0]))
    ys, Ss = sol.ys  # pyright: ignore[reportGeneralTypeIssues]  (saved: SaveAt(ts=...))
    # the save times are t / (r/c) and move with E: add f(t_i) d t_i
    fs = jax.vmap(lambda t, y: vector_field(t, y, args))(ts_nd, ys)
    return ys, jnp.stack([Ss[i] + fs * dirs[i][1][:, None] for i in range(k)], -1)


def derivative_costs(p, pulse):
    """Costs of the tangent and cotangent of the right-hand side, and of the Jacobian of the
    saved states by two forward-mode routes, as ratios to the primal."""
    out = {}
    theta = jnp.stack([p.E, p.lam_bar, p.Y0])
    ts = jnp.linspace(0.0, 0.040, 401)
    (args, _), lin = jax.linearize(lambda t: _theta_args(p, pulse, ts, t), theta)
    tans = [lin(e)[0] for e in jnp.eye(3, dtype=theta.dtype)]
    moving = _moving(args, tans)
    dyn, stat = eqx.partition(args, moving)
    dd = [eqx.filter(t, moving) for t in tans]
    flags = jax.tree_util.tree_leaves(moving)
    out["solver_args_with_a_tangent"] = f"{sum(flags)} of {len(flags)}"
    y = initial_state(args[0]) + 1e-4
    S = [y * (1 + 0.1 * i) for i in range(3)]
    n = 100

    def f(yy, d):
        return vector_field(0.1, yy, eqx.combine(d, stat))

    def loop(body, init):
        g = jax.jit(lambda z: jax.lax.fori_loop(0, n, lambda i, z: body(z), z))
        return timeit(lambda: g(init), repeat=10) / n * 1e6

    t1 = loop(lambda z: z + 1e-12 * f(z, dyn), y)

    def jvp1(z):  # the lam_bar direction: it moves every axial modal matrix
        a, b = jax.jvp(f, (z[0], dyn), (z[1], dd[1]))
        return z[0] + 1e-12 * a, z[1] + 1e-12 * b

    def jvp3_vmap(z):
        a, b = jax.vmap(lambda s, q: jax.jvp(f, (z[0], dyn), (s, q)), out_axes=(None, 0))(
            z[1], jax.tree_util.tree_map(lambda *x: jnp.stack(x), *dd)
        )
        return z[0] + 1e-12 * a, z[1] + 1e-12 * b

    def jvp3_unrolled(z):
        outs = [jax.jvp(f, (z[0], dyn), (z[1][i], dd[i])) for i in range(3)]
        return z[0] + 1e-12 * outs[0][0], [s + 1e-12 * o[1] for s, o in zip(z[1], outs)]

    def vjp1(z):
        a, back = jax.vjp(f, z[0], dyn)
        gy, _ = back(z[1])
        return z[0] + 1e-12 * a, z[1] + 1e-12 * gy

    out["rhs_us"] = t1
    out["rhs_jvp1_over_rhs"] = loop(jvp1, (y, S[0])) / t1
    out["rhs_jvp3_vmapped_over_rhs"] = loop(jvp3_vmap, (y, jnp.stack(S))) / t1
    out["rhs_jvp3_unrolled_over_rhs"] = loop(jvp3_unrolled, (y, S)) / t1
    out["rhs_vjp1_over_rhs"] = loop(vjp1, (y, S[0])) / t1

    def fwd(th):
        a, ts_nd = _theta_args(p, pulse, ts, th)
        return _bare_solve(initial_state(a[0]), a, ts_nd, vector_field, optx.rms_norm).ys

    def fwd_fm(th):
        a, ts_nd = _theta_args(p, pulse, ts, th)
        return _bare_solve(
            initial_state(a[0]), a, ts_nd, vector_field, optx.rms_norm, dfx.ForwardMode()
        ).ys

    g = jax.jit(fwd)
    t_fwd = timeit(lambda: g(theta), repeat=5)
    jf = jax.jit(jax.jacfwd(fwd_fm))
    js = jax.jit(lambda th: _sensitivity_jacobian(p, pulse, ts, th, moving))
    out["solve_s"] = t_fwd
    out["jacfwd_forwardmode_over_solve"] = timeit(lambda: jf(theta), repeat=5) / t_fwd
    out["sensitivity_ode_over_solve"] = timeit(lambda: js(theta), repeat=5) / t_fwd
    a, b = jf(theta), js(theta)[1]
    scale = jnp.max(jnp.abs(a), axis=(0, 1))
    out["sensitivity_ode_vs_forwardmode_max_rel_diff"] = float(
        jnp.max(jnp.max(jnp.abs(a - b), axis=(0, 1)) / scale)
    )
    return out


def xla_trace(p, pulse, B=100):
    b = batch_of(p, B)
    run = jax.jit(lambda b: sj.simulate_batch(b, pulse, n_save=41, chunk=None).ok).lower(b)
    run = run.compile()
    jax.block_until_ready(run(b))
    with tempfile.TemporaryDirectory() as d:
        jax.profiler.start_trace(d)
        jax.block_until_ready(run(b))
        jax.profiler.stop_trace()
        (path,) = Path(d).rglob("*.trace.json.gz")
        events = json.load(gzip.open(path))["traceEvents"]
    tot, cnt = collections.Counter(), collections.Counter()
    for e in events:
        if e.get("ph") == "X" and not e["name"].startswith(("$", "Thunk", "Pjit", "Common")):
            tot[e["name"]] += e["dur"]
            cnt[e["name"]] += 1
    return [dict(op=k, ms=v / 1e3, calls=cnt[k]) for k, v in tot.most_common(15)]


def main(argv=None):
    ap = script_parser(__doc__ or "")
    ap.add_argument("--trace", action="store_true")
    args = ap.parse_args(argv)
    p = sj.Properties.paper_1970()
    pulse = sj.constant(20)
    res: dict[str, Any] = {"machine": machine()}
    print("machine:", res["machine"])
    res["rhs"] = rhs_cost(p, pulse)
    print("right-hand side [us]:", {k: round(v, 2) for k, v in res["rhs"].items()})
    res["solver_overhead"] = solver_overhead()
    print(
        "diffrax loop, trivial RHS [us per sample-step]:",
        {k: round(v, 2) for k, v in res["solver_overhead"].items()},
    )
    res["split"] = split_single(p, pulse)
    print("single solve [ms]:", {k: round(v * 1e3, 1) for k, v in res["split"].items()})
    res["steps"] = step_counts(p, pulse)
    for r in res["steps"]:
        print(
            f"  n_bending {r['n_bending']:>2} rtol {r['rtol']:g}: {r['steps']} steps "
            f"(stiffest mode turns {r['stiffest_mode_radians']:.0f} rad in 40 ms)"
        )
    res["derivatives"] = derivative_costs(p, pulse)
    print(
        "derivatives:",
        {k: v if isinstance(v, str) else float(f"{v:.3g}") for k, v in res["derivatives"].items()},
    )
    if args.trace:
        res["xla_ops_vmapped_batch100"] = xla_trace(p, pulse)
        for r in res["xla_ops_vmapped_batch100"]:
            print(f"  {r['ms']:8.1f} ms {r['calls']:6d}  {r['op']}")
    write_results(args.out, "profile.json", res)


if __name__ == "__main__":
    main()
