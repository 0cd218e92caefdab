"""The mesh error model of ``plan`` (issue 29 item 3): its law on exact data, its bound, what it
says about a scene outside its fitted ones, and its shipped points against the committed tables."""

import math

import numpy as np
import pytest

from pfem_skfem.cutting import demo_scene_path, load_scene
from pfem_skfem.cutting.planning.error_model import (ERROR_FLOOR, ERROR_POINTS, best_fits, fit,
                                                     mesh_for_tolerance, read_error_points)


def _points(C, p, hs, depth=0.1, scene="s", output="Fc_N_per_mm", speed=10.0, factor=None):
    factor = factor or {}
    return [{"scene": scene, "scheme": "implicit", "speed_m_s": speed, "depth_mm": depth,
             "tip_radius_mm": 0.025, "rake_deg": 0.0, "material": "JC A=792 B=510 n=0.26 C=0.014 m=1.03",
             "h_min_mm": h, "output": output,
             "error": -C * (h / depth) ** p * factor.get(h, 1.0)} for h in hs]


def test_an_exact_power_law_is_recovered_and_its_bound_inverted():
    pts = _points(0.8, 1.7, [0.004, 0.008, 0.016]) + _points(0.8, 1.7, [0.003, 0.006], depth=0.05,
                                                              scene="t")
    f = fit(pts, "Fc_N_per_mm", "h_over_depth")
    assert f.C == pytest.approx(0.8, rel=1e-10) and f.p == pytest.approx(1.7, rel=1e-10)
    assert f.spread == pytest.approx(1.0, abs=1e-9) and f.points == 5 and f.scenes == ["s", "t"]
    assert f.bound(f.x_for(0.02)) == pytest.approx(0.02, rel=1e-12)
    # in h_min / tip radius the two depths do not collapse: a larger spread, so depth is used
    g = fit(pts, "Fc_N_per_mm", "h_over_tip_radius")
    assert g.spread > 1.5 and best_fits(pts)["Fc_N_per_mm"].variable == "h_over_depth"


def test_the_bound_holds_every_fitted_point_and_unresolved_errors_are_left_out():
    hs = [0.004, 0.0057, 0.008, 0.0113, 0.016]
    pts = _points(2.0, 2.0, hs, factor={0.008: 1.4, 0.0113: 0.8})
    pts += _points(2.0, 2.0, [0.001], factor={0.001: 1e-3})            # |e| = 2e-7: not resolved
    f = fit(pts, "Fc_N_per_mm", "h_over_depth")
    assert f.points == len(hs)
    for r in pts[:-1]:
        assert f.bound(r["h_min_mm"] / 0.1) >= abs(r["error"]) * (1 - 1e-12)
    # the bound is tight at the worst point
    worst = max(abs(r["error"]) / (f.C * (r["h_min_mm"] / 0.1) ** f.p) for r in pts[:-1])
    assert f.spread == pytest.approx(worst, rel=1e-12)
    assert fit(pts[:2], "Fc_N_per_mm", "h_over_depth") is None          # fewer than three


def test_a_scene_outside_the_fitted_ones_is_named_and_sent_to_verify():
    scene = load_scene(demo_scene_path())            # 10 m/s, depth 0.1, r 0.025, rake 0
    pts = _points(2.0, 2.0, [0.004, 0.008, 0.016]) + _points(
        0.6, 1.5, [0.004, 0.008, 0.016], output="Ff_N_per_mm")
    inside = mesh_for_tolerance(scene, 2.0, pts)
    h_fc = 0.1 * (0.02 / 2.0) ** 0.5
    assert inside["per_output"]["Fc_N_per_mm"]["h_min_mm"] == pytest.approx(h_fc, rel=1e-9)
    assert inside["h_min_mm"] == pytest.approx(min(h_fc, 0.1 * (0.02 / 0.6) ** (1 / 1.5)), rel=1e-9)
    assert inside["outside"] == [] and "within" in inside["advice"]
    fast = mesh_for_tolerance(scene.replace(cut={"speed_m_s": 30.0}), 2.0, pts)
    assert any("speed_m_s = 30 outside the fitted 10-10" in why for why in fast["outside"])
    assert "pfem-skfem verify SCENE" in fast["advice"]
    none = mesh_for_tolerance(scene, 2.0, [])
    assert none["h_min_mm"] is None and "verify" in none["advice"]


def test_the_shipped_points_are_the_committed_tables():
    """The package's points are what validation/verification/error_model.py builds from the
    committed result tables (it writes them; a changed table without a rerun fails here)."""
    from conftest import validation_script

    em = validation_script("error_model")
    built = em.build()
    shipped = read_error_points()
    assert ERROR_POINTS.is_file() and len(shipped) == len(built) > 10
    for a, b in zip(shipped, built):
        for k in ("scene", "scheme", "output", "material"):
            assert a[k] == b[k]
        for k in ("h_min_mm", "error", "depth_mm", "speed_m_s"):
            assert a[k] == pytest.approx(float(b[k]), rel=1e-12)
    assert ERROR_FLOOR > 0 and all(math.isfinite(r["error"]) for r in shipped)
    # the paper's cut is among them, with both schemes
    assert {(r["scene"], r["scheme"]) for r in shipped} >= {("aisi4340_10", "explicit"),
                                                             ("aisi4340_10", "implicit")}
