"""The model's components: one file per kind, each an ``eqx.Module`` with one interface.

Today: the column's material (``material``) and the seat (``seat``). The head mass, the
restraint and the kinematics are still properties (``Properties``) and an option of the
solve (``SolveOptions.kinematics``); docs/components.md says what a component must
provide."""

from .material import MATERIALS as MATERIALS
from .material import SLS as SLS
from .material import Elastic as Elastic
from .material import ElasticLaw as ElasticLaw
from .material import KelvinVoigt as KelvinVoigt
from .material import Material as Material
from .seat import SEATS as SEATS
from .seat import Cushion as Cushion
from .seat import Rigid as Rigid
from .seat import Seat as Seat
