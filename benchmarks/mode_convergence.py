"""The mode-convergence table of docs/model.md: the modal model against the independent
finite-difference solution on the paper's 20 G case, by mode counts and supports.

    python benchmarks/mode_convergence.py [--out benchmarks/results]

For each supports (pinned, clamped) and (axial, bending) mode pair, the largest error over
0-40 ms (at the FD solution's 1,059 saved times) of the mid-span deflection, the base force,
the mid-span fibre stress (|P|/A + |M| d / I, either fibre) and the head force, each as a
fraction of that channel's peak in the FD solution, at rtol 1e-8 with Dopri8 (the default);
and the steps Dopri8 and Tsit5 take. The FD reference is tests/reference_fd.py on 256 cells
(the exact straight-rod wave split off, its remainder on a 4x finer axial grid), read from
tests/data as the tests read it (``helpers.paper_fd``; its own error is about 5e-4 of peak
for the base force, 1e-5 for the deflection and 3e-3 for the head force:
tests/test_reference_fd.py). Writes ``mode_convergence.json``, from which ``docs/tables.py``
writes the table.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import spinejax as sj

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
from bench import machine, script_parser, write_results  # noqa: E402
from helpers import PAPER_ND, TSP, paper_fd  # noqa: E402  # pyright: ignore[reportMissingImports]

#: The (axial, bending) mode pairs of the table, the default (32, 32) last.
MODES = ((8, 8), (16, 8), (16, 16), (16, 24), (16, 32), (24, 32), (32, 16), (32, 32))
CHANNELS = ("midspan_deflection", "base_force", "midspan_stress_total", "head_force")


def reference(props: sj.Properties, supports: str) -> dict[str, np.ndarray]:
    """The FD solution's channels in SI, as the modal Response names them."""
    fd = paper_fd(supports, 256, 4)
    Y0, d_r = PAPER_ND["Y0"], float(props.d / props.r)
    F = float(props.force_unit)
    return {
        "midspan_deflection": (np.asarray(fd["midspan_deflection"]) - Y0) * float(props.r),
        "base_force": np.asarray(fd["base_force"]) * F,
        "midspan_stress_total": (
            np.asarray(fd["midspan_force"]) + d_r * np.abs(fd["midspan_curvature_change"])
        )
        * float(props.E),
        "head_force": np.asarray(fd["head_force"]) * F,
    }


def main(argv: list[str] | None = None) -> None:
    args = script_parser(__doc__ or "").parse_args(argv)
    props = sj.Properties.paper_1970()
    assert np.isclose(PAPER_ND["Y0"], float(props.Y0_nd), rtol=1e-14)  # the FD case is ours
    ts = TSP * float(props.time_unit)
    rows = []
    for supports in ("pinned", "clamped"):
        ref = reference(props, supports)
        for na, nb in MODES:
            opts = dict(ts=ts, supports=supports, n_axial=na, n_bending=nb, rtol=1e-8)
            r = sj.simulate(props, sj.constant(20), **opts)
            steps_tsit5 = int(sj.simulate(props, sj.constant(20), solver="tsit5", **opts).num_steps)
            err = {
                ch: float(
                    np.max(np.abs(np.asarray(getattr(r, ch)) - ref[ch])) / np.max(np.abs(ref[ch]))
                )
                for ch in CHANNELS
            }
            row = dict(
                supports=supports,
                n_axial=na,
                n_bending=nb,
                errors=err,
                steps_dopri8=int(r.num_steps),
                steps_tsit5=steps_tsit5,
            )
            print(row, flush=True)
            rows.append(row)
    write_results(
        args.out,
        "mode_convergence.json",
        dict(
            machine=machine(),
            case="paper's 20 G constant pulse, 0-40 ms, rtol 1e-8",
            reference="tests/reference_fd.py, 256 cells, split, axial_refine 4",
            default=[32, 32],
            rows=rows,
        ),
    )


if __name__ == "__main__":
    main()
