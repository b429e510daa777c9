"""A component of one's own named in a file: ``"strain_stiffening.py:StrainStiffening"``
(a Python file, relative to the file that names it) or ``"package.module:Class"`` (an
importable module), with its parameters beside it in a table,
``material = { class = "strain_stiffening.py:StrainStiffening", beta = 1.0 }``.

The class is the user's own code, imported and run as written (a campaign file that names
one runs it, as ``python`` would)."""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path
from typing import Any

from .._errors import OptionError


def _load_class(text: str, here: Path, where: str) -> type:
    target, _, name = text.rpartition(":")
    if not target or not name.isidentifier():
        raise OptionError(
            f"{where}: got {text!r}, expected a name or 'FILE.py:Class' / 'module:Class' "
            "(a component of one's own)"
        )
    if target.endswith(".py"):
        path = (here / target).resolve()
        if not path.is_file():
            raise OptionError(f"{where}: {text!r}: no file {path}")
        spec = importlib.util.spec_from_file_location(f"spinejax_user_{path.stem}", path)
        if spec is None or spec.loader is None:
            raise OptionError(f"{where}: {text!r}: cannot import {path}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # so that its classes pickle and repr by name
        spec.loader.exec_module(module)
    else:
        try:
            module = importlib.import_module(target)
        except ImportError as e:
            raise OptionError(f"{where}: {text!r}: cannot import {target} ({e})") from None
    cls = getattr(module, name, None)
    if not isinstance(cls, type):
        raise OptionError(f"{where}: {text!r}: {target} has no class {name}")
    return cls


def component_from_text(value: Any, here: Path, where: str) -> Any:
    """A file's value of a component option as ``SolveOptions`` takes it: a built-in's name
    as it is; ``'FILE.py:Class'`` or ``{class = 'FILE.py:Class', NAME = value, ...}`` the
    class of one's own, made with those parameters (plain numbers, in the units its
    docstring gives)."""
    if isinstance(value, str) and ":" not in value:
        return value  # a built-in's name, checked by the options
    if isinstance(value, str):
        return _load_class(value, here, where)()
    if isinstance(value, dict):
        if "class" not in value:
            raise OptionError(f"{where}: a table needs 'class' (\"FILE.py:Class\")")
        cls = _load_class(str(value["class"]), here, f"{where}.class")
        params = {k: v for k, v in value.items() if k != "class"}
        for k, v in params.items():
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise OptionError(
                    f"{where}.{k}: got {v!r}, expected a plain number (a component's "
                    "parameters are numbers in the units its docstring gives; the laws are "
                    "written non-dimensionally, docs/components.md)"
                )
        try:
            return cls(**params)
        except TypeError as e:
            raise OptionError(f"{where}: {cls.__name__}({params}): {e}") from None
    return value
