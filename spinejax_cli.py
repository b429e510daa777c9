"""Launcher of the ``spinejax`` console script (and ``python -m spinejax_cli``).

It lives outside the ``spinejax`` package because it must set the process environment
before JAX and equinox are imported, and importing anything under ``spinejax`` imports them,
and answer Ctrl-C from the first moment (``answer_interrupts``). Importing ``spinejax``
itself changes no environment (only x64 mode, documented there) and no signal handler.
"""

from __future__ import annotations

import os
import signal
import sys
import threading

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
      can ``jax.export`` store it: ``spinejax._solve.programs``). The solves hold none whatever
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


def answer_interrupts() -> None:
    """Answer Ctrl-C (SIGINT) within milliseconds, whatever the process is doing.

    A Python signal handler runs on the main thread between bytecodes only: it waits for an
    XLA compile or solve to return (seconds), and the KeyboardInterrupt it raises inside
    JAX's own callbacks is swallowed (the run carries on) or unwinds through C++ (an
    abort, "pure virtual method called"). So no handler here raises: the signal's byte,
    written at once by the interpreter's C-level handler to a wakeup pipe, wakes a thread
    of its own, which removes what the command had not finished
    (``spinejax._misc.abandon_partial``: staging folders, files being written; a folder
    already renamed into place and finished Monte Carlo chunks are kept), flushes stdout,
    prints one line naming what was kept and ends the process with status 130, without
    unwinding anything into JAX. Only the console script does this; in-process calls keep
    Python's KeyboardInterrupt."""
    read, write = os.pipe()
    os.set_blocking(write, False)  # the C handler must never block

    def poke(signum, frame) -> None:
        # the Python-level handler: wakes the thread too, later (between bytecodes), in
        # case a library has since taken the wakeup fd for its own (asyncio does)
        try:
            os.write(write, bytes([signal.SIGINT]))
        except OSError:  # the pipe is full: the thread is awake already
            pass

    signal.signal(signal.SIGINT, poke)
    signal.set_wakeup_fd(write, warn_on_full_buffer=False)
    threading.Thread(
        target=_exit_on_interrupt, args=(read,), name="spinejax-interrupt", daemon=True
    ).start()


def _exit_on_interrupt(fd: int) -> None:
    while signal.SIGINT not in os.read(fd, 64):
        pass
    prog, note = "spinejax", "nothing was written"  # spinejax._misc.NOTHING_WRITTEN
    bar = False
    try:
        # spinejax._misc is imported with the command; before then nothing is written
        misc = sys.modules.get("spinejax._misc")
        if misc is not None and hasattr(misc, "progress_drawn"):  # (imported in full)
            prog, note = misc.abandon_partial()
            bar = misc.progress_drawn()
    except Exception as e:  # a bug; still exit now, and say what is not known
        note = f"the clean-up failed ({type(e).__name__}: {e}): partial output may be left"
    # what the command printed so far; on a thread of its own, as a stream blocked on a
    # full pipe would block this one
    flush = threading.Thread(target=_flush, daemon=True)
    flush.start()
    flush.join(0.5)
    try:
        # a line of its own: over a progress bar and the ^C on a terminal, below a bar
        # in a log
        start = "\r\x1b[2K" if sys.stderr.isatty() else "\n" if bar else ""
        os.write(2, f"{start}{prog}: error: interrupted; {note}\n".encode())
    except (OSError, ValueError):  # a closed stream: nothing more can be said
        pass
    os._exit(130)


def _flush() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream
            pass


def main() -> int:
    answer_interrupts()
    if "jax" not in sys.modules:
        configure_environment(command=command_of(sys.argv[1:]))
    # imported only now: importing spinejax imports JAX, which reads the environment once
    from spinejax._cli import main as cli_main

    return cli_main()


if __name__ == "__main__":
    sys.exit(main())
