"""Uncertainty quantification: specs, sampling, the sharded Monte Carlo engine, statistics.

A *spec* (TOML, see ``docs/uncertainty.md``) gives a distribution for some of the
properties (the rest fixed at the preset or at given values), the forcing (a pulse shape and
a G level, each fixed or uncertain), the outputs of interest and an optional failure criterion.

``load_spec`` parses and checks a spec (every error is a ``SpecError`` naming the field);
``run_mc`` draws the samples (seeded; plain or scrambled-Sobol), evaluates them chunk by
chunk on every device JAX sees (``jax.shard_map`` over the sample axis; inside, ``vmap`` on an
accelerator and ``lax.map``, one sample at a time, on a CPU) and streams each chunk to a
parquet file listed in ``manifest.json``, so a run that was stopped resumes where it
stopped. When every chunk is done it writes ``samples.parquet``, ``summary.json`` and the
figures.

Failed solves (``ok`` false) and samples that leave the model's validity range are kept in the
sample table, counted in the summary by reason, and left out of the statistics (which are
taken over the successful samples, with the counts stated) - never silently dropped.

Modules: ``distributions`` (Dist, uniforms, copula), ``spec`` (Spec, Input, Failure,
McSettings, OUTPUTS), ``parse`` (load_spec, parse_spec), ``pulses``, ``engine`` (Engine,
evaluate_samples, sample_table), ``statistics``, ``run`` (run_mc, McResult), ``plots``.
"""

from .distributions import EPS as EPS
from .distributions import Dist as Dist
from .distributions import sample_unit as sample_unit
from .engine import Engine as Engine
from .engine import evaluate_samples as evaluate_samples
from .engine import peak_outputs as peak_outputs
from .engine import sample_table as sample_table
from .parse import SpecParser as SpecParser
from .parse import load_spec as load_spec
from .parse import parse_spec as parse_spec
from .plots import axis_label as axis_label
from .plots import plot_all as plot_all
from .plots import plot_ecdf as plot_ecdf
from .plots import plot_histograms as plot_histograms
from .plots import plot_scatter as plot_scatter
from .pulses import pulse_end_time as pulse_end_time
from .pulses import scaled_pulse as scaled_pulse
from .pulses import unit_pulse as unit_pulse
from .run import McResult as McResult
from .run import run_mc as run_mc
from .spec import DEFAULT_OUTPUTS as DEFAULT_OUTPUTS
from .spec import FIELDS as FIELDS
from .spec import MC_ACCURACY as MC_ACCURACY
from .spec import MC_STEPPINGS as MC_STEPPINGS
from .spec import OUTPUTS as OUTPUTS
from .spec import Failure as Failure
from .spec import Input as Input
from .spec import McSettings as McSettings
from .spec import Spec as Spec
from .spec import display_kind as display_kind
from .statistics import CENSORING_NOTE as CENSORING_NOTE
from .statistics import Exceedance as Exceedance
from .statistics import McSummary as McSummary
from .statistics import OutputSummary as OutputSummary
from .statistics import censoring_caveat as censoring_caveat
from .statistics import format_summary as format_summary
from .statistics import quantile_ci as quantile_ci
from .statistics import rank_correlations as rank_correlations
from .statistics import sample_statistics as sample_statistics
from .statistics import scale_statistics as scale_statistics
from .statistics import summarize_samples as summarize_samples
from .statistics import wilson_interval as wilson_interval
