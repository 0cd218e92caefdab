"""A resumed run equals the uninterrupted one (issue 12, "Run folders and resume").

Every case is a tiny coarse cut (a few hundred particles, 0.02 mm of travel, a remesh every
0.002 mm, a checkpoint every 0.004 mm) run straight once per scheme, then stopped and resumed:

* Ctrl-C (a real SIGINT) in the middle of a remesh interval: the checkpoint written is the last
  resume point (the state right after the last remesh), not the state of the moment;
* kill -9: the folder as a killed process leaves it (the last regular checkpoint, rows and frames
  past it, a ``running`` summary) — once emulated in-process by copying the folder mid-run, once
  with a real ``SIGKILL`` of a child process.

"Equal" is bit-equal: the forces (raw and filtered: the filter state is in the checkpoint), every
listed frame's points and fields, and the summary but its wall times.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import meshio
import numpy as np
import pytest

from pfem_skfem.cutting import CuttingRun, resume_run, run_scene
from pfem_skfem.cutting.run.driver import RunFolderError
from pfem_skfem.io import VTKSeries, read_forces
from conftest import coarse_scene

ROOT = Path(__file__).resolve().parents[1]
#: a step in the middle of a remesh interval (explicit: ~140 steps per interval, implicit: 5)
MID_INTERVAL = {"explicit": 333, "implicit": 23}


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """The uninterrupted run of each scheme: {scheme: folder}."""
    out = {}
    for scheme in ("explicit", "implicit"):
        out[scheme] = tmp_path_factory.mktemp(f"straight_{scheme}")
        run_scene(coarse_scene(scheme), out[scheme], progress=False, overwrite=True)
    return out


def _summary(folder):
    s = json.loads((Path(folder) / "summary.json").read_text())
    s.pop("wall_time_s")
    s.pop("cpu_time_s")
    s.pop("provenance")       # the date and command of each segment
    return s


def _frames(folder):
    series = VTKSeries(Path(folder) / "frames", name="frame")
    return series.times, [meshio.read(Path(folder) / "frames" / f.file) for f in series.frames]


def assert_same_run(got, ref):
    """Bit-equal forces, frames and summary (but wall times) of the run folders ``got``, ``ref``."""
    fg, fr = read_forces(got / "forces.csv"), read_forces(ref / "forces.csv")
    assert len(fg["time_s"]) == len(fr["time_s"]) > 10
    for col in fr:
        np.testing.assert_array_equal(fg[col], fr[col], err_msg=col)
    tg, mg = _frames(got)
    # the files of frames written after the resume point are gone with their listing
    listed = sorted(f.file for f in VTKSeries(got / "frames", name="frame").frames)
    assert sorted(p.name for p in (got / "frames").glob("frame_*.vtu")) == listed
    tr, mr = _frames(ref)
    np.testing.assert_array_equal(tg, tr)
    for a, b in zip(mg, mr):
        np.testing.assert_array_equal(a.points, b.points)
        np.testing.assert_array_equal(a.cells_dict["triangle"], b.cells_dict["triangle"])
        for name in b.point_data:
            np.testing.assert_array_equal(a.point_data[name], b.point_data[name], err_msg=name)
        for name in b.cell_data:
            np.testing.assert_array_equal(a.cell_data[name][0], b.cell_data[name][0], err_msg=name)
    assert _summary(got) == _summary(ref)


class _SigintRun(CuttingRun):
    """Sends itself a real SIGINT (Ctrl-C) before step ``stop``."""

    stop = 0

    def _advance(self):
        if self.c.step == self.stop:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)  # the KeyboardInterrupt arrives here
        super()._advance()


@pytest.fixture
def ctrl_c():
    """Ctrl-C raises KeyboardInterrupt, as at a terminal: a suite started in the background
    (``nohup … &``) inherits SIGINT ignored, and Python then installs no handler for it."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_ctrl_c_mid_interval_resumes_to_the_uninterrupted_run(tmp_path, straight, scheme, ctrl_c):
    out = tmp_path / "cut"
    run = _SigintRun(coarse_scene(scheme), out, progress=False)
    run.stop = MID_INTERVAL[scheme]
    with pytest.raises(KeyboardInterrupt):
        run.run()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == MID_INTERVAL[scheme]
    # the checkpoint is the last resume point: the state right after the last remesh
    meta = json.loads(str(np.load(out / "checkpoint.npz")["meta"]))
    assert 0 < meta["step"] < MID_INTERVAL[scheme]
    assert meta["counters"]["travel_since_remesh"] == 0.0
    resumed = resume_run(out, progress=False)
    assert resumed["status"] == "completed"
    assert_same_run(out, straight[scheme])


class _CopiedMidRun(CuttingRun):
    """Copies its folder at step ``at`` as a kill -9 would leave it (unflushed rows are lost)."""

    at, copy_to = 0, None

    def _advance(self):
        if self.c.step == self.at:
            shutil.copytree(self.out, self.copy_to)
        super()._advance()


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_killed_run_resumes_from_its_last_checkpoint_to_the_uninterrupted_run(tmp_path, straight, scheme):
    run = _CopiedMidRun(coarse_scene(scheme), tmp_path / "cut", progress=False)
    run.at, run.copy_to = MID_INTERVAL[scheme] * 2, tmp_path / "killed"
    run.run()
    killed = tmp_path / "killed"
    assert json.loads((killed / "summary.json").read_text())["status"] == "running"
    meta = json.loads(str(np.load(killed / "checkpoint.npz")["meta"]))
    assert 0 < meta["step"] < run.at   # a regular checkpoint, before the kill
    # the CPU time of the killed segment up to its checkpoint is kept, and the resumed run adds to it
    cpu_before = meta["counters"]["cpu_s"]
    assert cpu_before > 0.0
    resume_run(killed, progress=False)
    assert json.loads((killed / "summary.json").read_text())["cpu_time_s"] > cpu_before
    assert_same_run(killed, straight[scheme])
    assert_same_run(tmp_path / "cut", straight[scheme])   # and the run itself is reproducible


_CHILD = """
import sys
sys.path.insert(0, {tests!r})
from conftest import coarse_scene
from pfem_skfem.cutting import run_scene
run_scene(coarse_scene("explicit"), {out!r}, progress=False)
"""


def test_kill_9_of_a_real_process_resumes_to_the_uninterrupted_run(tmp_path, straight):
    out = tmp_path / "cut"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    child = subprocess.Popen([sys.executable, "-c", _CHILD.format(tests=str(ROOT / "tests"), out=str(out))],
                             env=env)
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline:
            # killed once a regular checkpoint past the start is on disk
            try:
                if json.loads(str(np.load(out / "checkpoint.npz")["meta"]))["step"] > 0:
                    break
            except (OSError, ValueError, KeyError):
                pass
            time.sleep(0.05)
        else:
            pytest.fail("no checkpoint within 120 s")
        child.send_signal(signal.SIGKILL)
    finally:
        child.wait()
    assert child.returncode == -signal.SIGKILL
    summary = json.loads((out / "summary.json").read_text())
    if summary["status"] == "completed":  # pragma: no cover - the child outran the poll
        pytest.skip("the child finished before it was killed")
    resume_run(out, progress=False)
    assert_same_run(out, straight["explicit"])


def test_explicit_runs_are_bit_reproducible(tmp_path, straight):
    """The stable-step eigsh is seeded: a second explicit run writes a byte-identical forces.csv."""
    run_scene(coarse_scene("explicit"), tmp_path / "again", progress=False)
    assert (tmp_path / "again" / "forces.csv").read_bytes() == \
        (straight["explicit"] / "forces.csv").read_bytes()


def test_resuming_a_completed_run_is_refused_and_changes_nothing(straight):
    folder = straight["implicit"]
    before = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    with pytest.raises(RunFolderError, match="already completed"):
        resume_run(folder, progress=False)
    after = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    assert after == before


def test_an_existing_run_folder_is_refused_unless_overwrite(tmp_path, straight):
    folder = tmp_path / "run"
    shutil.copytree(straight["implicit"], folder)
    (folder / "FAILED.txt").write_text("stale\n")
    (folder / "failure.vtu").write_text("stale\n")
    before = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    with pytest.raises(RunFolderError, match="already holds a run.*--overwrite"):
        run_scene(coarse_scene("implicit", travel=0.004), folder, progress=False)
    assert {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()} == before
    summary = run_scene(coarse_scene("implicit", travel=0.004), folder, progress=False, overwrite=True)
    assert summary["status"] == "completed" and summary["travel_mm"] == pytest.approx(0.004)
    # nothing of the old run is left: no stale failure, only the new run's frames
    assert not (folder / "FAILED.txt").exists() and not (folder / "failure.vtu").exists()
    frames = VTKSeries(folder / "frames", name="frame")
    assert sorted(p.name for p in (folder / "frames").glob("frame_*.vtu")) == \
        sorted(f.file for f in frames.frames)
    assert read_forces(folder / "forces.csv")["travel_mm"][-1] == pytest.approx(0.004, rel=1e-9)


def test_a_folder_that_holds_no_run_is_never_cleared(tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep me\n")
    for overwrite in (False, True):
        with pytest.raises(RunFolderError):
            run_scene(coarse_scene("implicit", travel=0.004), folder, progress=False, overwrite=overwrite)
    assert (folder / "notes.txt").read_text() == "keep me\n"
    (tmp_path / "file").write_text("")
    with pytest.raises(RunFolderError, match="is a file"):
        run_scene(coarse_scene("implicit", travel=0.004), tmp_path / "file", progress=False)
    with pytest.raises(RunFolderError, match="cannot create"):
        run_scene(coarse_scene("implicit", travel=0.004), tmp_path / "file" / "sub", progress=False)


@pytest.mark.parametrize("content", [b"", b"garbage", b"PK\x03\x04truncated"])
def test_an_unreadable_checkpoint_is_a_named_error(tmp_path, straight, content):
    folder = tmp_path / "run"
    shutil.copytree(straight["implicit"], folder)
    (folder / "summary.json").write_text('{"status": "interrupted"}')
    (folder / "checkpoint.npz").write_bytes(content)
    with pytest.raises(RunFolderError, match="is unreadable.*truncated, empty or not a checkpoint"):
        resume_run(folder, progress=False)


def test_force_log_resumed_with_its_filter_state_continues_the_filtered_column(tmp_path):
    """Split a noisy force history in two ForceLogs: with the saved filter state the filtered
    column is bit-equal to one log's; restarting at steady state on the last filtered value (the
    fallback for an old checkpoint) puts a kink in it."""
    from pfem_skfem.io import ForceLog

    rng = np.random.default_rng(0)
    rows = [(1e-9 * k, 1e-5 * k, 180.0 + 20.0 * rng.standard_normal(), 60.0 + 5.0 * rng.standard_normal())
            for k in range(1, 201)]
    spec = dict(speed=1e4, dt=1e-9, wavelength=2.5e-5 * 4)
    with ForceLog(tmp_path / "one.csv", **spec) as log:
        for r in rows:
            log.log(*r)
    for name, keep_state in (("split.csv", True), ("restarted.csv", False)):
        with ForceLog(tmp_path / name, **spec) as log:
            for r in rows[:120]:
                log.log(*r)
            state = log.filter_state
        with ForceLog(tmp_path / name, **spec, filter_state=state if keep_state else None) as log:
            for r in rows[120:]:
                log.log(*r)
    one, split, restarted = (read_forces(tmp_path / n) for n in ("one.csv", "split.csv", "restarted.csv"))
    for col in ("Fc_filtered_N_per_mm", "Ff_filtered_N_per_mm"):
        np.testing.assert_array_equal(split[col], one[col])
        assert np.abs(restarted[col][120:] - one[col][120:]).max() > 0.1
