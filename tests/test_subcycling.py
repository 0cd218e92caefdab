"""Subcycled (multi-time-step) explicit integration, issue 28 (:mod:`pfem_skfem.integrators.subcycling`):
against the single-step scheme on refined patches, its invariants (momentum, the patch test, the
energy balance), and the single-class limit. Elastic steel, the nodal-pressure element."""

import numpy as np
import pytest
from conftest import grid_mesh

from pfem_skfem.fem import Dirichlet, Problem, State
from pfem_skfem.integrators import ExplicitIntegrator, stable_time_step
from pfem_skfem.integrators.subcycling import (ElementClasses, SubcycledExplicitIntegrator,
                                               element_classes)
from pfem_skfem.material import AISI_4340

ELASTIC = AISI_4340.replace(A=1e9, B=0.0, C=0.0)
C_D = np.sqrt((ELASTIC.kappa + 4 * ELASTIC.mu / 3) / ELASTIC.density)   # mm/s


_mesh = grid_mesh


DX = 0.25   # mm, the coarse spacing


def _strip():
    """10 × 0.5 mm strip, spacing 0.25 mm with a patch 4× finer in x on [2, 3] mm."""
    xs = np.concatenate([np.arange(0, 2.0, DX), np.arange(2.0, 3.0, DX / 4), np.arange(3.0, 10.0 + 1e-9, DX)])
    return _mesh(xs, np.array([0.0, 0.25, 0.5]))


def _strip_problem(pts, tri, v0=100.0):
    left = np.flatnonzero(pts[:, 0] < 1e-9)
    rollers = np.flatnonzero((pts[:, 1] < 1e-9) | (pts[:, 1] > 0.5 - 1e-9))
    return Problem(tri, ELASTIC, formulation="nodal_pressure", thermal=False, rate_dependent=False,
                   dirichlet=(Dirichlet(left, 0, velocity=v0), Dirichlet(rollers, 1, velocity=0.0)))


def _imbalance(stepper, s):
    """(ΔKE + W_int − W_ext, energy scale) at state ``s`` (mJ)."""
    stepper.balance.check(s, stepper.kinetic_energy(s.v), np.zeros_like(s.x), judge=False)
    return stepper.balance.last[1], stepper.balance.last[2]


def _arrival(states, node, v):
    """Time (s) the velocity of ``node`` first exceeds ``v`` (linear interpolation)."""
    t = np.array([s.t for s in states])
    y = np.array([s.v[node, 0] for s in states])
    k = np.argmax(y > v)
    return t[k - 1] + (v - y[k - 1]) * (t[k] - t[k - 1]) / (y[k] - y[k - 1])


def _strip_runs():
    pts, tri = _strip()
    prob = _strip_problem(pts, tri)
    s0 = State.initial(pts, tri.shape[0], 293.0)
    h = stable_time_step(prob, pts).used
    single, sub = ExplicitIntegrator(prob, s0, h), SubcycledExplicitIntegrator(prob, s0, h)
    T = 7.0 / C_D                    # the front at x = 7 mm of 10, past the patch
    return pts, tri, prob, s0, h, single, single.advance(s0, T), sub, sub.advance(s0, T)


def test_strip_wave_arrival_and_energy_match_the_single_step():
    """The front crosses the refined patch (classes 0 and 1 here) and arrives at x = 6 mm at the
    single-step time to 5 % of one coarse element's transit time DX/c_d (measured 1.6 %): the
    front spreads over ~2 elements in both schemes, and a class-1 element integrated at twice
    the step changes its dispersion by O((ωΔt)²) of that spread. The work of the imposed
    velocity (a time integral of the same front stress) and the kinetic energy agree to 1 %
    (measured 6e-4 and 1e-3); each run's energy balance closes to 1 % at the end (measured
    6e-5 in both; the class-1 work is booked by its own step's trapezoid)."""
    pts, tri, prob, s0, h, a, sa, b, sb = _strip_runs()
    assert b.classes.counts() == [72, 136] and b.top == 1
    probe = np.flatnonzero((np.abs(pts[:, 1]) < 1e-12) & (np.abs(pts[:, 0] - 6.0) < 1e-9))[0]
    ta, tb = _arrival(sa, probe, 50.0), _arrival(sb, probe, 50.0)
    assert abs(tb - ta) < 0.05 * DX / C_D
    assert ta == pytest.approx(6.0 / C_D, rel=0.05)
    assert b.balance.w_ext == pytest.approx(a.balance.w_ext, rel=1e-2)
    assert b.kinetic_energy(sb[-1].v) == pytest.approx(a.kinetic_energy(sa[-1].v), rel=1e-2)
    for stepper, s in ((a, sa[-1]), (b, sb[-1])):
        imbalance, scale = _imbalance(stepper, s)
        assert abs(imbalance) < 1e-2 * scale
    # fewer element updates: 72 every step, 136 every other step
    assert b.element_updates == pytest.approx(b.element_updates_single * (72 + 136 / 2) / 208, rel=1e-12)
    assert b.classes.speedup() == pytest.approx(208 / (72 + 136 / 2), rel=1e-12)


def test_one_class_is_the_single_step_scheme_to_round_off():
    """All elements in class 0: the leapfrog with kicks is the velocity Verlet of
    ExplicitIntegrator in another order of operations. Positions to 1e-13 mm (round-off of
    coordinates up to 10 mm over 1000 steps, measured 1.5e-14); the stress to the round-off of
    positions amplified by E/h (2e5 MPa / 0.0625 mm × 1e-13 mm = 3e-7 MPa; measured 2e-8)."""
    pts, tri = _strip()
    prob = _strip_problem(pts, tri)
    s0 = State.initial(pts, tri.shape[0], 293.0)
    h = stable_time_step(prob, pts).used
    one = ElementClasses(np.zeros(tri.shape[0], dtype=np.int64), np.zeros(pts.shape[0], dtype=np.int64),
                         np.ones(tri.shape[0]))
    T = 7.0 / C_D
    sa = ExplicitIntegrator(prob, s0, h).advance(s0, T)[-1]
    sb = SubcycledExplicitIntegrator(prob, s0, h, classes=one).advance(s0, T)[-1]
    assert sb.t == sa.t and sb.step == sa.step
    np.testing.assert_allclose(sb.x, sa.x, rtol=0, atol=1e-13)
    np.testing.assert_allclose(sb.stress, sa.stress, rtol=0, atol=3e-7)
    np.testing.assert_allclose(sb.p, sa.p, rtol=0, atol=3e-7)


def _block(n_coarse=6, refine=4):
    """1 × 1 mm block, spacing 1/6 mm, with the corner [0, 1/3]² refined 4× (a tip-like patch)."""
    c = 1.0 / n_coarse
    xs = np.unique(np.concatenate([np.arange(0, 2 * c, c / refine), np.arange(2 * c, 1 + 1e-9, c)]))
    pts, tri = _mesh(xs, xs)
    keep = ~((pts[:, 0] > 2 * c + 1e-9) & (pts[:, 1] > 2 * c + 1e-9) & False)
    return pts[keep], tri


def test_free_block_momentum_is_exact_and_a_linear_field_stays_linear():
    """A free block (no supports) with the velocity field v = v₀ + L x (translation, rotation and
    stretch, stress-free at t = 0). Every element's impulse sums to zero over its nodes, so the
    momentum Σ m v stays m v₀ and the centre of mass moves at v₀ — checked on the positions too,
    Σ m x(t) = Σ m x₀ + t Σ m v₀ — to round-off (1e-12 relative, over 100 macro steps). The
    homogeneous deformation has a uniform stress, whose forces cancel at interior nodes; with
    subcycling a node between classes leaves the homogeneous field by O(Δt² f/m) within a slow
    step (module docstring): the displacements equal the single-step ones to 1e-3 of their scale
    (the geometric order of that departure, C²hε over displacements ~ L ε: measured 5e-5); the
    stress only to the bound C² σ_max of that estimate (C = 0.8): measured 13 % of the largest
    stress at the class interface — the price of the impulse scheme, reported, not hidden."""
    pts, tri = _block()
    prob = Problem(tri, ELASTIC, formulation="nodal_pressure", thermal=False, rate_dependent=False)
    L = np.array([[20.0, 5.0], [-3.0, -8.0]])           # 1/s
    v = np.array([300.0, -100.0])[None, :] + pts @ L.T   # mm/s
    s0 = State.initial(pts, tri.shape[0], 293.0, v)
    h = stable_time_step(prob, pts).used
    b = SubcycledExplicitIntegrator(prob, s0, h)
    assert b.top >= 1 and len(b.classes.counts()) >= 2
    s = b.advance(s0, 100 * b.step_size)[-1]
    m = b.mass[:, None]
    p0 = (m * s0.v).sum(axis=0)
    np.testing.assert_allclose((m * s.v).sum(axis=0), p0, rtol=1e-12)
    np.testing.assert_allclose((m * s.x).sum(axis=0), (m * pts).sum(axis=0) + s.t * p0, rtol=1e-12)
    # the patch test against the single-step run of the same motion
    a = ExplicitIntegrator(prob, s0, h)
    sa = a.advance(s0, s.t)[-1]
    scale_u, scale_s = np.abs(sa.u).max(), np.abs(sa.stress).max()
    np.testing.assert_allclose(s.u, sa.u, rtol=0, atol=1e-3 * scale_u)
    np.testing.assert_allclose(s.stress, sa.stress, rtol=0, atol=0.8 ** 2 * scale_s)


def test_the_scene_refuses_subcycling_where_it_does_not_apply_and_warns_where_it_does():
    """Subcycling needs the element without a global pressure solve and the explicit scheme: the
    mixed element or the implicit scheme with it are refused naming the key; where it runs, the
    scene warns that it is experimental."""
    from pfem_skfem.cutting import demo_scene_path, load_scene
    from pfem_skfem.cutting.scene import SceneError, scene_warnings

    demo = load_scene(demo_scene_path())
    with pytest.raises(SceneError, match=r"\[explicit\] subcycling = true runs with \[scheme\] "
                                         r"formulation = 'nodal_pressure' only"):
        demo.replace(scheme={"name": "explicit"}, explicit={"subcycling": True})
    with pytest.raises(SceneError, match=r"subcycling = true applies to the explicit scheme only"):
        demo.replace(scheme={"name": "implicit"}, explicit={"subcycling": True})
    ok = demo.replace(scheme={"name": "explicit", "formulation": "nodal_pressure"},
                      explicit={"subcycling": True})
    assert any("subcycling = true is experimental" in w for w in scene_warnings(ok))
    assert not any("subcycling" in w for w in scene_warnings(demo))
