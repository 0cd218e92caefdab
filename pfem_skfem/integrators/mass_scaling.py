"""Variable mass scaling: a density factor per element that lifts the smallest elements' stable
step to a target, the others untouched (``[explicit] mass_scaling_target_step``).

The explicit step is set by the smallest elements, at the tool tip (``stable_step``): every
particle pays for the few that are small. Conventional variable mass scaling (LS-DYNA's negative
DT2MS, Abaqus's variable mass scaling) scales the density of each element whose stable step is
below a target up to the density that reaches it, ρ_e ← f_e ρ with

    f_e = max(1, (Δt_target / Δt_e)²),    Δt_target = k · min_e Δt_e,

Δt_e = C · 2/ω_e the element's own bound (its largest eigenfrequency with lumped mass, Irons), so
the element bound of the scaled mesh is k times the unscaled one and the step the scheme takes
(the global bound of :func:`.stable_step.stable_time_step` with the scaled masses) grows by up to
k. The added mass sits in the elements below the target: on a cutting mesh the tip's refinement,
where the chip forms, and wherever the mesh is as fine (a cut layer of uniform spacing: all of
it), so its inertia acts where the cutting force forms. What it costs there is the run's to watch
(``cutting/run/inertia_guard.py``: the chip's kinetic energy, and the added mass's inertial force
against the cutting force); :func:`added_mass_report` says how much was added and where.

Units: s, t/mm³, t (mass per mm of thickness).
"""

from __future__ import annotations

import numpy as np

from ..fem import Problem
from .stable_step import element_max_frequency

__all__ = ["target_step_factors", "added_mass_report"]


def target_step_factors(problem: Problem, x: np.ndarray, k: float, cfl: float = 0.8) -> np.ndarray:
    """Density factors f_e ≥ 1 (nelem,) that lift every element's stable step to at least
    k · min_e Δt_e (module docstring); all ones for k = 1.

    Parameters
    ----------
    problem : Problem
        The mesh's problem (triangles, material).
    x : ndarray, shape (nnodes, 2)
        Positions, mm.
    k : float
        Target as a multiple of the smallest element step of the mesh, ≥ 1.
    cfl : float
        The safety factor C of the element steps (the scene's ``[explicit] cfl``); it cancels in
        f_e and is kept for the step the factors are quoted against.
    """
    if not k >= 1.0:
        raise ValueError(f"mass_scaling_target_step must be >= 1, got {k}")
    mat = problem.material
    omega = element_max_frequency(x, problem.triangles, mat.lame_lambda, mat.mu, mat.density)
    dt_e = cfl * 2.0 / np.maximum(omega, np.finfo(float).tiny)
    target = k * float(dt_e.min())
    return np.maximum(1.0, (target / dt_e) ** 2)


def added_mass_report(problem: Problem, dV0: np.ndarray, factors: np.ndarray, x: np.ndarray,
                      near) -> dict:
    """How much mass the factors add and where: the added mass (t per mm) and its share of the
    body's, the scaled elements' count and largest factor, and the share of the added mass in the
    elements whose centroid satisfies ``near`` (a callable of the centroids (n, 2) → bool mask,
    e.g. within a distance of the tool tip)."""
    rho = problem.material.density
    m_e = rho * dV0
    added_e = (np.asarray(factors) - 1.0) * m_e
    total = float(added_e.sum())
    centroids = x[problem.triangles].mean(axis=1)
    mask = np.asarray(near(centroids), dtype=bool)
    return {"added_mass_t_per_mm": total, "added_fraction": total / float(m_e.sum()),
            "scaled_elements": int(np.count_nonzero(factors > 1.0)),
            "max_factor": float(np.max(factors)),
            "added_near_tool_fraction": float(added_e[mask].sum()) / total if total > 0 else 0.0}
