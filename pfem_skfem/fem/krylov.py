"""GMRES, right-preconditioned, for the Newton systems of the implicit step.

The implicit step solves each Newton system by GMRES preconditioned by the factors of an earlier,
nearby matrix (``NewtonOptions.krylov``), so a GMRES iteration costs one solve with those factors
and one product with the matrix, and nothing else should: a Newton system takes 2–6 iterations.
:func:`scipy.sparse.linalg.gmres` is preconditioned on the left: it spends a solve on the
preconditioned start residual, tests the preconditioned residual in its loop and the true one at
its end, and its Python bookkeeping costs about half a factor solve per iteration at 16k unknowns
(``benchmarks/bench_newton_linear.py``). Here:

* right preconditioning, ``A M⁻¹ y = b``, ``x = M⁻¹ y``: the residual GMRES minimises is the true
  ‖b − A x‖, the quantity the stopping test names;
* the preconditioned vectors ``z_j = M⁻¹ v_j`` are kept (as in flexible GMRES, Saad 1993), so the
  solution ``x = Z y`` costs no further solve;
* x₀ = 0 (a Newton correction has no better start), one cycle of at most ``maxiter`` iterations, no
  restart: a system that needs more is better factorized afresh;
* Arnoldi by classical Gram–Schmidt applied twice (CGS2), the least-squares problem by Givens
  rotations, whose last residual is ‖b − A x_j‖ in exact arithmetic.

Saad & Schultz (1986) for the method; Saad, *Iterative Methods for Sparse Linear Systems* (2003),
Algorithms 6.9 and 9.5.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["gmres_right", "solve_on_factors"]


def gmres_right(matvec: Callable[[np.ndarray], np.ndarray], psolve: Callable[[np.ndarray], np.ndarray],
                b: np.ndarray, rtol: float, maxiter: int) -> tuple[np.ndarray, int, float]:
    """Solve ``A x = b`` by right-preconditioned GMRES from x₀ = 0 (module docstring).

    Parameters
    ----------
    matvec : callable
        ``v ↦ A v``.
    psolve : callable
        ``v ↦ M⁻¹ v``, the preconditioner (a solve with the factors of a nearby matrix).
    b : ndarray, shape (n,)
        Right-hand side.
    rtol : float
        Stop at ‖b − A x‖ ≤ ``rtol`` ‖b‖ (2-norms), 0 < rtol < 1.
    maxiter : int
        Iterations (products with A, solves with M) at most, ≥ 1.

    Returns
    -------
    x : ndarray, shape (n,)
        The iterate of the last iteration (the minimiser of ‖b − A x‖ over x in
        M⁻¹ K_j(A M⁻¹, b)).
    iterations : int
        Iterations done.
    residual : float
        ‖b − A x‖ / ‖b‖ as the Givens recursion gives it (the caller may check it with one product).
    """
    if not 0.0 < rtol < 1.0:
        raise ValueError(f"rtol must lie in (0, 1), got {rtol}")
    if maxiter < 1:
        raise ValueError(f"maxiter must be >= 1, got {maxiter}")
    b = np.asarray(b, dtype=float)
    n = b.shape[0]
    beta = float(np.linalg.norm(b))
    if beta == 0.0 or not np.isfinite(beta):
        return np.zeros(n), 0, 0.0 if beta == 0.0 else float("nan")
    m = maxiter
    V = np.empty((m + 1, n))          # Arnoldi basis, one row per vector (contiguous rows)
    Z = np.empty((m, n))              # M⁻¹ v_j
    H = np.zeros((m + 1, m))
    cs, sn = np.zeros(m), np.zeros(m)
    g = np.zeros(m + 1)
    g[0] = beta
    V[0] = b / beta
    j = 0
    res = 1.0
    while j < m:
        Z[j] = psolve(V[j])
        w = matvec(Z[j])
        # classical Gram–Schmidt twice (CGS2): two products with the basis per pass instead of
        # 2(j+1) vector operations, as orthogonal as modified Gram–Schmidt with reorthogonalization
        # (Giraud, Langou & Rozložník 2005)
        Vj = V[: j + 1]
        h = Vj @ w
        w -= h @ Vj
        h2 = Vj @ w
        w -= h2 @ Vj
        H[: j + 1, j] = h + h2
        w_norm = float(np.linalg.norm(w))
        H[j + 1, j] = w_norm
        # the earlier rotations on the new column, then the one that zeroes H[j+1, j]
        for i in range(j):
            hi, hk = H[i, j], H[i + 1, j]
            H[i, j] = cs[i] * hi + sn[i] * hk
            H[i + 1, j] = -sn[i] * hi + cs[i] * hk
        r = np.hypot(H[j, j], H[j + 1, j])
        if r == 0.0 or not np.isfinite(r):
            break                     # A M⁻¹ singular on this space, or a non-finite product
        cs[j], sn[j] = H[j, j] / r, H[j + 1, j] / r
        H[j, j], H[j + 1, j] = r, 0.0
        g[j + 1] = -sn[j] * g[j]
        g[j] = cs[j] * g[j]
        j += 1
        res = abs(g[j]) / beta
        if res <= rtol or w_norm == 0.0:
            break                     # converged, or the Krylov space is invariant (x exact)
        V[j] = w / w_norm
    if j == 0:
        return np.zeros(n), 0, 1.0
    y = np.linalg.solve(np.triu(H[:j, :j]), g[:j]) if j > 1 else g[:1] / H[0, 0]
    return y @ Z[:j], j, float(res)


def solve_on_factors(A, b: np.ndarray, psolve: Callable[[np.ndarray], np.ndarray], rtol: float,
                     maxiter: int) -> tuple[np.ndarray | None, int]:
    """``A x = b`` by :func:`gmres_right` preconditioned by the factors of a nearby matrix
    (``psolve``): (x, iterations), x None where GMRES did not reach ‖b − A x‖ ≤ ``rtol`` ‖b‖ in
    ``maxiter`` iterations or gave a non-finite x. The Givens estimate is the true residual in
    exact arithmetic; it is checked with one product, as the direct solves are by their backward
    error (the caller then factorizes ``A``)."""
    b = np.ascontiguousarray(b, dtype=float)
    x, k, _ = gmres_right(A.__matmul__, psolve, b, rtol, maxiter)
    if not np.all(np.isfinite(x)) or not (np.linalg.norm(A @ x - b) <= rtol * np.linalg.norm(b)):
        return None, k
    return x, k
