import os
import shutil
import tempfile

import pytest

# ---- XLA's CPU compiler, set for a compile-bound suite (before JAX starts a backend) ----
# Most of this suite's time is XLA compiling solves (~6-8 s a program on the 2-core CI VM;
# a test that runs 5 programs for a few ms each is ~50 s of compiling). Two flags cut that:
# the classic loop emitters instead of the new MLIR fusion emitters, and LLVM's optimisation
# level 0. Measured on that VM with the same tests: test_model_gradients.py's vmap-of-grad
# 84.5 -> 46.5 s, test_exact.py 67.7 -> 45.6 s; a 32/32-mode solve compiles in 2.2 s
# instead of 7.2 s and runs 1.6x slower, so the runtime-bound tests (the NUTS posterior,
# the coverage study) run slower, and the clean-clone CI still went from 34 to 21.5 min.
# (Classic emitters without LLVM's expensive passes keep the run time, but compiled slower
# and the whole CI was slower with them.) The programs are the same HLO in IEEE arithmetic
# without fast-math either way (XLA's default), so every tolerance below means what it
# says. The library, the CLI and benchmarks/ keep XLA's defaults; a user's own XLA_FLAGS
# come first and are kept. The two tests that run long rather than compile much (the NUTS
# posterior, the coverage study) run in a subprocess with XLA's defaults instead
# (helpers.run_runtime_bound): 121 + 77 s there against 234 + 194 s under these flags.
TEST_XLA_FLAGS = "--xla_cpu_use_fusion_emitters=false --xla_backend_optimization_level=0"
# The user's own, kept for the runtime-bound tests' subprocesses (helpers.run_runtime_bound);
# set by the controller before it appends, inherited unchanged by the xdist workers.
os.environ.setdefault("SPINEJAX_TEST_USER_XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
if "xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {TEST_XLA_FLAGS}".strip()

import jax  # noqa: E402

# Strict mode: the science is float64, silent rank promotion hides shape bugs, and strict
# dtype promotion makes every mixing of dtypes (a float32 batch meeting a float64 constant,
# an int array meeting a float) an error instead of a silent cast.
jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")
jax.config.update("jax_numpy_dtype_promotion", "strict")

# ---- the CLI's compilation cache: one new folder per test run ----------------------------
# spinejax._cli.main turns on JAX's persistent compilation cache (enable_compilation_cache,
# default ~/.cache/spinejax/jax) for the rest of the process, so the in-process CLI, fit and
# posterior tests used to switch their xdist worker to the user's home cache: those tests,
# and every later file on that worker, read a warm home cache and wrote into it. Its
# SPINEJAX_CACHE_DIR points instead at a folder made for this run (by the controller, before
# the workers start; they inherit it through the environment) and removed after it: no test
# depends on a warm cache, and the user's cache is neither read nor written. Measured, this
# changes no time: JAX stores no program with a host callback, which equinox's runtime
# checks are (EQX_ON_ERROR is left at its default here), so nearly all solves, grads and
# jacfwds are not stored, and only small programs were found in the home cache (test_cli.py
# -n 0: 32 hits saving 0.1 s of compile with the warm home cache, 172 s; 188 s with the new
# folder, within this machine's noise). For the same reason a persistent cache switched on
# for the whole suite would save nothing measurable (measured in test_model_gradients.py
# and test_tangent.py: 0.1 s); it is not.
_RUN_CACHE = "SPINEJAX_TEST_RUN_CACHE"
if _RUN_CACHE not in os.environ:
    os.environ[_RUN_CACHE] = tempfile.mkdtemp(prefix="spinejax-test-jax-cache-")
    _OWN_CACHE = True
else:
    _OWN_CACHE = False
os.environ["SPINEJAX_CACHE_DIR"] = os.environ[_RUN_CACHE]


def pytest_unconfigure(config):
    if _OWN_CACHE:
        shutil.rmtree(os.environ[_RUN_CACHE], ignore_errors=True)


@pytest.fixture(scope="session")
def paper():
    import spinejax as sj

    return sj.Properties.paper_1970()


@pytest.fixture(scope="session")
def straight(paper):
    """The paper's column made straight (Y0 = 0): the case with closed-form answers."""
    return paper.replace(Y0=0.0)


# ---- uncertainty and sensitivity (tests/test_uq.py, tests/test_sensitivity.py) ----
# Every model run there uses this one small configuration (8 ms, 6 axial / 3 bending modes,
# 33 saved times) with chunks of 16, so the sharded solve compiles once per process.
_UQ_SMALL_MODEL = """
[model]
t_end = "8 ms"
n_save = 33
n_axial = 6
n_bending = 3
rtol = 1e-9
max_steps = 300
"""


@pytest.fixture(scope="session")
def uq_small():
    """``small(body, outputs=...)``: the TOML text of an uncertainty spec on the small
    model, ``body`` (dedented) holding its other tables."""
    import textwrap

    def small(body: str, outputs='["peak_stress_total", "peak_stress_bending", "dri"]') -> str:
        return f"outputs = {outputs}\n" + _UQ_SMALL_MODEL + textwrap.dedent(body)

    return small


# ---- scheduling -------------------------------------------------------------------------
# `--dist loadfile` hands whole files to the workers in collection order, and a file handed
# out last can leave the other worker idle for minutes (measured: 113 s of 1310 on two
# workers). Handing out the longest files first (longest first is the classic
# list-scheduling rule) shortens the tail. The order inside a file is kept. Seconds each
# file took in a full run on the 2-core CI VM (2 workers, 2026-12-17: 1,294 s of test time
# in 774 s of wall time), with the posterior and coverage tests in their subprocesses.
_LONGEST_FIRST = (
    "test_fit.py",  # 216
    "test_posterior.py",  # 137
    "test_reference_fd.py",  # 103
    "test_notebooks.py",  # 98
    "test_model_gradients.py",  # 89
    "test_stress.py",  # 74
    "test_cli.py",  # 74
    "test_interrupts.py",  # 68 alone (-n 0) on the shared dev VM, added after the run
    "test_uq.py",  # 62
    "test_model_dynamics.py",  # 48
    "test_refinements.py",  # 47
    "test_tangent.py",  # 46
    "test_profiles.py",  # 41
    "test_programs.py",  # 37 alone (-n 0), added after the run
    "test_exact.py",  # 40
    "test_packed.py",  # 39
    "test_seat.py",  # 33
    "test_eccentricity.py",  # 25
)


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(_LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: file order kept
