"""The modal model against the independent finite-difference solver on the paper's 20 G case.

The FD reference (tests/reference_fd.py) splits off the exact straight-rod wave and refines
the axial remainder (split=True, axial_refine=4); at 256 cells its own pointwise error is
about 5e-4 of peak for the base force and 1e-5 for the deflection (its grid-convergence tests
are in test_reference_fd.py). The modal defaults (32 axial, 32 bending modes) must agree to
0.5 % of each channel's peak over 0-40 ms, for pinned and clamped ends (the issue's bar);
measured: deflection 4e-5, base force 2.6e-3 / 2.1e-3, fibre stress 2.2e-3 / 7e-4.
"""

import numpy as np
import pytest
from reference_fd import fd_solve

import spinejax as sj


@pytest.mark.parametrize("supports", ["pinned", "clamped"])
def test_modal_defaults_agree_with_finite_differences(paper, supports):
    p = paper
    ts = np.linspace(0.0, 0.040, 201)
    T, L, lam, Y0 = (float(v) for v in (p.time_unit, p.L_nd, p.lam_nd, p.Y0_nd))
    a = 20 * sj.G0 / float(p.accel_unit)
    fd = fd_solve(L, lam, Y0, a, ts / T, supports=supports, n_cells=256, split=True, axial_refine=4)
    r = sj.simulate(p, sj.constant(20), ts=ts, supports=supports)
    d_r = float(p.d / p.r)
    ref = {
        "midspan_deflection": (fd["midspan_deflection"] - Y0) * float(p.r),
        "base_force": fd["base_force"] * float(p.force_unit),
        "midspan_stress_total": (fd["midspan_force"] + d_r * np.abs(fd["midspan_curvature_change"]))
        * float(p.E),
    }
    for ch, want in ref.items():
        got = np.asarray(getattr(r, ch))
        err = np.max(np.abs(got - want)) / np.max(np.abs(want))
        print(supports, ch, f"{err:.2e}")
        assert err < 5e-3, (supports, ch, err)
