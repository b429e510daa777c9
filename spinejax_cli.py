"""Launcher of the ``spinejax`` console script (and ``python -m spinejax_cli``).

It lives outside the ``spinejax`` package because it must set the process environment
before JAX and equinox are imported, and importing anything under ``spinejax`` imports them.
Importing ``spinejax`` itself changes no environment (only x64 mode, documented there).
"""

from __future__ import annotations

import os
import sys


def configure_environment(environ=os.environ) -> None:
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
    """
    environ.setdefault("EQX_ON_ERROR", "nan")
    flags = environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" not in flags:
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
        environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={n or 1}".strip()


def main() -> int:
    if "jax" not in sys.modules:
        configure_environment()
    # imported only now: importing spinejax imports JAX, which reads the environment once
    from spinejax._cli import main as cli_main

    return cli_main()


if __name__ == "__main__":
    sys.exit(main())
