"""Start a run or continue one from its folder: :func:`run_scene` and :func:`resume_run`, the
entry points of the command line, of a study's cases and of a notebook (:class:`~.run.CuttingRun`
is the run itself)."""

from __future__ import annotations

import json
import logging
from pathlib import Path

from ...integrators import NumericalFailure
from . import checkpoint
from .checkpoint import RunFolderError
from .driver import CuttingRun, RunFailure
from ..scene import Scene, parse_scene

__all__ = ["run_scene", "resume_run"]

log = logging.getLogger("pfem_skfem.cutting.run.driver")


def run_scene(scene: Scene, out_dir: str | Path, *, scheme: str | None = None, progress: bool = True,
              overwrite: bool = False) -> dict:
    """Run a scene to completion; return the summary (also written to ``out_dir/summary.json``).

    An ``out_dir`` that already holds a run is refused (:class:`RunFolderError`) unless
    ``overwrite``, which empties it first."""
    return CuttingRun(scene, out_dir, scheme=scheme, progress=progress, overwrite=overwrite).run()


def resume_run(out_dir: str | Path, *, progress: bool = True) -> dict:
    """Continue an interrupted (or failed) run from ``out_dir/checkpoint.npz`` with the scene it was
    started with. A completed run is refused (:class:`RunFolderError`) and left unchanged."""
    out = Path(out_dir)
    ck_path = out / "checkpoint.npz"
    if not ck_path.is_file():
        raise FileNotFoundError(f"no checkpoint in {out} (expected {ck_path})")
    scene = parse_scene((out / "scene.toml").read_text())
    ck = checkpoint.read_checkpoint(ck_path)
    status = None
    try:
        status = json.loads((out / "summary.json").read_text()).get("status")
    except (OSError, ValueError, AttributeError):
        pass   # no or unreadable summary (killed while writing it): the checkpoint decides
    travel = scene.speed * checkpoint.metadata(ck)["t"]
    if status == "completed" or travel >= scene.cut.travel_mm * (1 - 1e-12):
        raise RunFolderError(f"the run in {str(out)!r} is already completed ({travel:.6g} mm of "
                             f"travel): nothing to resume, its results are unchanged")
    run = CuttingRun(scene, out, scheme=checkpoint.metadata(ck)["scheme"], progress=progress, _resume=ck)
    failed = out / "FAILED.txt"
    if failed.is_file():
        # the checkpoint of a failed run is its last good state: continue on a fresh mesh of it
        # (the cure the run itself tries first), rather than repeating the failing step
        log.info("resuming a failed run (%s): remeshing first", failed.read_text().strip()[:200])
        try:
            run.remesh()
        except NumericalFailure as err:   # a stop no new mesh cures (self-contact, inertia): say so
            raise RunFailure(f"cannot resume {str(out)!r}, it stops again: {err}") from err
        failed.unlink()
    return run.run()
