"""Checks of a scene before any work: what it means, what it costs, whether it fits in memory.

:func:`~.scene_meaning.check_meaning` (what a scene means, called by
:func:`~pfem_skfem.cutting.scene.loader.parse_scene`) is re-exported here. :func:`estimate`
predicts the particles, steps, wall time and memory of a run, and :func:`preflight` refuses a run
that would not fit in memory or, explicit, would take longer than a limit.

The cost is the run model of :mod:`~.run_model`, the one ``pfem-skfem plan`` uses, at its
nominal costs per particle instead of a measured calibration: the same steps (explicit: the
stable step of the refined cut, not of the initial mesh, which is 2-4x longer), the same particle
growth and cost per step and per remesh; ``plan`` measures what the nominal costs assume. The
memory model, ``BYTES_PER_PARTICLE`` above a ``BASE_BYTES`` = 300 MB of libraries, is the measured
peak above the libraries of a few steps: implicit 32 kB per particle (0.30 and 1.02 GB on 9 480
and 37 804 particles; the sparse factorization dominates), explicit 12 kB (0.42 GB on 37 804),
taken at the particles the run model predicts at the end of the travel (the cut refines the chip
to h_min, the peak is at the end).
Units: mm, s, bytes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .run_model import nominal_calibration, particles_at, predict
from ..scene import Scene, SceneError
from ..scene import check_formulation, check_meaning, scene_warnings  # noqa: F401  (re-exported)

__all__ = ["check_meaning", "scene_warnings", "estimate", "preflight", "Estimate", "TooLong",
           "OutOfMemory", "BYTES_PER_PARTICLE", "BASE_BYTES"]

BYTES_PER_PARTICLE = {"implicit": 32e3, "explicit": 12e3}
BASE_BYTES = 300e6


class TooLong(SceneError):
    """A run is estimated above the allowed wall time (``--max-hours``)."""


class OutOfMemory(MemoryError):
    """A run is estimated to need more memory than is available."""


@dataclass(frozen=True)
class Estimate:
    """Predicted size and cost of a run (see the module docstring for the model)."""

    scheme: str
    particles: int           #: particles of the initial cloud
    steps: int               #: time steps to the travel
    dt_s: float              #: time step (s): stable step of the refined cut, or 1/(steps_per_mm V)
    wall_s: float            #: predicted wall time on a free core, = CPU time (s)
    memory_bytes: float      #: predicted peak memory (bytes)
    available_bytes: float | None  #: memory available now (bytes), None if unknown
    particles_end: float = 0.0     #: particles predicted at the end of the travel

    def describe(self) -> str:
        """Two lines for ``pfem-skfem check``."""
        avail = ("unknown" if self.available_bytes is None
                 else f"{self.available_bytes / 1e9:.1f} GB available")
        return (f"estimate ({self.scheme}): {self.particles} particles ({self.particles_end:.0f} at "
                f"the end), {self.steps} steps of {self.dt_s:.3g} s, wall time about "
                f"{format_duration(self.wall_s)} (nominal costs; `pfem-skfem plan` measures them)\n"
                f"memory: about {self.memory_bytes / 1e9:.2f} GB ({avail})")


def format_duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def particle_count(scene: Scene) -> int:
    """Particles of the initial graded cloud, counted row by row as
    :func:`~pfem_skfem.pfem.clouds.graded_workpiece` lays them (without building it)."""
    w, m = scene.workpiece, scene.mesh
    L, H, fd, sf, sc = w.length_mm, w.height_mm, m.fine_depth_mm, m.spacing_fine_mm, m.spacing_coarse_mm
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
    ``[scheme] name``): the run model of :mod:`~.run_model` on a nominal calibration (module
    docstring). The explicit step is the stable step of the refined cut, capped by that of the
    initial mesh (:func:`~pfem_skfem.integrators.stable_time_step` with the scene's cfl, rule and
    mass scaling). Raises :class:`OutOfMemory` before building a cloud that would not fit."""
    scheme = scheme or scene.scheme.name
    n = particle_count(scene)
    n_end = round(particles_at(scene, n, scene.cut.travel_mm))
    per = BYTES_PER_PARTICLE[scheme]
    memory = BASE_BYTES + per * n_end
    avail = available_memory()
    if avail is not None and memory > avail:
        raise OutOfMemory(f"the workpiece needs about {memory / 1e9:.1f} GB ({n_end} particles at the end "
                          f"of the cut × {per / 1e3:.0f} kB, {scheme}) but {avail / 1e9:.1f} GB are "
                          f"available: make [workpiece] length_mm/height_mm or [cut] travel_mm smaller, "
                          f"or [mesh] spacing_*_mm or h_min_mm larger")
    if scheme == "explicit":
        from ...fem import Problem
        from ...integrators import stable_time_step
        from ..run import initial_cloud

        state, tri, _ = initial_cloud(scene)
        n = state.x.shape[0]
        problem = Problem(tri, scene.material(), formulation=scene.scheme.formulation,
                          thermal=scene.physics.thermal, rate_dependent=scene.physics.rate_dependent)
        ex = scene.explicit
        f = ex.mass_scaling
        if ex.mass_scaling_target_step > 1.0:
            from ...integrators.mass_scaling import target_step_factors
            f = f * target_step_factors(problem, state.x, ex.mass_scaling_target_step, ex.cfl)
        dt = stable_time_step(problem, state.x, cfl=ex.cfl, rule=ex.time_step_rule, mass_scaling=f).used
    else:
        dt = scene.derived.implicit_dt
    pred = predict(scene, nominal_calibration(scheme, n, dt))
    return Estimate(scheme, n, pred.steps, pred.dt_s, pred.cpu_s, memory, avail, pred.particles_end)


def preflight(scene: Scene, scheme: str | None = None, *, max_hours: float = 24.0,
              force: bool = False) -> Estimate:
    """The :func:`estimate` of a run, after refusing one that cannot be run here: raises
    :class:`OutOfMemory`, or :class:`TooLong` for a run estimated above ``max_hours`` (unless
    ``force``): an explicit one is pointed to the implicit scheme, an implicit one to fewer
    steps per mm or a coarser mesh."""
    check_formulation(scene, scheme or scene.scheme.name)
    est = estimate(scene, scheme)
    if est.wall_s > 3600.0 * max_hours and not force:
        head = (f"the {est.scheme} run is estimated at {format_duration(est.wall_s)} ({est.steps} "
                f"steps of {est.dt_s:.3g} s), above --max-hours {max_hours:g}")
        if est.scheme == "explicit":
            implicit = estimate(scene, "implicit")
            raise TooLong(f"{head}: use --scheme implicit (about {format_duration(implicit.wall_s)}), "
                          f"or --force to run it anyway")
        raise TooLong(f"{head}: lower [implicit] steps_per_mm = {scene.implicit.steps_per_mm:g}, "
                      f"make [mesh] spacing_*_mm or h_min_mm larger or [cut] travel_mm shorter, "
                      f"or --force to run it anyway")
    return est
