"""End-to-end orthogonal cutting (issue 6): reduced validation, resume, failure handling, outputs.

The reduced validation runs the paper's 10 m/s case on a coarse mesh over 0.2 mm of travel with
both schemes (``validation/paper/reduced_cut.py --quick``); it is the slowest test of the suite.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from pfem_skfem.io import VTKSeries, read_forces
from pfem_skfem.cutting import main
from pfem_skfem.cutting import demo_scene_path, load_scene
from pfem_skfem.cutting import CuttingRun, RunFailure, resume_run, run_scene
from conftest import validation_script

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    mod = validation_script("reduced_cut")
    out = tmp_path_factory.mktemp("reduced")
    results = mod.run(quick=True, out=out)
    print("\n" + mod.table(results))
    return results, out


def test_reduced_cut_schemes_agree(reduced):
    """Steady cutting force of the two schemes within 5 % (issue 6), and both near the paper's
    Table 6 row at 10 m/s (180 N / 61 N; the measured values are in validation/results/reduced_cut.md).

    The bands are 0.9–1.15 × 180 N for F_c and 0.75–1.3 × 60 N for F_f: this mesh is coarser than
    the paper's (h_min 0.008 mm, not 0.004), which raises F_c by a few per cent, and F_f, carried by
    the tip, depends on its resolution (R/h_min = 3 here). Before the boundary was conformed to the
    tool, F_c rose with travel and was 272–281 N over this window; these bands reject that.
    """
    results, _ = reduced
    e, i = results["runs"]["explicit"], results["runs"]["implicit"]
    assert results["Fc_relative_difference"] < 0.05
    for r in (e, i):
        assert 0.9 * 180.0 < r["Fc_N_per_mm"] < 1.15 * 180.0
        assert 0.75 * 60.0 < r["Ff_N_per_mm"] < 1.3 * 60.0


def test_reduced_cut_forms_a_chip(reduced):
    """The chip of the window [0.1, 0.2] mm is 0.153 mm thick on the 10 m/s mesh study's finer
    levels (validation/results/converged_reference.md); its coarsest level, this mesh, reads 4 %
    less, so 6 % bounds it. The two schemes measured 0.156 / 0.157 mm (0.9 % apart)."""
    results, _ = reduced
    thickness = {}
    for scheme, r in results["runs"].items():
        assert r["chip"]["particles_lifted"] > 10
        thickness[scheme] = r["chip"]["thickness_mm"]
        assert thickness[scheme] == pytest.approx(0.153, rel=0.06), scheme
        assert r["chip"]["chip_ratio"] == pytest.approx(thickness[scheme] / 0.1, rel=1e-12)
    assert thickness["explicit"] == pytest.approx(thickness["implicit"], rel=0.03)


def test_reduced_cut_conserves_area_and_keeps_particles_out_of_the_tool(reduced):
    results, _ = reduced
    for scheme, r in results["runs"].items():
        assert r["remeshes"] >= 70
        assert r["max_rel_area_change"] < 1e-9
        # the boundary is conformed to the tool at every remesh: what it still cuts off are the
        # sagittas of chords up to 2 h_min long on the tip arc (measured 3.1e-4 / 3.0e-4 mm²
        # explicit / implicit), against 0.02 mm² of cut layer and 3e-3 mm² of overlap that had
        # built up by 0.15 mm of travel before the fix
        assert r["tool_overlap_removed_mm2"] < 0.05 * 0.1 * 0.2, scheme
        # explicit: predictor-corrector leaves ~round-off; implicit penalty (scale 1000): ≪ h_min
        limit = 1e-9 if scheme == "explicit" else 0.05 * 0.008
        assert r["max_penetration_mm"] < limit, scheme


def test_reduced_cut_outputs(reduced):
    _, out = reduced
    run = out / "implicit"
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "completed"
    wall = summary["wall_time_s"]
    for key in ("solve", "contact", "remesh", "output", "total"):
        assert wall[key] >= 0.0
    # the phases are disjoint parts of the run: their sum cannot exceed the total
    assert wall["solve"] + wall["contact"] + wall["remesh"] + wall["output"] <= wall["total"] * 1.001
    forces = read_forces(run / "forces.csv")
    assert forces["travel_mm"][-1] == pytest.approx(0.2, rel=1e-6)
    assert np.all(np.diff(forces["time_s"]) > 0)
    frames = VTKSeries(run / "frames", name="frame")
    assert len(frames) >= 3 and np.all(np.diff(frames.times) > 0)
    from pfem_skfem.io import read_frame
    _, _, point_data, cell_data, _ = read_frame(run / "frames" / frames.frames[-1].file)
    for name in ("displacement", "velocity", "pressure", "temperature"):
        assert name in point_data
    for name in ("von_mises", "eps_p", "eps_p_rate"):
        assert name in cell_data


def test_reduced_cut_tool_work_is_dissipated_plastically(reduced):
    """Power balance read by ``validation/decisions/diagnose_cut.py``: the tool's work rate F_c V goes into
    plastic dissipation (heat), elastic energy and kinetic energy; in a cut the first dominates
    (the full-scale 10 m/s runs: 0.88–0.95 of F_c V over 0.35–1 mm). A frame is one step and its
    plastic power is as noisy as the step's contact force (±30 %), so the mean over the frames is
    compared, within 0.6–1.3. Catches a heat source or plastic rate off by a factor (η_p, J, Δt)."""
    _, out = reduced
    diagnose = validation_script("diagnose_cut").diagnose
    for scheme in ("explicit", "implicit"):
        rows = [r for r in diagnose(out / scheme) if r["travel_mm"] >= 0.05]
        assert len(rows) >= 3, scheme
        fc = np.mean([r["Fc_N_per_mm"] for r in rows])
        plastic = np.mean([r["plastic_power_N_per_mm"] for r in rows])
        assert 0.6 < plastic / fc < 1.3, (scheme, plastic, fc)
        for r in rows:
            assert r["ahead_N_per_mm"] + r["behind_N_per_mm"] == pytest.approx(r["plastic_power_N_per_mm"], rel=1e-9)
            assert r["ahead_N_per_mm"] > 0.5 * r["plastic_power_N_per_mm"], (scheme, r)  # the shear zone does most


def _tiny_scene(travel=0.012, scheme="implicit"):
    return load_scene(demo_scene_path()).replace(
        cut={"travel_mm": travel}, scheme={"name": scheme},
        output={"plots": False, "checkpoint_every_mm": 0.004, "steady_window_mm": None})


@pytest.mark.parametrize("scheme", ["implicit", "explicit"])
def test_interrupted_run_resumes_to_the_same_result(tmp_path, scheme):
    """Stop after a checkpoint, resume from disk: same forces and final state as a straight run
    (checkpoints are written right after a remesh, where a fresh integrator starts anyway)."""
    straight = run_scene(_tiny_scene(scheme=scheme), tmp_path / "straight", progress=False)
    run = CuttingRun(_tiny_scene(scheme=scheme), tmp_path / "cut", progress=False)
    run._frame()
    while run.travel < 0.006 - 1e-12:
        run.step()
    assert run.c.next_checkpoint > 0.006  # a checkpoint was written at 0.004 mm or later
    del run
    resumed = resume_run(tmp_path / "cut", progress=False)
    assert resumed["status"] == "completed"
    assert resumed["steps"] == straight["steps"] and resumed["remeshes"] == straight["remeshes"]
    a = np.load(tmp_path / "straight" / "checkpoint.npz")
    b = np.load(tmp_path / "cut" / "checkpoint.npz")
    np.testing.assert_allclose(b["x"], a["x"], rtol=0, atol=1e-12)
    fa = read_forces(tmp_path / "straight" / "forces.csv")
    fb = read_forces(tmp_path / "cut" / "forces.csv")
    np.testing.assert_allclose(fb["Fc_N_per_mm"], fa["Fc_N_per_mm"], rtol=1e-9, atol=1e-9)


def test_numerical_failure_stops_with_the_last_good_state_on_disk(tmp_path, monkeypatch):
    """An explicit step above the stable limit (1.5× the global limit of every mesh, by the stable
    step the run's set-up receives) is caught (energy balance, inversion or NaN; one rescue remesh
    is allowed per interval, then the run stops): cause and step named, non-zero CLI exit, last
    good state saved."""
    import dataclasses
    from pfem_skfem.cutting.run import setup

    real = setup.stable_time_step

    def too_large(problem, x, cfl, **kw):
        est = real(problem, x, cfl=cfl, **kw)
        return dataclasses.replace(est, used=1.5 * est.global_ / cfl)

    monkeypatch.setattr(setup, "stable_time_step", too_large)
    out = tmp_path / "bad"
    with pytest.raises(RunFailure, match=r"energy balance|inverted|non-finite") as err:
        CuttingRun(_tiny_scene(travel=0.02, scheme="explicit"), out, progress=False).run()
    assert "step" in str(err.value)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"].startswith("failed")
    assert "step" in (out / "FAILED.txt").read_text()
    ck = np.load(out / "checkpoint.npz")
    assert np.all(np.isfinite(ck["x"]))
    assert (out / "failure.vtu").is_file()
    # the last good state is a valid start: resuming (on a fresh mesh of it, at the stable step
    # the plain driver takes) finishes the cut
    monkeypatch.undo()
    resumed = resume_run(out, progress=False)
    assert resumed["status"] == "completed" and not (out / "FAILED.txt").exists()


def test_cli_bad_scene_exits_2_before_running(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(demo_scene_path().read_text().replace("speed_m_s = 10", "speed_m_s = -10"))
    assert main(["run", str(bad), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "[cut] speed_m_s" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


class _InterruptedRun(CuttingRun):
    """A run whose 30th step is interrupted as by Ctrl-C."""

    def _advance(self):
        if self.c.step == 30:
            raise KeyboardInterrupt
        super()._advance()


def test_ctrl_c_leaves_a_resumable_checkpoint(tmp_path):
    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        _InterruptedRun(_tiny_scene(travel=0.02), out, progress=False).run()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == 30
    resumed = resume_run(out, progress=False)
    assert resumed["status"] == "completed"
    assert resumed["travel_mm"] == pytest.approx(0.02, rel=1e-9)


def test_frictionless_perfectly_plastic_cut_approaches_the_slip_line_force(tmp_path):
    """Lee & Shaffer's slip-line solution for a sharp frictionless tool of rake 0 on a
    rigid–perfectly-plastic material: F_c = 2kd (91.5 N for σ_y = 792 MPa, d = 0.1 mm), F_f = 0
    (``validation/analytic/slip_line_cut.py --quick``: two meshes, h_min 0.011 and 0.008 mm, 0.2 mm of
    travel). The spread shear zone does redundant work and elasticity adds some, so F_c/2kd > 1,
    and the excess falls with refinement: measured 1.274 and 1.234 (1.180 at h_min 0.004, the
    script's full study), F_f below 1 N. Bands: 1.0–1.35 × 2kd, the excess over 2kd at least 5 %
    smaller on the finer mesh (measured 14 %), halves of the window within 3 % (measured 2.4 %),
    F_f below 3 % of F_c. The mesh that filled the tool tip rose from 1.1 to 2.7 × 2kd over 0.4 mm."""
    mod = validation_script("slip_line_cut")
    results = mod.run(quick=True, out=tmp_path)
    print("\n" + mod.table(results))
    coarse, fine = results["rows"]
    for r in (coarse, fine):
        assert 1.0 < r["ratio"] < 1.35
        assert abs(r["Fc_first_half_N_per_mm"] - r["Fc_second_half_N_per_mm"]) < 0.03 * r["Fc_N_per_mm"]
        assert abs(r["Ff_N_per_mm"]) < 0.03 * r["Fc_N_per_mm"]
    assert fine["ratio"] - 1.0 < 0.95 * (coarse["ratio"] - 1.0)


def _coarse_cut(travel, name, **sections):
    """The demo scene coarsened to a few hundred particles, the tool touching from the start."""
    edits = {"mesh": {"spacing_fine_mm": 0.05, "spacing_coarse_mm": 0.2, "h_min_mm": 0.012},
             "cut": {"start_gap_mm": 0.0}}
    for section, values in sections.items():
        edits[section] = {**edits.get(section, {}), **values}
    return _tiny_scene(travel=travel, scheme=name).replace(**edits)


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_forms_assembly_gives_the_kernels_cut(tmp_path, scheme):
    """``[scheme] assembly = "forms"`` runs every operator through the scikit-fem forms: a tiny cut
    (0.005 mm of travel on a coarse mesh, two remeshes) gives the same states as the kernels to
    round-off — positions, velocities, stresses, temperatures and contact forces."""
    runs = {}
    for assembly in ("kernels", "forms"):
        # full Newton with direct solves: where the modified-Newton switch falls depends on
        # residual ratios, and GMRES stops at a relative residual of the correction tolerance, both
        # equal between the assemblies only to round-off (the same converged tests, not iterates)
        scene = _coarse_cut(0.005, scheme, scheme={"assembly": assembly},
                            implicit={"reuse_factorization": False, "krylov": False})
        run = CuttingRun(scene, tmp_path / assembly, progress=False)
        run.run()
        runs[assembly] = run
    a, b = runs["kernels"], runs["forms"]
    assert a.c.step == b.c.step and a.c.remeshes == b.c.remeshes >= 2
    np.testing.assert_array_equal(a.triangles, b.triangles)
    assert np.abs(a.state.contact_force).max() > 0.0   # the tool is cutting
    for name in ("x", "v", "stress", "T", "contact_force", "p"):
        ref, got = getattr(a.state, name), getattr(b.state, name)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9 * max(np.abs(ref).max(), 1e-300),
                                   err_msg=name)
    np.testing.assert_allclose(read_forces(tmp_path / "forms" / "forces.csv")["Fc_N_per_mm"],
                               read_forces(tmp_path / "kernels" / "forces.csv")["Fc_N_per_mm"], rtol=1e-9, atol=1e-9)


def test_refinement_does_not_depend_on_the_heat_fraction(tmp_path):
    """The refinement indicator is the stored plastic power σ_JC ė^p, not heat/η_p: a material
    that turns none of its plastic work into heat (η_p = 0) refines as one with η_p = 0.9 (under
    isothermal physics the two cuts are the same mechanics): the same particles inserted at the
    first remesh, and some are."""
    inserted = {}
    for eta_p in (0.0, 0.9):
        scene = _coarse_cut(0.004, "implicit", material={"eta_p": eta_p}, physics={"thermal": False})
        run = CuttingRun(scene, tmp_path / f"eta{eta_p}", progress=False)
        while run.c.remeshes == 0:
            run.step()
        inserted[eta_p] = run.c.inserted
    assert inserted[0.0] == inserted[0.9] > 0


def _chip_band(origin, angle_deg, t, length, *, H=0.5, d=0.1, x_tip0=2.0, cut=(0.5, 1.0),
               spacing=0.004, jitter=0.3, seed=0, flip=False):
    """Particles of a straight chip leg of thickness ``t`` (mm) leaving ``origin`` at
    ``angle_deg``: positions on a jittered grid, start positions that label the free face
    η = 0 and the tool face η = 1 (linear across, as a stream function of uniform flow), cut
    over the travel range ``cut``. ``flip`` puts the free face on the other side."""
    rng = np.random.default_rng(seed)
    e = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))])
    nrm = np.array([-e[1], e[0]])
    s_, n_ = np.meshgrid(np.arange(0.0, length, spacing),
                         np.linspace(0.0, t, int(round(t / spacing)) + 1))
    s_ = s_.ravel() + jitter * spacing * rng.uniform(-1, 1, s_.size)
    n_ = n_.ravel()
    x = origin + s_[:, None] * e + n_[:, None] * nrm
    eta = np.clip(n_ / t, 0.0, 1.0 - 1e-9)
    if flip:
        eta = 1.0 - 1e-9 - eta
    cut_at = cut[0] + (cut[1] - cut[0]) * (s_ / length)
    x0 = np.column_stack([x_tip0 - cut_at, H - eta * d])
    return x, x0


def test_chip_thickness_of_a_straight_leg_is_the_distance_between_its_faces():
    """A leg 0.15 mm thick (chip ratio 1.5) leaving at 60°: the median of the face pairs is the
    thickness; the jitter along the leg (0.3 of a spacing) biases a pair by (0.3 · 0.004)² /
    (2 · 0.15) < 1e-5 mm, so 1 % holds with room. The measure does not depend on which face
    layer defines the faces (0.1–0.25 of d)."""
    from pfem_skfem.cutting import chip_thickness
    x, x0 = _chip_band(np.array([1.0, 0.56]), 60.0, 0.15, 0.4)
    kw = dict(height=0.5, depth=0.1, x_tip0=2.0, cut_window=(0.5, 1.0))
    got = chip_thickness(x, x0, **kw)
    assert got["thickness_mm"] == pytest.approx(0.15, rel=0.01)
    q25, q75 = got["quartiles_mm"]
    assert q25 <= got["thickness_mm"] <= q75 and q75 - q25 < 0.01 * 0.15
    for layer in (0.1, 0.25):
        assert chip_thickness(x, x0, layer=layer, **kw)["thickness_mm"] == pytest.approx(
            got["thickness_mm"], rel=0.01)


def test_chip_thickness_of_a_curl_whose_eye_has_closed_is_one_leg():
    """The failure of a measure across the tool or the mesh boundary: a curled chip lies back on
    itself, free face on free face, with no boundary between the legs (the 1 mm cut at 10 m/s).
    Two legs 0.15 mm thick, stacked: across them the chip is 0.30 mm of material, but every
    free-face particle has its own tool face 0.15 mm away."""
    from pfem_skfem.cutting import chip_thickness
    leg_a, x0_a = _chip_band(np.array([1.0, 0.56]), 90.0, 0.15, 0.3, cut=(0.5, 1.0), flip=True)
    leg_b, x0_b = _chip_band(np.array([0.85, 0.56]), 90.0, 0.15, 0.3, cut=(0.0, 0.5), seed=1)
    # leg_a: tool face at x = 1.0, free face at 0.85; leg_b: free face at 0.85, tool face at 0.70
    x, x0 = np.vstack([leg_a, leg_b]), np.vstack([x0_a, x0_b])
    across = x[np.abs(x[:, 1] - 0.7) < 0.002, 0]
    assert across.max() - across.min() == pytest.approx(0.30, abs=0.005)   # one body 0.3 across
    for window in ((0.5, 1.0), (0.0, 1.0), (0.0, 0.5)):
        got = chip_thickness(x, x0, height=0.5, depth=0.1, x_tip0=2.0, cut_window=window)
        assert got["thickness_mm"] == pytest.approx(0.15, rel=0.01), window


def test_chip_thickness_measures_only_the_chip_cut_in_the_window_and_out_of_the_shear_zone():
    """A leg cut before the window (thinner, 0.10 mm) is left out; no free-face particle above
    H + d/2 in the window gives None; the face layer is checked."""
    from pfem_skfem.cutting import chip_thickness
    a, x0a = _chip_band(np.array([1.0, 0.56]), 90.0, 0.15, 0.3, cut=(0.5, 1.0))
    b, x0b = _chip_band(np.array([0.5, 0.56]), 90.0, 0.10, 0.3, cut=(0.1, 0.4))
    x, x0 = np.vstack([a, b]), np.vstack([x0a, x0b])
    kw = dict(height=0.5, depth=0.1, x_tip0=2.0)
    assert chip_thickness(x, x0, cut_window=(0.5, 1.0), **kw)["thickness_mm"] == pytest.approx(
        0.15, rel=0.01)
    assert chip_thickness(x, x0, cut_window=(0.1, 0.4), **kw)["thickness_mm"] == pytest.approx(
        0.10, rel=0.01)
    low = x.copy()
    low[:, 1] = 0.5 + 0.3 * 0.1       # every particle between H + d/4 and H + d/2: in the shear zone
    assert chip_thickness(low, x0, cut_window=(0.0, 1.0), **kw) is None
    with pytest.raises(ValueError, match="layer"):
        chip_thickness(x, x0, cut_window=(0.5, 1.0), layer=0.5, **kw)
