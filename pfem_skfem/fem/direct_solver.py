"""Sparse direct solves of the matrices of one fixed pattern, the analysis done once per pattern.

The implicit scheme factorizes a matrix of the same structure (:class:`.assembly.FixedPattern`) at
every Newton iteration. SuperLU (scipy) redoes its symbolic analysis at every factorization;
Intel MKL PARDISO, reached through ``pypardiso``'s ctypes binding of ``mkl_rt``, separates the
analysis (phase 11: METIS order, symbolic factorization) from the numerical factorization (22) and
the solve (33), so a pattern is analysed once and every iteration pays only 22 + 33. Measured on the
u–p matrix of the 5.4k-particle cut (≈16k unknowns): PARDISO 17.7 ms against SuperLU's 42.3 ms per
factorization.

``method``:

``"auto"``
    ``"pardiso"`` where ``pypardiso`` imports and finds MKL, ``"splu"`` otherwise.
``"pardiso"``
    Real nonsymmetric PARDISO (mtype 11): METIS nested dissection, 1e-13 pivot perturbation,
    iterative refinement when a pivot was perturbed, no scaling or matching (see
    :class:`_Pardiso`). The pattern is CSC; PARDISO reads it as the CSR of Aᵀ and solves the
    transposed system (``iparm[11] = 2``).
``"splu"``, ``"spsolve"``
    :func:`solve` (SuperLU).

Every solution is checked by its normwise backward error, as in :func:`solve`; above
``check`` the solve falls back to ``spsolve``.
"""

from __future__ import annotations

import ctypes

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .krylov import solve_on_factors

__all__ = ["pardiso_available", "resolve_solver", "PatternSolver"]

_PARDISO = None


def _pardiso_function():
    """The ``pardiso`` entry of MKL's runtime (argument types set by pypardiso), or None."""
    global _PARDISO
    if _PARDISO is None:
        try:
            import pypardiso
            _PARDISO = pypardiso.PyPardisoSolver()._mkl_pardiso
        except Exception:            # not installed, or MKL's runtime not found
            _PARDISO = False
    return _PARDISO or None


def pardiso_available() -> bool:
    """Whether PARDISO can be used (``pypardiso`` and MKL importable)."""
    return _pardiso_function() is not None


def resolve_solver(method: str) -> str:
    """``"auto"`` → ``"pardiso"`` if available else ``"splu"``; other names unchanged."""
    if method == "auto":
        return "pardiso" if pardiso_available() else "splu"
    if method == "pardiso" and not pardiso_available():
        raise ImportError("solver 'pardiso' needs pypardiso (pip install pypardiso) and MKL")
    return method


def backward_error_ok(A: sp.csc_matrix, x: np.ndarray, b: np.ndarray, check: float) -> bool:
    """‖Ax − b‖∞ ≤ check (‖A‖₁ ‖x‖∞ + ‖b‖∞), and x finite."""
    if not np.all(np.isfinite(x)):
        return False
    normA = np.add.reduceat(np.abs(A.data), A.indptr[:-1]).max()  # ‖A‖₁ (CSC, no empty column)
    return np.abs(A @ x - b).max() <= check * (normA * np.abs(x).max() + np.abs(b).max())


class _Pardiso:
    """One PARDISO handle for one CSC structure: analysis once, then factorize/solve."""

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, n: int):
        self._fn = _pardiso_function()
        self.n = n
        self.ia = np.ascontiguousarray(indptr, dtype=np.int32)
        self.ja = np.ascontiguousarray(indices, dtype=np.int32)
        self.pt = np.zeros(64, dtype=np.int64)
        iparm = np.zeros(64, dtype=np.int32)
        iparm[0] = 1      # the values below, not the defaults
        iparm[1] = 2      # METIS nested dissection
        iparm[7] = 0      # iterative refinement: automatic (2 steps when pivots were perturbed)
        iparm[9] = 13     # pivot perturbation 1e-13 (the default of mtype 11)
        # no scaling / weighted matching (mtype 11's defaults are on): the u–p matrix is positive
        # real and factors without pivoting (splu's diagonal pivots, assembly.solve), and with
        # them off a factorization of the 15,925-unknown cut matrix takes 23.7 instead of 28.7 ms
        iparm[10] = 0
        iparm[12] = 0
        iparm[11] = 2     # transposed solve: the CSC arrays are the CSR of Aᵀ
        iparm[34] = 1     # zero-based indices
        self.iparm = iparm
        self._data = None
        self._analysed = False
        self._b = np.zeros(n)
        self._x = np.zeros(n)

    def _call(self, phase: int, data: np.ndarray, b: np.ndarray, x: np.ndarray):
        err = ctypes.c_int32(0)
        i32 = ctypes.POINTER(ctypes.c_int32)
        f64 = ctypes.POINTER(ctypes.c_double)
        self._fn(self.pt.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)), ctypes.byref(ctypes.c_int32(1)),
                 ctypes.byref(ctypes.c_int32(1)), ctypes.byref(ctypes.c_int32(11)),
                 ctypes.byref(ctypes.c_int32(phase)), ctypes.byref(ctypes.c_int32(self.n)),
                 data.ctypes.data_as(f64), self.ia.ctypes.data_as(i32), self.ja.ctypes.data_as(i32),
                 None, ctypes.byref(ctypes.c_int32(1)), self.iparm.ctypes.data_as(i32),
                 ctypes.byref(ctypes.c_int32(0)), b.ctypes.data_as(f64), x.ctypes.data_as(f64),
                 ctypes.byref(err))
        if err.value != 0:
            raise RuntimeError(f"PARDISO phase {phase} failed with error {err.value}")

    def factorize(self, data: np.ndarray):
        self._data = np.ascontiguousarray(data, dtype=float)
        if not self._analysed:
            self._call(11, self._data, self._b, self._x)
            self._analysed = True
        self._call(22, self._data, self._b, self._x)

    def solve(self, b: np.ndarray) -> np.ndarray:
        b = np.ascontiguousarray(b, dtype=float)
        x = np.zeros(self.n)
        self._call(33, self._data, b, x)
        return x

    def __del__(self):
        if self._analysed and self._fn is not None:
            try:
                self._call(-1, self._data, self._b, self._x)    # release PARDISO's memory
            except Exception:
                pass


class PatternSolver:
    """Solve ``A x = b`` for matrices on one :class:`.assembly.FixedPattern` (module docstring).

    With PARDISO, a matrix with another structure (e.g. a contact stiffness outside the pattern)
    is solved by SuperLU with its COLAMD order (``"spsolve"``) for that call: the pattern is not
    pre-ordered for SuperLU's ``"splu"`` path then.
    """

    def __init__(self, pattern, method: str = "auto", check: float = 1e-9):
        self.method = resolve_solver(method)
        self.pattern = pattern
        self.check = check
        self._pardiso = (_Pardiso(pattern.indptr, pattern.indices, pattern.n)
                         if self.method == "pardiso" else None)
        self._again = None     # solve with the factors of the last call to solve (or None)

    def solve_again(self, b: np.ndarray) -> np.ndarray | None:
        """Solve with the factorization of the last :meth:`solve` (a modified-Newton step), or
        None if that call left none (a fallback to ``"spsolve"``, or no call yet)."""
        return None if self._again is None else self._again(np.ascontiguousarray(b, dtype=float))

    def krylov(self, A, b: np.ndarray, rtol: float, maxiter: int) -> tuple[np.ndarray | None, int]:
        """GMRES on ``A x = b`` preconditioned by the factorization of the last :meth:`solve` (of
        an earlier, nearby matrix): (x, iterations), x None if there is no factorization or GMRES
        did not reach ‖b − A x‖ ≤ ``rtol`` ‖b‖ within ``maxiter`` iterations (one cycle, no
        restart). Each iteration costs a product with ``A`` and a solve with the old factors,
        no factorization (:func:`.krylov.solve_on_factors`).
        """
        if self._again is None:
            return None, 0
        return solve_on_factors(A, b, self._again, rtol, maxiter)

    def _same_structure(self, A) -> bool:
        p = self.pattern
        return (A.shape == (p.n, p.n) and A.nnz == p.nnz
                and (A.indices is p.indices or np.array_equal(A.indices, p.indices))
                and (A.indptr is p.indptr or np.array_equal(A.indptr, p.indptr)))

    def solve(self, A: sp.csc_matrix, b: np.ndarray) -> np.ndarray:
        self._again = None
        if self._pardiso is None:
            try:
                # "spsolve": the factorization scipy's spsolve makes (SuperLU, COLAMD, partial
                # pivoting), kept so that solve_again can use it
                lu = spla.splu(A, permc_spec="COLAMD") if self.method == "spsolve" else _splu_factors(A)
                x = lu.solve(b)
            except RuntimeError:
                return spla.spsolve(A, b)
            if not backward_error_ok(A, x, b, self.check):
                return spla.spsolve(A, b)
            self._again = lu.solve
            return x
        if not self._same_structure(A):
            # a PARDISO pattern has no fill-reducing order of its own: SuperLU with COLAMD
            return solve(A, b, "spsolve")
        try:
            self._pardiso.factorize(A.data)
            x = self._pardiso.solve(b)
        except RuntimeError:
            return solve(A, b, "spsolve")
        if not backward_error_ok(A, x, b, self.check):
            return solve(A, b, "spsolve")
        self._again = self._pardiso.solve
        return x


#: linear solvers of the implicit scheme: :class:`PatternSolver` (``"auto"``: PARDISO where
#: pypardiso imports, else SuperLU; ``"pardiso"``) and :func:`solve` (``"splu"``, ``"spsolve"``)
SOLVERS = ("auto", "pardiso", "splu", "spsolve")


def solve(A: sp.csc_matrix, b: np.ndarray, method: str = "splu", check: float = 1e-9) -> np.ndarray:
    """Sparse direct solve of the (nonsymmetric) Newton system ``A x = b``.

    ``"splu"``
        SuperLU on the matrix as ordered (``permc_spec="NATURAL"``: give it a pre-ordered pattern,
        :func:`fill_reducing_order`), diagonal pivots without a threshold test. The u–p matrix
        ``[[K, K_up], [−K_pu, M_p + M_stab]]`` is positive real (its symmetric part is positive
        definite while K is), so elimination without pivoting is stable (``relax=4``,
        ``panel_size=4``: ≈ 10 % faster than SuperLU's defaults on the 16,650-unknown u–p matrix); the normwise backward
        error ``‖Ax − b‖∞ / (‖A‖∞ ‖x‖∞ + ‖b‖∞)`` is checked all the same and the solve falls back
        to ``"spsolve"`` above ``check``.
    ``"spsolve"``
        :func:`scipy.sparse.linalg.spsolve` (SuperLU, COLAMD, partial pivoting): the reference.

    The matrix is never symmetrized.
    """
    if method == "spsolve":
        return spla.spsolve(A, b)
    if method != "splu":
        raise ValueError(f"unknown linear solver {method!r}; choose 'splu' or 'spsolve' "
                         f"(PatternSolver takes {SOLVERS})")
    try:
        x = _splu_factors(A).solve(b)
    except RuntimeError:
        return spla.spsolve(A, b)
    if not np.all(np.isfinite(x)):
        return spla.spsolve(A, b)
    normA = np.add.reduceat(np.abs(A.data), A.indptr[:-1]).max()  # ‖A‖₁ (CSC, no empty column)
    err = np.abs(A @ x - b).max()
    if err > check * (normA * np.abs(x).max() + np.abs(b).max()):
        return spla.spsolve(A, b)
    return x


def _splu_factors(A: sp.csc_matrix):
    """SuperLU of a pre-ordered matrix with diagonal pivots (the ``"splu"`` method of :func:`solve`)."""
    return spla.splu(A, permc_spec="NATURAL", diag_pivot_thresh=0.0, relax=4, panel_size=4,
                     options=dict(SymmetricMode=True))
