"""spinejax: differentiable dynamics of the curved human spine under +Gz acceleration.

A modal Galerkin model of the 1970 curved-spine paper's equations (1)-(4), integrated with
diffrax, differentiable in every property. float64 is enabled on import (the science needs
it); pass float32 properties for throughput.
"""

import importlib.metadata

import jax

# Deliberate and documented (README, tests/test_api.py): the science needs float64, so
# importing spinejax turns on JAX's x64 mode for the process. float32 stays available per
# call (pass float32 properties); nothing else is changed on import.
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
from ._errors import CampaignError as CampaignError
from ._errors import OptionError as OptionError
from ._errors import OutputError as OutputError
from ._errors import PropertyError as PropertyError
from ._errors import PulseError as PulseError
from ._errors import SolveError as SolveError
from ._errors import SpecError as SpecError
from ._errors import SpinejaxInputError as SpinejaxInputError
from ._errors import UnitError as UnitError
from ._model import ModelConfig as ModelConfig
from ._model import assemble as assemble
from ._properties import PROPERTY_FIELDS as PROPERTY_FIELDS
from ._options import SolveOptions as SolveOptions
from ._properties import Properties as Properties
from ._properties import check_properties as check_properties
from ._response import CHANNELS as CHANNELS
from ._response import SLOPE_LIMIT as SLOPE_LIMIT
from ._response import STRAIN_LIMIT as STRAIN_LIMIT
from ._response import Response as Response
from ._solve import compile_count as compile_count
from ._solve import simulate as simulate
from ._solve import simulate_batch as simulate_batch
from ._units import G0 as G0

# ---- fitting (spinejax._fit) ----
# ---- uncertainty (spinejax._uq) ----
# ---- sensitivity (spinejax._sensitivity) ----
# ---- reports (spinejax._report), DRI, observables ----

try:
    __version__ = importlib.metadata.version("spinejax")
except importlib.metadata.PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0+unknown"
