"""The cost of a whole cut from the cost of its first steps: the run model of ``plan`` and ``check``.

A run is predicted from a :class:`Calibration`, what one scheme pays per step and per remesh on
the scene's initial cloud. :func:`~.recommend.calibrate` measures it by running a few seconds of the
scene (``pfem-skfem plan``); :func:`nominal_calibration` takes it from the per-particle costs
below without running anything (``pfem-skfem check`` and the ``run`` preflight, a study's
``--dry-run``). Both go through the same :func:`predict`. The model and where
its constants come from:

* **Steps.** Implicit: ``steps_per_mm`` × travel. Explicit: travel / (V dt) with the stable step of
  the refined cut, dt = K_DT · cfl · h_min / c · √f (c = √(E/ρ), f the mass scaling): the mesh
  refines to h_min at the tool tip within the first remeshes, so the step of the initial mesh
  (the calibration's) lasts only a few micrometres of travel. K_DT = 0.69: the measured mean step
  of seven explicit cuts gives 0.635–0.737 (the paper's mesh at 10, 13 and 20 m/s over 1 mm;
  the reduced mesh at 10 m/s; the 27 m/s mesh study at h_min 0.008 / 0.00566 / 0.004 mm).
* **Particles.** The cut refines the chip and the shear zones to h_min: N(s) = N₀ + A d/h_min²
  (B + s) after s mm of travel, d the depth of cut; the mean over a travel T is
  N₀ + A d/h_min² (B + T/2). A = 0.60, B = 0.25 mm: the paper's mesh ends 1 mm at 10 m/s with
  5,320 particles and 0.5 mm at 27 m/s with 3,627, from 810.
* **Cost per step** at N particles, from the calibration's cost c₀ at N₀: explicit c₀ N/N₀ (every
  pass is linear in the mesh); implicit c₀ (N/N₀)^P_I, P_I = 1.15 (the sparse factorization grows
  faster than the mesh; the paper-mesh 10 m/s implicit run, 295 ms per step at a mean of ~3,600
  particles against 53 ms at 810).
* **Remeshing** is a cost per remesh, not per step: every ``remesh.every_mm`` of travel, whatever
  the step; the run pays travel / every_mm of them, each scaled with N like a step.
* **Nominal costs** (:data:`NOMINAL_S_PER_PARTICLE_STEP`, :data:`NOMINAL_S_PER_PARTICLE_REMESH`):
  the calibration segments of ``pfem-skfem plan`` on the demo scene and on the paper's 1 and 10
  m/s scenes, per particle of the initial cloud, on this project's 2-core machine with another
  job on the second core (``python benchmarks/nominal_cost.py`` prints them from the current
  code): explicit 0.36–0.71 µs per particle-step (the demo's 406 particles the dearest: a step
  has a fixed part), implicit 28–37 µs, a remesh 0.034–0.047 ms per particle. The nominal values
  are those of the paper's 10 m/s scene, the typical scene; on another machine ``plan`` measures.

The constants were fitted on the runs named above, so a check of the model must use others:
``validation/verification/plan_check.py`` compares the prediction with the measured CPU time of every finished
case of the committed study tables, and says which were used to fit. The prediction is CPU time of
one single-threaded process; wall time equals it on a free core and grows with the load.
Units: mm, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Calibration", "Prediction", "predict", "nominal_calibration", "particles_at", "K_DT", "A_GROWTH",
           "B_GROWTH", "P_IMPLICIT", "NOMINAL_S_PER_PARTICLE_STEP", "NOMINAL_S_PER_PARTICLE_REMESH"]

K_DT = 0.69
A_GROWTH = 0.60
B_GROWTH = 0.25     # mm
P_IMPLICIT = 1.15
#: CPU time of one step per particle of the initial cloud, one thread (s; module docstring)
NOMINAL_S_PER_PARTICLE_STEP = {"explicit": 0.46e-6, "implicit": 37e-6}
#: CPU time of one remesh, with its mesh objects, per particle of the initial cloud (s)
NOMINAL_S_PER_PARTICLE_REMESH = 0.034e-3


@dataclass(frozen=True)
class Calibration:
    """What one scheme pays on the scene's initial cloud: measured by a short segment
    (:func:`~.recommend.calibrate`) or nominal (:func:`nominal_calibration`, ``steps`` = 0)."""

    scheme: str
    steps: int
    particles: int          #: particles of the segment's mesh
    cpu_s_per_step: float   #: CPU time per step, remeshing excluded: median of three chunks (s)
    dt_s: float             #: mean time step of the segment (s)
    cpu_s: float            #: CPU time of the whole segment, the warm-up step included (s)
    cpu_s_per_remesh: float = 0.0  #: CPU time of one remesh with its mesh objects: median (s)
    remeshes: int = 0       #: remeshes timed (those of the segment and one at its end)
    #: wall over CPU time of the timed segment: above 1 for the machine's load and the run's
    #: waits, below 1 for threads on free cores (1 for a nominal calibration)
    wall_per_cpu: float = 1.0


@dataclass(frozen=True)
class Prediction:
    """The whole run of one scheme, predicted."""

    scheme: str
    steps: int
    dt_s: float
    particles_mean: float
    particles_end: float
    cpu_s_per_step: float   #: at the mean particle count
    cpu_s: float            #: the whole run, one single-threaded process
    remeshes: int = 0       #: remeshes of the run (travel / every_mm)
    cpu_s_remeshing: float = 0.0   #: their share of cpu_s
    wall_s: float = 0.0     #: the whole run's wall time: cpu_s at the calibration's wall/CPU


def particles_at(scene, n0: float, travel_mm: float) -> float:
    """Particles of the cut after ``travel_mm`` of travel from ``n0`` at the start, N₀ + A d/h_min²
    (B + s) (module docstring)."""
    h = scene.derived.h_min
    return n0 + A_GROWTH * scene.cut.depth_mm / (h * h) * (B_GROWTH + travel_mm)


def predict(scene, cal: Calibration) -> Prediction:
    """The whole run of ``cal.scheme`` on ``scene`` from its calibration (module docstring)."""
    mat = scene.material()
    h, T = scene.derived.h_min, scene.cut.travel_mm
    if cal.scheme == "explicit":
        c = math.sqrt(mat.E / mat.density)                        # mm/s
        f = scene.explicit.mass_scaling
        # variable mass scaling lifts the h_min-limited step by up to k (integrators/mass_scaling.py)
        k = scene.explicit.mass_scaling_target_step
        dt = min(cal.dt_s, K_DT * scene.explicit.cfl * h / c * math.sqrt(f) * k)
        steps = math.ceil(T / (scene.derived.speed * dt) * (1 - 1e-12))
    else:
        steps = math.ceil(scene.implicit.steps_per_mm * T * (1 - 1e-12))
        dt = scene.derived.implicit_dt
    steps = max(1, steps)
    n_mean = particles_at(scene, cal.particles, 0.5 * T)   # N is linear in the travel
    n_end = particles_at(scene, cal.particles, T)
    power = 1.0 if cal.scheme == "explicit" else P_IMPLICIT
    scale = (n_mean / cal.particles) ** power
    per_step = cal.cpu_s_per_step * scale
    remeshes = math.ceil(T / scene.remesh.every_mm * (1 - 1e-12))
    remeshing = remeshes * cal.cpu_s_per_remesh * scale
    cpu = steps * per_step + remeshing
    return Prediction(cal.scheme, int(steps), dt, n_mean, n_end, per_step, cpu, remeshes, remeshing,
                      cpu * cal.wall_per_cpu)


def nominal_calibration(scheme: str, particles: int, dt_s: float) -> Calibration:
    """A calibration without a run: ``particles`` of the initial cloud at the nominal costs per
    particle, and the time step ``dt_s`` of the initial mesh (explicit: its stable step; implicit:
    1 / (steps_per_mm V)). ``steps`` and ``cpu_s`` are 0: nothing was run."""
    n = int(particles)
    return Calibration(scheme, 0, n, NOMINAL_S_PER_PARTICLE_STEP[scheme] * n, float(dt_s), 0.0,
                       NOMINAL_S_PER_PARTICLE_REMESH * n, 0)
