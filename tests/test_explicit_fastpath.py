"""The compiled explicit step equals the numpy oracle (issue 3, item 5 "hot path"; issue 10).

1. :class:`pfem_skfem.material.ReturnMappingWorkspace` (the explicit scheme's entry to the
   compiled radial return) equals the numpy oracle ``tests/material_oracle.py`` on random
   finite-strain increments (elastic and plastic points, rate dependent or not, hot and molten
   points, mixed and irreducible stress).
2. The fused kernels of :mod:`pfem_skfem.integrators.explicit_kernels` plus the workspace equal the numpy path
   (kinematics kernels, the oracle return mapping, mixed stress, internal force, F_vol,
   forward-Euler heat; the kinematics kernels themselves are checked against the scikit-fem forms
   in tests/test_kinematics.py) on a distorted mesh.
3. ``assembly="kernels"`` and ``assembly="forms"`` explicit runs of an elastoplastic compression
   agree after 200 steps (both run the compiled return mapping; what differs is the fused
   kinematics, stress and force kernels against the scikit-fem forms).

Tolerance. The kernels evaluate every transcendental with the oracle's own numpy ufuncs on the
same arguments and repeat its operation order, so in practice the results are bit-for-bit equal
(measured: 0 difference). What the tests demand is less: the Newton stops at |R| ≤ 1e-12 ‖s_tr‖,
so an ulp-level difference of a ``pow``/``log`` (another numpy build, SIMD versus scalar loop) may
move the stop by one iteration and Δγ by ≈ 1e-12 ‖s_tr‖/|R'|, i.e. stresses by ~1e-12 relative;
RTOL = 1e-11 of the largest entry leaves a margin of ten. After 200 explicit steps such
differences are amplified by the dynamics; 1e-10 relative is asked there.
"""

import numpy as np
import pytest

from pfem_skfem.integrators import explicit
from pfem_skfem.fem import kinematics
from pfem_skfem.integrators import explicit_kernels
from pfem_skfem.pfem import clouds as meshes
import material_oracle as oracle
from conftest import distorted_points
from material_oracle import random_points as _random_points
from pfem_skfem.material import (AISI_4340, SIGMA_IRREDUCIBLE, SIGMA_MIXED, SIGMA_NONE, MaterialState,
                                 ReturnMappingWorkspace, mixed_cauchy, return_mapping,
                                 trial_inputs_from_f)
from pfem_skfem.fem import volumetric_load
from pfem_skfem.fem import Dirichlet, Problem, State
from pfem_skfem.integrators import ExplicitHeat

RTOL = 1e-11


def _close(a, b, rtol=RTOL):
    oracle.close(a, b, rtol)


def _workspace_run(f, state, T, dt, material, pressure=None, **kw):
    """The explicit scheme's use of the workspace (stage A from f), outputs in a dict."""
    n = len(state)
    ws = ReturnMappingWorkspace(n, material, **kw)
    T = np.ascontiguousarray(np.broadcast_to(np.asarray(T, dtype=float), (n,)))
    assert trial_inputs_from_f(f, state.eps_p, state.J, T, ws.prm, ws.det, ws.J, ws.theta, ws.eps0) == 0
    ws.f4[:] = f.reshape(n, 4)
    out = {k: np.empty((n, 4)) for k in ("be", "s", "sigma")}
    out.update({k: np.empty(n) for k in ("eps", "rate", "heat", "share")})
    mode = SIGMA_IRREDUCIBLE if pressure is None else SIGMA_MIXED
    p_bar = np.zeros(n) if pressure is None else pressure
    failed = ws.run(state.be_bar, state.eps_p, dt, mode, p_bar, np.zeros(n), out["be"], out["eps"],
                    out["s"], out["sigma"], out["rate"], out["heat"], out["share"])
    return ws, out, failed


@pytest.mark.parametrize("rate_dependent", [True, False])
@pytest.mark.parametrize("dt", [1e-9, 1e-6])
@pytest.mark.parametrize("mixed", [False, True])
def test_workspace_equals_oracle(rate_dependent, dt, mixed):
    f, state, T = _random_points(3000, seed=int(rate_dependent) + 2 * int(mixed) + int(dt * 1e9))
    ref = oracle.return_mapping(f, state, T, dt, AISI_4340, rate_dependent=rate_dependent)
    p = np.random.default_rng(5).uniform(-500.0, 300.0, len(state)) if mixed else None
    ws, out, failed = _workspace_run(f, state, T, dt, AISI_4340, p, rate_dependent=rate_dependent)
    assert failed == 0
    assert 0.2 < ref.plastic.mean() < 0.95                    # both kinds of points are exercised
    np.testing.assert_array_equal(ws.plastic, ref.plastic)
    _close(out["be"], ref.state.be_bar)
    _close(out["eps"], ref.state.eps_p)
    _close(ws.J, ref.state.J)
    _close(out["s"], ref.dev_kirchhoff)
    _close(out["sigma"], mixed_cauchy(ref, p) if mixed else ref.cauchy)
    _close(out["rate"], ref.eps_p_rate)
    _close(out["heat"], ref.heat_source)
    _close(ws.plastic_power, ref.plastic_power)
    _close(ws.delta_gamma[ref.plastic], ref.delta_gamma[ref.plastic])
    _close(ws.flow_stress, ref.flow_stress)
    assert ws.n_plastic == ref.plastic.sum() and 0 < ws.sweeps < ws.max_iter


def test_return_mapping_reports_failures_like_the_oracle():
    f, state, T = _random_points(200, seed=3)
    for rm in (oracle.return_mapping, return_mapping):
        with pytest.raises(RuntimeError, match="did not converge"):
            rm(f, state, T, 1e-9, AISI_4340, max_iter=2)
    ws, _, failed = _workspace_run(f, state, T, 1e-9, AISI_4340, max_iter=2)
    assert 0 < failed <= ws.n_plastic and ws.sweeps == 2
    f_bad = f.copy()
    f_bad[7] = [[1.0, 0.0], [0.0, -1.0]]
    with pytest.raises(ValueError, match=r"det\(f\) must be > 0 .* at points \[7\]"):
        return_mapping(f_bad, state, T, 1e-9, AISI_4340)
    for bad_T in (-1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="T must be"):
            return_mapping(f, state, np.full(200, bad_T), 1e-9, AISI_4340)


def test_first_yield_converges_at_a_virgin_point():
    """A virgin point yielding by 0.25 MPa at an explicit step: the root lies at ēᵖ ≈ 4e-13 <
    EPS_P_TINY, where the slope of εⁿ is nearly infinite and plain safeguarded Newton creeps (the
    bracket shrank ~5 % per iteration and 100 iterations did not suffice). The bisection after an
    iteration that does not halve |R| converges it; kernel and oracle agree to round-off and
    the stress is on the yield surface."""
    f = np.array([[[1.000003402001514, -1.509044017211636e-05],
                   [3.278675116100138e-05, 0.9999878288348256]]])
    state = MaterialState([[1.0041015811147294, 0.9942856230679646, 0.002969532356284902,
                            1.0016477625752183]], [0.0], [0.9975334372215013])
    args = (f, state, 293.0175461571261, 1.1826706268997233e-09, AISI_4340)
    ref = oracle.return_mapping(*args, max_iter=40)
    got = return_mapping(*args, max_iter=40)
    _close(got.cauchy, ref.cauchy)
    assert got.plastic[0] and 0.0 < got.state.eps_p[0] < 1e-11
    s = got.dev_kirchhoff[0]
    norm = np.sqrt(s[0] ** 2 + s[1] ** 2 + s[3] ** 2 + 2 * s[2] ** 2)
    assert norm == pytest.approx(np.sqrt(2 / 3) * got.flow_stress[0], rel=1e-10)


# ------------------------------------------------------------------------- fused step kernels
@pytest.fixture(scope="module")
def distorted_step():
    """A distorted mesh, a finite non-affine step x_n → x_{n+1}, pre-strained hot states."""
    X, t = distorted_points(10, 6, 0.06, seed=11)
    x_n = X + np.column_stack([0.05 * X[:, 1] ** 2, -0.03 * X[:, 0] * X[:, 1]])
    x_new = x_n + np.column_stack([0.004 * np.sin(2.0 * x_n[:, 1]), -0.006 * x_n[:, 0] * x_n[:, 1]])
    ne, nn = t.shape[0], X.shape[0]
    rng = np.random.default_rng(2)
    _, state, _ = _random_points(ne, seed=9)
    T_nodal = rng.uniform(293.0, 1200.0, nn)
    return X, x_n, x_new, t, state, T_nodal


def _numpy_reference(x_n, x_new, t, state, T_nodal, dt, material, rate_dependent=True):
    grads_n, _ = kinematics.element_gradients(x_n, t)
    f = kinematics.relative_deformation_gradient(grads_n, x_new, t)
    grads, areas = kinematics.element_gradients(x_new, t)
    rm = oracle.return_mapping(f, state, T_nodal[t].mean(axis=1), dt, material,
                               rate_dependent=rate_dependent)
    return grads, areas, rm


def _fast_element_pass(x_n, x_new, t, state, T_nodal, dt, material, dV0, rate_dependent=True):
    ne, nn = t.shape[0], x_n.shape[0]
    ws = ReturnMappingWorkspace(ne, material, rate_dependent=rate_dependent)
    grads, areas = np.empty((ne, 3, 2)), np.empty(ne)
    assert explicit_kernels.explicit_kinematics_pass(x_n, x_new, t, T_nodal, state.eps_p, state.J, ws.prm, grads,
               areas, ws.f4, ws.det, ws.J, ws.theta, ws.eps0, np.empty((0, 3, 2))) == (0, 0)
    out = {k: np.empty((ne, 4)) for k in ("be", "s", "sigma")}
    out.update({k: np.empty(ne) for k in ("eps", "rate", "heat", "share")})
    failed = ws.run(state.be_bar, state.eps_p, dt, SIGMA_NONE, np.zeros(ne), dV0, out["be"], out["eps"],
                    out["s"], out["sigma"], out["rate"], out["heat"], out["share"])
    assert failed == 0
    f_vol = np.empty(nn)
    explicit_kernels.scatter_thirds(out["share"], t, f_vol)
    return grads, areas, ws, out, f_vol


def test_fused_step_kernels_equal_numpy_path(distorted_step):
    X, x_n, x_new, t, state, T_nodal = distorted_step
    mat = AISI_4340
    dt = 2e-9
    nn = X.shape[0]
    grads, areas, rm = _numpy_reference(x_n, x_new, t, state, T_nodal, dt, mat)
    assert 0.1 < rm.plastic.mean() < 0.95
    dV0 = kinematics.element_gradients(X, t)[1] / state.J
    g, a, ws, out, f_vol = _fast_element_pass(x_n, x_new, t, state, T_nodal, dt, mat, dV0)
    _close(g, grads)
    _close(a, areas)
    np.testing.assert_array_equal(ws.plastic, rm.plastic)
    _close(ws.J, rm.state.J)
    _close(out["be"], rm.state.be_bar)
    _close(out["eps"], rm.state.eps_p)
    _close(out["s"], rm.dev_kirchhoff)
    _close(out["rate"], rm.eps_p_rate)
    _close(out["heat"], rm.heat_source)
    _close(f_vol, volumetric_load(dV0, t, rm.state.J, nn))
    # node pass: mixed stress with a nodal pressure, internal force, acceleration, velocity
    rng = np.random.default_rng(4)
    p_nodal = rng.uniform(-400.0, 400.0, nn)
    mass = kinematics.nodal_scalar_load(dV0, t, np.full(t.shape[0], mat.density), nn)
    body = np.array([0.0, -9810.0])
    v_half = rng.normal(size=(nn, 2))
    dirs = np.array([0, 3, 10, 11], dtype=np.int64)
    v_dir = np.array([1.0, -2.0, 0.0, 0.5])
    sigma, f_int = np.empty((t.shape[0], 4)), np.empty((nn, 2))
    a_new, v_new = np.empty((nn, 2)), np.empty((nn, 2))
    explicit_kernels.explicit_node_pass(g, a, t, out["s"], ws.J, p_nodal, True, mass,
                                        np.ascontiguousarray(np.broadcast_to(body, (nn, 2))), v_half, dirs, v_dir,
                                  dt, sigma, f_int, a_new, v_new)
    sigma_ref = mixed_cauchy(rm, p_nodal[t].mean(axis=1))
    f_ref = kinematics.internal_force(grads, areas, t, sigma_ref, nn)
    a_ref = (mass[:, None] * body[None, :] - f_ref) / mass[:, None]
    a_ref.reshape(-1)[dirs] = 0.0
    v_ref = v_half + 0.5 * dt * a_ref
    v_ref.reshape(-1)[dirs] = v_dir
    _close(sigma, sigma_ref)
    _close(f_int, f_ref)
    _close(a_new, a_ref)
    _close(v_new, v_ref)
    # forward-Euler heat on x_{n+1} with the plastic heat of the step
    prob = Problem(t, mat, thermal=True)
    s_new = State.initial(x_new, t.shape[0], 293.0)
    heat = ExplicitHeat(prob, s_new, dV0)
    T_ref = heat.step(T_nodal, grads, areas, rm.heat_source, dt)
    T_new = np.empty(nn)
    explicit_kernels.explicit_heat_update(g, a, t, out["heat"], mat.conductivity, T_nodal, dt, heat.capacity,
                                    np.zeros(0, dtype=np.int64), np.zeros(0), np.empty(nn), np.empty(nn),
                                    T_new)
    _close(T_new, T_ref)


def test_fused_kinematics_pass_reports_inversion(distorted_step):
    X, x_n, x_new, t, state, T_nodal = distorted_step
    ws = ReturnMappingWorkspace(t.shape[0], AISI_4340)
    areas = np.empty(t.shape[0])
    args = (state.eps_p, state.J, ws.prm, np.empty((t.shape[0], 3, 2)), areas, ws.f4, ws.det,
            ws.J, ws.theta, ws.eps0, np.empty((0, 3, 2)))
    flipped = x_new.copy()
    flipped[:, 1] *= -1.0                                     # every element clockwise
    assert explicit_kernels.explicit_kinematics_pass(x_n, flipped, t, T_nodal, *args) == (t.shape[0], 0)
    assert explicit_kernels.explicit_kinematics_pass(x_n, x_new, t, -T_nodal, *args) == (0, t.shape[0])


# ------------------------------------------------------------------------------ explicit runs
def _compression(formulation="mixed", thermal=False, nx=6):
    """tests/test_integrators.py::_compression at 10 m/s with a short ramp (yields within 200 steps),
    optionally irreducible and with heat."""
    points, tri = meshes.rectangle(1.0, 1.0, nx, nx, diagonal="crossed")
    bottom = meshes.edge_nodes(points, "bottom")
    top = meshes.edge_nodes(points, "top")
    left = meshes.edge_nodes(points, "left")
    V, ramp = 1.0e4, 2e-7

    def v_top(t):
        r = np.clip(t / ramp, 0.0, 1.0)
        return -V * r ** 2 * (3 - 2 * r)

    bcs = (Dirichlet(bottom, 1, 0.0), Dirichlet(left, 0, 0.0), Dirichlet(top, 1, v_top))
    prob = Problem(tri, AISI_4340, formulation=formulation, thermal=thermal, rate_dependent=True,
                   dirichlet=bcs)
    return points, tri, prob


@pytest.mark.parametrize("formulation, thermal, lagged",
                         [("mixed", False, False), ("irreducible", True, False), ("mixed", True, True)])
def test_fast_and_numpy_runs_agree(formulation, thermal, lagged):
    points, tri, prob = _compression(formulation, thermal)
    s0 = State.initial(points, tri.shape[0], 293.0)
    h = explicit.stable_time_step(prob, points).used
    if lagged:
        h *= 0.5
    kw = dict(lagged_pressure=lagged, energy_tolerance=1.0 if lagged else 0.05)
    fast_stepper = explicit.ExplicitIntegrator(prob, s0, h, assembly="kernels", **kw)
    ref_stepper = explicit.ExplicitIntegrator(prob, s0, h, assembly="forms", **kw)
    a = b = s0
    for _ in range(200):
        a = fast_stepper.step(a)
        b = ref_stepper.step(b)
    assert np.mean(b.eps_p_rate > 0.0) > 0.5 and b.material.eps_p.max() > 1e-3
    # the lagged-pressure scheme is unstable at any step (test_integrators) and grows the forms'
    # round-off to 3e-10 in 200 steps (measured); the stable cases stay below 4e-11
    rtol = 1e-9 if lagged else 1e-10
    for name in ("x", "u", "v", "p", "T", "stress", "eps_p_rate", "heat_source"):
        _close(getattr(a, name), getattr(b, name), rtol)
    for name in ("be_bar", "eps_p", "J"):
        _close(getattr(a.material, name), getattr(b.material, name), rtol)
    # accelerations are differences of nearly equal internal forces: compare on the force scale
    scale = np.max(np.abs(ref_stepper._f_int_prev) / fast_stepper.mass[:, None])
    assert np.max(np.abs(a.a - b.a)) <= rtol * scale
    assert fast_stepper.w_int == pytest.approx(ref_stepper.w_int, rel=rtol)
    assert fast_stepper.w_ext == pytest.approx(ref_stepper.w_ext, rel=rtol)


def test_pressure_factorization_symmetric_mode_equals_pivoted_lu():
    """The pressure factorization (SymmetricMode, diagonal pivots on the MMD(AᵀA + A) order,
    solved by the compiled substitutions of TriangularSolve) solves Eq. 74 as SuperLU with its
    default COLAMD order and partial pivoting does, to round-off."""
    import scipy.sparse.linalg as spla
    from pfem_skfem.fem.pressure import PressureProjection

    points, tri, prob = _compression("mixed", False)
    points = meshes.distort(points, 0.05, seed=3)
    s0 = State.initial(points, tri.shape[0], 293.0)
    proj = PressureProjection(prob, s0, prob.reference_volumes(s0))
    rng = np.random.default_rng(5)
    J = 1.0 + 1e-3 * rng.standard_normal(tri.shape[0])
    rhs = volumetric_load(proj.dV0, tri, J, points.shape[0])
    ref = spla.splu(proj.matrix).solve(rhs)
    got = proj.solve(J)
    # the matrix is SPD with condition ~1e2-1e3 (mass-like): 1e-12 of the largest entry is ~1e3 ulp
    assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(ref))
    # the compiled substitutions on SuperLU's factors equal SuperLU's own solve to round-off
    assert np.max(np.abs(got - proj.superlu.solve(rhs))) <= 1e-14 * np.max(np.abs(ref))
    assert np.max(np.abs(proj.matrix @ got - rhs)) <= 1e-13 * np.max(np.abs(rhs))


def test_workspace_reused_over_steps_equals_fresh_workspace():
    """A workspace reused over steps (θ*ᵐ, ēᵖⁿ and ln J recomputed only where θ*, ēᵖ, J changed,
    as series about the last pow/log where the change is small) gives the outputs of a fresh
    workspace, which calls pow and log everywhere: the powers to 4 ulp, the outputs to the Newton
    tolerance (1e-12 of ‖s_tr‖: an ulp may move a point's convergence by one sweep)."""
    n = 400
    f, state, T = _random_points(n, seed=21)
    mat, dt = AISI_4340, 1e-8
    reused = None
    rng = np.random.default_rng(3)
    for step in range(4):
        if step:                       # a part of the points heats and yields, the rest does not
            T = T.copy()
            T[rng.choice(n, 60, replace=False)] += 5.0        # past the series radius: pow
            T[rng.choice(n, 100, replace=False)] += 1e-3      # within it: the series
            eps = state.eps_p.copy()
            eps[rng.choice(n, 40, replace=False)] += 1e-3
            eps[rng.choice(n, 100, replace=False)] *= 1.0 + 1e-6
            state = MaterialState(state.be_bar, eps, state.J)
        fresh, out_fresh, _ = _workspace_run(f, state, T, dt, mat)
        if reused is None:
            reused = fresh
            continue
        Tc = np.ascontiguousarray(np.broadcast_to(T, (n,)))
        assert trial_inputs_from_f(f, state.eps_p, state.J, Tc, reused.prm, reused.det, reused.J,
                                   reused.theta, reused.eps0) == 0
        reused.f4[:] = f.reshape(n, 4)
        out = {k: np.empty((n, 4)) for k in ("be", "s", "sigma")}
        out.update({k: np.empty(n) for k in ("eps", "rate", "heat", "share")})
        reused.run(state.be_bar, state.eps_p, dt, SIGMA_IRREDUCIBLE, np.zeros(n), np.zeros(n), out["be"],
                   out["eps"], out["s"], out["sigma"], out["rate"], out["heat"], out["share"])
        for k in ("be", "s", "sigma", "eps", "rate", "heat"):   # (share: SIGMA_NONE only)
            scale = np.max(np.abs(out_fresh[k]))
            np.testing.assert_allclose(out[k], out_fresh[k], rtol=1e-10, atol=1e-12 * scale, err_msg=k)
        ulp4 = 4 * np.finfo(float).eps
        np.testing.assert_allclose(reused._thpow, fresh._thpow, rtol=ulp4, atol=0)
        np.testing.assert_allclose(reused._hpow, fresh._hpow, rtol=ulp4, atol=0)
        np.testing.assert_allclose(reused.logJ, fresh.logJ, rtol=2 * ulp4, atol=np.finfo(float).eps)


def test_kinematics_pass_with_the_last_steps_gradients_is_bit_identical(distorted_step):
    """Issue 11: f from the gradients on x_n kept from the last step (element_gradients of x_n)
    is the f the pass computes from x_n itself, to the bit (the same formula)."""
    X, x_n, x_new, t, state, T_nodal = distorted_step
    out = []
    for grads_n in (np.empty((0, 3, 2)), kinematics.element_gradients(x_n, t)[0]):
        ws = ReturnMappingWorkspace(t.shape[0], AISI_4340)
        grads, areas = np.empty((t.shape[0], 3, 2)), np.empty(t.shape[0])
        assert explicit_kernels.explicit_kinematics_pass(
            x_n, x_new, t, T_nodal, state.eps_p, state.J, ws.prm, grads, areas, ws.f4, ws.det,
            ws.J, ws.theta, ws.eps0, grads_n) == (0, 0)
        out.append((ws.f4.copy(), ws.J.copy(), grads, areas))
    for a, b in zip(*out):
        assert np.array_equal(a, b)
    assert not np.allclose(out[0][0], np.tile([1.0, 0.0, 0.0, 1.0], (t.shape[0], 1)))   # f ≠ 1
