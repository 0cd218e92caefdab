"""The speed-accuracy page (issue 15 item 2) on a study table whose answers are known.

The mesh levels follow F(h) = F∞ + a h² exactly (h = h_min, ratio √2), so the Richardson reference
is F∞ to round-off and the observed order 2; the other knobs' cases sit at chosen offsets from it,
so every error, the knob's own error, the Pareto front and the cheapest case within 2 % are known.
"""

import math

import pytest
from conftest import validation_script

from pfem_skfem.cutting.study.table import COLUMNS, write_tables

FC_INF, FF_INF = 180.0, 60.0
LEVELS = (0.016, 0.0113137085, 0.008, 0.00565685425, 0.004)


def _fc(h):
    return FC_INF + 2.0e5 * h * h      # +51.2 N at h = 0.016, +12.8 N at 0.008, +3.2 N at 0.004


def _ff(h):
    return FF_INF + 1.0e5 * h * h


def _row(name, fc, ff, cpu, state="done"):
    r = {k: None for k in COLUMNS}
    r.update(case=name, scheme=name.split("_")[2], state=state, travel_mm=0.4, steps=100, cpu_s=cpu,
             wall_s=cpu * 1.1, Fc_N_per_mm=fc, Ff_N_per_mm=ff)
    return r


@pytest.fixture()
def study(tmp_path):
    rows = []
    for scheme, unit in (("explicit", 10.0), ("implicit", 30.0)):
        for i, h in enumerate(LEVELS):
            rows.append(_row(f"aisi4340_10_{scheme}_h_min_mm-{h}", _fc(h), _ff(h), unit * 2 ** i))
    base_fc, base_ff = _fc(0.008), _ff(0.008)
    # implicit steps: 1250 is 3 % above the base, 5000 is the base's value; explicit CFL 0.95 cheaper
    rows.append(_row("aisi4340_10_implicit_steps_per_mm-1250.0", base_fc * 1.03, base_ff, 60.0))
    rows.append(_row("aisi4340_10_implicit_steps_per_mm-5000.0", base_fc, base_ff, 240.0))
    rows.append(_row("aisi4340_10_explicit_cfl-0.95", base_fc, base_ff, 30.0))
    rows.append(_row("aisi4340_10_explicit_cfl-0.3", None, None, 0.0, state="pending"))
    write_tables(tmp_path, rows)
    return tmp_path


def test_errors_against_the_richardson_reference_and_the_knob_itself(study):
    mod = validation_script("speed_accuracy")
    cs = mod.cases(mod.read_rows(study))
    ref = mod.references(cs)
    assert ref[("explicit", "Fc_N_per_mm")]["method"] == "Richardson"
    assert ref[("explicit", "Fc_N_per_mm")]["value"] == pytest.approx(FC_INF, rel=1e-9)
    assert ref[("implicit", "Ff_N_per_mm")]["value"] == pytest.approx(FF_INF, rel=1e-9)
    assert ref[("explicit", "Fc_N_per_mm")]["order"] == pytest.approx(2.0, rel=1e-6)
    es = {(e["case"], e["knob"]): e for e in mod.errors(cs, ref)}
    paper = es[("aisi4340_10_explicit_h_min_mm-0.004", "h_min_mm")]
    assert paper["err_F_c"] == pytest.approx(3.2 / FC_INF, rel=1e-6)
    # the knob's own error: steps 1250 against the most steps measured (5000, the base's value)
    coarse = es[("aisi4340_10_implicit_steps_per_mm-1250.0", "steps_per_mm")]
    assert coarse["knob_err_F_c"] == pytest.approx(0.03, rel=1e-9)
    assert coarse["err_F_c"] == pytest.approx((_fc(0.008) * 1.03 - FC_INF) / FC_INF, rel=1e-9)
    # the base case stands for the default of each knob of its scheme; the pending case is absent
    base = es[("aisi4340_10_implicit_h_min_mm-0.008", "steps_per_mm")]
    assert base["base"] and base["value"] == 2500.0
    assert not any(e["case"].endswith("cfl-0.3") for e in es.values())
    # cost per mm of travel: CPU s over 0.4 mm
    assert es[("aisi4340_10_explicit_cfl-0.95", "cfl")]["cpu_s_per_mm"] == pytest.approx(30.0 / 0.4)


def test_cheapest_within_the_tolerance_and_the_pareto_front(study, tmp_path):
    mod = validation_script("speed_accuracy")
    cs = mod.cases(mod.read_rows(study))
    es = mod.errors(cs, mod.references(cs))
    # explicit, F_c within 2 % of 180 (3.6 N): only h 0.004 (+3.2 N; F_f +1.6 N = 2.7 %: out) ...
    # so none of the explicit cases keeps both forces within 2 %; within 3 % the finest level does
    assert mod.cheapest_within(es, "explicit", 0.02) is None
    best = mod.cheapest_within(es, "explicit", 0.03)
    assert best["case"] == "aisi4340_10_explicit_h_min_mm-0.004"
    # the front: cheaper and worse, or dearer and better; CFL 0.95 (cost 75, error as the base)
    # beats the base level (cost 100, the same error)
    front = [e["case"] for e in mod.pareto(es, "explicit")]
    assert "aisi4340_10_explicit_cfl-0.95" in front and "aisi4340_10_explicit_h_min_mm-0.008" not in front
    assert front[0] == "aisi4340_10_explicit_h_min_mm-0.016" and front[-1] == "aisi4340_10_explicit_h_min_mm-0.004"
    costs = [e["cpu_s_per_mm"] for e in mod.pareto(es, "explicit")]
    assert costs == sorted(costs)
    assert mod.main([str(study), "--out-dir", str(tmp_path / "out")]) == 0
    text = (tmp_path / "out" / "speed_accuracy.md").read_text()
    assert "| explicit | Fc_N_per_mm | 180.00 | Richardson | 2.00 | 5 |" in text
    assert "- explicit: none of the measured cases" in text
    png = tmp_path / "out" / "figures" / "speed_accuracy_pareto.png"
    assert png.read_bytes()[:4] == b"\x89PNG" and math.isfinite(png.stat().st_size)


def test_repeatability_of_the_same_cases_run_twice(study):
    """Two runs of the same study: an unchanged case counts as the same forces; the largest change
    of each force names its case; the CPU ratios are sorted now / before; pending and missing cases
    are left out."""
    sa = validation_script("speed_accuracy")
    before = sa.read_rows(study)
    now = [dict(r) for r in before]
    for r in now:
        if r["case"] == "aisi4340_10_implicit_steps_per_mm-1250.0":
            r["Ff_N_per_mm"] *= 1.015           # +1.5 %
            r["cpu_s"] *= 2.0
        if r["case"] == "aisi4340_10_implicit_h_min_mm-0.004":
            r["Fc_N_per_mm"] *= 0.99            # -1 %
    now.append(dict(now[0], case="aisi4340_10_explicit_h_min_mm-0.002"))   # not in `before`
    rep = {r["scheme"]: r for r in sa.repeatability(now, before)}
    imp, exp = rep["implicit"], rep["explicit"]
    assert (exp["cases"], exp["same"], exp["ratios"]) == (6, 6, [1.0] * 6)   # 5 levels + cfl 0.95
    assert (imp["cases"], imp["same"]) == (7, 5)
    assert imp["Fc_N_per_mm"] == (pytest.approx(-0.01, rel=1e-9), "aisi4340_10_implicit_h_min_mm-0.004")
    assert imp["Ff_N_per_mm"] == (pytest.approx(0.015, rel=1e-9), "aisi4340_10_implicit_steps_per_mm-1250.0")
    assert imp["ratios"] == [1.0] * 6 + [2.0]
    lines = "\n".join(sa.repeatability_lines(list(rep.values()), "before.csv"))
    assert "| implicit | 7 | 5 | -1.00 % (`aisi4340_10_implicit_h_min_mm-0.004`) | +1.50 % (" in lines
