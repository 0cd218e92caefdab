"""Mass scaling of the explicit scheme (issue 14, item 4): what it scales, what it leaves alone, the
refusals of its scene keys, and the guard on the chip's kinetic energy.

The forces of scaled cuts against unscaled and implicit ones are measured by
``validation/decisions/mass_scaling.py`` (``validation/results/mass_scaling.md``), not here.
"""

import json
import re

import numpy as np
import pytest

from pfem_skfem.cutting import CuttingRun, RunFailure, SceneError, demo_scene_path, load_scene, parse_scene
from pfem_skfem.cutting.scene.meaning import scene_warnings
from pfem_skfem.fem import Dirichlet, Problem, State
from pfem_skfem.integrators import ExplicitIntegrator, stable_time_step
from pfem_skfem.material import AISI_4340
from pfem_skfem.pfem import clouds

# never yields, no rate term: the motion depends on positions only, not on the step
ELASTIC = AISI_4340.replace(A=1e9, B=0.0, C=0.0)


def _distorted(n=5, seed=2):
    pts, tri = clouds.rectangle(1.0, 0.6, n, n, diagonal="alternate")
    inner = (pts[:, 0] > 1e-9) & (pts[:, 0] < 1 - 1e-9) & (pts[:, 1] > 1e-9) & (pts[:, 1] < 0.6 - 1e-9)
    pts = pts.copy()
    pts[inner] += 0.25 / n * np.random.default_rng(seed).uniform(-1, 1, (inner.sum(), 2))
    return pts, tri


def _problem(pts, tri, **kw):
    bottom = np.flatnonzero(pts[:, 1] < 1e-9)
    return Problem(tri, ELASTIC, dirichlet=(Dirichlet(np.repeat(bottom, 2), np.tile([0, 1], bottom.size), 0.0),),
                   **kw)


def test_every_stable_step_estimate_grows_by_the_square_root_of_the_factor():
    """Eq. 69 (√(E/ρ)), the element and the global eigenvalue bounds all see fρ. f = 4 scales every
    operand by a power of two, so the steps are exactly 2×; f = 10 to round-off (the Lanczos
    start vector is fixed, so the global bound is the same iteration on a scaled matrix)."""
    pts, tri = _distorted()
    prob = _problem(pts, tri)
    base = stable_time_step(prob, pts)
    for f, rtol in ((4.0, 0.0), (10.0, 1e-12)):
        st = stable_time_step(prob, pts, mass_scaling=f)
        for name in ("paper", "element", "global_", "used"):
            np.testing.assert_allclose(getattr(st, name), np.sqrt(f) * getattr(base, name), rtol=rtol,
                                       atol=0, err_msg=f"{name}, f = {f}")
        assert st.min_distance == base.min_distance
    with pytest.raises(ValueError, match="mass_scaling"):
        stable_time_step(prob, pts, mass_scaling=0.5)


@pytest.mark.parametrize("assembly", ["kernels", "forms"])
def test_the_inertial_mass_is_scaled_and_the_heat_capacity_is_not(assembly):
    """The lumped mass is f times the unscaled one (to round-off: ρ·f then ×dV₀/3), the lumped heat
    capacity ρc dV₀/3 and its forward-Euler stable step are the same arrays bit for bit."""
    pts, tri = _distorted()
    prob = _problem(pts, tri, thermal=True)
    s0 = State.initial(pts, tri.shape[0], 293.0)
    one = ExplicitIntegrator(prob, s0, 1e-9, assembly=assembly)
    ten = ExplicitIntegrator(prob, s0, 1e-9, assembly=assembly, mass_scaling=10.0)
    np.testing.assert_allclose(ten.mass, 10.0 * one.mass, rtol=4e-16, atol=0)
    np.testing.assert_array_equal(ten.heat.capacity, one.heat.capacity)
    assert ten.heat.stable_step == one.heat.stable_step
    with pytest.raises(ValueError, match="mass_scaling"):
        ExplicitIntegrator(prob, s0, 1e-9, mass_scaling=0.9)


def test_a_scaled_mass_is_the_same_motion_slowed_down():
    """Mass ×4 with the step ×2 and the start velocity ÷2 is the unscaled motion at half speed:
    x_{n+1} = x_n + h v_n + h²/2 a_n is unchanged when h → 2h, v → v/2, a → a/4, for a material
    whose response depends on positions only (elastic, no rate term, no heat). Every factor is a
    power of two, so the positions agree bit for bit (measured: 0; tolerance 1e-13 mm, round-off
    of 1 mm coordinates). Gravity (Earth's, 9.81e3 mm/s²) must keep the physical weight ρb: a
    scaled weight fρb leaves its acceleration b unscaled and moves the body 4e-10 mm off in
    these 200 steps (measured), 4000× the tolerance."""
    pts, tri = _distorted()
    prob = _problem(pts, tri, thermal=False, rate_dependent=False, body_force=np.array([0.0, -9.81e3]))
    v0 = np.stack([2000.0 * pts[:, 1], -500.0 * pts[:, 0] * pts[:, 1]], axis=1)   # mm/s
    v0[pts[:, 1] < 1e-9] = 0.0
    h = 0.5 * stable_time_step(prob, pts).used
    sa, sb = (State.initial(pts, tri.shape[0], 293.0, v) for v in (v0, 0.5 * v0))
    a = ExplicitIntegrator(prob, sa, h)
    b = ExplicitIntegrator(prob, sb, 2.0 * h, mass_scaling=4.0)
    for _ in range(200):
        sa, sb = a.step(sa), b.step(sb)
    assert np.abs(sa.u).max() > 1e-4                         # it has moved (≈ 2000 mm/s × 1e-7 s)
    np.testing.assert_allclose(sb.x, sa.x, rtol=0, atol=1e-13)
    np.testing.assert_allclose(sb.v, 0.5 * sa.v, rtol=0, atol=1e-9 * np.abs(sa.v).max())
    np.testing.assert_allclose(sb.stress, sa.stress, rtol=0, atol=1e-9 * np.abs(sa.stress).max())
    assert sb.t == pytest.approx(2.0 * sa.t, rel=1e-14)


def _scene(scheme="explicit", **explicit):
    """The demo scene's text for ``scheme`` with its ``[explicit]`` values replaced."""
    text = demo_scene_path().read_text().replace('name = "implicit"', f'name = "{scheme}"')
    for key, value in explicit.items():
        text, n = re.subn(rf"^{key} = \S+", f"{key} = {value}", text, flags=re.M)
        assert n == 1, key
    return text


@pytest.mark.parametrize("key, value", [("mass_scaling", 0.5), ("mass_scaling", 2e4),
                                        ("mass_scaling_kinetic_limit", 0.0),
                                        ("mass_scaling_kinetic_limit", 1.5)])
def test_the_scene_keys_refuse_values_out_of_range(key, value):
    with pytest.raises(SceneError, match=rf"\[explicit\] {key} = .* out of range"):
        parse_scene(_scene(**{key: value}))


def test_the_implicit_scheme_refuses_mass_scaling(tmp_path):
    """Refused, not ignored, whether the file says implicit or the run's override does; the
    override is refused before the output folder is made. A scaled explicit scene is warned."""
    scaled = _scene(mass_scaling=10.0)
    with pytest.raises(SceneError, match=r"\[explicit\] mass_scaling = 10.0 applies to the explicit"):
        parse_scene(_scene("implicit", mass_scaling=10.0))
    with pytest.raises(SceneError, match=r"\[explicit\] mass_scaling"):
        parse_scene(scaled, scheme="implicit")
    scene = parse_scene(scaled)
    assert any("mass_scaling = 10" in w for w in scene_warnings(scene))
    with pytest.raises(SceneError, match=r"\[explicit\] mass_scaling"):
        CuttingRun(scene, tmp_path / "imp", scheme="implicit", progress=False)
    assert not (tmp_path / "imp").exists()
    assert parse_scene(_scene(scheme="implicit")).explicit.mass_scaling == 1.0


def _cut(travel, **explicit):
    return load_scene(demo_scene_path(), "explicit").replace(
        cut={"travel_mm": travel}, output={"plots": False, "steady_window_mm": None}, explicit=explicit)


def test_the_guard_stops_a_scaled_run_by_name_with_its_last_state_on_disk(tmp_path):
    """Demo cut (10 m/s) at f = 100 with a limit of 1e-6: the first chip particles carry about
    3e-3 of the internal energy (measured 0.0035 at 0.029 mm of 0.05), so the guard stops the run
    there, naming the key, with the state it judged on disk."""
    out = tmp_path / "scaled"
    with pytest.raises(RunFailure, match=r"chip inertia.*\[explicit\] mass_scaling_kinetic_limit = 1e-06"):
        CuttingRun(_cut(0.05, mass_scaling=100.0, mass_scaling_kinetic_limit=1e-6), out, progress=False).run()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"].startswith("failed: chip inertia")
    assert summary["mass_scaling"] == 100.0
    peak = summary["inertia"]["peak_chip_kinetic_ratio"]
    assert 1e-6 < peak < 0.1 and summary["inertia"]["kinetic_limit"] == 1e-6
    assert summary["travel_mm"] < 0.05
    assert "chip inertia" in (out / "FAILED.txt").read_text()
    ck = np.load(out / "checkpoint.npz")
    assert np.all(np.isfinite(ck["x"])) and np.all(np.isfinite(ck["v"]))
    assert (out / "failure.vtu").is_file()


def test_factor_one_is_the_default_bit_for_bit_and_never_guarded(tmp_path):
    """mass_scaling = 1 is the unscaled scheme: even with the tightest limit the guard does not
    act, and the states are those of the default scene, bit for bit. The chip kinetic ratio is
    recorded all the same (the physical inertia, for comparison): > 0 once a chip has formed."""
    runs = {}
    for name, ex in (("default", {}), ("one", {"mass_scaling": 1.0, "mass_scaling_kinetic_limit": 1e-300})):
        run = CuttingRun(_cut(0.04, **ex), tmp_path / name, progress=False)
        runs[name] = (run, run.run())
    (a, sa), (b, sb) = runs["default"], runs["one"]
    assert sa["status"] == sb["status"] == "completed" and sa["steps"] == sb["steps"]
    for field in ("x", "v", "stress", "T", "p", "contact_force"):
        np.testing.assert_array_equal(getattr(b.state, field), getattr(a.state, field), err_msg=field)
    assert sb["inertia"] == sa["inertia"] and sa["inertia"]["kinetic_limit"] is None
    assert 0.0 < sa["inertia"]["peak_chip_kinetic_ratio"] < 1e-3


def test_the_quick_sweep_scales_the_steps_and_the_chip_inertia_with_the_factor(tmp_path):
    """``validation/decisions/mass_scaling.py --quick`` (5 m/s, 0.04 mm, f = 1 and 100): the explicit step is
    √f = 10× longer on the same first mesh (steps measured 7642 / 796 = 9.6; the meshes then part a
    little), the chip's kinetic ratio r grows as f (measured 118×: the heavier chip's velocity
    is not quite the same), and F_c stays within 3 % (measured +0.4 %; its sampling error over this
    0.02 mm window is ±4 %). The full sweep is validation/results/mass_scaling.md."""
    from conftest import validation_script

    mod = validation_script("mass_scaling")
    results = mod.run(quick=True, out=tmp_path)
    one, hundred = results["rows"][5.0]
    assert one["status"] == hundred["status"] == "completed"
    assert 8.0 < one["steps"] / hundred["steps"] < 12.0
    assert 50.0 < hundred["peak_ratio"] / one["peak_ratio"] < 200.0
    assert abs(hundred["dFc"]) < 0.03
    assert "## 5 m/s" in mod.table(results)
