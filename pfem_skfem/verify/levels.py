"""The mesh levels of a verification: the scene with h_min and the initial spacings scaled together.

Level k of a scene is the scene with ``[mesh] h_min_mm``, ``spacing_fine_mm`` and
``spacing_coarse_mm`` all multiplied by R^k (R > 1 the refinement ratio, √2 by default), as the
committed mesh studies (``validation/studies/mesh_convergence_*.toml``) refine them: the remeshing
thresholds are in units of h_min and follow it, everything else (the remesh cadence, the
plastic-power refinement tolerance, the implicit steps per mm, the fine layer's depth) stays the
scene's, so the sequence measures the mesh error at the scene's time step. Level 0 is the scene
itself, k > 0 coarser, k < 0 finer.

Every level is validated as the scene is (:meth:`~pfem_skfem.cutting.scene.Scene.replace`): a
level the schema's bounds refuse (a cloud coarser than the depth of cut, an implicit step moving
the tool more than 2 h_min) is kept with the refusal as its reason, never moved to the bound, so
the report says which level could not run and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..cutting.scene import Scene, SceneError

__all__ = ["Level", "level_scene", "level_ks", "plan_levels", "MAX_LEVELS", "MAX_RATIO"]

#: at most this many levels: at R = √2, 10 levels span a factor 22.6 in h_min (1:11,000 in
#: particles at the finest end against the coarsest), more than any bounded scene allows
MAX_LEVELS = 10
#: the largest refinement ratio: R = 4 already takes 16 times the particles per level
MAX_RATIO = 4.0


@dataclass(frozen=True)
class Level:
    """One mesh level.

    Attributes
    ----------
    k : int
        The level: h_min = h_min(scene) · R^k.
    h_min_mm, spacing_fine_mm, spacing_coarse_mm : float
        Its mesh (mm).
    scene : Scene or None
        The level's scene; None when the bounds refuse it.
    refused : str or None
        Why the scene's bounds refuse it.
    """

    k: int
    h_min_mm: float
    spacing_fine_mm: float
    spacing_coarse_mm: float
    scene: Scene | None = None
    refused: str | None = None


def level_scene(scene: Scene, ratio: float, k: int) -> Scene:
    """The scene of level ``k``: h_min and both initial spacings times ``ratio ** k``.

    Raises
    ------
    SceneError
        When the level's mesh is outside the schema's bounds (the message names the key).
    """
    f = ratio ** k
    m = scene.mesh
    return scene.replace(mesh={"h_min_mm": m.h_min_mm * f, "spacing_fine_mm": m.spacing_fine_mm * f,
                               "spacing_coarse_mm": m.spacing_coarse_mm * f})


def level_ks(levels: int, refine: bool) -> list[int]:
    """The levels k to run, coarsest first: ``levels − 1, …, 1, 0`` (the scene's mesh the
    finest), or with ``refine`` ``2, 1, 0, −1, …`` (two coarser than the scene, the scene, then
    finer ones; ``levels`` ≥ 4)."""
    if refine:
        return list(range(2, 2 - levels, -1))
    return list(range(levels - 1, -1, -1))


def plan_levels(scene: Scene, *, ratio: float = math.sqrt(2.0), levels: int = 4,
                refine: bool = False) -> list[Level]:
    """Every level of a verification, coarsest first, the refused ones with their reason.

    Parameters
    ----------
    scene : Scene
        The scene (its mesh is level 0).
    ratio : float
        R > 1.
    levels : int
        How many levels (:func:`level_ks`).
    refine : bool
        Add finer levels than the scene's (k < 0) instead of only coarser ones.
    """
    out = []
    m = scene.mesh
    for k in level_ks(levels, refine):
        f = ratio ** k
        mesh = dict(h_min_mm=m.h_min_mm * f, spacing_fine_mm=m.spacing_fine_mm * f,
                    spacing_coarse_mm=m.spacing_coarse_mm * f)
        try:
            out.append(Level(k, **mesh, scene=level_scene(scene, ratio, k)))
        except SceneError as err:
            out.append(Level(k, **mesh, refused=str(err)))
    return out
