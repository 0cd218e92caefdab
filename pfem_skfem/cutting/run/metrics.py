"""What a run measures: steady forces, running maxima, and the summary that holds them.

The chip's measures are those of :mod:`.chip`.

Units: mm, s, N per mm of thickness, MPa, K, 1/s.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ...fem import State
from ...io import SUMMARY_UNITS, read_forces, round_to_resolution, run_metadata, steady_value, von_mises
from .checkpoint import Counters
from .chip import chip

__all__ = ["steady_forces", "track_maxima", "melting", "inertia", "summary"]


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


def inertia(c: Counters, explicit, scheme: str) -> dict:
    """The chip inertia of a run (:mod:`.inertia_guard`): the mass scaling factor (1 for the
    implicit scheme), the guard's limit (None where it is off: f = 1 or implicit) and the peak of
    the chip's kinetic over the internal energy, with its travel (mm), the chip kinetic energy and
    the internal energy there (mJ); ``explicit`` is the scene's ``[explicit]`` section
    (:class:`~pfem_skfem.cutting.scene.sections.ExplicitSection`)."""
    f = explicit.mass_scaling if scheme == "explicit" else 1.0
    k = explicit.mass_scaling_target_step if scheme == "explicit" else 1.0
    out = {"mass_scaling": f, "kinetic_limit": explicit.mass_scaling_kinetic_limit if max(f, k) > 1.0 else None,
           "peak_chip_kinetic_ratio": c.inertia_peak_ratio, "peak_travel_mm": c.inertia_peak_travel_mm,
           "peak_chip_kinetic_mJ": c.inertia_peak_chip_ke_mJ, "peak_internal_mJ": c.inertia_peak_internal_mJ}
    if k > 1.0:
        # variable mass scaling: how much was added, where, and what its inertia took
        out["variable"] = {"target_step": k, "force_limit": explicit.mass_scaling_force_limit,
                           "peak_added_inertia_ratio": c.added_inertia_peak_ratio,
                           "peak_added_inertia_travel_mm": c.added_inertia_peak_travel_mm,
                           "peak_added_fraction": c.added_mass_peak_fraction,
                           "last_mesh": c.added_mass}
    return out


def summary(run, status: str) -> dict:
    """The summary of a :class:`~pfem_skfem.cutting.run.CuttingRun` (written as ``summary.json``).

    It describes the run's current state (``run.state`` on ``run.triangles``); the field maxima
    are those of every written frame, every remesh and that state (:func:`track_maxima`)."""
    c, sc, s = run.c, run.scene, run.state
    out = {
        "status": status,
        "scene": run.scene.name,
        "scheme": run.scheme,
        "formulation": sc.scheme.formulation,
        "assembly": sc.scheme.assembly,
        "mass_scaling": sc.explicit.mass_scaling if run.scheme == "explicit" else 1.0,
        "cutting_speed_m_s": sc.cut.speed_m_s,
        "travel_mm": round_to_resolution(run.travel, sc.output.force_every_mm),
        "time_s": s.t,
        "steps": c.step,
        "time_step_s": run.integrator.step_size,
        "remeshes": c.remeshes,
        "rescue_remeshes": c.rescue_remeshes,
        # the scheme above is the one the run ended with; these are its changes on the way
        "scheme_changes": list(c.scheme_changes),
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
        "chip": chip(s.x, run.x0, run.tool0, s.t, sc.workpiece.height_mm,
                     sc.cut.depth_mm, sc.steady_window),
        "inertia": inertia(c, sc.explicit, run.scheme),
    }
    if run.scheme == "implicit":
        out["newton_iterations_per_step"] = c.newton_iterations / max(c.implicit_steps, 1)
        out["thermal_iterations_per_step"] = c.thermal_iterations / max(c.implicit_steps, 1)
    else:
        st = run.stable
        out["stable_step_s"] = {"paper": st.paper, "element": st.element, "global": st.global_,
                                "used": st.used, "rule": st.rule}
        schedule = getattr(run.integrator, "schedule", None)
        if schedule is not None:
            # the classes of the current mesh (elements per class 0..K) and its element updates
            out["subcycling"] = schedule()
    try:
        out["steady"] = steady_forces(run.out / "forces.csv", run.scene.steady_window)
    except Exception as err:  # no force samples yet
        out["steady"] = {"error": str(err)}
    out["units"] = SUMMARY_UNITS
    scene_file = run.out / "scene.toml"
    scene_text = scene_file.read_text() if scene_file.is_file() else run.scene.to_toml()
    out["provenance"] = run_metadata(scene_text, sys.argv)
    return out
