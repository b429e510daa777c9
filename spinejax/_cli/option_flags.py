"""The command line's ``--NAME`` flags of ``SolveOptions`` fields, generated from the fields'
metadata (``spinejax._solve.options``): each flag parses and range-checks by its field's own rule,
so a bad value's error names the flag."""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .._components.loading import component_from_text
from .._errors import OptionError
from .._solve.accuracy import finest
from .._solve.options import OWN_COMPONENTS, SolveOptions, check_field, option_field


def _converter(f: dataclasses.Field):
    """argparse type of a field: parses and range-checks, so the error names the flag."""
    meta = f.metadata

    def conv(text: str):
        try:
            v = float(text) if meta["kind"] in ("time", "tolerance", "accuracy") else int(text)
        except ValueError:
            v = None
        try:
            if v is None:
                raise OptionError("")
            check_field(f, v * 1e-3 if meta["kind"] == "time" else v)
        except OptionError:
            expected = {
                "int": f"an integer >= {meta.get('lo')}"
                + (f" and <= {meta['hi']} ({meta['why']})" if "hi" in meta else ""),
                "tolerance": "a tolerance in (0, 1)",
                "accuracy": f"a fraction of peak in [{finest():g}, 1)",
                "time": "a positive time in ms",
            }[meta["kind"]]
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        return v

    return conv


def _component_converter(name: str, choices: tuple[str, ...]):
    """argparse type of a component's flag: a built-in's name, or ``FILE.py:Class`` (a
    component of one's own, its parameters at their defaults; a file relative to the
    working directory), loaded and made here so that a wrong file or class names the flag."""

    def conv(text: str):
        if text in choices:
            return text
        if ":" in text:
            try:
                return component_from_text(text, Path.cwd(), "")
            except OptionError as e:  # argparse names the flag
                raise argparse.ArgumentTypeError(str(e).removeprefix(": ")) from None
        raise argparse.ArgumentTypeError(
            f"expected one of {list(choices)} or FILE.py:Class (a {name} of one's own), "
            f"got {text!r}"
        )

    return conv


def add_option_arguments(
    parser,
    names: Iterable[str],
    defaults: SolveOptions | None = None,
    *,
    chosen_later: Mapping[str, str] | None = None,
):
    """Add ``--NAME`` flags for the given options to an argparse parser, parsed and range-
    checked by the field's own rule (``options_from_args`` builds the object). Times are
    given in milliseconds (``--duration-ms``), as the paper's figures are.
    ``chosen_later`` (name -> the help's text of its default): options whose default the
    command chooses once its other inputs are read (the flag's value is None when not
    given, and ``options_from_args`` leaves the option at its default)."""
    d = defaults or SolveOptions()
    later = dict(chosen_later or {})
    for name in names:
        f = option_field(name)
        meta = f.metadata
        kind = meta["kind"]
        default = getattr(d, name)
        default = getattr(default, "label", default)  # a component: by its name
        flag = f"--{name.replace('_', '-')}"
        # older names of the option are still taken (--viscoelastic for --material)
        flags = [flag] + [f"--{a.replace('_', '-')}" for a in meta.get("aliases", ())]
        if kind == "time":
            parser.add_argument(
                f"{flag}-ms",
                dest=name,
                type=_converter(f),
                default=None if name in later else default * 1e3,
                metavar="T",
                help=f"{meta['help']} in milliseconds (default: "
                + (later[name] if name in later else "%(default)g")
                + ")",
            )
        elif name in OWN_COMPONENTS:
            parser.add_argument(
                *flags,
                dest=name,
                type=_component_converter(name, meta["choices"]),
                default=default,
                metavar="{" + ",".join(meta["choices"]) + ",FILE.py:Class}",
                help=f"{meta['help']}; FILE.py:Class names a {name} of one's own, its "
                "parameters at their defaults (docs/components.md) (default: %(default)s)",
            )
        elif kind == "choice":
            parser.add_argument(
                *flags,
                dest=name,
                choices=meta["choices"],
                default=default,
                help=f"{meta['help']} (default: %(default)s)",
            )
        else:
            parser.add_argument(
                flag,
                dest=name,
                type=_converter(f),
                default=None if name in later else default,
                metavar="N" if kind == "int" else "R",
                # an option unset by default says so in its own help (accuracy)
                help=meta["help"]
                if default is None and name not in later
                else f"{meta['help']} (default: "
                + (later[name] if name in later else "%(default)s")
                + ")",
            )


def options_from_args(args: Any, names: Iterable[str], base: SolveOptions | None = None):
    """The ``SolveOptions`` from the flags ``add_option_arguments`` added (validated); a
    flag left unset (None, ``chosen_later``) keeps the option's default."""
    kw = {}
    for name in names:
        v = getattr(args, name)
        if v is None:
            continue
        # a time flag is in milliseconds by its name (--duration-ms): SI from here on
        kw[name] = np.float64(v * 1e-3) if option_field(name).metadata["kind"] == "time" else v
    return (base or SolveOptions()).replace(**kw)
