"""Start a run or continue one from its folder: :func:`run_scene` and :func:`resume_run`, the
entry points of the command line, of a study's cases and of a notebook (:class:`~.run.CuttingRun`
is the run itself)."""

from __future__ import annotations

import json
import logging
from pathlib import Path

from ...integrators import NumericalFailure
from . import checkpoint
from .folder import RunFolderError, lock_run_folder, read_failure
from .driver import CuttingRun, RunFailure
from ..scene import Scene, parse_scene

__all__ = ["run_scene", "resume_run"]

log = logging.getLogger("pfem_skfem.cutting.run.driver")


def run_scene(scene: Scene, out_dir: str | Path, *, scheme: str | None = None, progress: bool = True,
              overwrite: bool = False) -> dict:
    """Run a scene to completion; return the summary (also written to ``out_dir/summary.json``).

    The one-line form of ``CuttingRun(scene, out_dir, ...).run()``.

    Parameters
    ----------
    scene : Scene
        The validated scene (:func:`~pfem_skfem.cutting.scene.loader.load_scene`).
    out_dir : str or Path
        The run's folder, created if missing: ``scene.toml``, ``forces.csv``, ``frames/``,
        ``checkpoint.npz`` and ``summary.json`` go there.
    scheme : {None, "explicit", "implicit"}, optional
        Overrides the scene's ``[scheme] name`` (validated as an edit of the scene); None keeps
        it.
    progress : bool, optional
        Show a progress bar (tool travel in mm).
    overwrite : bool, optional
        Empty an ``out_dir`` that already holds a run first (only a run's own files, in a folder
        a run made); without it such a folder is refused.

    Returns
    -------
    dict
        The summary: ``status``, tool travel (mm), steps, remeshes, particle counts, wall time
        (s), the steady forces ``steady.Fc_N_per_mm`` / ``steady.Ff_N_per_mm`` (N per mm of
        thickness), field maxima (MPa, K, 1/s), the chip and a ``units`` block.

    Raises
    ------
    RunFolderError
        If ``out_dir`` holds a run and not ``overwrite``, or another process writes it.
    SceneError
        If ``scheme`` makes the scene invalid (e.g. an element the scheme lacks).
    RunFailure
        If the run stops on a numerical failure; the last good state, ``FAILED.txt`` and a
        ``failed`` summary are written first.
    KeyboardInterrupt
        On Ctrl-C or SIGTERM, after checkpointing the last resume point
        (:func:`resume_run` continues it).
    """
    return CuttingRun(scene, out_dir, scheme=scheme, progress=progress, overwrite=overwrite).run()


def resume_run(out_dir: str | Path, *, progress: bool = True, scheme: str | None = None) -> dict:
    """Continue an interrupted (or failed) run from ``out_dir/checkpoint.npz`` with the scene it was
    started with. A completed run is refused (:class:`RunFolderError`) and left unchanged.

    ``scheme`` ("explicit" or "implicit") switches the run's scheme at the checkpoint (on its mesh,
    from its state; recorded in the summary's ``scheme_changes``); default: the checkpoint's."""
    out = Path(out_dir)
    ck_path = out / "checkpoint.npz"
    if not ck_path.is_file():
        raise FileNotFoundError(f"no checkpoint in {out} (expected {ck_path})")
    # locked before anything is read: a folder another process writes is not resumed
    lock = lock_run_folder(out, "resume")
    try:
        scene = parse_scene((out / "scene.toml").read_text())
        ck = checkpoint.read_checkpoint(ck_path)
        checkpoint.check_against_scene(ck, scene, ck_path, scene_file=out / "scene.toml")
        status = None
        try:
            status = json.loads((out / "summary.json").read_text()).get("status")
        except (OSError, ValueError, AttributeError):
            pass   # no or unreadable summary (killed while writing it): the checkpoint decides
        travel = scene.speed * checkpoint.metadata(ck)["t"]
        failure = read_failure(out)
        io_failure = failure is not None and failure[0] == "io"
        # a cut at its end whose results a full disk kept from being written is finished by a
        # resume (it writes them), not refused
        if status == "completed" or (travel >= scene.cut.travel_mm * (1 - 1e-12) and not io_failure):
            raise RunFolderError(f"the run in {str(out)!r} is already completed ({travel:.6g} mm of "
                                 f"travel): nothing to resume, its results are unchanged")
        run = CuttingRun(scene, out, scheme=checkpoint.metadata(ck)["scheme"], progress=progress,
                         _resume=ck, _lock=lock)
        if scheme is not None and scheme != run.scheme:
            run.switch_scheme(scheme, "resume --scheme")
    except BaseException:
        lock.release()
        raise
    failed = out / "FAILED.txt"
    if io_failure:
        # the disk failed, not the physics: the checkpoint is a resume point, continued exactly
        log.info("resuming after an I/O error (%s): from the last checkpoint as it is", failure[1][:200])
        failed.unlink()
    elif failure is not None:
        # the checkpoint of a failed run is its last good state: continue on a fresh mesh of it
        # (the cure the run itself tries first), rather than repeating the failing step
        log.info("resuming a failed run (%s): remeshing first", failure[1][:200])
        try:
            run.remesh()
        except NumericalFailure as err:   # a stop no new mesh cures (self-contact, inertia): say so
            run.close()
            raise RunFailure(f"cannot resume {str(out)!r}, it stops again: {err}") from err
        failed.unlink()
    return run.run()
