"""The fields of a state as written per frame: names, where they live, units (docs/physics.md §2).

Fields written per frame (:func:`frame_fields`; units of docs/physics.md §2). Vectors are written with a
zero z component, as ParaView expects 3-component vectors.

=================  ======  ======  ==========================================================
name               where   unit    meaning
=================  ======  ======  ==========================================================
displacement       point   mm      u, from the start of the run
velocity           point   mm/s    v
acceleration       point   mm/s²   a
pressure           point   MPa     nodal pressure p = tr σ / 3: positive in TENSION (zeros if irreducible)
PRESS              point   MPa     −p: positive in compression, the sign of Abaqus' PRESS
temperature        point   K       θ
contact_force      point   N/mm    force of the tool on the workpiece node, per mm of thickness
von_mises          cell    MPa     von Mises stress of the Cauchy stress (with σ_zz)
stress_xx ... _zz  cell    MPa     Cauchy stress components xx, yy, xy, zz
eps_p              cell    –       equivalent plastic strain ēᵖ
eps_p_rate         cell    1/s     equivalent plastic strain rate ė^p
heat_source        cell    MPa/s   plastic heat source r = η_p σ_JC ė^p / J (= mW/mm³)
plastic_power      cell    MPa/s   plastic power σ_JC ė^p / J per unit current volume
J                  cell    –       total volume ratio J
=================  ======  ======  ==========================================================

In a ``.vtu`` file each array carries its unit in its name, ``"<name> [<unit>]"``
(:func:`vtk_array_name`: ``temperature [K]``, ``eps_p [-]``), which is where ParaView shows it (the
colouring menu, the colour bar's title, the spreadsheet's header); :func:`field_name` strips it
again, and :func:`pfem_skfem.io.vtk.read_frame` returns the arrays under their plain names. Arrays
not in the table (a caller's extra fields) keep their name.

Frame-level values (``.vtu`` FieldData): ``TimeValue`` and ``time`` (s), ``travel`` (mm), ``step``.

The tool is written beside the frames as its own series (``tool.pvd``, ``tool_<index>.vtu``: a
closed polyline of :meth:`pfem_skfem.contact.tool.Tool.outline` at the frame's time, mm).
"""

from __future__ import annotations

import re

import numpy as np

__all__ = ["FIELDS", "FRAME_VALUES", "field_name", "frame_fields", "von_mises", "vtk_array_name",
           "vec3"]

#: name -> (location, unit, label for plots); the table of the module docstring.
FIELDS: dict[str, tuple[str, str, str]] = {
    "displacement": ("point", "mm", "displacement"),
    "velocity": ("point", "mm/s", "velocity"),
    "acceleration": ("point", "mm/s²", "acceleration"),
    "pressure": ("point", "MPa", "pressure (tension +)"),
    "PRESS": ("point", "MPa", "PRESS (compression +)"),
    "temperature": ("point", "K", "temperature"),
    "contact_force": ("point", "N/mm", "contact force"),
    "von_mises": ("cell", "MPa", "von Mises stress"),
    "stress_xx": ("cell", "MPa", "stress xx"),
    "stress_yy": ("cell", "MPa", "stress yy"),
    "stress_xy": ("cell", "MPa", "stress xy"),
    "stress_zz": ("cell", "MPa", "stress zz"),
    "eps_p": ("cell", "-", "equivalent plastic strain"),
    "eps_p_rate": ("cell", "1/s", "plastic strain rate"),
    "heat_source": ("cell", "MPa/s", "plastic heat source"),
    "plastic_power": ("cell", "MPa/s", "plastic power"),
    "J": ("cell", "-", "volume ratio J"),
}

#: frame-level FieldData name -> unit
FRAME_VALUES: dict[str, str] = {"TimeValue": "s", "time": "s", "travel": "mm", "step": "-"}


def vtk_array_name(name: str) -> str:
    """The name of field ``name`` in a ``.vtu`` file: ``"<name> [<unit>]"`` for a field of
    :data:`FIELDS`, ``name`` itself for any other array.

    Examples
    --------
    >>> vtk_array_name("temperature"), vtk_array_name("eps_p"), vtk_array_name("flag")
    ('temperature [K]', 'eps_p [-]', 'flag')
    """
    return f"{name} [{FIELDS[name][1]}]" if name in FIELDS else name


_UNIT_SUFFIX = re.compile(r"^(?P<name>.+?) \[[^\[\]]*\]$")


def field_name(array_name: str) -> str:
    """The plain field name of a ``.vtu`` array name (the inverse of :func:`vtk_array_name`).

    Examples
    --------
    >>> field_name("temperature [K]"), field_name("contact_force [N/mm]"), field_name("flag")
    ('temperature', 'contact_force', 'flag')
    """
    m = _UNIT_SUFFIX.match(array_name)
    return m.group("name") if m and m.group("name") in FIELDS else array_name


def vec3(a: np.ndarray) -> np.ndarray:
    """(n, 2) -> (n, 3) with z = 0 (ParaView's vector convention)."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    return np.column_stack([a, np.zeros(len(a))])


def von_mises(stress: np.ndarray) -> np.ndarray:
    """von Mises equivalent stress of plane-strain Cauchy stresses.

    σ_vm = √( ½[(σ_xx − σ_yy)² + (σ_yy − σ_zz)² + (σ_zz − σ_xx)²] + 3 σ_xy² ) = √(3/2 ‖dev σ‖²).
    σ_zz is non-zero in plane strain and must be included (dropping it over-predicts σ_vm of a
    nearly incompressible plastic flow, where σ_zz ≈ (σ_xx + σ_yy)/2).

    Parameters
    ----------
    stress : ndarray, shape (n, 4)
        Cauchy stress ``[xx, yy, xy, zz]``, MPa.

    Returns
    -------
    ndarray, shape (n,)
        von Mises stress, MPa.

    Examples
    --------
    >>> round(float(von_mises([[0.0, 0.0, 1.0, 0.0]])[0]) ** 2, 12)  # pure shear: √3 τ
    3.0
    """
    s = np.asarray(stress, dtype=float).reshape(-1, 4)
    xx, yy, xy, zz = s.T
    return np.sqrt(0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2) + 3.0 * xy**2)


def frame_fields(state, triangles) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Nodal and element fields of one state, named and in the units of the module table.

    Parameters
    ----------
    state : pfem_skfem.fem.problem.State
        The state to write.
    triangles : ndarray, shape (nelem, 3)
        Connectivity of the state's mesh (only used to check the element arrays' length).

    Returns
    -------
    point_data : dict of str -> ndarray
        Vectors (n, 3) with z = 0, scalars (n,).
    cell_data : dict of str -> ndarray
        Scalars (nelem,) (not wrapped in meshio's per-block lists).
    """
    n = np.asarray(state.x).shape[0]
    nelem = np.asarray(triangles).shape[0]
    point = {
        "displacement": vec3(state.u),
        "velocity": vec3(state.v),
        "acceleration": vec3(state.a),
        "pressure": np.asarray(state.p, dtype=float).reshape(n),
        "PRESS": -np.asarray(state.p, dtype=float).reshape(n),
        "temperature": np.asarray(state.T, dtype=float).reshape(n),
        "contact_force": vec3(state.contact_force),
    }
    stress = np.asarray(state.stress, dtype=float).reshape(-1, 4)
    cell = {"von_mises": von_mises(stress)}
    for k, c in enumerate(("xx", "yy", "xy", "zz")):
        cell[f"stress_{c}"] = stress[:, k].copy()
    cell["eps_p"] = np.asarray(state.material.eps_p, dtype=float)
    cell["eps_p_rate"] = np.asarray(state.eps_p_rate, dtype=float)
    cell["heat_source"] = np.asarray(state.heat_source, dtype=float)
    cell["plastic_power"] = np.asarray(state.plastic_power, dtype=float)
    cell["J"] = np.asarray(state.material.J, dtype=float)
    for name, arr in point.items():
        if arr.shape[0] != n:
            raise ValueError(f"point field {name!r} has {arr.shape[0]} rows, expected {n}")
    for name, arr in cell.items():
        if arr.shape != (nelem,):
            raise ValueError(f"cell field {name!r} has shape {arr.shape}, expected ({nelem},)")
    return point, cell
