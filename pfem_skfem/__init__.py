"""pfem_skfem: explicit and implicit PFEM for 2D orthogonal metal cutting, on scikit-fem.

The short API a notebook needs::

    from pfem_skfem import load_scene, run_scene, AISI_4340
    summary = run_scene(load_scene("validation/scenes/aisi4340_10.toml"), "runs/a10", scheme="explicit")

Subpackages, from the bottom up (imports run downwards only): :mod:`~pfem_skfem.material`,
:mod:`~pfem_skfem.fem`, :mod:`~pfem_skfem.contact`, :mod:`~pfem_skfem.pfem`,
:mod:`~pfem_skfem.integrators`, :mod:`~pfem_skfem.io`, :mod:`~pfem_skfem.cutting`,
:mod:`~pfem_skfem.verify` (solution verification, imported on demand).

Units everywhere inside the package: mm, s, N, MPa, K, t/mm³, mJ.
See ``docs/ARCHITECTURE.md`` for the array conventions shared by all modules.
"""

__version__ = "0.1.0"

from .contact import Tool
from .cutting import CuttingRun, RunFailure, Scene, SceneError, load_scene, resume_run, run_scene
from .integrators import NumericalFailure
from .material import AISI_4340, JohnsonCook, MaterialState

__all__ = ["__version__", "load_scene", "run_scene", "resume_run", "CuttingRun", "RunFailure", "Scene",
           "SceneError", "Tool", "AISI_4340", "JohnsonCook", "MaterialState", "NumericalFailure"]
