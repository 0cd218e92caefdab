"""The averaged nodal pressure element (issue 16): definition, patch test, locking, plastic limit.

``formulation = "nodal_pressure"`` is the mixed pressure equation with its pressure mass lumped and
no stabilization (pfem_skfem/fem/nodal_pressure.py), so the explicit step needs no linear solve.
"""

import math

import numpy as np
import pytest
from skfem import MeshTri

from pfem_skfem.fem import Dirichlet, NodalPressure, Problem, State, forms, lumped_pressure_mass
from pfem_skfem.integrators import explicit
from pfem_skfem.material import AISI_4340
from pfem_skfem.pfem import clouds

ELASTIC = AISI_4340.replace(A=1e9, B=0.0, C=0.0)


def _distorted(n=6, seed=3):
    pts, tri = clouds.rectangle(1.0, 0.8, n, n, diagonal="alternate")
    inner = (pts[:, 0] > 1e-9) & (pts[:, 0] < 1 - 1e-9) & (pts[:, 1] > 1e-9) & (pts[:, 1] < 0.8 - 1e-9)
    rng = np.random.default_rng(seed)
    pts = pts.copy()
    pts[inner] += 0.3 / n * rng.uniform(-1, 1, (inner.sum(), 2))
    return pts, tri


def test_lumped_pressure_mass_equals_the_row_sums_of_the_form_on_a_distorted_mesh():
    """Each nodal entry sums at most 8 element shares, so kernel and form agree to ~1e-15 relative;
    a wrong share (1/3 of the element volume) would be an O(1) error."""
    pts, tri = _distorted()
    J = np.random.default_rng(0).uniform(0.9, 1.1, tri.shape[0])
    bases = forms.build_bases(MeshTri(pts.T.copy(), tri.T.copy(), sort_t=False))
    form = np.asarray(forms.pressure_mass(bases, AISI_4340.kappa, J=J).sum(axis=1)).ravel()
    e1, e2 = pts[tri[:, 1]] - pts[tri[:, 0]], pts[tri[:, 2]] - pts[tri[:, 0]]
    areas = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    kernel = lumped_pressure_mass(areas / J, tri, AISI_4340.kappa, pts.shape[0])
    np.testing.assert_allclose(kernel, form, rtol=1e-13, atol=0)


def test_nodal_pressure_is_the_volume_weighted_average_of_the_element_pressures():
    """p_a = κ Σ dV₀ ln J/J / Σ dV₀ over the elements of node a; a uniform J gives κ ln J / J at
    every node (the patch test of the average)."""
    pts, tri = _distorted()
    prob = Problem(tri, ELASTIC, formulation="nodal_pressure")
    s = State.initial(pts, tri.shape[0], 293.0)
    dV0 = prob.reference_volumes(s)
    for assembly in ("kernels", "forms"):
        npr = NodalPressure(prob, s, dV0, assembly=assembly)
        J = np.full(tri.shape[0], 0.998)
        np.testing.assert_allclose(npr.solve(J), ELASTIC.kappa * np.log(0.998) / 0.998, rtol=1e-13)
        J = np.random.default_rng(1).uniform(0.99, 1.01, tri.shape[0])
        num, den = np.zeros(pts.shape[0]), np.zeros(pts.shape[0])
        for e, (a, b, c) in enumerate(tri):
            for k in (a, b, c):
                num[k] += dV0[e] * ELASTIC.kappa * np.log(J[e]) / J[e]
                den[k] += dV0[e]
        np.testing.assert_allclose(npr.solve(J), num / den, rtol=1e-12)


def test_affine_motion_is_exact_and_its_stress_uniform():
    """Patch test of the explicit step: an affine velocity field v = L X imposed on the boundary,
    with the interior starting on it, is an exact solution (uniform stress, no internal force
    at interior nodes): the interior follows it to round-off and every element has the same stress."""
    pts, tri = _distorted(n=5)
    L = np.array([[-200.0, 80.0], [30.0, 150.0]])              # 1/s: shear and volume change
    v0 = pts @ L.T
    edge = np.flatnonzero((pts[:, 0] < 1e-9) | (pts[:, 0] > 1 - 1e-9) | (pts[:, 1] < 1e-9)
                          | (pts[:, 1] > 0.8 - 1e-9))
    bcs = (Dirichlet(np.repeat(edge, 2), np.tile([0, 1], edge.size), v0[edge].ravel()),)
    prob = Problem(tri, ELASTIC, formulation="nodal_pressure", thermal=False, rate_dependent=False,
                   dirichlet=bcs)
    s0 = State.initial(pts, tri.shape[0], 293.0, velocity=v0)
    h = explicit.stable_time_step(prob, pts).used
    *_, s = explicit.evolve(prob, s0, h, 400)
    interior = np.setdiff1d(np.arange(pts.shape[0]), edge)
    np.testing.assert_allclose(s.x[interior], pts[interior] + s.t * v0[interior], rtol=0, atol=1e-12)
    scale = np.abs(s.stress).max()
    assert scale > 10.0                                         # MPa: the patch is really loaded
    np.testing.assert_allclose(s.stress, np.broadcast_to(s.stress.mean(axis=0), s.stress.shape),
                               rtol=0, atol=1e-9 * scale)


def _cook():
    from conftest import validation_script

    return validation_script("cook_membrane")


def test_cooks_membrane_converges_like_the_mixed_element_and_does_not_lock():
    """v(48, 52) against 16.4326 (ν ≈ 0.49998): the nodal pressure element converges at a rate
    between 1 and 2.2 in n, as the mixed one does (measured 1.5: 12.1 / 4.1 / 1.4 % at n = 16 / 32
    / 64), while the irreducible element stays at −71 % (locked)."""
    cook = _cook()
    ns = [16, 32, 64]
    err = np.array([abs(cook.tip_displacement(n, "nodal_pressure") - cook.REFERENCE) / cook.REFERENCE
                    for n in ns])
    assert np.all(np.diff(err) < 0) and err[-1] < 0.02
    rates = np.log(err[:-1] / err[1:]) / np.log(2.0)
    assert np.all((rates > 1.0) & (rates < 2.2)), rates
    locked = abs(cook.tip_displacement(64, "irreducible") - cook.REFERENCE) / cook.REFERENCE
    assert locked > 0.6


@pytest.mark.parametrize("formulation", ["nodal_pressure", "mixed"])
def test_plane_strain_compression_reaches_the_perfectly_plastic_limit(formulation):
    """A perfectly plastic (σ_y = A = 792 MPa) block in frictionless plane-strain compression flows
    at σ_yy = −2σ_y/√3 = −914.52 MPa. Slow loading (0.05 m/s, dynamic stresses ρ c v ≈ 2 MPa) over
    2 % strain; the mean σ_yy of the elements must lie within 0.5 % of the limit."""
    mat = AISI_4340.replace(B=0.0, C=0.0)
    pts, tri = clouds.rectangle(0.2, 0.2, 4, 4, diagonal="crossed")
    top = np.flatnonzero(pts[:, 1] > 0.2 - 1e-9)
    V, ramp, strain = 50.0, 2e-5, 0.02                       # mm/s, s, -

    def v_top(t):
        r = min(t / ramp, 1.0)
        return -V * r * r * (3 - 2 * r)

    bcs = (Dirichlet(np.flatnonzero(pts[:, 1] < 1e-9), 1, 0.0), Dirichlet(np.flatnonzero(pts[:, 0] < 1e-9), 0, 0.0),
           Dirichlet(top, 1, v_top))
    prob = Problem(tri, mat, formulation=formulation, thermal=False, rate_dependent=False, dirichlet=bcs)
    s0 = State.initial(pts, tri.shape[0], 293.0)
    h = explicit.stable_time_step(prob, pts).used
    t_end = ramp / 2 + strain * 0.2 / V
    *_, s = explicit.evolve(prob, s0, h, int(math.ceil(t_end / h)))
    limit = -2.0 * mat.A / math.sqrt(3.0)
    assert limit == pytest.approx(-914.52, abs=0.01)
    assert s.stress[:, 1].mean() == pytest.approx(limit, rel=5e-3)
    assert s.material.eps_p.min() > 0.005                     # every element has flowed


def test_the_implicit_scheme_refuses_the_nodal_pressure_element():
    pts, tri = clouds.rectangle(1.0, 1.0, 2, 2)
    prob = Problem(tri, ELASTIC, formulation="nodal_pressure")
    from pfem_skfem.integrators import ImplicitIntegrator
    with pytest.raises(ValueError, match="explicit only"):
        ImplicitIntegrator(prob, State.initial(pts, tri.shape[0], 293.0))


def test_a_scene_is_judged_for_the_scheme_it_runs_with(tmp_path, capsys):
    """A file that says implicit with the explicit-only element is refused as it stands and
    accepted with --scheme explicit (the override applies before the scene's meaning is checked;
    validation/decisions/extremes.py's nodal_pressure_imp case)."""
    from pfem_skfem.cutting import SceneError, demo_scene_path, load_scene, main

    text = demo_scene_path().read_text().replace('formulation = "mixed"', 'formulation = "nodal_pressure"')
    assert 'name = "implicit"' in text and 'formulation = "nodal_pressure"' in text
    f = tmp_path / "nodal.toml"
    f.write_text(text)
    with pytest.raises(SceneError, match="explicit scheme only"):
        load_scene(f)
    scene = load_scene(f, "explicit")
    assert scene.scheme.name == "explicit" and scene.scheme.formulation == "nodal_pressure"
    assert main(["check", str(f), "--scheme", "explicit"]) == 0
    assert "valid scene" in capsys.readouterr().out
    assert main(["check", str(f)]) == 2
