"""Scene files: validation errors name the key and the allowed range; shipped scenes load."""

from pathlib import Path

import numpy as np

import pytest

from pfem_skfem.cutting import main
from pfem_skfem.material import AISI_4340
from pfem_skfem.cutting import SCHEMA, SceneError, demo_scene_path, load_scene, parse_scene

ROOT = Path(__file__).resolve().parents[1]
MINIMAL = """
[scene]
name = "t"
[cut]
speed_m_s = 10.0
travel_mm = 0.2
[scheme]
name = "explicit"
"""


def test_minimal_scene_takes_defaults():
    s = parse_scene(MINIMAL)
    assert s.speed == 10000.0  # mm/s
    assert s.mesh.h_min_mm == 0.004
    assert s.implicit.steps_per_mm == 2500
    assert s.material() == AISI_4340
    assert s.steady_window == (pytest.approx(0.12), 0.2)


@pytest.mark.parametrize("text, match", [
    (MINIMAL + "[cut2]\nx = 1\n", r"unknown section \[cut2\]"),
    (MINIMAL.replace("travel_mm = 0.2", "travel_mm = 0.2\ntravel = 1"), r"unknown key \[cut\] travel"),
    (MINIMAL.replace("speed_m_s = 10.0\n", ""), r"missing required key \[cut\] speed_m_s"),
    (MINIMAL.replace("10.0", "-1.0"), r"\[cut\] speed_m_s = -1.0 is out of range: must be a number > 0"),
    (MINIMAL.replace('"explicit"', '"leapfrog"'), r"\[scheme\] name must be one of 'explicit', 'implicit'"),
    (MINIMAL + "[tool]\nrake_angle_deg = 50.0\n", r"\[tool\] rake_angle_deg = 50.0 is out of range: must be a number > -45 and < 45"),
    (MINIMAL + "[tool]\nflank_angle_deg = 0.0\n", r"\[tool\] flank_angle_deg"),
    (MINIMAL + "[material]\nnu = 0.5\n", r"\[material\] nu = 0.5 is out of range"),
    (MINIMAL + "[material]\nT_melt_K = 200.0\n", r"\[material\].*T_melt"),
    (MINIMAL + "[physics]\nthermal = 1\n", r"\[physics\] thermal must be true or false"),
    (MINIMAL + "[implicit]\nmax_cuts = 1.5\n", r"\[implicit\] max_cuts must be an integer"),
    (MINIMAL + "[cut]\n", r"not valid TOML"),
    (MINIMAL + "[mesh]\nh_min_mm = 0.05\n", r"h_min_mm = 0.05 must be < spacing_fine_mm"),
    (MINIMAL.replace("travel_mm = 0.2", "travel_mm = 0.2\ndepth_mm = 0.6"), r"depth_mm = 0.6 must be smaller"),
    (MINIMAL + "[output]\nsteady_window_mm = [0.2, 0.1]\n", r"steady_window_mm must satisfy a < b"),
    (MINIMAL.replace('"explicit"', '"explicit"\nassembly = "numba"'), r"\[scheme\] assembly must be one of 'kernels', 'forms'"),
    (MINIMAL + "[remesh]\nconform_max_piece_hmin = 1.5\n", r"\[remesh\] conform_max_piece_hmin = 1.5 is out of range"),
    (MINIMAL + "[remesh]\ninsert_distance_hmin = 0.0\n", r"\[remesh\] insert_distance_hmin = 0.0 is out of range"),
])
def test_errors_name_the_key(text, match):
    with pytest.raises(SceneError, match=match):
        parse_scene(text)


def test_material_overrides_convert_units():
    s = parse_scene(MINIMAL + "[material]\ndensity_kg_m3 = 7800.0\nA_MPa = 700.0\n"
                    "specific_heat_J_kgK = 500.0\nconductivity_W_mK = 40.0\n")
    m = s.material()
    assert m.density == pytest.approx(7.8e-9)          # t/mm³
    assert m.rho_cp == pytest.approx(7.8e-9 * 500.0 * 1e6)  # N/(mm² K) = 3.9
    assert m.A == 700.0 and m.conductivity == 40.0
    assert parse_scene(MINIMAL + "[physics]\nrate_dependent = false\n").material().C == 0.0


def test_every_key_is_documented_in_the_shipped_paper_scene():
    """The reference scene sets every key of every section, each with a comment."""
    text = (ROOT / "validation" / "scenes" / "aisi4340_10.toml").read_text()
    scene = parse_scene(text)
    for section, keys in SCHEMA.items():
        for key in keys:
            if section == "material" and key != "preset":
                continue  # overrides are documented by one example comment
            line = next((ln for ln in text.splitlines() if ln.startswith(f"{key} =")), None)
            assert line is not None, f"[{section}] {key} missing from the shipped scene"
            assert "#" in line, f"[{section}] {key} has no comment"
    assert scene.speed == 10000.0


def test_shipped_scenes_are_valid():
    for path in sorted((ROOT / "validation" / "scenes").glob("*.toml")) + [demo_scene_path()]:
        load_scene(path)


def test_cli_check_reports_bad_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(MINIMAL.replace("10.0", "0.0"))
    assert main(["check", str(bad)]) == 2
    assert "[cut] speed_m_s" in capsys.readouterr().err
    assert main(["check", str(demo_scene_path())]) == 0
    assert main(["run", str(tmp_path / "missing.toml")]) == 2


def test_to_toml_round_trips_edits():
    """scene.toml beside a run is written from the scene, so Python edits are what a resume runs."""
    s = parse_scene(MINIMAL).replace(cut={"travel_mm": 0.05}, output={"steady_window_mm": [0.01, 0.05]})
    again = parse_scene(s.to_toml())
    assert again == s and again.to_dict() == s.to_dict()
    assert again.cut.travel_mm == 0.05 and again.output.steady_window_mm == (0.01, 0.05)


def test_remesh_keys_feed_the_remesh_options_with_their_defaults():
    """The scene's [mesh] and [remesh] thresholds reach RemeshOptions: a scene that leaves them out
    gets the pipeline's own defaults, and each key sets its field."""
    from pfem_skfem.cutting.run.setup import remesh_options
    from pfem_skfem.pfem import RemeshOptions

    s = parse_scene(MINIMAL)
    m = s.mesh
    assert remesh_options(s) == RemeshOptions(h_min=m.h_min_mm, refine_tol=m.refine_tolerance_MPa_s,
                                              keep_boundary=m.keep_boundary)
    opts = remesh_options(parse_scene(MINIMAL + """[remesh]
insert_distance_hmin = 3.0
segment_distance_hmin = 0.25
sliver_altitude_hmin = 0.05
tool_insertion_clearance_hmin = 8.5
boundary_angle_tol_deg = 6.5
conform_dip_hmin = 0.5
conform_max_piece_hmin = 12.5
"""))
    assert (opts.insert_distance, opts.segment_distance, opts.sliver_altitude) == (3.0, 0.25, 0.05)
    assert (opts.obstacle_insertion_clearance, opts.boundary_angle_tol_deg) == (8.5, 6.5)
    assert (opts.conform_dip, opts.conform_max_piece) == (0.5, 12.5)


# ------------------------------------------------------------------ true start gap (issue 12)
def _placed(rake, radius, depth=0.1, gap=0.002):
    s = load_scene(demo_scene_path()).replace(tool={"rake_angle_deg": rake, "radius_mm": radius},
                                              cut={"depth_mm": depth, "start_gap_mm": gap})
    return s, s.tool()


@pytest.mark.parametrize("rake", [0.0, 30.0])
def test_start_gap_non_negative_rake_is_to_the_arc(rake):
    """Rake ≥ 0, R < d: the leftmost tool point is the arc's (x_c − R, y_c), below the surface,
    so the true gap is x_c − R − L (the rake-tangent placement overlapped by R(1 − cos θ_r))."""
    s, tool = _placed(rake, 0.025)
    L = s.workpiece.length_mm
    assert abs((tool.x_c - tool.radius - L) - 0.002) < 1e-12
    assert tool.lowest_point[1] == pytest.approx(0.4, abs=1e-15)


def test_start_gap_negative_rake_is_to_the_corner():
    """Rake −30°: the rake face leans over the workpiece and the closest point is the top-right
    corner, at the distance (x_c − L) cos θ + (H − y_c) sin θ − R from the rake line (the old
    placement measured 0.002 mm at the tangent point and overlapped the corner)."""
    s, tool = _placed(-30.0, 0.025)
    L, H = s.workpiece.length_mm, s.workpiece.height_mm
    th = np.radians(-30.0)
    true_gap = (tool.x_c - L) * np.cos(th) + (H - tool.y_c) * np.sin(th) - tool.radius
    assert abs(true_gap - 0.002) < 1e-12
    old_x_c = L + 0.002 + 0.025 * np.cos(th)
    assert (old_x_c - L) * np.cos(th) + (H - tool.y_c) * np.sin(th) - 0.025 < 0  # overlapped


def test_start_gap_radius_above_depth_is_corner_to_arc():
    """R = 0.2 > d = 0.1: only the arc faces the corner; the gap is |corner − c| − R (it was
    0.025 mm with the rake-tangent placement)."""
    s, tool = _placed(0.0, 0.2)
    L, H = s.workpiece.length_mm, s.workpiece.height_mm
    assert abs(np.hypot(tool.x_c - L, tool.y_c - H) - tool.radius - 0.002) < 1e-12
    assert np.hypot(0.202, 0.1) - 0.2 == pytest.approx(0.0254, abs=1e-4)  # the old gap


def test_start_gap_default_tool_is_bit_for_bit_the_old_placement():
    s, tool = _placed(0.0, 0.025)
    assert tool.x_c == 2.0 + 0.002 + 0.025


def test_distance_to_polygon_against_sampled_outline():
    """Tool.distance_to_polygon equals the brute-force distance between the tool outline and a
    densely sampled workpiece edge, for a negative rake whose face overhangs the top edge."""
    s, tool = _placed(-44.9, 0.025)
    corner = np.array([[2.0, 0.5]])
    top = np.column_stack([np.linspace(1.0, 2.0, 20001), np.full(20001, 0.5)])
    right = np.column_stack([np.full(20001, 2.0), np.linspace(0.0, 0.5, 20001)])
    brute = min(tool.gap(top).min(), tool.gap(right).min(), tool.gap(corner).min())
    assert tool.distance_to_polygon(s.workpiece_outline()) == pytest.approx(brute, abs=1e-9)
    assert abs(tool.distance_to_polygon(s.workpiece_outline()) - 0.002) < 1e-12


def test_ploughing_tool_is_warned():
    from pfem_skfem.cutting.planning.budget import scene_warnings
    s, _ = _placed(0.0, 0.2)
    (w,) = scene_warnings(s)
    assert "radius_mm = 0.2 >= [cut] depth_mm = 0.1" in w
    assert scene_warnings(_placed(0.0, 0.025)[0]) == []


# ------------------------------------------------------------------ estimate in `check`
def test_check_prints_the_estimate(capsys, tmp_path):
    """`check` prints the run model of `plan` at nominal costs: implicit steps = travel ·
    steps_per_mm; explicit steps = travel / (V dt) with dt the stable step of the refined cut,
    K_DT cfl h_min / c, capped by that of the initial mesh; wall = the model's CPU time for a
    calibration of N₀ particles at the nominal cost per particle-step and per particle-remesh."""
    import math
    import re
    from pfem_skfem.cutting.planning import budget as preflight, run_model
    from pfem_skfem.cutting.run.setup import initial_cloud
    from pfem_skfem.fem import Problem
    from pfem_skfem.integrators import stable_time_step

    demo = load_scene(demo_scene_path())
    n_cloud = initial_cloud(demo)[0].x.shape[0]
    assert abs(preflight.particle_count(demo) - n_cloud) <= 0.01 * n_cloud

    assert main(["check", str(demo_scene_path()), "--scheme", "implicit"]) == 0
    out = capsys.readouterr().out
    n = preflight.particle_count(demo)
    steps = round(0.1 * 2500)
    assert f"estimate (implicit): {n} particles (" in out and f"{steps} steps of 4e-08 s" in out
    cal = run_model.Calibration("implicit", 0, n, 37e-6 * n, 4e-8, 0.0, 0.034e-3 * n, 0)
    assert run_model.nominal_calibration("implicit", n, 4e-8) == cal
    assert f"wall time about {run_model.predict(demo, cal).cpu_s:.0f} s" in out

    assert main(["check", str(demo_scene_path()), "--scheme", "explicit"]) == 0
    out = capsys.readouterr().out
    state, tri, _ = initial_cloud(demo)
    mat = demo.material()
    dt0 = stable_time_step(Problem(tri, mat), state.x, cfl=0.8, rule="min").used
    dt = min(dt0, 0.69 * 0.8 * demo.mesh.h_min_mm / math.sqrt(mat.E / mat.density))
    assert dt < 0.5 * dt0     # the refined cut's step, not the initial mesh's (2.76e-9 s)
    steps = math.ceil(0.1 / (1e4 * dt) * (1 - 1e-12))
    m = re.search(r"estimate \(explicit\): (\d+) particles \((\d+) at the end\), (\d+) steps of (\S+) s", out)
    assert (int(m[1]), int(m[3])) == (n_cloud, steps) and float(m[4]) == pytest.approx(dt, rel=1e-2)
    assert int(m[2]) == round(n_cloud + 0.60 * 0.1 / demo.mesh.h_min_mm ** 2 * (0.25 + 0.1))


def test_run_refuses_a_hopeless_explicit_run_unless_forced(monkeypatch, tmp_path, capsys):
    """Explicit at 1e-4 m/s over 0.1 mm is ~60 h (9e8 steps of 1.1e-9 s at ~0.2 ms each): refused
    with the implicit estimate; --force lets it start (run_scene replaced: nothing runs)."""
    from pfem_skfem.cutting.planning import budget as preflight
    path = tmp_path / "slow.toml"
    path.write_text(demo_scene_path().read_text().replace("speed_m_s = 10 ", "speed_m_s = 0.0001 "))
    slow = load_scene(path)
    exp, imp = preflight.estimate(slow, "explicit"), preflight.estimate(slow, "implicit")
    assert 24 * 3600 < exp.wall_s < 1000 * 3600 and imp.wall_s < 60
    assert main(["run", str(path), "--scheme", "explicit", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert f"above --max-hours 24: use --scheme implicit (about {imp.wall_s:.0f} s)" in err
    assert main(["check", str(path), "--scheme", "explicit"]) == 0
    out = capsys.readouterr().out
    assert "refuses an explicit run above --max-hours" in out and f"steps of {exp.dt_s:.3g} s" in out
    monkeypatch.setattr("pfem_skfem.cutting.run.run_scene", lambda *a, **k: {"status": "completed"})
    assert main(["run", str(path), "--scheme", "explicit", "--force", "--out", str(tmp_path / "o")]) == 0


# ------------------------------------------------------------------ the typed scene (issues 25, 26)
DEMO_TEXT = demo_scene_path().read_text()
E_AISI = 200500.0       # AISI_4340.E in MPa (paper Table 1), by hand in the numbers below
WITH_MATERIAL = DEMO_TEXT.replace('preset = "AISI_4340"', 'preset = "AISI_4340"\nE_MPa = 210000.0\nnu = 0.29\n'
                                  'density_kg_m3 = 7850.0\nconductivity_W_mK = 40.0\n'
                                  'specific_heat_J_kgK = 470.0\nA_MPa = 800.0\nB_MPa = 500.0\nn = 0.3\n'
                                  'C = 0.02\nm = 1.1\neps_rate0_1_s = 1.0\nT_melt_K = 1790.0\n'
                                  'T_room_K = 295.0\neta_p = 0.85', 1)


@pytest.mark.parametrize("text", [DEMO_TEXT, WITH_MATERIAL, MINIMAL], ids=["demo", "every_key", "minimal"])
def test_attributes_equal_the_toml_values_for_every_schema_key(text):
    """scene.<section>.<key> is the file's value (or the schema default) for every key of SCHEMA;
    each section is the dataclass of its schema section, each field carrying its Key."""
    import dataclasses
    import tomllib
    from pfem_skfem.cutting.scene import SECTIONS

    raw, s = tomllib.loads(text), parse_scene(text)
    assert list(s.to_dict()) == list(SCHEMA)
    if text is WITH_MATERIAL:
        assert all(k in raw.get(sec, {}) for sec, keys in SCHEMA.items() for k in keys
                   if keys[k].default is not None)  # every key given but the demo's auto window
    for section, keys in SCHEMA.items():
        sec = s.section(section)
        assert type(sec) is SECTIONS[section] and type(sec).__name__ == section.capitalize() + "Section"
        fields = dataclasses.fields(sec)
        assert [f.name for f in fields] == list(keys)
        assert all(f.metadata["key"] is keys[f.name] for f in fields)
        for key, spec in keys.items():
            want = raw.get(section, {}).get(key, spec.default)
            got = getattr(sec, key)
            assert (list(got) if isinstance(got, tuple) else got) == want, (section, key)
            if want is not None:
                assert type(got) is (tuple if spec.kind is list else spec.kind), (section, key)
    assert s.tool_section is s.section("tool") and s.material_section is s.section("material")
    assert s.cut is s.section("cut") and s.mesh.h_min_mm == raw.get("mesh", {}).get("h_min_mm", 0.004)


def test_replace_validates_the_edited_scene():
    """replace() runs every check parse_scene runs: values (naming key and range), unknown
    sections and keys, cross-key rules, the meaning checks; the original scene is unchanged."""
    demo = load_scene(demo_scene_path())
    with pytest.raises(SceneError, match=r"\[cut\] speed_m_s = -1.0 is out of range: must be a number > 0"):
        demo.replace(cut={"speed_m_s": -1})
    with pytest.raises(SceneError, match=r"\[tool\] friction = 1.5 is out of range: must be a number >= 0 and <= 1"):
        demo.replace(tool={"friction": 1.5})
    with pytest.raises(SceneError, match=r"\[scheme\] name must be one of 'explicit', 'implicit'"):
        demo.replace(scheme={"name": "leapfrog"})
    with pytest.raises(SceneError, match=r"\[physics\] thermal must be true or false"):
        demo.replace(physics={"thermal": 1})
    with pytest.raises(SceneError, match=r"unknown section \[cutt\]"):
        demo.replace(cutt={"travel_mm": 0.05})
    with pytest.raises(SceneError, match=r"unknown key \[cut\] travel \(did you mean .travel_mm.\?\); allowed: depth_mm"):
        demo.replace(cut={"travel": 0.05})
    # cross-key rule: the fine layer must hold the cut
    with pytest.raises(SceneError, match=r"\[mesh\] fine_depth_mm = 0.05 must be >= \[cut\] depth_mm = 0.1"):
        demo.replace(mesh={"fine_depth_mm": 0.05})
    # the meaning checks: nodal pressure is explicit only
    with pytest.raises(SceneError, match=r"formulation = 'nodal_pressure' runs with the explicit scheme only"):
        demo.replace(scheme={"formulation": "nodal_pressure"})
    # issue 26: the README's edit, a shorter cut that keeps the demo's window [0.05, 0.1]
    with pytest.raises(SceneError, match=r"\[output\] steady_window_mm = \[0.05, 0.1\] must lie within "
                                         r"\[0, travel_mm\] = \[0, 0.05\]"):
        demo.replace(cut={"travel_mm": 0.05})
    assert demo == load_scene(demo_scene_path()) and demo.cut.travel_mm == 0.1
    short = demo.replace(cut={"travel_mm": 0.05}, output={"steady_window_mm": [0.025, 0.05]})
    assert short.cut.travel_mm == 0.05 and short.steady_window == (0.025, 0.05)
    assert short.output.steady_window_mm == (0.025, 0.05) and short.cut.speed_m_s == demo.cut.speed_m_s
    assert short.source == short.to_toml() and parse_scene(short.source) == short
    # ints become floats as in a file; None resets a None-default key; a section object is accepted
    assert demo.replace(cut={"speed_m_s": 5}).cut.speed_m_s == 5.0
    assert demo.replace(output={"steady_window_mm": None}).steady_window == (pytest.approx(0.06), 0.1)
    import dataclasses
    assert demo.replace(cut=dataclasses.replace(demo.cut, depth_mm=0.05)).cut.depth_mm == 0.05


def test_scene_is_immutable():
    """Sections and scene are frozen; the scene has no nested dict to edit (``to_dict`` is a
    fresh copy)."""
    import copy
    import dataclasses

    s = load_scene(demo_scene_path())
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.cut.travel_mm = 0.05
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.cut = s.cut
    assert not hasattr(s, "data")         # no nested dict to edit behind the validation
    with pytest.raises(TypeError):
        s["cut"]                          # no item access either: attributes only
    d = s.to_dict()
    d["cut"]["travel_mm"] = 0.05          # a fresh dict: the scene does not change
    assert s.cut.travel_mm == 0.1 and s.to_dict()["cut"]["travel_mm"] == 0.1
    assert copy.deepcopy(s) == s and type(s.to_dict()["cut"]) is dict
    assert hash(s) == hash(load_scene(demo_scene_path()))


def test_to_toml_parse_round_trips_to_an_equal_scene():
    for text in (DEMO_TEXT, WITH_MATERIAL, MINIMAL):
        s = parse_scene(text)
        again = parse_scene(s.to_toml())
        assert again == s and again.to_toml() == s.to_toml() and again.derived == s.derived
    from pfem_skfem.cutting.scene import Scene
    assert Scene.from_dict(parse_scene(MINIMAL).to_dict()) == parse_scene(MINIMAL)


def test_derived_values_of_the_demo():
    """Derived absolute values of the demo (h_min 0.01 mm, 10 m/s, E = 200500 MPa,
    every_mm 0.002, 2500 steps/mm, window [0.05, 0.1]), computed by hand."""
    assert AISI_4340.E == E_AISI
    s = load_scene(demo_scene_path())
    d = s.derived
    assert d is s.derived                               # computed once per scene
    assert d.h_min == 0.01
    assert d.speed == 10000.0 == s.speed                # mm/s
    assert d.steady_window == (0.05, 0.1) == s.steady_window
    assert d.kappa_augmented == pytest.approx(100.0 * 200500.0 * 0.01, rel=1e-15)   # 200500 N/mm
    assert d.kappa_floor == pytest.approx(200500.0, rel=1e-15)
    assert d.kappa_self_contact == pytest.approx(200500.0, rel=1e-15)
    assert d.penetration_tol == pytest.approx(5e-5, rel=1e-15)    # 0.005 h_min (key 0)
    assert d.smoothing == 0.0
    assert d.contact_margin == pytest.approx(2 * 0.002 + 3 * 0.01, rel=1e-15)   # 0.034 mm
    assert d.implicit_dt == pytest.approx(1.0 / (2500 * 10000.0), rel=1e-15)     # 4e-8 s
    e = s.replace(tool={"penetration_tol_mm": 1e-6, "penalty_smoothing": 0.2, "penalty_E_hmin": 10.0,
                        "penalty_floor_E_hmin": 50.0}, mesh={"h_min_mm": 0.005},
                  implicit={"steps_per_mm": 5000}, cut={"speed_m_s": 2})
    assert e.derived.penetration_tol == 1e-6 and e.derived.smoothing == pytest.approx(0.001)
    assert e.derived.kappa_augmented == pytest.approx(10.0 * 200500.0 * 0.005)       # 10025 N/mm
    assert e.derived.kappa_floor == pytest.approx(50.0 * 200500.0 * 0.005)           # 50125 N/mm
    assert e.derived.contact_margin == pytest.approx(0.019)
    assert e.derived.implicit_dt == pytest.approx(1e-7) and e.derived.speed == 2000.0


def test_every_problem_of_a_scene_is_reported_at_once(tmp_path, capsys):
    """Three independent mistakes in one file (a misspelt key, a value out of range, a wrong type)
    are all named in one refusal, each as its one-problem message; the rules between keys follow
    once every value is valid, again all at once."""
    from pfem_skfem.cutting import demo_scene_path, main, parse_scene
    from pfem_skfem.cutting.scene import SceneError

    text = demo_scene_path().read_text()
    bad = (text.replace("[cut]\n", "[cut]\ntravle_mm = 0.1\n", 1)
               .replace("[material]\n", "[material]\nT_room_K = -5.0\n", 1)
               .replace("plots = true", "plots = 3", 1))
    with pytest.raises(SceneError) as err:
        parse_scene(bad)
    problems = err.value.problems
    assert len(problems) == 3
    assert str(err.value).startswith("3 problems in the scene:")
    assert any("unknown key [cut] travle_mm (did you mean 'travel_mm'?)" in p for p in problems)
    assert any(p.startswith("[material] T_room_K = -5.0 is out of range") for p in problems)
    assert any(p.startswith("[output] plots must be") for p in problems)
    # each alone gives exactly its own line, as before
    for fragment, alone in (("travle_mm", bad.replace("T_room_K = -5.0\n", "").replace("plots = 3", "plots = true")),):
        with pytest.raises(SceneError) as one:
            parse_scene(alone)
        assert one.value.problems == [p for p in problems if fragment in p]
    # the cross-key rules: two broken at once
    cross = (text.replace("h_min_mm = 0.01 ", "h_min_mm = 0.05 ", 1)
                 .replace("spacing_coarse_mm = 0.2 ", "spacing_coarse_mm = 0.02 ", 1))
    with pytest.raises(SceneError) as err:
        parse_scene(cross)
    assert len(err.value.problems) == 2
    assert {p.split(" ")[1] for p in err.value.problems} == {"spacing_coarse_mm", "h_min_mm"}
    path = tmp_path / "bad.toml"
    path.write_text(bad)
    assert main(["check", str(path)]) == 2
    assert "3 problems in the scene:" in capsys.readouterr().err
