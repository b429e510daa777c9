"""diffrax's runtime checks inside spinejax's solves, traced without host callbacks.

``diffrax.diffeqsolve`` checks at run time, with ``equinox.error_if``, that the save times
increase and lie between t0 and t1. Under equinox's default (``EQX_ON_ERROR=raise``) each
check is a host callback in the compiled program, and JAX never stores a program with a host
callback in its persistent compilation cache (nor can ``jax.export`` serialise one): every
process would compile every solve again. spinejax makes those checks true before any solve
(``SolveOptions`` refuses save times that are not finite, non-negative and strictly
increasing; t0 = 0 and t1 is the last save time; the DRI's are a ``linspace`` from 0 to its
t1), so they cannot fire. Traced inside ``nan_checks()``, equinox builds them as it does
under ``EQX_ON_ERROR=nan``: a failed check would make the output NaN, which spinejax reports
as a failed solve (``ok`` False), and the program holds no callback.

Only ``raise`` is changed: a user's ``breakpoint`` (debugging) or ``off`` is kept. equinox
reads the mode while it traces a check, so the context only has to cover the tracing of
the solve. It passes ``on_error='nan'`` explicitly (the hidden argument of
``equinox.error_if``) rather than changing equinox's global mode: equinox traces its
checks through a jitted helper whose cache would otherwise return a check traced under
the other mode. A lock keeps two threads tracing at once from restoring each other's.

The one check spinejax means to raise, a failed single solve of ``simulate(throw=True)``
under ``jit``, ``grad`` or ``vmap`` (``raise_if``), is placed outside the solve's own
program, on its outputs, in the caller's trace: the solve's program stays free of host
callbacks (it is the one stored). It follows equinox's mode, so where that is ``nan`` (the
console script's) or ``off`` it adds no callback either.
"""

from __future__ import annotations

import contextlib
import functools
import threading
from collections.abc import Iterator
from typing import Any

from equinox import _errors as _eqx_errors

_LOCK = threading.RLock()
_RAISING = _eqx_errors.branched_error_if


@functools.wraps(_RAISING)
def _as_nan(x, pred, index, msgs, *, on_error: Any = "default"):
    return _RAISING(x, pred, index, msgs, on_error="nan" if on_error == "default" else on_error)


def raise_if(x, pred, index, msgs):
    """``equinox.branched_error_if(x, pred, index, msgs)`` in equinox's own mode
    (``EQX_ON_ERROR``, as equinox read it), passed explicitly: equinox caches the traced
    check by its arguments, so a check traced under one mode is not reused under another.
    'raise': a host callback in the caller's program that raises ``msgs[index]`` where
    ``pred``; 'nan': the arrays of ``x`` become NaN there, no callback; 'off': ``x``."""
    mode: Any = getattr(_eqx_errors, "EQX_ON_ERROR", "default")
    return _RAISING(x, pred, index, msgs, on_error=mode)


@contextlib.contextmanager
def nan_checks() -> Iterator[None]:
    """Trace equinox's runtime checks as NaN-valued instead of raising host callbacks
    (only where equinox's mode is its default, ``raise``)."""
    if getattr(_eqx_errors, "EQX_ON_ERROR", None) != "raise":
        yield
        return
    with _LOCK:
        before = _eqx_errors.branched_error_if
        _eqx_errors.branched_error_if = _as_nan
        try:
            yield
        finally:
            _eqx_errors.branched_error_if = before
