"""Generate data/synthetic_drop*.csv: a synthetic drop test computed with the independent
finite-difference solver (tests/reference_fd.py), not the modal model, so that fitting it
commits no inverse crime. Truth and noise are written to synthetic_drop_truth.json. Also
the noise-free data of the convergence tests' replicate set (``REPLICATES``), in tests/data.

    python data/make_synthetic_drop.py
"""

import json
import math
import sys
from pathlib import Path

import numpy as np

here = Path(__file__).resolve().parent
sys.path.insert(0, str(here.parent / "tests"))
from reference_fd import fd_solve  # noqa: E402

import spinejax as sj  # noqa: E402  (units and the preset only: no modal solve here)

TRUTH = {"E": "8000 psi", "lam_bar": 0.45, "Y0": "1.5 in"}
GZ, PULSE_MS, T_END_MS, N_T = 10.0, 30.0, 30.0, 61
NOISE = 0.02  # of each channel's peak |value|
N_CELLS = 256
SEED = 1
# The replicate set of the convergence tests (issue 32): a 12 G, 25 ms half-sine recorded
# to 60 ms (the free vibration after the pulse), 61 samples: the drop fixture's shape.
REPLICATES = dict(gz=12.0, pulse_ms=25.0, t_end_ms=60.0, n_t=61)
REPLICATES_FILE = here.parent / "tests" / "data" / "drop_12g_25ms_to_60ms_clean.csv"


def clean_drop(
    gz: float, pulse_ms: float, t_end_ms: float, n_t: int, truth: dict | None = None
) -> tuple[np.ndarray, dict]:
    """The FD solution at ``truth`` (default ``TRUTH``; the paper's values for the rest)
    under a ``gz`` G, ``pulse_ms`` half-sine, at ``n_t`` times over 0 .. ``t_end_ms``:
    (times [s], column -> values in the column's unit)."""
    p = sj.Properties.paper_1970(**(TRUTH if truth is None else truth))
    T, aunit = float(p.time_unit), float(p.accel_unit)
    L, lam, Y0 = float(p.L_nd), float(p.lam_nd), float(p.Y0_nd)
    a_peak = gz * sj.G0 / aunit
    dur = pulse_ms * 1e-3 / T

    def a(t):
        return a_peak * math.sin(math.pi * t / dur) if 0.0 <= t <= dur else 0.0

    t = np.linspace(0.0, t_end_ms * 1e-3, n_t)
    fd = fd_solve(L, lam, Y0, a, t / T, n_cells=N_CELLS)
    F, r = float(p.force_unit), float(p.r)
    return t, {
        "base_force_lbf": fd["base_force"] * F / 4.4482216152605,
        "head_force_lbf": fd["head_force"] * F / 4.4482216152605,
        "midspan_deflection_in": (fd["midspan_deflection"] - Y0) * r / 0.0254,
    }


def write_csv(path: Path, t: np.ndarray, cols: dict, comment: str = "") -> None:
    with open(path, "w") as fh:
        if comment:
            fh.write(f"# {comment}\n")
        fh.write("t_ms," + ",".join(cols) + "\n")
        for i, ti in enumerate(t):
            fh.write(f"{ti * 1e3:.6g}," + ",".join(f"{cols[k][i]:.10g}" for k in cols) + "\n")


def main():
    p = sj.Properties.paper_1970(**TRUTH)
    t, clean = clean_drop(GZ, PULSE_MS, T_END_MS, N_T)
    sigma = {k: NOISE * float(np.max(np.abs(v))) for k, v in clean.items()}
    rng = np.random.default_rng(SEED)
    noisy = {k: v + sigma[k] * rng.standard_normal(v.shape) for k, v in clean.items()}
    for name, cols in (("synthetic_drop.csv", noisy), ("synthetic_drop_clean.csv", clean)):
        write_csv(here / name, t, cols)
    units = {"base_force_lbf": "lbf", "head_force_lbf": "lbf", "midspan_deflection_in": "in"}
    meta = {
        "truth": TRUTH,
        "truth_si": {k: float(getattr(p, k)) for k in TRUTH},
        "pulse": f"half-sine:{PULSE_MS:g}",
        "gz": GZ,
        "sigma": {k: f"{v:.6g} {units[k]}" for k, v in sigma.items()},
        "noise": f"Gaussian, {NOISE:g} of each channel's peak, seed {SEED}",
        "generator": f"tests/reference_fd.py, n_cells={N_CELLS}, DOP853 rtol 1e-10",
    }
    (here / "synthetic_drop_truth.json").write_text(json.dumps(meta, indent=2) + "\n")
    print(json.dumps(meta, indent=2))
    t, clean = clean_drop(**REPLICATES)
    sig = ", ".join(f"{k} {NOISE * float(np.max(np.abs(v))):.6g}" for k, v in clean.items())
    what = (
        f"FD solution (data/make_synthetic_drop.py) at {TRUTH}, {REPLICATES['gz']:g} G "
        f"half-sine:{REPLICATES['pulse_ms']:g}, no noise; 2 % of each peak: {sig}"
    )
    write_csv(REPLICATES_FILE, t, clean, what)
    print(what)


if __name__ == "__main__":
    main()
