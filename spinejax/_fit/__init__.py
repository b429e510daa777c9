"""Identification: weighted least squares through the solved model, with honest uncertainty.

``load_campaign`` reads a campaign (TOML + data CSVs) into a ``Problem``; ``fit`` runs a
vmapped multistart Levenberg-Marquardt (or optax Adam) on it and returns a ``FitResult``
with the Gauss-Newton covariance, profile likelihoods, a verdict per parameter and the chi^2
test; ``coverage_study`` checks the intervals' coverage over noise draws.
"""

from .campaign import Campaign as Campaign
from .campaign import load_campaign as load_campaign
from .candidate import Candidate as Candidate
from .coverage import coverage_study as coverage_study
from .data_files import channel_column as channel_column
from .data_files import read_scalar_data as read_scalar_data
from .data_files import read_series as read_series
from .data_files import scalar_from_row as scalar_from_row
from .design import Design as Design
from .design import DesignResult as DesignResult
from .design import SetScore as SetScore
from .design import candidate_jacobians as candidate_jacobians
from .design import design_experiment as design_experiment
from .design_file import load_design as load_design
from .design_report import SpreadCheck as SpreadCheck
from .design_report import format_design as format_design
from .design_report import format_set as format_set
from .design_report import plot_design as plot_design
from .design_report import spread_check as spread_check
from .design_report import write_design_csv as write_design_csv
from .identify import fit as fit
from .optimise import DECREMENT_TOL as DECREMENT_TOL
from .optimise import METHODS as METHODS
from .optimise import POLISH_STEPS as POLISH_STEPS
from .optimise import fit_compile_count as fit_compile_count
from .plots import FIGURES as FIGURES
from .plots import plot_all as plot_all
from .plots import plot_posterior as plot_posterior
from .population import PopulationFit as PopulationFit
from .posterior import ESS_MIN as ESS_MIN
from .posterior import POSTERIOR_FIGURE as POSTERIOR_FIGURE
from .posterior import RHAT_MAX as RHAT_MAX
from .posterior import Chains as Chains
from .posterior import ParameterPosterior as ParameterPosterior
from .posterior import Posterior as Posterior
from .posterior import posterior_log_density as posterior_log_density
from .posterior import sample_nuts as sample_nuts
from .posterior import sample_posterior as sample_posterior
from .posterior_display import format_posterior as format_posterior
from .problem import FreeParameter as FreeParameter
from .problem import Problem as Problem
from .problem import ScalarData as ScalarData
from .problem import SeriesData as SeriesData
from .profiles import CHI2_95_1DOF as CHI2_95_1DOF
from .result import VERDICT_RULES as VERDICT_RULES
from .result import VERDICTS as VERDICTS
from .result import CoverageStudy as CoverageStudy
from .result import DrawFit as DrawFit
from .result import FitResult as FitResult
from .result import ParameterCoverage as ParameterCoverage
from .result import ParameterFit as ParameterFit
from .result import Profile as Profile
from .result import Verdict as Verdict
from .result import write_fit_mat as write_fit_mat
from .specimens import Specimen as Specimen
from .table import format_fit as format_fit
