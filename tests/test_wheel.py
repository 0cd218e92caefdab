"""What a user gets from a built wheel, not from this checkout (issue 30 item 6).

The wheel is built from the checkout (``pip wheel``, as a release would), unpacked into its own
folder without dependencies (those of the test environment serve), and run from a working folder
outside the checkout: a file the package reads from ``validation/`` or any other path of the
checkout, and not from its own data, fails here.
"""

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel_install(tmp_path_factory):
    base = tmp_path_factory.mktemp("wheel")
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q",
                            "-w", str(base / "dist")], capture_output=True, text=True, timeout=600)
    if built.returncode != 0:
        pytest.skip(f"no wheel could be built here (pip wheel: {built.stderr.strip()[-300:]})")
    wheel = next((base / "dist").glob("pfem_skfem-*.whl"))
    target = base / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                    str(target), str(wheel)], check=True, capture_output=True, timeout=600)
    return wheel, target


def _run(target: Path, cwd: Path, *args):
    env = dict(os.environ, PYTHONPATH=str(target), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "pfem_skfem", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


def test_the_wheel_holds_the_package_data(wheel_install):
    wheel, _ = wheel_install
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "pfem_skfem/scenes/demo.toml" in names
    assert "pfem_skfem/cutting/planning/data/speed_accuracy_10.csv" in names
    assert "pfem_skfem/cutting/planning/data/error_model.csv" in names
    assert not any(n.startswith(("validation/", "tests/")) for n in names)


def test_plan_from_the_wheel_gives_measured_settings(wheel_install, tmp_path):
    """``pfem-skfem plan`` of a wheel: the package imported from the wheel's folder, the settings
    from the trade table it ships (not "no trade study measured"), as scene keys and values."""
    _, target = wheel_install
    where = subprocess.run([sys.executable, "-c", "import pfem_skfem; print(pfem_skfem.__file__)"],
                           cwd=tmp_path, env=dict(os.environ, PYTHONPATH=str(target)),
                           capture_output=True, text=True, check=True)
    assert where.stdout.strip().startswith(str(target))
    scene = target / "pfem_skfem" / "scenes" / "demo.toml"
    res = _run(target, tmp_path, "plan", str(scene), "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert isinstance(out["settings"], dict), out["settings"]
    for scheme in ("explicit", "implicit"):
        assert out["settings"][scheme]["keys"]["[scheme] name"] == scheme
    assert out["recommended"] in ("explicit", "implicit", "either")
    assert out["mesh"]["h_min_mm"] > 0          # the error model's points ship too


def test_verify_from_the_wheel_on_a_users_scene(wheel_install, tmp_path):
    """``pfem-skfem verify`` of a wheel on a scene written by the user (a short cut of the demo
    with another rake): stdout is the documented JSON alone."""
    _, target = wheel_install
    env = dict(os.environ, PYTHONPATH=str(target))
    make = ("from pfem_skfem.cutting import demo_scene_path, load_scene\n"
            "s = load_scene(demo_scene_path()).replace(scene={'name': 'mine'}, cut={'travel_mm': 0.012},"
            " tool={'rake_angle_deg': 5.0}, output={'plots': False, 'checkpoint_every_mm': 0.004,"
            " 'steady_window_mm': [0.006, 0.012], 'frame_every_mm': 0.006})\n"
            "open('mine.toml', 'w').write(s.to_toml())\n")
    subprocess.run([sys.executable, "-c", make], cwd=tmp_path, env=env, check=True, timeout=120)
    res = _run(target, tmp_path, "verify", "mine.toml", "--out", "v", "--levels", "3",
               "--workers", "1", "--outputs", "Fc,Ff", "--no-step-check", "--json")
    assert res.returncode == 0, res.stderr[-2000:]
    rep = json.loads(res.stdout)
    assert set(rep["outputs"]) == {"Fc_N_per_mm", "Ff_N_per_mm"}
    for o in rep["outputs"].values():
        assert {"value", "extrapolated", "error_bar_pct", "order", "convergence"} <= set(o)
    assert len(rep["levels"]) == 3 and all(lv["h_min_mm"] > 0 and lv["cpu_s_per_mm"] > 0
                                           for lv in rep["levels"])
    assert {"h_min_mm", "cpu_s_per_mm", "estimated_error_pct", "reason"} <= set(rep["recommended"])
    assert (tmp_path / "v" / "verify.json").is_file() and (tmp_path / "v" / "verify.md").is_file()
