"""Self-checks of the independent finite-difference reference solver
(tests/reference_fd.py) and of the closed-form straight rod (tests/exact_rod.py).
Pure NumPy/SciPy. The finest level of the refined split scheme (256 cells, remainder on
1,024) is read from tests/data (tests/make_fd_reference.py; helpers.paper_fd refuses a
file the current solver did not make)."""

import numpy as np
import pytest
from exact_rod import StraightRod, straight_rod_exact, straight_rod_step
from helpers import A20X, PAPER_ND, TSP, central_difference, paper_fd, rod_roots
from reference_fd import fd_solve, make_system

# one xdist worker runs this file and its partner (test_against_fd / test_reference_fd): the
# paper's FD solutions (helpers.paper_fd, cached) are made or read once for both
pytestmark = pytest.mark.xdist_group("paper_fd")

L = 34.15559772296015
LAM = 0.33 * L
Y0 = 3.795066413662239
A20 = 0.0020937  # 20 G
A10 = 0.00104685  # 10 G
T = 105.8  # 40 ms
TS = np.linspace(0.0, T, 1059)


def _jacobian(sysm):
    """Central-difference Jacobian of the real nonlinear RHS at the rest state
    (a = 0).  The RHS is a cubic polynomial in the state, so with d = 1e-6 the
    truncation error is ~d**2 (negligible)."""
    q0 = sysm.initial_state()
    # one column per direction: rhs is vectorised over the trailing axis
    return central_difference(lambda q: sysm.rhs(0.0, q), q0[:, None], np.eye(q0.size), 1e-6)


def _omegas(A):
    ev = -np.linalg.eigvals(A).real
    assert np.all(ev > 0)
    return np.sort(np.sqrt(ev))


# --------------------------------------------------------------------------
# Linear frequencies from the linearisation of the discrete system
# --------------------------------------------------------------------------
def _axial_omega1(n):
    s = make_system(L, LAM, 0.0, 0.0, supports="pinned", n_cells=n)
    J = _jacobian(s)
    # straight rod: axial and lateral motions decouple at linear order
    assert np.max(np.abs(J[s.sl_vw, s.sl_y])) < 1e-8
    assert np.max(np.abs(J[s.sl_vy, s.sl_w])) < 1e-8
    return _omegas(J[s.sl_vw, s.sl_w])[0]


def test_axial_frequency_straight_rod():
    # continuous: u = sin(beta x/L), beta*tan(beta) = L/lam, omega = beta/L
    beta = rod_roots(LAM / L, 1)[0]
    w_ex = beta / L
    e64 = abs(_axial_omega1(64) / w_ex - 1)
    e128 = abs(_axial_omega1(128) / w_ex - 1)
    print(f"axial omega1 rel err: N=64 {e64:.3e}, N=128 {e128:.3e}, ratio {e64 / e128:.2f}")
    # Lumped-mass / central-difference scheme is O(h^2): the relative error is
    # ~ c*(beta*h/L)^2 ~ 1e-5 at N=128, far below 1e-3; and it drops ~4x.
    assert e128 < 1e-3
    assert 3.5 < e64 / e128 < 4.5


def _bending_omega1(supports, n):
    s = make_system(L, LAM, 0.0, 0.0, supports=supports, n_cells=n)
    J = _jacobian(s)
    return _omegas(J[s.sl_vy, s.sl_y])[0]


def test_pinned_bending_frequency():
    w_ex = (np.pi / L) ** 2
    e64 = abs(_bending_omega1("pinned", 64) / w_ex - 1)
    e128 = abs(_bending_omega1("pinned", 128) / w_ex - 1)
    print(f"pinned omega1 rel err: N=64 {e64:.3e}, N=128 {e128:.3e}")
    # discrete eigenvalue (2-2cos(kh))^2/h^4 -> rel err (kh)^2/12 = O(h^2)
    assert e128 < 1e-3
    assert 3.5 < e64 / e128 < 4.5


def test_clamped_bending_frequency():
    w_ex = (4.730040744862704 / L) ** 2
    e64 = abs(_bending_omega1("clamped", 64) / w_ex - 1)
    e128 = abs(_bending_omega1("clamped", 128) / w_ex - 1)
    print(f"clamped omega1 rel err: N=64 {e64:.3e}, N=128 {e128:.3e}")
    # ghost-point clamp (z_{-1} = z_1) is second-order: O(h^2)
    assert e128 < 2e-3
    assert 3.0 < e64 / e128 < 5.0


# --------------------------------------------------------------------------
# Straight rod, constant base acceleration: exact P(0,t) = a t for t < 2L
# --------------------------------------------------------------------------
@pytest.mark.verification  # the FD reference at 64-128 cells over the paper's window
def test_straight_rod_base_force_exact():
    ts = np.linspace(0.0, 2 * L - 10.0, 1501)  # before the reflected front (+ its discrete spread)
    errs = {}
    for n in (64, 128):
        r = fd_solve(L, LAM, 0.0, A20, ts, n_cells=n)
        assert np.all(r["midspan_deflection"] == 0.0)  # straight stays straight
        e = np.abs(r["base_force"] - A20 * ts) / A20
        h = L / n
        # The half-cell base mass gives F_b(0) = a h/2 exactly; the error is
        # O(h) and decays after the start-up (dispersive wake of the front).
        assert abs(e[0] - 0.5 * h) < 1e-12
        assert e.max() < 0.51 * h
        mid = (ts > 0.5 * L) & (ts < 1.5 * L)
        assert e[mid].max() < 1e-3
        errs[n] = e.max()
    assert 1.8 < errs[64] / errs[128] < 2.2
    # head does not move noticeably before the front arrives (t < L)
    r = fd_solve(L, LAM, 0.0, A20, np.linspace(0, 0.8 * L, 50), n_cells=128)
    assert np.max(np.abs(r["head_force"])) < 1e-6 * A20 * L


# --------------------------------------------------------------------------
# Energy balance
# --------------------------------------------------------------------------
@pytest.mark.verification  # the FD reference at 64-128 cells over the paper's window
def test_energy_balance_20G_pinned():
    r = fd_solve(L, LAM, Y0, A20, TS, supports="pinned", n_cells=64)
    W = r["work"]
    rel = np.max(np.abs(r["energy"] - W)) / np.max(np.abs(W))
    print(f"20G pinned N=64 energy balance rel err {rel:.2e}")
    assert rel < 1e-6
    assert r["energy"][0] == pytest.approx(0.0, abs=1e-14)
    # deflection grows well beyond the initial amplitude (dynamic buckling)
    assert np.max(np.abs(r["midspan_deflection"])) > 2 * Y0


@pytest.mark.parametrize("supports", ["pinned", "clamped"])
def test_free_vibration_energy_conserved(supports):
    # (i) a zero-net-velocity base pulse, then a = 0: base at rest, E constant
    tau = 10.0
    apulse = lambda t: 0.01 * np.sin(2 * np.pi * t / tau) if t < tau else 0.0
    ts = np.linspace(0.0, 60.0, 601)
    r = fd_solve(L, LAM, Y0, apulse, ts, supports=supports, n_cells=32)
    after = ts >= tau
    E = r["energy"][after]
    assert E[0] > 1e-4
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-8
    assert np.max(np.abs(r["base_displacement"][after] - r["base_displacement"][after][0])) < 1e-8
    assert np.max(np.abs(r["energy"] - r["work"])) / E[0] < 1e-8
    # (ii) a = 0 from a perturbed initial state
    s = make_system(L, LAM, Y0, 0.0, supports=supports, n_cells=32)
    q = s.initial_state()
    xi = s.x[1:-1]
    q[s.sl_y] += 0.5 * np.sin(2 * np.pi * xi / L)
    q[s.sl_vw] = 0.01 * s.x[1:] / L
    r = fd_solve(L, LAM, Y0, 0.0, ts, supports=supports, n_cells=32, q_init=q)
    E = r["energy"]
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-8
    assert np.max(np.abs(r["work"])) == 0.0


def test_callable_and_float_acceleration_agree():
    ts = np.linspace(0, 30, 31)
    r1 = fd_solve(L, LAM, Y0, A10, ts, n_cells=32)
    r2 = fd_solve(L, LAM, Y0, lambda t: A10, ts, n_cells=32)
    for k in ("midspan_deflection", "base_force", "energy"):
        assert r1[k].shape == ts.shape
        np.testing.assert_allclose(r1[k], r2[k], rtol=0, atol=1e-13)
    np.testing.assert_allclose(r1["base_displacement"], 0.5 * A10 * ts**2, rtol=1e-12, atol=1e-14)


# --------------------------------------------------------------------------
# Grid convergence
# --------------------------------------------------------------------------
def _orders(runs, key, norm=lambda e: np.max(np.abs(e))):
    ns = sorted(runs)
    d = [norm(runs[ns[i + 1]][key] - runs[ns[i]][key]) for i in range(len(ns) - 1)]
    p = [np.log2(d[i] / d[i + 1]) for i in range(len(d) - 1)]
    return d, p


def _impulse(F):
    return np.concatenate([[0.0], np.cumsum(0.5 * (F[1:] + F[:-1]) * np.diff(TSP))])


def _paper_levels(supports):
    """The paper's 20 G case (helpers' constants: A20X, TSP) on the unsplit scheme at 64,
    128 and 256 cells, read from tests/data (helpers.paper_fd checks each against the FD
    solver's source)."""
    return {n: dict(paper_fd(supports, n, 1, False)) for n in (64, 128, 256)}


@pytest.mark.verification  # grid convergence at 64-256 cells
def test_grid_convergence_paper_case_pinned():
    runs = _paper_levels("pinned")
    for key in ("midspan_deflection", "head_displacement", "max_slope", "base_force"):
        d, p = _orders(runs, key)
        print(f"20G pinned {key}: max diffs {d[0]:.3e} {d[1]:.3e}, observed order {p[0]:.2f}")
    for key in ("midspan_deflection", "head_displacement"):
        d, p = _orders(runs, key)
        assert p[0] > 1.5
    # The step in a(t) at t=0 sends a kink in P (jump in u_tt) along the rod;
    # the pointwise (max-norm) force error then converges only at ~h^0.5-1
    # (dispersive wake of the kink), a property of the non-smooth data, not of
    # the scheme.  Time-integrated force (impulse) is second order.
    d, _ = _orders(runs, "base_force")
    assert d[1] < d[0]
    for n in runs:
        runs[n]["impulse"] = _impulse(runs[n]["base_force"])
    d, p = _orders(runs, "impulse")
    print(f"20G pinned base-force impulse: observed order {p[0]:.2f}")
    assert p[0] > 1.5


@pytest.mark.verification  # grid convergence at 64-256 cells
def test_grid_convergence_forces_smooth_ramp():
    # Same case but a(t) ramps up smoothly (C2, 5 time units): forces are then
    # smooth and converge at second order in the max norm.
    tau = 5.0

    def aramp(t):
        if t >= tau:
            return A20
        s = t / tau
        return A20 * s**3 * (10 - 15 * s + 6 * s * s)

    runs = {
        n: fd_solve(L, LAM, Y0, aramp, TS, supports="pinned", n_cells=n) for n in (64, 128, 256)
    }
    for key in ("midspan_deflection", "base_force", "head_force", "midspan_force"):
        d, p = _orders(runs, key)
        print(f"20G-ramp pinned {key}: max diffs {d[0]:.3e} {d[1]:.3e}, observed order {p[0]:.2f}")
        assert p[0] > 1.5


@pytest.mark.verification  # grid convergence at 64-256 cells
def test_grid_convergence_paper_case_clamped():
    runs = _paper_levels("clamped")
    d, p = _orders(runs, "midspan_deflection")
    print(f"20G clamped midspan_deflection: observed order {p[0]:.2f}")
    assert p[0] > 1.5


# --------------------------------------------------------------------------
# Closed-form straight rod (exact_rod.StraightRod)
# --------------------------------------------------------------------------
@pytest.mark.verification  # the FD reference at 64-128 cells over the paper's window
def test_closed_form_rod_matches_method_of_steps():
    # Two independent constructions of the same characteristics solution: the
    # closed form (polynomial x exponential per 2L segment) and the numerical
    # method of steps (DOP853 at rtol 1e-13), over 6 reflections.
    ts = np.linspace(0.0, 6.2 * L, 1201)
    ex = straight_rod_step(L, LAM, A20, ts)
    cf = straight_rod_exact(L, LAM, A20, ts)
    for k in ex:
        err = np.max(np.abs(cf[k] - ex[k])) / np.max(np.abs(ex[k]))
        assert err < 1e-9, (k, err)
    rod = StraightRod(L, LAM, A20, 6.2 * L)
    t = np.linspace(0.0, 6.2 * L, 3001)
    # boundary conditions hold to rounding
    assert np.max(np.abs(rod.u(0.0, t) - 0.5 * A20 * t**2)) < 1e-13 * A20 * L**2
    assert np.max(np.abs(rod.P(L, t) - LAM * rod.u_tt(L, t))) < 1e-13 * A20 * L
    # P = -u_x and u_t consistent with u (central differences, step 1e-3)
    x = np.linspace(0.0, L, 7)[1:-1, None]
    tt = t[None, 1:-1]
    d = 1e-3
    ux = (rod.u(x + d, tt) - rod.u(x - d, tt)) / (2 * d)
    ut = (rod.u(x, tt + d) - rod.u(x, tt - d)) / (2 * d)
    assert np.max(np.abs(-ux - rod.P(x, tt))) < 1e-5 * A20 * L
    assert np.max(np.abs(ut - rod.u_t(x, tt))) < 1e-5 * A20 * L
    # fast tabulated evaluator used inside the FD right-hand side
    xs = np.linspace(0.0, L, 41)
    ev = rod.force_evaluator(xs)
    t3 = np.linspace(0.0, 3.1 * L, 4001)
    err = np.max(np.abs(ev(t3) - rod.P(xs[:, None], t3[None, :])))
    assert err < 1e-11 * A20 * L
    assert ev(12.3).shape == xs.shape
    np.testing.assert_array_equal(ev(12.3), ev(np.array([12.3]))[:, 0])


# --------------------------------------------------------------------------
# split=True: u = u_rod (exact) + w (FD)
# --------------------------------------------------------------------------
# the paper's 20 G case (A20X, TSP) is shared with test_against_fd through helpers
TP = float(TSP[-1])

assert (L, LAM, Y0) == (PAPER_ND["L"], PAPER_ND["lam"], PAPER_ND["Y0"])


def test_split_straight_rod_is_exact():
    # Y0 = 0: f = 0, so w (the FD remainder) stays identically zero and the
    # outputs are the exact rod, through three reflections.
    ts = np.linspace(0.0, 3.2 * L, 801)
    r = fd_solve(L, LAM, 0.0, A20X, ts, n_cells=64, split=True)
    ex = straight_rod_step(L, LAM, A20X, ts)
    cf = straight_rod_exact(L, LAM, A20X, ts)
    assert np.all(r["midspan_deflection"] == 0.0)
    # w == 0 exactly: outputs are the closed form to the last bit
    for k in ("base_force", "head_force", "head_displacement", "midspan_force"):
        np.testing.assert_array_equal(r[k], cf[k])
        err = np.max(np.abs(r[k] - ex[k])) / np.max(np.abs(ex[k]))
        assert err < 1e-10, (k, err)
    np.testing.assert_allclose(r["base_displacement"], 0.5 * A20X * ts**2, rtol=1e-12, atol=1e-14)
    # and the remainder's RHS is exactly zero at any time
    s = make_system(L, LAM, 0.0, A20X, n_cells=64, split=True, t_max=3.2 * L)
    for t in (0.3, 17.0, 40.1, 77.7):
        dq = s.rhs(t, s.initial_state())
        assert np.all(dq[s.sl_w] == 0.0) and np.all(dq[s.sl_vw] == 0.0)
        assert np.all(dq[s.sl_vy] == 0.0)


def test_split_rejects_callable_acceleration():
    with pytest.raises(NotImplementedError):
        fd_solve(L, LAM, Y0, lambda t: A20X, [0.0, 1.0], n_cells=16, split=True)


@pytest.mark.verification  # the FD reference at 64-128 cells over the paper's window
def test_split_clamped_agrees_with_unsplit():
    ts = np.linspace(0.0, TP, 266)
    r0 = fd_solve(L, LAM, Y0, A20X, ts, supports="clamped", n_cells=64)
    r1 = fd_solve(L, LAM, Y0, A20X, ts, supports="clamped", n_cells=64, split=True)
    pk = np.max(np.abs(r0["midspan_deflection"]))
    assert np.max(np.abs(r1["midspan_deflection"] - r0["midspan_deflection"])) < 1e-4 * pk
    # both O(h^2)-consistent with the same continuum forces: differ by the
    # unsplit scheme's kink error (~1e-2 of peak at N = 64)
    pk = np.max(np.abs(r0["base_force"]))
    assert np.max(np.abs(r1["base_force"] - r0["base_force"])) < 3e-2 * pk


@pytest.fixture(scope="module")
def paper_runs():
    # helpers.paper_fd caches per process (xdist may interleave modules, which re-runs a
    # module fixture) and reads the 256-cell levels from tests/data
    assert (L, LAM, Y0) == (PAPER_ND["L"], PAPER_ND["lam"], PAPER_ND["Y0"])
    return {
        (n, split): paper_fd("pinned", n, 1, split)
        for n in (64, 128, 256)
        for split in (False, True)
    }


def _rel_orders(runs, key):
    ns = sorted(runs)
    pk = np.max(np.abs(runs[ns[-1]][key]))
    d = [np.max(np.abs(runs[ns[i + 1]][key] - runs[ns[i]][key])) / pk for i in range(len(ns) - 1)]
    return d, [np.log2(d[i] / d[i + 1]) for i in range(len(d) - 1)]


@pytest.mark.verification  # the paper's case at 64-256 cells
def test_split_matches_unsplit_deflection(paper_runs):
    # Same continuum problem, same bending scheme: the deflections agree far
    # inside the unsplit scheme's own discretisation error at N = 256.
    un = {n: paper_runs[n, False] for n in (64, 128, 256)}
    d_un, _ = _rel_orders(un, "midspan_deflection")
    r0, r1 = paper_runs[256, False], paper_runs[256, True]
    pk = np.max(np.abs(r0["midspan_deflection"]))
    diff = np.max(np.abs(r1["midspan_deflection"] - r0["midspan_deflection"])) / pk
    print(
        f"20G pinned N=256 split vs unsplit midspan_deflection {diff:.2e} "
        f"(unsplit 128-256 {d_un[1]:.2e})"
    )
    assert diff < 1e-4
    assert diff < d_un[1]
    # energy balance of the split scheme is O(h^2) (3e-6 at N = 256), not exact
    W = r1["work"]
    assert np.max(np.abs(r1["energy"] - W)) / np.max(np.abs(W)) < 1e-5


@pytest.mark.verification  # the paper's case at 64-256 cells
def test_split_grid_convergence_forces(paper_runs):
    # With the exact rod carrying the onset kinks, the pointwise force error
    # converges at ~h^1.25 on N = 64, 128, 256 (unsplit: h^0.4-0.75).  Not
    # h^2: the remainder force inherits a jump in its second derivative along
    # the characteristics (nonlinear coupling), dispersed by the discrete wave
    # equation (N = 512, 1024 measured: base ~h^1.1, head ~h^0.3-0.8).
    sp = {n: paper_runs[n, True] for n in (64, 128, 256)}
    un = {n: paper_runs[n, False] for n in (64, 128, 256)}
    for key in ("base_force", "head_force", "midspan_force", "midspan_deflection"):
        d, p = _rel_orders(sp, key)
        du, pu = _rel_orders(un, key)
        print(
            f"20G pinned {key}: split diffs/peak {d[0]:.2e} {d[1]:.2e} order {p[0]:.2f}; "
            f"unsplit {du[0]:.2e} {du[1]:.2e} order {pu[0]:.2f}"
        )
        if key == "midspan_deflection":
            assert p[0] > 1.8
        else:
            assert p[0] > 1.0
            assert p[0] > pu[0] + 0.4
            assert d[1] < 0.75 * du[1]


# --------------------------------------------------------------------------
# split=True, axial_refine=r: remainder w on an r-times finer grid
# --------------------------------------------------------------------------
@pytest.mark.parametrize("supports", ["pinned", "clamped"])
def test_spline_slope_operator(supports):
    rng = np.random.default_rng(1)
    s = make_system(
        L, LAM, Y0, A20X, supports=supports, n_cells=16, split=True, t_max=1.0, axial_refine=4
    )
    y = rng.standard_normal((17, 3))
    y[0] = y[-1] = 0.0
    v = rng.standard_normal((s.Nw, 3))
    # slopes_T is the exact transpose of slopes (the y-force is its adjoint)
    lhs = np.sum(s.slopes(y) * v, axis=0)
    rhs = np.sum(y * s.slopes_T(v), axis=0)
    np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-12 * np.max(np.abs(lhs)))
    np.testing.assert_allclose(s.slopes(y[:, 0]), s.slopes(y)[:, 0], rtol=0, atol=1e-14)
    # spline slopes of the initial shape are far more accurate (O(h^4)) than the
    # cell differences of the r = 1 scheme (O(h^2) at the cell midpoints)
    s64 = make_system(
        L, LAM, Y0, A20X, supports=supports, n_cells=64, split=True, t_max=1.0, axial_refine=4
    )
    k = np.pi / L
    dy0 = (
        (lambda x: Y0 * k * np.cos(k * x))
        if supports == "pinned"
        else (lambda x: Y0 * k * np.sin(2 * k * x))
    )
    y0 = s64.y0
    e_spline = np.max(np.abs(s64.slopes(y0) - dy0(s64.xm)))
    e_diff = np.max(np.abs(np.diff(y0) / s64.h - dy0(0.5 * (s64.x[1:] + s64.x[:-1]))))
    print(f"{supports}: slope error spline {e_spline:.1e}, cell differences {e_diff:.1e}")
    assert e_spline < 1e-5 * Y0 * k
    assert e_spline < 0.05 * e_diff


@pytest.mark.parametrize("supports", ["pinned", "clamped"])
def test_refined_split_free_vibration_energy(supports):
    # a = 0: the rod part vanishes and the refined split scheme is exactly
    # Lagrangian (slope operator and its transpose), so the discrete energy is
    # conserved from a perturbed state to the integrator's tolerance.
    s = make_system(
        L, LAM, Y0, 0.0, supports=supports, n_cells=16, split=True, t_max=60.0, axial_refine=3
    )
    q = s.initial_state()
    q[s.sl_y] += 0.5 * np.sin(2 * np.pi * s.x[1:-1] / L)
    q[s.sl_vw] = 0.01 * s.xw[1:] / L
    ts = np.linspace(0.0, 60.0, 301)
    r = fd_solve(
        L, LAM, Y0, 0.0, ts, supports=supports, n_cells=16, split=True, axial_refine=3, q_init=q
    )
    E = r["energy"]
    assert E[0] > 1e-4
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-8


def test_refined_split_straight_rod_is_exact():
    ts = np.linspace(0.0, 3.2 * L, 401)
    r = fd_solve(L, LAM, 0.0, A20X, ts, n_cells=16, split=True, axial_refine=4)
    cf = straight_rod_exact(L, LAM, A20X, ts)
    for k in ("base_force", "head_force", "head_displacement", "midspan_force"):
        np.testing.assert_array_equal(r[k], cf[k])


@pytest.mark.verification  # the paper's case at 64-256 cells
def test_refined_split_grid_convergence_forces(paper_runs):
    # The remainder's dispersion error dominates the split scheme's force error;
    # on an axial grid 4x finer (w: 256..1024 cells, y: N = 64..256) the base and
    # mid-span forces converge at ~h^2 (1.8 here; 2.1 on 128-256-512), with N = 256
    # about 6e-4 of the peak from the converged value.  The head force stays ~h^1
    # (corner of the characteristics at the pinned, mass-loaded end).
    rf = {n: paper_fd("pinned", n, 4) for n in (64, 128, 256)}
    sp = {n: paper_runs[n, True] for n in (64, 128, 256)}
    for key in ("base_force", "midspan_force", "head_force", "midspan_deflection"):
        d, p = _rel_orders(rf, key)
        d1, _ = _rel_orders(sp, key)
        print(
            f"20G pinned {key}: split r=4 diffs/peak {d[0]:.2e} {d[1]:.2e} order {p[0]:.2f} "
            f"(r=1 128-256 {d1[1]:.2e})"
        )
        if key in ("base_force", "midspan_force"):
            assert p[0] > 1.6
            assert d[1] < 0.65 * d1[1]
        elif key == "head_force":
            assert d[1] < d1[1]
        else:
            assert p[0] > 1.8
    # same deflection as r = 1 within the two O(h^2) errors (~1.4e-5 and ~2.3e-5
    # of the peak at N = 256: the spline slopes change the error constant)
    pk = np.max(np.abs(sp[256]["midspan_deflection"]))
    diff = np.max(np.abs(rf[256]["midspan_deflection"] - sp[256]["midspan_deflection"])) / pk
    print(f"N=256 midspan_deflection r=4 vs r=1 {diff:.2e}")
    assert diff < 5e-5


@pytest.mark.parametrize("split", [False, True])
def test_fields_agree_with_the_point_outputs(split):
    """The span-wise fields (force and curvature change at the bending nodes) reproduce the
    point outputs: the mid-span curvature change exactly (the same nodal stencil), the base
    and head forces exactly (they are the fields' ends), and the mid-span force exactly when
    unsplit (the same mean of the two staggered forces); split, the exact rod force enters
    at L/2 instead of as the mean of its two staggered values: the same, as the rod force is
    piecewise linear in x, except in a cell a wave front is crossing (measured 1e-16 at
    these times; tolerance 1e-4 of peak for a front's kink inside the mid-span cell)."""
    ts = np.linspace(0.0, 20.0, 11)
    r = fd_solve(
        L, LAM, Y0, A20, ts, supports="clamped", n_cells=32, split=split, axial_refine=1 + split
    )
    m = 16
    P, kap = r["force_field"], r["curvature_change_field"]
    assert P.shape == kap.shape == (33, ts.size) and r["x"][m] == pytest.approx(L / 2)
    np.testing.assert_array_equal(kap[m], r["midspan_curvature_change"])
    np.testing.assert_array_equal(P[0], r["base_force"])
    np.testing.assert_array_equal(P[-1], r["head_force"])
    peak = np.max(np.abs(r["midspan_force"]))
    tol = 1e-4 if split else 1e-12
    np.testing.assert_allclose(P[m], r["midspan_force"], atol=tol * peak)
