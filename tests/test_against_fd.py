"""The modal model against the independent finite-difference solver on the paper's 20 G case.

The FD reference (tests/reference_fd.py) splits off the exact straight-rod wave and refines
the axial remainder (split=True, axial_refine=4); at 256 cells (read from tests/data, made
by tests/make_fd_reference.py from the current solver, which helpers.paper_fd checks) its
own pointwise error is about 5e-4 of peak for the base force and 1e-5 for the deflection
(its grid-convergence tests are in test_reference_fd.py). The modal defaults (32 axial, 32
bending modes) must agree to 0.5 % of each channel's peak over 0-40 ms, for pinned and
clamped ends (the issue's bar); measured: deflection 4e-5, base force 2.6e-3 / 2.1e-3,
fibre stress 2.2e-3 / 7e-4.
"""

import numpy as np
import pytest
from helpers import PAPER_ND, TSP, paper_fd

import spinejax as sj

# one xdist worker runs this file and its partner (test_against_fd / test_reference_fd): the
# paper's FD solutions (helpers.paper_fd, cached) are made or read once for both
# the modal defaults (32 / 32 modes) against the 256-cell FD reference: verification tier
pytestmark = [pytest.mark.verification, pytest.mark.xdist_group("paper_fd")]


@pytest.mark.parametrize("supports", ["pinned", "clamped"])
def test_modal_defaults_agree_with_finite_differences(paper, supports, measured):
    p = paper
    Y0 = PAPER_ND["Y0"]
    assert np.isclose(Y0, float(p.Y0_nd), rtol=1e-14)  # the FD case is the paper's
    # every 5th FD time (212 of 1059 over 0-40 ms), in seconds for the modal solve
    idx = np.arange(0, TSP.size, 5)
    keys = ("midspan_deflection", "base_force", "midspan_force", "midspan_curvature_change")
    fd = {k: np.asarray(paper_fd(supports, 256, 4)[k])[idx] for k in keys}
    r = sj.simulate(p, sj.constant(20), ts=TSP[idx] * float(p.time_unit), supports=supports)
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
        measured(f"fd_defaults_{supports}_{ch}", err, tol=5e-3)
