"""spinejax benchmarks: the paper's 20 G, 40 ms case. Every speed is printed as a ratio to a
baseline measured in the same run, on the same machine.

    python benchmarks/bench.py [--quick] [--full-vmap] [--out benchmarks/results]

Batches of 1, 100 and 1,000 samples (--full-vmap adds 10,000); --quick shrinks the
per-core-device batch (a smoke run). The table in docs/performance.md is from one default
run. Writes results.json and accuracy_cost.png to --out.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import diffrax as dfx
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import spinejax as sj
from spinejax._misc import jsonable

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
from numpy_baseline import solve_numpy  # noqa: E402
from reference_fd import fd_solve  # noqa: E402  # pyright: ignore[reportMissingImports]


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        info = Path("/proc/cpuinfo").read_text().splitlines()
        name = [ln.split(":", 1)[1].strip() for ln in info if ln.startswith("model name")]
        mhz = [float(ln.split(":", 1)[1]) for ln in info if ln.startswith("cpu MHz")]
        if name:
            cpu = name[0]
            if "@" not in cpu and mhz:  # some VMs drop the clock from the model name
                cpu += f" @ {mhz[0] / 1000:.2f}GHz"
    except (OSError, ValueError):
        pass
    return f"{os.cpu_count()} cores, {cpu}, {jax.devices()[0].platform}"


def script_parser(doc: str) -> argparse.ArgumentParser:
    """The benchmark scripts' command line: the docstring as help, and --out."""
    ap = argparse.ArgumentParser(
        description=doc, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--out", default=str(HERE / "results"))
    return ap


def commit() -> str | None:
    """The commit the benchmark ran at (with "+changes" when the tree differs from it), for
    the tables docs/tables.py writes from the results; None outside a git checkout."""
    import subprocess

    def git(*args: str) -> str:
        return subprocess.run(
            ["git", *args], capture_output=True, text=True, check=True, cwd=Path(__file__).parent
        ).stdout.strip()

    try:
        rev = git("rev-parse", "--short", "HEAD")
        return rev + ("+changes" if git("status", "--porcelain", "--untracked-files=no") else "")
    except (OSError, subprocess.CalledProcessError):
        return None


def write_results(out, name: str, res: dict) -> None:
    """``res`` as JSON in ``out/name``, with the commit it ran at (``commit``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = {**res, "commit": res.get("commit", commit())}
    # arrays as lists, non-finite floats as null: as spinejax writes its own JSON
    (out / name).write_text(json.dumps(jsonable(res), indent=2) + "\n")
    print("wrote", out / name)


def timeit(fn, repeat=3, warm=True):
    if warm:
        jax.block_until_ready(fn())  # compile / warm caches
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        best = min(best, time.perf_counter() - t0)
    return best


def batch_of(props, n, key=0, shared=False):
    """E, lam_bar, Y0 scaled by U(0.8, 1.2), every other field batched too (what a Monte
    Carlo over all properties does); ``shared``: only E and Y0 vary and the rest stay
    scalar, so lam_bar and L (hence the quadrature matrices) are shared by the batch."""
    rng = np.random.default_rng(key)
    scale = rng.uniform(0.8, 1.2, size=(n, 3))
    if shared:
        return eqx.tree_at(
            lambda p: (p.E, p.Y0), props, (props.E * scale[:, 0], props.Y0 * scale[:, 2])
        )
    b = jax.tree_util.tree_map(lambda v: jnp.full((n,), v), props)
    b = eqx.tree_at(
        lambda p: (p.E, p.lam_bar, p.Y0),
        b,
        (props.E * scale[:, 0], props.lam_bar * scale[:, 1], props.Y0 * scale[:, 2]),
    )
    return b


_PER_CORE = """
import sys, time, jax, numpy as np
from jax.sharding import Mesh, PartitionSpec as P
import spinejax as sj
sys.path.insert(0, {here!r})
from bench import batch_of
p, pulse, n = sj.Properties.paper_1970(), sj.constant(20), {n}
mesh = Mesh(np.asarray(jax.devices()), ("s",))
b = batch_of(p, n, shared={shared})
step = {stepping!r}
f = jax.jit(jax.shard_map(
    lambda b: sj.simulate_batch(b, pulse, n_save=41, chunk=1, stepping=step).ok,
    mesh=mesh, in_specs=(jax.tree_util.tree_map(lambda v: P("s") if v.ndim else P(), b),),
    out_specs=P("s"), check_vma=False))
jax.block_until_ready(f(batch_of(p, 2 * len(jax.devices()), shared={shared})))  # compile small
f = f.lower(b).compile()
t0 = time.perf_counter(); jax.block_until_ready(f(b)); t = time.perf_counter() - t0
print(len(jax.devices()), n / t)
"""


def _per_core_devices(n, shared=False, stepping="per-sample"):
    """Throughput with one XLA CPU device per core (what `spinejax mc` sets up), in a fresh
    process since the device count is fixed when JAX starts; ``shared``: lam_bar and L
    shared by the batch, ``stepping`` as ``simulate_batch`` takes it."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    env = dict(os.environ, XLA_FLAGS=f"--xla_force_host_platform_device_count={cores}")
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            _PER_CORE.format(here=str(HERE), n=n, shared=shared, stepping=stepping),
        ],
        capture_output=True,
        text=True,
        check=True,
        env=env,
    )
    devices, rate = proc.stdout.split()[-2:]
    return dict(devices=int(devices), samples=n, samples_per_s=float(rate))


def main(argv=None):
    ap = script_parser(__doc__ or "")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--full-vmap",
        action="store_true",
        help="also time every batch path at batch 10,000 (~15 min more)",
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)  # the figure goes there too
    res: dict = {"machine": machine(), "jax": jax.__version__, "diffrax": dfx.__version__}
    print("machine:", res["machine"])
    p = sj.Properties.paper_1970()
    pulse = sj.constant(20)
    opts = sj.SolveOptions(n_save=401)  # the defaults: 32 axial / 32 bending modes, Dopri8
    NA, NB = opts.n_axial, opts.n_bending

    # --- 2. single-solve latency and compile time
    t0 = time.perf_counter()
    jax.block_until_ready(sj.simulate(p, pulse, options=opts).ok)
    first = time.perf_counter() - t0
    compiled = sj.compile_count()
    single = timeit(lambda: sj.simulate(p, pulse, options=opts).ok, repeat=5)
    assert sj.compile_count() == compiled, "the timed solves recompiled"
    res["single_solve_s"] = single
    res["compile_s"] = first - single
    steps = int(sj.simulate(p, pulse, options=opts).num_steps)
    res["steps"] = steps
    print(f"single solve {single * 1e3:.1f} ms ({steps} steps); compile {first - single:.1f} s")

    # --- 1. throughput over property samples
    # the rows are at batch 1,000; --full-vmap adds 10,000 for every path
    sizes = [1, 100, 1000] + ([10_000] if args.full_vmap else [])
    # throughput runs save 41 points: a (10,000 x 401)-point batch of every channel and state
    # would not fit this machine's memory (use chunks, as `spinejax mc` does)
    ob = opts.replace(n_save=41)
    thr = {k: {} for k in ("default", "vmap", "vmap_shared_lam", "shared", "shared_shared_lam")}
    for n in sizes:
        for label, shared, chunk, stepping in (
            # all fields batched (lam_bar varies): lax.map of single solves on a CPU
            ("default", False, "auto", "auto"),
            ("vmap", False, None, "per-sample"),
            ("vmap_shared_lam", True, None, "per-sample"),
            ("shared", False, None, "shared"),  # the batch as one system
            ("shared_shared_lam", True, None, "shared"),  # the 'auto' choice for such a batch
        ):
            b = batch_of(p, n, shared=shared)
            # compile ahead of time, so the big batch runs once, not twice
            run = (
                jax.jit(
                    lambda b, c=chunk, s=stepping: (
                        sj.simulate_batch(b, pulse, chunk=c, stepping=s, options=ob).ok
                    )
                )
                .lower(b)
                .compile()
            )
            t = timeit(lambda b=b, run=run: run(b), repeat=1 if n >= 1000 else 3, warm=n < 1000)
            thr[label][n] = n / t
        print(
            f"batch {n:>6}: {thr['default'][n]:8.1f} samples/s (default, "
            f"{thr['default'][n] * single:.2f} x single-solve rate); vmapped "
            f"{thr['vmap'].get(n, float('nan')):.1f}, vmapped with lam_bar, L shared "
            f"{thr['vmap_shared_lam'].get(n, float('nan')):.1f}; shared stepping "
            f"{thr['shared'].get(n, float('nan')):.1f}, with lam_bar, L shared "
            f"{thr['shared_shared_lam'].get(n, float('nan')):.1f}"
        )
    res["throughput_samples_per_s"] = thr
    res["throughput_per_core_devices"] = _per_core_devices(400 if args.quick else 2000)
    print(
        f"one XLA device per core ({res['throughput_per_core_devices']['devices']} devices, "
        f"lax.map per device): {res['throughput_per_core_devices']['samples_per_s']:.1f} "
        "samples/s"
    )
    best = max(res["throughput_per_core_devices"]["samples_per_s"], thr["default"][max(sizes)])
    # the same solve with Tsit5 (the default before dopri8): more, cheaper steps
    o5 = opts.replace(solver="tsit5")
    res["single_solve_tsit5_s"] = timeit(lambda: sj.simulate(p, pulse, options=o5).ok, repeat=5)
    res["steps_tsit5"] = int(sj.simulate(p, pulse, options=o5).num_steps)
    print(
        f"tsit5 single solve {res['single_solve_tsit5_s'] * 1e3:.1f} ms "
        f"({res['steps_tsit5']} steps)"
    )

    # --- 3. gradient and Jacobian cost
    def loss(E, lam, y0):
        r = sj.simulate(p.replace(E=E, lam_bar=lam, Y0=y0), pulse, options=opts)
        return jnp.mean((r.midspan_stress_total / 1e6) ** 2)

    def outputs(theta, adjoint=dfx.ForwardMode()):
        r = sj.simulate(
            p.replace(E=theta[0], lam_bar=theta[1], Y0=theta[2]),
            pulse,
            options=opts,
            adjoint=adjoint,
        )
        return jnp.stack([r.midspan_deflection, r.base_force, r.midspan_stress_total])

    th = jnp.stack([p.E, p.lam_bar, p.Y0])
    g = jax.jit(jax.grad(loss, argnums=(0, 1, 2)))
    jf = jax.jit(jax.jacfwd(outputs))
    # the library's Jacobian path: the sensitivity equations beside the state (the fits')
    jf_fs = jax.jit(jax.jacfwd(lambda t: outputs(t, sj.ForwardSensitivity())))
    fwd = jax.jit(lambda t: loss(t[0], t[1], t[2]))
    # best of 7: the ratios are of ~10-100 ms runs, which a busy 2-core machine perturbs
    t_fwd = timeit(lambda: fwd(th), repeat=7)
    t_grad = timeit(lambda: g(p.E, p.lam_bar, p.Y0), repeat=7)
    t_jac = timeit(lambda: jf(th), repeat=7)
    t_jac_fs = timeit(lambda: jf_fs(th), repeat=7)
    # more checkpoints: less recomputation in the reverse pass (memory ~ checkpoints x state)
    adj = dfx.RecursiveCheckpointAdjoint(checkpoints=4096)

    def loss_ck(E, lam, y0):
        r = sj.simulate(
            p.replace(E=E, lam_bar=lam, Y0=y0), pulse, options=opts, adjoint=adj, max_steps=4096
        )
        return jnp.mean((r.midspan_stress_total / 1e6) ** 2)

    g_ck = jax.jit(jax.grad(loss_ck, argnums=(0, 1, 2)))
    res["grad_checkpoints4096_over_forward"] = (
        timeit(lambda: g_ck(p.E, p.lam_bar, p.Y0), repeat=7) / t_fwd
    )
    res["grad_over_forward"] = t_grad / t_fwd
    res["jacobian3_over_forward"] = t_jac / t_fwd
    res["jacobian3_forward_sensitivity_over_forward"] = t_jac_fs / t_fwd
    print(
        f"grad of scalar loss: {t_grad / t_fwd:.2f} x forward "
        f"({res['grad_checkpoints4096_over_forward']:.2f} x with 4096 checkpoints); "
        "full Jacobian (3 params, "
        f"3x401 outputs, forward mode): {t_jac / t_fwd:.2f} x forward, "
        f"{t_jac_fs / t_fwd:.2f} x with ForwardSensitivity"
    )

    # --- 5. baselines: NumPy RHS under solve_ivp, and the FD reference at equal accuracy
    ref = sj.simulate(
        p, pulse, options=opts.replace(n_axial=64, n_bending=24, rtol=1e-11, atol=1e-13)
    )
    ref_defl = np.asarray(ref.midspan_deflection)
    pk = np.max(np.abs(ref_defl))
    ours = sj.simulate(p, pulse, options=opts)
    err_ours = float(np.max(np.abs(np.asarray(ours.midspan_deflection) - ref_defl)) / pk)
    base = {}
    for method in ("RK45", "DOP853"):
        t0 = time.perf_counter()
        d, nfev = solve_numpy(p, 20, 0.040, NA, NB, method=method, rtol=1e-8, atol=1e-10)
        t = time.perf_counter() - t0
        e = float(np.max(np.abs(d - ref_defl)) / pk)
        base[method] = dict(
            time_s=t,
            nfev=nfev,
            error=e,
            ratio_to_single=t / single,
            ratio_to_batched=t * best,
        )
        print(
            f"solve_ivp {method}: {t:.2f} s/sample (nfev {nfev}, err {e:.1e}); spinejax single "
            f"{t / single:.0f}x faster, best batched {t * best:.0f}x faster per sample"
        )
    T, L, lam, Y0 = (float(v) for v in (p.time_unit, p.L_nd, p.lam_nd, p.Y0_nd))
    a = 20 * sj.G0 / float(p.accel_unit)
    ts = np.linspace(0, 0.040, 401) / T
    for n_cells in (32, 64, 128):
        t0 = time.perf_counter()
        fd = fd_solve(L, lam, Y0, a, ts, n_cells=n_cells, rtol=1e-8, atol=1e-10)
        t = time.perf_counter() - t0
        e = float(np.max(np.abs((fd["midspan_deflection"] - Y0) * float(p.r) - ref_defl)) / pk)
        base[f"fd_{n_cells}"] = dict(time_s=t, error=e, ratio_to_single=t / single)
        print(
            f"FD reference N={n_cells}: {t:.2f} s, deflection error {e:.1e} (spinejax "
            f"default {err_ours:.1e} in {single * 1e3:.0f} ms)"
        )
    res["baselines"] = base
    res["spinejax_default_error"] = err_ours

    # --- 6. accuracy against cost
    rows = []
    stress_ref = np.asarray(ref.midspan_stress_total)
    for na, nb in ((8, 4), (16, 8), (24, 12), (32, 16), (48, 20)):
        for rtol in (1e-5, 1e-6, 1e-8):
            o_nr = opts.replace(n_axial=na, n_bending=nb, rtol=rtol, atol=rtol * 1e-2)
            t = timeit(lambda o_nr=o_nr: sj.simulate(p, pulse, options=o_nr).ok, repeat=2)
            r = sj.simulate(p, pulse, options=o_nr)
            ed = float(np.max(np.abs(np.asarray(r.midspan_deflection) - ref_defl)) / pk)
            es = float(
                np.max(np.abs(np.asarray(r.midspan_stress_total) - stress_ref)) / np.max(stress_ref)
            )
            rows.append(
                dict(
                    n_axial=na, n_bending=nb, rtol=rtol, time_s=t, err_deflection=ed, err_stress=es
                )
            )
    res["accuracy_cost"] = rows
    _figure(rows, out / "accuracy_cost.png")

    # --- 7. float32 against float64
    p32 = jax.tree_util.tree_map(lambda v: v.astype(jnp.float32), p)
    pulse32 = sj.Constant(amplitude=jnp.float32(20 * sj.G0))
    ts32 = jnp.linspace(0, 0.040, 401, dtype=jnp.float32)
    o32 = sj.SolveOptions(n_axial=NA, n_bending=NB, rtol=1e-5, atol=1e-7)
    n = 100
    b64, b32 = (
        batch_of(p, n),
        jax.tree_util.tree_map(lambda v: v.astype(jnp.float32), batch_of(p, n)),
    )
    t64 = timeit(lambda: sj.simulate_batch(b64, pulse, options=o32, ts=np.asarray(ts32, float)).ok)
    t32 = timeit(lambda: sj.simulate_batch(b32, pulse32, options=o32, ts=ts32).ok)
    r32 = sj.simulate(p32, pulse32, options=o32, ts=ts32)
    e32 = float(
        np.max(np.abs(np.asarray(r32.midspan_stress_total, float) - stress_ref))
        / np.max(stress_ref)
    )
    res["float32"] = dict(speedup_vs_float64=t64 / t32, stress_error=e32, rtol=1e-5)
    print(
        f"float32 (rtol 1e-5): {t64 / t32:.2f}x float64 throughput at batch {n}, stress error "
        f"{e32:.1e} of peak"
    )

    # --- 4. cold start of the CLI, with and without the persistent compilation cache
    cache = tempfile.mkdtemp(prefix="spinejax-cache-")
    cold = {}
    for label, env in (
        ("no_cache", {"SPINEJAX_NO_CACHE": "1"}),
        ("cache_fill", {"SPINEJAX_CACHE_DIR": cache}),
        ("warm_cache", {"SPINEJAX_CACHE_DIR": cache}),
    ):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            subprocess.run(
                # the console script's launcher: it sets the CLI's environment first
                [sys.executable, "-m", "spinejax_cli", "simulate", "--out", str(Path(d) / "o")],
                check=True,
                capture_output=True,
                env=dict(os.environ, **env),
            )
            cold[label] = time.perf_counter() - t0
    res["cli_cold_start_s"] = cold
    # --- 8. the synthetic drop campaign end to end (multistart LM, covariance, profiles)
    fcache = tempfile.mkdtemp(prefix="spinejax-fitcache-")
    fits = {}
    for label in ("cold_cache", "warm_cache"):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "spinejax_cli",
                    "fit",
                    str(HERE.parent / "fit" / "synthetic_drop.toml"),
                    "--out",
                    str(Path(d) / "o"),
                ],
                check=True,
                capture_output=True,
                env=dict(os.environ, SPINEJAX_CACHE_DIR=fcache),
            )
            fits[label] = time.perf_counter() - t0
        print(f"spinejax fit fit/synthetic_drop.toml ({label}): {fits[label]:.1f} s")
    res["fit_synthetic_drop_s"] = fits
    print(
        f"spinejax simulate end to end: {cold['no_cache']:.1f} s without cache, "
        f"{cold['warm_cache']:.1f} s with a warm compilation cache"
    )
    write_results(out, "results.json", res)


def _figure(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for key, a in (("err_deflection", ax[0]), ("err_stress", ax[1])):
        for rtol, mk in ((1e-5, "s"), (1e-6, "o"), (1e-8, "^")):
            rr = [r for r in rows if r["rtol"] == rtol]
            a.loglog(
                [r["time_s"] * 1e3 for r in rr],
                [max(r[key], 1e-12) for r in rr],
                mk + "-",
                label=f"rtol {rtol:g}",
            )
            for r in rr:
                a.annotate(
                    f"{r['n_axial']}/{r['n_bending']}",
                    (r["time_s"] * 1e3, max(r[key], 1e-12)),
                    fontsize=6,
                )
        a.set_xlabel("time per solve [ms]")
        a.set_ylabel("max error / peak")
        a.set_title(key.replace("err_", "") + " vs converged (64/24, rtol 1e-11)")
        a.legend(fontsize=7)
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    main()
