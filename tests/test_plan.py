"""``pfem-skfem plan`` (issue 15 item 4): the run model from a calibration, and the command.

The model is checked against its own formulas on a synthetic calibration (so a change of a constant
or a term is seen), and the command end to end on the demo scene (seconds of calibration).
"""

import json
import math

import pytest

from pfem_skfem.cutting import load_scene
from pfem_skfem.cutting.cli.commands import main
from pfem_skfem.cutting.planning.run_model import (A_GROWTH, B_GROWTH, K_DT, P_IMPLICIT, Calibration, predict)
from pfem_skfem.cutting.scene.loader import demo_scene_path


def test_the_run_model_from_a_calibration():
    scene = load_scene(demo_scene_path())
    mat = scene.material()
    h, d, T, V = scene.mesh.h_min_mm, scene.cut.depth_mm, scene.cut.travel_mm, scene.speed
    grow = A_GROWTH * d / h ** 2
    cal = Calibration("explicit", 300, 400, 1e-3, 1.0, 0.5)
    p = predict(scene, cal)
    dt = K_DT * scene.explicit.cfl * h / math.sqrt(mat.E / mat.density)
    assert p.dt_s == pytest.approx(dt, rel=1e-12)
    assert p.steps == math.ceil(T / (V * dt))
    assert p.particles_mean == pytest.approx(400 + grow * (B_GROWTH + T / 2))
    assert p.cpu_s == pytest.approx(p.steps * 1e-3 * p.particles_mean / 400)   # no remesh cost given
    # a remesh costs per remesh (travel / every_mm of them), scaled with N as a step
    with_remesh = predict(scene, Calibration("explicit", 300, 400, 1e-3, 1.0, 0.5, 0.02, 2))
    remeshes = math.ceil(T / scene.remesh.every_mm * (1 - 1e-12))
    assert with_remesh.remeshes == remeshes
    assert with_remesh.cpu_s == pytest.approx(p.cpu_s + remeshes * 0.02 * p.particles_mean / 400)
    # the calibration's own step caps the refined one; mass scaling f lengthens it by sqrt(f)
    assert predict(scene, Calibration("explicit", 300, 400, 1e-3, 0.5 * dt, 0.5)).dt_s == 0.5 * dt
    scene = scene.replace(scheme={"name": "explicit"}, explicit={"mass_scaling": 100.0})
    assert predict(scene, cal).dt_s == pytest.approx(10 * dt, rel=1e-12)
    # the wall time is the CPU time at the calibration's wall/CPU; a nominal calibration's is 1
    base = predict(scene, cal)
    assert base.wall_s == pytest.approx(base.cpu_s, rel=1e-15)
    loaded = predict(scene, Calibration("explicit", 300, 400, 1e-3, 1.0, 0.5, wall_per_cpu=1.6))
    assert loaded.cpu_s == base.cpu_s and loaded.wall_s == pytest.approx(1.6 * base.cpu_s, rel=1e-15)
    imp = predict(scene, Calibration("implicit", 8, 400, 0.05, 1.0, 0.5))
    assert imp.steps == math.ceil(scene.implicit.steps_per_mm * T)
    assert imp.cpu_s == pytest.approx(imp.steps * 0.05 * (imp.particles_mean / 400) ** P_IMPLICIT)


def test_plan_command_calibrates_both_schemes_and_recommends_one(capsys):
    assert main(["plan", str(demo_scene_path()), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for scheme in ("explicit", "implicit"):
        cal, pred = out["schemes"][scheme]["calibration"], out["schemes"][scheme]["prediction"]
        assert cal["steps"] > 0 and cal["cpu_s_per_step"] > 0 and pred["cpu_s"] > 0
        assert cal["remeshes"] >= 1 and cal["cpu_s_per_remesh"] > 0 and 0 < pred["cpu_s_remeshing"] < pred["cpu_s"]
    for scheme in ("explicit", "implicit"):
        cal, pred = out["schemes"][scheme]["calibration"], out["schemes"][scheme]["prediction"]
        assert cal["wall_per_cpu"] > 0.0
        assert pred["wall_s"] == pytest.approx(pred["cpu_s"] * cal["wall_per_cpu"], rel=1e-12)
        # two rounds, and the prediction shown is one of them, inside their range
        rounds = out["schemes"][scheme]["rounds"]
        lo, hi = out["schemes"][scheme]["wall_s_range"]
        assert len(rounds) == 2 and lo == min(r["wall_s"] for r in rounds) and hi == max(r["wall_s"] for r in rounds)
        assert any(r["wall_s"] == pred["wall_s"] for r in rounds)
    walls = {s: [r["wall_s"] for r in out["schemes"][s]["rounds"]] for s in ("explicit", "implicit")}
    fast = min(walls, key=lambda s: sum(walls[s]))
    slow = ({"explicit", "implicit"} - {fast}).pop()
    worst = min(walls[slow]) / max(walls[fast])
    assert out["ratio_range"][0] == pytest.approx(worst, rel=1e-12)
    assert out["recommended"] == (fast if worst > 1.25 else "either")
    # the settings, from the table shipped with the package, as scene keys and values
    for scheme in ("explicit", "implicit"):
        keys = out["settings"][scheme]["keys"]
        assert keys["[scheme] name"] == scheme and float(keys["[mesh] h_min_mm"]) > 0
        assert max(abs(v) for v in out["settings"][scheme]["error_pct"].values()) <= 2.0
    # the mesh the error model asks for: the least over the forces, the demo within the fitted scenes
    mesh = out["mesh"]
    assert mesh["h_min_mm"] == min(v["h_min_mm"] for v in mesh["per_output"].values()) > 0
    assert mesh["outside"] == []
    assert main(["plan", str(demo_scene_path()), "--tolerance", "0"]) == 2
    assert "--tolerance = 0 must be > 0" in capsys.readouterr().err


def test_a_recommendation_holds_only_when_every_round_clears_the_margin():
    """The recommendation from the rounds' predicted wall times: a scheme only when the slowest
    pairing still says it is faster by more than the margin (the flips on a loaded machine,
    1.37x one way, 1.53x the other, 1.07x, came from single calibrations)."""
    from pfem_skfem.cutting.planning.recommend import MARGIN, recommendation

    clear = recommendation({"explicit": [100.0, 110.0], "implicit": [150.0, 160.0]})
    assert clear["recommended"] == "explicit"
    assert clear["ratio_range"] == pytest.approx([150 / 110, 160 / 100])
    # the medians differ by 1.45x but one pairing is 1.2x: within the margin
    mixed = recommendation({"explicit": [100.0, 125.0], "implicit": [150.0, 170.0]})
    assert mixed["ratio"] == pytest.approx(160.0 / 112.5) and mixed["recommended"] == "either"
    assert mixed["ratio_range"][0] == pytest.approx(150 / 125) and 150 / 125 < MARGIN
    assert recommendation({"implicit": [3.0]})["recommended"] == "implicit"
    assert recommendation({})["recommended"] is None
    # the calibration order alternates (explicit, implicit, implicit, explicit)
    import pfem_skfem.cutting.planning.recommend as rec
    calls = []

    def fake(scene, scheme, steps=None):
        calls.append(scheme)
        return rec.Calibration(scheme, 8, 400, 1e-3, 1e-8, 0.1, 0.01, 1, 1.0)
    old = rec.calibrate
    rec.calibrate = fake
    try:
        rec.plan(load_scene(demo_scene_path()), repeats=3, trade_table=None)
    finally:
        rec.calibrate = old
    assert calls == ["explicit", "implicit", "implicit", "explicit", "explicit", "implicit"]


def test_the_trade_table_ships_with_the_package_as_published():
    """``plan`` reads the trade table from package data (a wheel has no validation/ folder): the
    same bytes as the page's validation/results/speed_accuracy.csv, which the script writes both."""
    from pathlib import Path
    from pfem_skfem.cutting.planning.trade import TRADE_TABLE, cheapest_within, read_trade_table

    published = Path(__file__).resolve().parents[1] / "validation" / "results" / "speed_accuracy.csv"
    assert TRADE_TABLE.read_bytes() == published.read_bytes()
    rows = read_trade_table()
    best = cheapest_within(rows, 2.0)
    ok = [r for r in rows if r["err_F_c"] and r["err_F_f"]
          and abs(float(r["err_F_c"])) <= 0.02 and abs(float(r["err_F_f"])) <= 0.02]
    assert best is not None and float(best["cpu_s_per_mm"]) == min(float(r["cpu_s_per_mm"]) for r in ok)
    assert cheapest_within(rows, 0.01) is None


def test_plan_unseen_quick_predicts_its_own_runs(tmp_path):
    """validation/verification/plan_unseen.py --quick: two unseen scenes planned and run in one process. The
    implicit step count is the scene's (steps_per_mm × travel) exactly; the explicit one is
    over-predicted, by less than 25 % (the model takes the refined cut's step from the start, where
    a 0.05 mm cut spends its first remesh intervals at the initial mesh's longer step; 1,427
    predicted against 1,294 at 40 m/s, 5,705 against 4,853 for AISI 1045); every run completes. The CPU time is not asserted: it moves with the load of the machine (the 25 % bound
    is the full check's, validation/results/plan_unseen.md)."""
    from conftest import validation_script

    pu = validation_script("plan_unseen")
    rows = pu.measure(pu.QUICK, 0.05, tmp_path, tmp_path / "rows.csv")
    assert {(r["scene"], r["scheme"]) for r in rows} == {(s, k) for s in pu.QUICK for k in ("explicit", "implicit")}
    for r in rows:
        assert r["status"] == "completed"
        if r["scheme"] == "implicit":
            assert int(r["steps"]) == int(r["steps_predicted"])
        else:
            assert 1.0 <= int(r["steps_predicted"]) / int(r["steps"]) < 1.25
        assert float(r["cpu_s_predicted"]) > 0.0 and float(r["cpu_s"]) > 0.0
        # (wall may be below CPU time: the suite does not pin BLAS and numba to one thread)
        wp, wm = float(r["wall_s_predicted"]), float(r["wall_s"])
        # both times are written to 0.01 s, the error to 1e-4: the bound of those roundings
        assert float(r["wall_error"]) == pytest.approx(wp / wm - 1.0,
                                                       abs=0.005 / wm + 0.005 * wp / wm ** 2 + 5e-5)
    # the page counts what it shows: a row 30 % off is outside the bound, one 10 % off inside
    fake = [dict(rows[0], error=0.3, wall_error=0.1), dict(rows[1], error=-0.1, wall_error=-0.4)]
    text = pu.page(fake)
    assert "1 of 2 predictions within 25 % of the measured CPU time" in text
    assert "1 of 2 predictions within 25 % of the measured wall time" in text
