"""What a run measures: steady forces, the chip, running maxima, and the summary that holds them.

Units: mm, s, N per mm of thickness, MPa, K, 1/s.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ..contact import Tool
from ..fem import State
from ..io import SUMMARY_UNITS, read_forces, round_to_resolution, run_metadata, steady_value, von_mises
from .checkpoint import Counters, read_checkpoint, restore
from .scene import parse_scene

__all__ = ["FACE_LAYER", "chip_thickness", "chip_particles", "chip", "chip_of_checkpoint",
           "steady_forces", "track_maxima", "melting", "inertia", "summary"]


#: Fraction of the depth of cut, from each side, whose particles are the chip's two faces in
#: :func:`chip_thickness`. Layers of 0.10, 0.15 and 0.25 give the same median within 1 % on the
#: 10 and 27 m/s cuts at every mesh of the convergence studies but the coarsest (1.2–1.8 % there):
#: validation/results/converged_reference.md prints them.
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
    two legs as one (the 1 mm cut at 10 m/s: 0.26 or 0.55 mm by mesh, against 0.15 mm).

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
    sc = scene.data
    return chip(state.x, x0, scene.tool(), state.t, sc["workpiece"]["height_mm"],
                sc["cut"]["depth_mm"], scene.steady_window, layer=layer)


def steady_forces(forces_csv: Path, window: tuple[float, float]) -> dict:
    """Mean F_c and F_f (N/mm) of the raw samples of ``forces_csv`` over the travel ``window`` (mm);
    ``None`` for a force with no sample in the window."""
    data = read_forces(forces_csv)
    out = {"window_mm": list(window)}
    for key in ("Fc", "Ff"):
        try:
            out[f"{key}_N_per_mm"] = steady_value(data["travel_mm"], data[f"{key}_N_per_mm"], window)
        except (ValueError, KeyError):
            out[f"{key}_N_per_mm"] = None
    return out


def track_maxima(c: Counters, s: State, *, T_melt: float | None = None, travel: float = 0.0) -> int:
    """Raise the running maxima of von Mises stress, temperature and plastic strain rate to ``s``'s;
    with ``T_melt`` (K), count the nodes above it and record the count and the ``travel`` (mm).

    Returns the number of nodes above ``T_melt`` (0 without it)."""
    c.max_von_mises = max(c.max_von_mises, float(von_mises(s.stress).max()))
    c.max_temperature = max(c.max_temperature, float(s.T.max()))
    c.max_strain_rate = max(c.max_strain_rate, float(s.eps_p_rate.max()))
    if T_melt is None:
        return 0
    n = int(np.count_nonzero(s.T > T_melt))
    if n:
        c.melt_nodes_max = max(c.melt_nodes_max, n)
        if c.melt_first_travel_mm is None:
            c.melt_first_travel_mm = float(travel)
        c.melt_last_travel_mm = float(travel)
    return n


def melting(c: Counters, s: State, T_melt: float) -> dict:
    """Nodes above the melt temperature ``T_melt`` (K): at the end (``nodes_end``), the most seen at
    a frame or remesh (``nodes_max``) and the travels (mm) where seen first and last, and a
    ``warning`` sentence when there were any (the Johnson–Cook strength is zero there: the
    results of such a run are outside the material model)."""
    n_end = int(np.count_nonzero(s.T > T_melt))
    n_max = max(c.melt_nodes_max, n_end)
    out = {"T_melt_K": float(T_melt), "nodes_end": n_end, "nodes_max": n_max,
           "first_travel_mm": c.melt_first_travel_mm, "last_travel_mm": c.melt_last_travel_mm,
           "warning": None}
    if n_max:
        out["warning"] = (f"{n_max} node(s) above the melt temperature {T_melt:g} K (first at "
                          f"{c.melt_first_travel_mm:.4g} mm of travel, last at "
                          f"{c.melt_last_travel_mm:.4g} mm, {n_end} at the end): the Johnson-Cook "
                          f"strength is zero there")
    return out


def inertia(c: Counters, explicit: dict, scheme: str) -> dict:
    """The chip inertia of a run (:mod:`.inertia_guard`): the mass scaling factor (1 for the
    implicit scheme), the guard's limit (None where it is off: f = 1 or implicit) and the peak of
    the chip's kinetic over the internal energy, with its travel (mm), the chip kinetic energy and
    the internal energy there (mJ); ``explicit`` is the scene's ``[explicit]`` section."""
    f = explicit["mass_scaling"] if scheme == "explicit" else 1.0
    return {"mass_scaling": f, "kinetic_limit": explicit["mass_scaling_kinetic_limit"] if f > 1.0 else None,
            "peak_chip_kinetic_ratio": c.inertia_peak_ratio, "peak_travel_mm": c.inertia_peak_travel_mm,
            "peak_chip_kinetic_mJ": c.inertia_peak_chip_ke_mJ, "peak_internal_mJ": c.inertia_peak_internal_mJ}


def summary(run, status: str) -> dict:
    """The summary of a :class:`~pfem_skfem.cutting.run.CuttingRun` (written as ``summary.json``).

    It describes the run's current state (``run.state`` on ``run.triangles``); the field maxima
    are those of every written frame, every remesh and that state (:func:`track_maxima`)."""
    c, sc, s = run.c, run.scene.data, run.state
    out = {
        "status": status,
        "scene": run.scene.name,
        "scheme": run.scheme,
        "formulation": sc["scheme"]["formulation"],
        "assembly": sc["scheme"]["assembly"],
        "mass_scaling": sc["explicit"]["mass_scaling"] if run.scheme == "explicit" else 1.0,
        "cutting_speed_m_s": sc["cut"]["speed_m_s"],
        "travel_mm": round_to_resolution(run.travel, sc["output"]["force_every_mm"]),
        "time_s": s.t,
        "steps": c.step,
        "time_step_s": run.dt,
        "remeshes": c.remeshes,
        "rescue_remeshes": c.rescue_remeshes,
        "particles_start": c.particles_start,
        "particles_end": int(s.x.shape[0]),
        "elements_end": int(run.triangles.shape[0]),
        "inserted": c.inserted,
        "removed": c.removed,
        "max_rel_area_change": c.max_rel_area_change,
        "boundary_particles_added_at_tool": c.boundary_splits,
        "tool_overlap_removed_mm2": c.tool_overlap_removed_mm2,
        "max_penetration_mm": c.max_penetration,
        "wall_time_s": dict(c.wall),
        "cpu_time_s": c.cpu_s,
        "max_von_mises_MPa": c.max_von_mises,
        "max_temperature_K": c.max_temperature,
        "max_strain_rate_1_s": c.max_strain_rate,
        "above_melting": melting(c, s, run.material.T_melt),
        "chip": chip(s.x, run.x0, run.tool0, s.t, sc["workpiece"]["height_mm"],
                     sc["cut"]["depth_mm"], run.scene.steady_window),
        "inertia": inertia(c, sc["explicit"], run.scheme),
    }
    if run.scheme == "implicit":
        out["newton_iterations_per_step"] = c.newton_iterations / max(c.implicit_steps, 1)
        out["thermal_iterations_per_step"] = c.thermal_iterations / max(c.implicit_steps, 1)
    else:
        st = run.stable
        out["stable_step_s"] = {"paper": st.paper, "element": st.element, "global": st.global_,
                                "used": st.used, "rule": st.rule}
    try:
        out["steady"] = steady_forces(run.out / "forces.csv", run.scene.steady_window)
    except Exception as err:  # no force samples yet
        out["steady"] = {"error": str(err)}
    out["units"] = SUMMARY_UNITS
    scene_file = run.out / "scene.toml"
    scene_text = scene_file.read_text() if scene_file.is_file() else run.scene.to_toml()
    out["provenance"] = run_metadata(scene_text, sys.argv)
    return out
