"""The pressure equation of the mixed formulation, stabilized by the Polynomial Pressure Projection.

Paper Eqs. 21–24 and 47/74; Dohrmann & Bochev (2004). For nodal P1 pressure p and test q,

    ∫ q (p/κ − ln J / J) dV₀ + (α/G) ∫ (q p − q̃ p̃) dV₀ = 0,   dV₀ = dv/J,

i.e. (M_p + M_stab) p = F_vol(J). Both matrices are integrated over dV₀, which does not change
between remeshes for P1 triangles, so the matrix is assembled (with the scikit-fem forms of
:mod:`pfem_skfem.fem.forms`) and factorized once per mesh; each explicit step only rebuilds the
right-hand side F_vol (a scatter of area/3 · ln J/J, see :func:`volumetric_load`).
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.sparse.linalg as spla

from . import forms, kinematics
from .quadrature_fields import FormBases, particle_bases

__all__ = ["PressureProjection", "pressure_matrix", "volumetric_load", "volume_ratio_from_pressure"]


def pressure_matrix(bases: FormBases, J: np.ndarray, kappa: float, G: float, alpha: float = 1.0):
    """M_p + M_stab (mm²/MPa, Eq. 35b) on the mesh of ``bases`` with total volume ratio ``J`` per
    element: the pressure mass of the mixed element and its PPP stabilization (sparse, in the
    format the forms assemble; a caller converts it to the one its solver or product needs)."""
    return forms.pressure_mass(bases, kappa, J=J) + forms.stabilization_matrix(bases, G, J=J, alpha=alpha)


def volumetric_load(dV0: np.ndarray, t: np.ndarray, J: np.ndarray, nnodes: int) -> np.ndarray:
    """F_vol = ∫ N (ln J / J) dV₀ (mm²), the fast path of :func:`pfem_skfem.fem.forms.volumetric_force`."""
    return kinematics.nodal_scalar_load(dV0, t, np.log(J) / J, nnodes)


class PressureProjection:
    """Factorized (M_p + M_stab) of one mesh and the per-step pressure solve (Eq. 74).

    The matrix is symmetric, so the LU uses the minimum-degree ordering of AᵀA + A
    (``MMD_AT_PLUS_A``): on the ≈5,600-node benchmark mesh it factorizes in 6 ms and solves in
    0.20 ms, against 16 ms / 0.46 ms with SuperLU's default COLAMD and 0.34 ms for a Jacobi CG
    warm-started from the previous pressure (6 iterations to 1e-10;
    ``benchmarks/bench_integrators.py``).
    """

    def __init__(self, problem, state, dV0: np.ndarray):
        t = problem.triangles
        mat = problem.material
        self.t = t
        self.dV0 = dV0
        self.nnodes = state.x.shape[0]
        self.matrix = pressure_matrix(particle_bases(state.x, t), state.material.J, mat.kappa, mat.mu,
                                      problem.stabilization_alpha).tocsc()
        # SymmetricMode: the diagonal is taken as pivot (no row interchanges) on the symmetric
        # order — the matrix is symmetric positive definite, so the same order and solution; on
        # the 5.4k-particle cut mesh the factorization goes 49 → 12 ms and a solve 0.77 → 0.28 ms
        self.superlu = spla.splu(self.matrix, permc_spec="MMD_AT_PLUS_A",
                                 options=dict(SymmetricMode=True))
        #: the factorization the integrators call (``lu.solve(rhs)``): SuperLU's factors, solved
        #: by the compiled substitutions of :class:`TriangularSolve`
        self.lu = TriangularSolve(self.superlu)

    def solve_load(self, f_vol: np.ndarray) -> np.ndarray:
        """Nodal pressure (MPa) of the load F_vol (mm²): (M_p + M_stab)⁻¹ F_vol."""
        return self.lu.solve(f_vol)

    def solve(self, J: np.ndarray) -> np.ndarray:
        """Nodal pressure (MPa, positive in tension) for the element volume ratios ``J``."""
        return self.solve_load(volumetric_load(self.dV0, self.t, J, self.nnodes))


class TriangularSolve:
    """``solve(b)`` of A = Prᵀ L U Pcᵀ with SuperLU's factors, by compiled CSC substitutions.

    SuperLU's own ``solve`` walks its supernodal storage with a per-call overhead that dominates
    on the explicit scheme's pressure system (5,337 unknowns, 2 × 82.5k factor entries on the
    cut mesh): 0.27 ms against ≈ 0.12 ms for the two substitutions here. The result equals
    ``superlu.solve(b)`` to round-off (another summation order; ``tests/test_explicit_fastpath.py``).
    """

    def __init__(self, superlu):
        L, U = superlu.L.tocsc(), superlu.U.tocsc()
        L.sort_indices()
        U.sort_indices()
        self.n = L.shape[0]
        self._L = (L.indptr.astype(np.int64), L.indices.astype(np.int64), L.data.copy())
        self._U = (U.indptr.astype(np.int64), U.indices.astype(np.int64), U.data.copy())
        self._perm_r = superlu.perm_r.astype(np.int64)
        self._perm_c = superlu.perm_c.astype(np.int64)
        self._work = np.empty(self.n)

    def solve(self, b: np.ndarray) -> np.ndarray:
        x = np.empty(self.n)
        _lu_substitutions(*self._L, *self._U, self._perm_r, self._perm_c,
                          np.ascontiguousarray(b, dtype=float), self._work, x)
        return x


@numba.njit(cache=True)
def _lu_substitutions(Lp, Li, Lx, Up, Ui, Ux, perm_r, perm_c, b, y, x):
    """x = Pc U⁻¹ L⁻¹ Pr b: forward substitution with the unit lower L (its diagonal stored
    first in each column), back substitution with U (diagonal last), both CSC, sorted rows."""
    n = b.shape[0]
    for i in range(n):
        y[perm_r[i]] = b[i]
    for j in range(n):
        yj = y[j] / Lx[Lp[j]]
        y[j] = yj
        for k in range(Lp[j] + 1, Lp[j + 1]):
            y[Li[k]] -= Lx[k] * yj
    for j in range(n - 1, -1, -1):
        yj = y[j] / Ux[Up[j + 1] - 1]
        y[j] = yj
        for k in range(Up[j], Up[j + 1] - 1):
            y[Ui[k]] -= Ux[k] * yj
    for i in range(n):
        x[i] = y[perm_c[i]]


def volume_ratio_from_pressure(p: np.ndarray, kappa: float, iterations: int = 6) -> np.ndarray:
    """Volume ratio J with κ ln J / J = p (the constitutive pressure of Eq. 6), per value of ``p``.

    Used after a remesh of the mixed formulation: a new element's J is not known from its own
    history, and a J copied from the closest old element is unrelated to the pressure field; the
    mixed formulation's own constitutive relation gives J from the element pressure. Newton on
    g(J) = ln J / J − p/κ from J = 1 (g' = (1 − ln J)/J²; |p|/κ ≪ 1/e, the maximum of ln J / J).
    """
    c = np.asarray(p, dtype=float) / kappa
    if np.any(c >= 1.0 / np.e):
        raise ValueError(f"pressure {np.max(p):.3e} MPa is beyond the range of kappa ln J / J "
                         f"(max kappa/e = {kappa / np.e:.3e} MPa)")
    J = np.ones_like(c)
    for _ in range(iterations):
        lnJ = np.log(J)
        J = J - (lnJ / J - c) * J * J / (1.0 - lnJ)
    return J
