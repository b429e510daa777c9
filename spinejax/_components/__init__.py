"""The model's components: one file per kind, each an ``eqx.Module`` with one interface.

The column's material (``material``), the seat (``seat``), the lateral restraint
(``restraint``) and the kinematics (``kinematics``), each a field of ``SolveOptions``, and
the head-torso mass (``head``: ``PointMass``, the one head, of the properties lam_bar,
``head_offset``, ``head_inertia``; the module says why there is one).
docs/components.md says what a component must provide."""

from .head import PointMass as PointMass
from .kinematics import KINEMATICS as KINEMATICS
from .kinematics import Exact as Exact
from .kinematics import Kinematics as Kinematics
from .kinematics import Moderate as Moderate
from .material import MATERIALS as MATERIALS
from .material import SLS as SLS
from .material import Elastic as Elastic
from .material import ElasticLaw as ElasticLaw
from .material import KelvinVoigt as KelvinVoigt
from .material import Material as Material
from .restraint import RESTRAINTS as RESTRAINTS
from .restraint import LinearRestraint as LinearRestraint
from .restraint import Restraint as Restraint
from .seat import SEATS as SEATS
from .seat import Cushion as Cushion
from .seat import Rigid as Rigid
from .seat import Seat as Seat
