"""The rigid tool and its contact with the workpiece.

* :mod:`.tool` — tool geometry: signed distance, closest feature, normal;
* :mod:`.penalty` — penalty contact of the implicit scheme and its consistent stiffness;
* :mod:`.predictor_corrector` — predictor–corrector contact of the explicit scheme;
* :mod:`.self_contact` — self-contact of the workpiece boundary (a chip landing on the workpiece);
* :mod:`.tool_contact` — :class:`ToolContact`, the contact model both integrators call, and the
  forces on the tool.

Units: mm, s, N.
"""

from .tool import Region, Tool
from .penalty import PenaltyResult, blocks_to_sparse, penalty_contact, uzawa_update
from .predictor_corrector import CorrectorResult, predictor_corrector
from .tool_contact import ToolContact, tool_forces
from .self_contact import SelfContact, closest_facing_gap, facing_pairs

__all__ = [
    "blocks_to_sparse", "CorrectorResult", "penalty_contact", "PenaltyResult", "predictor_corrector",
    "Region", "SelfContact", "closest_facing_gap", "facing_pairs", "Tool", "tool_forces", "ToolContact", "uzawa_update"
]
