"""The ``spinejax`` console script: ``spinejax simulate`` and ``spinejax paper``.

Exit codes: 0 success; 2 bad command line or input (options, properties, pulse file);
1 the run failed (the solve, or the output folder could not be written). Every error is
reported as one line on stderr, without a traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

PRESETS = ("paper-1970",)

_SIMULATE_EPILOG = """\
properties (--set NAME=VALUE and --properties FILE.toml; VALUE needs a unit):
  E        Young's modulus               e.g. E=7428psi, E=51.2MPa
  A        cross-sectional area          e.g. A=1.8in**2, A=11.6cm**2
  r        radius of gyration (I = A r^2) e.g. r=0.527in
  L        effective spinal length       e.g. L=18in
  Y0       eccentricity of the curve     e.g. Y0=1.5in (Y0=0in: a straight column)
  M        head + upper-torso mass       e.g. M=0.055lbf*s**2/in, M=9.6kg
  lam_bar  mass ratio M/(mu A L)         e.g. lam_bar=0.33 (or give mu, a density)
  d        extreme-fibre distance        e.g. d=0.9in (default sqrt(3) r; not in the paper)
  zeta_axial, zeta_bending  modal damping ratios (default 0)
  A properties file holds NAME = "VALUE UNIT" lines (a plain number is taken as SI):
      E = "7428 psi"
      Y0 = 0.0381
  The preset is applied first, then the file, then each --set.

pulses (--pulse; the peak is --gz G):
  constant                    suddenly applied and held (the paper's case)
  half-sine:MS                a half sine lasting MS milliseconds
  trapezoid:RISE,PLATEAU,FALL ramps and plateau in milliseconds
  FILE.csv                    a measured pulse: columns t_ms (or t_s) and a_G (or a_m_s2),
                              scaled so that its peak is --gz G

output (--out DIR, written complete or not at all):
  timeseries.csv   every channel with its unit in the column name, and valid (0/1)
  summary.json     peaks and their times, bending share, validity flags, DRI, settings
  response.png     deflection, forces, stresses and slope with its validity limit

examples:
  spinejax simulate                                  # the paper: 20 G, 40 ms, pinned
  spinejax simulate --gz 10 --units si --out run10
  spinejax simulate --set E=7428psi --set Y0=1.5in --supports clamped
  spinejax simulate --pulse half-sine:100 --gz 15 --duration-ms 120
  spinejax simulate --pulse seat.csv --gz 18 --properties subject.toml

exit status: 0 success, 2 bad input, 1 the run failed.
"""

_PAPER_EPILOG = """\
The paper's case as its figures show it: constant 10 G and 20 G, 40 ms, pinned ends, the
curved column and the straight one (Y0 = 0). Writes fig2_midspan_deflection.png,
fig3_axial_force.png, fig4_fibre_stress.png, the four time series and paper_summary.json
(the numbers docs/paper_comparison.md quotes).

examples:
  spinejax paper
  spinejax paper --out paper-si --units si
"""


class CLIError(Exception):
    """A bad command line or input: reported as one line, exit status 2."""

    def __init__(self, message: str, prog: str | None = None):
        super().__init__(message)
        self.prog = prog


class _Parser(argparse.ArgumentParser):
    """argparse, but errors are one line naming the problem (and where to get help)."""

    def error(self, message: str):
        raise CLIError(f"{message} (see '{self.prog} --help')", prog=self.prog)


def _positive_float(what: str):
    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v

    return conv


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def _tolerance(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a tolerance in (0, 1), got {text!r}") from None
    if not 0 < v < 1:
        raise argparse.ArgumentTypeError(f"expected a tolerance in (0, 1), got {text!r}")
    return v


# Subcommands defined in their own modules: each module has add_parsers(sub) and run(args).
PLUGINS = {"fit": "spinejax._fit_cli", "mc": "spinejax._uq_cli", "sensitivity": "spinejax._uq_cli"}


def _plugin(name: str):
    import importlib

    return importlib.import_module(PLUGINS[name])


def build_parser() -> argparse.ArgumentParser:
    top = _Parser(
        prog="spinejax",
        description=(
            "Dynamic response of the curved human spine to +Gz (ejection-seat) base "
            "acceleration: a modal Galerkin model of the 1970 curved-spine paper."
        ),
        epilog="Run 'spinejax simulate --help' or 'spinejax paper --help' for the options.",
    )
    from . import __version__

    top.add_argument("--version", action="version", version=f"spinejax {__version__}")
    sub = top.add_subparsers(
        dest="command", metavar="{" + ",".join(["simulate", "paper", *PLUGINS]) + "}",
        parser_class=_Parser,
    )

    sim = sub.add_parser(
        "simulate",
        help="solve one run and write timeseries.csv, summary.json and response.png",
        description=(
            "Solve the curved column under a base acceleration pulse and write the time\n"
            "series, a JSON summary and a figure, and print a table of the peaks.\n"
            "With no options: the paper's properties, a constant 20 G pulse, 40 ms, pinned ends."
        ),
        epilog=_SIMULATE_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sim.add_argument(
        "--preset",
        choices=PRESETS,
        default="paper-1970",
        help="starting property set (default: %(default)s, the paper's table)",
    )
    sim.add_argument(
        "--gz",
        type=_positive_float("a positive acceleration in G"),
        default=20.0,
        metavar="G",
        help="peak base acceleration in G (default: %(default)g)",
    )
    sim.add_argument(
        "--pulse",
        default="constant",
        metavar="constant|half-sine:MS|trapezoid:RISE,PLATEAU,FALL|FILE.csv",
        help="pulse shape (default: constant); see 'pulses' below",
    )
    sim.add_argument(
        "--duration-ms",
        type=_positive_float("a positive time in ms"),
        default=40.0,
        metavar="T",
        help="simulated time in milliseconds (default: %(default)g, the paper's window)",
    )
    sim.add_argument(
        "--supports",
        choices=("pinned", "clamped"),
        default="pinned",
        help="end restraint of the column (default: %(default)s, the paper's)",
    )
    sim.add_argument(
        "--n-axial",
        type=_positive_int,
        default=32,
        metavar="N",
        help="number of axial modes (default: %(default)s)",
    )
    sim.add_argument(
        "--n-bending",
        type=_positive_int,
        default=32,
        metavar="N",
        help="number of bending modes (default: %(default)s)",
    )
    sim.add_argument(
        "--rtol",
        type=_tolerance,
        default=1e-8,
        metavar="R",
        help="relative tolerance of the time stepping (default: %(default)g)",
    )
    sim.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        dest="set",
        help="override one property, with its unit (repeatable), e.g. "
        "--set E=7428psi --set Y0=1.5in",
    )
    sim.add_argument(
        "--properties",
        metavar="FILE.toml",
        help='TOML file of NAME = "VALUE UNIT" overrides (applied before --set)',
    )
    sim.add_argument(
        "--units",
        choices=("si", "imperial"),
        default="imperial",
        help="units of the output files and table (default: %(default)s, as the paper)",
    )
    sim.add_argument(
        "--out", default="spinejax-out", metavar="DIR", help="output folder (default: %(default)s)"
    )

    pap = sub.add_parser(
        "paper",
        help="reproduce the paper's Figs. 2-4 and write paper_summary.json",
        description="Reproduce the 1970 paper's Figs. 2-4 with this model.",
        epilog=_PAPER_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    pap.add_argument(
        "--out",
        default="spinejax-paper",
        metavar="DIR",
        help="output folder (default: %(default)s)",
    )
    pap.add_argument(
        "--units",
        choices=("si", "imperial"),
        default="imperial",
        help="units of the figures and files (default: %(default)s)",
    )
    pap.add_argument(
        "--n-axial",
        type=_positive_int,
        default=32,
        metavar="N",
        help="number of axial modes (default: %(default)s)",
    )
    pap.add_argument(
        "--n-bending",
        type=_positive_int,
        default=32,
        metavar="N",
        help="number of bending modes (default: %(default)s)",
    )
    pap.add_argument(
        "--rtol",
        type=_tolerance,
        default=1e-8,
        metavar="R",
        help="relative tolerance of the time stepping (default: %(default)g)",
    )
    for mod in dict.fromkeys(PLUGINS.values()):
        import importlib

        importlib.import_module(mod).add_parsers(sub)
    return top


# ---------------------------------------------------------------------------------------------
# inputs


def _property_names() -> dict[str, str]:
    """Accepted names (and aliases) -> canonical property name."""
    from ._properties import _ALIASES, PROPERTY_FIELDS

    names = {k: k for k in PROPERTY_FIELDS}
    names["mu"] = "mu"
    names.update(_ALIASES)
    return names


def _kind(name: str) -> str:
    from ._properties import PROPERTY_FIELDS

    return "density" if name == "mu" else PROPERTY_FIELDS[name][0]


def parse_set(items: list[str]) -> dict[str, str]:
    """``--set NAME=VALUE`` items -> {canonical name: value string}; unknown names and
    unit-less dimensional values are errors."""
    names = _property_names()
    out: dict[str, str] = {}
    for item in items:
        if "=" not in item:
            raise CLIError(f"--set {item!r}: expected NAME=VALUE, e.g. --set E=7428psi")
        name, value = (s.strip() for s in item.split("=", 1))
        if name not in names:
            raise CLIError(
                f"--set {item!r}: unknown property {name!r}; expected one of "
                f"{', '.join(sorted(set(names.values())))}"
            )
        if not value:
            raise CLIError(f"--set {item!r}: no value after '='")
        canon = names[name]
        try:
            float(value)
            bare = True
        except ValueError:
            bare = False
        if bare and _kind(canon) != "dimensionless":
            raise CLIError(
                f"--set {item!r}: {canon} needs a unit (bare numbers are ambiguous), "
                f"e.g. {_example(canon)}"
            )
        _check_value(f"--set {item!r}", canon, value)
        out[canon] = value
    return out


def _example(name: str) -> str:
    return {
        "E": "E=7428psi",
        "A": "A=1.8in**2",
        "r": "r=0.527in",
        "L": "L=18in",
        "Y0": "Y0=1.5in",
        "M": "M=0.055lbf*s**2/in",
        "d": "d=0.9in",
        "mu": "mu=1100kg/m**3",
    }.get(name, f"{name}=VALUE UNIT")


def read_properties_file(path: str) -> dict[str, Any]:
    """A TOML table of NAME = "VALUE UNIT" strings or SI numbers (top level, or under a
    ``[properties]`` table)."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]

    p = Path(path)
    if not p.is_file():
        what = "is not a file" if p.exists() else "does not exist"
        raise CLIError(f"--properties {path!r}: the file {what}")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as e:
        raise CLIError(f"--properties {path!r}: invalid TOML ({e})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise CLIError(f"--properties {path!r}: cannot read it ({e})") from None
    if set(data) == {"properties"} and isinstance(data["properties"], dict):
        data = data["properties"]
    names = _property_names()
    out: dict[str, Any] = {}
    for key, value in data.items():
        if key not in names:
            raise CLIError(
                f"--properties {path!r}: unknown property {key!r}; expected one of "
                f"{', '.join(sorted(set(names.values())))}"
            )
        if isinstance(value, bool) or not isinstance(value, str | int | float):
            raise CLIError(
                f"--properties {path!r}: {key} = {value!r}; expected a string with a unit "
                '("7428 psi") or a number in SI'
            )
        _check_value(f"--properties {path!r}", names[key], value)
        out[names[key]] = value
    return out


def _check_value(where: str, name: str, value: Any) -> None:
    """The value parses as a quantity of the property's dimension (ranges are checked by
    ``Properties.create`` once every value is known)."""
    from ._units import UnitError, to_si

    try:
        to_si(value, name, _kind(name))
    except UnitError as e:
        raise CLIError(f"{where}: {e}") from None


def build_properties(preset: str, file_values: dict[str, Any], set_values: dict[str, str]):
    from ._properties import Properties

    if preset != "paper-1970":  # argparse's choices already enforce this
        raise CLIError(f"--preset {preset!r}: unknown preset; expected one of {', '.join(PRESETS)}")
    merged = dict(file_values)
    merged.update(set_values)
    if "mu" in merged and "lam_bar" in merged:
        # the later source wins: --set over the file
        if "mu" in set_values and "lam_bar" not in set_values:
            merged.pop("lam_bar")
        elif "lam_bar" in set_values and "mu" not in set_values:
            merged.pop("mu")
    try:
        return Properties.paper_1970(**merged)
    except ValueError as e:
        raise CLIError(str(e)) from None


def build_pulse(spec: str, gz: float):
    from ._forcing import parse_pulse

    try:
        return parse_pulse(spec, gz)
    except FileNotFoundError as e:
        raise CLIError(f"--pulse: {e}") from None
    except (ValueError, IndexError) as e:
        msg = str(e)
        raise CLIError(msg if msg.startswith("--pulse") else f"--pulse: {msg}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise CLIError(f"--pulse {spec!r}: cannot read the file ({e})") from None


# ---------------------------------------------------------------------------------------------
# commands


def _simulate(args) -> int:
    from ._report import run_simulation

    set_values = parse_set(args.set)
    file_values = read_properties_file(args.properties) if args.properties else {}
    props = build_properties(args.preset, file_values, set_values)
    pulse = build_pulse(args.pulse, args.gz)
    settings = {
        "preset": args.preset,
        "properties_file": args.properties,
        "overrides_file": {k: v for k, v in file_values.items()},
        "overrides_set": dict(set_values),
        "command": "spinejax simulate",
    }
    run_simulation(
        props,
        pulse,
        out_dir=args.out,
        units=args.units,
        duration=args.duration_ms * 1e-3,
        supports=args.supports,
        n_axial=args.n_axial,
        n_bending=args.n_bending,
        rtol=args.rtol,
        settings=settings,
        echo=sys.stdout,
    )
    return 0


def _paper(args) -> int:
    from ._report import run_paper

    run_paper(
        args.out,
        units=args.units,
        n_axial=args.n_axial,
        n_bending=args.n_bending,
        rtol=args.rtol,
        echo=sys.stdout,
    )
    return 0


def _fail(prog: str, message: str, code: int) -> int:
    one_line = " ".join(str(message).split())
    print(f"{prog}: error: {one_line}", file=sys.stderr)
    return code


def _enable_compilation_cache() -> None:
    """Keep compiled solves between runs (JAX's persistent compilation cache), so a second
    `spinejax simulate` skips the compile. SPINEJAX_CACHE_DIR moves it (default
    ~/.cache/spinejax/jax); SPINEJAX_NO_CACHE=1 turns it off."""
    import os

    if os.environ.get("SPINEJAX_NO_CACHE") == "1":
        return
    d = os.environ.get("SPINEJAX_CACHE_DIR") or os.path.join(
        os.path.expanduser("~"), ".cache", "spinejax", "jax"
    )
    import jax

    jax.config.update("jax_compilation_cache_dir", d)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``spinejax`` console script; returns the exit status."""
    _enable_compilation_cache()
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    prog = "spinejax"
    try:
        args, extra = parser.parse_known_args(argv)
    except CLIError as e:
        return _fail(e.prog or prog, str(e), 2)
    except SystemExit as e:  # --help / --version
        return int(e.code or 0)
    if args.command is None:
        if extra:
            return _fail(
                prog, f"unrecognized arguments: {' '.join(extra)} (see '{prog} --help')", 2
            )
        return _fail(prog, "choose a command: simulate, paper, fit, mc or sensitivity "
                     "(see 'spinejax --help')", 2)
    prog = f"spinejax {args.command}"
    if extra:
        return _fail(prog, f"unrecognized arguments: {' '.join(extra)} (see '{prog} --help')", 2)

    from ._report import OutputError
    from ._solve import SolveError

    try:
        if args.command in PLUGINS:
            return _plugin(args.command).run(args)
        return _simulate(args) if args.command == "simulate" else _paper(args)
    except CLIError as e:
        return _fail(e.prog or prog, str(e), 2)
    except OutputError as e:
        return _fail(prog, str(e), 1)
    except SolveError as e:
        return _fail(prog, f"the solve failed: {e}", 1)
    except ValueError as e:  # settings the model rejects (e.g. a property out of range)
        return _fail(prog, str(e), 2)
    except OSError as e:
        where = f" {e.filename!r}" if getattr(e, "filename", None) else ""
        return _fail(prog, f"cannot write the output{where}: {e.strerror or e}", 1)
    except KeyboardInterrupt:
        return _fail(prog, "interrupted; nothing was written", 130)


if __name__ == "__main__":
    sys.exit(main())
