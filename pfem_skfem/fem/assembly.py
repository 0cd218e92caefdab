r"""Compiled (numba) assembly of the implicit Newton matrices on a sparsity pattern fixed per mesh.

The implicit scheme (:mod:`pfem_skfem.integrators.implicit`) needs, at every Newton iteration, the monolithic
u–p matrix of Eq. 36/60 restricted to the free DOFs,

.. math::

    A = \begin{bmatrix} 4/h^2 M + K_{mat}(c) + K_{geo}(\sigma) & K_{up} \\
                        -K_{pu}(J) & M_p + M_{stab} \end{bmatrix},

and the thermal step the backward-Euler matrix ``C/h + K_θθ − K_plast`` (Eq. 53). On one mesh the
*structure* of these matrices never changes (P1 connectivity), only their values. A
:class:`FixedPattern` therefore computes once per mesh the CSC structure of the free-DOF matrix and,
for every element, the position of each of its 9 × 9 (mixed) or 6 × 6 entries in the ``data``
array; an iteration then only fills ``data`` — no COO → CSR conversion, no ``bmat``, no slicing.

The operators are the ones of :mod:`pfem_skfem.fem.forms` (their definition), on the current
configuration: P1 gradients from the positions (:func:`pfem_skfem.fem.kinematics.element_gradients`),
the centroid rule (exact for element-constant coefficients):

* ``K_mat = ∫ Bᵀ c B dv`` (Eqs. 89/91), ``c`` (n, 3, 3) Cauchy-based Voigt moduli ``[xx, yy, xy]``
  on ``[d_xx, d_yy, 2 d_xy]``, not necessarily symmetric;
* ``K_geo,(a i)(b j) = δ_ij ∫ ∇N_a · σ ∇N_b dv`` (Eqs. 90/92), ``σ`` (n, 4);
* ``K_up,(a i) b = ∫ ∂N_a/∂x_i N_b dv`` (Eq. 37) and
  ``K_pu,a (b j) = ∫ N_a (1 − ln J)/J² ∂N_b/∂x_j dv`` (Eq. 38).

``tests/test_assembly.py`` proves each kernel equals its form to round-off.

The free DOFs can be stored in any order (``order``); :func:`fill_reducing_order` gives one for
which SuperLU without further column permutation (``permc_spec="NATURAL"``) has the fill of its
``MMD_AT_PLUS_A`` ordering, so the ordering is computed once per mesh instead of at every
factorization (scipy exposes no reuse of the symbolic factorization itself).
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .element_matrices import conduction_block_into, material_block_into
from .direct_solver import SOLVERS, PatternSolver, pardiso_available, resolve_solver, solve

__all__ = [
    "FixedPattern", "element_dofs", "fill_mechanical", "fill_thermal", "fill_reducing_order",
    "solve", "PatternSolver", "pardiso_available", "resolve_solver", "SOLVERS",
]


def element_dofs(t: np.ndarray, nnodes: int, mixed: bool) -> np.ndarray:
    """Global DOFs of every element, (nelem, 6) or (nelem, 9).

    Displacements first, interleaved ``2·node + component`` (scikit-fem's ElementVector order),
    then (mixed) the pressures ``2·nnodes + node``.
    """
    t = np.asarray(t, dtype=np.int64)
    u = np.empty((t.shape[0], 6), dtype=np.int64)
    u[:, 0::2] = 2 * t
    u[:, 1::2] = 2 * t + 1
    return np.hstack([u, 2 * nnodes + t]) if mixed else u


class FixedPattern:
    """CSC structure of a free-DOF matrix with P1 element connectivity, and its scatter map.

    Parameters
    ----------
    edofs
        (nelem, k) global DOFs of each element (:func:`element_dofs`, or the triangles themselves
        for a scalar field).
    order
        Global DOF index of every matrix row/column, in matrix order (the free DOFs, possibly
        permuted). DOFs not listed are eliminated (Dirichlet).
    ndofs
        Number of global DOFs.

    Attributes
    ----------
    indptr, indices
        CSC structure (row indices sorted within each column).
    scatter
        (nelem, k, k) int64, ``scatter[e, r, s]`` = position in ``data`` of the entry (row r, column
        s) of element e's matrix, −1 where the row or the column is eliminated.
    local
        (ndofs,) matrix index of each global DOF, −1 if eliminated.
    """

    def __init__(self, edofs: np.ndarray, order: np.ndarray, ndofs: int):
        edofs = np.asarray(edofs, dtype=np.int64)
        order = np.asarray(order, dtype=np.int64)
        self.order = order
        self.n = order.size
        self.ndofs = ndofs
        local = np.full(ndofs, -1, dtype=np.int64)
        local[order] = np.arange(order.size)
        self.local = local
        le = np.ascontiguousarray(local[edofs])             # (ne, k)
        # compiled: the sort of all ne k² (row, column) keys took 23 ms of each of the
        # three patterns an implicit mesh builds; per column only its ~25 rows are sorted
        indptr, indices, scatter = _csc_pattern(le, self.n)
        self.scatter = scatter
        self.indices = indices.astype(np.int32)
        self.indptr = indptr.astype(np.int32)
        self.nnz = int(indptr[-1])
        # column-major keys col·n + row, sorted (CSC order): what positions() searches
        self.keys = np.repeat(np.arange(self.n, dtype=np.int64), np.diff(indptr)) * self.n + indices

    def positions(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions in ``data`` of global entries (rows, cols); returns (kept mask, positions).

        Entries in an eliminated row or column are not kept; an entry outside the pattern raises
        :class:`KeyError`.
        """
        r, c = self.local[rows], self.local[cols]
        keep = (r >= 0) & (c >= 0)
        key = c[keep] * self.n + r[keep]
        pos = np.searchsorted(self.keys, key)
        pos = np.minimum(pos, self.nnz - 1)
        if not np.all(self.keys[pos] == key):
            raise KeyError("entries outside the fixed sparsity pattern")
        return keep, pos

    def scatter_matrix(self, K) -> np.ndarray:
        """``data`` vector of a global sparse matrix restricted to this pattern (no duplicates)."""
        K = sp.coo_matrix(K)
        keep, pos = self.positions(K.row.astype(np.int64), K.col.astype(np.int64))
        out = np.zeros(self.nnz)
        np.add.at(out, pos, K.data[keep])
        return out

    def add_matrix(self, data: np.ndarray, K) -> bool:
        """Add a global sparse matrix (e.g. the contact stiffness) into ``data`` in place.

        Returns False (and leaves ``data`` unchanged) if K has entries outside the pattern.
        """
        K = sp.coo_matrix(K)
        try:
            keep, pos = self.positions(K.row.astype(np.int64), K.col.astype(np.int64))
        except KeyError:
            return False
        np.add.at(data, pos, K.data[keep])
        return True

    def matrix(self, data: np.ndarray) -> sp.csc_matrix:
        """The CSC matrix with these values (shares ``data``)."""
        A = sp.csc_matrix((self.n, self.n))
        A.data, A.indices, A.indptr = data, self.indices, self.indptr
        return A


@numba.njit(cache=True)
def _csc_pattern(le, n):
    """CSC structure (row indices sorted per column) of the matrix whose element e couples the
    matrix indices ``le[e]`` (−1: eliminated), and the scatter map (ne, k, k) of each element
    entry (row r, column s) to its position in ``data`` (−1 where eliminated).

    Equal, entry for entry, to the unique sorted keys col·n + row of all element entries (the
    construction it replaced; tests/test_assembly.py)."""
    ne, k = le.shape
    # elements of each column
    count = np.zeros(n + 1, dtype=np.int64)
    for e in range(ne):
        for s in range(k):
            c = le[e, s]
            if c >= 0:
                count[c + 1] += 1
    start = np.cumsum(count)
    fill = start[:-1].copy()
    elems = np.empty(start[-1], dtype=np.int64)
    for e in range(ne):
        for s in range(k):
            c = le[e, s]
            if c >= 0:
                elems[fill[c]] = e
                fill[c] += 1
    # the distinct rows of each column (a row is taken once: ``seen`` marks the column that took
    # it last), insertion-sorted, written at k times the column's element offset
    buf = np.empty(k * start[-1], dtype=np.int64)
    nrows = np.zeros(n, dtype=np.int64)
    seen = np.full(n, -1, dtype=np.int64)
    for c in range(n):
        base = k * start[c]
        m = 0
        for j in range(start[c], start[c + 1]):
            e = elems[j]
            for r in range(k):
                row = le[e, r]
                if row >= 0 and seen[row] != c:
                    seen[row] = c
                    i = base + m
                    while i > base and buf[i - 1] > row:
                        buf[i] = buf[i - 1]
                        i -= 1
                    buf[i] = row
                    m += 1
        nrows[c] = m
    indptr = np.zeros(n + 1, dtype=np.int64)
    for c in range(n):
        indptr[c + 1] = indptr[c] + nrows[c]
    indices = np.empty(indptr[n], dtype=np.int64)
    for c in range(n):
        base = k * start[c]
        for i in range(nrows[c]):
            indices[indptr[c] + i] = buf[base + i]
    scatter = np.full((ne, k, k), -1, dtype=np.int64)
    for e in range(ne):
        for s in range(k):
            c = le[e, s]
            if c < 0:
                continue
            lo0, hi0 = indptr[c], indptr[c + 1]
            for r in range(k):
                row = le[e, r]
                if row < 0:
                    continue
                lo, hi = lo0, hi0
                while lo < hi:                     # binary search of row in the column
                    mid = (lo + hi) // 2
                    if indices[mid] < row:
                        lo = mid + 1
                    else:
                        hi = mid
                scatter[e, r, s] = lo
    return indptr, indices, scatter


@numba.njit(cache=True)
def fill_mechanical(data, scatter, grads, areas, c, sigma, J, mixed):
    """Add K_mat(c) + K_geo(σ) (and, if ``mixed``, K_up and −K_pu(J)) into ``data`` (in place).

    ``grads`` (n, 3, 2) and ``areas`` (n,) on the current configuration; ``c`` (n, 3, 3) Cauchy-based
    Voigt moduli (MPa); ``sigma`` (n, 4) Cauchy stress (MPa); ``J`` (n,) total volume ratio (only
    read when ``mixed``). Local DOF order of ``scatter``: (u_x, u_y) of the three vertices, then
    their three pressures. Units: N/mm (uu), mm² (up, pu).
    """
    ne = grads.shape[0]
    B = np.zeros((3, 6))
    CB = np.zeros((3, 6))
    Km = np.empty((6, 6))
    for e in range(ne):
        A = areas[e]
        material_block_into(grads[e], c[e], B, CB, Km)
        sxx = sigma[e, 0]
        syy = sigma[e, 1]
        sxy = sigma[e, 2]
        for r in range(6):
            a = r // 2
            gax = grads[e, a, 0]
            gay = grads[e, a, 1]
            for q in range(6):
                pos = scatter[e, r, q]
                if pos < 0:
                    continue
                v = Km[r, q]
                if r % 2 == q % 2:
                    b = q // 2
                    gbx = grads[e, b, 0]
                    gby = grads[e, b, 1]
                    v += gax * (sxx * gbx + sxy * gby) + gay * (sxy * gbx + syy * gby)
                data[pos] += A * v
        if mixed:
            lnJ = np.log(J[e])
            w_pu = (1.0 - lnJ) / (J[e] * J[e])
            third = A / 3.0
            for r in range(6):
                g = grads[e, r // 2, r % 2]
                for b in range(3):
                    pos = scatter[e, r, 6 + b]          # K_up
                    if pos >= 0:
                        data[pos] += third * g
                    pos = scatter[e, 6 + b, r]          # −K_pu
                    if pos >= 0:
                        data[pos] -= third * w_pu * g


@numba.njit(cache=True)
def fill_thermal(data, scatter, grads, areas, k, drdtheta):
    """Add K_θθ − K_plast into ``data`` (in place), Eqs. 54–55 with the centroid rule.

    ``K_θθ,ab = k ∫ ∇N_a·∇N_b dv`` (k in N/(s·K)); ``K_plast,ab = ∫ (∂r/∂θ) N_a N_b dv`` with the
    one-point rule, ``area · ∂r/∂θ / 9`` (the exact Jacobian of a centroid-evaluated heat source).
    """
    Kc = np.empty((3, 3))
    for e in range(grads.shape[0]):
        A = areas[e]
        kp = A * drdtheta[e] / 9.0
        conduction_block_into(grads[e], Kc)
        for a in range(3):
            for b in range(3):
                pos = scatter[e, a, b]
                if pos < 0:
                    continue
                data[pos] += A * k * Kc[a, b] - kp


def fill_reducing_order(pattern: FixedPattern) -> np.ndarray:
    """Permutation ``q`` of the matrix rows/columns with SuperLU's MMD(AᵀA + A) fill.

    Computed once per mesh from the structure alone: the pattern filled with a diagonally dominant
    M-matrix is factorized with ``permc_spec="MMD_AT_PLUS_A"`` and no pivoting, and ``q`` is the
    inverse of its column permutation, so that ``A[q][:, q]`` factorized with
    ``permc_spec="NATURAL"`` has the same factors. Use it as
    ``FixedPattern(edofs, pattern.order[q], ndofs)``.
    """
    data = np.full(pattern.nnz, -1.0)
    counts = np.diff(pattern.indptr).astype(float)
    diag = np.searchsorted(pattern.keys, np.arange(pattern.n) * (pattern.n + 1))
    data[diag] = counts + 1.0
    A = pattern.matrix(data)
    lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                   options=dict(SymmetricMode=True))
    q = np.empty_like(lu.perm_c)
    q[lu.perm_c] = np.arange(lu.perm_c.size)
    return q
