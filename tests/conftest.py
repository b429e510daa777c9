import os
import shutil
import tempfile

import jax
import pytest

# Strict mode: the science is float64, silent rank promotion hides shape bugs, and strict
# dtype promotion makes every mixing of dtypes (a float32 batch meeting a float64 constant,
# an int array meeting a float) an error instead of a silent cast.
jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")
jax.config.update("jax_numpy_dtype_promotion", "strict")

# ---- one compilation cache per test run, shared by the xdist workers -------------------
# Most of the suite's time is XLA compiling solve, grad and jacfwd programs (~10 s each,
# almost independent of the mode counts), and several files compile the same ones. JAX's
# persistent compilation cache shares them between files and workers, but it stores no
# program with a host callback, which equinox's runtime checks are under its default
# EQX_ON_ERROR=raise. The tests therefore run with EQX_ON_ERROR=nan, as the command line does
# (spinejax_cli): no test relies on equinox raising (the library runs diffrax and optimistix
# with throw=False and reports a failed solve from its result code, which the SolveError
# tests check). Measured: tests/test_exact.py 118 s with an empty cache, 44 s with a warm
# one (the most cross-file sharing can give). The cache is a folder made for this run (by
# the controller, before the workers start; they inherit it through the environment) and
# removed after it, so no test depends on a warm cache and the user's cache is neither read
# nor written; SPINEJAX_CACHE_DIR points the in-process CLI's cache (enable_compilation_cache)
# at the same folder.
os.environ.setdefault("EQX_ON_ERROR", "nan")  # read by equinox at import: before spinejax
_RUN_CACHE = "SPINEJAX_TEST_RUN_CACHE"
if _RUN_CACHE not in os.environ:
    os.environ[_RUN_CACHE] = tempfile.mkdtemp(prefix="spinejax-test-jax-cache-")
    _OWN_CACHE = True
else:
    _OWN_CACHE = False
os.environ["SPINEJAX_CACHE_DIR"] = os.environ[_RUN_CACHE]
jax.config.update("jax_compilation_cache_dir", os.environ[_RUN_CACHE])
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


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
# list-scheduling rule) shortens the tail. The order inside a file is kept. Estimated
# total seconds per file, -n 0 on the CI machine (2026-12-16): the previous measurement
# less this session's measured savings (test_tangent 181 -> ~137: 208 -> 158 s under the
# same load; test_stress 166 -> ~146: -20 s on its gradient tests), the others as measured
# before (test_model_gradients: three small compiles fewer, no measurable change).
_LONGEST_FIRST = (
    "test_model_gradients.py",  # 295
    "test_fit.py",  # 233
    "test_model_dynamics.py",  # 172
    "test_reference_fd.py",  # 153
    "test_stress.py",  # ~146
    "test_tangent.py",  # ~137
    "test_cli.py",  # 133
    "test_notebooks.py",  # 133
    "test_seat.py",  # 118
    "test_posterior.py",  # 108
    "test_refinements.py",  # 107
    "test_uq.py",  # 88
    "test_packed.py",  # 75
    "test_profiles.py",  # 73
    "test_eccentricity.py",  # 66
    "test_pulses.py",  # ~42
)


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(_LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: file order kept
