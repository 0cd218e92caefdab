"""A cutting scene as data: a TOML file, validated on load, that says everything a run models.

Every key has a type, a unit (in its name: ``_mm``, ``_m_s``, ``_K``, …), an allowed range and a
default or "required". Unknown keys, missing required keys, wrong types and out-of-range values
raise :class:`SceneError` naming the key and the allowed range before any work starts, and so
do scenes that would run to an empty or null result
(:func:`~pfem_skfem.cutting.scene_meaning.check_meaning`). The shipped examples
(``validation/scenes/*.toml``, ``pfem_skfem/scenes/demo.toml``) comment every key.

The scene is converted to the core's units (docs/physics.md §2: mm, s, N, MPa, K, t/mm³) here and only
here: cutting speed m/s → mm/s, density kg/m³ → t/mm³, conductivity W/(m·K) = N/(s·K).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from ..material import AISI_4340, JohnsonCook
from ..contact import Tool
from .scene_error import SceneError
from .scene_meaning import check_meaning

__all__ = ["SceneError", "Scene", "load_scene", "parse_scene", "demo_scene_path", "SCHEMA"]


@dataclass(frozen=True)
class Key:
    """Schema of one scene key: type, default (``REQUIRED`` if none), range, description."""

    kind: type | tuple
    default: Any
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple | None = None
    doc: str = ""

    def allowed(self) -> str:
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {self.hi:g}")
        name = {float: "a number", int: "an integer", bool: "true or false", str: "a string",
                list: "a list"}.get(self.kind, str(self.kind))
        return name + (" " + " and ".join(parts) if parts else "")


REQUIRED = object()

# Section → key → schema. Units are part of the key names.
SCHEMA: dict[str, dict[str, Key]] = {
    "scene": {
        # the name becomes a folder under runs/: letters, digits, '_', '-', '.', not starting with '.'
        "name": Key(str, REQUIRED, doc="short name, used for output folders (letters, digits, _ - .)"),
        "description": Key(str, "", doc="free text"),
    },
    "workpiece": {
        "length_mm": Key(float, 2.0, 0.0, None, lo_open=True, doc="workpiece length along x"),
        "height_mm": Key(float, 0.5, 0.0, None, lo_open=True, doc="workpiece height along y"),
        "temperature_K": Key(float, 293.0, 0.0, None, lo_open=True, doc="initial temperature θ₀"),
    },
    "material": {
        "preset": Key(str, "AISI_4340", choices=("AISI_4340",), doc="parameter set"),
        "E_MPa": Key(float, None, 0.0, None, lo_open=True, doc="Young's modulus"),
        "nu": Key(float, None, -1.0, 0.5, lo_open=True, hi_open=True, doc="Poisson's ratio"),
        "density_kg_m3": Key(float, None, 0.0, None, lo_open=True, doc="mass density"),
        "conductivity_W_mK": Key(float, None, 0.0, None, doc="thermal conductivity"),
        "specific_heat_J_kgK": Key(float, None, 0.0, None, lo_open=True, doc="specific heat"),
        "A_MPa": Key(float, None, 0.0, None, doc="JC initial yield stress"),
        "B_MPa": Key(float, None, 0.0, None, doc="JC hardening modulus"),
        "n": Key(float, None, 0.0, None, doc="JC hardening exponent"),
        "C": Key(float, None, 0.0, None, doc="JC rate coefficient"),
        "m": Key(float, None, 0.0, None, lo_open=True, doc="JC thermal-softening exponent"),
        "eps_rate0_1_s": Key(float, None, 0.0, None, lo_open=True, doc="JC reference strain rate"),
        "T_melt_K": Key(float, None, 0.0, None, lo_open=True, doc="melting temperature"),
        "T_room_K": Key(float, None, 0.0, None, lo_open=True, doc="room temperature of JC"),
        "eta_p": Key(float, None, 0.0, 1.0, doc="fraction of plastic work turned into heat"),
    },
    "tool": {
        "rake_angle_deg": Key(float, 0.0, -45.0, 45.0, True, True, doc="rake angle from the vertical"),
        "flank_angle_deg": Key(float, 5.0, 0.0, 30.0, True, True, doc="flank angle from the horizontal"),
        "radius_mm": Key(float, 0.025, 0.0, None, doc="tip radius (0 = sharp)"),
        # measured dry steel-on-carbide coefficients lie below 1; above, the tangential force would
        # exceed the normal one, a sticking regime Coulomb's law does not describe (μ = 1 runs:
        # 0.02 mm of the demo give F_f 89 N over 0.01–0.02 mm)
        "friction": Key(float, 0.0, 0.0, 1.0, doc="Coulomb coefficient μ (0 = frictionless)"),
        # The paper's κ = m/h² (scale 1) is far softer than the material at implicit step sizes:
        # a block pushed by the rake face carries only 37 % of the elastic force with it
        # (tests/test_contact_integration.py); scale 1000 keeps penetrations below 1e-4 h_min.
        "penalty_scale": Key(float, 1000.0, 0.0, None, lo_open=True,
                             doc="implicit penalty κ = scale·m_node/h² (Eq. 86 has scale 1)"),
        # History of the plain penalty (contact = "penalty"): with its kink at g = 0, nodes flipping
        # in and out of contact stalled Newton (a 10 m/s cut at step 220); a C¹ blend that pushed
        # from g = +g0 on cured it but enlarged the tool: over 0.2 h_min F_f of the reduced cut
        # rose 10 % (62.9 N against 55.4 N explicit). The blend is now one-sided (zero where the
        # bracket λ − κg ≤ 0) and off by default: the augmented contact needs none (measured).
        # κ = scale·m/h² softens with the square of the step: at 1 m/s (h = 4e-7 s) it is 100×
        # softer than at 10 m/s and a particle went through the tool at step 15. The floor
        # c·E·h_min (c = 100: 8e4 N/mm for h_min 0.004 mm, about the 10 m/s penalty of the finest
        # nodes) keeps slow cuts as tight as fast ones.
        "penalty_floor_E_hmin": Key(float, 100.0, 0.0, None,
                                    doc="lower bound of the implicit penalty κ, as a multiple of E·h_min"),
        "penalty_smoothing": Key(float, 0.0, 0.0, 1.0,
                                 doc="one-sided C¹ blend width of the implicit contact kink, as a "
                                     "fraction of h_min (acts only where the force is non-zero)"),
        # Issue 17: with κ from the step (κ = scale·m/h²) the implicit F_f of the reduced cut went
        # 60.0 → 53.2 N from 500 to 10,000 steps/mm. The augmented Lagrangian (Simo & Laursen 1992)
        # enforces g = 0 to penetration_tol_mm whatever κ; κ only sets how fast Uzawa converges and
        # comes from the material and the mesh, κ = penalty_E_hmin·E·h_min.
        "contact": Key(str, "augmented", choices=("augmented", "penalty"),
                       doc="implicit tool contact: augmented Lagrangian (Uzawa per step) or the "
                           "plain penalty κ = max(scale·m/h², floor·E·h_min)"),
        "penalty_E_hmin": Key(float, 100.0, 0.0, None, lo_open=True,
                              doc="augmented contact: penalty κ as a multiple of E·h_min (N/mm)"),
        "penetration_tol_mm": Key(float, 0.0, 0.0, None,
                                  doc="augmented contact: largest gap |g| of a node carrying force "
                                      "(0: 0.005 h_min)"),
        "max_augmentations": Key(int, 30, 1, None, doc="augmented contact: Uzawa updates per step"),
        # Issue 17: the trapezoidal rule reflects the normal velocity of a node the tool stops; at
        # 100 m/s that bounced the chip off the rake (reduced cut: F_c 165.2 / F_f 43.1 N against
        # 185.4 / 56.2 N explicit, 15.7 Newton it./step); zeroing it, as the explicit
        # predictor–corrector does, gave 186.4 / 54.4 N at 4.5 it./step
        # (validation/results/scheme_agreement.md).
        "implicit_impact": Key(str, "inelastic", choices=("elastic", "inelastic"),
                               doc="implicit: keep the trapezoidal rule's reflected normal velocity of "
                                   "a node stopped by the tool, or zero it (as the explicit contact)"),
    },
    "cut": {
        "depth_mm": Key(float, 0.1, 0.0, None, lo_open=True, doc="depth of cut d"),
        # the range stops at what runs: the validation scenes span 1–30 m/s, and the demo mesh
        # completes 0.04 mm at 300 m/s with both schemes (F_c 277 N implicit, 278 N explicit); the
        # implicit scheme fails at 1000 m/s with a NaN at step 36
        "speed_m_s": Key(float, REQUIRED, 0.0, 300.0, lo_open=True, doc="cutting speed V"),
        "travel_mm": Key(float, REQUIRED, 0.0, None, lo_open=True, doc="tool travel to simulate"),
        "start_gap_mm": Key(float, 0.002, 0.0, None,
                            doc="true distance between tool and workpiece at t = 0"),
    },
    "scheme": {
        "name": Key(str, REQUIRED, choices=("explicit", "implicit"), doc="time integrator"),
        # nodal_pressure: averaged nodal pressure, locking-free without a pressure solve (explicit only)
        "formulation": Key(str, "mixed", choices=("mixed", "irreducible", "nodal_pressure"), doc="element"),
        # the forms are the specification of every operator; the kernels are proven equal to them
        # (tests/test_assembly.py) and are what a production run uses
        "assembly": Key(str, "kernels", choices=("kernels", "forms"),
                        doc="per-step operators: compiled kernels, or the scikit-fem forms (slow; "
                            "for teaching and for checking the kernels)"),
    },
    "physics": {
        "thermal": Key(bool, True, doc="solve the heat equation (staggered)"),
        "conduction": Key(bool, True, doc="conduct heat (false: adiabatic, the plastic heat is "
                                          "generated but not conducted)"),
        "rate_dependent": Key(bool, True, doc="Johnson–Cook rate term"),
        # false: the run stops (NumericalFailure kind "self_contact", with the travel) when two parts
        # of the workpiece boundary come within h_min of each other (the chip landing on the uncut
        # surface, which the paper's fast cuts avoided by stopping at 0.5 mm); true: modelled
        # (pfem_skfem.contact.SelfContact, predictor-corrector / penalty like the tool's)
        "self_contact": Key(bool, False, doc="model the contact of the chip with the workpiece "
                                             "(false: stop when it happens)"),
    },
    "mesh": {
        "spacing_fine_mm": Key(float, 0.025, 0.0, None, lo_open=True, doc="particle spacing in the cut layer"),
        "spacing_coarse_mm": Key(float, 0.1, 0.0, None, lo_open=True, doc="spacing at the bottom"),
        "fine_depth_mm": Key(float, 0.15, 0.0, None, lo_open=True,
                             doc="thickness of the fine top layer (≥ depth of cut)"),
        "h_min_mm": Key(float, 0.004, 0.0, None, lo_open=True, doc="critical distance h_min (Eq. 76)"),
        "refine_tolerance_MPa_s": Key(float, 1e7, 0.0, None,
                                      doc="plastic power σ_JC·ė^p above which elements get a particle"),
        "keep_boundary": Key(bool, True, doc="never remove boundary particles (area exactly kept)"),
    },
    "remesh": {
        "every_mm": Key(float, 0.002, 0.0, None, lo_open=True, doc="tool travel between remeshes"),
        "min_quality": Key(float, 0.1, 0.0, 1.0, doc="remesh early below this element quality"),
        # the thresholds of the remeshing pipeline (pfem_skfem.pfem.RemeshOptions), relative ones
        # in units of [mesh] h_min_mm
        "insert_distance_hmin": Key(float, 1.0, 0.0, None, lo_open=True,
                                    doc="an element gets a particle only if its centroid is this far "
                                        "from each of its vertices (× h_min)"),
        "segment_distance_hmin": Key(float, 0.5, 0.0, 1.0,
                                     doc="interior particles closer than this to a boundary segment are "
                                         "removed, they would form a sliver with it (× h_min)"),
        "sliver_altitude_hmin": Key(float, 0.1, 0.0, 1.0,
                                    doc="an element lower than this loses the interior vertex opposite its "
                                        "longest edge (× h_min)"),
        # an element that wraps the tip can have its centroid in the tool, and the contact would
        # snap a particle inserted there out at ~g/h (km/s in an explicit step)
        "tool_insertion_clearance_hmin": Key(float, 1.0, 0.0, None,
                                             doc="no particle is inserted in an element whose centroid "
                                                 "is closer than this to the tool (× h_min)"),
        "boundary_angle_tol_deg": Key(float, 1.0, 0.0, 90.0,
                                      doc="with keep_boundary = false, a boundary particle may be removed "
                                          "only where its two segments turn by less than this"),
        "conform_dip_hmin": Key(float, 0.02, 0.0, 1.0, lo_open=True,
                                doc="a boundary segment reaching deeper into the tool than this gets a "
                                    "new boundary particle on the tool surface (× h_min)"),
        "conform_max_piece_hmin": Key(float, 2.0, 2.0, None,
                                      doc="boundary segments shorter than this are not split at the tool; "
                                          "≥ 2, as a new particle stays h_min from both ends (× h_min)"),
    },
    "explicit": {
        "cfl": Key(float, 0.8, 0.0, 1.0, lo_open=True, doc="C of Eq. 69"),
        "time_step_rule": Key(str, "min", choices=("min", "paper", "global", "element"),
                              doc="stable-step rule (min of paper and global estimates by default)"),
        # Mass scaling (issue 14): the inertial mass only, so the stable step grows by √f while
        # the heat capacity ρc of the thermal step stays physical. The paper (Sect. 7.1) did not
        # use it: "it can change the results completely due to the significant increase in the
        # chip inertia"; validation/results/mass_scaling.md measures how much.
        "mass_scaling": Key(float, 1.0, 1.0, 1e4,
                            doc="factor f on the explicit lumped (inertial) mass, not on ρc; the "
                                "stable step grows by √f (1 = none; explicit only)"),
        # the guard of a scaled run (cutting/inertia_guard.py): r = chip kinetic energy (scaled
        # mass) over the internal energy. On the reduced cut at 1 and 5 m/s (f = 1 to 1e4,
        # validation/results/mass_scaling.md) no run with r <= 0.011 moved F_c, F_f or the chip
        # beyond the implicit run's distance plus 2 sigma; r = 0.03 moved F_f by +6.8 %, r = 0.11
        # F_c by +7 %, r = 0.77 F_c by +135 %. The default stays a factor 3 below the first change.
        "mass_scaling_kinetic_limit": Key(float, 0.01, 0.0, 1.0, lo_open=True,
                                          doc="with mass_scaling > 1, the run stops when the chip's "
                                              "kinetic energy exceeds this fraction of the internal "
                                              "energy (tool work less kinetic energy)"),
    },
    "implicit": {
        "steps_per_mm": Key(float, 2500.0, 0.0, None, lo_open=True, doc="time steps per mm of travel"),
        # a loose tolerance changes the answer: 0.5 gave F_c 156 N instead of 180 N on the demo.
        # Over 0.05 mm of the demo, 1e-2, 1e-3 and 1e-4 give F_c 187.173, 187.172, 187.171 N at
        # 3.9, 4.4 and 4.9 Newton iterations per step (13, 18, 25 s): each decade tighter costs
        # half an iteration per step; the cuts are validated at 1e-4
        "tolerance": Key(float, 1e-4, 0.0, 1e-2, lo_open=True,
                         doc="TOL of Eqs. 63–64 and 67–68"),
        # the correction half of Eqs. 63-64 alone (the residual half keeps `tolerance`). On the
        # reduced implicit cut (validation/newton_tolerance.py --quick) 1e-4, 1e-3, 1e-2 give F_c
        # within 0.0012 % and F_f within 0.001 % at 5.34, 4.82, 4.79 Newton iterations per step:
        # the default takes 1e-3, a decade inside the range where the forces do not move
        "correction_tolerance": Key(float, 1e-3, 0.0, 1e-2, lo_open=True,
                                    doc="TOL of the correction test ‖Δu‖ ≤ TOL ‖u‖ (Eqs. 63–64); the "
                                        "residual test keeps `tolerance`"),
        "reuse_factorization": Key(bool, True,
                                   doc="modified Newton where Newton converges fast: solve with the "
                                       "last factorization (issue 11: 1.22x per step on the paper's "
                                       "mesh, benchmarks/bench_cut.py); false = full Newton"),
        "max_iterations": Key(int, 15, 1, None, doc="Newton iterations before a step cut"),
        "max_cuts": Key(int, 6, 0, None, doc="step halvings before the run stops"),
    },
    "output": {
        "frame_every_mm": Key(float, 0.05, 0.0, None, lo_open=True, doc="VTK frame cadence (travel)"),
        "force_every_mm": Key(float, 0.0004, 0.0, None, lo_open=True,
                              doc="force sample cadence (travel): mean over the interval"),
        "checkpoint_every_mm": Key(float, 0.02, 0.0, None, lo_open=True, doc="checkpoint cadence"),
        "filter_wavelength_mm": Key(float, 0.02, 0.0, None, lo_open=True,
                                    doc="low-pass cut-off wavelength of the filtered force"),
        "steady_window_mm": Key(list, None, doc="[a, b] travel window of the steady force"),
        "plots": Key(bool, True, doc="write PNG plots at the end"),
    },
}


@dataclass(frozen=True)
class Scene:
    """A validated scene: ``data[section][key]`` in the scene file's units, plus derived objects."""

    data: dict
    source: str = ""

    def __getitem__(self, section: str) -> dict:
        return self.data[section]

    @property
    def name(self) -> str:
        return self.data["scene"]["name"]

    @property
    def speed(self) -> float:
        """Cutting speed V in mm/s."""
        return 1000.0 * self.data["cut"]["speed_m_s"]

    @property
    def steady_window(self) -> tuple[float, float]:
        w = self.data["output"]["steady_window_mm"]
        travel = self.data["cut"]["travel_mm"]
        return (0.6 * travel, travel) if w is None else (float(w[0]), float(w[1]))

    def tool(self) -> Tool:
        """The tool at t = 0: ``cut.start_gap_mm`` (the true distance between the two bodies) right
        of the workpiece, its lowest point at the depth of cut, moving at the speed.

        A gap measured at the rake tangent point would put a negative-rake tool inside the
        workpiece (its rake face leans over the corner) and a tool whose radius exceeds the depth
        of cut far from it (only its arc faces the corner); the tool is instead slid along x until
        :meth:`~pfem_skfem.contact.Tool.distance_to_polygon` of the workpiece outline equals the
        gap (to round-off). For rake 0 with R < d the rake-tangent placement is already exact and
        is kept bit for bit.
        """
        w, tl, cut = self.data["workpiece"], self.data["tool"], self.data["cut"]
        R, rake, gap = tl["radius_mm"], tl["rake_angle_deg"], cut["start_gap_mm"]
        length, height, d = w["length_mm"], w["height_mm"], cut["depth_mm"]

        def at(x_c):
            return Tool.from_cut(height, d, x_c, rake_angle=rake, flank_angle=tl["flank_angle_deg"],
                                 radius=R, speed=self.speed)

        outline = self.workpiece_outline()
        x_c = length + gap + R * math.cos(math.radians(rake))   # rake tangent point `gap` away
        if abs(at(x_c).distance_to_polygon(outline) - gap) <= 1e-13:
            return at(x_c)
        from scipy.optimize import brentq

        # the distance grows with x_c: at L − d/2 the lowest point is inside the workpiece, and
        # beyond L + gap + R + face length every tool point is more than `gap` right of it
        lo, hi = length - 0.5 * d, length + gap + R + at(x_c).length + 1.0
        x_c = brentq(lambda x: at(x).distance_to_polygon(outline) - gap, lo, hi,
                     xtol=1e-15, rtol=8.9e-16, maxiter=200)
        return at(x_c)

    def workpiece_outline(self):
        """Corners of the workpiece at t = 0, counter-clockwise from the origin, shape (4, 2) mm."""
        L, H = self.data["workpiece"]["length_mm"], self.data["workpiece"]["height_mm"]
        return [(0.0, 0.0), (L, 0.0), (L, H), (0.0, H)]

    def material(self) -> JohnsonCook:
        """The Johnson–Cook parameters in core units (preset with the scene's overrides)."""
        m = self.data["material"]
        base = {"AISI_4340": AISI_4340}[m["preset"]]
        over = {}
        direct = {"E_MPa": "E", "nu": "nu", "A_MPa": "A", "B_MPa": "B", "n": "n", "C": "C", "m": "m",
                  "eps_rate0_1_s": "eps_rate0", "T_melt_K": "T_melt", "T_room_K": "T_room",
                  "eta_p": "eta_p", "conductivity_W_mK": "conductivity"}
        for key, attr in direct.items():
            if m.get(key) is not None:
                over[attr] = float(m[key])
        if m.get("density_kg_m3") is not None:
            over["density"] = m["density_kg_m3"] * 1e-12       # kg/m³ → t/mm³
        density = over.get("density", base.density)
        if m.get("specific_heat_J_kgK") is not None:
            # c_p in J/(kg K) = 1e6 mm²/(s² K); ρ c_p in N/(mm² K)
            over["rho_cp"] = density * m["specific_heat_J_kgK"] * 1e6
        elif "density" in over:
            over["rho_cp"] = density * base.specific_heat
        mat = base.replace(**over) if over else base
        if not self.data["physics"]["rate_dependent"]:
            mat = mat.rate_independent()
        if not self.data["physics"]["conduction"]:
            # adiabatic: the plastic heat stays where it is made (the heat step keeps its source
            # and capacity; with k = 0 its stable step is unbounded, so it is never sub-cycled)
            mat = mat.replace(conductivity=0.0)
        return mat

    def to_toml(self) -> str:
        """The scene as TOML, from its current ``data`` (edits made in Python included).

        Written beside a run's outputs (``scene.toml``) so that ``resume`` runs exactly what ran;
        :func:`parse_scene` of it gives back the same data.
        """
        def value(v):
            if isinstance(v, bool):
                return "true" if v else "false"
            if isinstance(v, str):
                return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
            if isinstance(v, list):
                return "[" + ", ".join(value(x) for x in v) + "]"
            return repr(v)

        lines = [f"# scene written by pfem_skfem (every key; units in the names)"]
        for section, keys in self.data.items():
            lines.append(f"\n[{section}]")
            for key, v in keys.items():
                if v is not None:
                    lines.append(f"{key} = {value(v)}")
        return "\n".join(lines) + "\n"


def _check_value(section: str, key: str, spec: Key, value):
    where = f"[{section}] {key}"
    if spec.kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if spec.kind is list:
        if not (isinstance(value, list) and len(value) == 2
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
            raise SceneError(f"{where} must be a list of two numbers [a, b], got {value!r}")
        if not value[0] < value[1]:
            raise SceneError(f"{where} must satisfy a < b, got {value!r}")
        return [float(v) for v in value]
    if not isinstance(value, spec.kind) or (spec.kind is not bool and isinstance(value, bool)):
        raise SceneError(f"{where} must be {spec.allowed()}, got {value!r}")
    if spec.choices is not None and value not in spec.choices:
        raise SceneError(f"{where} must be {spec.allowed()}, got {value!r}")
    if spec.kind in (float, int):
        if not math.isfinite(value):
            raise SceneError(f"{where} must be finite, got {value!r}")
        bad_lo = spec.lo is not None and (value <= spec.lo if spec.lo_open else value < spec.lo)
        bad_hi = spec.hi is not None and (value >= spec.hi if spec.hi_open else value > spec.hi)
        if bad_lo or bad_hi:
            raise SceneError(f"{where} = {value!r} is out of range: must be {spec.allowed()}")
    return value


def parse_scene(text: str, scheme: str | None = None) -> Scene:
    """Parse and validate scene TOML text; raise :class:`SceneError` on the first problem.

    ``scheme`` ("explicit" or "implicit"), if given, replaces ``[scheme] name`` before the scene's
    meaning is checked, as the command line's ``--scheme`` does: a scene is judged for the scheme
    it will run with (e.g. the explicit-only nodal pressure element in a file that says implicit).
    """
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"scene is not valid TOML: {err}") from None
    for section in raw:
        if section not in SCHEMA:
            raise SceneError(f"unknown section [{section}]; allowed: {', '.join(SCHEMA)}")
        if not isinstance(raw[section], dict):
            raise SceneError(f"[{section}] must be a table")
    data: dict = {}
    for section, keys in SCHEMA.items():
        given = raw.get(section, {})
        for key in given:
            if key not in keys:
                raise SceneError(f"unknown key [{section}] {key}; allowed: {', '.join(keys)}")
        data[section] = {}
        for key, spec in keys.items():
            if key in given:
                data[section][key] = _check_value(section, key, spec, given[key])
            elif spec.default is REQUIRED:
                raise SceneError(f"missing required key [{section}] {key} ({spec.allowed()}: {spec.doc})")
            else:
                data[section][key] = spec.default
    # cross-key rules
    d = data["cut"]["depth_mm"]
    if d >= data["workpiece"]["height_mm"]:
        raise SceneError(f"[cut] depth_mm = {d} must be smaller than [workpiece] height_mm "
                         f"= {data['workpiece']['height_mm']}")
    if data["mesh"]["fine_depth_mm"] < d:
        raise SceneError(f"[mesh] fine_depth_mm = {data['mesh']['fine_depth_mm']} must be >= "
                         f"[cut] depth_mm = {d} (the cut layer must be finely meshed)")
    if data["mesh"]["fine_depth_mm"] > data["workpiece"]["height_mm"]:
        raise SceneError("[mesh] fine_depth_mm must be <= [workpiece] height_mm")
    if data["mesh"]["spacing_coarse_mm"] < data["mesh"]["spacing_fine_mm"]:
        raise SceneError("[mesh] spacing_coarse_mm must be >= spacing_fine_mm")
    if data["mesh"]["h_min_mm"] >= data["mesh"]["spacing_fine_mm"]:
        raise SceneError(f"[mesh] h_min_mm = {data['mesh']['h_min_mm']} must be < spacing_fine_mm "
                         f"= {data['mesh']['spacing_fine_mm']}")
    if data["cut"]["travel_mm"] >= data["workpiece"]["length_mm"]:
        raise SceneError("[cut] travel_mm must be smaller than [workpiece] length_mm")
    _check_name(data)
    if scheme is not None:
        data["scheme"]["name"] = _check_value("scheme", "name", SCHEMA["scheme"]["name"], scheme)
    scene = Scene(data=data, source=text)
    try:
        scene.material()
    except ValueError as err:
        raise SceneError(f"[material] {err}") from None
    # the rules on what a scene means (results within the travel, strength, reach) live with the
    # other checks made before a run; imported here as preflight imports this module
    check_meaning(scene)
    return scene


_SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


def _check_name(data: dict) -> None:
    """The scene name becomes a folder under ``runs/``: no separators, no leading dot."""
    name = data["scene"]["name"]
    if not _SAFE_NAME.fullmatch(name):
        raise SceneError(f"[scene] name = {name!r} is not allowed: must be 1-64 letters, digits, "
                         f"'_', '-' or '.', starting with a letter or digit (it names the run folder)")


def load_scene(path: str | Path, scheme: str | None = None) -> Scene:
    """Read and validate a scene file (UTF-8 TOML text), for ``scheme`` if given (:func:`parse_scene`)."""
    path = Path(path)
    if path.is_dir():
        raise SceneError(f"scene file {path} is a directory, not a TOML file")
    if not path.is_file():
        raise SceneError(f"scene file not found: {path}")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise SceneError(f"scene file {path} is not UTF-8 text (byte {err.object[err.start]:#04x} at "
                         f"offset {err.start}): a scene is a TOML text file") from None
    if "\x00" in text:
        raise SceneError(f"scene file {path} holds NUL bytes: a scene is a TOML text file")
    return parse_scene(text, scheme)


def demo_scene_path() -> Path:
    """Path of the shipped demo scene (a coarse cut that runs in about a minute)."""
    return Path(str(resources.files("pfem_skfem") / "scenes" / "demo.toml"))
