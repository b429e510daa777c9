"""spinejax: differentiable dynamics of the curved human spine under +Gz acceleration.

A modal Galerkin model of the 1970 curved-spine paper's equations (1)-(4), integrated with
diffrax, differentiable in every property. float64 is enabled on import (the science needs
it); pass float32 properties for throughput.
"""

import importlib.metadata
import os
import sys


def _is_cli_process() -> bool:
    """True for `spinejax ...` (the console script) and `python -m spinejax._cli ...`."""
    args = list(getattr(sys, "orig_argv", ()))[1:]
    while args:
        a = args.pop(0)
        if a in ("-W", "-X", "--check-hash-based-pycs"):  # interpreter options with a value
            args = args[1:]
        elif a.startswith("-m"):
            return (a[2:] or (args[0] if args else "")) == "spinejax._cli"
        elif a.startswith("-c") or a == "-":
            return False
        elif not a.startswith("-"):  # the script: bin/spinejax, Scripts/spinejax.exe
            return os.path.splitext(os.path.basename(a))[0] == "spinejax"
    return False


if _is_cli_process() and "equinox" not in sys.modules:
    # equinox's runtime checks (diffrax's own "saveat.ts must lie between t0 and t1", ...)
    # are host callbacks, and JAX never stores a program with a host callback in its
    # persistent compilation cache: every CLI run recompiled the solve (3 s). The CLI
    # validates its inputs on the host before any solve, so it asks equinox to turn a failed
    # check into NaN instead (documented equinox setting), which check() then reports as a
    # failed solve. The Python API keeps equinox's default (raise).
    os.environ.setdefault("EQX_ON_ERROR", "nan")
    # One XLA device per CPU core, so `spinejax mc` / `sensitivity` run one solve per core
    # (on a CPU that beats vmapping a batch on one device; see batch_chunk). Accelerators are
    # unaffected, and a device count already in XLA_FLAGS is kept.
    _flags = os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" not in _flags:
        _n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
        os.environ["XLA_FLAGS"] = f"{_flags} --xla_force_host_platform_device_count={_n or 1}"

import jax

jax.config.update("jax_enable_x64", True)

from ._basis import axial_roots as axial_roots
from ._forcing import Constant as Constant
from ._forcing import HalfSine as HalfSine
from ._forcing import Pulse as Pulse
from ._forcing import Tabulated as Tabulated
from ._forcing import Trapezoid as Trapezoid
from ._forcing import constant as constant
from ._forcing import half_sine as half_sine
from ._forcing import parse_pulse as parse_pulse
from ._forcing import trapezoid as trapezoid
from ._linear import LinearModes as LinearModes
from ._linear import linear_modes as linear_modes
from ._model import ModelConfig as ModelConfig
from ._model import assemble as assemble
from ._properties import PROPERTY_FIELDS as PROPERTY_FIELDS
from ._properties import Properties as Properties
from ._solve import CHANNELS as CHANNELS
from ._solve import Response as Response
from ._solve import SolveError as SolveError
from ._solve import simulate as simulate
from ._solve import simulate_batch as simulate_batch
from ._units import G0 as G0
from ._units import UnitError as UnitError

try:
    __version__ = importlib.metadata.version("spinejax")
except importlib.metadata.PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0+unknown"
