"""Richardson extrapolation and the GCI (``pfem_skfem/verify/richardson.py``, issue 15 item 1; its
command line ``validation/verification/richardson.py``).

Every sequence here is an exact power law f(h) = f0 + C h^p sampled in floating point, so the
recovered order and limit must equal p and f0 to round-off. The tolerance is the round-off bound
of the procedure, not a guess (:func:`_tolerances`): each sampled value carries an error of about
one ulp of max|f| (``pow`` and the addition), each difference ε of two levels about two, so the
ratio ε32/ε21 is known to a relative 4·EPS·cond with cond = max|f| / min|ε|. The order solves
L(p) = ln(ε32/ε21) with L'(p) ≥ min(ln r21, ln r32) (proved in ``richardson._order``), so
|Δp| ≤ 4·EPS·cond / min ln r; a factor 4 more covers the logarithms of the iteration and its
stopping test (4·EPS·p). The limit f0 = f1 − ε21/(r21^p − 1) then inherits the error of ε21 and of
p through ∂f0/∂p = ε21 r21^p ln r21 / (r21^p − 1)². On the well-conditioned sequences (cond ~ 10)
this is ~1e-14; on the cutting-like ones (182 N/mm changing by a few percent, cond ~ 1e3-1e5) it
is 1e-12-1e-10, and the measured errors are 3-100× below it.
"""

import importlib
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import validation_script

ROOT = Path(__file__).resolve().parents[1]
EPS = np.finfo(float).eps


# the module: ``pfem_skfem.verify.richardson`` as an attribute is the function the package re-exports
rich = importlib.import_module("pfem_skfem.verify.richardson")

SQRT2 = math.sqrt(2.0)


def _tolerances(h, f, p):
    """Round-off bounds of the recovered (p, f0) of the finest three levels (module docstring)."""
    i = np.argsort(h)
    h, f = np.asarray(h, float)[i], np.asarray(f, float)[i]
    eps = np.diff(f)[:2]
    r = h[1:3] / h[:2]
    cond = np.abs(f).max() / np.abs(eps).min() + 1.0
    tol_p = 16.0 * EPS * cond / np.log(r).min() + 4.0 * EPS * p
    rp = r[0] ** p
    tol_f0 = (8.0 * EPS * np.abs(f).max() * (1.0 + 1.0 / (rp - 1.0))
              + abs(eps[0]) * rp * math.log(r[0]) / (rp - 1.0) ** 2 * tol_p)
    return tol_p, tol_f0


def _levels(h_finest, ratios):
    return h_finest * np.concatenate([[1.0], np.cumprod(ratios)])


# (f0, C, h of the finest level): a unit-scale sequence and one shaped like the paper's F_c
# (182 N/mm, ~3 % from h_min 0.004 to 0.008 mm at p = 1), with either sign of C
SCALES = [(1.0, 1.0, 0.1), (182.0, 700.0, 0.002), (61.9, -450.0, 0.002), (920.0, -2.0e6, 0.002)]


@pytest.mark.parametrize("p", [1.0, 2.0])
@pytest.mark.parametrize("r", [2.0, SQRT2])
@pytest.mark.parametrize("f0, c, h1", SCALES)
def test_constant_ratio_recovers_order_and_limit(p, r, f0, c, h1):
    h = _levels(h1, [r, r])
    f = f0 + c * h ** p
    res = rich.richardson(h, f)
    tol_p, tol_f0 = _tolerances(h, f, p)
    assert res.convergence == "monotone" and res.extrapolates
    assert res.order_method == "closed form" and res.iterations == 0   # q(p) = 0
    assert abs(res.order - p) <= tol_p, (res.order - p, tol_p)
    assert abs(res.extrapolated - f0) <= tol_f0, (res.extrapolated - f0, tol_f0)
    assert tol_p < 1e-9 and tol_f0 < 1e-9 * abs(f0)  # the bound itself is at round-off level
    np.testing.assert_allclose(res.ratios, [r, r], rtol=4 * EPS)


# (r21, r32) and how the order is solved: Celik's fixed point contracts unless one ratio is much
# larger than the other (slope about (1 - ln r32 / ln r21) / 2 at small p: -2.4 for 1.25, 3)
NON_CONSTANT = [([1.5, 4.0 / 3.0], "fixed point"), ([2.0, SQRT2], "fixed point"),
                ([SQRT2, 2.0], "fixed point"), ([1.3, 1.9], "fixed point"),
                ([3.0, 1.25], "fixed point"), ([1.25, 3.0], "brent")]


@pytest.mark.parametrize("p", [0.5, 1.0, 2.0])
@pytest.mark.parametrize("ratios, how", NON_CONSTANT)
@pytest.mark.parametrize("f0, c, h1", SCALES[:2])
def test_non_constant_ratios_recover_order_and_limit(p, ratios, how, f0, c, h1):
    h = _levels(h1, ratios)
    f = f0 + c * h ** p
    res = rich.richardson(h, f)
    tol_p, tol_f0 = _tolerances(h, f, p)
    assert res.convergence == "monotone"
    assert res.order_method == how and 0 < res.iterations <= 500
    assert abs(res.order - p) <= tol_p, (res.order - p, tol_p)
    assert abs(res.extrapolated - f0) <= tol_f0, (res.extrapolated - f0, tol_f0)


def test_levels_in_any_order_and_more_than_three_use_the_finest_three():
    h = _levels(0.002, [SQRT2] * 4)
    f = 182.0 + 700.0 * h
    ref = rich.richardson(h[:3], f[:3])
    shuffled = [3, 0, 4, 2, 1]
    res = rich.richardson(h[shuffled], f[shuffled])
    np.testing.assert_array_equal(res.h, h)
    assert res.order == ref.order and res.extrapolated == ref.extrapolated
    assert len(res.triplet_orders) == 3
    np.testing.assert_allclose(res.triplet_orders, 1.0, atol=1e-9)
    assert res.level(0.004) == 2


@pytest.mark.parametrize("r", [2.0, SQRT2])
def test_gci_of_each_level_is_celik_and_bounds_the_true_error(r):
    p, f0, c = 1.0, 182.0, 700.0
    h = _levels(0.002, [r, r, r])
    f = f0 + c * h ** p
    res = rich.richardson(h, f)
    fs = rich.SAFETY_FACTOR
    assert fs == 1.25
    # Celik's Eq. 5: e_a^21 and GCI_fine^21 of the finest level
    ea21 = abs((f[0] - f[1]) / f[0])
    assert res.approx_rel_error[0] == pytest.approx(ea21, rel=1e-12)
    assert res.gci[0] == pytest.approx(fs * ea21 / (r ** p - 1), rel=1e-9)
    np.testing.assert_allclose(res.approx_rel_error[:-1], np.abs(np.diff(f) / f[:-1]), rtol=1e-12)
    assert math.isnan(res.approx_rel_error[-1])
    # every level: GCI = F_s × its true relative error, so the true error lies inside it
    true = np.abs(f0 - f) / np.abs(f)
    np.testing.assert_allclose(res.gci, fs * true, rtol=1e-8)
    np.testing.assert_allclose(res.error_bar, fs * np.abs(f0 - f), rtol=1e-8)
    np.testing.assert_allclose(res.extrapolated_rel_error, np.abs(f0 - f) / f0, rtol=1e-8)
    assert np.all(np.abs(f - f0) < res.error_bar)
    assert res.asymptotic_ratio == pytest.approx(abs(f[0] / f[1]), rel=1e-9)


def test_celik_2008_worked_example():
    """Celik et al. (2008) Table 1, first column: 2-D cells N = 18000, 8000, 4500 (h = N^-1/2,
    r21 = 1.5, r32 = 1.333), φ = 6.063, 5.972, 5.863; printed p = 1.53, φ_ext = 6.1685,
    e_a = 1.5 %, e_ext = 1.7 %, GCI_fine = 2.2 %."""
    h = np.array([18000.0, 8000.0, 4500.0]) ** -0.5
    res = rich.richardson(h, [6.063, 5.972, 5.863])
    assert res.ratios == pytest.approx([1.5, 4 / 3], rel=1e-12)
    assert round(res.order, 2) == 1.53
    assert round(res.extrapolated, 4) == 6.1685
    assert round(100 * res.approx_rel_error[0], 1) == 1.5
    assert round(100 * res.extrapolated_rel_error[0], 1) == 1.7
    assert round(100 * res.gci[0], 1) == 2.2


@pytest.mark.parametrize("values", [[181.0, 183.0, 182.0], [182.0, 181.0, 181.5, 183.0],
                                    [61.0, 62.0, 61.5]])
def test_oscillatory_sequences_claim_no_extrapolation(values):
    h = _levels(0.002, [SQRT2] * (len(values) - 1))
    res = rich.richardson(h, values)
    assert res.convergence == "oscillatory" and not res.extrapolates
    assert res.order is None and res.extrapolated is None
    spread = max(values) - min(values)
    assert res.spread == spread
    np.testing.assert_allclose(res.error_bar, spread)
    np.testing.assert_allclose(res.gci, spread / np.abs(values))
    assert "no extrapolation" in res.message


def test_a_sign_change_among_the_coarse_levels_flags_the_whole_sequence():
    h = _levels(0.002, [2.0] * 3)
    f = list(182.0 + 700.0 * h[:3]) + [182.0]        # the coarsest level falls back
    assert rich.richardson(h, f).convergence == "oscillatory"
    assert rich.richardson(h[:3], f[:3]).convergence == "monotone"   # the trusted three


@pytest.mark.parametrize("ratios", [[2.0, 2.0], [SQRT2, SQRT2], [1.5, 4 / 3], [4 / 3, 1.5]])
def test_divergent_sequences_claim_no_extrapolation(ratios):
    h = _levels(0.002, ratios)
    # the differences grow towards the fine end: f = f0 + C h^p with p < 0
    f = 182.0 + 0.05 * h ** -0.5
    res = rich.richardson(h, f)
    assert res.convergence == "divergent" and not res.extrapolates
    np.testing.assert_allclose(res.error_bar, f.max() - f.min())
    assert "diverg" in res.message


def test_divergence_threshold_is_the_p_to_0_limit_of_the_power_law():
    """ε32/ε21 tends to ln r32 / ln r21 as p → 0: just above it a small positive order is found,
    at it the sequence counts as divergent (non-constant ratios)."""
    r21, r32 = 2.0, 1.25
    lim = math.log(r32) / math.log(r21)
    h = np.array([1.0, r21, r21 * r32])
    for rho, expect in ((lim * (1 + 1e-3), "monotone"), (lim, "divergent"), (lim * 0.99, "divergent")):
        f = np.array([10.0, 11.0, 11.0 + rho])
        res = rich.richardson(h, f)
        assert res.convergence == expect, (rho, res.convergence)
        if expect == "monotone":
            assert 0 < res.order < 0.01
            assert abs(rich._log_ratio(res.order, r21, r32) - math.log(rho)) < 1e-12


def test_noise_makes_small_differences_indeterminate_or_constant():
    h = _levels(0.002, [SQRT2, SQRT2])
    f = np.array([182.00, 182.01, 183.0])
    assert rich.richardson(h, f).convergence == "monotone"
    res = rich.richardson(h, f, noise=0.05)
    assert res.convergence == "indeterminate" and not res.extrapolates
    np.testing.assert_allclose(res.error_bar, 1.0)
    flat = rich.richardson(h, [182.0, 182.02, 181.99], noise=0.05)
    assert flat.convergence == "constant"
    np.testing.assert_allclose(flat.error_bar, 0.05)
    exact = rich.richardson(h, [5.0, 5.0, 5.0])
    assert exact.convergence == "constant" and np.all(exact.error_bar == 0.0)


@pytest.mark.parametrize("p", [1.0, 2.0])
@pytest.mark.parametrize("ratios", [[SQRT2] * 3, [2.0] * 3, [1.5, 4 / 3, 1.7], [SQRT2] * 4])
def test_least_squares_recovers_order_and_limit_of_four_or_more_levels(p, ratios):
    f0, c = 182.0, 700.0
    h = _levels(0.002, ratios)
    f = f0 + c * h ** p
    res = rich.least_squares(h, f)
    tol_p, tol_f0 = _tolerances(h, f, p)
    assert res.method == "least_squares" and res.convergence == "monotone"
    # the fit meets the data to round-off: the bound of the three-level solution, 10× for the
    # optimizer's own stopping tests (xtol = ftol = 1e-15)
    assert abs(res.order - p) <= 10 * tol_p, (res.order - p, tol_p)
    assert abs(res.extrapolated - f0) <= 10 * tol_f0, (res.extrapolated - f0, tol_f0)
    assert res.residual_std < 1e-9


def test_least_squares_of_scattered_levels_widens_the_error_bar():
    h = _levels(0.002, [SQRT2] * 4)
    clean = 182.0 + 700.0 * h
    scatter = np.array([0.05, -0.05, 0.05, -0.05, 0.05])
    res = rich.least_squares(h, clean + scatter)
    assert res.convergence == "monotone"
    assert 0.5 < res.order < 1.5 and abs(res.extrapolated - 182.0) < 0.5
    assert res.residual_std > 0.01
    assert np.all(res.error_bar >= rich.SAFETY_FACTOR * np.abs(res.extrapolated - res.values)
                  + res.residual_std - 1e-12)


def test_least_squares_claims_no_limit_of_a_trend_linear_in_log_h():
    """φ = a + b ln h (the 1 m/s feed force falls about this way, 65 → 47.5 N/mm over five levels)
    is the p → 0 limit of φ₀ + C h^p with φ₀ → ∓∞: the fit must end at its lowest order and claim
    no extrapolation, not print a φ₀ of thousands."""
    h = _levels(0.002, [SQRT2] * 4)
    res = rich.least_squares(h, 47.5 + 13.0 * np.log(h / 0.002))
    assert res.extrapolated is None or not math.isfinite(res.extrapolated)
    assert res.extrapolated is None and "reaches its bound" in res.message
    # a genuine low order above the bound is still fitted
    slow = rich.least_squares(h, 47.0 + 300.0 * h ** 0.5)
    assert slow.convergence == "monotone" and abs(slow.order - 0.5) < 1e-6


def test_least_squares_flags_oscillation_and_needs_four_levels():
    h = _levels(0.002, [SQRT2] * 3)
    assert rich.least_squares(h, [181.0, 183.0, 182.0, 184.0]).convergence == "oscillatory"
    with pytest.raises(ValueError, match="at least 4"):
        rich.least_squares(h[:3], [1.0, 2.0, 3.0])


@pytest.mark.parametrize("h, values, match", [
    ([1.0, 2.0], [1.0, 2.0], "at least 3"),
    ([1.0, 2.0, 2.0], [1.0, 2.0, 3.0], "same mesh size"),
    ([1.0, -2.0, 3.0], [1.0, 2.0, 3.0], "> 0"),
    ([1.0, 2.0, 3.0], [1.0, float("nan"), 3.0], "finite"),
    ([1.0, 2.0, 3.0], [1.0, 2.0], "same length"),
])
def test_bad_input_is_refused_with_its_reason(h, values, match):
    with pytest.raises(ValueError, match=match):
        rich.richardson(h, values)


def test_result_is_json_and_the_command_line_prints_it():
    res = rich.richardson([0.002, 0.004, 0.008], [181.1, 181.9, 183.4])
    data = json.loads(json.dumps(res.to_dict()))
    assert data["convergence"] == "monotone" and data["approx_rel_error"][-1] is None
    assert "extrapolated" in res.describe()
    out = subprocess.run([sys.executable, str(ROOT / "validation" / "verification" / "richardson.py"), "0.002:181.1",
                          "0.004:181.9", "0.008:183.4", "--json"], capture_output=True, text=True,
                         check=True).stdout
    assert json.loads(out)["extrapolated"] == pytest.approx(res.extrapolated, rel=1e-15)


# --------------------------------------------------------------------------- converged_reference.py

def _load_reference():
    return validation_script("converged_reference")


LEVELS = [(0.05, 0.2, 0.008), (0.0353553391, 0.141421356, 0.00565685425), (0.025, 0.1, 0.004),
          (0.0176776695, 0.0707106781, 0.00282842712), (0.0125, 0.05, 0.002)]
# the constructed outputs: f0 + C h^p, h = h_min (mm)
TRUTH = {"Fc_N_per_mm": (180.0, 900.0, 1.0), "Ff_N_per_mm": (62.0, -2.0e5, 2.0),
         "max_temperature_K": (930.0, -5.0e3, 1.0), "chip_thickness_mm": (0.2, 50.0, 1.5)}


def _truth(column, h):
    f0, c, p = TRUTH[column]
    return f0 + c * h ** p


def _fake_results_csv(folder, speed=10.0, done={"explicit": range(5), "implicit": (0, 1)}):
    """A study folder holding only results.csv (the study table's columns) and, per case, the
    summary.json with the chip block that the table lacks."""
    from pfem_skfem.cutting.study.table import COLUMNS

    rows = []
    for scheme in ("explicit", "implicit"):
        for k, (sf, sc, hm) in enumerate(LEVELS):
            name = f"aisi4340_{speed:g}_{scheme}_h_min_mm-{hm}"
            state = "done" if k in done[scheme] else "pending"
            row = {c: "" for c in COLUMNS}
            row.update(case=name, scheme=scheme, state=state,
                       overrides=f"mesh.spacing_fine_mm={sf} mesh.spacing_coarse_mm={sc} "
                                 f"output.steady_window_mm=[0.5, 1] output.plots=False mesh.h_min_mm={hm}")
            if state == "done":
                row.update(speed_m_s=speed, travel_mm=1.0, particles_end=1000 + k,
                           **{c: repr(_truth(c, hm)) for c in ("Fc_N_per_mm", "Ff_N_per_mm",
                                                                "max_temperature_K")})
                run = folder / "cases" / name / "run"
                run.mkdir(parents=True)
                (run / "summary.json").write_text(json.dumps(
                    {"status": "completed", "chip": {"thickness_mm": _truth("chip_thickness_mm", hm)}}))
            rows.append(row)
    folder.mkdir(parents=True, exist_ok=True)
    import csv

    with open(folder / "results.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    return rows


def test_converged_reference_recovers_the_constructed_limits_from_a_results_table(tmp_path):
    mod = _load_reference()
    folder = tmp_path / "mesh_convergence_10"
    _fake_results_csv(folder)
    res = mod.analyse(folder)
    groups = {g["scheme"]: g for g in res["groups"]}
    assert set(groups) == {"explicit", "implicit"} and groups["explicit"]["speed_m_s"] == 10.0
    h = np.array([lv[2] for lv in LEVELS])[::-1]                     # finest first
    for column, (f0, c, p) in TRUTH.items():
        o = groups["explicit"]["outputs"][column]
        assert o["levels_done"] == 5 and not o["pending"]
        cel = o["celik"]
        f = _truth(column, h)
        tol_p, tol_f0 = _tolerances(h[:3], f[:3], p)
        assert cel["convergence"] == "monotone"
        assert abs(cel["order"] - p) <= tol_p and abs(cel["extrapolated"] - f0) <= tol_f0, column
        # the error bar of the paper's mesh (h_min 0.004, the coarsest of the finest three)
        paper = o["paper_mesh_level"]
        assert paper["h_min_mm"] == 0.004 and paper["value"] == pytest.approx(_truth(column, 0.004))
        assert paper["error_bar"] == pytest.approx(1.25 * abs(c) * 0.004 ** p, rel=1e-7)
        assert paper["gci"] == pytest.approx(paper["error_bar"] / abs(paper["value"]), rel=1e-12)
        # the least-squares fit of all five levels finds the same limit
        ls = o["least_squares"]
        assert ls["convergence"] == "monotone" and abs(ls["extrapolated"] - f0) <= 10 * tol_f0
        np.testing.assert_allclose(o["triplet_orders"], p, atol=1e-6)
        # the implicit scheme has two levels done of five: pending, its values kept
        imp = groups["implicit"]["outputs"][column]
        assert imp["pending"] and imp["celik"] is None and imp["levels_done"] == 2
        assert [lv["state"] for lv in imp["levels"]] == ["pending"] * 3 + ["done"] * 2
    assert groups["explicit"]["outputs"]["Fc_N_per_mm"]["paper_value"] == 179.7
    assert groups["implicit"]["outputs"]["max_temperature_K"]["paper_value"] == 920.0


def test_converged_reference_writes_the_page_with_pending_levels(tmp_path):
    mod = _load_reference()
    folder = tmp_path / "mesh_convergence_10"
    _fake_results_csv(folder)
    out = tmp_path / "results"
    assert mod.main([str(folder), "--out-dir", str(out)]) == 0
    md = (out / "converged_reference.md").read_text()
    assert "## 10 m/s: study `mesh_convergence_10`" in md
    assert "pending (2 of 5 levels with a value, 3 needed)" in md
    assert "Travel 1 mm, steady window [0.5, 1] mm." in md
    assert ("| F_c (N/mm) | explicit | 183.6 ± 4.5 (2.5 %) | 180 | monotone, p = 1 | 180, p = 1 "
            "| 179.7 |") in md
    assert "| F_c (N/mm) | implicit | pending | pending | pending (2 of 5 levels with a value" in md
    import csv

    with open(out / "converged_reference.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 * 4 * 5                      # schemes × outputs × levels
    fc = [r for r in rows if r["scheme"] == "explicit" and r["output"] == "Fc_N_per_mm"]
    assert float(fc[0]["extrapolated"]) == pytest.approx(180.0, abs=1e-9)
    paper = [r for r in fc if r["paper_mesh"] == "True"]
    assert len(paper) == 1 and float(paper[0]["error_bar"]) == pytest.approx(4.5, rel=1e-7)
    assert {r["convergence"] for r in rows if r["scheme"] == "implicit"} == {"pending"}


def _case_folder(folder, name, scheme, sf, sc, hm, speed, values, chip, forces=None, state="done"):
    """A case folder as the study runner leaves it: case.json, scene.toml, run/summary.json."""
    d = folder / "cases" / name
    (d / "run").mkdir(parents=True)
    (d / "case.json").write_text(json.dumps({"name": name, "scheme": scheme, "overrides": {},
                                             "cpu_s": 1.0, "failure": None}))
    (d / "scene.toml").write_text(f"[mesh]\nspacing_fine_mm = {sf}\nspacing_coarse_mm = {sc}\n"
                                  f"h_min_mm = {hm}\n[cut]\nspeed_m_s = {speed}\ntravel_mm = 0.5\n"
                                  f"[output]\nsteady_window_mm = [0.25, 0.5]\n")
    if state != "done":
        return
    fc, ff, temp = values
    (d / "run" / "summary.json").write_text(json.dumps({
        "status": "completed", "cutting_speed_m_s": speed, "travel_mm": 0.5, "steps": 10,
        "steady": {"window_mm": [0.25, 0.5], "Fc_N_per_mm": fc, "Ff_N_per_mm": ff},
        "max_temperature_K": temp, "chip": {"thickness_mm": chip}, "wall_time_s": {"total": 3.0},
        "particles_start": 100, "particles_end": 200}))
    if forces is not None:
        (d / "run" / "forces.csv").write_text(forces)


def test_converged_reference_reads_case_folders_and_the_window_drift_as_noise(tmp_path):
    """A study folder as the runner makes it (mesh from each case's scene.toml, chip thickness from
    its summary.json); a steady-force drift larger than the finest difference makes that force
    indeterminate instead of extrapolated."""
    mod = _load_reference()
    folder = tmp_path / "mesh_convergence_27"
    cols = "time_s,travel_mm,Fc_N_per_mm,Ff_N_per_mm,Fc_filtered_N_per_mm,Ff_filtered_N_per_mm\n"
    for k, (sf, sc, hm) in enumerate(LEVELS[1:4]):
        fc, ff, temp = (_truth(c, hm) for c in ("Fc_N_per_mm", "Ff_N_per_mm", "max_temperature_K"))
        # raw F_f samples: 0.5 N/mm lower in the first half of the window than in the second
        lines = [f"{t:.6g},{t:.6g},{fc:.10g},{ff + (-0.25 if t <= 0.375 else 0.25):.10g},0,0\n"
                 for t in np.linspace(0.25, 0.5, 11)]
        _case_folder(folder, f"aisi4340_27_explicit_h_min_mm-{hm}", "explicit", sf, sc, hm, 27.0,
                     (fc, ff, temp), _truth("chip_thickness_mm", hm), forces=cols + "".join(lines))
    _case_folder(folder, "aisi4340_27_explicit_h_min_mm-0.002", "explicit", 0.0125, 0.05, 0.002, 27.0,
                 None, None, state="pending")
    res = mod.analyse(folder)
    (g,) = res["groups"]
    assert g["speed_m_s"] == 27.0 and g["scheme"] == "explicit" and g["window_mm"] == [0.25, 0.5]
    assert [lv["state"] for lv in g["levels"]] == ["pending", "done", "done", "done"]
    o = g["outputs"]
    h = np.array([lv[2] for lv in LEVELS[1:4]])[::-1]
    for column in ("Fc_N_per_mm", "max_temperature_K", "chip_thickness_mm"):
        f0, c, p = TRUTH[column]
        tol_p, tol_f0 = _tolerances(h, _truth(column, h), p)
        assert o[column]["celik"]["convergence"] == "monotone", column
        assert abs(o[column]["celik"]["extrapolated"] - f0) <= tol_f0, column
    assert o["Fc_N_per_mm"]["noise"] < 1e-9            # constant samples: no drift but round-off
    # F_f changes by 2e5 (h1^2 - h2^2) = 0.8 N/mm between the finest two levels: above 0.5, resolved
    assert o["Ff_N_per_mm"]["noise"] == pytest.approx(0.5, rel=1e-6)
    assert o["Ff_N_per_mm"]["celik"]["convergence"] == "monotone"
    paper = o["Ff_N_per_mm"]["paper_mesh_level"]
    assert paper["drift"] == pytest.approx(0.5, rel=1e-6) and paper["error_bar"] is not None
    text = mod.markdown([res], ["FOLDER"])
    assert "## 27 m/s: study `mesh_convergence_27`" in text and "pending" in text
    data = json.loads(json.dumps([res], default=float))
    assert data[0]["groups"][0]["outputs"]["chip_thickness_mm"]["levels_done"] == 3


def test_converged_reference_flags_a_drift_above_the_finest_difference(tmp_path):
    mod = _load_reference()
    folder = tmp_path / "study"
    cols = "time_s,travel_mm,Fc_N_per_mm,Ff_N_per_mm,Fc_filtered_N_per_mm,Ff_filtered_N_per_mm\n"
    for sf, sc, hm in LEVELS[2:5]:
        fc = _truth("Fc_N_per_mm", hm)
        # F_c samples 1 N/mm apart between the window halves: more than the 0.75 N/mm between the
        # finest two levels, less than the 1.05 N/mm between the next two
        lines = [f"{t:.6g},{t:.6g},{fc + (-0.5 if t <= 0.375 else 0.5):.10g},60,0,0\n"
                 for t in np.linspace(0.25, 0.5, 11)]
        _case_folder(folder, f"c_implicit_{hm}", "implicit", sf, sc, hm, 10.0, (fc, 60.0, 900.0), 0.2,
                     forces=cols + "".join(lines))
    (g,) = mod.analyse(folder)["groups"]
    fc = g["outputs"]["Fc_N_per_mm"]
    assert fc["noise"] == pytest.approx(1.0, rel=1e-9)
    assert fc["celik"]["convergence"] == "indeterminate" and fc["celik"]["extrapolated"] is None
    spread = _truth("Fc_N_per_mm", 0.004) - _truth("Fc_N_per_mm", 0.002)
    assert fc["paper_mesh_level"]["error_bar"] == pytest.approx(spread, rel=1e-9)
    # F_f and the temperature are the same on every level: constant, error bar 0
    assert g["outputs"]["Ff_N_per_mm"]["celik"]["convergence"] == "constant"
    assert g["outputs"]["max_temperature_K"]["celik"]["convergence"] == "constant"


def test_converged_reference_refuses_a_folder_without_a_study(tmp_path, capsys):
    mod = _load_reference()
    assert mod.main([str(tmp_path), "--no-write"]) == 2
    assert "neither case folders" in capsys.readouterr().err


def test_mesh_convergence_studies_refine_spacing_and_h_min_together_around_the_papers_mesh():
    from pfem_skfem.cutting.study.file import load_study

    here = ROOT / "validation" / "studies"
    both = ("explicit", "implicit")
    expect = {"mesh_convergence_10": (10, 1.0, [0.5, 1.0], both, True),
              "mesh_convergence_27": (27, 0.5, [0.25, 0.5], both, True),
              "mesh_convergence_1": (1, 0.5, [0.25, 0.5], both, True),
              "mesh_convergence_1_isothermal": (1, 0.5, [0.25, 0.5], ("implicit",), False)}
    assert {p.stem for p in here.glob("mesh_convergence_*.toml")} == set(expect)
    for stem, (speed, travel, window, schemes, thermal) in expect.items():
        study = load_study(here / f"{stem}.toml")
        assert {c.scheme for c in study.cases} == set(schemes)
        assert all(c.scene.physics.thermal is thermal for c in study.cases)
        for scheme in schemes:
            cases = [c for c in study.cases if c.scheme == scheme]
            assert len(cases) >= 3, (stem, scheme)
            mesh = sorted((c.scene.mesh.h_min_mm, c.scene.mesh.spacing_fine_mm,
                           c.scene.mesh.spacing_coarse_mm) for c in cases)
            hm, sf, sc = (np.array(x) for x in zip(*mesh))
            ratio = hm[1:] / hm[:-1]
            assert np.allclose(ratio, SQRT2, rtol=1e-8) or np.allclose(ratio, 2.0, rtol=1e-8)
            np.testing.assert_allclose(sf / hm, 6.25, rtol=1e-8)   # refined together
            np.testing.assert_allclose(sc / hm, 25.0, rtol=1e-8)
            assert any(abs(h - 0.004) < 1e-12 and abs(s - 0.025) < 1e-12 for h, s in zip(hm, sf))
            assert hm.min() < 0.004 < hm.max()                    # the paper's mesh inside
            for c in cases:
                assert c.scene.cut.speed_m_s == speed and c.scene.cut.travel_mm == travel
                assert list(c.scene.output.steady_window_mm) == window
                assert c.scene.implicit.steps_per_mm == 2500


def test_a_mesh_study_of_another_model_is_its_own_section_and_never_the_papers_error_bar(tmp_path):
    """converged_reference labels a study whose scenes switch physics off (here isothermal) by its
    model, gives it no paper values, and mesh_error_bars ignores it: the paper's numbers get the
    bar of the paper's model only."""
    cr = _load_reference()
    meb = validation_script("common")
    assert cr.model_of({}) == "paper"
    assert cr.model_of({"physics": {"thermal": False}, "tool": {"friction": 0.3}}) == "isothermal, friction 0.3"
    assert cr.model_of({"physics": {"conduction": False, "rate_dependent": False}}) == \
        "adiabatic, rate-independent"
    table = tmp_path / "converged_reference.csv"
    cols = ["study", "speed_m_s", "scheme", "model", "output", "paper_mesh", "state", "value", "error_bar"]
    rows = [["a", "1.0", "implicit", "paper", "Ff_N_per_mm", "True", "done", "50.0", "5.0"],
            ["b", "1.0", "implicit", "isothermal", "Ff_N_per_mm", "True", "done", "50.0", "1.0"]]
    table.write_text(",".join(cols) + "\n" + "\n".join(",".join(r) for r in rows) + "\n")
    bars = meb.mesh_error_bars(table)
    assert bars == {(1.0, "implicit", "Ff_N_per_mm"): {"rel": 0.1, "study": "a"}}
