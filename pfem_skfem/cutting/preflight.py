"""Checks of a scene before any work: what it means, what it costs, whether it fits in memory.

:func:`~.scene_meaning.check_meaning` (what a scene means, called by
:func:`~pfem_skfem.cutting.scene.parse_scene`) is re-exported here. :func:`estimate`
predicts the particles, steps, wall time and memory of a run, and :func:`preflight` refuses a run
that would not fit in memory or, explicit, would take longer than a limit.

The cost model is calibrated on this project's demo scene (373 particles at the start, one thread,
on a 2-core machine shared with other jobs), per particle of the initial cloud and per estimated
step: ``EXPLICIT_S_PER_PARTICLE_STEP`` = 25 µs (0.01 mm of the explicit demo took 3.4 s; the stable
step of its initial mesh, 2.76e-9 s, predicts 363 steps, the mesh refined in the chip and it took
576) and ``IMPLICIT_S_PER_PARTICLE_STEP`` = 0.47 ms (50 implicit steps of 0.02 mm in 8.7 s, about 5
Newton iterations each). The memory
model, ``BYTES_PER_PARTICLE`` above a ``BASE_BYTES`` = 300 MB of libraries, is the measured peak
above the libraries of a few steps: implicit 32 kB per particle (0.30 and 1.02 GB on 9 480 and
37 804 particles; the sparse factorization dominates), explicit 12 kB (0.42 GB on 37 804).
Units: mm, s, bytes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from .scene import Scene, SceneError
from .scene_meaning import check_formulation, check_meaning, scene_warnings  # noqa: F401  (re-exported)

__all__ = ["check_meaning", "scene_warnings", "estimate", "preflight", "Estimate", "TooLong",
           "OutOfMemory", "EXPLICIT_S_PER_PARTICLE_STEP", "IMPLICIT_S_PER_PARTICLE_STEP",
           "BYTES_PER_PARTICLE", "BASE_BYTES"]

EXPLICIT_S_PER_PARTICLE_STEP = 25e-6
IMPLICIT_S_PER_PARTICLE_STEP = 0.47e-3
BYTES_PER_PARTICLE = {"implicit": 32e3, "explicit": 12e3}
BASE_BYTES = 300e6


class TooLong(SceneError):
    """An explicit run is estimated above the allowed wall time (``--max-hours``)."""


class OutOfMemory(MemoryError):
    """A run is estimated to need more memory than is available."""


@dataclass(frozen=True)
class Estimate:
    """Predicted size and cost of a run (see the module docstring for the model)."""

    scheme: str
    particles: int           #: particles of the initial cloud
    steps: int               #: time steps to the travel
    dt_s: float              #: time step (s): stable step of the initial mesh, or 1/(steps_per_mm V)
    wall_s: float            #: predicted wall time (s)
    memory_bytes: float      #: predicted peak memory (bytes)
    available_bytes: float | None  #: memory available now (bytes), None if unknown

    def describe(self) -> str:
        """Two lines for ``pfem-skfem check``."""
        avail = ("unknown" if self.available_bytes is None
                 else f"{self.available_bytes / 1e9:.1f} GB available")
        return (f"estimate ({self.scheme}): {self.particles} particles, {self.steps} steps of "
                f"{self.dt_s:.3g} s, wall time about {_duration(self.wall_s)}\n"
                f"memory: about {self.memory_bytes / 1e9:.2f} GB ({avail})")


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def particle_count(scene: Scene) -> int:
    """Particles of the initial graded cloud, counted row by row as
    :func:`~pfem_skfem.pfem.clouds.graded_workpiece` lays them (without building it)."""
    w, m = scene.data["workpiece"], scene.data["mesh"]
    L, H, fd, sf, sc = (w["length_mm"], w["height_mm"], m["fine_depth_mm"], m["spacing_fine_mm"],
                        m["spacing_coarse_mm"])
    n_fine = max(1, round(fd / sf))
    total = (n_fine + 1) * (max(1, round(L / sf)) + 1)
    y, s = H - fd, fd / n_fine
    while y > 1e-12:
        s = min(s * 1.3, sc)
        y = 0.0 if y - s < 0.5 * s else y - s
        total += max(1, round(L / s)) + 1
    return int(total)


def available_memory() -> float | None:
    """``MemAvailable`` of /proc/meminfo in bytes (Linux), None elsewhere."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    return None


def estimate(scene: Scene, scheme: str | None = None) -> Estimate:
    """Particles, steps, wall time and memory of a run of ``scene`` (``scheme`` overrides
    ``[scheme] name``). The explicit step is the stable step of the initial mesh
    (:func:`~pfem_skfem.integrators.stable_time_step` with the scene's cfl, rule and mass
    scaling); the mesh refines in the chip towards h_min, so the real step is smaller (0.63× on
    the demo); the calibrated cost per step absorbs that.
    Raises :class:`OutOfMemory` before building a cloud that would not fit."""
    sc = scene.data
    scheme = scheme or sc["scheme"]["name"]
    n = particle_count(scene)
    per = BYTES_PER_PARTICLE[scheme]
    memory = BASE_BYTES + per * n
    avail = available_memory()
    if avail is not None and memory > avail:
        raise OutOfMemory(f"the workpiece needs about {memory / 1e9:.1f} GB ({n} particles × "
                          f"{per / 1e3:.0f} kB, {scheme}) but {avail / 1e9:.1f} GB are available: "
                          f"make [workpiece] length_mm/height_mm smaller or [mesh] spacing_*_mm larger")
    travel_time = sc["cut"]["travel_mm"] / scene.speed
    if scheme == "explicit":
        from ..fem import Problem
        from ..integrators import stable_time_step
        from .setup import initial_cloud

        state, tri, _ = initial_cloud(scene)
        n = state.x.shape[0]
        problem = Problem(tri, scene.material(), formulation=sc["scheme"]["formulation"],
                          thermal=sc["physics"]["thermal"], rate_dependent=sc["physics"]["rate_dependent"])
        dt = stable_time_step(problem, state.x, cfl=sc["explicit"]["cfl"],
                              rule=sc["explicit"]["time_step_rule"],
                              mass_scaling=sc["explicit"]["mass_scaling"]).used
        cost = EXPLICIT_S_PER_PARTICLE_STEP
    else:
        dt = 1.0 / (sc["implicit"]["steps_per_mm"] * scene.speed)
        cost = IMPLICIT_S_PER_PARTICLE_STEP
    steps = max(1, math.ceil(travel_time / dt * (1 - 1e-12)))
    return Estimate(scheme, n, steps, dt, steps * n * cost, memory, avail)


def preflight(scene: Scene, scheme: str | None = None, *, max_hours: float = 24.0,
              force: bool = False) -> Estimate:
    """The :func:`estimate` of a run, after refusing one that cannot be run here: raises
    :class:`OutOfMemory`, or :class:`TooLong` for an explicit run estimated above ``max_hours``
    (unless ``force``), suggesting the implicit scheme."""
    check_formulation(scene.data, scheme or scene.data["scheme"]["name"])
    est = estimate(scene, scheme)
    if est.scheme == "explicit" and est.wall_s > 3600.0 * max_hours and not force:
        implicit = estimate(scene, "implicit")
        raise TooLong(f"the explicit run is estimated at {_duration(est.wall_s)} ({est.steps} steps "
                      f"of {est.dt_s:.3g} s), above --max-hours {max_hours:g}: use --scheme implicit "
                      f"(about {_duration(implicit.wall_s)}), or --force to run it anyway")
    return est
