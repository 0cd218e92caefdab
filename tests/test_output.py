"""Output: von Mises closed forms, VTK frames and .pvd collection (with resume), force log, plots."""

import json
import warnings
import xml.etree.ElementTree as ET

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import meshio  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import pfem_skfem.io as pio  # noqa: E402
from pfem_skfem.io import plots  # noqa: E402
from pfem_skfem.pfem import rectangle  # noqa: E402
from pfem_skfem.fem import State  # noqa: E402
from pfem_skfem.contact import Tool  # noqa: E402


def make_state(t=1.0e-4, seed=0):
    """A small state with every field filled with distinct random values."""
    points, tri = rectangle(1.0, 0.25, 8, 2)
    rng = np.random.default_rng(seed)
    s = State.initial(points, len(tri), 293.0)
    s.t, s.step = t, 7
    n, m = len(points), len(tri)
    s.u, s.v, s.a, s.contact_force = (rng.normal(size=(n, 2)) for _ in range(4))
    s.x = points + 1e-3 * s.u
    s.p, s.T = rng.normal(size=n), 293.0 + 100 * rng.random(n)
    s.stress = 500.0 * rng.normal(size=(m, 4))
    s.material.eps_p[:] = rng.random(m)
    s.material.J[:] = 1.0 + 1e-3 * rng.normal(size=m)
    s.eps_p_rate, s.heat_source = 1e4 * rng.random(m), 1e6 * rng.random(m)
    return s, tri


# ---------------------------------------------------------------------- von Mises
def test_von_mises_closed_forms():
    # uniaxial: only σ_xx = σ → σ
    assert pio.von_mises([[250.0, 0, 0, 0]])[0] == pytest.approx(250.0, rel=1e-14)
    # pure shear τ → √3 τ
    assert pio.von_mises([[0, 0, 100.0, 0]])[0] == pytest.approx(np.sqrt(3) * 100.0, rel=1e-14)
    # hydrostatic → 0, and adding a hydrostatic part changes nothing
    assert pio.von_mises([[-300.0, -300.0, 0.0, -300.0]])[0] == pytest.approx(0.0, abs=1e-12)
    s = np.array([[120.0, -40.0, 35.0, 25.0]])
    assert pio.von_mises(s + [[77.0, 77.0, 0.0, 77.0]])[0] == pytest.approx(pio.von_mises(s)[0])
    # plane-strain incompressible flow σ_zz = (σ_xx + σ_yy)/2 with σ_xx = −σ_yy = σ: √3 σ
    assert pio.von_mises([[50.0, -50.0, 0.0, 0.0]])[0] == pytest.approx(np.sqrt(3) * 50.0)
    # √(3/2 ‖dev σ‖²) on random tensors
    rng = np.random.default_rng(1)
    S = rng.normal(size=(20, 4))
    full = np.zeros((20, 3, 3))
    full[:, 0, 0], full[:, 1, 1], full[:, 2, 2] = S[:, 0], S[:, 1], S[:, 3]
    full[:, 0, 1] = full[:, 1, 0] = S[:, 2]
    dev = full - np.trace(full, axis1=1, axis2=2)[:, None, None] / 3 * np.eye(3)
    np.testing.assert_allclose(pio.von_mises(S), np.sqrt(1.5 * np.sum(dev**2, axis=(1, 2))),
                               rtol=1e-13)


# ---------------------------------------------------------------------- VTK
def test_vtu_roundtrip_exact(tmp_path):
    s, tri = make_state()
    series = pio.VTKSeries(tmp_path)
    path = series.write(s, tri, travel=0.123, point_data={"flag": np.arange(len(s.x))})
    points, triangles, pd_read, cd_read, fd = pio.read_frame(path)
    np.testing.assert_array_equal(points, s.x)
    np.testing.assert_array_equal(triangles, tri)
    pd, cd = pio.frame_fields(s, tri)
    assert set(pd) | {"flag"} == set(pd_read) and set(cd) == set(cd_read)
    for k, v in pd.items():
        np.testing.assert_array_equal(pd_read[k], v)
    np.testing.assert_array_equal(pd_read["displacement"][:, :2], s.u)
    np.testing.assert_array_equal(pd_read["flag"], np.arange(len(s.x)))
    for k, v in cd.items():
        np.testing.assert_array_equal(cd_read[k], v)
    np.testing.assert_array_equal(cd_read["stress_zz"], s.stress[:, 3])
    np.testing.assert_array_equal(cd_read["J"], s.material.J)
    # the Abaqus-sign pressure is the opposite of ours, exactly
    np.testing.assert_array_equal(pd_read["PRESS"], -s.p)
    assert fd["time"][0] == s.t and fd["TimeValue"][0] == s.t
    assert fd["travel"][0] == 0.123 and fd["step"][0] == 7
    # in the file (what ParaView lists) every documented field carries its unit in its name; the
    # FieldData holds only the frame's time, travel and step (no per-field unit arrays)
    assert set(pd) | set(cd) <= set(pio.FIELDS)
    m = meshio.read(path)
    assert set(m.point_data) == {f"{k} [{pio.FIELDS[k][1]}]" for k in pd} | {"flag"}
    assert set(m.cell_data) == {f"{k} [{pio.FIELDS[k][1]}]" for k in cd}
    assert {"temperature [K]", "contact_force [N/mm]", "pressure [MPa]", "PRESS [MPa]"} <= set(m.point_data)
    assert {"J [-]", "von_mises [MPa]", "eps_p_rate [1/s]"} <= set(m.cell_data)
    assert set(m.field_data) == {"TimeValue", "time", "travel", "step"}
    # ParaView's own reader sees the same names
    pv = pytest.importorskip("pyvista")
    grid = pv.read(path)
    assert "temperature [K]" in grid.point_data and "von_mises [MPa]" in grid.cell_data


def test_array_names_round_trip_for_every_field():
    for name in pio.FIELDS:
        assert pio.field_name(pio.vtk_array_name(name)) == name
    # a caller's extra array, and one whose bracket is part of a foreign name, keep their names
    assert pio.vtk_array_name("flag") == "flag" and pio.field_name("flag [x]") == "flag [x]"


def test_tool_series_beside_the_frames(tmp_path):
    s, tri = make_state()
    tool0 = Tool.from_cut(0.25, 0.05, x_tip=1.05, radius=0.025, speed=1000.0)
    series = pio.VTKSeries(tmp_path)
    for t in (0.0, 1e-5, 2e-5):
        s.t = t
        series.write(s, tri, travel=1000.0 * t, tool=tool0.position(t))
    tools = pvd_entries(tmp_path / "tool.pvd")
    frames = pvd_entries(tmp_path / "frame.pvd")
    assert [t for t, _ in tools] == [t for t, _ in frames] == [0.0, 1e-5, 2e-5]
    assert [f.replace("tool", "frame") for _, f in tools] == [f for _, f in frames]
    m = meshio.read(tmp_path / tools[-1][1])
    outline = tool0.position(2e-5).outline()
    np.testing.assert_array_equal(m.points[:, :2], outline)
    lines = m.cells_dict["line"]
    assert len(lines) == len(outline) and lines[-1].tolist() == [len(outline) - 1, 0]  # closed
    # the tip moved 0.02 mm in −x between the first and last frame (V = 1000 mm/s)
    x_first = meshio.read(tmp_path / tools[0][1]).points[:, 0].min()
    assert x_first - m.points[:, 0].min() == pytest.approx(0.02, abs=1e-12)
    assert m.field_data["time"][0] == 2e-5 and m.field_data["travel"][0] == pytest.approx(0.02)
    # resumed from a checkpoint at 1e-5 s: both listings drop the later frame
    again = pio.VTKSeries(tmp_path, truncate_after=1e-5)
    assert len(again.tool_frames) == 2 and [t for t, _ in pvd_entries(tmp_path / "tool.pvd")] == [0.0, 1e-5]
    pv = pytest.importorskip("pyvista")
    assert pv.get_reader(str(tmp_path / "tool.pvd")).time_values == pytest.approx([0.0, 1e-5])


def pvd_entries(path):
    root = ET.parse(path).getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    return [(float(d.get("timestep")), d.get("file")) for d in root.find("Collection")]


def test_pvd_lists_frames_and_survives_resume(tmp_path):
    s, tri = make_state()
    series = pio.VTKSeries(tmp_path, name="cut")
    times = [1e-5, 2.5e-5]
    for t in times:
        s.t = t
        series.write(s, tri)
    entries = pvd_entries(tmp_path / "cut.pvd")
    assert [e[0] for e in entries] == times
    assert all((tmp_path / f).exists() for _, f in entries)
    assert not list(tmp_path.glob(".*tmp"))  # no temporary files left behind

    resumed = pio.VTKSeries(tmp_path, name="cut")
    assert len(resumed) == 2 and list(resumed.times) == times
    s.t = 4e-5
    new = resumed.write(s, tri)
    entries = pvd_entries(tmp_path / "cut.pvd")
    assert [e[0] for e in entries] == times + [4e-5]
    assert len({f for _, f in entries}) == 3 and new.name == entries[-1][1]
    assert meshio.read(new).field_data["time"][0] == 4e-5

    # VTK's own PVD reader (what ParaView uses) sees the three time steps and the frame data
    pv = pytest.importorskip("pyvista")
    reader = pv.get_reader(str(tmp_path / "cut.pvd"))
    assert reader.time_values == pytest.approx(times + [4e-5], rel=1e-15)
    reader.set_active_time_value(4e-5)
    assert reader.read()[0].field_data["time"][0] == 4e-5

    # restart from a checkpoint at 2.5e-5 s: the later frame is dropped from the listing
    again = pio.VTKSeries(tmp_path, name="cut", truncate_after=2.5e-5)
    assert list(again.times) == times
    assert [e[0] for e in pvd_entries(tmp_path / "cut.pvd")] == times
    # a frame at a time already listed supersedes it (warns)
    s.t = 2.5e-5
    with pytest.warns(UserWarning, match="supersedes"):
        again.write(s, tri)
    assert [e[0] for e in pvd_entries(tmp_path / "cut.pvd")] == times

    # resume=False starts an empty (valid) collection at once
    assert len(pio.VTKSeries(tmp_path, name="cut", resume=False)) == 0
    assert pvd_entries(tmp_path / "cut.pvd") == []


# ---------------------------------------------------------------------- forces
def test_forcelog_roundtrip_and_resume(tmp_path):
    path = tmp_path / "forces.csv"
    t = np.arange(30) * 1e-7
    fc, ff = 180 + np.sin(t * 1e6), 50 + np.cos(t * 1e6)
    with pio.ForceLog(path, cutoff=2e5, fs=1e7, flush_every=4) as log:
        for k in range(20):
            log.log(t[k], 1e3 * t[k], fc[k], ff[k])
    d = pio.read_forces(path)
    assert list(d) == list(pio.FORCE_COLUMNS)
    np.testing.assert_allclose(d["time_s"], t[:20], rtol=1e-9)
    np.testing.assert_allclose(d["Fc_N_per_mm"], fc[:20], rtol=1e-9)
    np.testing.assert_allclose(d["Ff_N_per_mm"], ff[:20], rtol=1e-9)
    assert path.read_text().splitlines()[0] == ",".join(pio.FORCE_COLUMNS)

    # an interrupted write leaves a partial line: dropped on resume; appending continues
    with open(path, "a") as f:
        f.write("3.1e-06,0.0031,18")
    with pio.ForceLog(path, cutoff=2e5, fs=1e7) as log:
        assert log.rows == 20
        for k in range(20, 30):
            log.log(t[k], 1e3 * t[k], fc[k], ff[k])
    d2 = pio.read_forces(path)
    np.testing.assert_allclose(d2["time_s"], t, rtol=1e-9)
    np.testing.assert_allclose(d2["Fc_N_per_mm"], fc, rtol=1e-9)
    assert path.read_text().count("time_s") == 1

    # resume from a checkpoint: later rows dropped
    pio.ForceLog(path, truncate_after=t[9] * (1 + 1e-9)).close()
    assert len(pio.read_forces(path)["time_s"]) == 10


def test_forcelog_constant_signal_filtered_exactly(tmp_path):
    path = tmp_path / "forces.csv"
    kw = dict(wavelength=0.01, speed=1000.0, dt=1e-7)
    with pio.ForceLog(path, **kw) as log:
        for k in range(50):
            log.log(k * 1e-7, k * 1e-4, 187.5, 52.25)
    with pio.ForceLog(path, **kw) as log:  # resumed filter restarts at the last filtered value
        for k in range(50, 80):
            log.log(k * 1e-7, k * 1e-4, 187.5, 52.25)
    d = pio.read_forces(path)
    np.testing.assert_allclose(d["Fc_filtered_N_per_mm"], 187.5, rtol=1e-12)
    np.testing.assert_allclose(d["Ff_filtered_N_per_mm"], 52.25, rtol=1e-12)


def test_forcelog_filter_smooths_and_resume_is_continuous(tmp_path):
    """Resuming mid-run changes the filtered curve by no more than one step of its own variation."""
    t = np.arange(400) * 1e-7
    fc = 180 + 20 * np.sign(np.sin(2 * np.pi * t / 2e-5))  # square wave, period 20 µs
    kw = dict(cutoff=2e4, fs=1e7)
    a = tmp_path / "a.csv"
    with pio.ForceLog(a, **kw) as log:
        for k in range(400):
            log.log(t[k], 0.0, fc[k], 0.0)
    b = tmp_path / "b.csv"
    for lo, hi in ((0, 200), (200, 400)):
        with pio.ForceLog(b, **kw) as log:
            for k in range(lo, hi):
                log.log(t[k], 0.0, fc[k], 0.0)
    fa, fb = pio.read_forces(a)["Fc_filtered_N_per_mm"], pio.read_forces(b)["Fc_filtered_N_per_mm"]
    np.testing.assert_allclose(fa[:200], fb[:200], rtol=1e-9)
    assert np.ptp(fa[100:]) < 0.5 * np.ptp(fc)  # cut-off far below the square-wave frequency
    assert abs(fb[200] - fb[199]) <= np.max(np.abs(np.diff(fa))) + 1e-9


# ---------------------------------------------------------------------- plots
def check_png(path, min_bytes=5000):
    assert path.exists() and path.stat().st_size > min_bytes
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200
    assert img[..., :3].std() > 0.01  # not blank
    return img


def test_plot_forces(tmp_path):
    path = tmp_path / "forces.csv"
    with pio.ForceLog(path, wavelength=0.02, speed=1000.0, dt=1e-6) as log:
        for k in range(1000):
            s = k * 1e-3
            log.log(k * 1e-6, s, 190 * (1 - np.exp(-s / 0.1)) + 5 * np.sin(300 * s),
                    50 * (1 - np.exp(-s / 0.1)))
    steady = pio.plot_forces(path, tmp_path / "forces.png", window=(0.5, 1.0),
                                paper={"Fc": 196.0, "Ff": 62.0})
    check_png(tmp_path / "forces.png")
    assert steady["Fc"] == pytest.approx(190.0, abs=2.0)
    assert steady["Ff"] == pytest.approx(50.0, abs=1.0)


@pytest.mark.parametrize("backend", ["matplotlib", "auto"])
def test_plot_fields_and_mesh(tmp_path, backend):
    s, tri = make_state()
    tool = Tool.from_cut(0.25, 0.05, x_tip=0.8, radius=0.025)
    png = tmp_path / f"fields_{backend}.png"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "auto" warns if it has to fall back
        used = pio.plot_fields(s, tri, png, tool=tool, zoom=0.15, backend=backend,
                                  title="t = 0.1 ms")
    assert used in ("pyvista", "matplotlib") and (backend == "auto" or used == backend)
    check_png(png)
    pio.plot_mesh(s.x, tri, tmp_path / "mesh.png", tool=tool)
    check_png(tmp_path / "mesh.png")
    with pytest.raises(KeyError, match="unknown field"):
        pio.plot_fields(s, tri, png, fields=("nope",), backend="matplotlib")


# ---------------------------------------------------------------------- summary
def test_write_summary_numpy(tmp_path):
    data = {"Fc": np.float64(187.25), "n": np.int64(5), "ok": np.bool_(True),
            "hist": np.arange(3, dtype=np.float32), "nested": {"a": [np.float32(0.5), (1, 2)]},
            "bad": float("nan"), "path": tmp_path}
    p = pio.write_summary(tmp_path / "sub" / "summary.json", data)
    back = json.loads(p.read_text())
    assert back == {"Fc": 187.25, "n": 5, "ok": True, "hist": [0.0, 1.0, 2.0],
                    "nested": {"a": [0.5, [1, 2]]}, "bad": None, "path": str(tmp_path)}


def test_cutting_zone_and_colour_ranges():
    tool = Tool.from_cut(0.5, 0.1, x_tip=1.0, radius=0.025)
    box = plots.cutting_zone(tool, 0.1)
    assert box == pytest.approx((0.5, 1.3, 0.2, 0.9), abs=1e-12)  # tip (1.0, 0.4): 8 d × 7 d
    # "auto" reads the depth of cut off the free surface ahead of the tool
    points = np.array([[0.0, 0.0], [0.0, 0.5], [0.2, 0.5], [1.0, 0.4], [1.5, 0.4]])
    assert plots._zoom_box(points, tool, "auto") == pytest.approx(box, abs=1e-12)
    assert plots._zoom_box(points, None, "auto") == plots._zoom_box(points, None, None)
    # pressure: a diverging range centred at zero, over what the box shows
    v = np.array([-50.0, 10.0, 300.0, 20.0, 999.0])
    lo, hi = plots._clim(v, "point", points, None, (-0.1, 1.1, -0.1, 0.55), centred=True)
    # symmetric over the 1st-99th percentile of the four visible values: 99th = 300 - 0.03 * 280
    assert lo == -hi and hi == pytest.approx(300.0 - 0.03 * 280.0)
    spike = np.r_[np.linspace(-100.0, 100.0, 201), -3000.0]  # one node far beyond the rest
    xy = np.zeros((len(spike), 2))
    lo, hi = plots._clim(spike, "point", xy, None, (-1, 1, -1, 1), centred=True)
    assert hi == pytest.approx(98.99, abs=1e-9) and lo == -hi  # not 3000
    assert plots._clim(v, "point", points, None, (-0.1, 1.1, -0.1, 0.55)) == (-50.0, 300.0)
    assert "pressure" in plots.DIVERGING and "temperature" not in plots.DIVERGING
    assert [plots._scale_length(w) for w in (0.6, 1.0, 2.0, 0.07)] == [0.1, 0.2, 0.2, 0.01]


def test_summary_provenance_and_rounding():
    import datetime

    import pfem_skfem

    m = pio.run_metadata("a = 1\n", ["pfem-skfem", "run", "x y.toml"],
                         now=datetime.datetime(2026, 12, 15, 12, 0, tzinfo=datetime.timezone.utc))
    assert m["version"] == pfem_skfem.__version__ and m["date"] == "2026-12-15T12:00:00+00:00"
    assert m["command"] == "pfem-skfem run 'x y.toml'" and len(m["scene_sha256"]) == 64
    assert pio.run_metadata("a = 2\n", [])["scene_sha256"] != m["scene_sha256"]
    assert pio.run_metadata("", ["/x/pfem_skfem/__main__.py", "run"])["command"] == "pfem-skfem run"
    assert pio.round_to_resolution(0.19999999999999998, 0.0004) == 0.2
    assert pio.round_to_resolution(0.0123456, 0.0004) == 0.01235
    assert pio.round_to_resolution(12.3456, 1.0) == 12.3
    with pytest.raises(ValueError, match="resolution"):
        pio.round_to_resolution(1.0, 0.0)
    assert "N/mm" in pio.SUMMARY_UNITS["force"]
    # forces are per mm of thickness: the names say so (issue 12)
    assert "_N_per_mm" in pio.SUMMARY_UNITS["force"]
    assert [c for c in pio.FORCE_COLUMNS if c.startswith("F")] == [
        "Fc_N_per_mm", "Ff_N_per_mm", "Fc_filtered_N_per_mm", "Ff_filtered_N_per_mm"]


def test_plot_run_redraws_a_saved_run(tmp_path):
    """Synthetic run folder: scene.toml, forces.csv and three frames; any frame is redrawn."""
    from pfem_skfem.cutting import demo_scene_path, load_scene
    from pfem_skfem.cutting.saved import replot

    scene = load_scene(demo_scene_path())
    (tmp_path / "scene.toml").write_text(scene.to_toml())
    with pio.ForceLog(tmp_path / "forces.csv") as log:
        for k in range(1, 251):
            log.log(k * 4e-8, k * 4e-4, 180.0, 50.0)
    s, tri = make_state()
    s.x = s.x * [2.0, 2.0]  # the 2 mm × 0.5 mm workpiece of the scene
    series = pio.VTKSeries(tmp_path / "frames")
    tool0 = scene.tool()
    for t in (0.0, 1e-6, 1e-5):
        s.t = t
        series.write(s, tri, travel=scene.speed * t, tool=tool0.position(t))
    out = replot.plot_run(tmp_path)
    assert out["frame"] == 2 and out["time_s"] == 1e-5 and out["travel_mm"] == pytest.approx(0.1)
    assert out["steady"] == pytest.approx({"Fc_N_per_mm": 180.0, "Ff_N_per_mm": 50.0})
    check_png(out["fields_png"])
    check_png(out["forces_png"])
    first = replot.plot_run(tmp_path, frame=0, out_dir=tmp_path / "f0", forces=False)
    assert first["frame"] == 0 and first["forces_png"] is None
    check_png(first["fields_png"])
    assert replot.plot_run(tmp_path, frame=-3, out_dir=tmp_path / "f0")["frame"] == 0
    with pytest.raises(IndexError, match="frame 3 is not one of the 3 frames"):
        replot.plot_run(tmp_path, frame=3)
    with pytest.raises(FileNotFoundError, match="scene.toml"):
        replot.plot_run(tmp_path / "frames")


def test_plot_fields_falls_back_to_matplotlib_with_warning(tmp_path, monkeypatch):
    def no_opengl(*args, **kwargs):
        raise RuntimeError("no OpenGL context")

    monkeypatch.setattr(plots, "_plot_fields_pyvista", no_opengl)
    s, tri = make_state()
    with pytest.warns(UserWarning, match="falling back to matplotlib"):
        assert pio.plot_fields(s, tri, tmp_path / "f.png", fields=("von_mises",),
                               backend="auto") == "matplotlib"
    check_png(tmp_path / "f.png")
    with pytest.raises(RuntimeError, match="OpenGL"):
        pio.plot_fields(s, tri, tmp_path / "f.png", backend="pyvista")
