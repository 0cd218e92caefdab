"""Variable mass scaling to a target step (issue 28 item 2, :mod:`pfem_skfem.integrators.mass_scaling`):
the factors do what they say (the element bound of the scaled mesh is k times the unscaled one,
elements already above the target untouched), the step grows by at most k and stays a stability
limit, the weight stays physical, momentum is the scaled mass's, and k = 1 is the unscaled scheme
bit for bit. Elastic steel strip with a patch 4× finer in x, mixed and nodal-pressure elements."""

import numpy as np
import pytest
from conftest import grid_mesh

from pfem_skfem.fem import Dirichlet, Problem, State, lumped_mass
from pfem_skfem.integrators import ExplicitIntegrator, NumericalFailure, stable_time_step
from pfem_skfem.integrators.mass_scaling import added_mass_report, target_step_factors
from pfem_skfem.integrators.stable_step import element_max_frequency
from pfem_skfem.material import AISI_4340

ELASTIC = AISI_4340.replace(A=1e9, B=0.0, C=0.0)
DX = 0.25


def _strip():
    """10 × 0.5 mm strip, spacing 0.25 mm with a patch 4× finer in x on [2, 3] mm."""
    xs = np.concatenate([np.arange(0, 2.0, DX), np.arange(2.0, 3.0, DX / 4), np.arange(3.0, 10.0 + 1e-9, DX)])
    return grid_mesh(xs, np.array([0.0, 0.25, 0.5]))


def _problem(pts, tri, formulation="mixed", v0=100.0, body_force=(0.0, 0.0)):
    left = np.flatnonzero(pts[:, 0] < 1e-9)
    rollers = np.flatnonzero((pts[:, 1] < 1e-9) | (pts[:, 1] > 0.5 - 1e-9))
    return Problem(tri, ELASTIC, formulation=formulation, thermal=False, rate_dependent=False,
                   body_force=np.array(body_force),
                   dirichlet=(Dirichlet(left, 0, velocity=v0), Dirichlet(rollers, 1, velocity=0.0)))


def test_factors_lift_the_element_bound_by_k_and_leave_large_elements_alone():
    pts, tri = _strip()
    prob = _problem(pts, tri)
    mat = ELASTIC
    dt_e = 0.8 * 2.0 / element_max_frequency(pts, tri, mat.lame_lambda, mat.mu, mat.density)
    for k in (1.0, 2.0, 4.0):
        f = target_step_factors(prob, pts, k)
        scaled = dt_e * np.sqrt(f)
        # every element reaches the target k·min Δt_e; none is pushed past it but those above it
        assert scaled.min() == pytest.approx(k * dt_e.min(), rel=1e-12)
        assert np.all(scaled >= k * dt_e.min() * (1 - 1e-12))
        assert np.all(f[dt_e >= k * dt_e.min()] == 1.0)
        cx = pts[tri][:, :, 0].mean(axis=1)
        fine = (cx > 2.0) & (cx < 3.0)
        if k == 2.0:
            # the patch elements (4x finer in x, their bound ~3x below the coarse ones') are the
            # scaled ones at k = 2; the coarse mesh keeps f = 1
            assert np.all(f[~fine] == 1.0) and np.all(f[fine] > 1.0)
    assert np.array_equal(target_step_factors(prob, pts, 1.0), np.ones(tri.shape[0]))
    with pytest.raises(ValueError, match="mass_scaling_target_step must be >= 1"):
        target_step_factors(prob, pts, 0.5)


@pytest.mark.parametrize("formulation", ["mixed", "nodal_pressure"])
def test_the_scaled_step_is_a_stability_limit(formulation):
    """With k = 4 the global bound grows by at most k (measured 3.91: the patch sets the
    unscaled step); the scheme runs stable at the scaled step, and the same step without the
    scaling blows up (the energy check stops it). The bound stays a real limit of the scaled
    mesh: twice it blows up too (measured: stable to 1.6×, unstable from 2×, as on the
    unscaled mesh, where the projected pressure's bulk stiffness is below the bound's)."""
    pts, tri = _strip()
    prob = _problem(pts, tri, formulation)
    s0 = State.initial(pts, tri.shape[0], 293.0)
    plain = stable_time_step(prob, pts)
    f = target_step_factors(prob, pts, 4.0)
    scaled = stable_time_step(prob, pts, mass_scaling=f)
    assert 2.0 * plain.global_ < scaled.global_ <= 4.0 * plain.global_ * (1 + 1e-9)
    assert scaled.element == pytest.approx(4.0 * plain.element, rel=1e-12)
    T = 6.0 / np.sqrt((ELASTIC.kappa + 4 * ELASTIC.mu / 3) / ELASTIC.density)
    states = ExplicitIntegrator(prob, s0, scaled.used, mass_scaling=f).advance(s0, T)
    assert np.all(np.isfinite(states[-1].v)) and np.abs(states[-1].v).max() < 10 * 100.0
    with pytest.raises(NumericalFailure):
        ExplicitIntegrator(prob, s0, scaled.used).advance(s0, T)
    with pytest.raises(NumericalFailure):
        ExplicitIntegrator(prob, s0, 2.0 * scaled.global_ / 0.8, mass_scaling=f).advance(s0, T)


def test_k_one_is_the_unscaled_scheme_bit_for_bit_and_the_weight_stays_physical():
    pts, tri = _strip()
    g = (0.0, -9.81e3)                  # mm/s²
    prob = _problem(pts, tri, v0=0.0, body_force=g)
    s0 = State.initial(pts, tri.shape[0], 293.0)
    h = stable_time_step(prob, pts).used
    a = ExplicitIntegrator(prob, s0, h)
    b = ExplicitIntegrator(prob, s0, h, mass_scaling=np.ones(tri.shape[0]))
    sa, sb = a.advance(s0, 50 * h)[-1], b.advance(s0, 50 * h)[-1]
    for name in ("x", "v", "a", "p", "stress"):
        assert np.array_equal(getattr(sa, name), getattr(sb, name)), name
    # per-element factors: the lumped mass is the scaled one, the weight Σ M_L b_scaled the physical
    f = target_step_factors(prob, pts, 4.0)
    c = ExplicitIntegrator(prob, s0, h, mass_scaling=f)
    dV0 = prob.reference_volumes(s0)
    m_phys = lumped_mass(dV0, tri, ELASTIC.density, pts.shape[0])
    assert c.mass.sum() == pytest.approx(float((ELASTIC.density * f * dV0).sum()), rel=1e-12)
    # what the guards read: the mass added per node, (f_e − 1) ρ dV₀ over the body; none unscaled
    assert c.added_mass.sum() == pytest.approx(float(((f - 1.0) * ELASTIC.density * dV0).sum()), rel=1e-12)
    assert not a.added_mass.any()
    weight = (c.mass[:, None] * c._b_scaled).sum(axis=0)
    assert weight == pytest.approx(m_phys.sum() * np.array(g), rel=1e-12, abs=1e-30)
    with pytest.raises(ValueError, match="mass_scaling must be >= 1"):
        ExplicitIntegrator(prob, s0, h, mass_scaling=np.full(tri.shape[0], 0.5))
    with pytest.raises(ValueError, match="one per element"):
        ExplicitIntegrator(prob, s0, h, mass_scaling=np.ones(3))


def test_free_body_conserves_the_scaled_momentum():
    """No supports, no body force, an initial velocity field: Σ M_L v (the scaled mass's
    momentum, the quantity central differences conserve with any lumped mass) stays to round-off."""
    pts, tri = _strip()
    prob = Problem(tri, ELASTIC, formulation="mixed", thermal=False, rate_dependent=False)
    s0 = State.initial(pts, tri.shape[0], 293.0)
    # a rigid spin plus a smooth stretching mode (white noise would put most of the energy in
    # the mesh's highest modes, where the trapezoidal work of the energy check is inexact)
    xc = pts - pts.mean(axis=0)
    s0.v[:, 0] = -50.0 * xc[:, 1] + 20.0 * np.sin(np.pi * pts[:, 0] / 10.0)
    s0.v[:, 1] = 50.0 * xc[:, 0] + 10.0
    f = target_step_factors(prob, pts, 4.0)
    st = ExplicitIntegrator(prob, s0, stable_time_step(prob, pts, mass_scaling=f).used, mass_scaling=f)
    p0 = (st.mass[:, None] * s0.v).sum(axis=0)
    s = st.advance(s0, 200 * st.step_size)[-1]
    p1 = (st.mass[:, None] * s.v).sum(axis=0)
    scale = (st.mass[:, None] * np.abs(s0.v)).sum()
    assert np.max(np.abs(p1 - p0)) <= 1e-12 * scale


def test_added_mass_report_says_how_much_and_where():
    pts, tri = _strip()
    prob = _problem(pts, tri)
    s0 = State.initial(pts, tri.shape[0], 293.0)
    dV0 = prob.reference_volumes(s0)
    f = target_step_factors(prob, pts, 2.0)
    rep = added_mass_report(prob, dV0, f, pts, lambda c: (c[:, 0] > 2.0) & (c[:, 0] < 3.0))
    added = float(((f - 1.0) * ELASTIC.density * dV0).sum())
    assert rep["added_mass_t_per_mm"] == pytest.approx(added, rel=1e-12)
    assert rep["added_fraction"] == pytest.approx(added / float((ELASTIC.density * dV0).sum()), rel=1e-12)
    assert rep["added_near_tool_fraction"] == pytest.approx(1.0)      # all of it in the patch
    assert rep["scaled_elements"] == int(np.count_nonzero(f > 1.0)) > 0
    assert rep["max_factor"] == pytest.approx(float(f.max()))


# ----------------------------------------------------------------------------- in a cut


def _cut(travel, **explicit):
    from pfem_skfem.cutting import demo_scene_path, load_scene
    return load_scene(demo_scene_path(), "explicit").replace(
        cut={"travel_mm": travel}, output={"plots": False, "steady_window_mm": None}, explicit=explicit)


def test_a_cut_with_a_target_step_takes_fewer_steps_and_reports_the_added_mass(tmp_path):
    """Demo cut (10 m/s, explicit) over 0.03 mm with k = 4 against k = 1: fewer steps by more than
    2 (the step grows by up to k; the global bound decides), the summary names the added mass, its
    share of the body's and the share of it near the tool (the elements below the target are the
    whole cut layer on the demo's mesh, uniform there, so a tenth of it is near the tip: the
    report says where, it does not assume). A chip-kinetic limit of 1e-12 stops it by name, as it
    stops a uniformly scaled run."""
    import json
    from pfem_skfem.cutting import CuttingRun, RunFailure
    plain = CuttingRun(_cut(0.03), tmp_path / "plain", progress=False).run()
    scaled = CuttingRun(_cut(0.03, mass_scaling_target_step=4.0), tmp_path / "k4", progress=False).run()
    assert plain["status"] == scaled["status"] == "completed"
    assert scaled["steps"] * 2 < plain["steps"]
    var = scaled["inertia"]["variable"]
    assert var["target_step"] == 4.0 and var["force_limit"] == 0.01
    last = var["last_mesh"]
    assert 0.0 < last["added_fraction"] < 15.0 and last["scaled_elements"] > 0
    assert 1.0 < last["max_factor"] <= 16.0 * (1 + 1e-9)
    assert 0.0 < last["added_near_tool_fraction"] < 1.0
    assert "variable" not in plain["inertia"]
    with pytest.raises(RunFailure, match=r"chip inertia.*mass_scaling_target_step = 4"):
        # 0.05 mm: the first chip particles appear near 0.03 mm (test_mass_scaling.py)
        CuttingRun(_cut(0.05, mass_scaling_target_step=4.0, mass_scaling_kinetic_limit=1e-12),
                   tmp_path / "stopped", progress=False).run()
    summary = json.loads((tmp_path / "stopped" / "summary.json").read_text())
    assert summary["status"].startswith("failed: chip inertia")


def test_the_added_inertia_guard_judges_the_mean_force_of_the_added_mass():
    """inertia_guard.added_inertia_ratio on a stub run: Δm = 1e-9 t at two nodes whose velocity
    grew by (1000, 0) mm/s over 1e-6 s: a mean force 2e-9 · 1e9 = 2 N/mm against a tool force of
    (150, 50) N/mm gives q = 2/158.1; the check records it past one depth of cut and stops above
    the limit, by name."""
    from types import SimpleNamespace
    from pfem_skfem.cutting.run import inertia_guard
    from pfem_skfem.cutting.run.checkpoint import Counters
    from pfem_skfem.integrators import NumericalFailure

    n = 4
    v0 = np.zeros((n, 2))
    s = State.initial(np.zeros((n, 2)), 0, 293.0)
    s.t, s.v = 1e-6, v0.copy()
    s.v[:2, 0] = 1000.0
    # the tool force: contact forces whose sums are F_c = 150, F_f = 50 (tool_forces' sign convention)
    from pfem_skfem.contact import tool_forces
    cf = np.zeros((n, 2))
    cf[0] = (-150.0, -50.0)
    Fc, Ff = tool_forces(cf)
    run = SimpleNamespace(added_mass_start=(0.0, v0, np.array([1e-9, 1e-9, 0.0, 0.0])))
    s.contact_force = cf
    q = inertia_guard.added_inertia_ratio(run, s)
    assert q == pytest.approx(2.0 / np.hypot(Fc, Ff), rel=1e-12)
    assert abs(Fc) == pytest.approx(150.0) and abs(Ff) == pytest.approx(50.0)
    # no time on the mesh yet, or another mesh's start: nothing to judge
    assert inertia_guard.added_inertia_ratio(SimpleNamespace(added_mass_start=(1e-6, v0, np.ones(n))), s) == 0.0
    assert inertia_guard.added_inertia_ratio(SimpleNamespace(added_mass_start=None), s) == 0.0


def test_the_added_inertia_guard_stops_a_cut_by_name_past_one_depth_of_cut(tmp_path):
    """Demo cut (depth 0.1 mm) with k = 4 and a force limit of 1e-9: the guard judges q only from
    one depth of cut on, then stops the run by name with the state it judged on disk; the peak it
    recorded is above the limit and was seen at or past 0.1 mm of travel."""
    import json
    from pfem_skfem.cutting import CuttingRun, RunFailure
    out = tmp_path / "stopped"
    with pytest.raises(RunFailure, match=r"added-mass inertia.*mass_scaling_force_limit = 1e-09"):
        CuttingRun(_cut(0.15, mass_scaling_target_step=4.0, mass_scaling_force_limit=1e-9), out,
                   progress=False).run()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"].startswith("failed: added-mass inertia")
    var = summary["inertia"]["variable"]
    assert var["peak_added_inertia_ratio"] > 1e-9 and var["peak_added_inertia_travel_mm"] >= 0.1 - 1e-9
    assert 0.1 - 1e-9 <= summary["travel_mm"] < 0.15
    ck = np.load(out / "checkpoint.npz")
    assert np.all(np.isfinite(ck["x"])) and np.all(np.isfinite(ck["v"]))
