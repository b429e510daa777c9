"""The one copy of each output helper: the staged output folder, the file written whole,
the JSON writer, the progress bar and the figure factory, shared by every command; what an
interrupt removes; and the reader of the TOML input files."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import re
import shutil
import sys
import tempfile
import threading
import tomllib
import weakref
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from ._errors import OutputError

# ---- what an interrupt removes --------------------------------------------------------------
# The console script answers Ctrl-C on a thread of its own and ends the process at once
# (spinejax_cli.answer_interrupts): a Python signal handler would wait for a compile or a
# solve to return, and a KeyboardInterrupt raised inside JAX is swallowed or crashes XLA.
# Before it exits it calls ``abandon_partial``, which removes every path registered here
# (staging folders, the folders made for them, files being written, a Monte Carlo folder
# before its first chunk), so nothing half-written is left, and returns the note of what
# was kept (a folder renamed into place, finished chunks). Every change of that state
# holds ``_GUARD``, which ``abandon_partial`` takes and never gives back: a commit (the
# renames of a finished output, with its note) completes first, and none starts after.
# In-process callers (the Python API, tests) get a KeyboardInterrupt instead; the helpers
# below remove their partial paths on it.

NOTHING_WRITTEN = "nothing was written"
_GUARD = threading.RLock()
# partial path -> "tree" (a folder and all in it), "dir" (a folder, removed when empty) or
# "file"; in the order registered, removed newest first (a folder's contents before it)
_PARTIAL: dict[Path, str] = {}
_STATE = {"prog": "spinejax", "note": NOTHING_WRITTEN}
_BARS: weakref.WeakSet = weakref.WeakSet()  # the progress bars made (progress_drawn)


def begin_command(prog: str) -> None:
    """A command starts (``spinejax._cli.main``): ``prog`` names it in the interrupt line,
    and the note is reset to ``NOTHING_WRITTEN``."""
    with _GUARD:
        _STATE.update(prog=prog, note=NOTHING_WRITTEN)


def set_interrupt_note(note: str) -> None:
    """What is true of the output if the process is interrupted from now on (the line
    reads 'PROG: error: interrupted; NOTE'). Set with the change it describes, inside
    ``commit()``."""
    with _GUARD:
        _STATE["note"] = note


def interrupt_note() -> str:
    """The note of ``set_interrupt_note`` (``NOTHING_WRITTEN`` until something is kept)."""
    return _STATE["note"]


def register_partial(path: str | Path, kind: str) -> Path:
    """Remove ``path`` if the process is interrupted, until ``keep_partial``: ``kind`` is
    'tree' (a folder and everything in it), 'dir' (a folder, only when empty: one made to
    hold another) or 'file'. Register before creating (removing what is absent is a
    no-op), or create inside ``commit()``. Returns ``path``."""
    path = Path(path)
    with _GUARD:
        _PARTIAL[path] = kind
    return path


def keep_partial(*paths: str | Path) -> None:
    """These registered paths are finished: an interrupt leaves them."""
    with _GUARD:
        for p in paths:
            _PARTIAL.pop(Path(p), None)


def remove_partial(*paths: str | Path) -> None:
    """Remove those of ``paths`` that are still registered, in this order, and forget them
    (the clean-up of an exception); a path already kept is left alone."""
    with _GUARD:
        for p in map(Path, paths):
            kind = _PARTIAL.pop(p, None)
            if kind is not None:
                _remove(p, kind)


@contextlib.contextmanager
def commit() -> Iterator[None]:
    """Hold off an interrupt's clean-up while the block runs: renames into place, the
    registrations they end and the note that describes them happen together or not at
    all."""
    with _GUARD:
        yield


def abandon_partial() -> tuple[str, str]:
    """The clean-up of an interrupt (called by the console script's signal thread just
    before it ends the process): wait for a commit in progress, then remove every partial
    path, newest first, and block every later commit. Returns the command's name and the
    note of what was kept."""
    _GUARD.acquire()  # never released: the process ends next
    for p, kind in reversed(list(_PARTIAL.items())):
        _remove(p, kind)
    _PARTIAL.clear()
    return _STATE["prog"], _STATE["note"]


def _remove(p: Path, kind: str) -> None:
    try:
        if kind == "file":
            os.unlink(p)
        elif kind == "dir":
            os.rmdir(p)
        else:
            # renamed first: a file the main thread opens under the old name after this
            # fails instead of landing in a folder being removed
            gone = p.with_name(f".{p.name.lstrip('.')}.removing-{os.getpid()}")
            try:
                os.rename(p, gone)
            except FileNotFoundError:
                return
            except OSError:
                gone = p
            shutil.rmtree(gone, ignore_errors=True)
    except OSError:
        pass


def make_folders(target: Path) -> list[Path]:
    """Create the missing folders above and including ``target``, each registered as
    partial ('dir'); returns them deepest first (for ``remove_partial``/``keep_partial``).
    On an error the ones made are removed and the ``OSError`` raised."""
    created = []
    p = target
    while not p.exists():
        created.append(p)
        p = p.parent
    try:
        with _GUARD:
            for d in reversed(created):
                register_partial(d, "dir")
                d.mkdir()
    except OSError:
        remove_partial(*created)
        raise
    return created


@contextlib.contextmanager
def staged_output(out_dir: str | Path, known: Iterable[str]) -> Iterator[Path]:
    """Yield a fresh staging folder beside ``out_dir``; on success rename it to ``out_dir``.

    An existing ``out_dir`` is replaced only when it is empty or holds nothing but files in
    ``known`` (what the command writes: a previous run); otherwise ``OutputError`` is raised
    before anything is computed. The finished folder gets the permissions the umask allows.
    On any failure (an exception, Ctrl-C) the staging folder and any parent folders created
    for it are removed, so nothing is left under the target's name and a previous run stays.
    The rename is a ``commit``: an interrupt's note then says the folder was written.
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
    created: list[Path] = []
    try:
        created = make_folders(parent)
        with _GUARD:  # made and registered together: an interrupt finds it or none
            tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=parent))
            register_partial(tmp, "tree")
    except OSError as e:
        remove_partial(*created)
        raise OutputError(
            f"--out {str(out_dir)!r}: cannot create the output folder ({e.strerror or e})"
        ) from None
    old = tmp  # the folder the previous output moves to, if there is one
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0o700
        with commit():
            if target.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=parent))
                register_partial(old, "tree")
                os.rename(target, old / "previous")
                try:
                    os.rename(tmp, target)
                except OSError:
                    try:
                        os.rename(old / "previous", target)  # the previous output stays
                    except OSError:
                        keep_partial(old)  # it holds the previous output: never removed
                    raise
            else:
                os.rename(tmp, target)
            keep_partial(tmp, *created)
            set_interrupt_note(f"{str(out_dir)!r} was already written complete")
        remove_partial(old)
    except BaseException:
        remove_partial(tmp, old, *created)
        raise


@contextlib.contextmanager
def whole_file(path: str | Path) -> Iterator[BinaryIO]:
    """Write ``path`` whole or not at all: yield a new file beside it (``.NAME.tmp-PID``),
    open for binary writing; on success it is flushed to disk (a crash then leaves the
    previous file or the new one, never half) and renamed onto ``path``; on an exception or
    an interrupt it is removed and a previous ``path`` stays."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with _GUARD:  # opened and registered together
        fh = open(tmp, "wb")  # closed below, before the rename
        register_partial(tmp, "file")
    try:
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        with commit():
            os.replace(tmp, path)
            keep_partial(tmp)
    except BaseException:
        remove_partial(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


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


def to_document(obj: Any, *, first: dict | None = None, last: dict | None = None) -> dict:
    """A result dataclass as its JSON document, written from its fields: each field by its
    name, in declaration order; a nested result through its own ``to_json`` (or, without
    one, its fields), in dicts, lists and tuples too (tuples become lists); the rest as
    they are (``write_json`` makes them JSON through ``jsonable``). A field's metadata can say
    ``json=False`` (left out: a DataFrame, an in-memory object), ``json="name"`` (written
    under that name), ``json_flatten=True`` (a dict whose keys are spliced in, where it
    stands) or ``json_omit_none=True`` (left out while None). ``first`` and ``last``: keys
    computed from the fields (a headline, a method's name), written before and after."""
    out: dict[str, Any] = dict(first or {})
    for f in dataclasses.fields(obj):
        key = f.metadata.get("json", f.name)
        value = getattr(obj, f.name)
        if key is False or (value is None and f.metadata.get("json_omit_none")):
            continue
        if f.metadata.get("json_flatten"):
            out.update(_documented(value))
        else:
            out[key] = _documented(value)
    out.update(last or {})
    return out


def _documented(x: Any) -> Any:
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        to_json = getattr(x, "to_json", None)
        return to_json() if to_json is not None else to_document(x)
    if isinstance(x, dict):
        return {k: _documented(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_documented(v) for v in x]
    return x


#: The layout version of every JSON document spinejax writes (its first key,
#: ``schema_version``): raised when a key is renamed or removed or changes its meaning or
#: unit; a new key does not raise it (readers ignore keys they do not know).
SCHEMA_VERSION = 1


def write_json(path: str | Path, data: Any) -> None:
    """Write ``data`` as indented JSON (through ``jsonable``; NaN and inf become null),
    whole or not at all (``whole_file``: a run's manifest is rewritten in place). A
    document (a dict) gets ``schema_version`` (``SCHEMA_VERSION``) as its first key."""
    if isinstance(data, dict):
        data = {"schema_version": SCHEMA_VERSION, **data}
    text = json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n"
    with whole_file(path) as fh:
        fh.write(text.encode())


def _mat_name(k: str) -> str:
    """``k`` as a MATLAB name: a specimen's ``Y0[S1]`` as ``Y0_S1``, any other character
    MATLAB refuses as '_', a leading non-letter behind 'k', at most 63 characters."""
    name = re.sub(r"\W", "_", k.replace("[", "_").replace("]", ""))
    return (name if name[:1].isalpha() else "k" + name)[:63]


def _flat_scalars(d: Any, prefix: str, out: dict[str, float]) -> None:
    if isinstance(d, dict):
        for k, v in d.items():
            _flat_scalars(v, f"{prefix}_{k}" if prefix else str(k), out)
    elif isinstance(d, bool | int | float) and not isinstance(d, str):
        out[_mat_name(prefix)] = float(d)


def write_mat_file(path: str | Path, arrays: dict[str, Any], summary: dict[str, Any]) -> None:
    """Write a MATLAB file (scipy.io.savemat, compressed): each of ``arrays`` as a variable
    of its name (numeric, or an object array of strings: a cell array), and ``summary``, a
    struct of the numeric scalars of a JSON-like dict, nested keys joined by '_'
    (``peaks_max_stress_max_value``; true/false as 1/0, nulls and strings left out; names
    cut to MATLAB's 63 characters); every name as MATLAB takes it (``_mat_name``: a
    specimen's parameter ``Y0[S1]`` gives ``profile_Y0_S1``)."""
    from scipy.io import savemat  # optional heavy dependency

    flat: dict[str, float] = {}
    _flat_scalars(jsonable(summary), "", flat)
    data: dict[str, Any] = {
        _mat_name(k): v
        if isinstance(v, np.ndarray) and v.dtype == object
        else np.asarray(v, dtype=float)
        for k, v in arrays.items()
    }
    data["summary"] = flat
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
    """A tqdm bar (``update(k)``, ``set_description(text)``, ``close()``, usable as a
    context manager), or a silent stand-in when ``enabled`` is False. ``tqdm.auto``'s: in a
    Jupyter notebook the notebook's widget bar, elsewhere the text bar on stderr (also in a
    notebook whose kernel lacks ipywidgets, where tqdm's widget bar cannot be made)."""
    if not enabled:
        bar = _NoBar()
        bar.n = initial
        return bar
    from tqdm import tqdm as text_bar
    from tqdm.auto import tqdm as auto_bar

    kwargs: dict[str, Any] = dict(
        total=total, initial=initial, unit=unit, dynamic_ncols=True, desc=desc, leave=False
    )
    try:
        bar = auto_bar(file=sys.stderr, **kwargs)
    except ImportError:  # tqdm.notebook without ipywidgets ("IProgress not found")
        bar = text_bar(file=sys.stderr, **kwargs)
    _BARS.add(bar)
    return bar


def progress_drawn() -> bool:
    """Whether a bar of ``progress`` is on stderr now (tqdm disables a bar it closes): the
    interrupt line then starts on a line of its own."""
    return any(not b.disable for b in list(_BARS))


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
