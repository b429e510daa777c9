"""spinejax: differentiable dynamics of the curved human spine under +Gz acceleration.

A modal Galerkin model of the 1970 curved-spine paper's equations (1)-(4), integrated with
diffrax, differentiable in every property, with fitting, uncertainty and sensitivity tools
on top. Every public name is re-exported here (the modules behind them are private):

- the model: ``Properties``, the material components (``Elastic``, ``KelvinVoigt``,
  ``SLS``, and ``ElasticLaw`` for a law of one's own; ``Material`` their interface) and
  the seats (``Rigid``, ``Cushion``; ``Seat``), the kinematics (``Moderate``, ``Exact``;
  ``Kinematics``), the restraint (``LinearRestraint``; ``Restraint``), the head-torso mass
  (``PointMass``), pulses (``constant``, ``half_sine``, ``trapezoid``, ``Tabulated``),
  ``SolveOptions``, ``simulate``, ``simulate_batch``, ``Response``, ``CHANNELS``,
  ``linear_modes``, ``dri``, the observables (``observe``, ``OBSERVABLES``);
- identification: ``load_campaign``, ``fit``, ``FitResult``, ``coverage_study``;
- uncertainty: ``load_spec``, ``run_mc``, ``McResult``, ``evaluate_samples``, ...;
- sensitivity: ``local_sensitivity``, ``sobol_analysis``, ``morris_analysis``, ...;
- reports: ``run_simulation``, ``run_paper``, ``paper_numbers``, ``plot_response``, ...;
- errors: ``SpinejaxInputError`` (bad input; subclasses ``UnitError``, ``PropertyError``,
  ``OptionError``, ``PulseError``, ``SpecError``, ``CampaignError``), ``SolveError``,
  ``OutputError``.

Importing spinejax turns on JAX's float64 mode for the process (``jax_enable_x64``), a
deliberate choice: the science needs it (tests/test_api.py checks it). float32 stays
available per call by passing float32 properties. Nothing else changes on import: the
command line's environment (``EQX_ON_ERROR``, ``XLA_FLAGS``) is set by its launcher,
``spinejax_cli``, not here.
"""

import jax as _jax

_jax.config.update("jax_enable_x64", True)

from ._components import SLS as SLS
from ._components import Cushion as Cushion
from ._components import Elastic as Elastic
from ._components import ElasticLaw as ElasticLaw
from ._components import Exact as Exact
from ._components import KelvinVoigt as KelvinVoigt
from ._components import Kinematics as Kinematics
from ._components import LinearRestraint as LinearRestraint
from ._components import Material as Material
from ._components import Moderate as Moderate
from ._components import PointMass as PointMass
from ._components import Restraint as Restraint
from ._components import Rigid as Rigid
from ._components import Seat as Seat
from ._dri import dri as dri
from ._dri import pulse_end as pulse_end
from ._errors import CampaignError as CampaignError
from ._errors import OptionError as OptionError
from ._errors import OutputError as OutputError
from ._errors import PropertyError as PropertyError
from ._errors import PulseError as PulseError
from ._errors import PulseWarning as PulseWarning
from ._errors import SolveError as SolveError
from ._errors import SpecError as SpecError
from ._errors import SpinejaxInputError as SpinejaxInputError
from ._errors import UnitError as UnitError
from ._errors import UnitWarning as UnitWarning
from ._fit import DECREMENT_TOL as DECREMENT_TOL
from ._fit import VERDICT_RULES as VERDICT_RULES
from ._fit import VERDICTS as VERDICTS
from ._fit import Campaign as Campaign
from ._fit import Candidate as Candidate
from ._fit import Chains as Chains
from ._fit import CoverageStudy as CoverageStudy
from ._fit import Design as Design
from ._fit import DesignResult as DesignResult
from ._fit import DrawFit as DrawFit
from ._fit import FitResult as FitResult
from ._fit import FreeParameter as FreeParameter
from ._fit import ParameterCoverage as ParameterCoverage
from ._fit import ParameterFit as ParameterFit
from ._fit import ParameterPosterior as ParameterPosterior
from ._fit import PopulationFit as PopulationFit
from ._fit import Posterior as Posterior
from ._fit import Problem as Problem
from ._fit import Profile as Profile
from ._fit import ScalarData as ScalarData
from ._fit import SeriesData as SeriesData
from ._fit import SetScore as SetScore
from ._fit import Specimen as Specimen
from ._fit import SpreadCheck as SpreadCheck
from ._fit import Verdict as Verdict
from ._fit import candidate_jacobians as candidate_jacobians
from ._fit import coverage_study as coverage_study
from ._fit import design_experiment as design_experiment
from ._fit import fit as fit
from ._fit import fit_compile_count as fit_compile_count
from ._fit import format_design as format_design
from ._fit import format_fit as format_fit
from ._fit import format_posterior as format_posterior
from ._fit import format_set as format_set
from ._fit import load_campaign as load_campaign
from ._fit import load_design as load_design
from ._fit import plot_design as plot_design
from ._fit import plot_posterior as plot_posterior
from ._fit import posterior_log_density as posterior_log_density
from ._fit import read_scalar_data as read_scalar_data
from ._fit import read_series as read_series
from ._fit import sample_nuts as sample_nuts
from ._fit import sample_posterior as sample_posterior
from ._fit import spread_check as spread_check
from ._fit import write_design_csv as write_design_csv
from ._inputs.forcing import Constant as Constant
from ._inputs.forcing import HalfSine as HalfSine
from ._inputs.forcing import Pulse as Pulse
from ._inputs.forcing import Tabulated as Tabulated
from ._inputs.forcing import Trapezoid as Trapezoid
from ._inputs.properties import PROPERTY_FIELDS as PROPERTY_FIELDS
from ._inputs.properties import Properties as Properties
from ._inputs.properties import check_properties as check_properties
from ._inputs.pulses import constant as constant
from ._inputs.pulses import half_sine as half_sine
from ._inputs.pulses import parse_pulse as parse_pulse
from ._inputs.pulses import trapezoid as trapezoid
from ._misc import SCHEMA_VERSION as SCHEMA_VERSION
from ._model.linear import LinearModes as LinearModes
from ._model.linear import linear_modes as linear_modes
from ._model.modal import ModelConfig as ModelConfig
from ._model.modal import assemble as assemble
from ._observables import FIT_OPTIONS as FIT_OPTIONS
from ._observables import OBSERVABLES as OBSERVABLES
from ._observables import axial_frequency as axial_frequency
from ._observables import bending_frequency as bending_frequency
from ._observables import observe as observe
from ._observables import time_of_flight as time_of_flight
from ._observables import wave_speed_tof as wave_speed_tof
from ._outputs.response import CHANNELS as CHANNELS
from ._outputs.response import FOLD_LIMIT as FOLD_LIMIT
from ._outputs.response import SLOPE_LIMIT as SLOPE_LIMIT
from ._outputs.response import STRAIN_LIMIT as STRAIN_LIMIT
from ._outputs.response import Response as Response
from ._report import OUTPUT_FILES as OUTPUT_FILES
from ._report import format_paper as format_paper
from ._report import format_peaks as format_peaks
from ._report import paper_numbers as paper_numbers
from ._report import plot_fig2 as plot_fig2
from ._report import plot_fig3 as plot_fig3
from ._report import plot_fig4 as plot_fig4
from ._report import plot_response as plot_response
from ._report import read_timeseries as read_timeseries
from ._report import run_paper as run_paper
from ._report import run_simulation as run_simulation
from ._report import summarize_run as summarize_run
from ._report import write_timeseries as write_timeseries
from ._sensitivity import LocalSensitivity as LocalSensitivity
from ._sensitivity import MorrisResult as MorrisResult
from ._sensitivity import SobolEstimates as SobolEstimates
from ._sensitivity import SobolResult as SobolResult
from ._sensitivity import format_sensitivity as format_sensitivity
from ._sensitivity import local_sensitivity as local_sensitivity
from ._sensitivity import morris_analysis as morris_analysis
from ._sensitivity import plot_global as plot_global
from ._sensitivity import plot_local as plot_local
from ._sensitivity import plot_local_series as plot_local_series
from ._sensitivity import run_sensitivity as run_sensitivity
from ._sensitivity import sobol_analysis as sobol_analysis
from ._solve.options import SolveOptions as SolveOptions
from ._solve.solve import compile_count as compile_count
from ._solve.solve import default_stepping as default_stepping
from ._solve.solve import simulate as simulate
from ._solve.solve import simulate_batch as simulate_batch
from ._solve.tangent import ForwardSensitivity as ForwardSensitivity
from ._units import G0 as G0
from ._units import time_column_scale as time_column_scale
from ._uq import MC_ACCURACY as MC_ACCURACY
from ._uq import OUTPUTS as OUTPUTS
from ._uq import Dist as Dist
from ._uq import Engine as Engine
from ._uq import Exceedance as Exceedance
from ._uq import Failure as Failure
from ._uq import Input as Input
from ._uq import McResult as McResult
from ._uq import McSettings as McSettings
from ._uq import McSummary as McSummary
from ._uq import OutputSummary as OutputSummary
from ._uq import Spec as Spec
from ._uq import evaluate_samples as evaluate_samples
from ._uq import format_summary as format_summary
from ._uq import load_spec as load_spec
from ._uq import parse_spec as parse_spec
from ._uq import plot_ecdf as plot_ecdf
from ._uq import plot_histograms as plot_histograms
from ._uq import plot_scatter as plot_scatter
from ._uq import quantile_ci as quantile_ci
from ._uq import rank_correlations as rank_correlations
from ._uq import run_mc as run_mc
from ._uq import sample_statistics as sample_statistics
from ._uq import sample_table as sample_table
from ._uq import sample_unit as sample_unit
from ._uq import summarize_samples as summarize_samples
from ._uq import wilson_interval as wilson_interval
from ._version import __version__ as __version__

#: The public names: exactly the re-exports above (``from ._x import Name as Name``;
#: tests/test_api.py checks that the two agree); everything else is private. The rule: a
#: name is public when a user's script, a notebook or the docs need it to describe a
#: column and its components, run, read and check a solve, fit, sample, analyse
#: sensitivity, report, or catch an error (the compile counters are public: the
#: no-recompile claims are the user's to check). The numerical building blocks and the
#: instruments of the tests (root finders, sample-design helpers, test functions) stay in
#: their private modules, where the tests import them.
__all__ = [
    "CHANNELS",
    "Campaign",
    "CampaignError",
    "Candidate",
    "Chains",
    "Constant",
    "CoverageStudy",
    "Cushion",
    "DECREMENT_TOL",
    "Design",
    "DesignResult",
    "Dist",
    "DrawFit",
    "Elastic",
    "ElasticLaw",
    "Exact",
    "Engine",
    "Exceedance",
    "FIT_OPTIONS",
    "FOLD_LIMIT",
    "Failure",
    "FitResult",
    "ForwardSensitivity",
    "FreeParameter",
    "G0",
    "HalfSine",
    "Input",
    "KelvinVoigt",
    "Kinematics",
    "LinearModes",
    "LinearRestraint",
    "LocalSensitivity",
    "MC_ACCURACY",
    "Material",
    "McResult",
    "McSettings",
    "McSummary",
    "ModelConfig",
    "Moderate",
    "MorrisResult",
    "OBSERVABLES",
    "OUTPUTS",
    "OUTPUT_FILES",
    "OptionError",
    "OutputError",
    "OutputSummary",
    "PROPERTY_FIELDS",
    "ParameterCoverage",
    "ParameterFit",
    "ParameterPosterior",
    "PointMass",
    "PopulationFit",
    "Posterior",
    "Problem",
    "Profile",
    "Properties",
    "PropertyError",
    "Pulse",
    "PulseError",
    "PulseWarning",
    "Response",
    "Restraint",
    "Rigid",
    "SCHEMA_VERSION",
    "SLOPE_LIMIT",
    "SLS",
    "STRAIN_LIMIT",
    "ScalarData",
    "Seat",
    "SeriesData",
    "Specimen",
    "SetScore",
    "SobolEstimates",
    "SobolResult",
    "SolveError",
    "SolveOptions",
    "Spec",
    "SpecError",
    "SpinejaxInputError",
    "SpreadCheck",
    "Tabulated",
    "Trapezoid",
    "UnitError",
    "UnitWarning",
    "VERDICTS",
    "VERDICT_RULES",
    "Verdict",
    "assemble",
    "axial_frequency",
    "bending_frequency",
    "candidate_jacobians",
    "check_properties",
    "compile_count",
    "constant",
    "coverage_study",
    "default_stepping",
    "design_experiment",
    "dri",
    "evaluate_samples",
    "fit",
    "fit_compile_count",
    "format_design",
    "format_fit",
    "format_paper",
    "format_peaks",
    "format_posterior",
    "format_sensitivity",
    "format_set",
    "format_summary",
    "half_sine",
    "linear_modes",
    "load_campaign",
    "load_design",
    "load_spec",
    "local_sensitivity",
    "morris_analysis",
    "observe",
    "paper_numbers",
    "parse_pulse",
    "parse_spec",
    "plot_design",
    "plot_ecdf",
    "plot_fig2",
    "plot_fig3",
    "plot_fig4",
    "plot_global",
    "plot_histograms",
    "plot_local",
    "plot_local_series",
    "plot_posterior",
    "plot_response",
    "plot_scatter",
    "posterior_log_density",
    "pulse_end",
    "quantile_ci",
    "rank_correlations",
    "read_scalar_data",
    "read_series",
    "read_timeseries",
    "run_mc",
    "run_paper",
    "run_sensitivity",
    "run_simulation",
    "sample_nuts",
    "sample_posterior",
    "sample_statistics",
    "sample_table",
    "sample_unit",
    "simulate",
    "simulate_batch",
    "sobol_analysis",
    "spread_check",
    "summarize_run",
    "summarize_samples",
    "time_column_scale",
    "time_of_flight",
    "trapezoid",
    "wave_speed_tof",
    "wilson_interval",
    "write_design_csv",
    "write_timeseries",
]
