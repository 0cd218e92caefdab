"""What a scene means: refusals of scenes that validate key by key but would run to an empty or
null result, and the warnings of scenes that run but deserve a loud note.

:func:`check_meaning` (called by :func:`~pfem_skfem.cutting.scene.loader.parse_scene`) refuses cadences
and windows beyond the travel, a material without strength at the start temperature, a tool that
never reaches the workpiece, and a formulation the scheme does not have; :func:`scene_warnings`
lists what runs but deserves a note. It takes a :class:`~pfem_skfem.cutting.scene.loader.Scene` (read by attribute) and never
imports that module (which calls it). Units: mm, K, MPa.
"""

from __future__ import annotations


from ...material import JohnsonCook
from .errors import SceneError

__all__ = ["check_meaning", "check_formulation", "scene_warnings"]


def check_meaning(scene: "Scene") -> None:
    """Raise :class:`SceneError` (naming the key and what is allowed) for a scene that would run
    to an empty or null result."""
    check_formulation(scene, scene.scheme.name)
    _check_depth_resolution(scene)
    _check_cadences(scene)
    _check_strength(scene, scene.material())
    _check_reach(scene)


def check_formulation(scene: "Scene", scheme: str) -> None:
    """Refuse what the scheme does not have: the averaged nodal pressure is explicit only (its
    pressure is a nodal average, not an unknown of the implicit Newton system), and so is mass
    scaling (the implicit step is not limited by the mass: scaling it would only change the
    answer, so it is refused rather than ignored).

    ``scene`` is a :class:`~pfem_skfem.cutting.scene.loader.Scene`."""
    formulation, f = scene.scheme.formulation, scene.explicit.mass_scaling
    if formulation == "nodal_pressure" and scheme == "implicit":
        raise SceneError("[scheme] formulation = 'nodal_pressure' runs with the explicit scheme only "
                         "(name = 'explicit'); the implicit scheme takes 'mixed' or 'irreducible'")
    if scene.explicit.subcycling and scheme == "explicit" and formulation != "nodal_pressure":
        raise SceneError(f"[explicit] subcycling = true runs with [scheme] formulation = "
                         f"'nodal_pressure' only: the {formulation!r} element's pressure is one "
                         f"global solve over the whole mesh at every step, which subcycling cannot "
                         f"split (integrators/subcycling.py)")
    if scene.explicit.subcycling and scheme == "implicit":
        raise SceneError("[explicit] subcycling = true applies to the explicit scheme only: the "
                         "implicit scheme's step is not limited by the smallest element")
    k = scene.explicit.mass_scaling_target_step
    if k != 1.0 and scheme == "implicit":
        raise SceneError(f"[explicit] mass_scaling_target_step = {k!r} applies to the explicit "
                         f"scheme only: the implicit scheme must run with 1 (its step is not "
                         f"limited by the smallest element)")
    if f != 1.0 and scheme == "implicit":
        raise SceneError(f"[explicit] mass_scaling = {f!r} applies to the explicit scheme only: the "
                         f"implicit scheme must run with mass_scaling = 1 (its step is not limited "
                         f"by the mass)")
    if scheme == "implicit":
        advance = 1.0 / (scene.implicit.steps_per_mm * scene.mesh.h_min_mm)
        if advance > MAX_IMPLICIT_ADVANCE_HMIN * (1 + 1e-12):
            raise SceneError(
                f"[implicit] steps_per_mm = {scene.implicit.steps_per_mm:g} moves the tool "
                f"{advance:.3g} h_min per step: must be >= {1.0 / (MAX_IMPLICIT_ADVANCE_HMIN * scene.mesh.h_min_mm):g} "
                f"(at most {MAX_IMPLICIT_ADVANCE_HMIN:g} h_min = {MAX_IMPLICIT_ADVANCE_HMIN * scene.mesh.h_min_mm:g} mm "
                f"per step; validation/results/scene_bounds.md)")


#: the implicit step's tool advance may be at most this many h_min. Measured on the reduced
#: 10 m/s cut over 0.4 mm (``python validation/decisions/scene_bounds.py``): up to 1 h_min per
#: step F_c stays within 0.5 % (F_f +7 % at 1 h_min, +2 % at 0.5), at 2 its Newton fails; the
#: stability matrix's 5 h_min (25 steps/mm) "completed" with F_c 12 % low
#: (validation/results/extremes.md). Above WARN_IMPLICIT_ADVANCE_HMIN a warning says so.
MAX_IMPLICIT_ADVANCE_HMIN = 2.0
WARN_IMPLICIT_ADVANCE_HMIN = 0.5
#: the initial cloud must hold at least this many particle spacings across the depth of cut.
#: Measured on the same cut: F_c -0.9 % at 2 spacings, +2.9 % at 1 (F_f +12 %), +7 % at 0.64,
#: +11 % at 0.5, and at 0.25 the remeshing fails (the remeshing refines near the tool, but not the
#: layer the chip is made of); below 2 a warning says so
MIN_SPACINGS_ACROSS_DEPTH = 1.0


def _check_depth_resolution(scene: "Scene") -> None:
    """Refuse an initial cloud too coarse for its depth of cut (:data:`MIN_SPACINGS_ACROSS_DEPTH`)."""
    d, h = scene.cut.depth_mm, scene.mesh.spacing_fine_mm
    if d / h < MIN_SPACINGS_ACROSS_DEPTH * (1 - 1e-12):
        raise SceneError(
            f"[mesh] spacing_fine_mm = {h:g} leaves {d / h:.2g} particle spacings across [cut] "
            f"depth_mm = {d:g}: must be <= {d / MIN_SPACINGS_ACROSS_DEPTH:g} (at least "
            f"{MIN_SPACINGS_ACROSS_DEPTH:g} across the depth: on coarser clouds the forces come out "
            f"far too high; validation/results/scene_bounds.md)")


def _check_cadences(scene: "Scene") -> None:
    """Refuse cadences and windows that leave a run without results: each must fit the travel."""
    travel = scene.cut.travel_mm
    out = scene.output
    for section, key, value in (("output", "force_every_mm", out.force_every_mm),
                                ("remesh", "every_mm", scene.remesh.every_mm)):
        if value > travel:
            raise SceneError(f"[{section}] {key} = {value!r} is longer than the travel "
                             f"[cut] travel_mm = {travel!r}: must be <= travel_mm")
    w = None if out.steady_window_mm is None else list(out.steady_window_mm)
    if w is not None:
        if w[0] < 0.0 or w[1] > travel * (1 + 1e-12):
            raise SceneError(f"[output] steady_window_mm = {w!r} must lie within [0, travel_mm] = "
                             f"[0, {travel!r}]")
        if w[1] - w[0] < out.force_every_mm:
            raise SceneError(f"[output] steady_window_mm = {w!r} is narrower than [output] "
                             f"force_every_mm = {out.force_every_mm!r}: it would hold no force sample")


def _check_strength(scene: "Scene", material: JohnsonCook) -> None:
    """Refuse a material without strength at the start temperature (a cut with zero force)."""
    T0 = scene.workpiece.temperature_K
    if material.A == 0.0 and material.B == 0.0:
        raise SceneError("[material] A_MPa = B_MPa = 0: the material has no strength; "
                         "A_MPa + B_MPa must be > 0")
    if T0 >= material.T_melt:
        raise SceneError(f"[workpiece] temperature_K = {T0!r} must be below [material] T_melt_K "
                         f"= {material.T_melt!r} (the workpiece would start molten)")
    # at a plastic strain of 1 (typical of the shear zone), no rate, the start temperature
    sigma = float(material.flow_stress(1.0, 0.0, T0))
    if sigma <= material.sigma_floor:
        raise SceneError(f"[workpiece] temperature_K = {T0!r}: the flow stress there ({sigma:.3g} MPa "
                         f"at plastic strain 1) is at the floor sigma_floor = {material.sigma_floor:g} "
                         f"MPa; the material has no strength at the start temperature")


def _check_reach(scene: "Scene") -> None:
    """Refuse a tool that does not cut into the workpiece by the end of the travel."""
    travel = scene.cut.travel_mm
    end = scene.tool().moved(-travel)
    # touching to round-off is not cutting: the end position must overlap by more than 1e-9 mm
    if end.distance_to_polygon(scene.workpiece_outline()) > -1e-9:
        raise SceneError(f"[cut] travel_mm = {travel!r} ends before the tool touches the workpiece "
                         f"([cut] start_gap_mm = {scene.cut.start_gap_mm!r}): "
                         f"must be longer than the start gap")


def scene_warnings(scene: "Scene") -> list[str]:
    """What runs but may not be what the user meant, one sentence each."""
    tl, cut = scene.tool_section, scene.cut
    out = []
    if tl.radius_mm >= cut.depth_mm:
        out.append(f"[tool] radius_mm = {tl.radius_mm!r} >= [cut] depth_mm = {cut.depth_mm!r}: "
                   f"only the tip arc meets the workpiece, the rake face never touches the chip "
                   f"(a ploughing, not a cutting, case)")
    across = scene.cut.depth_mm / scene.mesh.spacing_fine_mm
    if across < 2.0:
        out.append(f"[mesh] spacing_fine_mm = {scene.mesh.spacing_fine_mm:g} leaves {across:.2g} "
                   f"particle spacings across [cut] depth_mm = {scene.cut.depth_mm:g}: below 2 the "
                   f"forces come out high (validation/results/scene_bounds.md)")
    if scene.scheme.name == "implicit":
        advance = 1.0 / (scene.implicit.steps_per_mm * scene.mesh.h_min_mm)
        if advance > WARN_IMPLICIT_ADVANCE_HMIN:
            out.append(f"[implicit] steps_per_mm = {scene.implicit.steps_per_mm:g} moves the tool "
                       f"{advance:.3g} h_min per step: above {WARN_IMPLICIT_ADVANCE_HMIN:g} the Newton "
                       f"iterations grow and the feed force drifts (validation/results/scene_bounds.md)")
    T0, T_room = scene.workpiece.temperature_K, scene.material().T_room
    if T0 < T_room:
        out.append(f"[workpiece] temperature_K = {T0!r} is below T_room = {T_room!r} K: the "
                   f"Johnson–Cook law is fitted from T_room up and is clamped there (the strength "
                   f"of a cold workpiece is that at T_room)")
    ex = scene.explicit
    if ex.subcycling and scene.scheme.name == "explicit":
        out.append("[explicit] subcycling = true is experimental: momentum is exact and the "
                   "energy balance is checked, but the stress at the interfaces between step "
                   "classes departs from the single-step result (tests/test_subcycling.py "
                   "measures it on a refined block), and its forces on a cut are not yet "
                   "measured against the single-step ones")
    if ex.mass_scaling_target_step > 1.0 and scene.scheme.name == "explicit":
        k = ex.mass_scaling_target_step
        out.append(f"[explicit] mass_scaling_target_step = {k:g}: the smallest elements, at the "
                   f"tool tip, carry up to {k * k:g} times their physical mass; the run stops when "
                   f"the added mass's inertial force exceeds [explicit] mass_scaling_force_limit = "
                   f"{ex.mass_scaling_force_limit:g} of the cutting force or the chip's kinetic "
                   f"energy [explicit] mass_scaling_kinetic_limit = "
                   f"{ex.mass_scaling_kinetic_limit:g} of the internal energy; summary.json reports "
                   f"the added mass and where it went")
    if ex.mass_scaling > 1.0 and scene.scheme.name == "explicit":
        out.append(f"[explicit] mass_scaling = {ex.mass_scaling:g}: the chip carries "
                   f"{ex.mass_scaling:g} times its physical inertia (the paper did not scale the "
                   f"mass: it can change the results); the run stops when the chip's kinetic energy "
                   f"exceeds [explicit] mass_scaling_kinetic_limit = "
                   f"{ex.mass_scaling_kinetic_limit:g} of the internal energy "
                   f"(validation/results/mass_scaling.md)")
    return out


# ---------------------------------------------------------------------------------- cost