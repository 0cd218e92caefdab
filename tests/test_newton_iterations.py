"""validation/decisions/newton_iterations.py: the breakdown of per-step Newton records into where
the iterations go, on records whose answers are known by construction (no cut is run)."""

import numpy as np
import pytest
from conftest import validation_script


def _it(r_u, gamma=1.0, reused=False, krylov=0):
    """One iteration of ``ImplicitIntegrator.trace``'s history with scaled residual ``r_u``."""
    return {"R_u": r_u, "scale_u": 1.0, "R_p": 0.0, "scale_p": 1.0, "gamma": gamma, "reused": reused,
            "krylov": krylov, "corr_u": 0.0, "corr_p": 0.0}


def _record(history, uzawa, mesh_step, active_start=(1,), active_end=(1,), factorizations=None):
    return {"step": 1, "h": 1e-8, "mesh_step": mesh_step, "full_newton": False,
            "start_norms": {"R_u": 1.0, "scale_u": 1.0}, "start_active": np.array(active_start),
            "history": history, "active": [np.array(active_end)] * len(history), "increment": [],
            "uzawa": uzawa, "restart_norms": [], "converged": True, "iterations": len(history),
            "evaluations": len(history) + 1,
            "factorizations": len(history) if factorizations is None else factorizations}


def test_breakdown_splits_the_iterations_by_solve_remesh_and_contact_set():
    ni = validation_script("newton_iterations")
    # step A, first on its mesh: quadratic from r0 = 1 (1e-1, 1e-2, 1e-4 passes 1e-4 at the 3rd),
    # one more iteration for the correction test, then a Uzawa update and a 2-iteration solve
    a = _record([_it(1e-1), _it(1e-2), _it(1e-4), _it(1e-8), _it(1e-3), _it(1e-6)],
                uzawa=[(4, 1e-4), (6, 1e-6)], mesh_step=0, active_end=(1, 2))
    # step B: two iterations, the second on a reused factorization with a line-search cut
    b = _record([_it(1e-2), _it(1e-5, gamma=0.5, reused=True)], uzawa=[(2, 1e-6)], mesh_step=1,
                factorizations=1)
    out = ni.breakdown([a, b], tol=1e-4)
    assert out["steps"] == 2 and out["iterations_per_step"] == 4.0
    assert out["first_solve"] == 3.0 and out["after_uzawa"] == 1.0       # (4 + 2) / 2, (2 + 0) / 2
    assert out["uzawa_updates_per_step"] == 0.5 and out["uzawa_histogram"] == {0: 1, 1: 1}
    assert out["iterations_after_each_update"] == 2.0
    # solves: A's first (residual test at its 3rd iteration, 1 more), A's second (2, 0), B's (2, 0)
    assert out["solves_per_step"] == 1.5
    assert out["to_residual_test"] == pytest.approx(7 / 3) and out["added_by_correction_test"] == pytest.approx(1 / 3)
    assert out["fresh_mesh_iterations"] == 6.0 and out["other_iterations"] == 2.0
    assert out["contact_set_changed_steps"] == 1 and out["contact_set_changed_iterations"] == 6.0
    # ratios of the first solve over full steps: A 0.1, 0.1, 0.01, 1e-4; B 0.01 (its 2nd has γ < 1)
    assert out["ratio_median"][1] == pytest.approx(np.median([0.1, 0.01]))
    assert out["ratio_median"][2] == pytest.approx(0.1) and out["ratio_median"][4] == pytest.approx(1e-4)
    # A's orders: log(0.01)/log(0.1) = 2 at k = 3 and log(1e-4)/log(0.01) = 2 at k = 4 (k = 2: 1)
    assert out["order_median"] == pytest.approx(2.0)
    assert out["line_search_cut_fraction"] == pytest.approx(1 / 8)
    assert out["reused_fraction"] == pytest.approx(1 / 8)
    assert out["factorizations_per_step"] == 3.5
