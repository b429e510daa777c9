"""The finite-difference reference (``reference_fd``) with another axial law: the
strain-stiffening disc of docs/components.md, N(eps) = eps (1 - beta eps) (unit A E; eps =
w' + f, compression eps < 0, so beta > 0 stiffens in compression).

Nothing is shared with spinejax: the law is written here again, on the FD scheme's own
staggered strains. ``reference_fd._System`` keeps its strain at the staggered points in
``fields``; every use of it in the unsplit scheme's right-hand side and outputs is as the
axial stress resultant (P = -eps: the lumped momentum balance, the geometric term P y', the
base and head forces), so returning N(eps) there is the scheme with the law (its
``energy`` output is then not the law's stored energy, and is not used). Unsplit and
``axial_refine = 1`` only: the split scheme's exact rod is the linear one.
"""

from __future__ import annotations

import os
import sys

import numpy as np
from scipy.integrate import solve_ivp

try:
    from reference_fd import _System
except ImportError:  # pragma: no cover - imported from elsewhere
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from reference_fd import _System


class _StiffeningSystem(_System):
    def __init__(self, *args, beta: float, **kw):
        super().__init__(*args, **kw)
        if self.split or self.r != 1:
            raise ValueError("the law's FD reference is the unsplit scheme on one grid")
        self.beta = float(beta)

    def fields(self, q):
        y, w, s, eps, kap = super().fields(q)
        return y, w, s, eps * (1.0 - self.beta * eps), kap


def fd_solve_law(L, lam, Y0, a, t_save, *, beta, n_cells=128, rtol=1e-10, atol=1e-12):
    """``reference_fd.fd_solve``'s unsplit solve (pinned ends, the half-sine bow, rest at
    t = 0) with the axial law N = eps (1 - beta eps); non-dimensional inputs as there, ``a``
    a constant or a callable a(t). Returns its outputs at ``t_save`` (base_force,
    head_force, midspan_force, midspan_deflection, ...)."""
    t_save = np.asarray(t_save, float)
    sysm = _StiffeningSystem(L, lam, Y0, a, supports="pinned", n_cells=n_cells, beta=beta)
    sol = solve_ivp(
        sysm.rhs,
        (0.0, float(t_save[-1])),
        sysm.initial_state(),
        method="DOP853",
        t_eval=t_save,
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    return sysm.outputs(t_save, sol.y)
