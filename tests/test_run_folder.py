"""A run folder never destroys a user's files and has one writer at a time.

``--overwrite`` clears only a folder a run of this package made and only when it holds nothing but
a run's outputs; anything else is refused by name with nothing deleted. A run, a resume and a plot
hold the folder's lock; a second writer is refused naming the first one's pid, and a lock left by
a killed process is free again.
"""

import os
import signal
import subprocess
import sys
import textwrap

import pytest

from pfem_skfem.cutting import CuttingRun, RunFolderError, plot_run, resume_run, run_scene
from pfem_skfem.cutting.cli import commands as cli
from pfem_skfem.cutting.run import RunFolderLock, foreign_entries
from pfem_skfem.cutting.run.folder import LOCK, MARKER

from conftest import coarse_scene


def _files(folder):
    """{relative path: bytes} of every file under ``folder`` but the lock (whose holder changes)."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != LOCK}


@pytest.fixture(scope="module")
def made_run(tmp_path_factory):
    """A completed tiny run's folder (made by the package, with its marker)."""
    folder = tmp_path_factory.mktemp("made") / "run"
    run_scene(coarse_scene("implicit", travel=0.004), folder, progress=False)
    return folder


def _copy(src, dst):
    import shutil
    shutil.copytree(src, dst, symlinks=True)
    return dst


def test_overwrite_refuses_a_users_folder_and_deletes_nothing(tmp_path, capsys):
    """The issue's case: `run scene.toml --out . --overwrite` in a folder holding the scene, a
    user's file and a subfolder, with the shell redirecting output into a file there."""
    home = tmp_path / "home"
    (home / "data").mkdir(parents=True)
    (home / "scene.toml").write_text(coarse_scene("explicit", travel=0.004).to_toml())
    (home / "important.txt").write_text("keep me\n")
    (home / "data" / "chapter1.tex").write_text("\\chapter{1}\n")
    (home / "out.log").write_text("")                     # the shell's redirect target
    before = _files(home)
    code = cli.main(["run", str(home / "scene.toml"), "--out", str(home), "--overwrite", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    for name in ("important.txt", "data/", "out.log"):
        assert name in err, err
    assert "nothing is deleted" in err and "Traceback" not in err
    assert _files(home) == before and not (home / MARKER).exists()
    # without --overwrite: refused too, and still nothing is touched
    assert cli.main(["run", str(home / "scene.toml"), "--out", str(home), "--no-progress"]) == 2
    assert _files(home) == before


def test_overwrite_clears_a_run_folder_of_its_outputs_only(tmp_path, made_run):
    folder = _copy(made_run, tmp_path / "run")
    (folder / "FAILED.txt").write_text("stale\n")
    (folder / ".forces.csv.abc123.tmp").write_text("half-written\n")     # an atomic-write leftover
    assert foreign_entries(folder) == []
    summary = run_scene(coarse_scene("implicit", travel=0.004), folder, progress=False, overwrite=True)
    assert summary["status"] == "completed"
    assert not (folder / "FAILED.txt").exists() and not (folder / ".forces.csv.abc123.tmp").exists()
    assert (folder / MARKER).is_file()


@pytest.mark.parametrize("plant, named", [
    (lambda f: (f / "notes.txt").write_text("mine\n"), "notes.txt"),
    (lambda f: (f / "frames" / "mine.vtu").write_text("mine\n"), "frames/mine.vtu"),
    (lambda f: (f / "analysis").mkdir(), "analysis/"),
    (lambda f: (f / "frames" / "sub").mkdir(), "frames/sub/"),
])
def test_a_run_folder_with_anything_a_run_does_not_write_is_not_cleared(tmp_path, made_run, plant, named):
    folder = _copy(made_run, tmp_path / "run")
    plant(folder)
    before = _files(folder)
    with pytest.raises(RunFolderError, match="holds files no run writes") as err:
        run_scene(coarse_scene("implicit", travel=0.004), folder, progress=False, overwrite=True)
    assert named in str(err.value)
    assert _files(folder) == before


def test_a_symlink_in_a_run_folder_is_foreign_and_its_target_survives(tmp_path, made_run):
    folder = _copy(made_run, tmp_path / "run")
    target = tmp_path / "thesis.tex"
    target.write_text("years of work\n")
    (folder / "forces.png").unlink(missing_ok=True)
    (folder / "forces.png").symlink_to(target)            # a run's name, but the user's link
    with pytest.raises(RunFolderError, match=r"forces\.png"):
        run_scene(coarse_scene("implicit", travel=0.004), folder, progress=False, overwrite=True)
    assert target.read_text() == "years of work\n" and (folder / "forces.png").is_symlink()


def test_a_folder_no_run_made_is_not_cleared_even_of_run_names(tmp_path, made_run):
    """Only run-output names, but no marker and no summary of this package: not a run's folder."""
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "scene.toml").write_text("# my scene\n")
    (folder / "forces.csv").write_text("my,measurements\n1,2\n")
    before = _files(folder)
    with pytest.raises(RunFolderError, match="not made by a run of this package"):
        run_scene(coarse_scene("implicit", travel=0.004), folder, progress=False, overwrite=True)
    assert _files(folder) == before


def test_a_run_folder_from_before_the_marker_is_recognised_by_its_summary(tmp_path, made_run):
    folder = _copy(made_run, tmp_path / "old")
    (folder / MARKER).unlink()
    summary = run_scene(coarse_scene("implicit", travel=0.004), folder, progress=False, overwrite=True)
    assert summary["status"] == "completed" and (folder / MARKER).is_file()


# ---------------------------------------------------------------------------------------- lock
def test_a_second_writer_is_refused_while_a_run_holds_the_folder(tmp_path):
    folder = tmp_path / "run"
    first = CuttingRun(coarse_scene("implicit", travel=0.004), folder, progress=False)
    before = _files(folder)
    with pytest.raises(RunFolderError, match=rf"being written by another process \(pid {os.getpid()}"):
        run_scene(coarse_scene("explicit", travel=0.004), folder, progress=False, overwrite=True)
    with pytest.raises(RunFolderError, match="a second plot"):
        plot_run(folder)
    assert _files(folder) == before                      # the refused writers changed nothing
    summary = first.run()                                # the holder finishes, then lets go
    assert summary["status"] == "completed"
    with RunFolderLock(folder) as lock:
        assert lock.held


def test_a_resume_is_refused_while_another_writer_holds_the_folder(tmp_path, made_run):
    folder = _copy(made_run, tmp_path / "run")
    (folder / "summary.json").write_text('{"status": "interrupted"}')
    before = _files(folder)
    with RunFolderLock(folder, "run"):
        with pytest.raises(RunFolderError, match="a second resume"):
            resume_run(folder, progress=False)
    assert _files(folder) == before


_HOLDER = textwrap.dedent("""
    import sys, time
    from pfem_skfem.cutting.run import RunFolderLock
    lock = RunFolderLock(sys.argv[1])
    print("locked", flush=True)
    time.sleep(120)
""")


def test_a_lock_held_by_another_process_names_it_and_a_killed_one_is_free(tmp_path, capsys):
    folder = tmp_path / "run"
    folder.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER, str(folder)], stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        scene = tmp_path / "s.toml"
        scene.write_text(coarse_scene("implicit", travel=0.004).to_toml())
        code = cli.main(["run", str(scene), "--out", str(folder), "--overwrite", "--no-progress"])
        err = capsys.readouterr().err
        assert code == 2 and f"pid {holder.pid}" in err and "Traceback" not in err
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    # the dead process's lock is released by the system: the folder can be written again
    with RunFolderLock(folder) as lock:
        assert lock.held


def test_a_study_case_another_process_runs_is_left_alone(tmp_path):
    """A case folder held by another writer (a second study on the same --out) is returned as
    busy, naming the holder, and its case.json and run are not touched."""
    from pfem_skfem.cutting.study.case import run_case

    case = tmp_path / "cases" / "c1"
    case.mkdir(parents=True)
    (case / "case.json").write_text('{"name": "c1", "scheme": "implicit"}')
    (case / "scene.toml").write_text(coarse_scene("implicit", travel=0.004).to_toml())
    before = _files(case)
    with RunFolderLock(case, "study case"):
        result = run_case(str(case))
    assert result["state"] == "busy" and f"pid {os.getpid()}" in result["cause"]
    assert _files(case) == before and not (case / "run").exists()
