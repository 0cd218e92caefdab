"""One case of a study on disk, and the task a dask worker runs for it.

A case folder ``cases/<name>/`` holds ``case.json`` (scheme, overrides, CPU time spent so far),
``scene.toml`` (the scene it runs), ``log.txt`` (the run's log) and ``run/``, the run folder of
:class:`~pfem_skfem.cutting.run.CuttingRun` (forces, frames, checkpoint, summary). Everything is
relative to the case folder, so a study folder can be moved and still resumes; and the state of
a case is read from its folder alone:

* ``done``: ``run/summary.json`` says ``completed``, or the case was adopted from a results table
  of an earlier study (``adopted.json``: its row and where it came from; :func:`adopt_case`);
* ``failed``: ``run/FAILED.txt`` exists, or the task recorded a failure in ``case.json``;
* ``partial``: a checkpoint exists (an interrupted or killed run: it resumes from it);
* ``pending``: nothing has run yet.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import time
from pathlib import Path

__all__ = ["adopt_case", "adopted_row", "case_change", "case_state", "checked_case", "code_revision", "prepare_case",
           "read_case", "reset_case", "run_case", "scene_sha256"]

#: single-threaded workers: BLAS and numba would otherwise each start a thread per core and the
#: cases of a study would fight over the cores they share
THREAD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "NUMBA_NUM_THREADS": "1"}


def code_revision() -> str:
    """The code a case ran with: the git commit of the package's checkout (``+dirty`` with
    uncommitted changes to it), else the package version. A study's rows may come from several
    machines and sessions (``--adopt``); this says which code made each."""
    import subprocess

    from ... import __version__

    root = Path(__file__).resolve().parents[2]
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"],
                             capture_output=True, text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "pfem_skfem"],
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return __version__
    return (rev + ("+dirty" if dirty else "")) if rev else __version__


def read_case(case_dir: str | Path) -> dict:
    """``case.json`` of a case folder (empty dict if absent or unreadable)."""
    try:
        return json.loads((Path(case_dir) / "case.json").read_text())
    except (OSError, ValueError):
        return {}


def scene_sha256(scene, scheme: str) -> str:
    """SHA-256 of a case's resolved model: every key of its scene (defaults filled in) and its
    scheme, as canonical JSON. Recorded in ``case.json``; a key added to the schema later enters
    the hash with its default, which is why a change is judged by :func:`case_change` on the
    resolved scenes rather than by comparing hashes across versions."""
    import hashlib

    data = scene.to_dict()
    data["scheme"]["name"] = scheme
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def checked_case(case_dir: Path) -> dict:
    """``case.json`` of an existing case folder, or :class:`~.file.StudyError` naming the case
    (missing, unreadable, or not a case record); :func:`read_case` is the lenient reader."""
    from .file import StudyError

    path = case_dir / "case.json"
    try:
        meta = json.loads(path.read_text())
        if not isinstance(meta, dict) or not isinstance(meta.get("scheme"), str):
            raise ValueError("not a case record (no scheme)")
        return meta
    except FileNotFoundError:
        raise StudyError(f"case {case_dir.name!r}: {path} is missing (the study stopped while "
                         f"creating the case): start the study again from its file, or delete "
                         f"the case folder") from None
    except (OSError, ValueError, UnicodeDecodeError) as err:
        raise StudyError(f"case {case_dir.name!r}: {path} is unreadable ({err}): repair it, or "
                         f"delete the case folder to run the case again") from None


def case_change(case_dir: str | Path, scene, scheme: str) -> str | None:
    """What differs between the case already in ``case_dir`` and the case ``scene``/``scheme``
    of the study file: None for a new or an unchanged case, else the changes ("[cut] travel_mm
    0.03 → 0.04"). Judged on the resolved models (the folder's ``scene.toml`` read with today's
    schema), so a key added to the schema later, holding its default, is no change. A case folder
    whose ``case.json`` or ``scene.toml`` is unreadable is a :class:`~.file.StudyError`."""
    from ..scene import SceneError, parse_scene
    from .file import StudyError

    case_dir = Path(case_dir)
    if not case_dir.is_dir():
        return None
    meta = checked_case(case_dir)
    try:
        old = parse_scene((case_dir / "scene.toml").read_text(encoding="utf-8")).to_dict()
    except (OSError, UnicodeDecodeError, SceneError) as err:
        raise StudyError(f"case {case_dir.name!r}: its scene.toml is unreadable ({err}): repair "
                         f"it, or delete the case folder to run the case again") from None
    changes = [] if meta["scheme"] == scheme else [f"scheme {meta['scheme']} → {scheme}"]
    new = scene.to_dict()
    old["scheme"]["name"] = new["scheme"]["name"] = None     # the case's scheme is compared above
    for section, keys in new.items():
        for key, value in keys.items():
            if old[section][key] != value:
                changes.append(f"[{section}] {key} {old[section][key]!r} → {value!r}")
    return "; ".join(changes) or None


def reset_case(case_dir: str | Path) -> None:
    """Remove what a case folder holds (its record, scene, log, adoption and run), under the
    case's lock, so that :func:`prepare_case` makes it anew. Its ``run/`` is cleared as
    ``overwrite`` clears a run folder: a run folder holding anything a run does not write is
    refused (:class:`~pfem_skfem.cutting.run.RunFolderError`) and nothing is removed."""
    from ..run import RunFolderError, RunFolderLock, foreign_entries, made_by_a_run

    case_dir = Path(case_dir)
    with RunFolderLock(case_dir, "study case"):
        run = case_dir / "run"
        if run.is_dir():
            foreign = foreign_entries(run)
            if foreign or not made_by_a_run(run):
                raise RunFolderError(f"case {case_dir.name!r}: its run folder {run} holds files no "
                                     f"run writes ({', '.join(foreign) or 'no run marker'}): not "
                                     f"cleared; move them first")
            with RunFolderLock(run, "run"):
                for entry in run.iterdir():
                    if entry.is_dir():
                        for f in entry.iterdir():
                            f.unlink()
                        entry.rmdir()
                    else:
                        entry.unlink()
            run.rmdir()
        for name in ("case.json", "scene.toml", "log.txt", "adopted.json"):
            (case_dir / name).unlink(missing_ok=True)


def _write_case(case_dir: Path, data: dict) -> None:
    tmp = case_dir / "case.json.tmp"
    tmp.write_text(json.dumps(data, indent=1))
    tmp.replace(case_dir / "case.json")


def prepare_case(case_dir: str | Path, name: str, scene, scheme: str, overrides: dict) -> None:
    """Create a case folder (once): its scene (a :class:`~pfem_skfem.cutting.scene.loader.Scene`),
    scheme, overrides and the hash of its resolved model (:func:`scene_sha256`). An existing case
    is left as it is (:func:`case_change` judges whether it is still the study file's)."""
    case_dir = Path(case_dir)
    if (case_dir / "case.json").is_file():
        return
    case_dir.mkdir(parents=True, exist_ok=True)
    (case_dir / "scene.toml").write_text(scene.to_toml())
    _write_case(case_dir, {"name": name, "scheme": scheme, "overrides": overrides, "cpu_s": 0.0,
                           "failure": None, "scene_sha256": scene_sha256(scene, scheme)})


def adopt_case(case_dir: str | Path, row: dict, source: str) -> None:
    """Take a done row of an earlier study's results table as this case's result.

    A study that outlives the machine it ran on (a session, a lent node) keeps only its small
    results table; adopting its done rows lets the study go on from there without running them
    again. The row is kept as it was read (``adopted.json``, with ``source``, the table it came
    from); the case has no run folder, so its forces and frames are not on this machine."""
    case_dir = Path(case_dir)
    tmp = case_dir / "adopted.json.tmp"
    tmp.write_text(json.dumps({"source": source, "row": row}, indent=1))
    tmp.replace(case_dir / "adopted.json")


def adopted_row(case_dir: str | Path) -> tuple[dict, str] | None:
    """(row, source) of an adopted case, or None."""
    try:
        data = json.loads((Path(case_dir) / "adopted.json").read_text())
    except (OSError, ValueError):
        return None
    return data["row"], data["source"]


def case_state(case_dir: str | Path) -> str:
    """``"done"``, ``"failed"``, ``"partial"`` or ``"pending"`` (see the module docstring)."""
    run = Path(case_dir) / "run"
    try:
        status = json.loads((run / "summary.json").read_text()).get("status", "")
    except (OSError, ValueError):
        status = ""
    if status == "completed":
        return "done"
    if not run.is_dir() and (Path(case_dir) / "adopted.json").is_file():
        return "done"
    if (run / "FAILED.txt").is_file() or read_case(case_dir).get("failure"):
        return "failed"
    if (run / "checkpoint.npz").is_file():
        return "partial"
    return "pending"


def run_case(case_dir: str, retry_failed: bool = False) -> dict:
    """Run (or resume) one case to its end; the task of a dask worker.

    A done case is not run again; a partial one resumes from its checkpoint; a failed one is
    skipped unless ``retry_failed`` (it then resumes from its last good state). A failure is
    recorded with its named cause in ``case.json`` and returned, never raised, so that one failing
    case does not stop the others. The case folder is locked for the task
    (:class:`~pfem_skfem.cutting.run.RunFolderLock`): a case another process is running is left
    alone and returned as ``"busy"``. Returns ``{"name", "state", "cause"}``.
    """
    from ..run import RunFolderError, RunFolderLock

    case_dir = Path(case_dir)
    try:
        lock = RunFolderLock(case_dir, "study case")
    except RunFolderError as err:    # another study is running this case: leave it to that one
        return {"name": read_case(case_dir).get("name", case_dir.name), "state": "busy",
                "cause": str(err)}
    with lock:
        return _run_locked_case(case_dir, retry_failed)


def _run_locked_case(case_dir: Path, retry_failed: bool) -> dict:
    from ..run import resume_run
    from ..run import CuttingRun, RunFailure
    from ..scene import parse_scene

    os.environ.update(THREAD_ENV)
    meta = read_case(case_dir)
    state = case_state(case_dir)
    if state == "done" or (state == "failed" and not retry_failed):
        return {"name": meta.get("name", case_dir.name), "state": state, "cause": meta.get("failure")}
    handler = logging.FileHandler(case_dir / "log.txt")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger("pfem_skfem")
    root.addHandler(handler)
    root.setLevel(logging.INFO)
    cpu0 = time.process_time()
    cause = None
    try:
        run_dir = case_dir / "run"
        if (run_dir / "checkpoint.npz").is_file():
            resume_run(run_dir, progress=False)
        else:
            # nothing to resume from (killed or failed before its first checkpoint): start afresh
            shutil.rmtree(run_dir, ignore_errors=True)
            scene = parse_scene((case_dir / "scene.toml").read_text())
            CuttingRun(scene, run_dir, scheme=meta["scheme"], progress=False).run()
    except RunFailure as err:
        cause = f"numerical failure: {err}"
    except Exception as err:  # a case's own error is its result, not the study's
        cause = f"{type(err).__name__}: {err}"
    finally:
        root.removeHandler(handler)
        handler.close()
        meta = read_case(case_dir)
        meta["cpu_s"] = meta.get("cpu_s", 0.0) + time.process_time() - cpu0
        meta["failure"] = cause
        meta["revision"] = code_revision()
        _write_case(case_dir, meta)
    return {"name": meta.get("name", case_dir.name), "state": case_state(case_dir), "cause": cause}
