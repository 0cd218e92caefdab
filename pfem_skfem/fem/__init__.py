"""Finite elements on P1 triangles: the scikit-fem forms that define every operator, the compiled
kernels that run them per step, the pressure projection, and the problem definition.

* :mod:`.forms` — every operator as a scikit-fem ``BilinearForm``/``LinearForm`` (the specification);
* :mod:`.quadrature_fields` — the bases and the quadrature fields the forms read;
* :mod:`.kinematics` — P1 gradients, deformation gradients and the element loops of the per-step
  operators (internal force, lumped mass and scalar loads, conduction product; compiled);
* :mod:`.element_matrices` — the P1 element stiffness and conductivity blocks (compiled);
* :mod:`.assembly` — fixed sparsity patterns and compiled fills of the Newton and heat matrices;
* :mod:`.pressure` — the Polynomial Pressure Projection of the mixed u–p element;
* :mod:`.problem` — :class:`Problem`, :class:`State`, boundary conditions.

Units: mm, s, N, MPa, K.
"""

from .nodal_pressure import NodalPressure, lumped_pressure_mass
from .problem import FORMULATIONS, Dirichlet, Problem, State, ThermalDirichlet

from .kinematics import (conduction_into, element_gradients, gradients_into, internal_force_into,
                         lumped_mass, scalar_load_into)
from .element_matrices import elastic_moduli, element_conductivity, element_stiffness
from .pressure import pressure_matrix, volume_ratio_from_pressure, volumetric_load
from .quadrature_fields import particle_bases

__all__ = [
    "NodalPressure", "lumped_pressure_mass", "FORMULATIONS",
    "conduction_into", "Dirichlet", "elastic_moduli", "element_conductivity", "element_gradients",
    "element_stiffness", "gradients_into", "internal_force_into", "lumped_mass", "particle_bases", "pressure_matrix", "Problem",
    "scalar_load_into", "State", "ThermalDirichlet", "volume_ratio_from_pressure",
    "volumetric_load"
]
