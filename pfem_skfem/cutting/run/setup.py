"""Set-up of a run from its scene: the first particle cloud, the tool contact, the remeshing
options, and per mesh the problem, boundary conditions, contact candidates and integrator.

Workpiece boundary conditions (docs/physics.md §8): bottom edge fixed, left edge fixed horizontally,
other edges traction-free; thermal: bottom and left held at θ₀, the rest adiabatic. Units: mm, s,
N, MPa, K.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ...contact import SelfContact, Tool, ToolContact
from ...fem import Dirichlet, Problem, State, ThermalDirichlet
from ...integrators import (ExplicitIntegrator, ImplicitIntegrator, NewtonOptions, StableStep,
                            TimeIntegrator, stable_time_step)
from ...material import JohnsonCook
from ...pfem import RemeshOptions, boundary_nodes, boundary_segments, clouds
from ..scene import Scene

__all__ = ["initial_cloud", "tool_contact", "remesh_options", "MeshObjects", "build_mesh_objects",
           "TimedContact"]


def initial_cloud(scene: Scene) -> tuple[State, np.ndarray, np.ndarray]:
    """(state at rest at θ₀, triangles (nelem, 3), boundary segments (2, nseg)) of the graded
    workpiece of the scene's ``[workpiece]`` and ``[mesh]``."""
    w, m = scene.data["workpiece"], scene.data["mesh"]
    pts, tri = clouds.graded_workpiece(w["length_mm"], w["height_mm"], m["fine_depth_mm"],
                                       m["spacing_fine_mm"], m["spacing_coarse_mm"])
    return State.initial(pts, tri.shape[0], w["temperature_K"]), tri, boundary_segments(tri.T)


def tool_contact(scene: Scene, tool: Tool) -> ToolContact:
    """The contact of the scene's tool, configured whole: friction, and for the implicit scheme
    either the augmented Lagrangian (κ = penalty_E_hmin·E·h_min, Uzawa to penetration_tol_mm) or
    the penalty of the nominal step 1/(steps_per_mm·V) with its floor; the one-sided C¹ smoothing
    in both (``[tool]``)."""
    sc = scene.data
    tl = sc["tool"]
    kw = {}
    if sc["scheme"]["name"] == "implicit":
        h_min = sc["mesh"]["h_min_mm"]
        E = scene.material().E
        kw = dict(smoothing=tl["penalty_smoothing"] * h_min, inelastic_impact=tl["implicit_impact"] == "inelastic")
        if tl["contact"] == "augmented":
            tol = tl["penetration_tol_mm"]
            kw.update(kappa=tl["penalty_E_hmin"] * E * h_min,
                      penetration_tol=0.005 * h_min if tol == 0.0 else tol,
                      max_augmentations=tl["max_augmentations"])
        else:
            kw.update(penalty_dt=1.0 / (sc["implicit"]["steps_per_mm"] * scene.speed),
                      kappa_min=tl["penalty_floor_E_hmin"] * E * h_min)
    return ToolContact(tool, mu=tl["friction"], penalty_scale=tl["penalty_scale"], **kw)


def remesh_options(scene: Scene):
    """The :class:`~pfem_skfem.pfem.RemeshOptions` of the scene's ``[mesh]`` and ``[remesh]``."""

    m, r = scene.data["mesh"], scene.data["remesh"]
    return RemeshOptions(
        h_min=m["h_min_mm"], refine_tol=m["refine_tolerance_MPa_s"], keep_boundary=m["keep_boundary"],
        boundary_angle_tol_deg=r["boundary_angle_tol_deg"], insert_distance=r["insert_distance_hmin"],
        segment_distance=r["segment_distance_hmin"], sliver_altitude=r["sliver_altitude_hmin"],
        obstacle_insertion_clearance=r["tool_insertion_clearance_hmin"],
        conform_dip=r["conform_dip_hmin"], conform_max_piece=r["conform_max_piece_hmin"])


class TimedContact:
    """Wraps the contact model so the driver can report the wall time spent in contact."""

    def __init__(self, inner, wall: dict):
        self.inner = inner
        self.wall = wall

    def correction(self, *args):
        tic = time.perf_counter()
        try:
            return self.inner.correction(*args)
        finally:
            self.wall["contact"] += time.perf_counter() - tic

    def penalty(self, *args, **kwargs):
        tic = time.perf_counter()
        try:
            return self.inner.penalty(*args, **kwargs)
        finally:
            self.wall["contact"] += time.perf_counter() - tic

    def augment(self, *args):
        tic = time.perf_counter()
        try:
            return self.inner.augment(*args)
        finally:
            self.wall["contact"] += time.perf_counter() - tic

    def __getattr__(self, name):
        # everything else (augmented, initial_multiplier, max_augmentations, ...) is the inner model's
        if name == "inner":          # not yet set (copy/unpickle): no recursion
            raise AttributeError(name)
        return getattr(self.inner, name)


@dataclass
class MeshObjects:
    """What is built once per mesh: the problem, the boundary particles, the integrator (which
    owns its step size) and, explicit only, the stable-step estimate it was built with."""

    problem: Problem
    boundary: np.ndarray
    integrator: TimeIntegrator
    stable: StableStep | None = None


def build_mesh_objects(scene: Scene, material: JohnsonCook, state: State, triangles: np.ndarray,
                       segments: np.ndarray, contact: ToolContact, tool0: Tool, wall: dict,
                       tool_work_mJ: float) -> MeshObjects:
    """Problem, boundary conditions, contact candidates and integrator of the current mesh.

    ``tool0`` is the tool at t = 0 (:meth:`~pfem_skfem.cutting.scene.loader.Scene.tool`); ``wall`` receives the contact's wall time; ``tool_work_mJ`` (the tool's work so far) is the
    explicit energy check's floor.
    """
    sc = scene.data
    w = sc["workpiece"]
    x = state.x
    tol = 1e-9 * max(w["length_mm"], w["height_mm"])
    # supports: particles that started on the bottom / left edge and never move there
    bottom = np.flatnonzero(np.abs(x[:, 1]) <= tol)
    left = np.flatnonzero(np.abs(x[:, 0]) <= tol)
    dirichlet = (Dirichlet(np.repeat(bottom, 2), np.tile([0, 1], bottom.size), 0.0),
                 Dirichlet(np.setdiff1d(left, bottom), 0, 0.0))
    thermal_fixed = (ThermalDirichlet(np.union1d(bottom, left), w["temperature_K"]),)
    problem = Problem(triangles, material, formulation=sc["scheme"]["formulation"],
                      thermal=sc["physics"]["thermal"], rate_dependent=sc["physics"]["rate_dependent"],
                      dirichlet=dirichlet, thermal_dirichlet=thermal_fixed)
    boundary = boundary_nodes(segments, x.shape[0])
    # contact candidates: every particle near the tool, not only the boundary ones — on a mesh
    # coarse against the tip radius the arc can poke between two boundary particles, and the
    # interior particle behind them must then be pushed out too. "Near" covers the travel of
    # the tool and of the chip until the next remesh.
    margin = 2.0 * sc["remesh"]["every_mm"] + 3.0 * sc["mesh"]["h_min_mm"]
    contact.set_candidates(np.flatnonzero(tool0.position(state.t).gap(x) < margin))
    if sc["physics"]["self_contact"]:
        # the chip against the rest of the workpiece: same law as the tool's, on this mesh's boundary
        h_min = sc["mesh"]["h_min_mm"]
        contact = SelfContact(contact, segments, h_min, kappa=sc["tool"]["penalty_E_hmin"] * material.E * h_min)
    timed = TimedContact(contact, wall)
    assembly = sc["scheme"]["assembly"]
    if sc["scheme"]["name"] == "explicit":
        f = sc["explicit"]["mass_scaling"]
        est = stable_time_step(problem, x, cfl=sc["explicit"]["cfl"],
                                        rule=sc["explicit"]["time_step_rule"], mass_scaling=f)
        # Belytschko's balance is judged against the energy of the whole run (the tool's work
        # so far), not against the few steps of work on this mesh
        integrator = ExplicitIntegrator(problem, state, est.used, contact=timed,
                                        energy_scale_floor=tool_work_mJ, assembly=assembly, mass_scaling=f)
        return MeshObjects(problem, boundary, integrator, est)
    imp = sc["implicit"]
    opts = NewtonOptions(tol=imp["tolerance"], correction_tol=imp["correction_tolerance"],
                                  reuse_factorization=imp["reuse_factorization"],
                                  predictor=imp["predictor"],
                                  max_iterations=imp["max_iterations"],
                                  max_cuts=imp["max_cuts"])
    integrator = ImplicitIntegrator(problem, state, contact=timed, options=opts, thermal_tol=imp["tolerance"],
                                    assembly=assembly, step_size=1.0 / (imp["steps_per_mm"] * scene.speed))
    return MeshObjects(problem, boundary, integrator)
