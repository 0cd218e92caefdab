"""Every tutorial runs on its quick settings and gets its key numbers right.

Like scikit-fem's ``tests/test_examples.py``: each tutorial computes at module level and collects
the numbers it teaches in a ``key_numbers`` dict; here it is run in-process as a script
(``runpy.run_path(..., run_name="__main__")``, so its plots are drawn too) with
``PFEM_TUTORIAL_QUICK=1``, and those numbers are checked against their closed forms or references
with tolerances justified beside each check. One process for all seven (≈ 25 s) shares the compiled
kernels instead of loading them seven times.
"""

import json
import math
import pathlib
import runpy

import matplotlib

matplotlib.use("Agg")  # before pyplot is imported: the tutorials draw headless here
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

TUTORIALS = pathlib.Path(__file__).resolve().parents[1] / "tutorials"
# AISI 4340 of the paper's Tables 1–2, written out so the checks do not read the code they test
E, NU, RHO = 200500.0, 0.3, 7.9e-9           # MPa, -, t/mm³
A, B, N_JC, C_JC = 792.0, 510.0, 0.26, 0.014
MU = E / (2 * (1 + NU))


def run_tutorial(name, tmp_path, monkeypatch, n_figures, n_png=None):
    """Run tutorials/<name>.py as a script in tmp_path; return its ``key_numbers``.

    The tutorials' figure convention: each figure is drawn in the cell of the section it belongs
    to, written as a PNG and left open (Jupyter shows it under that cell, sphinx-gallery's scraper
    captures it there), so after the run exactly ``n_figures`` figures are open.
    """
    monkeypatch.setenv("PFEM_TUTORIAL_QUICK", "1")
    monkeypatch.setenv("PFEM_TUTORIAL_OUT", str(tmp_path))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("PYVISTA_OFF_SCREEN", "true")
    monkeypatch.chdir(tmp_path)
    plt.close("all")
    try:
        scope = runpy.run_path(str(TUTORIALS / f"{name}.py"), run_name="__main__")
        assert len(plt.get_fignums()) == n_figures, plt.get_fignums()
    finally:
        plt.close("all")
    n_png = n_figures if n_png is None else n_png
    assert len(list(tmp_path.glob("**/*.png"))) >= n_png, sorted(tmp_path.glob("**/*.png"))
    return scope["key_numbers"]


def test_tutorial_lines_fit_in_100_columns():
    """Code and prose wrap at 100 characters (a Markdown table row cannot wrap: it is exempt)."""
    long = [f"{path.name}:{k}" for path in sorted(TUTORIALS.glob("[0-9][0-9]_*.py"))
            for k, line in enumerate(path.read_text().splitlines(), 1)
            if len(line) > 100 and not line.startswith("# |")]
    assert not long


def rel(a, b):
    return abs(a - b) / abs(b)


def test_01_material_point(tmp_path, monkeypatch):
    k = run_tutorial("01_material_point", tmp_path, monkeypatch, 1)
    # the static room-temperature curve is A + B εⁿ: pure arithmetic, round-off only
    assert rel(k["sigma_static_eps_0.5"], A + B * 0.5 ** N_JC) < 1e-12
    # yield onset at von Mises = A: γ_y = A/(√3 μ) up to the finite-strain term O(γ_y²) ≈ 4e-5
    assert rel(k["gamma_yield"], A / (math.sqrt(3) * MU)) < 1e-4
    # on the yield surface ‖s‖ = √(2/3) σ_JC (return-mapping tolerance 1e-12 relative)
    assert rel(k["norm_s_final"], math.sqrt(2 / 3) * k["flow_stress_final"]) < 1e-9
    # ė^p ≈ γ̇/√3: the elastic share of the rate (hardening H/3μ ≈ 1e-3) is all it misses
    assert rel(k["eps_p_rate_final"], k["gamma_rate"] / math.sqrt(3)) < 2e-3
    # the flow stress at the end includes the rate gain (1 + C ln(1 + ė)) over the static curve
    assert k["flow_stress_final"] > (A + B * 0.5 ** N_JC) * (1 + C_JC * math.log(5e3))


def test_02_volumetric_locking(tmp_path, monkeypatch):
    k = run_tutorial("02_volumetric_locking", tmp_path, monkeypatch, 2)
    ref = k["reference"]
    assert ref == 16.4326
    mixed, irr = np.array(k["tip_mixed"]), np.array(k["tip_irreducible"])
    assert k["ns"] == [4, 8, 16, 32]
    # recorded values (a direct linear solve: reproducible to round-off; printed to 4 decimals)
    np.testing.assert_allclose(mixed, [9.8604, 13.4297, 15.3678, 16.0780], atol=1e-4)
    # the mixed element converges to the reference: monotone from below, 2.2 % at n = 32, at an
    # observed rate between first and second order (pre-asymptotic P1: 1.1, 1.5, 1.6)
    err = (ref - mixed) / ref
    assert np.all(err > 0) and np.all(np.diff(err) < 0) and err[-1] < 0.03
    assert 1.0 < min(k["mixed_rates"]) and max(k["mixed_rates"]) < 2.2
    # the irreducible element locks: below a third of the answer, and refinement barely helps
    assert np.all(irr < ref / 3) and irr[-1] - irr[0] < 0.05 * ref
    # M_stab has exactly the constants in its kernel; the PPP pressure is the smoother one
    assert k["stab_zero_eigenvalues"] == 1
    assert k["pressure_mixed_range"] < k["pressure_irreducible_range"]


def test_03_explicit_vs_implicit(tmp_path, monkeypatch):
    k = run_tutorial("03_explicit_vs_implicit", tmp_path, monkeypatch, 2)
    # Eq. 69 with C = 0.8 and the shortest particle distance of the 4 × 4 crossed mesh
    # (half a cell diagonal, 0.25/√2 mm): pure arithmetic
    l_min = 0.25 / math.sqrt(2)
    assert rel(k["min_distance"], l_min) < 1e-12
    assert rel(k["h_paper"], 0.8 * l_min / math.sqrt(E / RHO)) < 1e-12
    # homogeneous plane-strain flow: |F| = (2/√3) σ_JC(ēᵖ, ė^p) × width; 1 % covers the elastic
    # compressibility (J ≠ 1) and the element-mean state (measured 0.15 %); and it has yielded
    assert rel(k["force_explicit_end"], k["force_plastic_estimate"]) < 1e-2
    assert abs(k["force_explicit_end"]) > 2 / math.sqrt(3) * A
    # implicit force error against the explicit run falls with the step, faster than first order
    # (4× the steps: measured 2.9e-2 → 2.6e-3)
    ferr = np.array(k["implicit_force_error"])
    assert np.all(np.diff(ferr) < 0) and ferr[0] / ferr[-1] > 4.0
    # period ratios on their closed forms. The zero crossings are interpolated linearly between
    # steps over 4 periods: measured within 1.2e-3; the two formulas differ by 0.08 at ωh = 0.8
    # and 0.28 at 1.5, so swapping them (or the consistent/lumped mass) fails by far
    wh = np.array(k["omega_h"])
    cd, tr = np.array(k["period_ratio_explicit"]), np.array(k["period_ratio_implicit"])
    np.testing.assert_allclose(cd, wh / (2 * np.arcsin(wh / 2)), atol=2e-3)
    np.testing.assert_allclose(tr, wh / (2 * np.arctan(wh / 2)), atol=2e-3)
    assert np.all(cd < 1.0) and np.all(tr > 1.0)


def test_04_tool_contact(tmp_path, monkeypatch):
    k = run_tutorial("04_tool_contact", tmp_path, monkeypatch, 2)
    assert k["grad_error_median"] < 1e-10           # n = ∇g away from the region seams
    F_lin = k["F_linear"]
    assert rel(F_lin, E / (1 - NU ** 2) * 1e-3 / 1.0 * 0.5) < 1e-12
    exp = "explicit (predictor-corrector)"
    # explicit: the elastic solution up to the finite-strain term O(δ/L) = 1e-3 (measured 1.4e-3),
    # with the nodes exactly on the tool surface
    assert rel(k["F_c"][exp], F_lin) < 3e-3
    assert k["max_penetration"][exp] <= 1e-12
    penalty = [name for name in k["F_c"] if name.startswith("implicit")]
    assert len(penalty) == 3
    for name in penalty:
        # penalty: F_c = F_lin / (1 + E'H h²/(L s Σm)), the same O(δ/L) (measured ≤ 6e-4)
        assert rel(k["F_c"][name], k["F_penalty_closed_form"][name]) < 3e-3, name
    for name in [exp] + penalty:
        # quasi-static at the end: the tool force balances the support reaction
        assert abs(k["F_c"][name] - k["reaction"][name]) < 3e-3 * F_lin, name
    # stiffer penalty: less penetration, force closer to the elastic one (s = 1 gives 16 %)
    pen = [k["max_penetration"][n] for n in penalty]
    force = [k["F_c"][n] for n in penalty]
    assert pen[0] > pen[1] > pen[2] > 0 and force[0] < force[1] < force[2] < F_lin
    assert force[0] < 0.2 * F_lin


def test_05_pfem_remeshing(tmp_path, monkeypatch):
    k = run_tutorial("05_pfem_remeshing", tmp_path, monkeypatch, 3)
    # area (mass) kept to round-off: ~3000 element areas of relative round-off 1e-16 each
    assert abs(k["area_cdt_rel"]) < 1e-13
    assert abs(k["remesh_rel_area_change"]) < 1e-13
    assert k["n_cycles"] == 20 and k["cycles_max_rel_area_change"] < 1e-13
    # the alpha shape bridges the gap: 0.68 % of added area, far above round-off
    assert k["alpha_elements_outside"] > 0 and k["area_alpha_added"] > 1e-3 * k["area_enclosed"]
    # closest-point transfer copies values (a subset, no averaging); P1 transfer of a linear T
    # field is exact (T ≈ 700 K, round-off 1e-13 K)
    assert k["n_inserted"] > 0
    assert set(k["eps_p_after"]) <= set(k["eps_p_before"])
    assert k["T_transfer_error"] < 1e-9


def test_06_orthogonal_cut(tmp_path, monkeypatch):
    # five figures of PNGs and the animation of the chip forming (its figure left open, a GIF too)
    k = run_tutorial("06_orthogonal_cut", tmp_path, monkeypatch, 6, n_png=5)
    from PIL import Image
    with Image.open(tmp_path / "06_chip.gif") as gif:
        assert gif.n_frames == 5                      # the run's frames: every TRAVEL / 4
    assert k["travel_mm"] == 0.01 and list(k["steady"]) == ["implicit"]
    fc, ff = k["steady"]["implicit"]
    fc_paper, ff_paper = k["paper"]["implicit"]
    assert (fc_paper, ff_paper) == (180.2, 61.3)
    # The demo cut is 0.01 mm on a coarse mesh, the paper's 1 mm on ~5700 particles: the tutorial
    # promises the right order of magnitude for F_c (measured 0.78 of the paper) and a feed force
    # that is still building up (measured 5.8 N), not Table 6.
    assert 0.5 * fc_paper < fc < 1.5 * fc_paper
    assert 0.0 <= ff < min(fc, ff_paper)
    # the cadences are exact: 2500 steps/mm and a remesh every 0.002 mm, except on the final step
    # (the run ends on the state of its last frame, not on a fresh mesh of it)
    assert k["steps"]["implicit"] == 25
    assert k["remeshes"]["implicit"] == round(k["travel_mm"] / k["remesh_every_mm"]) - 1
    # PFEM remeshing keeps the area to round-off (keep_boundary), inserts particles in the shear
    # zone, and no particle ends inside the tool
    assert k["max_rel_area_change"]["implicit"] < 1e-12
    start, end = k["particles"]["implicit"]
    assert end > start
    assert k["max_penetration_mm"]["implicit"] < 1e-3
    # the chip root yields (von Mises ≥ A) but stays below σ_JC at ε = 2, ė = 1e6 1/s, T_room
    vm = k["max_von_mises_MPa"]["implicit"]
    assert A < vm < (A + B * 2 ** N_JC) * (1 + C_JC * math.log(1 + 1e6))
    # the deliberately crippled Newton (1 iteration, no cuts) fails and says so
    assert k["failure_demo_failed"]
    assert set(k["study_steady"]) == {500, 1000}
    for fc_n, _ in k["study_steady"].values():
        assert 0.5 * fc_paper < fc_n < 1.5 * fc_paper


def test_07_solution_verification(tmp_path, monkeypatch):
    k = run_tutorial("07_solution_verification", tmp_path, monkeypatch, 1)
    # the made-up sequence 180 + 900 h at R = √2: closed-form order and limit, to round-off
    # (ε ≈ 1.5 of values ≈ 184: cond ≈ 1e2, so 1e-12 is a hundred times the round-off bound)
    assert abs(k["synthetic_order"] - 1.0) < 1e-12
    assert abs(k["synthetic_extrapolated"] - 180.0) < 1e-10
    # order 1 is the formal order (F_s 1.25), order 2 is not (F_s 3); both bars hold the error
    assert k["synthetic_fs"] == {1.0: 1.25, 2.0: 3.0} and k["synthetic_bar_covers"]
    # quick mode: the demo's mesh and the two coarser √2 levels (k = +3 is refused by the bounds)
    np.testing.assert_allclose(k["levels_h_min_mm"], [0.01, 0.01 * math.sqrt(2), 0.02],
                               rtol=1e-15)
    assert all(c > 0 for c in k["levels_cpu_s_per_mm"])
    # the finest level's values are its own run's summary
    summary = json.loads((pathlib.Path(k["folder"]) / "cases" / k["finest_case"] / "run"
                          / "summary.json").read_text())
    assert k["outputs"]["Fc_N_per_mm"]["value"] == summary["steady"]["Fc_N_per_mm"]
    assert k["outputs"]["Tmax_K"]["value"] == summary["max_temperature_K"]
    for key in ("Fc_N_per_mm", "Ff_N_per_mm", "Tmax_K"):
        assert math.isfinite(k["outputs"][key]["error_bar"]) and k["outputs"][key]["error_bar"] > 0
    # 0.012 mm forms no chip: no value, and no recommendation within 2 % on so short a cut
    assert k["outputs"]["chip_thickness_mm"]["value"] is None
    assert k["recommended"]["h_min_mm"] is None and "no level meets 2 %" in k["recommended"]["reason"]
    # the implicit step check ran the finest level at twice 2500 steps per mm
    assert k["step_check"]["state"] == "done" and k["step_check"]["steps_per_mm"] == 5000.0
