"""validation/decisions/physics_need.py (issue 15 item 3): which physics each output needs.

The quick setting (10 m/s, 0.1 mm of the reduced cut, three variants) checks what the direction
of each change must be, whatever the mesh: without conduction the heat stays where it is made, so
the maximum temperature rises; Coulomb friction on the rake face adds a tangential traction on the
tool along the chip flow (rake angle 0: the chip drags the tool up its face), so F_f grows, and
the chip, held back, thickens and presses harder: F_c grows too. And the page's arithmetic: a change is (variant − full)/full, of the rise
above 293 K for the temperature, and the verdict says yes only within the tolerance.
"""

import pytest
from conftest import validation_script


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    pn = validation_script("physics_need")
    rows = pn.run((10.0,), 0.1, out=tmp_path_factory.mktemp("pn"), variants=pn.QUICK_VARIANTS)
    return pn, {r["variant"]: r for r in rows}


def test_every_quick_variant_completes(quick):
    pn, by = quick
    assert list(by) == list(pn.QUICK_VARIANTS)
    assert all(r["status"] == "completed" for r in by.values())


def test_adiabatic_is_hotter_and_friction_pushes_the_tool_harder(quick):
    _, by = quick
    assert by["adiabatic"]["max_temperature_K"] > by["full"]["max_temperature_K"] + 50.0
    assert by["friction_0.3"]["Ff_N_per_mm"] > 1.05 * by["full"]["Ff_N_per_mm"]
    assert by["friction_0.3"]["Fc_N_per_mm"] > by["full"]["Fc_N_per_mm"]


def test_changes_and_verdict_of_the_page(quick):
    pn, by = quick
    rows = list(by.values())
    ch = {r["variant"]: r["change"] for r in pn.changes(rows)}
    full, fr = by["full"], by["friction_0.3"]
    assert ch["full"]["Fc_N_per_mm"] == 0.0
    assert ch["friction_0.3"]["Ff_N_per_mm"] == pytest.approx(fr["Ff_N_per_mm"] / full["Ff_N_per_mm"] - 1, rel=1e-12)
    t = by["adiabatic"]["max_temperature_K"]
    assert ch["adiabatic"]["max_temperature_K"] == pytest.approx(
        (t - full["max_temperature_K"]) / (full["max_temperature_K"] - 293.0), rel=1e-12)
    text = pn.page(rows, 0.01, "python validation/decisions/physics_need.py --quick")
    verdict = next(line for line in text.splitlines() if line.startswith("| 10 | friction_0.3 |"))
    assert verdict.split("|")[4].strip().startswith("no (+")   # F_f: more than 1 % up
    assert "friction_0.3 at 10 m/s (μ = 0.3 against the frictionless tool)" in text
