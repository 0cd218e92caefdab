"""The orthogonal-cutting program, by concept, each a subpackage (imports run down this list):

* :mod:`.scene` — the scene: schema (keys, types, units, ranges), meaning checks, the typed scene;
* :mod:`.run` — one run: set-up, the driver, remeshing of its state, checkpoints, checks, metrics,
  the chip's measures;
* :mod:`.saved` — what is drawn from a saved run folder: plots of any frame, the animation;
* :mod:`.planning` — before a run: the run model, the preflight estimate, ``plan``;
* :mod:`pfem_skfem.cutting.study` — a study of cases on dask.distributed: file, case, runner, table;
* :mod:`.cli` — the ``pfem-skfem`` command.
"""

from .scene import SCHEMA, Scene, SceneError, demo_scene_path, load_scene, parse_scene
from .run import CuttingRun, RunFailure, RunFolderError, chip_thickness, resume_run, run_scene
from .saved import plot_run
from .cli import main

__all__ = [
    "chip_thickness", "CuttingRun", "demo_scene_path", "load_scene", "main", "parse_scene", "plot_run",
    "resume_run", "run_scene", "RunFailure", "RunFolderError", "Scene", "SceneError", "SCHEMA"
]
