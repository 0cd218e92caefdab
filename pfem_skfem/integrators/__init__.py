"""Time integrators over one mesh, as generators of states (docs/physics.md §5–6).

* :mod:`.base` — :class:`TimeIntegrator`, the one interface of both schemes (``advance(state, h)``);
* :mod:`.explicit` — central differences with the mixed pressure solve;
* :mod:`.explicit_kernels` — the fused compiled passes of one explicit step;
* :mod:`.stable_step` — the stable steps of the explicit scheme and of its heat equation;
* :mod:`.implicit` — trapezoidal Newmark with Newton–Raphson on the u–p system;
* :mod:`.newton` — Newton controls and the line search of the implicit step;
* :mod:`.thermal` — forward- and backward-Euler heat conduction with the plastic heat source;
* :mod:`.energy` — energies and support reactions of a state;
* :mod:`.energy_balance` — Belytschko's energy balance of the explicit scheme;
* :mod:`.failure` — :class:`NumericalFailure`, with the kind of failure.

Every integrator takes ``assembly="kernels"`` (the compiled kernels, default) or ``"forms"``
(every operator through the scikit-fem forms that define it; :data:`ASSEMBLIES`).

Units: mm, s, N, MPa, K, mJ.
"""

from .failure import FAILURE_KINDS, NumericalFailure
from .base import CarriedIncrement, TimeIntegrator, equal_substeps
from .stable_step import StableStep, stable_time_step
from .explicit import ExplicitIntegrator
from .newton import NewtonOptions
from .implicit import ImplicitIntegrator

from .thermal import ASSEMBLIES, ExplicitHeat, ImplicitHeat
from .energy import hyperelastic_energy, kinetic_energy_consistent, reaction

__all__ = [
    "ASSEMBLIES", "CarriedIncrement", "equal_substeps", "ExplicitHeat", "ExplicitIntegrator", "FAILURE_KINDS", "hyperelastic_energy",
    "ImplicitHeat", "ImplicitIntegrator", "kinetic_energy_consistent", "NewtonOptions",
    "NumericalFailure", "reaction", "StableStep", "stable_time_step", "TimeIntegrator"
]
