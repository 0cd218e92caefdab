"""One remesh of a run's state: the fields of the schema (:mod:`.state_fields`) through the PFEM
remeshing pipeline (:func:`pfem_skfem.pfem.remesh.remesh`) onto a new particle cloud and mesh.

Units: mm, s, MPa, MPa/s.
"""

from __future__ import annotations

import logging

import numpy as np

from ...contact import Tool
from ...fem import State, volume_ratio_from_pressure
from ...integrators import NumericalFailure
from ...pfem import RemeshError, remesh
from .state_fields import element_fields, nodal_fields, state_from_fields

__all__ = ["remesh_state"]


def remesh_state(s: State, x0: np.ndarray, triangles: np.ndarray, segments: np.ndarray,
                 tool: Tool, options, *, mixed: bool, kappa: float, extra_nodal: dict | None = None):
    """Remesh ``s`` (particles ``x0`` at the start of the run, mesh ``triangles`` (nelem, 3) and
    boundary ``segments``) with ``options`` (:class:`~pfem_skfem.pfem.RemeshOptions`) around
    ``tool`` (the tool at ``s.t``).

    The new state lives on the new cloud. ``mixed``: J of each new
    element from the transferred pressure and the bulk modulus ``kappa`` (MPa). ``extra_nodal``:
    more per-particle arrays (name → (nnodes, ...)) to transfer like the state's nodal fields.
    Returns ``(state, x0, triangles, segments, record, extra)``, ``extra`` the ``extra_nodal``
    arrays on the new particles (empty without them). Raises
    :class:`~pfem_skfem.integrators.NumericalFailure` (kind ``"remesh"``) if remeshing fails.
    """
    nodal = nodal_fields(s, x0)
    extra = dict(extra_nodal or {})
    clash = set(extra) & set(nodal)
    if clash:
        raise ValueError(f"extra_nodal names clash with the state's nodal fields: {sorted(clash)}")
    nodal.update(extra)
    try:
        # the indicator is σ_JC ė^p per unit reference volume, read from the stored plastic power
        # (rebuilding it from the heat source would divide by η_p, which may be 0)
        res = remesh.remesh(s.x.T, segments, element_fields(s), nodal, triangles.T,
                            options, plastic_power=s.plastic_power * s.material.J, obstacle=tool,
                            displacement_fields=("u",), build_mesh=False, log_level=logging.DEBUG)
    except RemeshError as err:
        raise NumericalFailure(f"remeshing failed: {err}", kind="remesh", step=s.step, time=s.t,
                               last_good=s) from err
    e, n = res.element_fields, res.nodal_fields
    new_triangles = np.ascontiguousarray(res.triangles.T)
    if mixed:
        # J of a new element from the pressure field (κ ln J / J = p̄), not from the closest old
        # element: copied J's accumulate noise remesh after remesh (J from 0.65 to 2.5 after
        # 0.14 mm of a cut), which the P1/P1-PPP constraint does not see element by element
        e["J"] = volume_ratio_from_pressure(n["p"][new_triangles].mean(axis=1), kappa)
    # the contact force is transferred like every nodal field (surviving particles keep theirs):
    # the implicit contact's multipliers start from it, so a resumed run repeats the uninterrupted
    # one; the explicit correction recomputes it (with friction, its tangential history now goes on
    # across a remesh instead of restarting from zero)
    state, new_x0 = state_from_fields(e, n, np.ascontiguousarray(res.points.T), t=s.t, step=s.step,
                                      dt=s.dt)
    extra_new = {k: np.ascontiguousarray(n[k]) for k in extra}
    return state, new_x0, new_triangles, res.segments, res.record, extra_new
