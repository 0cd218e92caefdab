"""Right-preconditioned GMRES (pfem_skfem.fem.krylov) against what GMRES must do.

GMRES's iterate j minimises ‖b − A x‖ over x₀ + M⁻¹ K_j(A M⁻¹, b), a unique minimiser for a
nonsingular A: with M = I that is scipy's GMRES's iterate too (left and right preconditioning
coincide), which fixes every digit of x up to the conditioning of the small least-squares problem.
A matrix with k distinct eigenvalues and a full set of eigenvectors has a minimal polynomial of
degree k, so GMRES is exact at iteration k and not before (for a b that excites all of them).
"""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from pfem_skfem.fem.krylov import gmres_right


def _identity(v):
    return v.copy()


def _nonsymmetric(n=300, seed=3):
    # a convection-diffusion-like nonsymmetric matrix: diagonally dominant, condition ~10
    rng = np.random.default_rng(seed)
    A = sp.diags([-1.3, 4.0, -0.7], [-1, 0, 1], shape=(n, n)).tocsr()
    A = A + sp.random(n, n, density=0.01, random_state=seed, data_rvs=lambda k: 0.1 * rng.normal(size=k))
    return A.tocsc(), rng.normal(size=n)


def test_exact_at_the_degree_of_the_minimal_polynomial_and_not_before():
    n = 200
    eig = np.tile([1.0, 2.0, 3.5, 5.0, 8.0], n // 5)
    A = sp.diags(eig).tocsc()
    b = np.random.default_rng(0).normal(size=n)
    x, its, res = gmres_right(A.__matmul__, _identity, b, 1e-12, 10)
    assert its == 5
    assert np.linalg.norm(A @ x - b) <= 1e-12 * np.linalg.norm(b)
    _, _, res4 = gmres_right(A.__matmul__, _identity, b, 1e-12, 4)
    assert res4 > 1e-6           # a degree-4 polynomial cannot vanish on five eigenvalues


def test_iterates_are_scipys_without_a_preconditioner():
    A, b = _nonsymmetric()
    for j in (1, 3, 6):
        x, its, res = gmres_right(A.__matmul__, _identity, b, 1e-14, j)
        assert its == j
        ref, _ = spla.gmres(A, b, rtol=1e-14, atol=0.0, restart=j, maxiter=1)
        assert np.linalg.norm(x - ref) <= 1e-10 * np.linalg.norm(ref)
        # the Givens recursion's residual is the true one
        true = np.linalg.norm(A @ x - b) / np.linalg.norm(b)
        assert abs(res - true) <= 1e-10


def test_exact_preconditioner_converges_in_one_iteration():
    A, b = _nonsymmetric()
    lu = spla.splu(A)
    x, its, res = gmres_right(A.__matmul__, lu.solve, b, 1e-10, 10)
    assert its == 1
    assert np.linalg.norm(x - lu.solve(b)) <= 1e-12 * np.linalg.norm(x)


def test_factors_of_a_nearby_matrix_reach_the_tolerance_in_fewer_iterations():
    # the use in the implicit step: the factors of the last Newton matrix precondition this one
    A, b = _nonsymmetric()
    rng = np.random.default_rng(5)
    A_old = (A + sp.diags(0.05 * rng.normal(size=A.shape[0]))).tocsc()
    lu_old = spla.splu(A_old)
    for rtol in (1e-2, 1e-8):
        x, its, res = gmres_right(A.__matmul__, lu_old.solve, b, rtol, 30)
        assert np.linalg.norm(A @ x - b) <= rtol * np.linalg.norm(b) * (1 + 1e-8)
        _, its_plain, _ = gmres_right(A.__matmul__, _identity, b, rtol, 60)
        assert its < its_plain
    # stopped by maxiter: the best iterate so far and a residual above the tolerance
    x, its, res = gmres_right(A.__matmul__, _identity, b, 1e-12, 3)
    assert its == 3 and res > 1e-12


def test_zero_right_hand_side_and_bad_arguments():
    A, b = _nonsymmetric(50)
    x, its, res = gmres_right(A.__matmul__, _identity, np.zeros(50), 1e-6, 5)
    assert its == 0 and res == 0.0 and not x.any()
    with pytest.raises(ValueError, match="rtol must lie in"):
        gmres_right(A.__matmul__, _identity, b, 0.0, 5)
    with pytest.raises(ValueError, match="maxiter must be"):
        gmres_right(A.__matmul__, _identity, b, 1e-6, 0)


def test_solve_on_factors_accepts_only_what_meets_the_tolerance():
    from pfem_skfem.fem.krylov import solve_on_factors
    A, b = _nonsymmetric()
    rng = np.random.default_rng(5)
    near = spla.splu((A + sp.diags(0.05 * rng.normal(size=A.shape[0]))).tocsc())
    x, k = solve_on_factors(A, b, near.solve, 1e-8, 30)
    assert x is not None and np.linalg.norm(A @ x - b) <= 1e-8 * np.linalg.norm(b) and k > 1
    # too few iterations for the tolerance: refused (the caller factorizes)
    x, k = solve_on_factors(A, b, _identity, 1e-12, 3)
    assert x is None and k == 3
