"""Watch the chip form: the frames of a saved run as an animation, with the tool.

A run folder's VTK series (``frames/frame.pvd``, one ``.vtu`` per ``output.frame_every_mm`` of
travel) and its tool series (``frames/tool.pvd``) are drawn frame by frame with matplotlib in one
fixed window, the cutting zone of the first frame joined to that of the last (so the tool is
seen to advance and the chip to grow, as in the paper's Figs. 5 and 7-12), one field coloured
with a colour bar fixed over the whole run (the range over every frame of what lies in the
window; a signed field symmetric about zero), the time and the travel written on each frame.

Backs ``pfem-skfem animate RUN [--field temperature] [--out chip.gif] [--fps 8]``; in a
notebook, :func:`chip_animation` returns the matplotlib animation itself (``anim.to_jshtml()``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...io import FIELDS, read_frame
from ...io.vtk import read_vtu_mesh
from ...io.plots import DIVERGING, cut_axes, cutting_zone, draw_field
from ..run.folder import lock_run_folder
from .replot import _check_against_checkpoint, frame_files

__all__ = ["ANIMATION_SUFFIXES", "animate_run", "chip_animation", "writer_for"]

#: file suffixes an animation can be written as, and the matplotlib writer of each
ANIMATION_SUFFIXES = {".gif": "pillow", ".mp4": "ffmpeg"}


def writer_for(out) -> str:
    """The matplotlib writer of an animation file, checked before any frame is drawn.

    Raises
    ------
    ValueError
        A suffix other than ``.gif`` or ``.mp4``, or ``.mp4`` without ``ffmpeg`` on the PATH.
    """
    from matplotlib import animation

    suffix = Path(out).suffix.lower()
    if suffix not in ANIMATION_SUFFIXES:
        raise ValueError(f"--out {out}: an animation is written as .gif or .mp4, got "
                         f"{suffix or 'no suffix'!r}")
    writer = ANIMATION_SUFFIXES[suffix]
    if not animation.writers.is_available(writer):
        raise ValueError(f"--out {out}: writing {suffix} needs {writer} (not found on this "
                         f"machine); write a .gif instead (Pillow, installed with matplotlib)")
    return writer


def _frames(run: Path, field: str):
    """Every listed frame of ``run`` with its tool outline: (time s, travel mm, points,
    triangles, values of ``field``, location, tool outline or None)."""
    listed = frame_files(run)
    if not listed:
        raise IndexError(f"{run} lists no frames")
    tools = {}
    tool_pvd = run / "frames" / "tool.pvd"
    if tool_pvd.is_file():
        from ...io import VTKSeries
        tools = {f.time: tool_pvd.parent / f.file for f in VTKSeries.listed(tool_pvd.parent, "tool")}
    out = []
    for t, path in listed:
        points, tri, pd, cd, fd = read_frame(path)      # a damaged file: a ValueError naming it
        if field in pd:
            values, loc = np.asarray(pd[field], dtype=float), "point"
        elif field in cd:
            values, loc = np.asarray(cd[field], dtype=float), "cell"
        else:
            raise ValueError(f"--field {field!r} is not in the frames of {run}; they hold: "
                             f"{', '.join(sorted(set(pd) | set(cd)))}")
        if values.ndim == 2:
            values = np.linalg.norm(values, axis=1)   # a vector by its magnitude
        outline = None
        if t in tools and tools[t].is_file():
            outline = np.asarray(read_vtu_mesh(tools[t]).points)[:, :2]
        travel = float(fd["travel"][0]) if "travel" in fd else float("nan")
        out.append((t, travel, points, tri, values, loc, outline))
    return out


def _scene(run: Path):
    """The run's scene, checked to be the one its checkpoint and frames were written with."""
    from ..scene import load_scene

    scene = load_scene(run / "scene.toml")
    _check_against_checkpoint(run, scene, forces=False)
    return scene


def _window(scene, frames) -> tuple[float, float, float, float]:
    """The fixed window: the cutting zones of the first and the last frame joined (mm)."""
    tool0, depth = scene.tool(), scene.cut.depth_mm
    first = cutting_zone(tool0.position(frames[0][0]), depth)
    last = cutting_zone(tool0.position(frames[-1][0]), depth)
    return (min(first[0], last[0]), max(first[1], last[1]), min(first[2], last[2]),
            max(first[3], last[3]))


def _run_range(frames, box, centred: bool) -> tuple[float, float]:
    """Colour range over every frame, of what lies in ``box`` (1st-99th percentile, symmetric,
    for a signed field, whose spike at the tip would wash the map out)."""
    x0, x1, y0, y1 = box
    seen = []
    for _, _, points, tri, values, loc, _ in frames:
        xy = points if loc == "point" else points[tri].mean(axis=1)
        inside = (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
        seen.append(values[inside] if np.any(inside) else values)
    v = np.concatenate(seen)
    if centred:
        m = float(np.max(np.abs(np.percentile(v, [1.0, 99.0]))))
        lo, hi = -m, m
    else:
        lo, hi = float(np.min(v)), float(np.max(v))
    if hi <= lo:
        hi = lo + max(1.0, abs(lo)) * 1e-6
    return lo, hi


def chip_animation(run_dir, field: str = "temperature", *, fps: float = 8.0, dpi: int = 100):
    """The frames of a saved run as a matplotlib animation (module docstring).

    Parameters
    ----------
    run_dir : str or Path
        A run's output folder (``scene.toml``, ``frames/frame.pvd``; ``frames/tool.pvd`` for the
        tool).
    field : str
        A field of the frames (:data:`~pfem_skfem.io.frame_fields.FIELDS`), e.g.
        ``"temperature"`` (K), ``"von_mises"`` (MPa), ``"eps_p"``; a vector is drawn by magnitude.
    fps : float
        Frames per second of the animation (> 0).
    dpi : int
        Resolution of the figure, dots per inch.

    Returns
    -------
    anim : matplotlib.animation.FuncAnimation
        One animation frame per listed frame of the run.
    info : dict
        ``frames`` (count), ``field``, ``unit``, ``clim`` ([lo, hi], the fixed colour range in the
        field's unit), ``window_mm`` ([xmin, xmax, ymin, ymax]), ``times_s`` and ``travels_mm``.
    """
    import matplotlib.pyplot as plt
    from matplotlib import animation
    from matplotlib.tri import Triangulation

    if not fps > 0:
        raise ValueError(f"--fps = {fps!r} must be > 0 (frames per second)")
    run = Path(run_dir)
    if not (run / "scene.toml").is_file():
        raise FileNotFoundError(f"no scene.toml in {run}: not a run folder")
    scene = _scene(run)                  # before any frame is read: the run's own, or refused
    frames = _frames(run, field)
    box = _window(scene, frames)
    centred = field in DIVERGING
    clim = _run_range(frames, box, centred)
    _, unit, label = FIELDS.get(field, (None, "?", field))
    cmap = "RdBu_r" if centred else "turbo"
    w, h = box[1] - box[0], box[3] - box[2]
    fig, ax = plt.subplots(figsize=(7.0, max(3.0, min(7.0, 6.0 * h / w)) + 0.6), dpi=dpi,
                           layout="constrained")
    mappable = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(*clim))
    fig.colorbar(mappable, ax=ax, shrink=0.9, pad=0.02).set_label(f"{label} [{unit}]")

    def draw(k):
        t, travel, points, tri, values, loc, outline = frames[k]
        ax.clear()
        draw_field(ax, Triangulation(points[:, 0], points[:, 1], tri), values, loc, cmap, clim)
        cut_axes(ax, box, outline)
        ax.set_title(f"{run.name}: t = {t:.4g} s, travel {travel:.4g} mm "
                     f"(frame {k + 1} of {len(frames)})", fontsize=9)
        return ()

    anim = animation.FuncAnimation(fig, draw, frames=len(frames), interval=1000.0 / fps,
                                   blit=False, repeat=True)
    info = {"frames": len(frames), "field": field, "unit": unit, "clim": [clim[0], clim[1]],
            "window_mm": list(box), "times_s": [f[0] for f in frames],
            "travels_mm": [f[1] for f in frames]}
    return anim, info


def animate_run(run_dir, field: str = "temperature", out=None, *, fps: float = 8.0,
                dpi: int = 100) -> dict:
    """Write the animation of a saved run to a file (module docstring).

    Parameters
    ----------
    run_dir : str or Path
        A run's output folder.
    field : str
        The field coloured (:func:`chip_animation`).
    out : str or Path, optional
        ``.gif`` (Pillow) or ``.mp4`` (needs ffmpeg); default ``<run_dir>/chip_<field>.gif``.
    fps : float
        Frames per second (> 0).
    dpi : int
        Resolution, dots per inch.

    Returns
    -------
    dict
        ``out`` (the file written) and what :func:`chip_animation` returns as ``info``.

    Raises
    ------
    ValueError
        An unknown field, a suffix other than .gif/.mp4 (or .mp4 without ffmpeg), fps <= 0.
    FileNotFoundError
        Not a run folder, or no frame collection.
    RunFolderError
        Written into the run's own folder while another process writes it.
    """
    import matplotlib.pyplot as plt

    run = Path(run_dir)
    out = run / f"chip_{field}.gif" if out is None else Path(out)
    writer = writer_for(out)
    if field not in FIELDS:
        raise ValueError(f"--field {field!r} is not a field of a frame; allowed: "
                         f"{', '.join(FIELDS)}")

    def write():
        anim, info = chip_animation(run, field, fps=fps, dpi=dpi)
        out.parent.mkdir(parents=True, exist_ok=True)
        try:
            anim.save(out, writer=writer, fps=fps, dpi=dpi)
        finally:
            plt.close(anim._fig)
        return {"out": str(out)} | info

    if out.parent.resolve() == run.resolve() and (run / "scene.toml").is_file():
        with lock_run_folder(run, "animation"):   # not while a run or a resume writes the folder
            return write()
    return write()
