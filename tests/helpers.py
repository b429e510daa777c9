"""Test helpers shared by the test files: tree comparison, central differences, the
straight rod's axial roots by brentq, the small solve settings of the quick tests, and the
console script run and interrupted at a chosen moment."""

import functools
import hashlib
import math
import os
import pty
import re
import select
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from scipy.optimize import brentq

import spinejax as sj

# The quick solves of the batching, recompile and failure tests: 10 ms at 6 saved times,
# 5 axial / 3 bending modes (a Dopri8 solve of the paper's column takes 14 steps).
SHORT = sj.SolveOptions(duration="10 ms", n_save=6, n_axial=5, n_bending=3)


def run_runtime_bound(*args: str) -> subprocess.CompletedProcess:
    """``python *args`` for work that runs long rather than compiles much (a NUTS posterior,
    a coverage study), with the user's XLA_FLAGS and the classic emitters without LLVM's
    expensive passes instead of the suite's LLVM -O0 (tests/conftest.py), under which
    compiled code runs 1.6-3.5x slower: half XLA's default compile time at its run time.
    The arithmetic is the same either way (IEEE, no fast-math). Asserts that it succeeded;
    returns the finished process (stdout and stderr as text)."""
    env = dict(os.environ, XLA_FLAGS=os.environ["SPINEJAX_TEST_RUNTIME_XLA_FLAGS"])
    proc = subprocess.run(
        [sys.executable, *args], env=env, capture_output=True, text=True, timeout=900
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


#: This tree's launcher, run by path: the installed console script is a copy of it made at
#: install time (hatch's force-include), stale after an edit until a reinstall.
LAUNCHER = Path(__file__).resolve().parents[1] / "spinejax_cli.py"


def thread_count(pid: int) -> int:
    """The threads of process ``pid`` (Linux /proc; 0 once it is gone)."""
    try:
        return len(os.listdir(f"/proc/{pid}/task"))
    except OSError:
        return 0


def interrupt_cli(
    argv: list[str], cwd: Path, at: Callable[[int, str], bool], **env: str
) -> tuple[int, list[str], float]:
    """Run ``spinejax *argv`` (``LAUNCHER``) in ``cwd``, ``env`` added to the environment,
    with stderr on a pseudo-terminal (the CLI prints its status lines and progress bars
    only to a terminal); send SIGINT as soon as ``at(pid, stderr so far)`` holds (polled
    every 10 ms). Returns the exit status, the stderr lines written after the signal and
    the seconds from the signal to the exit."""
    master, slave = pty.openpty()
    text, sent_at, mark = "", None, 0
    with tempfile.TemporaryFile() as stdout:
        proc = subprocess.Popen(
            [sys.executable, str(LAUNCHER), *argv],
            cwd=cwd,
            stdin=subprocess.DEVNULL,
            stdout=stdout,
            stderr=slave,
            env={**os.environ, **env},
        )
        os.close(slave)
        try:
            deadline = time.monotonic() + 300
            while time.monotonic() < deadline:
                if select.select([master], [], [], 0.01)[0]:
                    try:
                        chunk = os.read(master, 65536)
                    except OSError:  # EIO: every writer of the terminal is gone
                        chunk = b""
                    if not chunk:
                        break
                    text += chunk.decode(errors="replace")
                if sent_at is None and proc.poll() is None and at(proc.pid, text):
                    proc.send_signal(signal.SIGINT)
                    sent_at, mark = time.monotonic(), len(text)
            code = proc.wait(timeout=60)
            answered = time.monotonic()
        finally:
            if proc.poll() is None:
                proc.kill()
            os.close(master)
    assert sent_at is not None, f"the command ended before the moment (status {code}): {text}"
    after = text[mark:].replace("\x1b[2K", "")
    return code, [ln for ln in re.split(r"[\r\n]+", after) if ln.strip()], answered - sent_at


def tree_allclose(x, y, *, rtol=1e-8, atol=1e-12):
    lx, ly = jax.tree_util.tree_leaves(x), jax.tree_util.tree_leaves(y)
    if len(lx) != len(ly):
        return False
    return all(
        np.allclose(np.asarray(a), np.asarray(b), rtol=rtol, atol=atol) for a, b in zip(lx, ly)
    )


def central_difference(fn, x, t, h):
    """(fn(x + h t) - fn(x - h t)) / (2 h): the directional derivative of ``fn`` at ``x``
    along ``t``, with truncation error O(h^2)."""
    return (fn(x + h * t) - fn(x - h * t)) / (2 * h)


def finite_difference_jvp(fn, x, t, *, scale=None):
    """Central difference (fn(x + eps t) - fn(x - eps t)) / (2 eps), eps = sqrt(eps_mach) * scale.

    Central differences have truncation error O(eps^2) and round-off O(eps_mach / eps); with
    eps = sqrt(eps_mach) * scale both are ~1e-8 relative for smooth fn of unit scale."""
    x = jnp.asarray(x)
    if scale is None:
        scale = max(float(jnp.max(jnp.abs(x))), 1.0)
    eps = float(np.sqrt(np.finfo(np.float64).eps)) * scale
    return central_difference(fn, x, t, eps)


@eqx.filter_jit  # one small program per model (eager dispatch of the jvp costs more)
def power_balance(m, s, args):
    """The semi-discrete energy balance at the state ``s`` (the power-balance tests):
    (dE, work_rate, dissipated, ds) with ds the right-hand side, dE = d(kinetic + stored)/dt
    along it (a jvp of ``energy_terms``), the base's work rate (the work state's rate) and
    the dissipated power: the dissipation state's rate for a viscoelastic model (which
    includes modal damping and the dashpots), else modal damping's, the restraint dashpot's
    and the cushion damper's power from the state. The balance is dE = work_rate -
    dissipated, exactly for the discrete system."""
    from spinejax._model.dynamics import energy_terms, split_state, vector_field

    ds = vector_field(0.0, s, args)
    _, dE = jax.jvp(lambda x: sum(energy_terms(m, x)), (s,), (ds,))
    n = 2 * m.beta.shape[0] + 2 * m.n_bending
    if m.n_internal:
        return dE, ds[n + 2], ds[n + 3], ds
    W, Wd, Y, Yd, aux = split_state(m, s)
    diss = (
        jnp.sum(2 * m.zeta_a * m.omega_a * m.m * Wd**2)
        + jnp.sum(2 * m.zeta_b * m.omega_b * m.mb * Yd**2)
        + m.restraint.c * m.L * jnp.sum(Yd**2)
    )
    if m.seat_Wa is not None:  # the cushion's damper: c_c (V_s - V_b)^2
        diss = diss + m.seat.c * (s[-2] - aux[0]) ** 2
    return dE, ds[n + 2], diss, ds


def rod_roots(lam_bar, n):
    """The first ``n`` roots of beta tan beta = 1 / lam_bar (the straight rod with an end
    mass), by SciPy's brentq to xtol 1e-15, one per interval (k pi, (k + 1/2) pi)."""
    g = lambda b: b * math.tan(b) - 1.0 / lam_bar  # noqa: E731
    return np.array(
        [brentq(g, k * math.pi + 1e-12, (k + 0.5) * math.pi - 1e-12, xtol=1e-15) for k in range(n)]
    )


# The paper's 20 G case in the FD reference's non-dimensional units (length r, time r/c):
# L-bar / r, lambda = lam_bar L / r, Y0 / r, the 20 G acceleration, and 40 ms sampled at 1059
# points. tests/test_against_fd.py and tests/test_reference_fd.py both need its 256-cell
# refined split solution (~80 s): computed once per worker (the tests share an xdist group).
PAPER_ND = dict(L=34.15559772296015, lam=0.33 * 34.15559772296015, Y0=3.795066413662239)
A20X = 0.002093299208548005
TSP = np.linspace(0.0, 105.82, 1059)


#: (supports, n_cells, axial_refine, split) of the FD solutions read from tests/data instead
#: of solved (tests/make_fd_reference.py writes them): the 256-cell levels take minutes each,
#: and the 64- and 128-cell levels of the grid-convergence checks (test_reference_fd) ~1 min
#: of one core together, every run. A stored file is checked against the FD solver's
#: current source (``paper_fd``), so the checks prove what solving them would.
STORED_FD = (
    ("pinned", 256, 4, True),
    ("clamped", 256, 4, True),
    ("pinned", 256, 1, True),
    ("pinned", 256, 1, False),
    *(
        (s, n, r, split)
        for n in (64, 128)
        for s, r, split in (
            ("pinned", 4, True),
            ("pinned", 1, True),
            ("pinned", 1, False),
            ("clamped", 1, False),
        )
    ),
    ("clamped", 256, 1, False),
)
_DATA = Path(__file__).resolve().parent / "data"


def stored_fd_path(supports: str, n_cells: int, axial_refine: int, split: bool = True) -> Path:
    kind = f"r{axial_refine}" if split else "unsplit"
    return _DATA / f"paper_fd_{supports}_{n_cells}_{kind}.npz"


def fd_source_hash(supports: str, n_cells: int, axial_refine: int, split: bool = True) -> str:
    """sha256 of the FD solver's source (reference_fd.py, exact_rod.py), this file's case
    constants and the arguments: a stored solution is valid only for the code that made it."""
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for name in ("reference_fd.py", "exact_rod.py"):
        h.update((here / name).read_bytes())
    case = (PAPER_ND, A20X, TSP.tolist(), supports, n_cells, axial_refine, split)
    h.update(repr(case).encode())
    return h.hexdigest()


def paper_fd_compute(supports: str, n_cells: int, axial_refine: int, split: bool = True) -> dict:
    """Solve the FD reference on the paper's 20 G case at the times ``TSP`` (the split rod
    with the remainder on ``axial_refine`` x ``n_cells`` cells, or the unsplit scheme)."""
    from reference_fd import fd_solve

    p = PAPER_ND
    return fd_solve(
        p["L"],
        p["lam"],
        p["Y0"],
        A20X,
        TSP,
        supports=supports,
        n_cells=n_cells,
        split=split,
        axial_refine=axial_refine,
    )


@functools.cache
def paper_fd(supports: str, n_cells: int, axial_refine: int, split: bool = True) -> dict:
    """The FD reference on the paper's 20 G case at the times ``TSP``, cached per process
    (``fd_solve`` is deterministic in its arguments). The cases in ``STORED_FD`` are read
    from tests/data (their 1-D outputs), after checking that the file was made by the FD
    solver's current source; a stale file is an error, not a skip."""
    case = (supports, n_cells, axial_refine, split)
    if case not in STORED_FD:
        return paper_fd_compute(*case)
    path = stored_fd_path(*case)
    with np.load(path) as f:
        if str(f["source_hash"]) != fd_source_hash(*case):
            raise RuntimeError(
                f"{path.name} was made by another version of the FD solver or case: "
                "regenerate it with `python tests/make_fd_reference.py` and commit it"
            )
        return {k: f[k] for k in f.files if k != "source_hash"}


#: The FD solutions test_stress compares the span-wise maximum stress with: the paper's 20 G
#: case on 128 cells (axial remainder 4x refined) at 201 times over 40 ms, with the span
#: fields (the force and the curvature change at every node); ~12 s of one core each.
STRESS_FD_TIMES = np.linspace(0.0, 0.040, 201)  # s
STRESS_FD_CASE = dict(n_cells=128, split=True, axial_refine=4)


def stress_fd_args() -> tuple:
    """(L, lam, Y0, a, ts) of the stored stress FD solutions, non-dimensional, from the
    paper's preset (as test_stress reads them)."""
    import spinejax as sj

    p = sj.Properties.paper_1970()
    T, L, lam, Y0 = (float(v) for v in (p.time_unit, p.L_nd, p.lam_nd, p.Y0_nd))
    return L, lam, Y0, 20 * sj.G0 / float(p.accel_unit), STRESS_FD_TIMES / T


def _stress_fd_hash(supports: str) -> str:
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for name in ("reference_fd.py", "exact_rod.py"):
        h.update((here / name).read_bytes())
    L, lam, Y0, a, ts = stress_fd_args()
    h.update(repr((L, lam, Y0, a, ts.tolist(), supports, STRESS_FD_CASE)).encode())
    return h.hexdigest()


def stress_fd_path(supports: str) -> Path:
    return _DATA / f"stress_fd_{supports}_128_r4.npz"


def stress_fd_compute(supports: str) -> dict:
    from reference_fd import fd_solve

    fd = fd_solve(*stress_fd_args(), supports=supports, **STRESS_FD_CASE)
    return {k: np.asarray(fd[k]) for k in ("x", "force_field", "curvature_change_field")}


def stress_fd(supports: str) -> dict:
    """The stored stress FD solution (``stress_fd_compute``'s x, force_field and
    curvature_change_field), checked against the FD solver's current source and the
    case's arguments as ``paper_fd`` checks its files: a stale file is an error."""
    path = stress_fd_path(supports)
    with np.load(path) as f:
        if str(f["source_hash"]) != _stress_fd_hash(supports):
            raise RuntimeError(
                f"{path.name} was made by another version of the FD solver or case: "
                "regenerate it with `python tests/make_fd_reference.py stress` and commit it"
            )
        return {k: f[k] for k in f.files if k != "source_hash"}


def write_stress_fd(supports: str) -> Path:
    path = stress_fd_path(supports)
    np.savez_compressed(path, source_hash=_stress_fd_hash(supports), **stress_fd_compute(supports))
    return path
