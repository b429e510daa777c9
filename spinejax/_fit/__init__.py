"""Identification: weighted least squares through the solved model, with honest uncertainty.

``load_campaign`` reads a campaign (TOML + data CSVs) into a ``Problem``; ``fit`` runs a
vmapped multistart Levenberg-Marquardt (or optax Adam) on it and returns a ``FitResult``
with the Gauss-Newton covariance, profile likelihoods, a verdict per parameter and the chi^2
test; ``coverage_study`` checks the intervals' coverage over noise draws.
"""

from .campaign import Campaign as Campaign
from .campaign import channel_column as channel_column
from .campaign import load_campaign as load_campaign
from .campaign import read_scalar_data as read_scalar_data
from .campaign import read_series as read_series
from .campaign import scalar_from_row as scalar_from_row
from .identify import fit as fit
from .optimise import METHODS as METHODS
from .plots import FIGURES as FIGURES
from .plots import plot_all as plot_all
from .problem import FreeParameter as FreeParameter
from .problem import Problem as Problem
from .problem import ScalarData as ScalarData
from .problem import SeriesData as SeriesData
from .result import VERDICTS as VERDICTS
from .result import CoverageStudy as CoverageStudy
from .result import FitResult as FitResult
from .result import ParameterCoverage as ParameterCoverage
from .result import ParameterFit as ParameterFit
from .result import Profile as Profile
from .result import Verdict as Verdict
from .result import write_fit_mat as write_fit_mat
from .uncertainty import CHI2_95_1DOF as CHI2_95_1DOF
from .uncertainty import coverage_study as coverage_study
