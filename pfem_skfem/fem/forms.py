r"""Finite element operators of the PFEM scheme as scikit-fem forms (P1 triangles).

Every operator of the paper's spatial discretization (Sect. 2.3, Eqs. 14–24, the Newton blocks
Eqs. 36–40, the thermal Newton matrix Eqs. 53–55 and the tangent stiffness of Appendix B,
Eqs. 89–92) is written here once, as a module-level :class:`skfem.BilinearForm` or
:class:`skfem.LinearForm`, plus a small assembly helper that builds the quadrature fields the
form needs. These forms are the *definition* of the operators: any hand-written or compiled fast
path elsewhere must be tested against them.

Configurations (``docs/ARCHITECTURE.md``)
    The basis lives on the mesh reference configuration (coordinates ``X``, the particle positions
    at the last remesh). Every form accepts the deformation gradient ``F = ∂x/∂X`` as a quadrature
    field of shape ``(2, 2, nelem, nqp)`` and maps gradients and volumes itself,

    .. math:: \nabla_x w = \nabla_X w \, F^{-1}, \qquad dv = \det F \, dV .

    Without ``F`` (keyword absent) the forms are the ordinary forms on the mesh they are
    assembled on, which is the same as passing ``F = I``.

Quadrature fields
    Extra keywords reach the forms as arrays shaped ``(..., nelem, nqp)``. A **1-D** ndarray given
    to :func:`skfem.asm` is read as a DOF vector and interpolated, so per-element data must be
    broadcast first: :func:`element_field`, :func:`stress_field`, :func:`moduli_field` and
    :func:`deformation_field` do it. The assembly helpers below accept per-element arrays in the
    ARCHITECTURE.md layouts and convert them.

Quadrature rules
    P1 gradients are constant per element, so stiffness, internal force, u–p coupling, F_vol and
    conductivity are exact with the one-point (centroid) rule as long as their coefficients are
    element-constant; the mass-like forms (``∫ N N``) need ``intorder=2``. The PPP projection
    term ``∫ Ñᵀ Ñ`` is the P1 mass integrated with the centroid rule (:func:`centroid_rule`;
    ``intorder=1`` in scikit-fem is *not* a one-point rule on triangles).

Units: mm, s, N, MPa, K, t/mm³ (docs/physics.md §2). Stress and moduli in MPa, forces in N per mm of
thickness (plane strain, unit thickness), heat sources in MPa/s = mW/mm³, conductivity in
N/(s·K), ρc_p in N/(mm²·K).

Examples
--------
>>> import numpy as np
>>> from skfem import MeshTri
>>> mesh = MeshTri(np.array([[0., 1, 0], [0, 0, 1]]), np.array([[0], [1], [2]]), sort_t=False)
>>> bases = build_bases(mesh)
>>> float(lumped_mass(bases, rho=2.0)[1].sum())
1.0
"""

from __future__ import annotations

from numbers import Number

import numpy as np
from numpy import ndarray
from scipy import sparse
from skfem import BilinearForm, LinearForm, asm

from .quadrature_fields import (FormBases, build_bases, centroid_rule, deformation_field, element_field,
                               form_kwargs, moduli_field, spatial_grad_scalar, spatial_grad_vector,
                               spatial_map, stress_field, voigt_strain)

__all__ = [
    "centroid_rule", "FormBases", "build_bases",
    "element_field", "stress_field", "moduli_field", "deformation_field",
    # forms
    "mass_form", "internal_force_form", "material_stiffness_form", "geometric_stiffness_form",
    "up_coupling_form", "pu_coupling_form", "pressure_mass_form", "volumetric_force_form",
    "pressure_l2_form", "heat_capacity_form", "conductivity_form", "heat_source_form",
    "plastic_heat_tangent_form",
    # helpers
    "mass_matrix", "lumped_mass", "internal_force", "material_stiffness",
    "geometric_stiffness", "tangent_stiffness", "up_coupling", "pu_coupling", "pressure_mass",
    "volumetric_force", "stabilization_matrix", "heat_capacity", "lumped_heat_capacity",
    "conductivity", "heat_source", "plastic_heat_tangent",
]


# --------------------------------------------------------------------------------------------
# mechanical forms
# --------------------------------------------------------------------------------------------

@BilinearForm
def mass_form(u, v, w):
    r"""Consistent mass ``M_u = ∫ ρ Nᵤᵀ Nᵤ dv`` (Eq. 19). Keywords: ``rho`` [t/mm³], ``F``.

    Assemble with ``intorder=2`` (:attr:`FormBases.u`). Units t → N·s²/mm per unit thickness.
    """
    _, det = spatial_map(w)
    return w["rho"] * (u[0] * v[0] + u[1] * v[1]) * det


@LinearForm
def internal_force_form(v, w):
    r"""Internal force ``P_u = ∫ Bᵤᵀ σ dv = ∫ σ : ∇ˢₓw dv`` (Eq. 15) [N].

    Keywords: ``sigma`` (2, 2, nelem, nqp) Cauchy stress [MPa] (irreducible, or the mixed
    ``σ = s/J + p 1`` of Eq. 5 built by the caller), ``F``. Exact with the centroid rule for
    element-constant σ.
    """
    Finv, det = spatial_map(w)
    gx, s = spatial_grad_vector(v, Finv), w["sigma"]
    return (s[0, 0] * gx[0, 0] + s[1, 1] * gx[1, 1] + s[0, 1] * (gx[0, 1] + gx[1, 0])) * det


@BilinearForm
def material_stiffness_form(u, v, w):
    r"""Material stiffness ``K_mat = ∫ Bᵀ c B dv`` (Appendix B, Eq. 89; mixed: Eq. 91) [N/mm].

    ``K_abij = ∫ ∂N_a/∂x_j c_ijkl ∂N_b/∂x_l dv``, with the Cauchy-based spatial moduli
    ``c = c^τ / J`` in Voigt form. Keywords: ``c`` (3, 3, nelem, nqp) [MPa], ``F``.
    """
    Finv, det = spatial_map(w)
    eu, ev, c = voigt_strain(spatial_grad_vector(u, Finv)), voigt_strain(spatial_grad_vector(v, Finv)), w["c"]
    return np.einsum("a...,ab...,b...->...", ev, c, eu) * det


@BilinearForm
def geometric_stiffness_form(u, v, w):
    r"""Geometric (initial-stress) stiffness (Appendix B, Eq. 90; mixed: Eq. 92) [N/mm].

    ``K_geo,abij = ∫ ∂N_a/∂x_k σ_kl ∂N_b/∂x_l δ_ij dv``, i.e. ``∫ ∇ₓw : (∇ₓΔu σ) dv``.
    Keywords: ``sigma`` (2, 2, nelem, nqp) Cauchy stress [MPa], ``F``.
    """
    Finv, det = spatial_map(w)
    gu, gv, s = spatial_grad_vector(u, Finv), spatial_grad_vector(v, Finv), w["sigma"]
    return np.einsum("ik...,kl...,il...->...", gv, s, gu) * det


@BilinearForm
def up_coupling_form(p, v, w):
    r"""u–p coupling ``K_up = ∫ Bᵀ m N dv = ∫ divₓ(w) p dv`` (Eq. 37) [mm²].

    Trial: scalar pressure basis; test: vector displacement basis, i.e.
    ``asm(up_coupling_form, basis_p, basis_u)`` has shape (n_u, n_p). It is the derivative of
    the pressure part ``∫ divₓ(w) p dv`` of P_u with respect to the nodal pressures.
    Keyword: ``F``.
    """
    Finv, det = spatial_map(w)
    gx = spatial_grad_vector(v, Finv)
    return (gx[0, 0] + gx[1, 1]) * p * det


@BilinearForm
def pu_coupling_form(u, q, w):
    r"""p–u coupling ``K_pu = ∫ (1 − ln J)/J² Nᵀ mᵀ B dv`` (Eq. 38) [mm²].

    ``∫ q (1 − ln J)/J² divₓ(Δu) dv``: the derivative of F_vol (Eq. 23) with respect to the
    nodal displacements when J evolves with the mesh (dJ = J divₓΔu, dv/J fixed). Trial:
    vector basis, test: scalar basis, ``asm(pu_coupling_form, basis_u, basis_p)`` has shape
    (n_p, n_u). Keywords: ``J`` (nelem, nqp) total volume ratio [-], ``F``.
    """
    Finv, det = spatial_map(w)
    gx, J = spatial_grad_vector(u, Finv), w["J"]
    return q * (1.0 - np.log(J)) / J**2 * (gx[0, 0] + gx[1, 1]) * det


@BilinearForm
def pressure_mass_form(p, q, w):
    r"""Pressure mass ``M_p = ∫ (1/κ) Nᵀ N dv/J`` (Eq. 22) [mm²/MPa].

    Keywords: ``kappa`` bulk modulus [MPa], ``J`` (nelem, nqp) total volume ratio, ``F``.
    Assemble with ``intorder=2``.
    """
    _, det = spatial_map(w)
    return p * q / w["kappa"] * det / w["J"]


@LinearForm
def volumetric_force_form(q, w):
    r"""Volumetric pressure force ``F_vol = ∫ Nᵀ (ln J / J) dv/J`` (Eq. 23) [mm²].

    Keywords: ``J`` (nelem, nqp) total volume ratio, ``F``. Exact with the centroid rule for
    element-constant J.
    """
    _, det = spatial_map(w)
    J = w["J"]
    return q * np.log(J) / J * det / J


@BilinearForm
def pressure_l2_form(p, q, w):
    r"""Weighted pressure L² product ``∫ coef q p dv/J``, the building block of M_stab (Eq. 40).

    With ``intorder=2`` it is ``∫ NᵀN dv/J``; with the centroid rule it is exactly the P0
    projection term ``∫ ÑᵀÑ dv/J`` for P1 (the centroid value of a P1 function is its element
    mean). Keywords: ``coef`` (number or field), ``J`` (nelem, nqp), ``F``.
    """
    _, det = spatial_map(w)
    return w["coef"] * p * q * det / w["J"]


# --------------------------------------------------------------------------------------------
# thermal forms
# --------------------------------------------------------------------------------------------

@BilinearForm
def heat_capacity_form(t, z, w):
    r"""Heat capacity ``M_θ = ∫ ρc_p Nᵀ N dv`` (Eq. 20) [N·mm/K per mm].

    Keywords: ``rho_cp`` [N/(mm²·K)], ``F``. Assemble with ``intorder=2``.
    """
    _, det = spatial_map(w)
    return w["rho_cp"] * t * z * det


@BilinearForm
def conductivity_form(t, z, w):
    r"""Conductivity ``K_θθ = ∫ k Bθᵀ Bθ dv = ∫ k ∇ₓζ·∇ₓθ dv`` (Eqs. 16, 54) [N/(s·K)].

    Keywords: ``k`` conductivity [N/(s·K)], ``F``.
    """
    Finv, det = spatial_map(w)
    gt, gz = spatial_grad_scalar(t, Finv), spatial_grad_scalar(z, Finv)
    return w["k"] * (gt[0] * gz[0] + gt[1] * gz[1]) * det


@LinearForm
def heat_source_form(z, w):
    r"""Plastic heat source ``∫ Nᵀ r dv`` of f_θ,ext (Eq. 18) [N·mm/s per mm].

    Keywords: ``r`` (nelem, nqp) volumetric heat source [MPa/s = mW/mm³], ``F``.
    """
    _, det = spatial_map(w)
    return z * w["r"] * det


@BilinearForm
def plastic_heat_tangent_form(t, z, w):
    r"""Plastic-heat tangent ``K_plast = ∫ (∂r/∂θ) Nᵀ N dv`` (Eq. 55) [N/(s·K)].

    The derivative of the heat source ``∫ ζ r(θ) dv`` (Eq. 18) with respect to the nodal
    temperatures. f_θ,ext enters the residual (Eq. 56) with a minus sign, so the Newton matrix of
    Eq. 53 is ``M_θ/h + K_θθ − K_plast``. Keywords: ``drdtheta`` (nelem, nqp) [MPa/(s·K)], ``F``.
    Assemble with ``intorder=2``.
    """
    _, det = spatial_map(w)
    return w["drdtheta"] * t * z * det


# --------------------------------------------------------------------------------------------
# assembly helpers (per-element inputs in the ARCHITECTURE.md layouts)
# --------------------------------------------------------------------------------------------

def mass_matrix(bases: FormBases, rho, F=None) -> sparse.csr_matrix:
    """Consistent mass matrix (Eq. 19), (n_u, n_u). ``rho`` number or (nelem,) [t/mm³]."""
    return asm(mass_form, bases.u, **form_kwargs(bases.u, F, rho=rho))


def lumped_mass(bases: FormBases, rho, F=None) -> tuple[ndarray, ndarray]:
    """Row-sum lumped mass (for P1 equal to ρ·area/3 per node of each element).

    Returns
    -------
    per_dof, per_node
        ``(n_u,)`` in the vector-basis DOF order and ``(nnodes,)``. Their sums are 2ρ·area and
        ρ·area (the current area if F is given).
    """
    per_dof = np.asarray(mass_matrix(bases, rho, F).sum(axis=1)).ravel()
    return per_dof, per_dof[bases.u.nodal_dofs[0]]


def internal_force(bases: FormBases, sigma, F=None) -> ndarray:
    """Internal force vector P_u (Eq. 15), (n_u,) [N]. ``sigma`` (nelem, 4) or a field."""
    return asm(internal_force_form, bases.u1, sigma=stress_field(sigma, bases.u1),
               **form_kwargs(bases.u1, F))


def material_stiffness(bases: FormBases, c, F=None) -> sparse.csr_matrix:
    """Material stiffness (Eq. 89/91), (n_u, n_u). ``c`` (nelem, 3, 3) or a field [MPa]."""
    return asm(material_stiffness_form, bases.u1, c=moduli_field(c, bases.u1),
               **form_kwargs(bases.u1, F))


def geometric_stiffness(bases: FormBases, sigma, F=None) -> sparse.csr_matrix:
    """Geometric stiffness (Eq. 90/92), (n_u, n_u). ``sigma`` (nelem, 4) or a field [MPa]."""
    return asm(geometric_stiffness_form, bases.u1, sigma=stress_field(sigma, bases.u1),
               **form_kwargs(bases.u1, F))


def tangent_stiffness(bases: FormBases, c, sigma, F=None) -> sparse.csr_matrix:
    """Material + geometric stiffness, the consistent tangent ``∂P_u/∂u`` (Eqs. 89–92)."""
    return material_stiffness(bases, c, F) + geometric_stiffness(bases, sigma, F)


def up_coupling(bases: FormBases, F=None) -> sparse.csr_matrix:
    """K_up (Eq. 37), shape (n_u, n_p)."""
    return asm(up_coupling_form, bases.s1, bases.u1, **form_kwargs(bases.u1, F))


def pu_coupling(bases: FormBases, J, F=None) -> sparse.csr_matrix:
    """K_pu (Eq. 38), shape (n_p, n_u). ``J`` number or (nelem,) total volume ratio."""
    return asm(pu_coupling_form, bases.u1, bases.s1, **form_kwargs(bases.u1, F, J=J))


def pressure_mass(bases: FormBases, kappa, J=1.0, F=None) -> sparse.csr_matrix:
    """M_p (Eq. 22), (n_p, n_p). ``kappa`` [MPa], ``J`` number or (nelem,)."""
    return asm(pressure_mass_form, bases.s, **form_kwargs(bases.s, F, kappa=kappa, J=J))


def volumetric_force(bases: FormBases, J, F=None) -> ndarray:
    """F_vol (Eq. 23), (n_p,). ``J`` number or (nelem,) total volume ratio."""
    return asm(volumetric_force_form, bases.s1, **form_kwargs(bases.s1, F, J=J))


def stabilization_matrix(bases: FormBases, G, J=1.0, F=None,
                         alpha: float = 1.0) -> sparse.csr_matrix:
    """PPP stabilization ``M_stab = (α/G) ∫ (NᵀN − ÑᵀÑ) dv/J`` (Eqs. 24, 40), (n_p, n_p).

    The first term is :data:`pressure_l2_form` with ``intorder=2``, the second the same form
    with the centroid rule, which for P1 is exactly ``∫ q̃ p̃ dv/J`` with q̃, p̃ element means
    (Dohrmann & Bochev). Symmetric positive semi-definite; it vanishes on element-wise constant
    (hence on globally constant) pressures.

    Parameters
    ----------
    G
        Shear modulus [MPa] (number or (nelem,)).
    J
        Total volume ratio, number or (nelem,).
    alpha
        Stabilization factor, 1 in the paper.
    """
    coef = alpha / G if isinstance(G, Number) else alpha / np.asarray(G, dtype=float)
    full = asm(pressure_l2_form, bases.s, **form_kwargs(bases.s, F, coef=coef, J=J))
    proj = asm(pressure_l2_form, bases.s1, **form_kwargs(bases.s1, F, coef=coef, J=J))
    return full - proj


def heat_capacity(bases: FormBases, rho_cp, F=None) -> sparse.csr_matrix:
    """Consistent heat capacity M_θ (Eq. 20), (n, n). ``rho_cp`` [N/(mm²·K)]."""
    return asm(heat_capacity_form, bases.s, **form_kwargs(bases.s, F, rho_cp=rho_cp))


def lumped_heat_capacity(bases: FormBases, rho_cp, F=None) -> ndarray:
    """Row-sum lumped heat capacity (nnodes,), used by the explicit scheme (Sect. 2.5)."""
    return np.asarray(heat_capacity(bases, rho_cp, F).sum(axis=1)).ravel()


def conductivity(bases: FormBases, k, F=None) -> sparse.csr_matrix:
    """Conductivity matrix K_θθ (Eqs. 16, 54), (n, n). ``k`` [N/(s·K)]."""
    return asm(conductivity_form, bases.s1, **form_kwargs(bases.s1, F, k=k))


def heat_source(bases: FormBases, r, F=None) -> ndarray:
    """Nodal plastic heat ``∫ Nᵀ r dv`` (Eq. 18), (n,). ``r`` number or (nelem,) [MPa/s]."""
    return asm(heat_source_form, bases.s1, **form_kwargs(bases.s1, F, r=r))


def plastic_heat_tangent(bases: FormBases, drdtheta, F=None) -> sparse.csr_matrix:
    """K_plast (Eq. 55), (n, n); the thermal Newton matrix is ``M_θ/h + K_θθ − K_plast``."""
    return asm(plastic_heat_tangent_form, bases.s, **form_kwargs(bases.s, F, drdtheta=drdtheta))
