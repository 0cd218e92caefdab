"""The stability matrix's fast subset (``validation/decisions/extremes.py --quick``, ≈ 35 s on 2 cores).

Each case runs in its own process, as in the full matrix; the assertions are on the outcome each
case must have, not only that it ran: a refusal naming the key, a refusal of an explicit run too
long for its budget, a completed cut of each scheme whose results are sane, and a run stopped by a
named numerical failure with its last good state on disk. The whole matrix and its results page
are ``validation/results/extremes.md``.
"""

import json
import math
from pathlib import Path

import pytest
from conftest import validation_script

ROOT = Path(__file__).resolve().parents[1]


def _load():
    return validation_script("extremes")


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    mod = _load()
    out = tmp_path_factory.mktemp("extremes")
    results = mod.run(quick=True, out=out)
    print("\n" + mod.table(results))
    return {r["case"]: r for r in results["cases"]}, results, out


def test_quick_subset_is_the_documented_one(quick):
    by_case, results, _ = quick
    assert set(by_case) == set(_load().QUICK)
    assert results["counts"]["FAIL"] == 0, [r for r in by_case.values() if r["outcome"] == "FAIL"]


def test_cfl_above_one_is_refused_by_name(quick):
    r = quick[0]["cfl_1.5_exp"]
    assert r["outcome"] == "SceneError"
    assert "[explicit] cfl = 1.5 is out of range" in r["cause"]
    assert r["steps"] is None


def test_slow_explicit_run_is_refused_as_too_long(quick):
    r = quick[0]["speed_0.05_exp"]
    assert r["outcome"] == "TooLong"
    assert "--max-hours" in r["cause"] and "--scheme implicit" in r["cause"]


@pytest.mark.parametrize("case", ["speed_300_exp", "speed_300_imp"])
def test_fast_cut_completes_with_sane_results(quick, case):
    r = quick[0][case]
    assert r["outcome"] == "completed", r["cause"]
    assert r["cause"] == "sane"
    # 300 m/s on the reduced mesh: F_c 284 / 276 N, F_f 64 / 58 N (explicit / implicit)
    assert math.isfinite(r["Fc_N_per_mm"]) and 200.0 < r["Fc_N_per_mm"] < 350.0
    assert math.isfinite(r["Ff_N_per_mm"]) and 30.0 < r["Ff_N_per_mm"] < 100.0
    assert r["rescue_remeshes"] == 0
    summary = json.loads((quick[2] / case / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["chip"]["particles_lifted"] > 0


def test_newton_without_iterations_stops_by_name_with_its_state_on_disk(quick):
    r = quick[0]["newton_1it_imp"]
    assert r["outcome"] == "failed:newton"
    assert r["kind"] == "newton"
    assert r["failed_step"] > 0 and 0.0 < r["failed_travel_mm"] < 0.01   # at the first contact
    run = quick[2] / "newton_1it_imp"
    for name in ("FAILED.txt", "failure.vtu", "checkpoint.npz"):
        assert (run / name).is_file(), name
    status = json.loads((run / "summary.json").read_text())["status"]
    assert status.startswith("failed:") and "Newton" in status


def test_worker_classifies_an_unexpected_exception_as_FAIL(tmp_path, monkeypatch):
    """The classification itself: a run that raises something other than a NumericalFailure is a
    FAIL, never a named stop (checked in-process, no run)."""
    mod = _load()
    import pfem_skfem.cutting as cutting

    def boom(*args, **kwargs):
        raise ZeroDivisionError("injected")

    monkeypatch.setattr(cutting, "CuttingRun", boom)
    r = mod.work(mod.case_by_name("speed_300_imp"), tmp_path)
    assert r["outcome"] == "FAIL" and "ZeroDivisionError" in r["cause"]
