"""Generate data/synthetic_drop*.csv: a synthetic drop test computed with the independent
finite-difference solver (tests/reference_fd.py), not the modal model, so that fitting it
commits no inverse crime. Truth and noise are written to synthetic_drop_truth.json.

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


def main():
    p = sj.Properties.paper_1970(**TRUTH)
    T, aunit = float(p.time_unit), float(p.accel_unit)
    L, lam, Y0 = float(p.L_nd), float(p.lam_nd), float(p.Y0_nd)
    a_peak = GZ * sj.G0 / aunit
    dur = PULSE_MS * 1e-3 / T

    def a(t):
        return a_peak * math.sin(math.pi * t / dur) if 0.0 <= t <= dur else 0.0

    t = np.linspace(0.0, T_END_MS * 1e-3, N_T)
    fd = fd_solve(L, lam, Y0, a, t / T, n_cells=N_CELLS)
    F, r = float(p.force_unit), float(p.r)
    clean = {
        "base_force_lbf": fd["base_force"] * F / 4.4482216152605,
        "head_force_lbf": fd["head_force"] * F / 4.4482216152605,
        "midspan_deflection_in": (fd["midspan_deflection"] - Y0) * r / 0.0254,
    }
    sigma = {k: NOISE * float(np.max(np.abs(v))) for k, v in clean.items()}
    rng = np.random.default_rng(SEED)
    noisy = {k: v + sigma[k] * rng.standard_normal(v.shape) for k, v in clean.items()}
    for name, cols in (("synthetic_drop.csv", noisy), ("synthetic_drop_clean.csv", clean)):
        with open(here / name, "w") as fh:
            fh.write("t_ms," + ",".join(cols) + "\n")
            for i, ti in enumerate(t):
                fh.write(f"{ti * 1e3:.6g}," + ",".join(f"{cols[k][i]:.10g}" for k in cols) + "\n")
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


if __name__ == "__main__":
    main()
