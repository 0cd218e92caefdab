r"""Quadrature rule, bases and quadrature fields of the scikit-fem forms (P1 triangles).

:func:`build_bases` gives the four bases every operator of :mod:`pfem_skfem.fem.forms` is
assembled with; :func:`element_field` and its variants turn per-element data in the
ARCHITECTURE.md layouts into the ``(..., nelem, nqp)`` quadrature fields the forms read (a **1-D**
ndarray given to :func:`skfem.asm` would be read as a DOF vector); the private helpers map
reference gradients and volumes with the deformation gradient ``F`` inside the forms,

.. math:: \nabla_x w = \nabla_X w \, F^{-1}, \qquad dv = \det F \, dV .

Units: mm (coordinates), 1/mm (gradients).
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Number

import numpy as np
from numpy import ndarray
from skfem import Basis, ElementTriP1, ElementVector, MeshTri

__all__ = ["centroid_rule", "FormBases", "build_bases", "particle_bases", "element_field", "stress_field",
           "moduli_field", "deformation_field", "form_kwargs", "spatial_map", "spatial_grad_vector",
           "spatial_grad_scalar", "voigt_strain"]


# --------------------------------------------------------------------------------------------
# quadrature and bases
# --------------------------------------------------------------------------------------------

def centroid_rule() -> tuple[ndarray, ndarray]:
    """One-point (centroid) quadrature rule of the reference triangle.

    Returns
    -------
    X, W
        Points ``[[1/3], [1/3]]`` (shape (2, 1)) and weight ``[0.5]`` (the reference area).
        Exact for polynomials of degree 1. ``skfem.quadrature.get_quadrature(RefTri, 1)`` is not
        a one-point rule, hence this function.
    """
    return np.array([[1.0 / 3.0], [1.0 / 3.0]]), np.array([0.5])


@dataclass(frozen=True)
class FormBases:
    """The four P1 bases every operator is assembled with, built once per remesh.

    Attributes
    ----------
    mesh
        The mesh in its reference configuration (``MeshTri(p, t, sort_t=False)``).
    u
        Vector P1 (displacement), ``intorder=2`` (3 points): consistent mass.
    u1
        Vector P1, centroid rule: internal force, stiffness, u–p coupling.
    s
        Scalar P1 (pressure, temperature), ``intorder=2``: M_p, ∫NᵀN of M_stab, capacity,
        plastic-heat tangent.
    s1
        Scalar P1, centroid rule: ∫ÑᵀÑ of M_stab, F_vol, conductivity, heat source, coupling.
    """

    mesh: MeshTri
    u: Basis
    u1: Basis
    s: Basis
    s1: Basis

    @property
    def nelem(self) -> int:
        return self.mesh.t.shape[1]

    @property
    def nnodes(self) -> int:
        return self.mesh.p.shape[1]


def particle_bases(x: ndarray, t: ndarray) -> FormBases:
    """The :class:`FormBases` of the particles ``x`` (nnodes, 2) mm and triangles ``t`` (nelem, 3),
    counter-clockwise; the mesh is not sorted (``sort_t=False``: an inverted element stays
    visible, and element order matches the state's element fields)."""
    return build_bases(MeshTri(np.ascontiguousarray(x.T), np.ascontiguousarray(t.T), sort_t=False))


def build_bases(mesh: MeshTri) -> FormBases:
    """Build the :class:`FormBases` of a P1 triangle mesh.

    Parameters
    ----------
    mesh
        ``MeshTri(p, t, sort_t=False)`` with counter-clockwise elements, coordinates in mm.
    """
    ev, es, q1 = ElementVector(ElementTriP1()), ElementTriP1(), centroid_rule()
    return FormBases(
        mesh=mesh,
        u=Basis(mesh, ev, intorder=2),
        u1=Basis(mesh, ev, quadrature=q1),
        s=Basis(mesh, es, intorder=2),
        s1=Basis(mesh, es, quadrature=q1),
    )


# --------------------------------------------------------------------------------------------
# quadrature fields
# --------------------------------------------------------------------------------------------

def _nqp(basis: Basis) -> int:
    return basis.X.shape[-1]


def element_field(values, basis: Basis, ncomp: int = 0):
    """Broadcast per-element data to a quadrature field of ``basis``.

    Parameters
    ----------
    values
        A number (returned unchanged), an array ``(nelem, *comp)`` of one value per element
        (``ncomp = len(comp)`` trailing component axes), or an already built quadrature field
        ``(*comp, nelem, nqp)``; a field with ``nqp = 1`` is broadcast to the points of ``basis``.
    basis
        The basis the field is for.
    ncomp
        Number of component axes (0 scalar, 2 for tensors).

    Returns
    -------
    ndarray or number
        Array of shape ``(*comp, nelem, nqp)``, C-contiguous.
    """
    if values is None or isinstance(values, Number):
        return values
    v = np.asarray(values, dtype=float)
    ne, nq = basis.nelems, _nqp(basis)
    if v.ndim == ncomp + 1:  # per element, components last
        if v.shape[0] != ne:
            raise ValueError(f"per-element field has {v.shape[0]} rows, mesh has {ne} elements")
        v = np.moveaxis(v, 0, -1)[..., None]
    elif v.ndim != ncomp + 2:
        raise ValueError(f"cannot read a field of shape {v.shape} with {ncomp} component axes")
    if v.shape[-2] != ne or v.shape[-1] not in (1, nq):
        raise ValueError(f"field of shape {v.shape} does not match (..., {ne}, {nq})")
    return np.ascontiguousarray(np.broadcast_to(v, v.shape[:-1] + (nq,)))


def stress_field(sigma, basis: Basis) -> ndarray:
    """In-plane Cauchy stress quadrature field from the ARCHITECTURE.md ``(n, 4)`` layout.

    Parameters
    ----------
    sigma
        ``(nelem, 4)`` components ``[xx, yy, xy, zz]`` in MPa (one value per element; the zz
        component does no work in plane strain and is dropped), or a ``(2, 2, nelem, nqp)`` field.

    Returns
    -------
    ndarray
        ``(2, 2, nelem, nqp)``, symmetric.
    """
    s = np.asarray(sigma, dtype=float)
    if s.ndim == 2 and s.shape[1] == 4:
        s = np.stack([s[:, [0, 2]], s[:, [2, 1]]], axis=1)  # (n, 2, 2)
    return element_field(s, basis, ncomp=2)


def moduli_field(c, basis: Basis) -> ndarray:
    """Spatial moduli quadrature field from the ARCHITECTURE.md ``(n, 3, 3)`` Voigt layout.

    Parameters
    ----------
    c
        ``(nelem, 3, 3)`` Cauchy-based moduli (MPa), Voigt ``[xx, yy, xy]`` acting on
        ``[d_xx, d_yy, 2 d_xy]``, or a ``(3, 3, nelem, nqp)`` field.
    """
    return element_field(c, basis, ncomp=2)


def deformation_field(F, basis: Basis):
    """Deformation gradient quadrature field (mesh reference → current).

    Parameters
    ----------
    F
        ``None`` (identity, returned as ``None``), ``(nelem, 2, 2)`` with
        ``F[:, i, j] = ∂x_i/∂X_j``, or a ``(2, 2, nelem, nqp)`` field.
    """
    return None if F is None else element_field(F, basis, ncomp=2)


def form_kwargs(basis: Basis, F=None, **fields) -> dict:
    """Keyword dict for :func:`skfem.asm`: F plus scalar per-element fields."""
    kw = {k: element_field(v, basis) for k, v in fields.items()}
    F = deformation_field(F, basis)
    if F is not None:
        kw["F"] = F
    return kw


# --------------------------------------------------------------------------------------------
# kinematics inside the forms
# --------------------------------------------------------------------------------------------

def spatial_map(w):
    """Return ``(Finv, detF)`` from ``w.F``, or ``(None, 1.0)`` when no F was passed."""
    if "F" not in w:
        return None, 1.0
    F = np.asarray(w["F"])
    det = F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0]
    inv = np.array([[F[1, 1], -F[0, 1]], [-F[1, 0], F[0, 0]]]) / det
    return inv, det


def spatial_grad_vector(u, Finv) -> ndarray:
    """Spatial gradient ``(∇ₓu)_ij = ∂u_i/∂X_k F⁻¹_kj`` of a vector basis function."""
    g = np.asarray(u.grad)
    return g if Finv is None else np.einsum("ik...,kj...->ij...", g, Finv)


def spatial_grad_scalar(u, Finv) -> ndarray:
    """Spatial gradient ``(∇ₓu)_j = ∂u/∂X_k F⁻¹_kj`` of a scalar basis function."""
    g = np.asarray(u.grad)
    return g if Finv is None else np.einsum("k...,kj...->j...", g, Finv)


def voigt_strain(gx: ndarray) -> ndarray:
    """Engineering strain ``[ε_xx, ε_yy, 2ε_xy]`` of a spatial gradient ``(2, 2, ...)``."""
    return np.array([gx[0, 0], gx[1, 1], gx[0, 1] + gx[1, 0]])
