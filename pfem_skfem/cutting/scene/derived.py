"""The absolute quantities a run derives from its scene's keys, computed once, here.

Several keys are relative (``penalty_E_hmin`` is a multiple of E·h_min, ``penalty_smoothing`` a
fraction of h_min, ``penetration_tol_mm = 0`` means 0.005 h_min) or in the file's units (m/s);
:class:`Derived` holds their absolute values in the core's units (mm, s, N, MPa), so no code
below the scene derives its own. Reached as :attr:`~.loader.Scene.derived` (cached per scene).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Derived", "PENETRATION_TOL_HMIN"]

#: the augmented contact's tolerance on |g| when ``[tool] penetration_tol_mm = 0``, × h_min
PENETRATION_TOL_HMIN = 0.005


@dataclass(frozen=True)
class Derived:
    """Absolute values derived from a scene (core units: mm, s, N/mm for a penalty κ).

    Attributes
    ----------
    h_min : float
        Critical distance h_min (mm), ``[mesh] h_min_mm``: the unit of every ``*_hmin`` key.
    speed : float
        Cutting speed V (mm/s), ``1000 · [cut] speed_m_s``.
    steady_window : tuple of float
        Travel window (a, b) of the steady force (mm): ``[output] steady_window_mm``, or
        (0.6 · travel, travel) when the scene gives none.
    kappa_augmented : float
        Augmented-Lagrangian penalty κ (N/mm) of the implicit tool contact,
        ``penalty_E_hmin · E · h_min``: from the material and the mesh, not the step,
        so it only sets how fast Uzawa converges.
    penetration_tol : float
        Largest gap |g| (mm) of a node carrying force in the augmented contact:
        ``[tool] penetration_tol_mm``, or 0.005 h_min where that key is 0.
    smoothing : float
        Width (mm) of the one-sided C¹ blend of the implicit contact kink,
        ``penalty_smoothing · h_min`` (0: none).
    kappa_floor : float
        Lower bound (N/mm) of the plain implicit penalty κ = scale·m/h²,
        ``penalty_floor_E_hmin · E · h_min``: keeps slow cuts as tight as fast ones.
    kappa_self_contact : float
        Penalty κ (N/mm) of the workpiece's self-contact, ``penalty_E_hmin · E · h_min`` (the
        tool's augmented κ, the same stiffness against the same material and mesh).
    contact_margin : float
        Distance (mm) within which boundary nodes are contact candidates of the tool between
        two remeshes, ``2 · every_mm + 3 · h_min``: the tool's travel over two remesh intervals
        plus three particle distances of slack.
    implicit_dt : float
        Nominal implicit step (s), ``1 / (steps_per_mm · V)``: one step per ``1/steps_per_mm``
        mm of travel (also the step of the plain penalty's κ = scale·m/h²).
    """

    h_min: float
    speed: float
    steady_window: tuple[float, float]
    kappa_augmented: float
    penetration_tol: float
    smoothing: float
    kappa_floor: float
    kappa_self_contact: float
    contact_margin: float
    implicit_dt: float

    @classmethod
    def of(cls, scene) -> "Derived":
        """The derived values of a :class:`~.loader.Scene` (its material gives E, in MPa)."""
        h = scene.mesh.h_min_mm
        V = 1000.0 * scene.cut.speed_m_s                    # m/s → mm/s
        E = scene.material().E                              # MPa = N/mm²: κ = c·E·h in N/mm
        tl = scene.tool_section
        w, travel = scene.output.steady_window_mm, scene.cut.travel_mm
        window = (0.6 * travel, travel) if w is None else (float(w[0]), float(w[1]))
        tol = tl.penetration_tol_mm
        return cls(
            h_min=h,
            speed=V,
            steady_window=window,
            kappa_augmented=tl.penalty_E_hmin * E * h,
            penetration_tol=PENETRATION_TOL_HMIN * h if tol == 0.0 else tol,
            smoothing=tl.penalty_smoothing * h,
            kappa_floor=tl.penalty_floor_E_hmin * E * h,
            kappa_self_contact=tl.penalty_E_hmin * E * h,
            contact_margin=2.0 * scene.remesh.every_mm + 3.0 * h,
            implicit_dt=1.0 / (scene.implicit.steps_per_mm * V),
        )
