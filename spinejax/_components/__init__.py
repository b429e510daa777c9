"""The model's components: one file per kind, each an ``eqx.Module`` with one interface.

Today: the column's material (``material``). The seat, the head mass, the restraint and the
kinematics are still options of the solve (``SolveOptions.seat``, ``kinematics``) and
properties (``Properties``); docs/components.md says what a component must provide."""

from .material import MATERIALS as MATERIALS
from .material import SLS as SLS
from .material import Elastic as Elastic
from .material import ElasticLaw as ElasticLaw
from .material import KelvinVoigt as KelvinVoigt
from .material import Material as Material
