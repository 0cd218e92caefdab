"""Set-up of a run from its scene: the first particle cloud, the tool contact, the remeshing
options, and per mesh the problem, boundary conditions, contact candidates and integrator;
:class:`RunSetup` holds them for the driver, which hands its scene here once.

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
from ...integrators.mass_scaling import added_mass_report, target_step_factors
from ...integrators.subcycling import SubcycledExplicitIntegrator
from ...integrators import (ExplicitIntegrator, ImplicitIntegrator, NewtonOptions, StableStep,
                            TimeIntegrator, stable_time_step)
from ...material import JohnsonCook
from ...pfem import RemeshOptions, boundary_nodes, boundary_segments, clouds
from ..scene import Scene

__all__ = ["RunSetup", "initial_cloud", "tool_contact", "remesh_options", "MeshObjects",
           "build_mesh_objects", "TimedContact"]


def initial_cloud(scene: Scene) -> tuple[State, np.ndarray, np.ndarray]:
    """(state at rest at θ₀, triangles (nelem, 3), boundary segments (2, nseg)) of the graded
    workpiece of the scene's ``[workpiece]`` and ``[mesh]``."""
    w, m = scene.workpiece, scene.mesh
    pts, tri = clouds.graded_workpiece(w.length_mm, w.height_mm, m.fine_depth_mm,
                                       m.spacing_fine_mm, m.spacing_coarse_mm)
    return State.initial(pts, tri.shape[0], w.temperature_K), tri, boundary_segments(tri.T)


def tool_contact(scene: Scene, tool: Tool) -> ToolContact:
    """The contact of the scene's tool, configured whole: friction, and for the implicit scheme
    either the augmented Lagrangian (κ and the Uzawa tolerance of :attr:`Scene.derived
    <pfem_skfem.cutting.scene.loader.Scene.derived>`) or the penalty of the nominal step
    1/(steps_per_mm·V) with its floor; the one-sided C¹ smoothing in both (``[tool]``)."""
    tl, d = scene.tool_section, scene.derived
    kw = {}
    if scene.scheme.name == "implicit":
        kw = dict(smoothing=d.smoothing, inelastic_impact=tl.implicit_impact == "inelastic")
        if tl.contact == "augmented":
            kw.update(kappa=d.kappa_augmented, penetration_tol=d.penetration_tol,
                      max_augmentations=tl.max_augmentations)
        else:
            kw.update(penalty_dt=d.implicit_dt, kappa_min=d.kappa_floor)
    return ToolContact(tool, mu=tl.friction, penalty_scale=tl.penalty_scale, **kw)


def remesh_options(scene: Scene):
    """The :class:`~pfem_skfem.pfem.RemeshOptions` of the scene's ``[mesh]`` and ``[remesh]``."""

    m, r = scene.mesh, scene.remesh
    return RemeshOptions(
        h_min=scene.derived.h_min, refine_tol=m.refine_tolerance_MPa_s, keep_boundary=m.keep_boundary,
        boundary_angle_tol_deg=r.boundary_angle_tol_deg, insert_distance=r.insert_distance_hmin,
        segment_distance=r.segment_distance_hmin, sliver_altitude=r.sliver_altitude_hmin,
        obstacle_insertion_clearance=r.tool_insertion_clearance_hmin,
        conform_dip=r.conform_dip_hmin, conform_max_piece=r.conform_max_piece_hmin)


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
    #: variable mass scaling's :func:`~pfem_skfem.integrators.mass_scaling.added_mass_report` of
    #: this mesh (None without it)
    added_mass: dict | None = None


def build_mesh_objects(scene: Scene, material: JohnsonCook, state: State, triangles: np.ndarray,
                       segments: np.ndarray, contact: ToolContact, tool0: Tool, wall: dict,
                       tool_work_mJ: float) -> MeshObjects:
    """Problem, boundary conditions, contact candidates and integrator of the current mesh.

    ``tool0`` is the tool at t = 0 (:meth:`~pfem_skfem.cutting.scene.loader.Scene.tool`);
    ``wall`` receives the contact's wall time; ``tool_work_mJ`` (the tool's work so far) is the
    explicit energy check's floor.
    """
    w, d = scene.workpiece, scene.derived
    x = state.x
    tol = 1e-9 * max(w.length_mm, w.height_mm)
    # supports: particles that started on the bottom / left edge and never move there
    bottom = np.flatnonzero(np.abs(x[:, 1]) <= tol)
    left = np.flatnonzero(np.abs(x[:, 0]) <= tol)
    dirichlet = (Dirichlet(np.repeat(bottom, 2), np.tile([0, 1], bottom.size), 0.0),
                 Dirichlet(np.setdiff1d(left, bottom), 0, 0.0))
    thermal_fixed = (ThermalDirichlet(np.union1d(bottom, left), w.temperature_K),)
    problem = Problem(triangles, material, formulation=scene.scheme.formulation,
                      thermal=scene.physics.thermal, rate_dependent=scene.physics.rate_dependent,
                      dirichlet=dirichlet, thermal_dirichlet=thermal_fixed)
    boundary = boundary_nodes(segments, x.shape[0])
    # contact candidates: every particle near the tool, not only the boundary ones — on a mesh
    # coarse against the tip radius the arc can poke between two boundary particles, and the
    # interior particle behind them must then be pushed out too. "Near" covers the travel of
    # the tool and of the chip until the next remesh (Derived.contact_margin).
    contact.set_candidates(np.flatnonzero(tool0.position(state.t).gap(x) < d.contact_margin))
    if scene.physics.self_contact:
        # the chip against the rest of the workpiece: same law as the tool's, on this mesh's boundary
        contact = SelfContact(contact, segments, d.h_min, kappa=d.kappa_self_contact)
    timed = TimedContact(contact, wall)
    assembly = scene.scheme.assembly
    if scene.scheme.name == "explicit":
        ex = scene.explicit
        f, report = ex.mass_scaling, None
        if ex.mass_scaling_target_step > 1.0:
            # variable mass scaling (integrators/mass_scaling.py), on top of a uniform factor
            f = ex.mass_scaling * target_step_factors(problem, x, ex.mass_scaling_target_step, ex.cfl)
            tip = tool0.position(state.t).lowest_point
            radius = max(5.0 * d.h_min, 2.0 * tool0.radius)
            report = added_mass_report(problem, problem.reference_volumes(state), f / ex.mass_scaling, x,
                                       lambda c: np.hypot(c[:, 0] - tip[0], c[:, 1] - tip[1]) <= radius)
            report["near_tool_radius_mm"] = radius
        est = stable_time_step(problem, x, cfl=ex.cfl, rule=ex.time_step_rule, mass_scaling=f)
        # Belytschko's balance is judged against the energy of the whole run (the tool's work
        # so far), not against the few steps of work on this mesh
        if ex.subcycling:
            # classes rebuilt on every mesh; the contact candidates take class 0
            integrator = SubcycledExplicitIntegrator(problem, state, est.used, contact=timed,
                                                     energy_scale_floor=tool_work_mJ, density_factor=f,
                                                     cfl=ex.cfl)
        else:
            integrator = ExplicitIntegrator(problem, state, est.used, contact=timed,
                                            energy_scale_floor=tool_work_mJ, assembly=assembly, mass_scaling=f)
        return MeshObjects(problem, boundary, integrator, est, report)
    imp = scene.implicit
    opts = NewtonOptions(tol=imp.tolerance, correction_tol=imp.correction_tolerance,
                         reuse_factorization=imp.reuse_factorization, krylov=imp.krylov,
                         predictor=imp.predictor,
                         max_iterations=imp.max_iterations, max_cuts=imp.max_cuts)
    integrator = ImplicitIntegrator(problem, state, contact=timed, options=opts, thermal_tol=imp.tolerance,
                                    assembly=assembly, step_size=d.implicit_dt)
    return MeshObjects(problem, boundary, integrator)


class RunSetup:
    """What a run builds from its scene, in one place: once per run the material, the tool at
    t = 0, its contact and the remesh options; the first particle cloud; and, for every mesh, the
    :class:`MeshObjects` (problem, supports, contact candidates, integrator with its step).

    The driver hands its scene here once and reads the rest from this object, so everything
    the scene's keys mean for a run (h_min, κ, the stable step, ...) is read in this module.

    Parameters
    ----------
    scene : Scene
        The validated scene (its scheme decides the contact law and the integrator).
    """

    def __init__(self, scene: Scene):
        self.scene = scene
        self.material = scene.material()
        self.tool0 = scene.tool()
        self.contact = tool_contact(scene, self.tool0)
        self.remesh_options = remesh_options(scene)

    def initial_cloud(self) -> tuple[State, np.ndarray, np.ndarray]:
        """The first cloud (:func:`initial_cloud`)."""
        return initial_cloud(self.scene)

    def mesh_objects(self, state: State, triangles: np.ndarray, segments: np.ndarray, wall: dict,
                     tool_work_mJ: float) -> MeshObjects:
        """The objects of the mesh ``triangles`` of ``state`` (:func:`build_mesh_objects`)."""
        return build_mesh_objects(self.scene, self.material, state, triangles, segments,
                                  self.contact, self.tool0, wall, tool_work_mJ)
