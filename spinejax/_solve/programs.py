"""A disk cache of traced programs (``jax.export``), for the command line's warm start.

JAX's persistent compilation cache skips XLA's compile on a second run, but not Python's
tracing and lowering of the program, which for the 32/32-mode solve is ~1 s, for the DRI's
~1 s and for a fit's batched Levenberg-Marquardt program ~30 s on a 2-core machine. Inside
``program_cache(folder)`` a ``Program`` keeps the lowered program (jax.export's serialised
StableHLO, with the static part of its output) in ``folder`` and calls that instead of
tracing again; XLA's own cache then supplies the compiled code.

A program is stored under a hash of everything that shapes it: the function's name, the
static part of its arguments (``eqx.partition`` by ``eqx.is_array``: mode counts, solver,
pulse shape, Python numbers) and its keywords, the shapes and dtypes of its arrays, the
source of the spinejax package, the versions of jax, jaxlib, equinox, diffrax, optimistix
and lineax, the platform, the JAX settings that change tracing (x64, matmul precision,
promotion rules, PRNG), EQX_ON_ERROR and XLA_FLAGS. New array values (E, the
data, the starts) reuse a stored program. Anything whose text form holds an object address
(``0x...``), and so no stable key, is not stored: it runs through ``jax.jit`` as without
the cache.

The folder is trusted as JAX's own cache folder is: what is in it is loaded and run.

Only programs without host callbacks can be exported. The solves hold none whatever
equinox's mode (``spinejax._checks``), but other equinox runtime checks are callbacks unless
NaN-valued, so the cache is active only where equinox's checks are off or NaN-valued
(``EQX_ON_ERROR=nan``, which the console script sets; see ``spinejax_cli``). Elsewhere, and
outside ``program_cache``, a ``Program`` is exactly its ``eqx.filter_jit``.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.metadata
import os
import pickle
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import jax.core

from .._misc import whole_file

_FOLDER: ContextVar[Path | None] = ContextVar("spinejax_program_cache", default=None)
_DISTRIBUTIONS = ("jax", "jaxlib", "equinox", "diffrax", "optimistix", "lineax")
_CONFIG = (
    "jax_enable_x64",
    "jax_default_matmul_precision",
    "jax_numpy_dtype_promotion",
    "jax_numpy_rank_promotion",
    "jax_default_prng_impl",
)


@functools.cache
def _environment_key() -> str:
    """What every stored program depends on besides its own arguments (computed once a
    process: the package source is read once, ~60 files)."""
    src = hashlib.sha256()
    root = Path(__file__).resolve().parents[1]  # the package, spinejax/
    for path in sorted(root.rglob("*.py")):
        src.update(str(path.relative_to(root)).encode())
        src.update(path.read_bytes())
    versions = [f"{d}=={importlib.metadata.version(d)}" for d in _DISTRIBUTIONS]
    return repr(
        (
            src.hexdigest(),
            versions,
            jax.default_backend(),
            # the settings that change what tracing makes of the same code
            [getattr(jax.config, k) for k in _CONFIG],
            os.environ.get("EQX_ON_ERROR", "raise"),
            os.environ.get("XLA_FLAGS", ""),
        )
    )


def _exportable() -> bool:
    # equinox reads EQX_ON_ERROR once, at import; 'raise' and 'breakpoint' put host
    # callbacks in every checked program, and jax.export refuses those
    return os.environ.get("EQX_ON_ERROR", "raise") in ("nan", "off")


@contextlib.contextmanager
def program_cache(folder: str | os.PathLike) -> Iterator[None]:
    """Store and reuse traced programs in ``folder`` for the ``Program`` calls inside
    this block (this thread or task only). Inactive where EQX_ON_ERROR is neither 'nan'
    nor 'off' (module docstring)."""
    token = _FOLDER.set(Path(folder) if _exportable() else None)
    try:
        yield
    finally:
        _FOLDER.reset(token)


class Program:
    """``fn`` under ``eqx.filter_jit``, whose traced program is stored and reused inside
    ``program_cache``. Call it as the jitted function: ``Program(name, fn)(*args, **kw)``,
    keywords static. ``jit`` is the ``eqx.filter_jit`` of ``fn`` (its compile counter is
    ``jit._cached._cache_size()``)."""

    def __init__(self, name: str, fn: Callable[..., Any]):
        self.name = name
        self.fn = fn
        self.jit = eqx.filter_jit(fn)
        self._loaded: dict[str, tuple[Callable[..., Any], Any, Any] | None] = {}

    def __call__(self, *args: Any, **static: Any) -> Any:
        folder = _FOLDER.get()
        if folder is None or any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves(args)):
            return self.jit(*args, **static)
        dyn, stat = eqx.partition(args, eqx.is_array)
        leaves, treedef = jax.tree.flatten(dyn)
        text = repr((self.name, stat, static, treedef))
        if "0x" in text:  # an object address: no key that another process would match
            return self.jit(*args, **static)
        shapes = [(tuple(x.shape), str(x.dtype), _weak(x)) for x in leaves]
        key = hashlib.sha256(repr((text, shapes, _environment_key())).encode()).hexdigest()
        if key not in self._loaded:
            self._loaded[key] = self._load(
                folder / f"{self.name}-{key[:32]}", treedef, stat, static, leaves
            )
        loaded = self._loaded[key]
        if loaded is None:  # not exportable
            return self.jit(*args, **static)
        call, out_skeleton, out_static = loaded
        out = call(*leaves)
        return eqx.combine(jax.tree.unflatten(jax.tree.structure(out_skeleton), out), out_static)

    def _load(self, stem: Path, treedef, stat, static, leaves):
        path, refused = stem.with_suffix(".jaxexport"), stem.with_suffix(".unexportable")
        if refused.exists():
            return None
        try:
            blob = path.read_bytes()
            n = 8 + int.from_bytes(blob[:8], "little")
            out_skeleton, out_static = pickle.loads(blob[8:n])
            exported = jax.export.deserialize(bytearray(blob[n:]))
        except Exception:  # absent, truncated or unreadable: export it (again)
            try:
                exported, out_skeleton, out_static = self._export(treedef, stat, static, leaves)
            except Exception:  # a host callback, an effect: runs through jax.jit instead
                _write(refused, b"")
                return None
            head = pickle.dumps((out_skeleton, out_static))
            _write(path, len(head).to_bytes(8, "little") + head + exported.serialize())
        return jax.jit(exported.call), out_skeleton, out_static

    def _export(self, treedef, stat, static, leaves):
        parts: dict[str, Any] = {}

        def flat(*xs):
            out = self.fn(*eqx.combine(jax.tree.unflatten(treedef, xs), stat), **static)
            dyn_out, parts["static"] = eqx.partition(out, eqx.is_array)
            parts["skeleton"] = jax.tree.map(lambda _: 0, dyn_out)
            return jax.tree.leaves(dyn_out)

        # weak types as jax.jit would see them: they decide the dtypes of mixed arithmetic
        avals = [jax.ShapeDtypeStruct(x.shape, x.dtype, weak_type=_weak(x)) for x in leaves]
        # jax.export refuses custom calls without a compatibility guarantee across jax
        # versions (LAPACK's QR, in the fits' Levenberg-Marquardt); a stored program is
        # only ever loaded by the same jax and jaxlib (the key), so none is needed
        every_target = jax.export.DisabledSafetyCheck.custom_call("ALL")
        exported = jax.export.export(jax.jit(flat), disabled_checks=[every_target])(*avals)
        return exported, parts["skeleton"], parts["static"]


def _weak(x: Any) -> bool:
    return bool(getattr(x, "weak_type", False))


def _write(path: Path, data: bytes) -> None:
    """Whole or not at all (concurrent runs may write the same program); a folder that
    cannot be written only costs the next run its tracing."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with whole_file(path) as fh:  # an interrupt removes it half-written
            fh.write(data)
    except OSError:
        pass
