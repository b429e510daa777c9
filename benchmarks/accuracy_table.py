"""Regenerate the accuracy table behind ``SolveOptions(accuracy=...)``.

    python benchmarks/accuracy_table.py [--quick] [--out benchmarks/results]
                                        [--table spinejax/accuracy_table.json]

For each candidate discretisation (axial and bending mode counts, closed-form tail modes,
relative tolerance; Dopri8, atol = rtol / 100) it measures, on a training set of cases, the
largest error of the peaks of the three headline channels (the column's maximum fibre stress
``max_stress``, the base force ``base_force`` and the mid-span deflection
``midspan_deflection``), as a fraction of the peak:

    err = max over cases, channels of  | max_t |c(t)| - max_t |c_ref(t)| | / max_t |c_ref(t)|,

against a reference finer than spinejax's converged defaults (64 axial / 48 bending modes,
rtol 1e-10). The peaks are what a Monte Carlo, a sensitivity study and a failure criterion
read. The error of the whole time history, max_t |c - c_ref| / max_t |c_ref|, is recorded
too but not used: under a step the base force jumps at every wave front, and a modal series
rings at a jump (Gibbs), so that error does not converge in the mode count (1.5e-3 of peak on
the paper's 20 G step at 48 axial modes against 64/48, measured).

The cost of a candidate is its warm single-solve time on the paper's 20 G case (best of 10),
measured in this run. For each accuracy level the table keeps the cheapest candidate whose
training error is at most half the level (the factor 2 is the margin for cases the table was
not built from: ``tests/test_accuracy.py`` checks held-out cases against the level itself).

The training set: the paper's 20 G step, and cases drawn (seeded) over a spread wider than
the shipped Monte Carlo specs (uq/*.toml): E x [0.4, 2.5], A x [0.7, 1.3], r x [0.8, 1.2],
L x [0.9, 1.1], Y0 x [0.5, 1.25] (an initial slope under 0.5 rad), lam_bar in [0.15, 0.6],
damping ratios in [0, 0.25]; under a step of 10-25 G, a half-sine of 10-25 G and 10-120 ms,
or a trapezoid. Writes the table (``--table``) and the full error grid
(``accuracy_table.json`` in ``--out``).
"""

from __future__ import annotations

import itertools
import json
import sys
import time
from pathlib import Path

import jax
import numpy as np

import spinejax as sj

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench import commit, machine, script_parser, write_results  # noqa: E402

#: The levels the table serves (fractions of peak); a request between two picks the finer.
LEVELS = (1e-2, 3e-3, 1e-3, 3e-4, 1e-4)
#: Candidate mode counts (axial, bending) and tolerances. A wider grid (8/4, 8/8, 12/6,
#: 12/12, 16/16, 24/24 beside these; rtol 1e-5, 1e-7, 1e-8) was measured once: none of
#: those was the cheapest at any level (8/x, 12/x: errors 1.5e-2 to 4.4e-2; 16/16 and 24/24:
#: more error and more steps than 16/12 and 24/16), so they are not rerun.
MODES = (
    (16, 8),
    (16, 12),
    (24, 12),
    (24, 16),
    (32, 16),
    (32, 24),
    (48, 16),
    (48, 24),
    (48, 32),
)
RTOLS = (1e-4, 1e-6)
#: Closed-form tail modes of the force recovery (``n_tail``): 512 (the default) or 64 (its
#: cosine tables cost ~T x n_tail transcendentals a solve, most of a coarse solve's outputs)
TAILS = (64, 512)
REFERENCE = dict(n_axial=64, n_bending=48, rtol=1e-10, atol=1e-12)
REPEAT = 10
HEADLINE = ("max_stress", "base_force", "midspan_deflection")
MARGIN = 2.0


def draw_cases(seed: int, n: int):
    """``n`` (label, Properties, pulse, duration) cases over the spread of the docstring."""
    rng = np.random.default_rng(seed)
    base = sj.Properties.paper_1970()
    out = []
    for i in range(n):
        u = rng.uniform(size=9)
        props = base.replace(
            E=np.asarray(base.E * np.exp(np.log(0.4) + u[0] * np.log(2.5 / 0.4))),
            A=np.asarray(base.A * (0.7 + 0.6 * u[1])),
            r=np.asarray(base.r * (0.8 + 0.4 * u[2])),
            L=np.asarray(base.L * (0.9 + 0.2 * u[3])),
            Y0=np.asarray(base.Y0 * (0.5 + 0.75 * u[4])),
            lam_bar=np.asarray(0.15 + 0.45 * u[5]),
            zeta_axial=np.asarray(0.25 * u[6]),
            zeta_bending=np.asarray(0.25 * u[6]),
        )
        gz = 10 + 15 * u[7]
        kind = i % 3
        if kind == 0:
            pulse, duration = sj.constant(gz), "40 ms"
        elif kind == 1:
            ms = 10 + 110 * u[8]
            pulse, duration = sj.half_sine(gz, f"{ms} ms"), f"{max(40.0, 1.5 * ms)} ms"
        else:
            pulse, duration = sj.trapezoid(gz, "4 ms", "20 ms", "8 ms"), "60 ms"
        out.append((f"case{i}", props, pulse, duration))
    return out


def training_cases(n: int):
    paper = ("paper 20 G", sj.Properties.paper_1970(), sj.constant(20), "40 ms")
    return [paper, *draw_cases(seed=2026, n=n)]


def headline_error(resp, ref, *, history: bool = False) -> dict[str, float]:
    """Each headline channel's peak error | max_t |c| - max_t |c_ref| | / max_t |c_ref|
    (``history``: the time history's max_t |c - c_ref| / max_t |c_ref|)."""
    out = {}
    for name in HEADLINE:
        c, r = np.asarray(getattr(resp, name)), np.asarray(getattr(ref, name))
        peak = np.max(np.abs(r))
        if history:
            out[name] = float(np.max(np.abs(c - r)) / peak)
        else:
            out[name] = float(abs(np.max(np.abs(c)) - peak) / peak)
    return out


def solve(props, pulse, duration, **opts):
    return sj.simulate(props, pulse, duration=duration, n_save=201, throw=False, **opts)


def main(argv=None):
    ap = script_parser(__doc__)
    ap.add_argument("--quick", action="store_true", help="4 cases, 3 candidates (a smoke run)")
    ap.add_argument(
        "--table",
        default=str(Path(sj.__file__).resolve().parent / "accuracy_table.json"),
        help="where the table goes (default: the package's own)",
    )
    args = ap.parse_args(argv)
    modes = MODES[:3] if args.quick else MODES
    cases = training_cases(3 if args.quick else 17)
    t_start = time.perf_counter()

    refs = []
    default_err = []
    for label, props, pulse, duration in cases:
        ref = solve(props, pulse, duration, **REFERENCE)
        if not bool(ref.ok):
            raise SystemExit(f"reference failed on {label}")
        refs.append(ref)
        default_err.append(max(headline_error(solve(props, pulse, duration), ref).values()))
    print(f"converged defaults (32/32, rtol 1e-8): peak error {max(default_err):.2e} of peak")

    paper_props, paper_pulse, paper_duration = cases[0][1:]
    rows = []
    for (na, nb), n_tail, rtol in itertools.product(modes, TAILS, RTOLS):
        if rtol == RTOLS[0]:
            # every compiled program maps its code into memory: a hundred of them exhaust
            # the process's memory maps (LLVM: "Unable to allocate section memory")
            jax.clear_caches()
        opts = dict(n_axial=na, n_bending=nb, rtol=rtol, atol=rtol / 100, n_tail=n_tail)
        errs, hist = [], []
        for (label, props, pulse, duration), ref in zip(cases, refs, strict=True):
            r = solve(props, pulse, duration, **opts)
            errs.append(max(headline_error(r, ref).values()) if bool(r.ok) else np.inf)
            hist.append(
                max(headline_error(r, ref, history=True).values()) if bool(r.ok) else np.inf
            )
        # the cost: best of REPEAT warm solves of the paper's case
        jax.block_until_ready(solve(paper_props, paper_pulse, paper_duration, **opts))
        best = np.inf
        for _ in range(REPEAT):
            t0 = time.perf_counter()
            r = jax.block_until_ready(solve(paper_props, paper_pulse, paper_duration, **opts))
            best = min(best, time.perf_counter() - t0)
        row = dict(
            n_axial=na,
            n_bending=nb,
            rtol=rtol,
            atol=rtol / 100,
            n_tail=n_tail,
            max_error=float(max(errs)),
            history_error=float(max(hist)),
            solve_ms=1e3 * best,
            steps=int(r.num_steps),
        )
        rows.append(row)
        print(
            f"{na:3d}/{nb:<3d} tail {n_tail:3d} rtol {rtol:.0e}: error {row['max_error']:.2e}, "
            f"{row['solve_ms']:.1f} ms, {row['steps']} steps"
        )

    # the converged default, measured in the same run, is the ratio's baseline
    jax.block_until_ready(solve(paper_props, paper_pulse, paper_duration))
    base_ms = np.inf
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        jax.block_until_ready(solve(paper_props, paper_pulse, paper_duration))
        base_ms = min(base_ms, 1e3 * (time.perf_counter() - t0))

    table = []
    for level in LEVELS:
        ok = [r for r in rows if r["max_error"] <= level / MARGIN]
        if not ok:
            print(f"level {level:.0e}: no candidate; left out of the table")
            continue
        pick = min(ok, key=lambda r: r["solve_ms"])
        table.append(
            dict(
                accuracy=level,
                n_axial=pick["n_axial"],
                n_bending=pick["n_bending"],
                rtol=pick["rtol"],
                atol=pick["atol"],
                n_tail=pick["n_tail"],
                measured_error=pick["max_error"],
                solve_ms=pick["solve_ms"],
                vs_converged=pick["solve_ms"] / base_ms,
            )
        )
        print(
            f"accuracy {level:.0e}: {pick['n_axial']}/{pick['n_bending']} rtol "
            f"{pick['rtol']:.0e} (error {pick['max_error']:.1e}; {pick['solve_ms']:.1f} ms, "
            f"{pick['solve_ms'] / base_ms:.2f}x the converged default's {base_ms:.1f} ms)"
        )

    meta = dict(
        machine=machine(),
        commit=commit(),
        reference=REFERENCE,
        headline_channels=list(HEADLINE),
        margin=MARGIN,
        cases=len(cases),
        converged_default_error=float(max(default_err)),
        converged_default_ms=base_ms,
        seconds=time.perf_counter() - t_start,
    )
    if not args.quick:
        Path(args.table).write_text(json.dumps(dict(meta=meta, table=table), indent=1) + "\n")
        print("wrote", args.table)
    name = "accuracy_table_quick.json" if args.quick else "accuracy_table.json"
    write_results(args.out, name, dict(meta=meta, table=table, grid=rows))


if __name__ == "__main__":
    main()
