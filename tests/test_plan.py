"""``pfem-skfem plan`` (issue 15 item 4): the run model from a calibration, and the command.

The model is checked against its own formulas on a synthetic calibration (so a change of a constant
or a term is seen), and the command end to end on the demo scene (seconds of calibration).
"""

import json
import math

import pytest

from pfem_skfem.cutting import load_scene
from pfem_skfem.cutting.cli import main
from pfem_skfem.cutting.plan import (A_GROWTH, B_GROWTH, K_DT, P_IMPLICIT, Calibration, predict)
from pfem_skfem.cutting.scene import demo_scene_path


def test_the_run_model_from_a_calibration():
    scene = load_scene(demo_scene_path())
    sc = scene.data
    mat = scene.material()
    h, d, T, V = sc["mesh"]["h_min_mm"], sc["cut"]["depth_mm"], sc["cut"]["travel_mm"], scene.speed
    grow = A_GROWTH * d / h ** 2
    cal = Calibration("explicit", 300, 400, 1e-3, 1.0, 0.5)
    p = predict(scene, cal)
    dt = K_DT * sc["explicit"]["cfl"] * h / math.sqrt(mat.E / mat.density)
    assert p.dt_s == pytest.approx(dt, rel=1e-12)
    assert p.steps == math.ceil(T / (V * dt))
    assert p.particles_mean == pytest.approx(400 + grow * (B_GROWTH + T / 2))
    assert p.cpu_s == pytest.approx(p.steps * 1e-3 * p.particles_mean / 400)   # no remesh cost given
    # a remesh costs per remesh (travel / every_mm of them), scaled with N as a step
    with_remesh = predict(scene, Calibration("explicit", 300, 400, 1e-3, 1.0, 0.5, 0.02, 2))
    remeshes = math.ceil(T / sc["remesh"]["every_mm"] * (1 - 1e-12))
    assert with_remesh.remeshes == remeshes
    assert with_remesh.cpu_s == pytest.approx(p.cpu_s + remeshes * 0.02 * p.particles_mean / 400)
    # the calibration's own step caps the refined one; mass scaling f lengthens it by sqrt(f)
    assert predict(scene, Calibration("explicit", 300, 400, 1e-3, 0.5 * dt, 0.5)).dt_s == 0.5 * dt
    sc["explicit"]["mass_scaling"] = 100.0
    assert predict(scene, cal).dt_s == pytest.approx(10 * dt, rel=1e-12)
    imp = predict(scene, Calibration("implicit", 8, 400, 0.05, 1.0, 0.5))
    assert imp.steps == math.ceil(sc["implicit"]["steps_per_mm"] * T)
    assert imp.cpu_s == pytest.approx(imp.steps * 0.05 * (imp.particles_mean / 400) ** P_IMPLICIT)


def test_plan_command_calibrates_both_schemes_and_recommends_one(capsys):
    assert main(["plan", str(demo_scene_path()), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for scheme in ("explicit", "implicit"):
        cal, pred = out["schemes"][scheme]["calibration"], out["schemes"][scheme]["prediction"]
        assert cal["steps"] > 0 and cal["cpu_s_per_step"] > 0 and pred["cpu_s"] > 0
        assert cal["remeshes"] >= 1 and cal["cpu_s_per_remesh"] > 0 and 0 < pred["cpu_s_remeshing"] < pred["cpu_s"]
    e, i = (out["schemes"][s]["prediction"]["cpu_s"] for s in ("explicit", "implicit"))
    ratio = max(e, i) / min(e, i)
    assert out["recommended"] == ("either" if ratio <= 1.25 else ("explicit" if e < i else "implicit"))
    assert main(["plan", str(demo_scene_path()), "--tolerance", "0"]) == 2
    assert "--tolerance = 0 must be > 0" in capsys.readouterr().err
