"""Monte Carlo throughput at the accuracy it needs (issue 27), against scipy in the same run.

    python benchmarks/mc_throughput.py [--quick] [--sizes N ...] [--out benchmarks/results]

On a GPU (``device`` lent): ``--sizes 10000 100000`` runs batches of 10^4 and 10^5 in one
command; the engine vmaps the whole batch there (one solve per sample at a time only on CPUs).

The spec ``uq/paper_20g.toml`` (E, A, r, L, Y0, M, lam_bar all varying: every sample its
own axial modes), 20 G for 40 ms, 41 saved times, evaluated by ``spinejax mc``'s engine with
one XLA device per core (what the CLI sets up), for batches of 128 and 1,024 samples, at
``accuracy`` = 3e-3, ``MC_ACCURACY`` (1e-3) and at the converged defaults (32/32 modes, rtol
1e-8), each sample its own steps (``stepping = "per-sample"``, the default) and, at the
two accuracies, packs of ``SHARED_PACK`` samples as one system (``stepping = "shared"``,
with the largest relative difference of its peaks from the per-sample ones). Each batch is
compiled ahead and timed three times (the best kept; once with --quick); the baseline is
scipy's DOP853 on the default 32/32 ODE with a NumPy right-hand side
(``numpy_baseline.py``, what a user would otherwise write), timed on 3 samples in the same
run. Writes mc_throughput.json to --out.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

_CHILD = """
import sys, time, json
import numpy as np, jax
import spinejax as sj
from spinejax._uq.engine import Engine, evaluate_samples
spec = sj.load_spec({spec!r})
out = []
peaks = {{}}
for label, kw in {settings!r}:
    s = spec.replace_model(n_save=41, **kw)
    engine = Engine(s.model)
    for n in {sizes!r}:
        x = s.transform(s.sample_unit(n, seed=1))
        evaluate_samples(s, x[: len(jax.devices())], engine=engine, pad_to=n)  # compile
        dts = []
        for _ in range({repeats}):
            t0 = time.perf_counter()
            res = evaluate_samples(s, x, engine=engine, pad_to=n)
            dts.append(time.perf_counter() - t0)
        o = s.options
        pk = np.asarray(res["peak_max_stress"])
        key = (o.accuracy, n)
        row = dict(settings=label, stepping=s.model.stepping, samples=n,
                   samples_per_s=n / min(dts), n_axial=o.n_axial, n_bending=o.n_bending,
                   rtol=float(o.rtol), n_tail=o.n_tail, ok=int(np.sum(res["ok"])),
                   mean_steps=float(np.mean(res["num_steps"])))
        if s.model.stepping == "per-sample":
            peaks[key] = pk
        elif key in peaks:  # shared: how far its peaks are from the per-sample ones
            ref = peaks[key]
            row["max_rel_diff_vs_per_sample"] = float(np.max(np.abs(pk - ref) / np.abs(ref)))
        out.append(row)
print(json.dumps(out))
"""


def main(argv=None):
    sys.path.insert(0, str(HERE))
    from bench import machine, script_parser, write_results

    ap = script_parser(__doc__ or "")
    ap.add_argument("--quick", action="store_true", help="batches of 16 (a smoke run)")
    ap.add_argument(
        "--sizes",
        type=int,
        nargs="+",
        default=[128, 1024],
        metavar="N",
        help="batch sizes (default: 128 1024; on a GPU e.g. 10000 100000)",
    )
    args = ap.parse_args(argv)
    import json

    import numpy as np
    from numpy_baseline import numpy_system
    from scipy.integrate import solve_ivp

    import spinejax as sj

    # the baseline: DOP853 on the default 32/32 ODE, 3 samples of the spec's spread
    p = sj.Properties.paper_1970()
    times = []
    for scale in (0.9, 1.0, 1.1):
        q = p.replace(E=np.asarray(p.E * scale))
        rhs, s0, _ = numpy_system(q, 32, 32)
        a = 20 * sj.G0 / float(q.accel_unit)
        t_end = 0.040 / float(q.time_unit)
        t0 = time.perf_counter()
        solve_ivp(
            rhs,
            (0, t_end),
            s0,
            method="DOP853",
            rtol=1e-8,
            atol=1e-10,
            args=(a,),
            t_eval=np.linspace(0, t_end, 41),
        )
        times.append(time.perf_counter() - t0)
    scipy_s = float(np.median(times))
    print(f"scipy DOP853, 32/32 ODE: {scipy_s:.3f} s a sample")

    mc = sj.MC_ACCURACY
    settings = [
        ("accuracy=3e-3", {"accuracy": 3e-3}),
        ("accuracy=3e-3, shared", {"accuracy": 3e-3, "stepping": "shared"}),
        (f"accuracy={mc:g} (MC default)", {"accuracy": mc}),
        (f"accuracy={mc:g}, shared", {"accuracy": mc, "stepping": "shared"}),
        ("converged defaults", {"accuracy": None}),
    ]
    sizes = [16] if args.quick else args.sizes
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    env = dict(os.environ, XLA_FLAGS=f"--xla_force_host_platform_device_count={cores}")
    code = _CHILD.format(
        spec=str(ROOT / "uq" / "paper_20g.toml"),
        settings=settings,
        sizes=sizes,
        repeats=1 if args.quick else 3,
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
    )
    rows = json.loads(proc.stdout.strip().splitlines()[-1])
    for r in rows:
        r["vs_scipy"] = r["samples_per_s"] * scipy_s
        print(
            f"{r['settings']:28s} B={r['samples']:5d}: {r['samples_per_s']:7.1f} samples/s "
            f"({r['n_axial']}/{r['n_bending']}, rtol {r['rtol']:.0e}, tail {r['n_tail']}, "
            f"{r['mean_steps']:.0f} steps), {r['vs_scipy']:.1f}x scipy DOP853"
            + (
                f"; peaks within {r['max_rel_diff_vs_per_sample']:.1e} of per-sample"
                if "max_rel_diff_vs_per_sample" in r
                else ""
            )
        )
    write_results(
        args.out,
        "mc_throughput_quick.json" if args.quick else "mc_throughput.json",
        dict(machine=machine(), devices=cores, scipy_dop853_s=scipy_s, rows=rows),
    )


if __name__ == "__main__":
    main()
