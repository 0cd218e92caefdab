"""The orthogonal-cutting program: scene schema, the run loop, its set-up, state I/O and metrics.

* :mod:`.scene` — the scene schema and loader (TOML, validated, errors that name the key);
  :mod:`.scene_meaning` — what a scene means; :mod:`.preflight` — cost and memory before a run;
* :mod:`.setup` — what a run builds from its scene: first cloud, tool contact, remeshing options,
  and per mesh the problem, boundary conditions and integrator;
* :mod:`.fields` — the field schema of a state (element and nodal fields), packed to and from dicts;
* :mod:`.remeshing` — one remesh of the run's state through the PFEM pipeline;
* :mod:`.checkpoint` — the driver's counters and the resumable ``checkpoint.npz``;
* :mod:`.metrics` — steady forces, chip, maxima and the run summary;
* :mod:`.run` — :class:`CuttingRun`, the loop of steps, remeshing, output and checkpoints;
* :mod:`.replot` — the plots of a saved run redrawn from its files;
* :mod:`.study_file`, :mod:`.study_case`, :mod:`.study_runner`, :mod:`.study_table` — a study of
  cases on dask.distributed;
* :mod:`.cli` — the ``pfem-skfem`` command.
"""

from .run import CuttingRun, RunFailure, RunFolderError
from .launch import resume_run, run_scene
from .scene import Scene, SceneError, demo_scene_path, load_scene, parse_scene

from .scene import SCHEMA
from .chip import chip_thickness
from .cli import main

__all__ = [
    "chip_thickness", "CuttingRun", "demo_scene_path", "load_scene", "main", "parse_scene",
    "resume_run", "run_scene", "RunFailure", "RunFolderError", "Scene", "SceneError", "SCHEMA"
]
