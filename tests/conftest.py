import os
import shutil
import tempfile

import pytest

# ---- XLA's CPU compiler, set for a compile-bound suite (before JAX starts a backend) ----
# Most of this suite's time is tracing and compiling solves, for tests that then run a few
# milliseconds. XLA's classic CPU emitters at LLVM's optimisation level 0 compile a solve in
# a quarter of the time of XLA's defaults and run it 1.6-3x slower. The programs are the
# same HLO in IEEE arithmetic without fast-math either way (XLA's default), so every
# tolerance below means what it says; `SPINEJAX_TEST_XLA=default` runs the suite at XLA's
# defaults instead (checked: it passes so too), `=fast` with the classic emitters without
# LLVM's expensive passes (half the default compile, the default run time). The library,
# the CLI and benchmarks/ keep XLA's defaults; a user's own XLA_FLAGS come first and are
# kept. The tests that run long rather than compile much (the NUTS posterior, the coverage
# study, a profile of the coupled eigenproblem) run in a subprocess with the `fast` flags
# after the user's (helpers.run_runtime_bound): measured for the posterior, 96 CPU s there
# against 131 at XLA's defaults and ~230 under `o0` (its run time tripled).
_FLAGS = {
    "o0": "--xla_cpu_use_fusion_emitters=false --xla_backend_optimization_level=0",
    "fast": "--xla_cpu_use_fusion_emitters=false --xla_llvm_disable_expensive_passes=true",
    "default": "",
}
TEST_XLA_FLAGS = _FLAGS[os.environ.get("SPINEJAX_TEST_XLA", "o0")]
# The runtime-bound subprocesses' flags (helpers.run_runtime_bound): the user's own and
# `fast`; set by the controller before it appends, inherited unchanged by the xdist workers.
os.environ.setdefault(
    "SPINEJAX_TEST_RUNTIME_XLA_FLAGS", f"{os.environ.get('XLA_FLAGS', '')} {_FLAGS['fast']}".strip()
)
if TEST_XLA_FLAGS and TEST_XLA_FLAGS.split()[0] not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {TEST_XLA_FLAGS}".strip()

# ---- one compilation cache for the run's processes ---------------------------------------
# JAX's persistent compilation cache in one folder for this run: made by the controller
# before the xdist workers start, inherited by them and by every subprocess a test starts
# (the CLI, the notebooks, the runtime-bound studies) through the environment, removed after
# the run. A program compiled by one process is loaded by the next that needs it (the same
# canonical solve in two workers, a CLI subprocess after the in-process runs). It can store
# the solves because they hold no host callback (spinejax._checks), although equinox's
# runtime checks raise here (EQX_ON_ERROR is left at its default). The cache key holds the
# program, the XLA flags and the versions, so no test depends on a warm cache, and a
# stale entry cannot be loaded. The CLI's own cache (SPINEJAX_CACHE_DIR: its compiled and
# traced programs) is the same folder, so the user's ~/.cache is neither read nor written.
# SPINEJAX_TEST_CACHE=DIR keeps the cache in DIR across runs instead (a developer's
# repeated runs of the fast tier then compile only what an edit changed).
_RUN_CACHE = "SPINEJAX_TEST_RUN_CACHE"
if _RUN_CACHE not in os.environ:
    kept = os.environ.get("SPINEJAX_TEST_CACHE")
    if kept:
        os.makedirs(kept, exist_ok=True)
    os.environ[_RUN_CACHE] = kept or tempfile.mkdtemp(prefix="spinejax-test-jax-cache-")
    _OWN_CACHE = not kept
else:
    _OWN_CACHE = False
os.environ["SPINEJAX_CACHE_DIR"] = os.environ[_RUN_CACHE]
os.environ["JAX_COMPILATION_CACHE_DIR"] = os.environ[_RUN_CACHE]
# programs that compile in under 0.5 s (the eager ops, small jits) cost more to store and
# look up than to compile again
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.5")

import jax  # noqa: E402

# Strict mode: the science is float64, silent rank promotion hides shape bugs, and strict
# dtype promotion makes every mixing of dtypes (a float32 batch meeting a float64 constant,
# an int array meeting a float) an error instead of a silent cast.
jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")
jax.config.update("jax_numpy_dtype_promotion", "strict")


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
# list-scheduling rule) shortens the tail. The order inside a file is kept. CPU seconds each
# file took in a full run on the 2-core VM (both tiers, its tests' and their subprocesses',
# benchmarks/suite_report.py; 2026-12-25 at 60027ca: 1178 CPU s, 729 s of wall on a busy
# machine); the fast tier keeps the same order. A file left out of the list runs after it.
_LONGEST_FIRST = (
    "test_specimens.py",  # 158: the joint fit, its coverage, the joint model
    "test_docs.py",  # 116: the site with the four notebooks
    "test_fit.py",  # 105
    "test_posterior.py",  # 80
    "test_components.py",  # 76
    "test_model_gradients.py",  # 74
    "test_uq.py",  # 49
    "test_profiles.py",  # 44
    "test_cli.py",  # 41
    "test_seat.py",  # 36
    "test_model_dynamics.py",  # 34
    "test_tangent.py",  # 34
    "test_exact.py",  # 33
    "test_interrupts.py",  # 32
    "test_packed.py",  # 31
    "test_refinements.py",  # 25
    "test_accuracy.py",  # 24
    "test_stress.py",  # 23
    "test_reporting.py",  # 20
    "test_programs.py",  # 18
    "test_design.py",  # 16
    "test_failures.py",  # 16
    "test_eccentricity.py",  # 15
    "test_sensitivity.py",  # 13
    "test_api_errors.py",  # 12
)


def pytest_collection_modifyitems(config, items):
    if os.environ.get(_RECORD):  # a recording run: only the tests that feed the tables
        kept = [item for item in items if "measured" in getattr(item, "fixturenames", ())]
        config.hook.pytest_deselected(items=[i for i in items if i not in kept])
        items[:] = kept
    rank = {name: i for i, name in enumerate(_LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: file order kept


# ---- the verification tables' measured values -------------------------------------------
# The docs' verification tables (docs/model.md, docs/refinements.md, docs/components.md)
# give each check's tolerance and what it measured. The test that makes the check states
# both through this fixture: ``measured(key, value, tol, lo=None)`` asserts ``value <= tol``
# and ``value >= lo`` (``tol=None``: no upper bound; a value the table reports, bounded
# otherwise or not at all). In a recording run
# (``python benchmarks/verification.py``, which sets SPINEJAX_RECORD_MEASURED=DIR and runs
# only the tests that take this fixture) each process appends its values to DIR/<pid>.jsonl;
# the script merges them into benchmarks/results/verification.json and docs/tables.py writes
# the tables from it, so a table's numbers are the tests' own. In every other run a key the
# record lacks, or bounds that differ from the recorded ones, fail the test: the tables
# cannot state a bound the tests no longer hold (tests/test_doc_examples.py checks the other
# way: each recorded check's test is still there and still records it).
_RECORD = "SPINEJAX_RECORD_MEASURED"
_RECORDED = os.path.join(
    os.path.dirname(__file__), "..", "benchmarks", "results", "verification.json"
)


@pytest.fixture(scope="session")
def _recorded_checks() -> dict:
    import json

    if os.environ.get(_RECORD):
        return {}  # a recording run writes the record; it need not read one
    try:
        with open(_RECORDED) as f:
            return json.load(f)["checks"]
    except (OSError, ValueError, KeyError) as e:
        pytest.fail(f"cannot read {_RECORDED} ({e}): run python benchmarks/verification.py")


@pytest.fixture
def measured(request, _recorded_checks):
    import json
    import math

    folder = os.environ.get(_RECORD)

    def record(key: str, value, tol: float | None = None, lo: float | None = None) -> None:
        value = float(value)
        tol, lo = (None if b is None else float(b) for b in (tol, lo))
        assert math.isfinite(value), f"{key}: measured {value}"
        if tol is not None:
            assert value <= tol, f"{key}: measured {value:.3g}, tolerance {tol:.3g}"
        if lo is not None:
            assert value >= lo, f"{key}: measured {value:.3g}, lower bound {lo:.3g}"
        if not folder:
            stored = _recorded_checks.get(key)
            recorded = None if stored is None else (stored["tol"], stored.get("lo"))
            assert recorded == (tol, lo), (
                f"{key}: bounds (tol, lo) = {(tol, lo)} are not the recorded "
                f"{'(none recorded)' if stored is None else recorded}: run "
                "python benchmarks/verification.py, then python docs/tables.py"
            )
        else:
            line = dict(key=key, value=value, tol=tol, lo=lo, test=request.node.nodeid)
            with open(os.path.join(folder, f"{os.getpid()}.jsonl"), "a") as f:
                f.write(json.dumps(line) + "\n")

    return record
