"""A checkpoint is tied to its run: it is checked whole before a resume, and refused by name.

An interrupted tiny cut is tampered with, one fault at a time (a checkpoint of another scene, a
time outside the cut, a triangle index past the particles, a short field, a non-finite value, an
edited array under its checksum); each is refused with its cause (exit 3 at the command line) and
leaves the folder unchanged. The untampered copy resumes to completion (the control), and so does
a checkpoint whose scene lacks a key added to the schema later, as long as the key holds its
default: the resolved model is compared, not the file's text.
"""

import json
import shutil

import numpy as np
import pytest

from pfem_skfem.cutting import RunFolderError, resume_run
from pfem_skfem.cutting.cli import commands as cli
from pfem_skfem.cutting.run.checkpoint import CheckpointError, _digest

from conftest import coarse_scene, interrupted_run

TRAVEL = 0.008


def _interrupted(folder, **sections):
    """A run of the coarse scene stopped past its first regular checkpoint (0.004 mm)."""
    return interrupted_run(folder, coarse_scene("implicit", travel=TRAVEL, **sections))


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    return _interrupted(tmp_path_factory.mktemp("ck") / "run")


@pytest.fixture(scope="module")
def other_scene(tmp_path_factory):
    """The same cut with another friction coefficient."""
    return _interrupted(tmp_path_factory.mktemp("other") / "run", tool={"friction": 0.3})


def _tamper(folder, change, *, keep_checksum=False):
    """Rewrite ``folder``'s checkpoint.npz after ``change(arrays, meta)``; its checksum is
    recomputed unless ``keep_checksum`` (then the edit is under the old one)."""
    path = folder / "checkpoint.npz"
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays.pop("meta")))
    change(arrays, meta)
    if not keep_checksum:
        meta["sha256"] = _digest(arrays)
    np.savez(path, meta=np.array(json.dumps(meta)), **arrays)


def _files(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != ".pfem_skfem_lock"}


def _set(meta_key, value):
    return lambda arrays, meta: meta.__setitem__(meta_key, value)


def _edit(name, fn):
    def change(arrays, meta):
        arrays[name] = fn(arrays[name])
    return change


FAULTS = [
    ("negative-time", _set("t", -1.0), False, r"time t = -1\.0 s must be a finite number >= 0"),
    ("past-the-end", _set("t", 1.0), False, r"lies beyond the cut's end"),
    ("bad-step", _set("step", -3), False, r"step = -3 must be an integer >= 0"),
    ("triangle-index", _edit("triangles", lambda t: np.where(t == t.max(), 10**6, t)), False,
     r"triangles holds the particle index 1000000, outside 0 … \d+"),
    ("segment-index", _edit("segments", lambda s: s - s.min() - 1), False, r"segments holds the particle index -1"),
    ("short-T", _edit("T", lambda a: a[:10]), False, r"T has 10 rows for the checkpoint's \d+ particles"),
    ("short-stress", _edit("stress", lambda a: a[:-1]), False, r"stress has \d+ rows for the checkpoint's \d+ elements"),
    ("nan-velocity", _edit("v", lambda a: np.where(np.arange(a.size).reshape(a.shape) == 0, np.nan, a)), False,
     r"v holds non-finite values"),
    ("edited-x", _edit("x", lambda a: a + 1e-6), True, r"do not match their checksum"),
    ("unknown-scheme", _set("scheme", "leapfrog"), False, r"scheme 'leapfrog' is not"),
    ("no-temperature", lambda arrays, meta: arrays.pop("T"), False, r"it has no T"),
]


@pytest.mark.parametrize("name, change, keep_checksum, message", FAULTS, ids=[f[0] for f in FAULTS])
def test_a_tampered_checkpoint_is_refused_by_name_and_changes_nothing(tmp_path, interrupted, name,
                                                                      change, keep_checksum, message):
    folder = shutil.copytree(interrupted, tmp_path / "run")
    _tamper(folder, change, keep_checksum=keep_checksum)
    before = _files(folder)
    with pytest.raises(CheckpointError, match=message):
        resume_run(folder, progress=False)
    assert _files(folder) == before


def test_the_command_line_refuses_it_with_exit_3(tmp_path, interrupted, capsys):
    folder = shutil.copytree(interrupted, tmp_path / "run")
    _tamper(folder, _set("t", -1.0))
    assert cli.main(["resume", str(folder), "--no-progress"]) == 3
    err = capsys.readouterr().err
    assert "time t = -1.0 s" in err and "Traceback" not in err


def test_a_checkpoint_of_another_scene_is_refused_naming_the_keys(tmp_path, interrupted, other_scene, capsys):
    folder = shutil.copytree(interrupted, tmp_path / "run")
    shutil.copy(other_scene / "checkpoint.npz", folder / "checkpoint.npz")
    before = _files(folder)
    with pytest.raises(CheckpointError, match=r"another scene than \S*scene\.toml \(\[tool\] friction = 0\.3 in the checkpoint, "
                                              r"0\.0 in the scene\)"):
        resume_run(folder, progress=False)
    assert cli.main(["resume", str(folder), "--no-progress"]) == 3
    assert "another scene" in capsys.readouterr().err
    assert _files(folder) == before


def test_the_untampered_copy_resumes(tmp_path, interrupted):
    folder = shutil.copytree(interrupted, tmp_path / "run")
    assert resume_run(folder, progress=False)["status"] == "completed"


def test_a_key_added_to_the_schema_later_does_not_invalidate_a_checkpoint(tmp_path, interrupted):
    """A checkpoint written before a key existed lacks it: accepted while the scene holds the
    key's default, refused once the scene sets another value."""
    from pfem_skfem.cutting.scene import SCHEMA

    section, key = "remesh", "conform_dip_hmin"
    folder = shutil.copytree(interrupted, tmp_path / "run")
    _tamper(folder, lambda arrays, meta: meta["scene"][section].pop(key))
    scene_toml = (folder / "scene.toml").read_text()
    assert f"{key} = {SCHEMA[section][key].default!r}" in scene_toml     # the scene holds the default
    assert resume_run(folder, progress=False)["status"] == "completed"

    folder = shutil.copytree(interrupted, tmp_path / "run2")
    _tamper(folder, lambda arrays, meta: meta["scene"][section].pop(key))
    (folder / "scene.toml").write_text(scene_toml.replace(f"{key} = {SCHEMA[section][key].default!r}",
                                                          f"{key} = {2 * SCHEMA[section][key].default!r}"))
    with pytest.raises(CheckpointError, match=rf"\[{section}\] {key}"):
        resume_run(folder, progress=False)


def test_a_checkpoint_from_before_the_checks_still_resumes(tmp_path, interrupted):
    """No scene and no checksum in its metadata (written before they were): the structure is
    still checked, and it resumes."""
    folder = shutil.copytree(interrupted, tmp_path / "run")

    def strip(arrays, meta):
        meta.pop("scene")

    _tamper(folder, strip)
    path = folder / "checkpoint.npz"
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays.pop("meta")))
    meta.pop("sha256")
    np.savez(path, meta=np.array(json.dumps(meta)), **arrays)
    assert resume_run(folder, progress=False)["status"] == "completed"


def _drop_force_rows(keep):
    def change(folder):
        lines = (folder / "forces.csv").read_text().splitlines(keepends=True)
        (folder / "forces.csv").write_text("".join(lines[:1 + keep]))
    return change


LOST = [
    ("forces-deleted", lambda f: (f / "forces.csv").unlink(), r"forces\.csv is missing or unreadable"),
    ("forces-cut-short", _drop_force_rows(3), r"forces\.csv holds 3 rows up to the checkpoint's time, the run had logged \d+"),
    ("pvd-deleted", lambda f: (f / "frames" / "frame.pvd").unlink(), r"frames/frame\.pvd is missing"),
    ("frame-deleted", lambda f: (f / "frames" / "frame_000000.vtu").unlink(), r"frames/frame_000000\.vtu is missing"),
]


@pytest.mark.parametrize("name, lose, message", LOST, ids=[c[0] for c in LOST])
def test_a_resume_refuses_outputs_lost_since_the_checkpoint(tmp_path, interrupted, name, lose, message):
    """The issue's case: forces.csv deleted, and the resume wrote 45 of 125 rows with exit 0. Now
    the files a resume appends to are checked against the checkpoint's counters first."""
    folder = shutil.copytree(interrupted, tmp_path / "run")
    lose(folder)
    before = _files(folder)
    with pytest.raises(RunFolderError, match=message):
        resume_run(folder, progress=False)
    assert _files(folder) == before            # refused before anything was rewritten


def test_rows_past_the_checkpoint_may_be_lost(tmp_path, interrupted):
    """Rows and frames after the checkpoint's time are a resume's to rewrite: losing them is no
    loss (a killed run leaves them half written)."""
    folder = shutil.copytree(interrupted, tmp_path / "run")
    with np.load(folder / "checkpoint.npz") as ck:
        t = json.loads(str(ck["meta"]))["t"]
    lines = (folder / "forces.csv").read_text().splitlines(keepends=True)
    kept = [ln for ln in lines[1:] if float(ln.split(",")[0]) <= t * (1 + 1e-9)]
    assert len(kept) < len(lines) - 1                     # there were rows past it
    (folder / "forces.csv").write_text(lines[0] + "".join(kept))
    assert resume_run(folder, progress=False)["status"] == "completed"
