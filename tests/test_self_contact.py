"""Self-contact of the workpiece boundary (issue 14 item 3): detection, and two bodies pressed together.

Two elastic AISI 4340 blocks, 1 × 0.5 mm each, one above the other, meshed apart (8 and 7 crossed
cells across, so the nodes of the two facing edges do not line up) in one mesh with two boundary
loops; the gap between them is the contact skin, so they touch at t = 0 without force. The lower
block rests on rollers, the upper block's top edge moves down by δ = 1 µm along a C² ramp and then
holds. The exact small-strain solution is homogeneous uniaxial stress in plane strain through both
blocks: the force across the contact is F = E/(1 − ν²) (δ − c)/(2H) · L = 220.3 N per mm for
c = 0, with c the closing of the interface (the penalty's penetration), and the bottom
reaction is the same (force balance). The explicit predictor–corrector keeps every node at the
skin; the implicit penalty lets it in by at most the nodal force over κ.
"""

import numpy as np
import pytest

from pfem_skfem.contact import SelfContact, closest_facing_gap, facing_pairs
from pfem_skfem.fem import Dirichlet, Problem, State
from pfem_skfem.integrators import explicit, implicit, reaction
from pfem_skfem.material import AISI_4340
from pfem_skfem.pfem import clouds as meshes
from pfem_skfem.pfem.boundary import boundary_segments
from test_contact_integration import dsmooth   # the C² ramp of the tool-contact tests

ELASTIC = AISI_4340.replace(A=1e9, B=0.0, C=0.0)
L, H = 1.0, 0.5
H_MIN = 0.01
SKIN = 0.1 * H_MIN
DELTA, T_RAMP, T_END = 1e-3, 4e-6, 5e-6
E_PLANE = ELASTIC.E / (1.0 - ELASTIC.nu ** 2)
F_EXACT = E_PLANE * DELTA / (2 * H) * L


def two_blocks(gap=SKIN):
    p1, t1 = meshes.rectangle(L, H, 8, 4, diagonal="crossed")
    p2, t2 = meshes.rectangle(L, H, 7, 4, diagonal="crossed", origin=(0.0, H + gap))
    pts = np.vstack([p1, p2])
    tri = np.vstack([t1, t2 + len(p1)])          # (nelem, 3), as rectangle gives it
    return pts, tri, len(p1)


def test_facing_pairs_find_the_gap_between_two_bodies_and_nothing_inside_one():
    pts, tri, n1 = two_blocks(gap=0.004)
    seg = boundary_segments(tri.T)
    pairs = facing_pairs(pts, seg, radius=0.01)
    top_of_lower = np.flatnonzero(np.isclose(pts[:n1, 1], H))
    bottom_of_upper = n1 + np.flatnonzero(np.isclose(pts[n1:, 1], H + 0.004))
    # each node of the two facing edges pairs with the other body's edge, and no other node pairs
    assert set(pairs.node) == set(top_of_lower) | set(bottom_of_upper)
    lower = pairs.node < n1
    assert np.all(pairs.a[lower] >= n1) and np.all(pairs.a[~lower] < n1)
    d, node, _ = closest_facing_gap(pts, seg, 0.01)
    assert d == pytest.approx(0.004, rel=1e-9)
    assert closest_facing_gap(pts, seg, 0.0039) is None
    # one body alone has no facing parts: its corners (90°) are not contact
    assert len(facing_pairs(pts[:n1], boundary_segments(tri[: len(tri) - 4 * 7 * 4].T), 0.2)) == 0


def test_a_narrow_slot_in_one_body_is_contact_across_it():
    """A U-shaped body (a slot 0.005 mm wide, 0.3 mm deep): its two inner walls face each other,
    neighbours along the boundary do not."""
    from pfem_skfem.pfem.triangulation import mesh_polygon

    w = 0.005
    poly = np.array([[0, 0], [1, 0], [1, 1], [0.5 + w / 2, 1], [0.5 + w / 2, 0.7], [0.5 - w / 2, 0.7],
                     [0.5 - w / 2, 1], [0, 1]], dtype=float).T
    p, t, seg = mesh_polygon(poly, max_area=0.002)
    pairs = facing_pairs(p.T, seg, radius=0.01)
    xs = p.T[pairs.node, 0]
    assert len(pairs) > 10 and np.all(np.abs(np.abs(xs - 0.5) - w / 2) < 1e-12)
    assert closest_facing_gap(p.T, seg, 0.01)[0] == pytest.approx(w, rel=1e-9)


def _press(scheme, n_implicit=100):
    pts, tri, n1 = two_blocks()
    bottom = meshes.edge_nodes(pts[:n1], "bottom")
    top = n1 + np.flatnonzero(np.isclose(pts[n1:, 1], 2 * H + SKIN))
    left_bottom = bottom[np.argmin(pts[bottom, 0])]
    left_top = top[np.argmin(pts[top, 0])]
    push = lambda t: np.full(top.size, -DELTA * dsmooth(t / T_RAMP) / T_RAMP)  # noqa: E731
    bcs = (Dirichlet(bottom, 1, 0.0), Dirichlet(np.array([left_bottom]), 0, 0.0),
           Dirichlet(top, 1, push), Dirichlet(np.array([left_top]), 0, 0.0))
    prob = Problem(tri, ELASTIC, formulation="mixed", thermal=False, rate_dependent=False, dirichlet=bcs)
    contact = SelfContact(None, boundary_segments(tri.T), H_MIN, kappa=100.0 * ELASTIC.E * H_MIN, refresh_every=1)
    s0 = State.initial(pts, prob.nelem, 293.0)
    if scheme == "explicit":
        h = explicit.stable_time_step(prob, pts).used
        n = int(np.ceil(T_END / h))
        states = explicit.evolve(prob, s0, T_END / n, n, contact=contact)
    else:
        states = implicit.evolve(prob, s0, T_END / n_implicit, n_implicit, contact=contact)
    worst_gap = np.inf
    for s in states:
        if contact.active_pairs:
            x = s.x
            pairs = facing_pairs(x, boundary_segments(tri.T), 2 * H_MIN)
            from pfem_skfem.contact.self_contact import _distance
            d, xi, g, _ = _distance(x, pairs.node, pairs.a, pairs.b, clip=False)
            on = (xi >= 0) & (xi <= 1)
            worst_gap = min(worst_gap, float(g[on].min()))
    r = reaction(prob, s)
    # closing of the interface: mean approach of the two facing edges
    lower_top = np.flatnonzero(np.isclose(pts[:n1, 1], H))
    upper_bottom = n1 + np.flatnonzero(np.isclose(pts[n1:, 1], H + SKIN))
    closing = (s.x[lower_top, 1] - pts[lower_top, 1]).mean() - (s.x[upper_bottom, 1] - pts[upper_bottom, 1]).mean()
    return s, r, bottom, top, n1, contact, worst_gap, closing


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_two_blocks_pressed_together_carry_the_exact_force(scheme):
    s, r, bottom, top, n1, contact, worst_gap, closing = _press(scheme)
    F_bottom = r[bottom, 1].sum()
    F_top = -r[top, 1].sum()
    # force balance through the contact, and the exact value (quasi-static: ramp over ~23
    # transits of the dilatational wave; 2 % covers the dynamic remainder and the mesh)
    assert F_bottom == pytest.approx(F_top, rel=0.02)
    assert F_bottom == pytest.approx(E_PLANE * (DELTA - closing) / (2 * H) * L, rel=0.02)
    # the contact forces are internal: their sum is zero to round-off, and they carry F across
    f = contact.last_force
    assert np.abs(f.sum(axis=0)).max() < 1e-9 * F_EXACT
    assert f[:n1, 1].sum() == pytest.approx(-F_bottom, rel=0.02)
    if scheme == "explicit":
        # the predictor-corrector does not let the interface close (2 %: the dynamic remainder):
        # F is the rigid-contact value
        assert abs(closing) < 0.02 * DELTA and F_bottom == pytest.approx(F_EXACT, rel=0.02)
        # predictor-corrector: no node closer than the skin after the correction
        assert worst_gap >= SKIN * (1 - 1e-6)
    else:
        # penalty: a node is inside the skin by its force over κ, no more
        bound = np.abs(f[:, 1]).max() / contact.kappa
        assert SKIN - worst_gap <= bound * 1.05 and SKIN - worst_gap > 0


def test_the_driver_check_stops_by_name_closer_than_h_min_and_not_farther():
    from pfem_skfem.cutting.run.contact_checks import check_self_contact
    from pfem_skfem.integrators import NumericalFailure

    for gap, stops in ((0.5 * H_MIN, True), (1.5 * H_MIN, False)):
        pts, tri, n1 = two_blocks(gap=gap)
        s = State.initial(pts, len(tri), 293.0)
        if not stops:
            check_self_contact(s, boundary_segments(tri.T), H_MIN, travel=0.3)
            continue
        with pytest.raises(NumericalFailure) as err:
            check_self_contact(s, boundary_segments(tri.T), H_MIN, travel=0.3)
        assert err.value.kind == "self_contact" and err.value.last_good is s
        assert "self-contact at 0.3000 mm of travel" in str(err.value) and "self_contact = true" in str(err.value)
        assert f"{gap:.2e} mm" in str(err.value)


def test_a_run_stopped_by_self_contact_says_so_and_does_not_resume_into_the_same_stop(tmp_path, monkeypatch):
    """The driver's stop end to end on a tiny demo cut, with the check forced to find a contact at
    the first remesh (a real landing needs a millimetre of cut): the run fails by name with its
    last good state on disk, and resuming it without modelling the contact stops again with a
    message, not a traceback."""
    from pfem_skfem.cutting import CuttingRun, RunFailure, load_scene, resume_run
    from pfem_skfem.cutting.run import driver as run_module
    from pfem_skfem.cutting.run.contact_checks import check_self_contact
    from pfem_skfem.cutting.scene.loader import demo_scene_path

    def always(s, segments, h_min, travel):
        check_self_contact(s, segments, 1e3, travel)   # every facing pair counts

    scene = load_scene(demo_scene_path()).replace(
        cut={"travel_mm": 0.01}, output={"plots": False, "steady_window_mm": None, "frame_every_mm": 0.005,
                                         "checkpoint_every_mm": 0.005})
    monkeypatch.setattr(run_module, "check_self_contact", always)
    with pytest.raises(RunFailure, match="self-contact at"):
        CuttingRun(scene, tmp_path / "run", scheme="explicit", progress=False).run()
    assert "self-contact" in (tmp_path / "run" / "FAILED.txt").read_text()
    assert (tmp_path / "run" / "checkpoint.npz").is_file() and (tmp_path / "run" / "failure.vtu").is_file()
    with pytest.raises(RunFailure, match="cannot resume .* stops again: self-contact at"):
        resume_run(tmp_path / "run", progress=False)
