"""The guard of a mass-scaled run: the chip's kinetic energy against the workpiece's internal energy.

Mass scaling (``[explicit] mass_scaling = f``) multiplies the inertia of every particle by f so
that the explicit step grows by √f; the paper (Sect. 7.1) did not use it because "it can change
the results completely due to the significant increase in the chip inertia". The measure of that
inertia judged here is

    r = KE_chip / E_int,   KE_chip = ½ Σ_chip m_f |v|²,   E_int = W_tool − KE

with m_f the explicit integrator's lumped mass per vertex, f ρ dV₀/3 (scaled: the artificial inertia is what is
judged), the chip the particles of :func:`~.chip.chip_particles`, W_tool the tool's work so
far and KE the kinetic energy of the whole workpiece, so that E_int is the internal energy
(elastic and plastic work; with friction, frictional heat too) by the energy balance that the
explicit scheme checks. Chip material moves with the tool (V) and up its rake face at
v_c = V d/t_c, so in a steady cut r tends to f ρ d (V² + v_c²) / (2 F_c): the chip's kinetic
energy flux over the tool's power (d the depth of cut, t_c the chip thickness, F_c the cutting
force per mm of thickness). The measured peak is 1.3–2.3× that estimate (start-up, vibration);
r grows as f V², and so does the share of the forces spent on the chip's momentum.

:func:`check` runs wherever the driver tracks the field maxima (every remesh, frame and the final
state). It records the peak of r in the run's counters (``summary.json``: ``inertia``,
:func:`~.metrics.inertia`) for every run, unscaled and implicit ones too (f = 1: the physical
chip inertia, for comparison), and with f > 1 stops the run with a
:class:`~pfem_skfem.integrators.NumericalFailure` of kind ``"inertia"`` when r exceeds
``[explicit] mass_scaling_kinetic_limit`` (default 0.01: on the reduced cut at 1 and 5 m/s no
run with r ≤ 0.011 changed the forces or the chip beyond noise, r = 0.03 moved F_f by 6.8 %;
validation/results/mass_scaling.md). A stop, not a warning: such a run's forces are the
artificial inertia's, a null result.

Variable mass scaling (``[explicit] mass_scaling_target_step = k``, :mod:`pfem_skfem.integrators.mass_scaling`)
adds mass where the elements are below the target: the tip's refinement, where the chip turns
and the forces form, and on a mesh uniform in the cut layer the cut layer itself. The chip's
kinetic energy sees the part that moves with the chip; a second measure judges what the added
mass takes from the tool force, its mean inertial force against it,

    q = |Σ_i Δm_i (v_i − v_i⁰)| / (t − t⁰) / |F|,   Δm_i = m_i − ρ dV₀/3,

over the life of the current mesh (t⁰, v⁰ its start): with central differences Σ_n Δm a_n Δt is
exactly Δm (v − v⁰), so this is the time average of the force that accelerates the mass the
physics does not have, Σ Δm a — whose value at one step is dominated by the tip's oscillation and
the contact corrections, zero-mean noise that does not reach the mean tool force F = (F_c, F_f).
:func:`check` records its peak and stops the run (kind ``"inertia"``) when q exceeds
``[explicit] mass_scaling_force_limit`` (default 0.01), from the travel of one depth of cut on
(before it, the tool force is still building up from zero and q has no meaning).

Units: mJ (= N·mm) per mm of thickness, mm, t/mm³, N/mm.
"""

from __future__ import annotations

import numpy as np

from ...fem import State, lumped_mass
from ...integrators import NumericalFailure
from .chip import chip_particles

__all__ = ["chip_kinetic_ratio", "check"]


def chip_kinetic_ratio(run, s: State) -> tuple[float, float, float]:
    """(r, KE_chip, E_int) of state ``s`` on the run's current mesh (module docstring), in
    (1, mJ, mJ); r = 0 without a chip, ∞ for a chip that moves while E_int ≤ 0."""
    sc = run.scene
    n = s.x.shape[0]
    # the explicit scheme's inertia is its integrator's lumped mass (scaled, uniformly or per
    # element); the implicit scheme's is the physical one
    m = (run.integrator.mass if run.scheme == "explicit" else
         lumped_mass(run.problem.reference_volumes(s), run.triangles, run.material.density, n))
    ke_node = 0.5 * m * np.einsum("ij,ij->i", s.v, s.v)
    chip = chip_particles(s.x, run.x0, sc.workpiece.height_mm, sc.cut.depth_mm)
    ke_chip = float(ke_node[chip].sum())
    e_int = run.c.tool_work_mJ - float(ke_node.sum())
    if ke_chip == 0.0:
        return 0.0, 0.0, e_int
    return (ke_chip / e_int if e_int > 0.0 else float("inf")), ke_chip, e_int


def check(run, s: State) -> float:
    """Record r of ``s`` in ``run.c`` (peak, and where); stop a mass-scaled run above its limit.

    Raises
    ------
    NumericalFailure
        kind ``"inertia"``, with ``s`` as the last good state, when ``[explicit] mass_scaling``
        > 1 and r > ``[explicit] mass_scaling_kinetic_limit``.
    """
    r, ke_chip, e_int = chip_kinetic_ratio(run, s)
    c, travel = run.c, run.V * s.t
    if r > c.inertia_peak_ratio:
        c.inertia_peak_ratio, c.inertia_peak_travel_mm = r, travel
        c.inertia_peak_chip_ke_mJ, c.inertia_peak_internal_mJ = ke_chip, e_int
    ex = run.scene.explicit
    f, k, limit = ex.mass_scaling, ex.mass_scaling_target_step, ex.mass_scaling_kinetic_limit
    scaled = run.scheme == "explicit" and (f > 1.0 or k > 1.0)
    if scaled and r > limit:
        knobs = " and ".join(([f"[explicit] mass_scaling = {f:g}"] if f > 1.0 else [])
                             + ([f"mass_scaling_target_step = {k:g}"] if k > 1.0 else []))
        raise NumericalFailure(
            f"chip inertia: the chip's kinetic energy {ke_chip:.3e} mJ is {r:.3g} of the internal "
            f"energy {e_int:.3e} mJ at {travel:.4g} mm of travel, above [explicit] "
            f"mass_scaling_kinetic_limit = {limit:g} with {knobs}: the result would be the "
            f"artificial inertia's; lower the scaling", kind="inertia",
            step=s.step, time=s.t, last_good=s)
    if run.scheme == "explicit" and k > 1.0:
        q = added_inertia_ratio(run, s)
        if travel >= run.scene.cut.depth_mm:
            if q > c.added_inertia_peak_ratio:
                c.added_inertia_peak_ratio, c.added_inertia_peak_travel_mm = q, travel
            if q > ex.mass_scaling_force_limit:
                raise NumericalFailure(
                    f"added-mass inertia: the mass variable mass scaling added "
                    f"([explicit] mass_scaling_target_step = {k:g}) takes a mean inertial force "
                    f"of {q:.3g} of the tool force at {travel:.4g} mm of travel, above "
                    f"[explicit] mass_scaling_force_limit = {ex.mass_scaling_force_limit:g}: the "
                    f"forces would be the artificial mass's; lower mass_scaling_target_step",
                    kind="inertia", step=s.step, time=s.t, last_good=s)
    return r


def added_inertia_ratio(run, s: State) -> float:
    """q of state ``s`` over the life of the run's current mesh (module docstring): the mean
    inertial force of the added mass over the tool force's magnitude; 0 before the mesh has
    advanced, ∞ while the tool force is zero and the added mass is accelerated."""
    from ...contact import tool_forces

    start = getattr(run, "added_mass_start", None)
    if start is None or start[1].shape != s.v.shape or not s.t > start[0]:
        return 0.0
    t0, v0, dm = start
    f_add = np.hypot(*(dm[:, None] * (s.v - v0)).sum(axis=0)) / (s.t - t0)
    F = float(np.hypot(*tool_forces(s.contact_force)))
    if f_add == 0.0:
        return 0.0
    return float(f_add / F) if F > 0.0 else float("inf")
