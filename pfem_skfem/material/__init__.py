"""The workpiece material: Johnson–Cook law, internal variables, J2 return mapping, tangent.

* :mod:`.johnson_cook` — the parameters (:class:`JohnsonCook`, :data:`AISI_4340`);
* :mod:`.flow_stress_kernel` — the compiled Johnson–Cook flow stress and its slopes (the law);
* :mod:`.state` — :class:`MaterialState`, the internal variables at integration points;
* :mod:`.radial_return_kernel` — the compiled finite-strain radial return (Simo & Hughes Box 9.1);
* :mod:`.workspace` — :class:`ReturnMappingWorkspace`, its preallocated arrays and pass order;
* :mod:`.return_mapping` — :func:`return_mapping` (checked, allocating) and :func:`mixed_cauchy`;
* :mod:`.tangent_kernel`, :mod:`.tangent` — the consistent spatial tangent (Box 9.2 / App. B);
* :mod:`.driver` — :func:`drive`, one material point through a deformation history.

Each law exists once, as compiled kernels; the numpy oracle they are tested against is
``tests/material_oracle.py``. Units: MPa, K, s, t/mm³.
"""

from .johnson_cook import AISI_4340, EPS_P_TINY, JohnsonCook
from .flow_stress_kernel import homologous, jc_arguments, plastic_heat, plastic_power
from .state import MaterialState, to_3x3
from .workspace import (SIGMA_IRREDUCIBLE, SIGMA_MIXED, SIGMA_NONE, ReturnMappingWorkspace,
                        material_parameters, trial_inputs_from_f)
from .return_mapping import ReturnMapping, mixed_cauchy, return_mapping
from .tangent import spatial_tangent
from .driver import DriveResult, drive

__all__ = [
    "AISI_4340", "drive", "DriveResult", "EPS_P_TINY", "homologous", "jc_arguments", "JohnsonCook",
    "plastic_heat", "plastic_power",
    "material_parameters",
    "MaterialState", "mixed_cauchy", "return_mapping", "ReturnMapping", "ReturnMappingWorkspace",
    "SIGMA_IRREDUCIBLE", "SIGMA_MIXED", "SIGMA_NONE", "spatial_tangent", "to_3x3",
    "trial_inputs_from_f",
]
