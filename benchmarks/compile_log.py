"""A pytest plugin that records what a test run compiles and what each test file costs in
CPU time, for any commit of this project (it lives outside tests/ and needs nothing there):

    SPINEJAX_COMPILE_LOG=DIR PYTHONPATH=benchmarks python -m pytest -p compile_log ...
    python benchmarks/suite_report.py DIR

Each process (the controller and every xdist worker: ``-p`` is passed on to them) writes
``DIR/<pid>.jsonl``, one line a record:

- ``compile``: one XLA compile (a wrapper around ``jax._src.compiler.
  backend_compile_and_load``, through which every compile of a jit, a pmap, an eager op or
  a cache miss passes; persistent-cache hits do not): the module's name, a sha256 of its
  StableHLO text without debug locations (the same program compiled twice, in two workers
  or two tests, has the same fingerprint), whether it holds a ``while`` (an ODE solve, a
  fit, a scan: the programs that cost seconds, unlike the eager ops' microsecond ones),
  whether it carries host callbacks (JAX's persistent cache never stores those), the
  compile's wall and CPU seconds (this process's CPU clock: XLA compiles in the calling
  process, so another process's load does not inflate it as it does wall time), and the
  test that was running.
- ``test``: one test's phases (setup + call + teardown; fixtures are charged to the first
  test that needs them): the process's CPU seconds and its waited-for children's (the
  CLI and notebook subprocesses), wall seconds, outcome, and the ``verification`` marker.

Counts and CPU seconds are the measures to compare on a shared, loaded machine; wall time
is not (``benchmarks/suite_time.sh`` times whole runs for a quiet one).
"""

from __future__ import annotations

import hashlib
import json
import os
import resource
import time

import pytest

_DIR = os.environ.get("SPINEJAX_COMPILE_LOG")
_out = None


def _write(record: dict) -> None:
    global _out
    if _out is None:
        os.makedirs(_DIR, exist_ok=True)  # type: ignore[arg-type]
        _out = open(os.path.join(_DIR, f"{os.getpid()}.jsonl"), "a")  # type: ignore[arg-type]  # noqa: SIM115
    _out.write(json.dumps(record) + "\n")
    _out.flush()


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def pytest_configure(config):
    if not _DIR:
        return
    from jax._src import compiler

    inner = compiler.backend_compile_and_load
    if getattr(inner, "_spinejax_logged", False):
        return

    def logged(backend, module, executable_devices, options, host_callbacks, *a, **kw):
        name = str(module.operation.attributes["sym_name"]).strip('"')
        text = module.operation.get_asm(enable_debug_info=False)
        fingerprint = hashlib.sha256(text.encode()).hexdigest()[:20]
        c0, w0 = time.process_time(), time.perf_counter()
        try:
            return inner(backend, module, executable_devices, options, host_callbacks, *a, **kw)
        finally:
            _write(
                dict(
                    kind="compile",
                    name=name,
                    fingerprint=fingerprint,
                    loop="stablehlo.while" in text,
                    callbacks=len(host_callbacks) > 0 or "callback" in text,
                    size=len(text),
                    cpu=time.process_time() - c0,
                    wall=time.perf_counter() - w0,
                    test=os.environ.get("PYTEST_CURRENT_TEST", "").rsplit(" ", 1)[0],
                )
            )

    logged._spinejax_logged = True  # type: ignore[attr-defined]
    compiler.backend_compile_and_load = logged


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    if not _DIR:
        yield
        return
    c0, k0, w0 = time.process_time(), _children_cpu(), time.perf_counter()
    outcomes = []
    item._spinejax_outcomes = outcomes
    yield
    _write(
        dict(
            kind="test",
            nodeid=item.nodeid,
            file=item.path.name,
            cpu=time.process_time() - c0,
            children_cpu=_children_cpu() - k0,
            wall=time.perf_counter() - w0,
            outcome="/".join(outcomes),
            verification=item.get_closest_marker("verification") is not None,
        )
    )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if hasattr(item, "_spinejax_outcomes") and (report.when == "call" or report.failed):
        item._spinejax_outcomes.append(f"{report.when}:{report.outcome}")
