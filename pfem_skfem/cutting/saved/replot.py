"""Redraw the plots of a saved run from its files: ``forces.png`` and ``fields.png`` of any frame.

A run folder holds everything needed (:mod:`pfem_skfem.cutting.run.driver`): ``forces.csv``, the
frames listed in ``frames/frame.pvd`` (read back by :func:`pfem_skfem.io.read_frame`), and
``scene.toml`` for the tool (its position at the frame's time), the depth of cut (the zoom) and the steady window. Nothing is
re-run, so a plot can be redrawn while a long run goes on or after its plotting was skipped.
Backs ``pfem-skfem plot RUN [--frame N]``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...io import plot_field_data, plot_forces, read_frame
from ..run import checkpoint
from ..run.folder import RunFolderError, lock_run_folder, lost_outputs

__all__ = ["frame_files", "plot_run", "REPLOT_FIELDS", "REPLOT_FORCES"]

#: the names of a redraw's plots beside the run's own (``fields.png``, ``forces.png``)
REPLOT_FIELDS = "fields_frame{index:03d}.png"
REPLOT_FORCES = "forces_replot.png"


def frame_files(run_dir) -> list[tuple[float, Path]]:
    """``(time s, path)`` of every frame listed in ``<run_dir>/frames/frame.pvd``, in order; a
    damaged collection is a ValueError naming it."""
    from ...io import VTKSeries

    pvd = Path(run_dir) / "frames" / "frame.pvd"
    if not pvd.is_file():
        raise FileNotFoundError(f"no frame collection in {run_dir} (expected {pvd})")
    return [(f.time, pvd.parent / f.file) for f in VTKSeries.listed(pvd.parent, "frame")]


def _check_against_checkpoint(run: Path, scene, forces: bool) -> None:
    """What a plot draws must be the run's: where the run folder has a readable checkpoint, its
    scene must be ``scene`` and its force log (with ``forces``) and frames must hold what it
    counted (:func:`~.folder.lost_outputs`); a folder without one is drawn as it is."""
    try:
        ck = checkpoint.read_checkpoint(run / "checkpoint.npz")
    except (checkpoint.CheckpointError, OSError):
        return                       # a plot needs no checkpoint
    checkpoint.check_against_scene(ck, scene, run / "checkpoint.npz", scene_file=run / "scene.toml")
    _, _, _, _, counters, meta = checkpoint.restore(ck)
    problem = lost_outputs(run, counters, meta["t"], forces=forces)
    if problem:
        raise RunFolderError(f"{problem}: the run's files were deleted or cut short since its "
                             f"checkpoint")


def plot_run(run_dir, frame: int | None = None, *, out_dir=None, forces: bool = True,
             fields=("von_mises", "temperature", "eps_p_rate", "pressure"),
             replace: bool = False) -> dict:
    """Redraw the force and field plots of a saved run, beside the run's own.

    A run writes ``forces.png`` and ``fields.png`` (of its last frame); a redraw does not replace
    them unless asked: it writes ``fields_frame<NNN>.png`` (the frame's index) and
    ``forces_replot.png``.

    Parameters
    ----------
    run_dir : str or Path
        A run's output folder.
    frame : int, optional
        Index into the listed frames (0 = first; negative counts from the end); default the last.
    out_dir : str or Path, optional
        Where to write the PNGs (default ``run_dir``).
    forces : bool
        Also redraw the force history from ``forces.csv`` (skipped if the run has no force log).
    fields : sequence of str
        Field names of the panels (:data:`~pfem_skfem.io.frame_fields.FIELDS`).
    replace : bool
        Write ``fields.png`` and ``forces.png``, replacing the run's own plots.

    Returns
    -------
    dict
        ``frame`` (index), ``time_s``, ``travel_mm``, ``fields_png``, ``forces_png`` (or None),
        ``steady`` (the window means of :func:`~pfem_skfem.io.plots.plot_forces`, N/mm, keyed
        ``Fc_N_per_mm`` and ``Ff_N_per_mm`` as in ``summary.json``).

    Raises
    ------
    FileNotFoundError
        No ``scene.toml`` or frame collection in ``run_dir``.
    IndexError
        ``frame`` outside the listed frames.
    RunFolderError
        The PNGs go into ``run_dir`` while another process (a run, a resume) writes it.
    """
    run = Path(run_dir)
    out = run if out_dir is None else Path(out_dir)
    if out.resolve() != run.resolve() or not (run / "scene.toml").is_file():
        return _plot(run, out, frame, forces, fields, replace)
    # drawn into the run's own folder: not while a run, a resume or another plot writes it
    with lock_run_folder(run, "plot"):
        return _plot(run, out, frame, forces, fields, replace)


def _plot(run: Path, out: Path, frame, forces: bool, fields, replace: bool) -> dict:
    from ..scene import load_scene

    scene_file = run / "scene.toml"
    if not scene_file.is_file():
        raise FileNotFoundError(f"no scene.toml in {run}: not a run folder")
    scene = load_scene(scene_file)
    _check_against_checkpoint(run, scene, forces)
    out.mkdir(parents=True, exist_ok=True)
    listed = frame_files(run)
    if not listed:
        raise IndexError(f"{run} lists no frames")
    index = len(listed) - 1 if frame is None else int(frame)
    if not -len(listed) <= index < len(listed):
        raise IndexError(f"frame {frame} is not one of the {len(listed)} frames of {run} "
                         f"(0 … {len(listed) - 1})")
    index %= len(listed)
    t, path = listed[index]
    points, tri, pd, cd, fd = read_frame(path)
    travel = float(fd["travel"][0]) if "travel" in fd else scene.speed * t
    tool = scene.tool().position(t)
    fields_png = out / ("fields.png" if replace else REPLOT_FIELDS.format(index=index))
    plot_field_data(points, tri, pd, cd, fields_png, fields, tool, "auto",
                    depth=scene.cut.depth_mm,
                    title=f"{scene.name}: frame {index}, t = {t:.4g} s, travel {travel:.4g} mm")
    forces_png, steady = None, {}
    if forces and (run / "forces.csv").is_file():
        forces_png = out / ("forces.png" if replace else REPLOT_FORCES)
        means = plot_forces(run / "forces.csv", forces_png, window=scene.steady_window,
                            title=scene.name)
        # under the names of the summary's steady block
        steady = {f"{k}_N_per_mm": v for k, v in means.items()}
    return {"frame": index, "time_s": t, "travel_mm": travel, "fields_png": fields_png,
            "forces_png": forces_png, "steady": steady}
