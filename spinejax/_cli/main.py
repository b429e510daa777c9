"""``spinejax COMMAND ...``: the parser of every command and the one mapping of errors to
exit statuses.

Exit status: 0 success; 2 bad input (``SpinejaxInputError``: command line, properties,
pulse, spec, campaign); 1 the run failed (``SolveError``, ``OutputError``, a file that cannot
be written); 3 a fit that did not converge; 70 an internal error (a bug in spinejax: one
line on stderr, the traceback in a file, or printed with ``--debug``); 130 interrupted
(Ctrl-C: one line saying what was kept; in the console script answered at once by
``spinejax_cli.answer_interrupts``, here for in-process calls).
"""

from __future__ import annotations

import contextlib
import os
import shlex
import sys
import tempfile
import traceback
import warnings
from pathlib import Path

import jax

from .._errors import OutputError, SolveError, SpinejaxInputError
from .._misc import begin_command, interrupt_note
from .._solve.programs import program_cache
from .._version import __version__
from . import design, fit, mc, paper, sensitivity, simulate
from .common import CLIError, Parser

COMMANDS = {m.NAME: m for m in (simulate, paper, fit, mc, sensitivity, design)}

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_INPUT = 2
EXIT_NOT_CONVERGED = 3
EXIT_INTERNAL = 70  # EX_SOFTWARE of sysexits.h
EXIT_INTERRUPTED = 130


def build_parser() -> Parser:
    top = Parser(
        prog="spinejax",
        description=(
            "Dynamic response of the curved human spine to +Gz (ejection-seat) base "
            "acceleration: a modal Galerkin model of the 1970 curved-spine paper."
        ),
        epilog="Run 'spinejax COMMAND --help' for the options of a command. "
        "Exit status: 0 success, 2 bad input, 1 the run failed, 3 a fit did not converge, "
        "70 internal error, 130 interrupted (Ctrl-C: nothing half-written is left; the line "
        "says what was kept). A second run of the same shape starts faster: compiled and "
        "traced programs are kept in ~/.cache/spinejax/jax (SPINEJAX_CACHE_DIR=DIR moves "
        "it, SPINEJAX_NO_CACHE=1 turns it off; deleting the folder is always safe).",
    )
    top.add_argument("--version", action="version", version=f"spinejax {__version__}")
    top.add_argument(
        "--debug",
        action="store_true",
        help="print the traceback of an internal error (accepted anywhere on the line)",
    )
    sub = top.add_subparsers(
        dest="command", metavar="{" + ",".join(COMMANDS) + "}", parser_class=Parser
    )
    for m in COMMANDS.values():
        m.add_parser(sub)
    return top


def _fail(prog: str, message: str, code: int) -> int:
    one_line = " ".join(str(message).split())
    print(f"{prog}: error: {one_line}", file=sys.stderr)
    return code


def _internal(prog: str, exc: BaseException, debug: bool) -> int:
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    if debug:
        sys.stderr.write(text)
        where = "the traceback is above"
    else:
        fd, path = tempfile.mkstemp(prefix="spinejax-traceback-", suffix=".txt")
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        where = f"traceback in {path}; rerun with --debug to print it"
    return _fail(
        prog,
        f"internal error ({type(exc).__name__}: {exc}); this is a bug in spinejax, {where}",
        EXIT_INTERNAL,
    )


def enable_compilation_cache() -> Path | None:
    """Keep compiled solves between runs (JAX's persistent compilation cache), so a second
    `spinejax simulate` skips the compile. SPINEJAX_CACHE_DIR moves it (default
    ~/.cache/spinejax/jax); SPINEJAX_NO_CACHE=1 turns it off. Returns the folder for the
    traced programs (``programs`` inside it: see ``spinejax._solve.programs``), None when off."""
    if os.environ.get("SPINEJAX_NO_CACHE") == "1":
        return None
    d = os.environ.get("SPINEJAX_CACHE_DIR") or os.path.join(
        os.path.expanduser("~"), ".cache", "spinejax", "jax"
    )
    jax.config.update("jax_compilation_cache_dir", d)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return Path(d) / "programs"


@contextlib.contextmanager
def one_line_warnings(prog: str):
    """Within it, warnings print as one line each, ``PROG: warning: MESSAGE``, once per
    message (Python's default shows the warning's source line, and a message raised from
    two places would print twice)."""
    seen: set[str] = set()

    def show(message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        if text in seen:
            return
        seen.add(text)
        print(f"{prog}: warning: {text}", file=file or sys.stderr)

    with warnings.catch_warnings():
        warnings.simplefilter("default")
        warnings.showwarning = show
        yield


def main(argv: list[str] | None = None) -> int:
    """Run ``spinejax`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status.

    In-process calls (tests, notebooks) get the same behaviour as the console script except
    for the process environment, which only the launcher (``spinejax_cli``) sets."""
    programs = enable_compilation_cache()
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    prog = "spinejax"
    # --debug is taken anywhere (the internal-error message says "rerun with --debug", and
    # users append it to the command they ran), so it is removed before the subparsers see it
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    try:
        args, extra = parser.parse_known_args(argv)
    except CLIError as e:
        return _fail(e.prog or prog, str(e), EXIT_INPUT)
    except SystemExit as e:  # --help / --version
        return int(e.code or 0)
    if args.command is None:
        if extra:
            return _fail(
                prog, f"unrecognized arguments: {' '.join(extra)} (see '{prog} --help')", 2
            )
        return _fail(prog, f"choose a command: {', '.join(COMMANDS)} (see 'spinejax --help')", 2)
    prog = f"spinejax {args.command}"
    args.command_line = shlex.join(["spinejax", *argv])  # for the records of what it writes
    begin_command(prog)
    if extra:
        return _fail(prog, f"unrecognized arguments: {' '.join(extra)} (see '{prog} --help')", 2)
    try:
        with (
            program_cache(programs) if programs else contextlib.nullcontext(),
            one_line_warnings(prog),
        ):
            return COMMANDS[args.command].run(args)
    except CLIError as e:
        return _fail(e.prog or prog, str(e), EXIT_INPUT)
    except SpinejaxInputError as e:
        return _fail(prog, str(e), EXIT_INPUT)
    except OutputError as e:
        return _fail(prog, str(e), EXIT_FAILED)
    except SolveError as e:
        return _fail(prog, f"the solve failed: {e}", EXIT_FAILED)
    except KeyboardInterrupt:
        return _fail(prog, f"interrupted; {interrupt_note()}", EXIT_INTERRUPTED)
    except OSError as e:
        where = f" {e.filename!r}" if getattr(e, "filename", None) else ""
        return _fail(prog, f"cannot write the output{where}: {e.strerror or e}", EXIT_FAILED)
    except Exception as e:  # anything else is a bug, not the user's input
        return _internal(prog, e, debug)


if __name__ == "__main__":
    sys.exit(main())
