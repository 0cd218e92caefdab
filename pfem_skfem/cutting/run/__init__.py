"""One run of a scene: the driver and what it builds, measures and writes.

* :mod:`.setup` — :class:`RunSetup`, what a run builds from its scene: the first cloud, the tool
  contact, the remeshing options, and per mesh the problem, supports and integrator;
* :mod:`.driver` — :class:`CuttingRun`, the loop of steps, remeshing, output and checkpoints;
* :mod:`.launch` — :func:`run_scene` and :func:`resume_run`, which start or continue one;
* :mod:`.state_fields` — the field schema of a run's state (element and nodal fields);
* :mod:`.remeshing` — one remesh of the run's state through the PFEM pipeline;
* :mod:`.folder` — the run folder: what a run writes, its marker, its lock, overwrite;
* :mod:`.checkpoint` — the driver's counters and the resumable ``checkpoint.npz``;
* :mod:`.contact_checks`, :mod:`.inertia_guard` — the checks at every remesh and frame;
* :mod:`.chip`, :mod:`.metrics` — the chip's measures; steady forces, maxima and the summary.

(What is drawn from a saved run folder is :mod:`pfem_skfem.cutting.saved`.)
"""

from .checkpoint import Counters, read_checkpoint, restore
from .folder import (RunFolderError, RunFolderLock, foreign_entries, made_by_a_run, prepare_run_folder,
                     read_failure, write_failure)
from .chip import FACE_LAYER, chip_of_checkpoint, chip_particles, chip_thickness
from .driver import CuttingRun, RunFailure, RunTerminated
from .launch import resume_run, run_scene
from .setup import RunSetup, initial_cloud, remesh_options, tool_contact

__all__ = ["chip_of_checkpoint", "chip_particles", "chip_thickness", "Counters", "CuttingRun",
           "FACE_LAYER", "initial_cloud", "prepare_run_folder", "read_checkpoint",
           "remesh_options", "restore", "resume_run", "run_scene", "RunFailure", "RunFolderError",
           "RunFolderLock", "RunTerminated", "foreign_entries", "made_by_a_run", "read_failure", "RunSetup", "tool_contact",
           "write_failure"]
