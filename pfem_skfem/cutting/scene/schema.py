"""The scene schema: every key of a scene file with its type, unit (in its name), allowed range,
default (or :data:`REQUIRED`) and one line of documentation.

:mod:`.loader` reads and validates a scene against it; the shipped example scenes
(``validation/scenes/*.toml``, ``pfem_skfem/scenes/demo.toml``) comment every key, and
``tests/test_scene.py`` checks that they name every key of :data:`SCHEMA`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Key", "REQUIRED", "SCHEMA"]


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
        # 4 K (liquid helium) is below any machining done; under T_room the Johnson–Cook law is
        # clamped (θ* = 0: the strength at T_room), which scene_warnings says
        "temperature_K": Key(float, 293.0, 4.0, None, doc="initial temperature θ₀"),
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
        # with κ from the step (κ = scale·m/h²) the implicit F_f of the reduced cut went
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
        # the trapezoidal rule reflects the normal velocity of a node the tool stops; at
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
        # the paper's Sect. 8: a code with both schemes can go on explicitly where the implicit
        # Newton does not converge; off by default, as the answer is then partly the other scheme's
        "fallback": Key(str, "none", choices=("none", "explicit"),
                        doc="an implicit run that fails numerically: stop ('none'), or go on from its "
                            "last good state with the explicit scheme on the same mesh ('explicit')"),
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
        # at most [cut] depth_mm: at least one spacing across the depth of cut (meaning.py,
        # MIN_SPACINGS_ACROSS_DEPTH, measured in validation/results/scene_bounds.md)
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
        # Mass scaling: the inertial mass only, so the stable step grows by √f while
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
        # variable mass scaling (integrators/mass_scaling.py): the density of each element whose
        # stable step is below k times the mesh's smallest is scaled up to reach it, the others
        # untouched; the step grows by up to k. The added mass sits in the elements below the
        # target: the tip's refinement and, where the cut layer is uniform, the cut layer, where
        # the forces form: guarded by the chip's kinetic energy (above) and by the added mass's
        # inertial force against the tool force (below)
        "mass_scaling_target_step": Key(float, 1.0, 1.0, 100.0,
                                        doc="variable mass scaling: every element's stable step "
                                            "lifted to at least k times the mesh's smallest by "
                                            "scaling its density (1 = none; explicit only)"),
        "mass_scaling_force_limit": Key(float, 0.01, 0.0, 1.0, lo_open=True,
                                        doc="with mass_scaling_target_step > 1, the run stops when "
                                            "the added mass's inertial force Σ Δm |a| exceeds this "
                                            "fraction of the cutting force (checked once the tool "
                                            "has travelled one depth of cut)"),
        # multi-time-step integration (integrators/subcycling.py): elements in classes of step
        # dt*2^k, each updated at its own step; nodal_pressure or irreducible only (the mixed
        # element's pressure solve couples every node each step). Off: the single-step scheme,
        # bit for bit
        "subcycling": Key(bool, False, doc="update each element at its own class's step dt·2^k "
                                           "(formulation nodal_pressure or irreducible; explicit only)"),
    },
    "implicit": {
        # at least 1/(2 h_min): the tool moves at most 2 h_min per step (meaning.py,
        # MAX_IMPLICIT_ADVANCE_HMIN, measured in validation/results/scene_bounds.md)
        "steps_per_mm": Key(float, 2500.0, 0.0, None, lo_open=True, doc="time steps per mm of travel"),
        # a loose tolerance changes the answer: 0.5 gave F_c 156 N instead of 180 N on the demo.
        # Over 0.05 mm of the demo, 1e-2, 1e-3 and 1e-4 give F_c 187.173, 187.172, 187.171 N at
        # 3.9, 4.4 and 4.9 Newton iterations per step (13, 18, 25 s): each decade tighter costs
        # half an iteration per step; the cuts are validated at 1e-4
        "tolerance": Key(float, 1e-4, 0.0, 1e-2, lo_open=True,
                         doc="TOL of Eqs. 63–64 and 67–68"),
        # the correction half of Eqs. 63-64 alone (the residual half keeps `tolerance`). On the
        # reduced implicit cut (validation/decisions/newton_tolerance.py --quick) 1e-4, 1e-3, 1e-2 give F_c
        # within 0.0012 % and F_f within 0.001 % at 5.34, 4.82, 4.79 Newton iterations per step:
        # the default takes 1e-3, a decade inside the range where the forces do not move
        "correction_tolerance": Key(float, 1e-3, 0.0, 1e-2, lo_open=True,
                                    doc="TOL of the correction test ‖Δu‖ ≤ TOL ‖u‖ (Eqs. 63–64); the "
                                        "residual test keeps `tolerance`"),
        "reuse_factorization": Key(bool, True,
                                   doc="modified Newton where Newton converges fast: solve with the "
                                       "last factorization (1.22x per step on the paper's "
                                       "mesh, benchmarks/bench_cut.py); false = full Newton"),
        # issue 27 (validation/results/newton_iterations.md): frozen factors make the iteration
        # linear, so modified Newton took 4.95 iterations and 3.35 factorizations per step where
        # full Newton takes 3.20 and 3.20 (paper's mesh, bench_newton_linear.py); GMRES on the last
        # factorization keeps Newton's 3.20 iterations at 0.45 factorizations per step: 275.7 ->
        # 145.9 ms CPU per step with SuperLU, 152.1 -> 126.9 with PARDISO, the same forces
        "krylov": Key(bool, True,
                      doc="solve each Newton system by GMRES preconditioned by the last "
                          "factorization, factorizing only when GMRES needs more than 10 iterations "
                          "(NewtonOptions.krylov); false = direct solves (reuse_factorization)"),
        # the paper's mesh from the implicit bench checkpoint, 30 steps with 6 remeshes:
        # "zero" 6.4 Newton iterations per step, "previous" 5.3 with the increment carried over
        # each remesh (345 -> 217 ms CPU per step, the forces of the last step equal to 2e-6). The
        # reduced cut (validation/paper/reduced_cut.py, 0.4 mm): 5.52 -> 5.28 iterations, 58 -> 45 s CPU,
        # steady F_c / F_f 184.45 / 56.48 N/mm ("zero") and 185.49 / 56.62 ("previous") against
        # 185.0 / 56.6 at tolerance 1e-6: both inside the spread the tolerance itself leaves
        "predictor": Key(str, "previous", choices=("zero", "previous"),
                         doc="Newton start: zero increment (the paper's) or the last accepted "
                             "increment of the mesh scaled to the step (NewtonOptions.predictor)"),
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
