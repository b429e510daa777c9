"""What the sensitivity methods share: the checks of a spec, the outputs analysed and
their units, and the chunked evaluation of a design through the Monte Carlo engine."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._errors import SpecError
from .._misc import progress as progress_bar
from .._units import display_unit, si_label
from .._uq import OUTPUTS, Engine, Spec, evaluate_samples, sample_table


def require_independent(spec: Spec, method: str) -> None:
    """Refuse a global method for a spec with correlated inputs, or with none."""
    if spec.correlation is not None:
        names = [
            spec.names[i]
            for i in range(spec.dim)
            if np.any(spec.correlation[i, np.arange(spec.dim) != i] != 0)
        ]
        raise SpecError(
            f"{spec.source}: --method {method} needs independent inputs, but the spec "
            f"correlates {', '.join(names)} ([correlation]); remove it for the global "
            "analysis, or use --method local"
        )
    if spec.dim == 0:
        raise SpecError(f"{spec.source}: no uncertain inputs: nothing to analyse")


def analysed_outputs(spec: Spec) -> list[str]:
    """The spec's outputs, and the load ratio when it has a failure criterion."""
    return list(spec.outputs) + (["load_ratio"] if spec.failure is not None else [])


def output_unit(spec: Spec, name: str) -> tuple[str, float, str]:
    """(display label, factor from SI, SI label) of an analysed output."""
    if name == "load_ratio":
        return "", 1.0, ""
    kind = OUTPUTS[name][0]
    label, f = display_unit(kind, spec.units)
    return label, f, si_label(kind)


def evaluate_design(
    spec: Spec, x: np.ndarray, *, chunk: int, progress: bool, engine: Engine | None = None
) -> Any:
    """Every row of x (n, D) through the engine, in chunks of one shape (one compile), as a
    sample table (pandas DataFrame)."""
    import pandas as pd

    engine = engine or Engine(spec.model)
    parts = []
    with progress_bar(len(x), desc="spinejax sensitivity", enabled=progress, unit="sample") as bar:
        for a in range(0, len(x), chunk):
            b = min(a + chunk, len(x))
            out = evaluate_samples(spec, x[a:b], engine=engine, pad_to=chunk)
            parts.append(sample_table(spec, x[a:b], out, start=a))
            bar.update(b - a)
    return pd.concat(parts, ignore_index=True)
