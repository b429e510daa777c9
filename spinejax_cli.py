"""Launcher of the ``spinejax`` console script (and ``python -m spinejax_cli``).

It lives outside the ``spinejax`` package because it must set the process environment
before JAX and equinox are imported, and importing anything under ``spinejax`` imports them.
Importing ``spinejax`` itself changes no environment (only x64 mode, documented there).
"""

from __future__ import annotations

import os
import sys

#: XLA's CPU compiler settings by command (after the user's XLA_FLAGS, and only where they
#: name none of these flags). A command's first run compiles its programs, and the compile
#: is most of a cold start. The single solves of ``simulate`` and ``paper`` run for tens of
#: milliseconds: the classic emitters at LLVM -O0 compile the 32/32-mode solve in a quarter
#: of the default time and run it ~1.6x slower (37 -> ~60 ms). The commands that run long
#: (``fit``, ``mc``, ``sensitivity``, ``design``) keep the run time of XLA's defaults with the
#: classic emitters without LLVM's expensive passes, at about half the compile time.
#: Either way the arithmetic is IEEE (no fast-math, as XLA's default), so results differ
#: from XLA's defaults by round-off only.
COMPILE_FLAGS = {
    "simulate": "--xla_cpu_use_fusion_emitters=false --xla_backend_optimization_level=0",
    "paper": "--xla_cpu_use_fusion_emitters=false --xla_backend_optimization_level=0",
}
RUNTIME_FLAGS = "--xla_cpu_use_fusion_emitters=false --xla_llvm_disable_expensive_passes=true"
_COMPILER_SETTINGS = (
    "xla_cpu_use_fusion_emitters",
    "xla_backend_optimization_level",
    "xla_llvm_disable_expensive_passes",
)


def command_of(argv: list[str]) -> str | None:
    """The command a ``spinejax`` command line names (its first word that is not an
    option), or None."""
    return next((a for a in argv if not a.startswith("-")), None)


def configure_environment(environ=os.environ, command: str | None = None) -> None:
    """The CLI process's settings, each kept when the user already set it:

    - ``EQX_ON_ERROR=nan``: equinox's runtime checks are host callbacks otherwise, and JAX
      never stores a program with a host callback in its persistent compilation cache (nor
      can ``jax.export`` store it: ``spinejax._programs``). The solves hold none whatever
      the mode (``spinejax._checks``); this covers any other check of the libraries'. The
      CLI validates its inputs on the host first, and a NaN is reported as a failed solve.
      The Python API keeps equinox's default.
    - one XLA CPU device per core (``--xla_force_host_platform_device_count``), so
      ``spinejax mc`` / ``sensitivity`` run one solve per core (faster on a CPU than a
      vmapped batch on one device); accelerators are unaffected.
    - for a known ``command``, XLA's CPU compiler settings for it (``COMPILE_FLAGS``,
      ``RUNTIME_FLAGS``), unless the user's XLA_FLAGS name any of them.
    """
    environ.setdefault("EQX_ON_ERROR", "nan")
    flags = environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" not in flags:
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
        flags = f"{flags} --xla_force_host_platform_device_count={n or 1}".strip()
    if command is not None and not any(f in flags for f in _COMPILER_SETTINGS):
        flags = f"{flags} {COMPILE_FLAGS.get(command, RUNTIME_FLAGS)}"
    if flags != environ.get("XLA_FLAGS", ""):
        environ["XLA_FLAGS"] = flags


def main() -> int:
    if "jax" not in sys.modules:
        configure_environment(command=command_of(sys.argv[1:]))
    # imported only now: importing spinejax imports JAX, which reads the environment once
    from spinejax._cli import main as cli_main

    return cli_main()


if __name__ == "__main__":
    sys.exit(main())
