"""Issue 11, implicit fast paths: the previous-increment Newton predictor converges to the same
states as the paper's ū = 0 start (within the Newton tolerance), in fewer iterations."""

import numpy as np
import pytest

from pfem_skfem.fem import Dirichlet, Problem, State, ThermalDirichlet
from pfem_skfem.integrators import implicit
from pfem_skfem.material import AISI_4340
from pfem_skfem.pfem import clouds as meshes


def _compression():
    points, tri = meshes.rectangle(1.0, 1.0, 6, 6, diagonal="crossed")
    bottom, top, left = (meshes.edge_nodes(points, s) for s in ("bottom", "top", "left"))
    bcs = (Dirichlet(bottom, 1, 0.0), Dirichlet(left, 0, 0.0), Dirichlet(top, 1, -2000.0))
    prob = Problem(tri, AISI_4340, formulation="mixed", thermal=True, rate_dependent=True,
                   dirichlet=bcs, thermal_dirichlet=(ThermalDirichlet(bottom, 293.0),))
    return points, tri, prob


def test_previous_increment_predictor_converges_to_the_same_states():
    points, tri, prob = _compression()
    s0 = State.initial(points, tri.shape[0], 293.0)
    h = 2e-6
    runs = {}
    for pred in ("zero", "previous"):
        opts = implicit.NewtonOptions(tol=1e-8, predictor=pred, reuse_factorization=False)
        runs[pred] = list(implicit.evolve(prob, s0, h, 12, options=opts))
    a, b = runs["previous"][-1], runs["zero"][-1]
    assert b.material.eps_p.max() > 1e-3                      # well into plastic flow
    its = {k: [s.newton_iterations for s in v] for k, v in runs.items()}
    # the first step has no previous increment: the same start, the same iterations
    assert its["previous"][0] == its["zero"][0]
    # on this smooth compression the extrapolated start saves iterations
    assert sum(its["previous"]) < sum(its["zero"])
    assert implicit.NewtonOptions().predictor == "zero"       # the default: the paper's start
    # both stop at |correction| ≤ 1e-8 |ū|: the states agree to a few times that
    scale = np.abs(b.u).max()
    assert np.max(np.abs(a.u - b.u)) <= 1e-7 * scale
    assert np.max(np.abs(a.p - b.p)) <= 1e-6 * np.abs(b.p).max()
    np.testing.assert_allclose(a.T, b.T, rtol=1e-8)


def test_predictor_option_validated():
    with pytest.raises(ValueError, match="predictor"):
        implicit.NewtonOptions(predictor="linear")


def test_looser_correction_test_stops_earlier_at_the_same_state():
    """Issue 11: correction_tol = 1e-3 with the residual test kept at 1e-4 saves iterations and
    stays within the residual tolerance of the 1e-4 solution (quadratic convergence: once the
    residual is below 1e-4 of its scale, the next correction is far smaller than the last)."""
    points, tri, prob = _compression()
    s0 = State.initial(points, tri.shape[0], 293.0)
    runs = {}
    for ctol in (None, 1e-3):
        opts = implicit.NewtonOptions(tol=1e-4, correction_tol=ctol, reuse_factorization=False)
        runs[ctol] = list(implicit.evolve(prob, s0, 2e-6, 12, options=opts))
    tight, loose = runs[None][-1], runs[1e-3][-1]
    assert tight.material.eps_p.max() > 1e-3
    its = {k: sum(s.newton_iterations for s in v) for k, v in runs.items()}
    assert its[1e-3] < its[None]
    # each accepted iterate has |R_u| ≤ 1e-4 of the force scale; the displacements then agree to
    # the same relative order (the step's stiffness is well conditioned)
    scale = np.abs(tight.u).max()
    assert np.max(np.abs(loose.u - tight.u)) <= 1e-4 * scale
    assert np.max(np.abs(loose.p - tight.p)) <= 1e-3 * np.abs(tight.p).max()


@pytest.mark.parametrize("bad", [0.0, 1.0, -1e-3])
def test_correction_tolerance_validated(bad):
    with pytest.raises(ValueError, match="correction_tol"):
        implicit.NewtonOptions(correction_tol=bad)
    assert implicit.NewtonOptions(tol=1e-5).correction_tolerance == 1e-5


def test_reused_factorization_reaches_the_same_states_with_fewer_factorizations():
    """Issue 11: the modified-Newton iterations (NewtonOptions.reuse_factorization) stop at the
    same tests, so the states agree to the tolerance, with fewer factorizations."""
    from pfem_skfem.fem import direct_solver

    points, tri, prob = _compression()
    s0 = State.initial(points, tri.shape[0], 293.0)
    counts = {}
    runs = {}
    orig_solve, orig_again = direct_solver.PatternSolver.solve, direct_solver.PatternSolver.solve_again
    for reuse in (False, True):
        n = {"factor": 0, "again": 0}

        mech = 1.5 * points.shape[0]      # the u–p system (the heat system has one DOF a node)

        def solve(self, A, b, n=n):
            n["factor"] += self.pattern.n > mech
            return orig_solve(self, A, b)

        def again(self, b, n=n):
            n["again"] += self.pattern.n > mech
            return orig_again(self, b)
        direct_solver.PatternSolver.solve, direct_solver.PatternSolver.solve_again = solve, again
        try:
            opts = implicit.NewtonOptions(tol=1e-6, reuse_factorization=reuse)
            runs[reuse] = list(implicit.evolve(prob, s0, 2e-6, 12, options=opts))
        finally:
            direct_solver.PatternSolver.solve, direct_solver.PatternSolver.solve_again = orig_solve, orig_again
        counts[reuse] = n
    full, modified = runs[False][-1], runs[True][-1]
    assert full.material.eps_p.max() > 1e-3
    assert counts[False]["again"] == 0
    assert counts[True]["again"] > 0 and counts[True]["factor"] < counts[False]["factor"]
    scale = np.abs(full.u).max()
    assert np.max(np.abs(modified.u - full.u)) <= 1e-5 * scale
    assert np.max(np.abs(modified.p - full.p)) <= 1e-4 * np.abs(full.p).max()


def test_predictor_increment_is_carried_over_a_remesh(tmp_path):
    """Issue 11: right after a remesh the implicit integrator of the new mesh starts Newton from
    the last increment of the old one, transferred per particle: surviving particles keep their
    ū and Δp exactly, inserted ones get the mean of their old element's vertices; the seed is
    refused in the wrong shape."""
    from conftest import coarse_scene
    from pfem_skfem.cutting import CuttingRun
    from pfem_skfem.integrators import CarriedIncrement

    run = CuttingRun(coarse_scene("implicit", travel=0.01), tmp_path / "cut", progress=False)
    remeshes = run.c.remeshes
    before = None
    for _ in range(40):
        run._advance()                   # the step, then (_after_step) the remesh when it is due
        last = run.integrator.carried_increment(run.state)
        before = (run.state.step, {tuple(k): (d, p) for k, d, p in zip(run.x0, last.du, last.dp)},
                  last.h)
        run._after_step()
        if run.c.remeshes > remeshes:
            break
    assert run.c.remeshes > remeshes and before is not None and before[0] == run.state.step
    carried = run.integrator.carried_increment(run.state)
    assert carried is not None and carried.h == before[2]
    h, du, dp = carried.h, carried.du, carried.dp
    assert du.shape == run.state.x.shape and dp.shape == run.state.p.shape
    survived = [i for i, k in enumerate(map(tuple, run.x0)) if k in before[1]]
    assert len(survived) > 0.9 * run.state.x.shape[0]
    for i in survived:
        d_old, p_old = before[1][tuple(run.x0[i])]
        assert np.array_equal(du[i], d_old) and dp[i] == p_old
    assert np.abs(du).max() > 0.0
    with pytest.raises(ValueError, match="du must be"):
        run.integrator.seed_increment(run.state, CarriedIncrement(h, du[:-1], dp))


def test_gmres_on_the_last_factorization_reaches_the_same_states_with_fewer_factorizations():
    """Issue 27 item 2: GMRES preconditioned by the last factorization (NewtonOptions.krylov)
    solves each Newton system to the correction tolerance, so the iteration is Newton's and the
    states agree with full Newton's to the tolerance, while factorizations are saved; the trace
    of each integrator counts what it did."""
    points, tri, prob = _compression()
    s0 = State.initial(points, tri.shape[0], 293.0)
    runs = {}
    for name, kw in (("full", {}), ("krylov", {"krylov": True})):
        opts = implicit.NewtonOptions(tol=1e-6, reuse_factorization=False, **kw)
        integ = implicit.ImplicitIntegrator(prob, s0, options=opts, step_size=2e-6)
        integ.trace = []
        states = list(integ.evolve(s0, 2e-6, 12))
        runs[name] = (states, integ)
    (full, a), (kry, b) = runs["full"], runs["krylov"]
    assert full[-1].material.eps_p.max() > 1e-3
    assert a.krylov_iterations == 0 and b.krylov_iterations > 0
    assert b.factorizations < a.factorizations
    for states, integ in runs.values():
        # one record per Newton attempt; together they are the integrator's own counts
        assert sum(r["iterations"] for r in integ.trace) == sum(s.newton_iterations for s in states)
        assert sum(r["factorizations"] for r in integ.trace) == integ.factorizations
        assert [r["mesh_step"] for r in integ.trace] == list(range(len(states)))
        assert all(r["converged"] for r in integ.trace)
    scale = np.abs(full[-1].u).max()
    assert np.max(np.abs(kry[-1].u - full[-1].u)) <= 1e-5 * scale
    assert np.max(np.abs(kry[-1].p - full[-1].p)) <= 1e-4 * np.abs(full[-1].p).max()
