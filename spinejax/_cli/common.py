"""What the commands share: the one-line-error parser, argument types, the property and
pulse inputs, and the output/units/solve-option flags."""

from __future__ import annotations

import argparse
import math
from typing import Any

from .._errors import SpinejaxInputError
from .._inputs.properties import (
    PROPERTY_ALIASES,
    PROPERTY_FIELDS,
    Properties,
    property_from_text,
)
from .._inputs.pulses import parse_pulse
from .._misc import read_toml
from .._solve.options import SolveOptions
from .._units import as_si
from .option_flags import add_option_arguments, options_from_args

PRESETS = ("paper-1970",)
UNITS = ("imperial", "si")
#: How an interrupted command ends (every command; spinejax_cli.answer_interrupts).
INTERRUPTED = (
    "130 interrupted (Ctrl-C, at any moment: the command stops at once, leaves nothing\n"
    "half-written and says in one line what it kept)"
)
#: The last lines of the help of a command that runs once (``main`` maps the errors).
EXIT_STATUS = (
    f"exit status: 0 success, 2 bad input, 1 the run failed, 70 internal error (a bug),\n"
    f"{INTERRUPTED}.\n"
)


class CLIError(SpinejaxInputError):
    """A bad command line or input: reported as one line, exit status 2."""

    def __init__(self, message: str, prog: str | None = None):
        super().__init__(message)
        self.prog = prog


class Parser(argparse.ArgumentParser):
    """argparse, but errors are one line naming the problem (and where to get help)."""

    def error(self, message: str):
        raise CLIError(f"{message} (see '{self.prog} --help')", prog=self.prog)


def checked(cast, ok, what: str):
    """An argparse type: ``cast(text)`` where ``ok`` holds of it, else the error
    "expected WHAT, got TEXT"."""

    def conv(text: str):
        try:
            v = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not ok(v):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v

    return conv


def positive_float(what: str):
    """A finite float > 0 (``what`` names it in the error)."""
    return checked(float, lambda v: math.isfinite(v) and v > 0, what)


def at_least(lo: int, what: str):
    """An integer >= ``lo`` (``what`` names it in the error)."""
    return checked(int, lambda v: v >= lo, what)


positive_int = at_least(1, "a positive integer")


def add_int(
    p,
    flag: str,
    lo: int,
    default: int | None,
    metavar: str,
    help: str | None = None,
    *,
    what: str | None = None,
) -> None:
    """An integer option of at least ``lo``; ``what`` names the bound in the error (by
    default 'a non-negative integer' for 0, 'a positive integer' for 1)."""
    what = what or {0: "a non-negative integer", 1: "a positive integer"}[lo]
    p.add_argument(flag, type=at_least(lo, what), default=default, metavar=metavar, help=help)


def add_switches(p, helps: dict[str, str]) -> None:
    """An on/off (store_true) option for each ``flag: help``."""
    for flag, help in helps.items():
        p.add_argument(flag, action="store_true", help=help)


def add_command(sub, name: str, help: str, description: str, epilog: str | None = None):
    """A command's parser, its description and epilog printed as written."""
    return sub.add_parser(
        name,
        help=help,
        description=description,
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def add_out(p, default: str, help: str = "output folder, written complete or not at all") -> None:
    p.add_argument("--out", default=default, metavar="DIR", help=f"{help} (default: %(default)s)")


def add_units(p, default: str | None = "imperial", help: str | None = None) -> None:
    p.add_argument(
        "--units",
        choices=UNITS,
        default=default,
        help=help or "units of the output files and table (default: %(default)s)",
    )


def add_solve_options(p, names, defaults: SolveOptions | None = None, *, chosen_later=None) -> None:
    """``--NAME`` flags for these ``SolveOptions`` fields (one definition: SolveOptions);
    ``chosen_later``: see ``add_option_arguments``."""
    add_option_arguments(p, names, defaults, chosen_later=chosen_later)


def solve_options(args, names, base: SolveOptions | None = None) -> SolveOptions:
    return options_from_args(args, names, base)


def property_names() -> dict[str, str]:
    """Accepted names (and aliases) -> canonical property name."""
    names = {k: k for k in PROPERTY_FIELDS}
    names["mu"] = "mu"
    names.update(PROPERTY_ALIASES)
    return names


def parse_set(items: list[str]) -> dict[str, str]:
    """``--set NAME=VALUE`` items -> {canonical name: value string}; unknown names,
    unit-less dimensional values (the one rule: ``from_text``) and values out of range are
    errors."""
    names = property_names()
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
        _check_value(
            f"--set {item!r}", canon, value, f"(on the command line: --set {_example(canon)})"
        )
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
        "cushion_stroke": "cushion_stroke=2in",
    }.get(name, f"{name}=VALUE UNIT")


def read_properties_file(path: str) -> dict[str, Any]:
    """A TOML table of NAME = "VALUE UNIT" strings (top level, or under a ``[properties]``
    table). Dimensional values need their unit (``E = 7428`` is refused: ``from_text``);
    dimensionless ones (``lam_bar``, ``zeta_*``) are bare numbers."""
    data = read_toml(path, f"--properties {path!r}", CLIError)
    if set(data) == {"properties"} and isinstance(data["properties"], dict):
        data = data["properties"]
    names = property_names()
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
                '("7428 psi"), or a bare number for a dimensionless property'
            )
        _check_value(f"--properties {path!r}", names[key], value)
        out[names[key]] = value
    return out


def _check_value(where: str, name: str, value: Any, hint: str = "") -> None:
    """The one rule and range of a property value (``property_from_text``), as a CLI error
    with ``hint`` added to a bare-number refusal."""
    try:
        property_from_text(name, value, where)
    except SpinejaxInputError as e:
        raise CLIError(str(e) + (f" {hint}" if hint and "bare number" in str(e) else "")) from None


def build_properties(preset: str, file_values: dict[str, Any], set_values: dict[str, str]):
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
    return Properties.paper_1970(**as_si(merged))


def build_pulse(spec: str, gz: float | None, duration_s: float | None = None):
    """The ``--pulse`` (``parse_pulse``: a CSV at its own amplitude unless ``gz`` is given);
    with ``duration_s``, ``check_pulse_against`` it."""
    try:
        pulse = parse_pulse(spec, gz)
    except FileNotFoundError as e:
        raise CLIError(f"--pulse: {e}") from None
    except (ValueError, IndexError) as e:
        msg = str(e)
        raise CLIError(msg if msg.startswith("--pulse") else f"--pulse: {msg}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise CLIError(f"--pulse {spec!r}: cannot read the file ({e})") from None
    if duration_s is not None:
        check_pulse_against(pulse, duration_s)
    return pulse


def check_pulse_against(pulse, duration_s: float) -> None:
    """A table spanning under 1 % of a run of ``duration_s`` [s] warns (``PulseWarning``:
    most likely a time column in the wrong unit): ``Pulse.check_against``."""
    pulse.check_against(duration_s)


#: Most saved times of one run: every saved time holds every channel (and, for the
#: figure, the span-wise fields on 65 stations), so 200,001 is already ~100 MB of
#: output; a 2 s record at the default 0.1 ms interval is 20,001.
MAX_SAVED = 200_001


def save_count(duration_s: float, every_s: float) -> int:
    """The number of saved times over ``duration_s`` [s] at an interval of at most
    ``every_s`` [s]: the interval itself when the duration is a multiple of it, so that one
    pulse run for different durations is saved at the same times (and its peaks, taken over
    the saved times, do not move with the duration). More than ``MAX_SAVED`` is refused
    (``CLIError`` naming --save-every-ms)."""
    steps = max(1, math.ceil(duration_s / every_s * (1 - 1e-9)))
    if steps + 1 > MAX_SAVED:
        raise CLIError(
            f"--save-every-ms: got {every_s * 1e3:g} ms for a {duration_s * 1e3:g} ms run "
            f"({steps + 1:,} saved times); expected at most {MAX_SAVED:,} saved times (each "
            "holds every channel), e.g. --save-every-ms "
            f"{math.ceil(duration_s / (MAX_SAVED - 1) * 1e3 * 1e4) / 1e4:g}"
        )
    return steps + 1


def command_line(args) -> str:
    """The command line as given (``spinejax`` and its arguments, shell-quoted; ``main``
    records it on ``args``), for the records of the files a command writes."""
    return getattr(args, "command_line", f"spinejax {args.command}")
