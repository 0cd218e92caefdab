"""Solution verification (``pfem_skfem/verify``, ``pfem-skfem verify``; issue 29 items 1-2).

The analysis is checked on exact power laws φ = φ0 + C h^p sampled in floating point, whose
limit, order and error are known: the recovered values must equal them to the round-off bound of
``tests/test_richardson.py`` (:func:`test_richardson._tolerances`, derived there), and every bar
must contain the exact error. The procedure (levels, stopping, recommendation) is checked with
the runs replaced by such a law written as run summaries, so its decisions are known exactly;
one real verification of a tiny demo cut (≈ 10 s) checks the whole command, its JSON and resume.
"""

import json
import math

import numpy as np
import pytest
from test_richardson import _tolerances

from pfem_skfem.cutting import demo_scene_path, load_scene
from pfem_skfem.cutting.cli.commands import main
from pfem_skfem.cutting.study import parse_study
from pfem_skfem.verify import (NEAR_ORDER, all_below, analyse, level_ks, level_scene, plan_levels,
                               recommend, study_text)
from pfem_skfem.verify import procedure
from pfem_skfem.verify.study import case_name

R = math.sqrt(2.0)
EPS = np.finfo(float).eps


def _law(f0, c, p, h):
    return f0 + c * np.asarray(h) ** p


def _h(n, h1=0.004, r=R):
    return h1 * r ** np.arange(n)


# ------------------------------------------------------------------------------------ analysis
@pytest.mark.parametrize("f0, c", [(182.0, 700.0), (61.9, -450.0), (920.0, -2.0e4)])
def test_first_order_law_is_extrapolated_to_round_off_with_celiks_bar(f0, c):
    h = _h(3)
    f = _law(f0, c, 1.0, h)
    res = analyse("Fc_N_per_mm", h, f)
    tol_p, tol_f0 = _tolerances(h, f, 1.0)
    assert res.convergence == "monotone" and res.method == "gci"
    assert abs(res.order - 1.0) <= tol_p and abs(res.extrapolated - f0) <= tol_f0
    # the order is the formal one: Celik's F_s = 1.25, the bar 1.25 |φ0 − φ1| (to round-off of
    # the extrapolation), which contains the exact error |φ0 − φ1| = |C| h1 with 25 % to spare
    assert res.safety_factor == 1.25
    exact = abs(c) * h[0]
    assert res.error_bar == pytest.approx(1.25 * exact, abs=1.25 * tol_f0)
    assert res.error_bar > exact
    assert res.value == f[0] and res.error_bar_pct == pytest.approx(100 * res.error_bar / f[0])


def test_second_order_law_is_far_from_the_formal_order_and_gets_safety_factor_three():
    f0, c = 182.0, 4.0e5
    h = _h(3)
    f = _law(f0, c, 2.0, h)
    res = analyse("Fc_N_per_mm", h, f)
    tol_p, tol_f0 = _tolerances(h, f, 2.0)
    # the observed order and the extrapolation are Celik's (order 2 recovered)
    assert abs(res.order - 2.0) <= tol_p and abs(res.extrapolated - f0) <= tol_f0
    # 2 is 100 % above the formal 1: F_s = 3 with the order limited to 1 in the bar,
    # bar_1 = 3 |ε21| / (R − 1); with ε21 = C h1² (R² − 1) = C h1² that is 7.2 × the exact error
    assert res.safety_factor == 3.0
    exact = c * h[0] ** 2
    assert res.error_bar == pytest.approx(3.0 * (f[1] - f[0]) / (R - 1.0), rel=1e-12)
    assert res.error_bar == pytest.approx(3.0 * exact / (R - 1.0), rel=1e-9)
    assert res.error_bar > exact


@pytest.mark.parametrize("p, fs", [(1.0 + 0.99 * NEAR_ORDER, 1.25), (1.0 - 0.99 * NEAR_ORDER, 1.25),
                                   (1.0 + 1.5 * NEAR_ORDER, 3.0), (1.0 - 1.5 * NEAR_ORDER, 3.0)])
def test_near_means_within_ten_percent_of_the_formal_order(p, fs):
    h = _h(3)
    res = analyse("Tmax_K", h, _law(900.0, 2.0e4, p, h))
    assert NEAR_ORDER == 0.1
    assert res.order == pytest.approx(p, abs=1e-9) and res.safety_factor == fs
    assert res.error_bar >= abs(res.value - 900.0)   # the bar contains the exact error


def test_oscillating_levels_take_the_least_squares_fit_with_its_scatter():
    h = _h(5)
    f0, c, delta = 180.0, 900.0, 1.0        # 2δ above the finest difference C h1 (R − 1) = 1.49
    f = _law(f0, c, 1.0, h) + delta * (-1.0) ** np.arange(5)   # differences change sign
    res = analyse("Fc_N_per_mm", h, f)
    assert res.convergence == "oscillatory" and res.method == "least_squares"
    # the fit at the formal order is a straight line in h: numpy's polyfit is its oracle
    slope, icpt = np.polyfit(h, f, 1)
    fit = icpt + slope * h
    sigma = math.sqrt(np.sum((f - fit) ** 2) / (5 - 2))
    span = (f.max() - f.min()) / (5 - 1)
    assert res.extrapolated == pytest.approx(icpt, rel=1e-12)
    assert res.residual_std == pytest.approx(sigma, rel=1e-9)
    assert sigma < span and res.safety_factor == 1.25     # a trend well above its scatter
    bars = 1.25 * np.abs(icpt - f) + sigma + np.abs(f - fit)
    np.testing.assert_allclose(res.bars, bars, rtol=1e-9)
    assert res.error_bar > abs(f[0] - f0)                  # contains the exact error


def test_scatter_larger_than_the_trend_takes_eca_and_hoekstras_factor():
    h = _h(4)
    f = np.array([181.0, 183.0, 181.2, 182.9])              # no trend, all scatter
    res = analyse("Fc_N_per_mm", h, f)
    slope, icpt = np.polyfit(h, f, 1)
    fit = icpt + slope * h
    sigma = math.sqrt(np.sum((f - fit) ** 2) / 2)
    span = (f.max() - f.min()) / 3
    assert sigma >= span and res.safety_factor == 3.0
    expected = 3.0 * sigma / span * (np.abs(icpt - f) + sigma + np.abs(f - fit))
    np.testing.assert_allclose(res.bars, expected, rtol=1e-9)


def test_three_oscillating_levels_two_levels_and_one_level():
    h = _h(3)
    res = analyse("Fc_N_per_mm", h, [181.0, 183.0, 182.0])
    assert res.convergence == "oscillatory" and res.method == "spread" and res.extrapolated is None
    assert res.bars == (2.0, 2.0, 2.0)                       # the spread
    # two levels: Roache's GCI at the formal order, F_s = 3: 3 |ε| / (R − 1) on the finer level
    two = analyse("Fc_N_per_mm", h[:2], [181.0, 182.0])
    assert two.convergence == "two levels" and two.safety_factor == 3.0
    assert two.error_bar == pytest.approx(3.0 * 1.0 / (R - 1.0), rel=1e-12)
    one = analyse("Fc_N_per_mm", h[:1], [181.0])
    assert one.convergence == "pending" and one.error_bar is None and one.value == 181.0
    # a level without a value is left out, not taken as zero
    assert analyse("chip_thickness_mm", h, [None, None, None]).value is None


def test_the_step_difference_is_added_to_every_bar():
    h = _h(3)
    f = _law(182.0, 700.0, 1.0, h)
    plain, stepped = analyse("Fc_N_per_mm", h, f), analyse("Fc_N_per_mm", h, f, step_difference=0.3)
    np.testing.assert_allclose(np.array(stepped.bars) - np.array(plain.bars), 0.3, rtol=0, atol=1e-12)


def test_stopping_rule_and_recommendation():
    h = _h(4)
    fc = analyse("Fc_N_per_mm", h, _law(180.0, 300.0, 1.0, h))    # bars 1.25·300 h / φ
    ff = analyse("Ff_N_per_mm", h, _law(60.0, 300.0, 1.0, h))
    pct = [fc.level_error_pct(i) for i in range(4)]
    assert pct == sorted(pct)                                       # coarser, larger
    # finest bar: 1.25 · 300 · 0.004 / 181.2 = 0.83 % for F_c, 2.40 % for F_f
    assert pct[0] == pytest.approx(100 * 1.25 * 1.2 / 181.2, rel=1e-9)
    assert all_below({"Fc": fc}, 1.0) and not all_below({"Fc": fc, "Ff": ff}, 1.0)
    assert not all_below({}, 1.0)
    levels = [{"h_min_mm": x, "cpu_s_per_mm": c} for x, c in zip(h, [40.0, 20.0, 10.0, 5.0])]
    # F_c alone: the finest three levels are within 2 % (0.83, 1.17, 1.65 %), the coarsest not
    # (2.33 %): the cheapest of the three is h_min 0.008
    rec = recommend(levels, {"Fc": fc}, 2.0)
    assert rec["h_min_mm"] == h[2] and rec["cpu_s_per_mm"] == 10.0
    assert rec["estimated_error_pct"] == pytest.approx(fc.level_error_pct(2))
    none = recommend(levels, {"Fc": fc, "Ff": ff}, 2.0)
    assert none["h_min_mm"] is None and "Ff" in none["reason"] and "2.4" in none["reason"]


# ---------------------------------------------------------------------------------- mesh levels
def test_levels_scale_h_min_and_both_spacings_by_the_ratio_and_report_the_bounds():
    scene = load_scene(demo_scene_path())
    m = scene.mesh
    levels = plan_levels(scene, ratio=R, levels=4)
    assert [lv.k for lv in levels] == [3, 2, 1, 0]
    for lv in levels:
        f = R ** lv.k
        assert (lv.h_min_mm, lv.spacing_fine_mm, lv.spacing_coarse_mm) == (
            m.h_min_mm * f, m.spacing_fine_mm * f, m.spacing_coarse_mm * f)
    # k = 3: 0.04 · 2^1.5 = 0.113 mm > the depth of cut 0.1 mm: refused, named, not clipped
    top = levels[0]
    assert top.scene is None and "spacing_fine_mm" in top.refused and "depth_mm" in top.refused
    assert top.spacing_fine_mm == pytest.approx(0.1131, abs=1e-4)
    for lv in levels[1:]:
        assert lv.refused is None
        assert lv.scene.mesh.h_min_mm == lv.h_min_mm and lv.scene.mesh.spacing_fine_mm == lv.spacing_fine_mm
        # everything but the mesh is the scene's
        assert lv.scene.replace(mesh={"h_min_mm": m.h_min_mm, "spacing_fine_mm": m.spacing_fine_mm,
                                      "spacing_coarse_mm": m.spacing_coarse_mm}) == scene
    assert level_ks(4, refine=True) == [2, 1, 0, -1] and level_ks(3, refine=False) == [2, 1, 0]
    # finer levels meet the implicit bound: at most 2 h_min of tool advance per step
    slow = scene.replace(implicit={"steps_per_mm": 60.0})          # 1.67 h_min per step at 0.01
    fine = plan_levels(slow, ratio=R, levels=4, refine=True)[-1]
    assert fine.k == -1 and fine.scene is None and "steps_per_mm" in fine.refused


def test_the_study_file_of_a_verification_names_and_builds_each_level(tmp_path):
    scene = load_scene(demo_scene_path())
    levels = [lv for lv in plan_levels(scene, ratio=R, levels=4) if lv.refused is None]
    text = study_text(scene, "implicit", levels, R, step_check=levels[-1])
    (tmp_path / "scene.toml").write_text(scene.to_toml())
    study = parse_study(text, tmp_path)
    names = [case_name(scene, "implicit", lv) for lv in levels]
    names.append(case_name(scene, "implicit", levels[-1], 5000.0))
    assert [c.name for c in study.cases] == names
    for case, lv in zip(study.cases, levels):
        assert case.scene == level_scene(scene, R, lv.k).replace(output={"plots": False})
    assert study.cases[-1].scene.implicit.steps_per_mm == 2 * scene.implicit.steps_per_mm


# ------------------------------------------------------------------------- the procedure, faked
class _Client:
    def close(self):
        pass


def _fake_runs(monkeypatch, law, cpu_s_per_mm=lambda h: 1e-3 / h ** 2):
    """Replace the runs: every case of a study gets a summary of the law's outputs at its h_min."""
    calls = []

    def run_study(study, folder, **kw):
        for case in study.cases:
            h = case.scene.mesh.h_min_mm
            run = folder / "cases" / case.name / "run"
            run.mkdir(parents=True, exist_ok=True)
            travel = case.scene.cut.travel_mm
            (run / "summary.json").write_text(json.dumps({
                "status": "completed", "travel_mm": travel, "steps": 10, "cpu_time_s":
                cpu_s_per_mm(h) * travel, "steady": {"Fc_N_per_mm": law(h), "Ff_N_per_mm": law(h) / 3},
                "max_temperature_K": 3 * law(h), "chip": {"thickness_mm": law(h) / 1000}}))
            calls.append(case.name)
        return []

    monkeypatch.setattr(procedure, "run_study", run_study)
    monkeypatch.setattr(procedure, "start_client", lambda *a: (_Client(), None))
    return calls


def _coarse_scene(**edits):
    # spacings 0.02 / 0.1 mm: five √2 levels stay below the depth of cut (0.02 · 4 = 0.08 mm)
    return load_scene(demo_scene_path()).replace(
        mesh={"spacing_fine_mm": 0.02, "spacing_coarse_mm": 0.1, "h_min_mm": 0.005}, **edits)


def test_the_procedure_stops_once_the_bars_are_below_the_tolerance(tmp_path, monkeypatch):
    # F_c = 180 + 200 h: at h_min 0.01 (k = 1) the GCI bar is 1.25 · 2 / 182 = 1.37 %; k = 0 (h_min
    # 0.005) would be needed for 1 %, not for 2 %
    calls = _fake_runs(monkeypatch, lambda h: 180.0 + 200.0 * h)
    rep = procedure.verify(_coarse_scene(), tmp_path / "v", tolerance_pct=2.0, outputs=["Fc"],
                           levels=5, scheme="explicit", progress=False)
    ks = [r["k"] for r in rep["levels"]]
    assert ks == [4, 3, 2] and len(calls) == 3                 # the first batch was enough
    assert "below 2 %" in rep["stopped"]
    assert [r["k"] for r in rep["not_run"]] == [1, 0]
    o = rep["outputs"]["Fc_N_per_mm"]
    assert o["value"] == pytest.approx(180.0 + 200.0 * 0.005 * R ** 2, rel=1e-12)
    assert o["extrapolated"] == pytest.approx(180.0, rel=1e-10) and o["order"] == pytest.approx(1.0)
    # bars 1.25 · 200 h / φ: 2.72 % at h_min 0.02, 1.93 % at 0.0141, 1.37 % at 0.01; the cheapest
    # within 2 % is 0.0141
    assert rep["recommended"]["h_min_mm"] == pytest.approx(0.01 * R, rel=1e-12)
    assert rep["recommended"]["estimated_error_pct"] == pytest.approx(
        100 * 1.25 * 200 * 0.01 * R / (180 + 200 * 0.01 * R), rel=1e-9)
    # at 1 % the same folder goes on from the three done levels, one level at a time, and stops
    # at k = 1 (h_min 0.00707, 0.97 %), before the scene's own mesh
    rep1 = procedure.verify(_coarse_scene(), tmp_path / "v", tolerance_pct=1.0, outputs=["Fc"],
                            levels=5, scheme="explicit", progress=False)
    assert [r["k"] for r in rep1["levels"]] == [4, 3, 2, 1] and len(calls) == 4
    assert [r["k"] for r in rep1["not_run"]] == [0]
    assert rep1["recommended"]["h_min_mm"] == pytest.approx(0.005 * R, rel=1e-12)
    assert rep1["step_check"] is None                          # explicit: none


def test_the_procedure_stops_before_a_level_past_max_hours(tmp_path, monkeypatch):
    calls = _fake_runs(monkeypatch, lambda h: 180.0 + 200.0 * h)
    rep = procedure.verify(_coarse_scene(), tmp_path / "v", tolerance_pct=0.01, outputs=["Fc"],
                           levels=3, scheme="implicit", max_hours=1e-9, progress=False)
    assert calls == [] and rep["levels"] == []
    assert "k = +2" in rep["stopped"] and "--max-hours 1e-09" in rep["stopped"]
    assert rep["recommended"]["h_min_mm"] is None


def test_the_implicit_step_check_runs_the_finest_level_at_twice_the_steps(tmp_path, monkeypatch):
    calls = _fake_runs(monkeypatch, lambda h: 180.0 + 200.0 * h)
    rep = procedure.verify(_coarse_scene(), tmp_path / "v", tolerance_pct=0.1, outputs=["Fc"],
                           levels=3, scheme="implicit", progress=False)
    sc = rep["step_check"]
    assert sc["k"] == 0 and sc["steps_per_mm"] == 5000.0 and sc["state"] == "done"
    assert calls[-1] == sc["case"] and calls[-1].endswith("_steps_per_mm-5000.0")
    # the fake law ignores the step: the difference is 0 and the bar is the mesh's alone
    assert sc["difference"]["Fc_N_per_mm"] == 0.0


# ----------------------------------------------------------------------------- the command line
@pytest.mark.parametrize("args, words", [
    (["--tolerance", "0"], "--tolerance = 0 must be > 0 and <= 100"),
    (["--tolerance", "-2"], "--tolerance = -2 must be > 0"),
    (["--tolerance", "nan"], "--tolerance = nan must be > 0"),
    (["--ratio", "1"], "--ratio = 1 must be > 1 and <= 4"),
    (["--ratio", "0.5"], "--ratio = 0.5 must be > 1"),
    (["--ratio", "10"], "--ratio = 10 must be > 1 and <= 4"),
    (["--levels", "1"], "--levels = 1 must be >= 2 and <= 10"),
    (["--levels", "50"], "--levels = 50 must be >= 2 and <= 10"),
    (["--levels", "3", "--refine"], "--levels = 3 must be >= 4 and <= 10 with --refine"),
    (["--outputs", "Fc,Fx"], "'Fx' unknown; allowed: Fc, Ff, Tmax, chip"),
    (["--outputs", ","], "empty unknown; allowed: Fc, Ff, Tmax, chip"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"], "--workers and --scheduler exclude"),
    (["--workers", "0"], "--workers = 0 must be >= 1"),
    (["--max-hours", "0"], "--max-hours must be > 0"),
])
def test_bad_options_are_refused_before_any_work(tmp_path, capsys, args, words):
    out = tmp_path / "v"
    assert main(["verify", str(demo_scene_path()), "--out", str(out)] + args) == 2
    err = capsys.readouterr().err
    assert err.startswith("pfem-skfem: error: ") and words in err, err
    assert not out.exists()


def test_a_scene_whose_bounds_leave_one_level_is_refused_before_any_work(tmp_path, capsys):
    # spacing 0.08 mm across a 0.1 mm cut: one √2 coarsening (0.113 mm) is already refused
    scene = load_scene(demo_scene_path()).replace(mesh={"spacing_fine_mm": 0.08})
    path = tmp_path / "coarse.toml"
    path.write_text(scene.to_toml())
    assert main(["verify", str(path), "--out", str(tmp_path / "v"), "--levels", "3"]) == 2
    err = capsys.readouterr().err
    assert "only 1 of the 3 levels" in err and "spacing_fine_mm" in err and "--refine" in err
    assert not (tmp_path / "v").exists()


# ------------------------------------------------------------------------ one real verification
TRAVEL = 0.012


@pytest.fixture(scope="module")
def tiny_scene(tmp_path_factory):
    scene = load_scene(demo_scene_path()).replace(
        cut={"travel_mm": TRAVEL}, scene={"name": "tiny"},
        output={"plots": False, "checkpoint_every_mm": 0.004, "steady_window_mm": [0.006, TRAVEL],
                "frame_every_mm": 0.006})
    path = tmp_path_factory.mktemp("scene") / "tiny.toml"
    path.write_text(scene.to_toml())
    return path


def _stamps(out):
    return {p.parent.parent.name: p.stat().st_mtime_ns for p in out.glob("cases/*/run/summary.json")}


def test_a_real_verification_and_its_resume(tiny_scene, tmp_path, capfd):
    out = tmp_path / "v"
    argv = ["verify", str(tiny_scene), "--out", str(out), "--levels", "3", "--workers", "2",
            "--json"]
    assert main(argv) == 0
    stdout = capfd.readouterr().out
    rep = json.loads(stdout)                                  # stdout is the JSON alone
    assert set(rep["outputs"]) == {"Fc_N_per_mm", "Ff_N_per_mm", "Tmax_K", "chip_thickness_mm"}
    levels = rep["levels"]
    assert [lv["k"] for lv in levels] == [2, 1, 0] and all(lv["state"] == "done" for lv in levels)
    finest = levels[-1]
    summary = json.loads((out / "cases" / finest["case"] / "run" / "summary.json").read_text())
    for key, got in (("Fc_N_per_mm", summary["steady"]["Fc_N_per_mm"]),
                     ("Ff_N_per_mm", summary["steady"]["Ff_N_per_mm"]),
                     ("Tmax_K", summary["max_temperature_K"])):
        o = rep["outputs"][key]
        for k in ("value", "extrapolated", "error_bar_pct", "order", "convergence"):
            assert k in o
        assert o["value"] == got                              # the finest level's own summary
        assert math.isfinite(o["value"]) and math.isfinite(o["error_bar"]) and o["error_bar"] > 0
    # 0.012 mm of travel makes no chip yet: no value, said, not a number made up
    chip = rep["outputs"]["chip_thickness_mm"]
    assert chip["value"] is None and chip["convergence"] == "pending"
    for lv in levels:
        assert lv["cpu_s_per_mm"] > 0 and lv["h_min_mm"] > 0 and lv["particles_end"] > 0
        assert lv["cpu_s_per_mm"] == pytest.approx(lv["cpu_s"] / TRAVEL)
    assert [lv["h_min_mm"] for lv in levels] == [0.01 * R ** 2, 0.01 * R, 0.01]
    rec = rep["recommended"]
    assert set(rec) >= {"h_min_mm", "cpu_s_per_mm", "estimated_error_pct", "reason"}
    assert rec["h_min_mm"] is None and "no level meets 2 %" in rec["reason"]
    # the implicit step check: the finest level at 5000 steps per mm, its difference in the bar
    sc = rep["step_check"]
    assert sc["state"] == "done" and sc["steps_per_mm"] == 5000.0
    step_summary = json.loads((out / "cases" / sc["case"] / "run" / "summary.json").read_text())
    assert step_summary["steps"] == 2 * summary["steps"] == round(5000 * TRAVEL)
    assert rep["outputs"]["Fc_N_per_mm"]["step_difference"] == pytest.approx(
        abs(step_summary["steady"]["Fc_N_per_mm"] - summary["steady"]["Fc_N_per_mm"]), rel=1e-12)
    for name in ("verify.md", "verify.csv", "verify.json", "study.toml", "scene.toml", "results.md"):
        assert (out / name).is_file(), name
    assert json.loads((out / "verify.json").read_text()) == rep
    # resume: the same command again runs nothing (no summary rewritten, no CPU time added)
    # and reports the same numbers
    stamps = _stamps(out)
    cpu = {d.name: json.loads((d / "case.json").read_text())["cpu_s"] for d in (out / "cases").iterdir()}
    assert len(stamps) == 4
    assert main(argv) == 0
    again = json.loads(capfd.readouterr().out)
    assert _stamps(out) == stamps
    assert {d.name: json.loads((d / "case.json").read_text())["cpu_s"]
            for d in (out / "cases").iterdir()} == cpu
    assert again["outputs"] == rep["outputs"] and again["levels"] == rep["levels"]
    # the same folder with another scene is the study runner's refusal of a changed case
    other = load_scene(tiny_scene).replace(tool={"friction": 0.1})
    path = tmp_path / "tiny.toml"
    path.write_text(other.to_toml())
    assert main(["verify", str(path), "--out", str(out), "--levels", "3"]) == 2
    err = capfd.readouterr().err
    assert "made by another version" in err and "friction" in err
    assert _stamps(out) == stamps
