"""P1-triangle kinematics and the element loops of the per-step operators (compiled).

Everything a displacement-gradient quantity needs on linear triangles is constant per element, so the
per-step operators reduce to a handful of element loops: shape-function gradients on the current
positions, the relative deformation gradient of a step, and the scatter of the internal force, of
element-constant scalar densities (lumped mass and capacity, volumetric pressure load, plastic heat)
and of the conduction product to the nodes.

Each loop exists once, as an ``*_into`` kernel writing into a caller's array; the allocating
wrappers and the fused passes of the explicit step
(:mod:`pfem_skfem.integrators.explicit_kernels`) call the same loop. Each is a compiled fast path of
an operator whose *definition* is a scikit-fem form in :mod:`pfem_skfem.fem.forms`;
``tests/test_kinematics.py`` proves each equals its form to round-off on a distorted mesh.

Array conventions (docs/ARCHITECTURE.md): positions ``x`` (nnodes, 2) in mm, triangles ``t``
(nelem, 3) counter-clockwise, symmetric tensors (nelem, 4) as [xx, yy, xy, zz].
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = [
    "gradients_into", "element_gradients", "relative_deformation_gradient", "compose", "inverse_2x2", "step_deformation_gradients",
    "internal_force_into", "internal_force", "scalar_load_into", "nodal_scalar_load",
    "lumped_mass", "conduction_into", "conduction_product",
]


@numba.njit(cache=True, inline="always")
def gradients_into(x0, y0, x1, y1, x2, y2, g):
    """Gradients ∂N_a/∂x (1/mm) of the three P1 shape functions of one triangle into ``g`` (3, 2);
    returns the signed area (mm²)."""
    two_a = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    inv = 1.0 / two_a
    # dN_i/dx = (y_j - y_k) / 2A, dN_i/dy = (x_k - x_j) / 2A for (i, j, k) cyclic
    g[0, 0] = (y1 - y2) * inv
    g[0, 1] = (x2 - x1) * inv
    g[1, 0] = (y2 - y0) * inv
    g[1, 1] = (x0 - x2) * inv
    g[2, 0] = (y0 - y1) * inv
    g[2, 1] = (x1 - x0) * inv
    return 0.5 * two_a


@numba.njit(cache=True)
def element_gradients(x, t):
    """Shape-function gradients ∂N_a/∂x (nelem, 3, 2) in 1/mm and signed areas (nelem,) in mm²."""
    ne = t.shape[0]
    grads = np.empty((ne, 3, 2))
    areas = np.empty(ne)
    for e in range(ne):
        a, b, c = t[e, 0], t[e, 1], t[e, 2]
        areas[e] = gradients_into(x[a, 0], x[a, 1], x[b, 0], x[b, 1], x[c, 0], x[c, 1], grads[e])
    return grads, areas


def compose(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A_e B_e for stacks of 2×2 matrices (nelem, 2, 2), e.g. f = F_{n+1} F_n⁻¹.

    Written out per entry: the same sums in the same order as ``einsum("eij,ejk->eik")``, bit for
    bit, at a tenth of its cost on 10k elements (0.18 against 1.9 ms)."""
    out = np.empty(np.broadcast_shapes(A.shape, B.shape))
    a00, a01, a10, a11 = A[:, 0, 0], A[:, 0, 1], A[:, 1, 0], A[:, 1, 1]
    b00, b01, b10, b11 = B[:, 0, 0], B[:, 0, 1], B[:, 1, 0], B[:, 1, 1]
    out[:, 0, 0] = a00 * b00 + a01 * b10
    out[:, 0, 1] = a00 * b01 + a01 * b11
    out[:, 1, 0] = a10 * b00 + a11 * b10
    out[:, 1, 1] = a10 * b01 + a11 * b11
    return out


@numba.njit(cache=True)
def inverse_2x2(F):
    """F_e⁻¹ for a stack of 2×2 matrices (nelem, 2, 2), by the adjugate over det F_e.

    The batched ``np.linalg.inv`` (one LAPACK LU per matrix) took 2.4 ms on the 10k elements of
    the paper's mesh, once per implicit step; this takes ~0.05 ms and agrees with it to round-off
    for det F > 0 (tests/test_kinematics.py)."""
    ne = F.shape[0]
    out = np.empty((ne, 2, 2))
    for e in range(ne):
        a, b, c, d = F[e, 0, 0], F[e, 0, 1], F[e, 1, 0], F[e, 1, 1]
        inv = 1.0 / (a * d - b * c)
        out[e, 0, 0] = d * inv
        out[e, 0, 1] = -b * inv
        out[e, 1, 0] = -c * inv
        out[e, 1, 1] = a * inv
    return out


@numba.njit(cache=True)
def relative_deformation_gradient(grads_n, x_new, t):
    """Relative deformation gradient f = ∂x_{n+1}/∂x_n per element, shape (nelem, 2, 2).

    ``grads_n`` are the shape-function gradients on the configuration x_n; for P1 the map is affine
    per element, so f_ij = Σ_a x_{n+1, a i} ∂N_a/∂x_{n, j} exactly.
    """
    ne = t.shape[0]
    f = np.zeros((ne, 2, 2))
    for e in range(ne):
        _gradient_add(grads_n, x_new, t, e, f)
    return f


@numba.njit(cache=True, inline="always")
def _gradient_add(grads, x, t, e, out):
    """out[e] += Σ_a x_a ⊗ ∂N_a (element e's deformation gradient on the configuration of
    ``grads``), the one place that sum is written."""
    for a in range(3):
        node = t[e, a]
        for i in range(2):
            for j in range(2):
                out[e, i, j] += x[node, i] * grads[e, a, j]


@numba.njit(cache=True)
def step_deformation_gradients(grads_X, x_new, t, F_n_inv):
    """F = ∂x_{n+1}/∂X per element (``grads_X`` on the reference X) and the step's relative
    gradient f = F F_n⁻¹, both (nelem, 2, 2), and the number of elements with det F ≤ 0.

    One pass for :func:`relative_deformation_gradient`, the determinant check and
    :func:`compose` of the implicit residual, the same sums in the same order (bit for bit,
    tests/test_kinematics.py)."""
    ne = t.shape[0]
    F = np.zeros((ne, 2, 2))
    f = np.empty((ne, 2, 2))
    bad = 0
    for e in range(ne):
        _gradient_add(grads_X, x_new, t, e, F)
        if not (F[e, 0, 0] * F[e, 1, 1] - F[e, 0, 1] * F[e, 1, 0] > 0.0):
            bad += 1
        for i in range(2):
            for k in range(2):
                f[e, i, k] = F[e, i, 0] * F_n_inv[e, 0, k] + F[e, i, 1] * F_n_inv[e, 1, k]
    return F, f, bad


@numba.njit(cache=True)
def internal_force_into(grads, areas, t, sigma, out):
    """out = P_u = ∫ σ : ∇ˢw dv (N), (nnodes, 2), zeroed here; see :func:`internal_force`."""
    out[:] = 0.0
    for e in range(t.shape[0]):
        sxx, syy, sxy = sigma[e, 0], sigma[e, 1], sigma[e, 2]
        area = areas[e]
        for a in range(3):
            gx, gy = grads[e, a, 0], grads[e, a, 1]
            node = t[e, a]
            out[node, 0] += area * (sxx * gx + sxy * gy)
            out[node, 1] += area * (sxy * gx + syy * gy)


@numba.njit(cache=True)
def internal_force(grads, areas, t, sigma, nnodes):
    """Internal force P_u = ∫ σ : ∇ˢw dv (N), shape (nnodes, 2) (Eq. 15).

    ``grads``/``areas`` are on the current configuration; ``sigma`` (nelem, 4) Cauchy stress in MPa,
    constant per element (one-point rule is exact for P1). Same operator as
    :func:`pfem_skfem.fem.forms.internal_force`.
    """
    out = np.zeros((nnodes, 2))
    internal_force_into(grads, areas, t, sigma, out)
    return out


@numba.njit(cache=True)
def scalar_load_into(areas, t, density, out):
    """out = ∫ N_a s dv for a per-element constant s: each vertex takes area·s/3 (out zeroed here)."""
    out[:] = 0.0
    for e in range(t.shape[0]):
        share = areas[e] * density[e] / 3.0
        for a in range(3):
            out[t[e, a]] += share


@numba.njit(cache=True)
def nodal_scalar_load(areas, t, density, nnodes):
    """∫ N_a s dv for a per-element constant ``density`` s: each vertex takes area·s/3.

    The P1 row-sum lumping of ``∫ s N_a N_b dv``, the volumetric load F_vol (s = ln J / J² on the
    current areas) and the plastic heat ``∫ N_a r dv`` are all this one scatter.
    """
    out = np.zeros(nnodes)
    scalar_load_into(areas, t, density, out)
    return out


def lumped_mass(volumes: np.ndarray, t: np.ndarray, density: float, nnodes: int) -> np.ndarray:
    """Row-sum lumped mass ρ·V_e/3 per vertex (nnodes,), the fast path of
    :func:`pfem_skfem.fem.forms.lumped_mass` (and, with ρc_p, of ``lumped_heat_capacity``).

    ``volumes`` (nelem,) element volumes the density refers to: dV₀ for the Lagrangian mass ρ₀ dV₀
    (mm³ per mm of thickness); ``density`` t/mm³ (mass, t) or N/(mm²·K) (capacity, N·mm/K).
    """
    return nodal_scalar_load(volumes, t, np.full(t.shape[0], float(density)), nnodes)


@numba.njit(cache=True)
def conduction_into(grads, areas, t, conductivity, temperature, out):
    """out = K_θ θ (out zeroed here); see :func:`conduction_product`."""
    out[:] = 0.0
    for e in range(t.shape[0]):
        gx = 0.0
        gy = 0.0
        for a in range(3):
            gx += temperature[t[e, a]] * grads[e, a, 0]
            gy += temperature[t[e, a]] * grads[e, a, 1]
        scale = conductivity * areas[e]
        for a in range(3):
            out[t[e, a]] += scale * (grads[e, a, 0] * gx + grads[e, a, 1] * gy)


@numba.njit(cache=True)
def conduction_product(grads, areas, t, conductivity, temperature):
    """K_θ θ = ∫ k ∇N_a · ∇θ dv (N·mm/s per node, i.e. mW), shape (nnodes,).

    Matrix-free product with the conductivity form of :mod:`pfem_skfem.fem.forms` (Eq. 54), used by
    the forward-Euler thermal step (Eq. 75).
    """
    out = np.zeros(temperature.shape[0])
    conduction_into(grads, areas, t, conductivity, temperature, out)
    return out
