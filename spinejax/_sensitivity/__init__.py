"""Sensitivity analysis of a spec's outputs: local (AD), Sobol (Saltelli/Jansen), Morris.

* ``local_sensitivity`` (``local``): d ln(output) / d ln(input) at the nominal point by
  forward-mode AD through the solve, as numbers and as time histories.
* ``sobol_analysis`` (``sobol``): first-order and total Sobol indices from Saltelli's
  sampling scheme with Jansen's estimators and bootstrap intervals.
* ``morris_analysis`` (``morris``): Morris elementary-effects screening through SALib.
* ``run_sensitivity`` (``run``): one method into an output folder (``spinejax sensitivity``).

Global methods need independent inputs: a spec with a ``[correlation]`` is refused for them.
"""

from .common import analysed_outputs as analysed_outputs
from .local import LOCAL_CHANNELS as LOCAL_CHANNELS
from .local import LocalSensitivity as LocalSensitivity
from .local import local_sensitivity as local_sensitivity
from .morris import MORRIS_RANGE as MORRIS_RANGE
from .morris import MorrisIndex as MorrisIndex
from .morris import MorrisOutput as MorrisOutput
from .morris import MorrisResult as MorrisResult
from .morris import morris_analysis as morris_analysis
from .plots import plot_global as plot_global
from .plots import plot_local as plot_local
from .plots import plot_local_series as plot_local_series
from .run import METHODS as METHODS
from .run import SENSITIVITY_FILES as SENSITIVITY_FILES
from .run import SensitivityResult as SensitivityResult
from .run import format_sensitivity as format_sensitivity
from .run import run_sensitivity as run_sensitivity
from .sobol import SobolEstimates as SobolEstimates
from .sobol import SobolIndex as SobolIndex
from .sobol import SobolOutput as SobolOutput
from .sobol import SobolResult as SobolResult
from .sobol import ishigami as ishigami
from .sobol import ishigami_indices as ishigami_indices
from .sobol import saltelli_unit as saltelli_unit
from .sobol import sobol_analysis as sobol_analysis
from .sobol import sobol_indices as sobol_indices
from .sobol import split_saltelli as split_saltelli
