"""The chip's measures: which particles are the chip, and its thickness between its two faces.

The faces are known by where their particles started (the free face is the uncut surface, the
tool face the cut line), not by the mesh boundary, which a curled chip closes on itself.
docs/physics.md §6 states the measure. Units: mm, s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ...contact import Tool
from .checkpoint import read_checkpoint, restore
from ..scene import parse_scene

__all__ = ["FACE_LAYER", "MIN_FACE_PAIRS", "chip_particles", "chip_thickness", "chip",
           "chip_of_checkpoint"]


#: Fraction of the depth of cut, from each side, whose particles are the chip's two faces in
#: :func:`chip_thickness`: thin enough that a face is one side of the chip, thick enough to hold
#: particles on the coarsest meshes. validation/results/converged_reference.md gives the thickness
#: of every level of the mesh studies with layers of 0.10, 0.15 and 0.25, i.e. what this choice moves.
FACE_LAYER = 0.15

#: Fewest free-face particles for a chip thickness: fewer is not a median of anything.
MIN_FACE_PAIRS = 5


def chip_particles(x: np.ndarray, x0: np.ndarray, height: float, depth: float) -> np.ndarray:
    """Mask (nnodes,) of the chip: particles that started in the cut layer (y₀ > H − d) and now
    lie more than d/4 above the original surface y = H (elastic bulging of the free surface is
    ~µm). Positions ``x``, start positions ``x0`` (nnodes, 2), ``height`` H, ``depth`` d in mm."""
    return (x0[:, 1] > height - depth) & (x[:, 1] > height + 0.25 * depth)


def chip_thickness(x: np.ndarray, x0: np.ndarray, *, height: float, depth: float, x_tip0: float,
                   cut_window: tuple[float, float], layer: float = FACE_LAYER) -> dict | None:
    """Thickness of the chip (mm) from the particles' start positions: the distance between its
    two faces, which are known by where their particles started, not by the mesh boundary.

    The chip's free (back) face is the uncut surface, particles that started at depth
    η = (H − y₀)/d ≈ 0; its tool face is the new surface, η ≈ 1 (the cut line). Across a chip in
    steady flow η is a normalised stream function, so a free-face particle ``i`` (η_i < ``layer``)
    and the nearest tool-face particle ``j`` (η_j > 1 − ``layer``) are ``(η_j − η_i) t`` apart
    for a thickness ``t``: each pair gives ``t = |x_i − x_j| / (η_j − η_i)``, and the result is
    the median of the pairs. No hole size or band enters: a curled chip whose eye has closed
    (its free face touching itself) still has its tool face one thickness away from every
    free-face particle, whereas a measure along the tool or across the mesh boundary reads the
    two legs as one (as the band measure this replaced did at the end of the 1 mm cut at 10 m/s).

    Only the chip cut while the tool travelled ``cut_window`` (mm; the steady window) is
    measured, and only where it has left the primary shear zone (y > H + d/2); the tool-face
    particles are taken from the whole chip, so that a free-face particle at an edge of that
    stretch still finds its own partner.

    Parameters
    ----------
    x, x0 : ndarray, shape (nnodes, 2)
        Current and start positions, mm.
    height, depth : float
        Workpiece height H and depth of cut d, mm.
    x_tip0 : float
        x of the tool's lowest point at t = 0, mm: material at x₀ is cut at travel
        ``x_tip0 − x₀``.
    cut_window : (float, float)
        Travel range (mm) whose chip is measured.
    layer : float
        Face layer as a fraction of d, in (0, 0.5).

    Returns
    -------
    dict or None
        ``thickness_mm`` (median), ``quartiles_mm`` ([25 %, 75 %] of the pairs), ``pairs``;
        ``None`` while fewer than :data:`MIN_FACE_PAIRS` free-face particles qualify.
    """
    if not 0.0 < layer < 0.5:
        raise ValueError(f"layer = {layer}: must be in (0, 0.5) (a fraction of the depth of cut)")
    x, x0 = np.asarray(x, dtype=float), np.asarray(x0, dtype=float)
    H, d = height, depth
    eta = (H - x0[:, 1]) / d
    lifted = chip_particles(x, x0, H, d)
    cut_at = x_tip0 - x0[:, 0]
    lo, hi = cut_window
    free = (lifted & (eta < layer) & (x[:, 1] > H + 0.5 * d) & (cut_at >= lo) & (cut_at <= hi))
    tool_face = lifted & (eta > 1.0 - layer)
    if free.sum() < MIN_FACE_PAIRS or not tool_face.any():
        return None
    dist, j = cKDTree(x[tool_face]).query(x[free])
    local = dist / (eta[tool_face][j] - eta[free])
    q25, q50, q75 = np.percentile(local, [25.0, 50.0, 75.0])
    return {"thickness_mm": float(q50), "quartiles_mm": [float(q25), float(q75)],
            "pairs": int(free.sum())}


def chip(x: np.ndarray, x0: np.ndarray, tool0: Tool, t: float, height: float, depth: float,
         window: tuple[float, float], layer: float = FACE_LAYER) -> dict:
    """Chip indicators at time ``t`` (s): particles lifted above the original top surface, their
    highest point, and the chip thickness (:func:`chip_thickness`) of the chip cut in the steady
    ``window`` (mm of travel) as far as the tool (``tool0``, at t = 0) has travelled;
    ``thickness_mm`` is ``None`` before that chip has left the shear zone. ``layer``: see
    :func:`chip_thickness`."""
    H, d = height, depth
    lifted = chip_particles(x, x0, H, d)
    travel = tool0.speed * t
    th = None
    if travel > window[0]:
        th = chip_thickness(x, x0, height=H, depth=d, x_tip0=float(tool0.lowest_point[0]),
                            cut_window=(window[0], min(window[1], travel)), layer=layer)
    return {"particles_lifted": int(lifted.sum()),
            "thickness_mm": th["thickness_mm"] if th else None,
            "thickness_quartiles_mm": th["quartiles_mm"] if th else None,
            "thickness_pairs": th["pairs"] if th else 0,
            "chip_ratio": th["thickness_mm"] / d if th else None,
            "max_height_mm": float(x[:, 1].max()), "depth_of_cut_mm": d}


def chip_of_checkpoint(run_dir: str | Path, layer: float = FACE_LAYER) -> dict:
    """:func:`chip` of the last state saved in ``run_dir`` (its ``checkpoint.npz`` and
    ``scene.toml``), measured by the current code: so that a run finished before a change of the
    measure is not run again to be measured again."""
    run_dir = Path(run_dir)
    scene = parse_scene((run_dir / "scene.toml").read_text())
    state, x0, _, _, _, _ = restore(read_checkpoint(run_dir / "checkpoint.npz"))
    return chip(state.x, x0, scene.tool(), state.t, scene.workpiece.height_mm,
                scene.cut.depth_mm, scene.steady_window, layer=layer)
