"""The one copy of each output helper: the staged output folder, the JSON writer, the
progress bar and the figure factory, shared by every command; and the reader of the TOML
input files."""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import sys
import tempfile
import tomllib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ._errors import OutputError


@contextlib.contextmanager
def staged_output(out_dir: str | Path, known: Iterable[str]) -> Iterator[Path]:
    """Yield a fresh staging folder beside ``out_dir``; on success rename it to ``out_dir``.

    An existing ``out_dir`` is replaced only when it is empty or holds nothing but files in
    ``known`` (what the command writes: a previous run); otherwise ``OutputError`` is raised
    before anything is computed. The finished folder gets the permissions the umask allows.
    On any failure (an exception, Ctrl-C) the staging folder and any parent folders created
    for it are removed, so nothing is left under the target's name and a previous run stays.
    """
    known = set(known)
    target = Path(out_dir).absolute()
    here = Path.cwd().resolve()
    if target.resolve() in (here, *here.parents):
        raise OutputError(
            f"--out {str(out_dir)!r} is the current folder or above it; name a new folder"
        )
    if target.exists() or target.is_symlink():
        if not target.is_dir():
            raise OutputError(f"--out {str(out_dir)!r} exists and is not a folder")
        foreign = sorted(p.name for p in target.iterdir() if p.name not in known)
        if foreign:
            shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
            raise OutputError(
                f"--out {str(out_dir)!r} already holds files spinejax did not write ({shown}); "
                "choose a new folder or empty it"
            )
    parent = target.parent
    created = []
    p = parent
    while not p.exists():
        created.append(p)
        p = p.parent
    try:
        for d in reversed(created):
            d.mkdir()
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=parent))
    except OSError as e:
        _remove_created(created)
        raise OutputError(
            f"--out {str(out_dir)!r}: cannot create the output folder ({e.strerror or e})"
        ) from None
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0o700
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=parent))
            os.rename(target, old / "previous")
            os.rename(tmp, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_created(created)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _remove_created(created: list[Path]) -> None:
    for d in created:  # deepest first
        with contextlib.suppress(OSError):
            d.rmdir()


def jsonable(x: Any) -> Any:
    """``x`` with NumPy/JAX scalars and arrays as Python numbers and lists, dataclasses
    and tuples as dicts and lists, and non-finite floats as None (JSON has no NaN)."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, bool | str) or x is None:
        return x
    if isinstance(x, int | np.integer) and not isinstance(x, bool):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if hasattr(x, "shape") and np.ndim(x) > 0:
        return [jsonable(v) for v in np.asarray(x).tolist()]
    if hasattr(x, "__float__"):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def write_json(path: str | Path, data: Any) -> None:
    """Write ``data`` as indented JSON (through ``jsonable``; NaN and inf become null)."""
    with open(path, "w") as fh:
        json.dump(jsonable(data), fh, indent=2, allow_nan=False)
        fh.write("\n")


def _flat_scalars(d: Any, prefix: str, out: dict[str, float]) -> None:
    if isinstance(d, dict):
        for k, v in d.items():
            _flat_scalars(v, f"{prefix}_{k}" if prefix else str(k), out)
    elif isinstance(d, bool | int | float) and not isinstance(d, str):
        name = re.sub(r"\W", "_", prefix)
        out[name if name[:1].isalpha() else "k" + name] = float(d)


def write_mat_file(path: str | Path, arrays: dict[str, Any], summary: dict[str, Any]) -> None:
    """Write a MATLAB file (scipy.io.savemat, compressed): each of ``arrays`` as a variable
    of its name (numeric, or an object array of strings: a cell array), and ``summary``, a
    struct of the numeric scalars of a JSON-like dict, nested keys joined by '_'
    (``peaks_max_stress_max_value``; true/false as 1/0, nulls and strings left out; names
    cut to MATLAB's 63 characters)."""
    from scipy.io import savemat  # optional heavy dependency

    flat: dict[str, float] = {}
    _flat_scalars(jsonable(summary), "", flat)
    data: dict[str, Any] = {
        k: v if isinstance(v, np.ndarray) and v.dtype == object else np.asarray(v, dtype=float)
        for k, v in arrays.items()
    }
    data["summary"] = {k[:63]: v for k, v in flat.items()}
    savemat(path, data, long_field_names=True, do_compression=True)


class _NoBar:
    n = 0

    def update(self, k: int = 1) -> None:
        self.n += k

    def close(self) -> None:
        pass

    def set_description(self, desc: str) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def progress(total: int, *, desc: str, enabled: bool = True, initial: int = 0, unit: str = "it"):
    """A tqdm bar on stderr (``update(k)``, ``set_description(text)``, ``close()``, usable
    as a context manager), or a silent stand-in when ``enabled`` is False."""
    if not enabled:
        bar = _NoBar()
        bar.n = initial
        return bar
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit=unit,
        file=sys.stderr,
        dynamic_ncols=True,
        desc=desc,
        leave=False,
    )


def new_figure(nrows: int, ncols: int, size: tuple[float, float], *, margins=None):
    """A matplotlib figure on the Agg canvas (no pyplot, no global state) and its axes as a
    (nrows, ncols) array; save with ``fig.savefig(path)``. Laid out by matplotlib's
    constrained layout, or, with ``margins`` (``subplots_adjust`` keywords), fixed: the
    constrained layout measures every text's extent at save time, 40 % of saving the
    8-panel response figure of every ``spinejax simulate`` run."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout=None if margins else "constrained")
    if margins:
        fig.subplots_adjust(**margins)
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def read_toml(path: str | Path, where: str, error: type[Exception]) -> dict[str, Any]:
    """The parsed TOML file at ``path``; ``error("WHERE: ...")`` when it is missing, not a
    file, not valid TOML or unreadable."""
    p = Path(path)
    if not p.is_file():
        what = "is not a file" if p.exists() else "does not exist"
        raise error(f"{where}: the file {what}")
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as e:
        raise error(f"{where}: invalid TOML ({e})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise error(f"{where}: cannot read it ({e})") from None
