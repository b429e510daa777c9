"""Verification of the geometrically exact reference (tests/reference_elastica.py): energy
balance, second-order grid convergence, the exact static elastica, and agreement with the
moderate-rotation FD reference (tests/reference_fd.py) where the neglected terms are small.

Kept cheap (coarse grids, short windows): the whole file takes ~10 s on one core.
"""

import numpy as np
import pytest
from helpers import A20X, PAPER_ND
from reference_elastica import (
    Chain,
    bow_arclength,
    elastica_solve,
    euler_elastica_length,
    static_equilibrium,
)
from reference_fd import fd_solve
from scipy.optimize import brentq

L, LAM, Y0 = PAPER_ND["L"], PAPER_ND["lam"], PAPER_ND["Y0"]


def test_rest_state_is_stress_free_and_arc_length_exact():
    # The bow's chords are the reference lengths and its turning angles the natural ones,
    # so the initial state is an exact equilibrium (round-off only); and the node spacing is
    # the elliptic-integral arc length (checked against a fine trapezoid of sqrt(1 + y0'^2)).
    ch = Chain(L, LAM, Y0, A20X, n_cells=32)
    z = ch.initial_state()
    dz = ch.rhs(0.0, z)
    assert np.max(np.abs(dz[ch.sl_v])) < 1e-14  # no force at rest (a = 0 on the base only)
    x = np.linspace(0.0, L, 200001)
    g = np.sqrt(1.0 + (np.pi * Y0 / L * np.cos(np.pi * x / L)) ** 2)
    S_trap = np.sum(0.5 * (g[1:] + g[:-1]) * np.diff(x))
    assert abs(S_trap - ch.S) < 1e-9 * ch.S  # trapezoid error ~ h^2 ~ 1e-11 here
    assert np.allclose(bow_arclength(ch.X0, L, Y0), ch.s, rtol=0, atol=1e-12)


@pytest.mark.parametrize("bending", ["reissner", "deformed"])
def test_energy_balance(bending, measured):
    # dE/dt = R_x U_b' holds exactly for the semi-discrete chain (it is Lagrangian), and the
    # work is integrated as an ODE state, so E - W is the integrator's error only: with
    # DOP853 at rtol 1e-8 the accumulated relative error stays far below 1e-6 (measured
    # 7e-12 over 60 time units at twice the paper's 20 G on 24 cells, slopes up to 1.47 rad).
    t = np.linspace(0.0, 60.0, 31)
    o = elastica_solve(L, LAM, Y0, 2 * A20X, t, n_cells=24, rtol=1e-8, atol=1e-10, bending=bending)
    err = np.max(np.abs(o["energy"] - o["work"])) / np.max(o["work"])
    measured(f"elastica_energy_{bending}", err, tol=1e-6)
    assert np.all(o["stretch_energy"] >= 0) and np.all(o["bending_energy"] >= 0)
    assert np.max(o["work"]) > 0


@pytest.mark.verification  # grid convergence
def test_second_order_grid_convergence(measured):
    # A smooth (C-infinity) base pulse a(t) = a0 sin^2(pi t / 40) avoids the onset kinks that
    # limit pointwise convergence after a sudden step; then every output converges at O(h^2).
    # Observed orders log2(|q_N - q_2N| / |q_2N - q_4N|) on 16/32/64 cells at t = 40, for
    # a0 = 4x the 20 G acceleration (slope up to 0.44 rad, finite rotations): ~2.0 for the
    # deflection, the mid-span moment and the base force. Bar: 1.8 - 2.3.
    a0 = 4 * A20X
    t = np.array([0.0, 20.0, 40.0])
    acc = lambda s: a0 * np.sin(np.pi * s / 40.0) ** 2  # noqa: E731
    res = {
        n: elastica_solve(L, LAM, Y0, acc, t, n_cells=n, rtol=1e-11, atol=1e-13)
        for n in (16, 32, 64)
    }
    orders = []
    for key in ("midspan_deflection", "midspan_moment", "base_force", "midspan_force"):
        q = [res[n][key][-1] for n in (16, 32, 64)]
        orders.append(np.log2(abs(q[0] - q[1]) / abs(q[1] - q[2])))
        print(key, q, orders[-1])
        assert 1.8 < orders[-1] < 2.3, (key, orders[-1])
    measured("elastica_grid_order_min", min(orders), lo=1.8)
    measured("elastica_grid_order_max", max(orders), tol=2.3)


@pytest.mark.parametrize("load", [1.2, 3.0])
def test_static_euler_elastica(load, measured):
    # Pinned straight column, end load P = load * P_Euler: the exact extensible elastica
    # (quadrature, euler_elastica_length) gives P from the end rotation alpha; the chain's
    # equilibrium must reproduce it at second order. load = 3 is a large rotation
    # (alpha = 2.62 rad, 150 deg) with 7 % axial strain. Measured relative errors of P on
    # 16/32/64 cells: 1.7e-3, 4.4e-4, 1.1e-4 (load 1.2); 8.1e-3, 2.0e-3, 5.1e-4 (load 3).
    Lc = 20.0
    P = load * np.pi**2 / Lc**2
    errs = []
    for n in (16, 32, 64):
        alpha, _, X, Y = static_equilibrium(Lc, P, n_cells=n)
        P_exact = brentq(
            lambda p: euler_elastica_length(p, alpha) - Lc, 0.3 * P, 3.0 * P, xtol=1e-15
        )
        errs.append(abs(P - P_exact) / P_exact)
        assert alpha > 0.5  # the buckled branch, not the straight one
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    print(load, errs, orders)
    assert np.all((orders > 1.8) & (orders < 2.2)), (errs, orders)
    measured(f"euler_elastica_{load * 10:.0f}_order_min", orders.min(), lo=1.8)
    measured(f"euler_elastica_{load * 10:.0f}_order_max", orders.max(), tol=2.2)
    measured(f"euler_elastica_{load * 10:.0f}_error_16", errs[0])
    measured(f"euler_elastica_{load * 10:.0f}_error_64", errs[-1], tol=1e-3)


def test_inextensible_limit_of_the_elastica_formula():
    # euler_elastica_length -> 2 sqrt(EI / P) K(k) as EA -> infinity, and the small-rotation
    # limit P -> P_Euler = pi^2 EI / S^2.
    from scipy.special import ellipk

    P, alpha = 0.03, 1.0
    S_inext = 2 * np.sqrt(1 / P) * ellipk(np.sin(alpha / 2) ** 2)
    assert abs(euler_elastica_length(P, alpha, EA=1e12) - S_inext) < 1e-9 * S_inext
    S = euler_elastica_length(P, 1e-4, EA=1e12)
    assert abs(P - np.pi**2 / S**2) < 1e-8 * P


@pytest.mark.verification  # elastica against the FD reference
def test_small_amplitude_agrees_with_moderate_rotation_fd():
    # A tenth of the paper's bow (slope b = pi Y0 / L = 0.035 rad) at ~2 G (a = 2e-4: axial
    # strain < 1 %, slope change < 1e-3 rad) over the paper's window t <= 106, both solvers
    # on 32 cells. What the moderate-rotation theory neglects here:
    # * O(b^2) = 1.2e-3 in the axial forces (the arc is S / L - 1 = b^2 / 4 longer, the
    #   strain's y0'^2 u' terms, the inclined ends): measured 1.2e-3 (base) and 2.3e-3
    #   (mid-span) of the running peak; bar 3 b^2 = 3.6e-3. The forces' difference scales as
    #   b^2 (checked below), so it is the theory's neglected term, not either code's error.
    # * the rotation term y0' u' (bow slope x axial strain) in theta: amplitude-independent
    #   and the same size as the bending response while that is still small (the deflection
    #   differs by 80 % of the running peak at t = 10, 7 % at t = 34); it fades as the bending
    #   grows (measured 0.56 % for t >= 50). Bar 2 % of the running peak for t >= 50.
    t = np.linspace(0.0, 106.0, 107)
    b2 = (np.pi * 0.1 * Y0 / L) ** 2
    errs = {}
    for f in (0.1, 0.05):
        el = elastica_solve(L, LAM, f * Y0, 2e-4, t, n_cells=32, density="chord", rtol=1e-9)
        fd = fd_solve(L, LAM, f * Y0, 2e-4, t, n_cells=32, rtol=1e-9)
        for k in ("base_force", "midspan_force", "midspan_deflection"):
            ref = fd[k] - (f * Y0 if k == "midspan_deflection" else 0.0)
            run = np.maximum.accumulate(np.abs(ref))
            # before the front arrives (mid-span force, t < L / 2) there is nothing to compare
            late = (t >= (0 if k != "midspan_deflection" else 50)) & (run > 0.05 * run[-1])
            errs[f, k] = np.max(np.abs(el[k] - ref)[late] / run[late])
    print(errs)
    assert errs[0.1, "base_force"] < 3 * b2 and errs[0.1, "midspan_force"] < 3 * b2
    assert errs[0.1, "midspan_deflection"] < 0.02
    for k in ("base_force", "midspan_force"):  # neglected O(b^2): halving Y0 quarters it
        ratio = errs[0.1, k] / errs[0.05, k]
        assert 3.0 < ratio < 5.0, (k, ratio)
