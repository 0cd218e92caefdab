"""The averaged nodal pressure element: locking-free P1 triangles without a pressure solve.

Bonet & Burton (1998, "A simple average nodal pressure tetrahedral element for incompressible and
nearly incompressible dynamic explicit applications") average the volumetric response at the
nodes. Here that is the pressure equation of the mixed element (:mod:`.pressure`) with its
pressure mass *lumped* and no stabilization:

    M_p,L p = F_vol(J),   M_p,L = row sums of ∫ N Nᵀ / κ dV₀ = diag(Σ_e∋a dV₀_e / (3κ)),
    F_vol,a = Σ_e∋a dV₀_e/3 · ln J_e / J_e,

so each nodal pressure is the volume-weighted average of the element pressures κ ln J_e / J_e of
the elements around the node, p_a = κ Σ_e∋a dV₀_e ln J_e / J_e / Σ_e∋a dV₀_e, and the element
stress takes the mean of its three nodal pressures, σ = s/J + p̄ 1, as in the mixed element. The
volumetric constraint is then counted once per node instead of once per element (about half as
many constraints as displacement unknowns on a triangulation), which is what removes the
locking; and M_p,L is diagonal, so the explicit step needs no linear solve.

The forms define it: ``forms.pressure_mass`` (row-summed) and ``forms.volumetric_force``; the
per-step division uses the compiled lumped load of :mod:`.kinematics`, tested equal to the
row-summed form in ``tests/test_nodal_pressure.py``. Units: MPa, mm² per mm of thickness.
"""

from __future__ import annotations

import numpy as np

from . import forms
from .kinematics import lumped_mass
from .pressure import volumetric_load
from .quadrature_fields import particle_bases

__all__ = ["NodalPressure", "lumped_pressure_mass"]


def lumped_pressure_mass(dV0: np.ndarray, t: np.ndarray, kappa: float, nnodes: int) -> np.ndarray:
    """M_p,L = Σ_e∋a dV₀_e / (3κ) per node (mm²/MPa): the row sums of ``forms.pressure_mass``."""
    return lumped_mass(dV0, t, 1.0 / kappa, nnodes)


class NodalPressure:
    """The averaged nodal pressure of one mesh (the interface of
    :class:`~pfem_skfem.fem.pressure.PressureProjection`).

    Parameters
    ----------
    problem : Problem
        Its material gives κ; its triangles the mesh.
    state : State
        The state at the mesh's start (positions, J).
    dV0 : ndarray, shape (nelem,)
        Stress-free element volumes (mm² per mm of thickness), constant on a mesh.
    assembly : {"kernels", "forms"}
        Whether M_p,L comes from the compiled lumped load or from the row sums of the form.
    """

    def __init__(self, problem, state, dV0: np.ndarray, assembly: str = "kernels"):
        t = problem.triangles
        self.t = t
        self.dV0 = dV0
        self.nnodes = state.x.shape[0]
        kappa = problem.material.kappa
        if assembly == "forms":

            bases = particle_bases(state.x, t)
            M = forms.pressure_mass(bases, kappa, J=state.material.J)
            self.lumped = np.asarray(M.sum(axis=1)).ravel()
        else:
            self.lumped = lumped_pressure_mass(dV0, t, kappa, self.nnodes)
        self._inverse = 1.0 / self.lumped

    def solve_load(self, f_vol: np.ndarray) -> np.ndarray:
        """Nodal pressure (MPa) of the load F_vol (mm²): p = F_vol / M_p,L."""
        return f_vol * self._inverse

    def solve(self, J: np.ndarray) -> np.ndarray:
        """Nodal pressure (MPa, positive in tension) for the element volume ratios ``J``."""
        return self.solve_load(volumetric_load(self.dV0, self.t, J, self.nnodes))
