"""The field schema of a run: which arrays of a :class:`~pfem_skfem.fem.State` live on elements and
which on particles, and how they go to and from named dicts.

One schema serves the three places that take a state apart: remeshing (element fields are
transferred by closest-point projection, nodal fields kept per particle), the checkpoint and the
restore. ``x0`` (the particle's position at the start of the run, for chip detection and output)
is a nodal field of the run, not of the State. The particle positions ``x`` are not a field:
remeshing moves and inserts particles, and a checkpoint stores them under ``"x"``.

Units as in the package: mm, mm/s, mm/s², MPa, K, N, 1/s, MPa/s.
"""

from __future__ import annotations

import numpy as np

from ...fem import State
from ...material import MaterialState

__all__ = ["ELEMENT_FIELDS", "NODAL_FIELDS", "element_fields", "nodal_fields", "state_from_fields",
           "pack_state", "unpack_state"]

#: per element: b̄ᵉ (nelem, 4), ēᵖ, J, ė^p (1/s), heat source and plastic power (MPa/s), Cauchy
#: stress (nelem, 4) MPa
ELEMENT_FIELDS = ("be_bar", "eps_p", "J", "eps_p_rate", "heat_source", "plastic_power", "stress")
#: per particle: start position x0 and displacement u (mm), v, a, pressure p (MPa), temperature T
#: (K), contact force (N/mm, per mm of thickness)
NODAL_FIELDS = ("x0", "u", "v", "a", "p", "T", "contact_force")

_MATERIAL = ("be_bar", "eps_p", "J")


def element_fields(state: State) -> dict[str, np.ndarray]:
    """The element fields of ``state`` by name (:data:`ELEMENT_FIELDS`); arrays are not copied."""
    return {k: getattr(state.material, k) if k in _MATERIAL else getattr(state, k)
            for k in ELEMENT_FIELDS}


def nodal_fields(state: State, x0: np.ndarray) -> dict[str, np.ndarray]:
    """The nodal fields of ``state`` and the run's start positions ``x0`` (:data:`NODAL_FIELDS`)."""
    return {k: x0 if k == "x0" else getattr(state, k) for k in NODAL_FIELDS}


def state_from_fields(element: dict, nodal: dict, x: np.ndarray, *, t: float, step: int,
                      dt: float) -> tuple[State, np.ndarray]:
    """The State on particles ``x`` (n, 2) from the fields of :data:`ELEMENT_FIELDS` and
    :data:`NODAL_FIELDS`, and the start positions ``x0``; time ``t`` (s), ``step``, ``dt`` (s)."""
    material = MaterialState(**{k: element[k] for k in _MATERIAL})
    rest = {k: element[k] for k in ELEMENT_FIELDS if k not in _MATERIAL}
    rest.update({k: nodal[k] for k in NODAL_FIELDS if k != "x0"})
    return State(t=t, step=step, x=x, material=material, dt=dt, **rest), nodal["x0"]


def pack_state(state: State, x0: np.ndarray) -> dict[str, np.ndarray]:
    """Every array of the state, ``x`` and ``x0`` in one flat dict (for a checkpoint)."""
    return {"x": state.x, **element_fields(state), **nodal_fields(state, x0)}


def unpack_state(arrays: dict, *, t: float, step: int, dt: float) -> tuple[State, np.ndarray]:
    """Inverse of :func:`pack_state`: (State, x0)."""
    return state_from_fields(arrays, arrays, arrays["x"], t=t, step=step, dt=dt)
