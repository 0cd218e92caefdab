"""The page of the paper's study (validation/paper/paper_tables.py) from a small fake set of study tables.

A few rows per study, written into tmp_path: Table 4 as a study folder (results.csv with the force
names of before issue 12, and final frames for the chip outlines), the others as the committed
copies of ``studies/``; with a failed case, a case not run yet and cases missing from the tables.
The numbers are chosen so that the model's prediction, its error and the crossover are known.
"""

import csv
import shutil
from pathlib import Path

import numpy as np

import pytest
from conftest import validation_script

ROOT = Path(__file__).resolve().parents[1]
COLUMNS = ("case", "scheme", "speed_m_s", "overrides", "state", "travel_mm", "steps",
           "newton_per_step", "thermal_per_step", "wall_s", "solve_s", "contact_s", "remesh_s",
           "output_s", "cpu_s", "particles_start", "particles_end", "Fc_N_per_mm",
           "Ff_N_per_mm", "max_temperature_K", "max_von_mises_MPa", "max_strain_rate_1_s", "cause")


def _module():
    return validation_script("paper_tables")


def _row(case, scheme, speed, state="done", travel=1.0, **kw):
    r = {"case": case, "scheme": scheme, "speed_m_s": speed if state == "done" else "", "state": state,
         "travel_mm": travel if state == "done" else "", "overrides": kw.pop("overrides", f"cut.travel_mm={travel}")}
    r.update(kw)
    return r


def _write(path, rows, old_names=False):
    cols = [c.replace("_N_per_mm", "_N") if old_names else c for c in COLUMNS]
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([r.get(c, "") for c in COLUMNS])


def _frame(run_dir, lift):
    """A final frame of a few triangles (a block and a 'chip' ``lift`` mm high) and its collection."""
    from pfem_skfem.io.vtk import write_vtu

    frames = run_dir / "frames"
    frames.mkdir(parents=True)
    x = np.array([[0.0, 0.3], [1.0, 0.3], [1.0, 0.5], [0.0, 0.5], [0.8, 0.5 + lift]])
    tri = np.array([[0, 1, 2], [0, 2, 3], [3, 2, 4]])
    write_vtu(frames / "frame_000000.vtu", x, tri, {}, {})
    (frames / "frame.pvd").write_text(
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1"><Collection>'
        '<DataSet timestep="1e-4" group="" part="0" file="frame_000000.vtu" /></Collection></VTKFile>\n')


@pytest.fixture()
def page(tmp_path):
    mod = _module()
    out = tmp_path / "results"
    # Table 4: a study folder (old force names); 1 m/s implicit failed, 10 m/s both done, the rest missing
    t4 = tmp_path / "studies" / "t4"
    (t4 / "study.toml").parent.mkdir(parents=True)
    (t4 / "study.toml").write_text('[study]\nname = "paper_table4"\n')
    _write(t4 / "results.csv", [
        _row("aisi4340_1_explicit", "explicit", 1.0, steps=20000, wall_s=1000, cpu_s=950, Fc_N_per_mm=190.0,
             Ff_N_per_mm=45.0),
        _row("aisi4340_1_implicit", "implicit", "", state="failed",
             cause="NewtonDivergence: step 17 did not converge"),
        _row("aisi4340_10_explicit", "explicit", 10.0, steps=2000, wall_s=250, solve_s=150, contact_s=50,
             remesh_s=30, output_s=10, cpu_s=240, Fc_N_per_mm=181.0, Ff_N_per_mm=60.0,
             max_temperature_K=930, max_von_mises_MPa=1460, max_strain_rate_1_s=1.1e6),
        _row("aisi4340_10_implicit", "implicit", 10.0, steps=2500, wall_s=400, solve_s=350, contact_s=10,
             remesh_s=30, output_s=5, cpu_s=390, newton_per_step=6.0, Fc_N_per_mm=182.0, Ff_N_per_mm=61.0,
             max_temperature_K=925, max_von_mises_MPa=1450, max_strain_rate_1_s=1.0e6),
    ], old_names=True)
    _frame(t4 / "cases" / "aisi4340_10_explicit" / "run", 0.3)
    _frame(t4 / "cases" / "aisi4340_10_implicit" / "run", 0.25)
    # Table 5: a committed copy; explicit - implicit = 150, 50, -50 s at 20, 25, 30 m/s: crossover 27.5
    t5 = [_row("aisi4340_23_explicit", "explicit", "", state="pending")]
    for v, we in ((20, 300), (25, 200), (30, 100)):
        t5 += [_row(f"aisi4340_{v}_explicit", "explicit", float(v), travel=0.5, steps=1500, wall_s=we, cpu_s=we,
                    Fc_N_per_mm=183.0, Ff_N_per_mm=61.0),
               _row(f"aisi4340_{v}_implicit", "implicit", float(v), travel=0.5, steps=1250, wall_s=150, cpu_s=140,
                    newton_per_step=6.0, Fc_N_per_mm=183.5, Ff_N_per_mm=61.5)]
    _write(out / "studies" / "paper_table5.csv", t5)
    # Table 3: 2500 steps done, 5000 not run yet, the others missing
    _write(out / "studies" / "paper_table3.csv", [
        _row("aisi4340_20_implicit_steps_per_mm-2500", "implicit", 20.0, steps=2500, wall_s=3600, cpu_s=3500,
             overrides="cut.travel_mm=1.0 output.plots=False implicit.steps_per_mm=2500", newton_per_step=6.0),
        _row("aisi4340_20_implicit_steps_per_mm-5000", "implicit", "", state="pending",
             overrides="cut.travel_mm=1.0 output.plots=False implicit.steps_per_mm=5000")])
    # locking: the explicit pair done (+10 % F_c), the implicit cases missing
    _write(out / "studies" / "paper_locking.csv", [
        _row("aisi4340_10_explicit_formulation-mixed", "explicit", 10.0, steps=2000, wall_s=500, cpu_s=450,
             overrides="cut.travel_mm=1.0 output.plots=False scheme.formulation=mixed",
             Fc_N_per_mm=180.0, Ff_N_per_mm=60.0),
        _row("aisi4340_10_explicit_formulation-irreducible", "explicit", 10.0, steps=2100, wall_s=500, cpu_s=450,
             overrides="cut.travel_mm=1.0 output.plots=False scheme.formulation=irreducible",
             Fc_N_per_mm=198.0, Ff_N_per_mm=60.6)])
    text = mod.build([t4], out)
    return mod, out, text


def _sec(text, title):
    """The part of the page under the heading ``title`` (up to the next heading)."""
    part = text.split("\n" + title, 1)[1]
    return part.split("\n#", 1)[0]


def _line(text, start):
    hits = [ln for ln in text.splitlines() if ln.startswith(start)]
    assert len(hits) == 1, (start, hits)
    return hits[0]


def test_rows_measured_pending_failed(page):
    mod, out, text = page
    # measured: our number, the paper's beside it
    row = _line(_sec(text, "### Table 5"), "| 25 | explicit | done |")
    assert "| 1500 (43456) |" in row and "| 0.056 (0.5) |" in row
    # a case in the table not run yet, and one missing from it: both pending, the paper's value shown
    assert _line(_sec(text, "### Table 5"), "| 23 | explicit |").startswith("| 23 | explicit | pending | pending (45725) | pending (0.51) |")
    assert _line(_sec(text, "### Table 4"), "| 3 | explicit |").startswith("| 3 | explicit | pending | pending (754218) | pending (11.8) |")
    assert _line(text, "| 15000 |").startswith("| 15000 | pending | pending (2.58) |")
    # failed: its cause, and the paper's value
    row = _line(_sec(text, "### Table 4"), "| 1 | implicit |")
    assert "failed: NewtonDivergence: step 17 did not converge" in row and "(0.96)" in row
    # header counts: 3 of Table 4 + 6 of Table 5, 1 of Table 3, 2 of the locking runs
    assert "**Measured: 9 of the paper's 34 runs** (Table 4: 3 of 18, Table 5: 6 of 16)" in text
    assert "**Table 3: 1 of 4**, **locking: 2 of 4**; 1 failed" in text
    # the old force names of Table 4's folder are read (and the copy renamed): Table 6, 10 m/s
    assert "| 10 | 182.0 (180.2) | 181.0 (179.7) | 0.55 (0.28) | 61.0 (61.3) | 60.0 (59.6) |" in text
    assert "Fc_N_per_mm" in (out / "studies" / "paper_table4.csv").read_text().split("\n")[0]
    # Table 3's measured row, the locking excess, the field maxima
    assert _line(text, "| 2500 |").startswith("| 2500 | done | 1.000 (0.97) |")
    assert "| explicit | +18.0 N/mm, +10.0 % (≈+10 N/mm, +6 %) |" in text
    assert "| 10 | explicit | 1460 (1344) | 930 (920) |" in text
    assert "10 m/s: 10 MPa (paper 2), 5 K (paper 30)" in text


def test_totals_are_the_sums_of_the_rows(page):
    mod, out, text = page
    t4 = [1000, 250, 400]
    t5 = [300, 150, 200, 150, 100, 150]
    w34 = sum(t4 + t5) / 3600
    c34 = (950 + 240 + 390 + 300 + 140 + 200 + 140 + 100 + 140) / 3600
    assert f"**{w34:.2f} h of wall time, {c34:.2f} h of CPU time** over the 9 measured" in text
    every = (sum(t4 + t5) + 3600 + 1000) / 3600
    assert f"with Table 3 and the locking runs: {every:.2f} h of wall" in text
    # the paper's time of the same runs: 1 m/s explicit + the 10 m/s pair, and Table 5's three pairs
    paper = 37.47 + 3.53 + 0.87 + (0.57 + 0.43) + (0.50 + 0.46) + (0.33 + 0.43)
    assert f"(the paper: {paper:.2f} h for those runs, **88.75 h** for all 34)" in text
    runs5 = mod.runs("paper_table5", {"rows": mod.read_table(out / "studies" / "paper_table5.csv")})
    w, c, p, n = mod.totals(runs5)
    assert n == 6 and w == pytest.approx(sum(t5) / 3600) and p == pytest.approx(0.57 + 0.43 + 0.50 + 0.46 + 0.33 + 0.43)


def test_predictor_error_is_predicted_minus_measured_over_measured(page):
    mod, out, text = page
    # fitted to Table 4's 10 m/s pair: explicit (150 + 50) s / 2000 steps = 0.1 s per step, 2000 steps
    # per mm at 10 m/s, remesh + output 40 s per mm; at 25 m/s and 0.5 mm: (0.1 * 2000 * 10/25 + 40) * 0.5
    # = 60 s against 200 s measured: -70 %; implicit 400 s per mm: 200 s against 150 s: +33.3 %
    assert mod.predictor_error(60.0, 200.0) == pytest.approx(-0.7)
    assert "fitted to paper_table4's 10 m/s pair" in text
    assert _line(_sec(text, "### Table 5"), "| 25 | explicit | done |").endswith("| 0.017 | -70.0 % |")
    assert _line(_sec(text, "### Table 5"), "| 25 | implicit | done |").endswith("| 0.056 | +33.3 % |")
    # the fitted explicit run itself: (0.1 * 2000 + 40) s = 240 s, the sum of its phases, against its
    # wall time of 250 s (the model misses what is outside the phases): -4 %
    assert _line(_sec(text, "### Table 4"), "| 10 | explicit | done |").endswith("| 0.067 | -4.0 % (fitted) |")
    preds, _, _ = mod.predictions({s: mod.runs(s, {"rows": mod.read_table(out / "studies" / f"{s}.csv")})
                                   for s in mod.STUDIES})
    assert preds[("paper_table5", (25, "explicit"))] == pytest.approx(60.0)
    assert preds[("paper_table4", (1, "implicit"))] == pytest.approx(400.0)


def test_crossover_by_linear_interpolation(page):
    mod, out, text = page
    assert mod.crossover([20, 25, 30], [150, 50, -50]) == pytest.approx(27.5)
    assert mod.crossover([30, 20, 25], [-50, 150, 50]) == pytest.approx(27.5)  # any order
    assert mod.crossover([10, 20], [100.0, 0.0]) == 20.0
    assert mod.crossover([10, 20], [100.0, 10.0]) is None
    assert "the measured explicit − implicit wall time changes sign at **27.5 m/s**" in text
    assert "Table 4: no change of sign at the 1 measured speed (10 m/s)" in text


def test_figures_are_written(page):
    mod, out, text = page
    for name in ("forces_vs_speed.png", "wall_time_vs_speed.png", "table3_time_vs_steps.png",
                 "chip_outlines_paper_table4.png"):
        path = out / "figures" / name
        assert path.is_file() and path.stat().st_size > 1000 and path.read_bytes()[:4] == b"\x89PNG", name
        assert f"figures/{name}" in text
    # Table 5 has no run folders: no chip figure, and the page says why
    assert not (out / "figures" / "chip_outlines_paper_table5.png").exists()
    assert "Table 5: not available — the chip outlines come from the run folders" in text
    assert "Table 4: 1 speed, from the final state of each run" in text
    # the outlines of the runs given are kept as small CSVs; with the folders gone, the figure is
    # drawn again from them, the same segments
    kept = sorted((out / "studies" / "outlines" / "paper_table4").glob("*.csv"))
    assert kept and all(p.stat().st_size < 200_000 for p in kept)
    edges, tool = mod.read_outline(kept[0])
    # of the fixture's five boundary edges only x = 0, y 0.3 -> 0.5 lies in the window
    # (-1.2, 0.4) x (0.2, 2.0) mm about the tip (x = 0: the frame has no tool)
    assert tool is None
    np.testing.assert_allclose(edges, [[[0.0, 0.3], [0.0, 0.5]]], atol=1e-5)
    again = out.parent / "again"
    shutil.copytree(out / "studies", again / "studies")
    mod.build([], again)
    assert (again / "figures" / "chip_outlines_paper_table4.png").is_file()


def test_overrides_with_spaces():
    mod = _module()
    got = mod.parse_overrides("cut.travel_mm=0.5 output.steady_window_mm=[0.25, 0.5] output.plots=False")
    assert got == {"cut.travel_mm": "0.5", "output.steady_window_mm": "[0.25, 0.5]", "output.plots": "False"}


def test_predict_seconds_is_speed_model():
    """The helper the page uses (validation/common.py) is the model of ``speed_model``, at any travel."""
    common = validation_script("common")
    predict_seconds, speed_model = common.predict_seconds, common.speed_model

    e = {"speed_m_s": 10, "steps": 2000, "travel_mm": 1.0,
         "wall_s": {"solve": 150.0, "contact": 50.0, "remesh": 30.0, "output": 10.0, "total": 250.0}}
    i = {"speed_m_s": 10, "steps": 2500, "travel_mm": 1.0,
         "wall_s": {"solve": 350.0, "contact": 10.0, "remesh": 30.0, "output": 5.0, "total": 400.0}}
    rows, _ = speed_model(e, i)
    for r in rows:
        pi, pe = predict_seconds(e, i, r["speed_m_s"], 1.0)
        assert pi / 3600 == pytest.approx(r["implicit_h"]) and pe / 3600 == pytest.approx(r["explicit_h"])
        assert predict_seconds(e, i, r["speed_m_s"], 0.5) == pytest.approx((pi / 2, pe / 2))


def test_the_mesh_error_bar_of_the_paper_mesh_goes_beside_its_value(tmp_path):
    """converged_reference.csv's paper-mesh rows give the relative bar, printed as ``± x %``
    after the value and before the paper's; other levels, unfinished rows and other speeds
    give none, and a pending cell is left as it is."""
    pt = _module()
    path = tmp_path / "converged_reference.csv"
    cols = ("study", "speed_m_s", "scheme", "output", "paper_mesh", "state", "value", "error_bar")
    rows = [("mc10", "10.0", "explicit", "Fc_N_per_mm", "True", "done", "180.0", "1.8"),
            ("mc10", "10.0", "explicit", "Fc_N_per_mm", "False", "done", "179.0", "0.5"),
            ("mc10", "10.0", "implicit", "Fc_N_per_mm", "True", "running", "181.0", "9.0"),
            ("mc10", "10.0", "explicit", "Ff_N_per_mm", "True", "done", "60.0", "")]
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows([cols, *rows])
    bars = pt.mesh_error_bars(path)
    assert set(bars) == {(10.0, "explicit", "Fc_N_per_mm")}
    assert bars[(10.0, "explicit", "Fc_N_per_mm")]["rel"] == pytest.approx(0.01, rel=1e-12)
    assert pt.with_bar("181.6 (179.7)", bars, 10, "explicit", "Fc_N_per_mm") == "181.6 ±1.0 % (179.7)"
    assert pt.with_bar("183.7", bars, 10, "explicit", "Fc_N_per_mm") == "183.7 ±1.0 %"
    assert pt.with_bar("181.6 (179.7)", bars, 10, "implicit", "Fc_N_per_mm") == "181.6 (179.7)"
    assert pt.with_bar("181.6 (179.7)", bars, 13, "explicit", "Fc_N_per_mm") == "181.6 (179.7)"
    assert pt.with_bar("pending (179.7)", bars, 10, "explicit", "Fc_N_per_mm") == "pending (179.7)"
    assert pt.mesh_error_bars(tmp_path / "absent.csv") == {}


def test_a_table3_run_that_models_self_contact_is_marked():
    """A Table 3 row whose overrides turn on self-contact gets ‡ and the footnote; one without, neither."""
    pt = _module()
    row = {"state": "done", "wall_s": 3600.0, "cpu_s": 3500.0, "steps": 15000, "newton_per_step": 3.0,
           "thermal_per_step": 2.0, "Fc_N_per_mm": 182.0, "Ff_N_per_mm": 61.0,
           "overrides": "cut.travel_mm=1.0 output.plots=False physics.self_contact=True implicit.steps_per_mm=15000"}
    marked = pt.table3_table([pt.Run("paper_table3", 15000, {"wall_h": 2.58}, row, None)])
    assert marked[2].startswith("| 15000 ‡ | done | 1.000 (2.58) |")
    assert "‡: with `[physics] self_contact = true`" in marked[-1]
    plain = dict(row, overrides="cut.travel_mm=1.0 output.plots=False implicit.steps_per_mm=15000")
    lines = pt.table3_table([pt.Run("paper_table3", 15000, {"wall_h": 2.58}, plain, None)])
    assert lines[2].startswith("| 15000 | done |") and "‡" not in lines[-1]
