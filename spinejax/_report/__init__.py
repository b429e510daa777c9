"""Reports of runs: summaries (``summary.json``), time series (``timeseries.csv``), the
figures, and the one-call runs behind ``spinejax simulate`` (``run_simulation``) and
``spinejax paper`` (``run_paper``).

Output goes to a staging folder beside the target that is renamed into place only when
everything has been written, so a folder under the target's name is always complete.
"""

from .output import OUTPUT_FILES as OUTPUT_FILES
from .paper import PAPER_CLAIMS as PAPER_CLAIMS
from .paper import PAPER_DURATION as PAPER_DURATION
from .paper import PAPER_LEVELS as PAPER_LEVELS
from .paper import format_paper as format_paper
from .paper import paper_numbers as paper_numbers
from .paper import paper_options as paper_options
from .paper import run_paper as run_paper
from .peaks import describe_pulse as describe_pulse
from .peaks import peak_table as peak_table
from .peaks import pulse_record as pulse_record
from .peaks import summarize_run as summarize_run
from .plots import plot_fig2 as plot_fig2
from .plots import plot_fig3 as plot_fig3
from .plots import plot_fig4 as plot_fig4
from .plots import plot_response as plot_response
from .plots import shade_invalid as shade_invalid
from .single import FORMATS as FORMATS
from .single import format_peaks as format_peaks
from .single import run_simulation as run_simulation
from .summary import UNITS as UNITS
from .summary import bending_shares as bending_shares
from .summary import channel_stats as channel_stats
from .summary import channel_unit as channel_unit
from .summary import check_units as check_units
from .summary import dri_summary as dri_summary
from .summary import property_table as property_table
from .summary import solve_settings as solve_settings
from .summary import validity_flags as validity_flags
from .timeseries import read_timeseries as read_timeseries
from .timeseries import write_timeseries as write_timeseries
