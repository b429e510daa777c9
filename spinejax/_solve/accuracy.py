"""Accuracy as an input: ``SolveOptions(accuracy=...)`` picks the discretisation (mode counts,
tolerances and closed-form tail modes) measured to meet a target error.

The table (``spinejax/accuracy_table.json``, in the package's root) is written by
``benchmarks/accuracy_table.py``: for each level, the cheapest candidate (measured warm
solve time) whose error on the training cases is at most half the level, where the error is

    max over cases and headline channels of  | max_t |c(t)| - max_t |c_ref(t)| | / max_t |c_ref(t)|,

the headline channels being the column's maximum fibre stress, the base force and the
mid-span deflection, and the reference a discretisation finer than the converged defaults
(64 axial / 48 bending modes, rtol 1e-10). ``tests/test_accuracy.py`` checks the levels on
cases the table was not built from.
"""

from __future__ import annotations

import functools
import json
from importlib import resources
from typing import Any

#: The fields an accuracy chooses (the others of ``SolveOptions`` keep their values).
CHOSEN = ("n_axial", "n_bending", "rtol", "atol", "n_tail")


@functools.cache
def _stored() -> dict[str, Any]:
    text = resources.files("spinejax").joinpath("accuracy_table.json").read_text()
    return json.loads(text)


@functools.cache
def table() -> tuple[dict[str, Any], ...]:
    """The rows, finest level last: accuracy, n_axial, n_bending, rtol, atol, n_tail,
    measured_error (the training set's largest error), solve_ms and vs_converged (the
    paper's case's warm solve time and its ratio to the converged default's)."""
    return tuple(sorted(_stored()["table"], key=lambda r: -r["accuracy"]))


def finest() -> float:
    """The finest level the table serves (a finer request is refused)."""
    return table()[-1]["accuracy"]


def converged_error() -> float:
    """The converged defaults' (32/32 modes, rtol 1e-8) measured error, by the same rule."""
    return float(_stored()["meta"]["converged_default_error"])


def choose(accuracy: float) -> dict[str, Any]:
    """The row for a requested accuracy: the coarsest level at or below it (a request
    between two levels gets the finer one). ``accuracy`` >= ``finest()``."""
    return next(r for r in table() if r["accuracy"] <= accuracy * (1 + 1e-12))
