"""spinejax: differentiable dynamics of the curved human spine under +Gz acceleration.

A modal Galerkin model of the 1970 curved-spine paper's equations (1)-(4), integrated with
diffrax, differentiable in every property. float64 is enabled on import (the science needs
it); pass float32 properties for throughput.
"""

import importlib.metadata

import jax

jax.config.update("jax_enable_x64", True)

from ._basis import axial_roots as axial_roots
from ._forcing import (
    Constant as Constant,
    HalfSine as HalfSine,
    Pulse as Pulse,
    Tabulated as Tabulated,
    Trapezoid as Trapezoid,
    constant as constant,
    half_sine as half_sine,
    parse_pulse as parse_pulse,
    trapezoid as trapezoid,
)
from ._linear import LinearModes as LinearModes, linear_modes as linear_modes
from ._model import ModelConfig as ModelConfig, assemble as assemble
from ._properties import PROPERTY_FIELDS as PROPERTY_FIELDS, Properties as Properties
from ._solve import (
    CHANNELS as CHANNELS,
    Response as Response,
    SolveError as SolveError,
    simulate as simulate,
    simulate_batch as simulate_batch,
)
from ._units import G0 as G0, UnitError as UnitError

try:
    __version__ = importlib.metadata.version("spinejax")
except importlib.metadata.PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0+unknown"
