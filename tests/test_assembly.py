"""The compiled fixed-pattern assembly of the implicit Newton matrices equals the scikit-fem forms.

Each comparison is on a distorted mesh under a finite, non-affine deformation, with random
nonsymmetric moduli and random stresses, to round-off (RTOL of the largest entry).
"""

import numpy as np
import pytest
import scipy.sparse as sp
from skfem import MeshTri, asm

from pfem_skfem.fem import assembly, forms, kinematics
from pfem_skfem.integrators import implicit
from pfem_skfem.pfem import clouds as meshes
from pfem_skfem.material import AISI_4340
from pfem_skfem.fem import Dirichlet, Problem, State, ThermalDirichlet
from pfem_skfem.integrators import ImplicitHeat

# an entry sums at most 8 element contributions of ~20 flops (≈1e-14 relative apart in
# summation order); 1e-12 keeps two digits of margin and fails on any wrong term
RTOL = 1e-12


@pytest.fixture(scope="module")
def distorted(distorted_deformation):
    """The distorted mesh of conftest, its finite deformation and random element tangents,
    stresses and volume ratios."""
    X, x, t = distorted_deformation
    rng = np.random.default_rng(11)
    ne = t.shape[0]
    c = rng.normal(scale=1e5, size=(ne, 3, 3))            # nonsymmetric
    sigma = rng.normal(scale=500.0, size=(ne, 4))
    J = rng.uniform(0.9, 1.1, size=ne)
    return X, x, t, c, sigma, J


def _close(a, b):
    a, b = np.asarray(sp.csr_matrix(a).todense()), np.asarray(sp.csr_matrix(b).todense())
    assert np.max(np.abs(a - b)) <= RTOL * np.max(np.abs(b))


def _mesh(x, t):
    return MeshTri(x.T.copy(), t.T.copy(), sort_t=False)


def _fast(x, t, c, sigma, J, mixed, free=None):
    nn = x.shape[0]
    ndofs = (3 if mixed else 2) * nn
    order = np.arange(ndofs) if free is None else free
    pat = assembly.FixedPattern(assembly.element_dofs(t, nn, mixed), order, ndofs)
    data = np.zeros(pat.nnz)
    grads, areas = kinematics.element_gradients(x, t)
    assembly.fill_mechanical(data, pat.scatter, grads, areas, c, sigma, J, mixed)
    return pat, pat.matrix(data)


def test_tangent_stiffness_equals_form(distorted):
    X, x, t, c, sigma, J = distorted
    bases = forms.build_bases(_mesh(X, t))
    F = kinematics.relative_deformation_gradient(kinematics.element_gradients(X, t)[0], x, t)
    _, K = _fast(x, t, c, sigma, J, mixed=False)
    _close(K, forms.tangent_stiffness(bases, c, sigma, F=F))
    assert abs(K - K.T).max() > 1e-3 * abs(K).max()   # c nonsymmetric: so is K


def test_mixed_blocks_equal_forms(distorted):
    X, x, t, c, sigma, J = distorted
    nu = 2 * x.shape[0]
    bases = forms.build_bases(_mesh(X, t))
    F = kinematics.relative_deformation_gradient(kinematics.element_gradients(X, t)[0], x, t)
    _, A = _fast(x, t, c, sigma, J, mixed=True)
    A = A.tocsr()
    _close(A[:nu, :nu], forms.tangent_stiffness(bases, c, sigma, F=F))
    _close(A[:nu, nu:], forms.up_coupling(bases, F=F))
    _close(-A[nu:, :nu], forms.pu_coupling(bases, J, F=F))
    assert abs(A[nu:, nu:]).max() == 0.0


def test_free_dofs_and_order(distorted):
    """Eliminated DOFs are dropped and the matrix follows ``order`` (any permutation)."""
    X, x, t, c, sigma, J = distorted
    ndofs = 3 * x.shape[0]
    rng = np.random.default_rng(2)
    free = rng.permutation(np.setdiff1d(np.arange(ndofs), rng.choice(ndofs, 20, replace=False)))
    _, full = _fast(x, t, c, sigma, J, mixed=True)
    pat, A = _fast(x, t, c, sigma, J, mixed=True, free=free)
    _close(A, full.tocsr()[free][:, free])
    # fill-reducing order: a permutation of the same rows
    q = assembly.fill_reducing_order(pat)
    assert np.array_equal(np.sort(q), np.arange(free.size))


def _compression(nx=4, thermal=False):
    points, tri = meshes.rectangle(1.0, 1.0, nx, nx, diagonal="crossed")
    bottom, top, left = (meshes.edge_nodes(points, s) for s in ("bottom", "top", "left"))
    bcs = (Dirichlet(bottom, 1, 0.0), Dirichlet(left, 0, 0.0), Dirichlet(top, 1, -2000.0))
    tbc = (ThermalDirichlet(bottom, 293.0),) if thermal else ()
    prob = Problem(tri, AISI_4340, formulation="mixed", thermal=thermal, rate_dependent=True,
                   dirichlet=bcs, thermal_dirichlet=tbc)
    return points, tri, prob


@pytest.mark.parametrize("solver", ["splu", "spsolve"])
def test_monolithic_matrix_equals_forms_path(distorted, monkeypatch, solver):
    """The integrator's fixed-pattern matrix (with a contact stiffness) equals the forms path."""
    points, tri, prob = _compression()
    s = State.initial(points, tri.shape[0], 293.0)
    rng = np.random.default_rng(5)
    ne = tri.shape[0]
    c = rng.normal(scale=1e5, size=(ne, 3, 3))
    monkeypatch.setattr(implicit, "spatial_tangent", lambda *a, **k: c)
    fast_int = implicit.ImplicitIntegrator(prob, s, assembly="kernels", solver=solver)
    ref_int = implicit.ImplicitIntegrator(prob, s, assembly="forms", solver=solver)
    assert np.array_equal(fast_int.order, ref_int.order)
    x = points + 0.02 * np.column_stack([np.sin(3 * points[:, 1]), points[:, 0] ** 2])
    p = rng.normal(scale=100.0, size=points.shape[0])
    F_n_inv = np.broadcast_to(np.eye(2), (ne, 2, 2)).copy()
    h = 1e-7
    ev = fast_int._evaluate(s, x, p, h, h, F_n_inv)
    _close(fast_int._tangent(ev, h), ref_int._tangent(ev, h))
    # node-block contact stiffness (inside the pattern) and a long-range one (fallback path)
    nu = fast_int.nu
    for rows, cols in [([0, 1, 0, 1], [0, 1, 1, 0]), ([0, 2 * (points.shape[0] - 1)], [2 * (points.shape[0] - 1), 0])]:
        ev.contact_stiffness = sp.csr_matrix((rng.normal(size=len(rows)) * 1e4, (rows, cols)), shape=(nu, nu))
        _close(fast_int._tangent(ev, h), ref_int._tangent(ev, h))


@pytest.mark.parametrize("solver", ["splu", "spsolve"])
def test_newton_iterates_agree(solver):
    """Both assemblies (and both solvers) give the same Newton iterates and states (thermal, plastic)."""
    points, tri, prob = _compression(thermal=True)
    s0 = State.initial(points, tri.shape[0], 293.0)
    h = 2e-6
    runs = {}
    for asm_path in ("kernels", "forms"):
        runs[asm_path] = list(implicit.evolve(prob, s0, h, 6, assembly=asm_path, solver=solver))
    a, b = runs["kernels"][-1], runs["forms"][-1]
    assert b.material.eps_p.max() > 0.0 and b.T.max() > 293.0   # plastic and heating
    assert [s.newton_iterations for s in runs["kernels"]] == [s.newton_iterations for s in runs["forms"]]
    assert [s.thermal_iterations for s in runs["kernels"]] == [s.thermal_iterations for s in runs["forms"]]
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12 * np.abs(b.x).max())
    np.testing.assert_allclose(a.p, b.p, rtol=0, atol=1e-9 * np.abs(b.p).max())
    np.testing.assert_allclose(a.T, b.T, rtol=1e-12)


def _assemble_blocks(blocks, edofs, ndofs):
    rows = np.repeat(edofs, edofs.shape[1], axis=1).ravel()
    cols = np.tile(edofs, (1, edofs.shape[1])).ravel()
    return sp.csr_matrix((blocks.ravel(), (rows, cols)), shape=(ndofs, ndofs))


def test_element_matrices_equal_forms(distorted):
    """The element stiffness (elastic moduli: the stable step's; random c: the Newton matrix's
    material block) and the element conductivity, assembled, equal their forms."""
    from pfem_skfem.fem import elastic_moduli, element_conductivity, element_stiffness
    X, x, t, c, *_ = distorted
    nn, ne = x.shape[0], t.shape[0]
    grads, areas = kinematics.element_gradients(x, t)
    bases = forms.build_bases(_mesh(X, t))
    F = kinematics.relative_deformation_gradient(kinematics.element_gradients(X, t)[0], x, t)
    edofs = assembly.element_dofs(t, nn, mixed=False)
    for moduli in (elastic_moduli(AISI_4340.lame_lambda, AISI_4340.mu, ne), c):
        K = _assemble_blocks(element_stiffness(grads, areas, moduli), edofs, 2 * nn)
        _close(K, forms.material_stiffness(bases, moduli, F=F))
    Kc = _assemble_blocks(element_conductivity(grads, areas, 0.0445), t, nn)
    _close(Kc, forms.conductivity(bases, 0.0445, F=F))


def test_thermal_matrix_equals_forms(distorted):
    X, x, t, *_ = distorted
    nn = x.shape[0]
    rng = np.random.default_rng(3)
    drdT = rng.normal(size=t.shape[0])
    k = 0.0445
    pat = assembly.FixedPattern(t, np.arange(nn), nn)
    data = np.zeros(pat.nnz)
    grads, areas = kinematics.element_gradients(x, t)
    assembly.fill_thermal(data, pat.scatter, grads, areas, k, drdT)
    bases = forms.build_bases(_mesh(x, t))
    Kp = asm(forms.plastic_heat_tangent_form, bases.s1, **forms.form_kwargs(bases.s1, None, drdtheta=drdT))
    _close(pat.matrix(data), forms.conductivity(bases, k) - Kp)


def test_implicit_heat_paths_agree():
    points, tri, prob = _compression(nx=6, thermal=True)
    s0 = State.initial(points, tri.shape[0], 293.0)
    dV0 = prob.reference_volumes(s0)
    rng = np.random.default_rng(4)
    r0 = rng.uniform(0, 1e6, tri.shape[0])

    def src(Te):  # a temperature-dependent source with a nonzero tangent
        return r0 * (1 - 1e-3 * (Te - 293.0)), -1e-3 * r0

    out = {}
    for path in ("kernels", "forms"):
        heat = ImplicitHeat(prob, s0, dV0, tol=1e-10, assembly=path)
        out[path] = heat.solve(s0.T, points * 1.01, 1e-4, src)
    assert out["kernels"][1] == out["forms"][1]
    np.testing.assert_allclose(out["kernels"][0], out["forms"][0], rtol=1e-12)
    assert out["kernels"][0].max() > 293.5


def test_solvers_agree():
    rng = np.random.default_rng(8)
    n = 200
    A = sp.random(n, n, density=0.03, random_state=9, format="csc") + sp.diags(rng.uniform(5, 6, n))
    b = rng.normal(size=n)
    np.testing.assert_allclose(assembly.solve(A.tocsc(), b, "splu"), assembly.solve(A.tocsc(), b, "spsolve"),
                               rtol=1e-10)
    # a matrix that needs pivoting (zero diagonal): splu without pivots fails, the fallback answers
    P = sp.csc_matrix(np.array([[0.0, 1.0], [1.0, 0.0]]))
    np.testing.assert_allclose(assembly.solve(P, np.array([1.0, 2.0]), "splu"), [2.0, 1.0])
    with pytest.raises(ValueError):
        assembly.solve(P, np.ones(2), "lapack")


needs_pardiso = pytest.mark.skipif(not assembly.pardiso_available(), reason="pypardiso/MKL not installed")


@needs_pardiso
def test_pardiso_pattern_solver_equals_superlu():
    """PARDISO with the pattern analysed once solves a sequence of u–p Newton matrices of one mesh
    (mixed, with the consistent mass, nonsymmetric moduli) as SuperLU does, to round-off."""
    points, tri, prob = _compression()
    s = State.initial(points, tri.shape[0], 293.0)
    rng = np.random.default_rng(12)
    integ = implicit.ImplicitIntegrator(prob, s, solver="pardiso")
    assert integ.solver == "pardiso" and isinstance(integ._linear, assembly.PatternSolver)
    pat = integ.pattern
    solver = assembly.PatternSolver(pat, "pardiso")
    ne, nn = tri.shape[0], points.shape[0]
    F_n_inv = np.broadcast_to(np.eye(2), (ne, 2, 2)).copy()
    for k in range(3):       # new values on the same structure: only phases 22 + 33 are redone
        x = points + 0.01 * (k + 1) * np.column_stack([np.sin(3 * points[:, 1]), points[:, 0] ** 2])
        ev = integ._evaluate(s, x, rng.normal(scale=100.0, size=nn), 1e-7, 1e-7, F_n_inv)
        A = integ._tangent(ev, 1e-7)
        b = rng.normal(size=pat.n)
        ref = assembly.solve(A, b, "spsolve")
        got = solver.solve(A, b)
        # the u–p matrix spans 4/h² M (~1e8) to M_p (~1e-6): compare on the solution's scale with
        # the backward error PARDISO's refinement reaches (1e-12 of the largest entry)
        assert np.max(np.abs(got - ref)) <= 1e-10 * np.max(np.abs(ref))
    # another structure (a contact stiffness outside the pattern): SuperLU answers that call
    B = (A + sp.csc_matrix(([1.0], ([0], [pat.n - 1])), shape=A.shape)).tocsc()
    np.testing.assert_allclose(solver.solve(B, b), assembly.solve(B, b, "spsolve"), rtol=1e-9,
                               atol=1e-12 * np.abs(assembly.solve(B, b, "spsolve")).max())


def test_auto_solver_resolves_to_an_installed_one():
    expected = "pardiso" if assembly.pardiso_available() else "splu"
    assert assembly.resolve_solver("auto") == expected
    assert assembly.resolve_solver("splu") == "splu"
    points, tri, prob = _compression(thermal=True)
    s = State.initial(points, tri.shape[0], 293.0)
    integ = implicit.ImplicitIntegrator(prob, s)
    assert integ.solver == expected and integ.heat.solver == "splu"   # heat: SuperLU (thermal.py)


def _pattern_by_unique_keys(edofs, order, ndofs):
    """The construction FixedPattern had before its compiled kernel: every element entry's key
    col·n + row, sorted and made unique (the oracle of the test below)."""
    n = order.size
    local = np.full(ndofs, -1, dtype=np.int64)
    local[order] = np.arange(n)
    le = local[edofs]
    k = le.shape[1]
    rows = np.broadcast_to(le[:, :, None], (le.shape[0], k, k)).ravel()
    cols = np.broadcast_to(le[:, None, :], (le.shape[0], k, k)).ravel()
    ok = (rows >= 0) & (cols >= 0)
    ukeys, inv = np.unique(cols[ok] * n + rows[ok], return_inverse=True)
    scatter = np.full(rows.size, -1, dtype=np.int64)
    scatter[ok] = inv
    counts = np.bincount(ukeys // n, minlength=n)
    return np.concatenate([[0], np.cumsum(counts)]), ukeys % n, scatter.reshape(le.shape[0], k, k), ukeys


@pytest.mark.parametrize("mixed", [False, True])
def test_fixed_pattern_kernel_equals_unique_keys(distorted, mixed):
    """Issue 11: the compiled CSC pattern and scatter map of FixedPattern equal the unique sorted
    keys of every element entry, on a distorted mesh with eliminated DOFs and a permuted order."""
    x, t = distorted[1], distorted[2]
    nn = x.shape[0]
    edofs = assembly.element_dofs(t, nn, mixed)
    ndofs = (3 if mixed else 2) * nn
    rng = np.random.default_rng(4)
    free = np.setdiff1d(np.arange(ndofs), rng.choice(ndofs, ndofs // 7, replace=False))
    order = rng.permutation(free)
    pat = assembly.FixedPattern(edofs, order, ndofs)
    indptr, indices, scatter, keys = _pattern_by_unique_keys(edofs, order, ndofs)
    assert np.array_equal(pat.indptr, indptr) and np.array_equal(pat.indices, indices)
    assert np.array_equal(pat.scatter, scatter) and np.array_equal(pat.keys, keys)
    assert pat.nnz == keys.size and (pat.scatter < 0).any()


def test_implicit_heat_on_kept_factors_equals_fresh_factorizations():
    """From its second step the kernels path solves the first heat Newton system by GMRES on the
    factors of an earlier step (thermal.KRYLOV_RTOL): over steps on a moving mesh with a
    T-dependent source, the temperatures equal those of a factorization at every step to far
    below the heat tolerance (GMRES stops at 1e-8 of the residual, the Newton test is 1e-10 here),
    and one factorization served all the steps."""
    points, tri, prob = _compression(nx=6, thermal=True)
    s0 = State.initial(points, tri.shape[0], 293.0)
    dV0 = prob.reference_volumes(s0)
    r0 = np.random.default_rng(4).uniform(0, 1e6, tri.shape[0])

    def src(Te):
        return r0 * (1 - 1e-3 * (Te - 293.0)), -1e-3 * r0

    kept = ImplicitHeat(prob, s0, dV0, tol=1e-10)
    T_kept = T_fresh = s0.T
    for k in range(1, 6):
        x = points * (1 + 0.002 * k)            # the mesh moves from step to step
        T_kept, _ = kept.solve(T_kept, x, 1e-4, src)
        fresh = ImplicitHeat(prob, s0, dV0, tol=1e-10)   # no factors to keep: a factorization
        T_fresh, _ = fresh.solve(T_fresh, x, 1e-4, src)
        assert fresh.krylov_iterations == 0
    assert kept.factorizations == 1 and kept.krylov_iterations >= 4
    rise = T_fresh.max() - 293.0
    assert rise > 1.0
    assert np.max(np.abs(T_kept - T_fresh)) <= 1e-9 * rise
