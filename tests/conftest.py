"""What several test files share: the loader of validation scripts, a distorted mesh, a coarse cut.

* :func:`validation_script` imports a script of ``validation/<group>/`` by its name (the folder is
  not a package), as a test needs it to run the script's quick mode or to check its page;
* :func:`distorted_points` and :func:`smooth_deformation` build the distorted rectangle and the
  finite, non-affine deformation on which a compiled kernel is compared with its form or its numpy
  oracle (``test_assembly``, ``test_kinematics``, ``test_explicit_fastpath``); the fixture
  :func:`distorted_deformation` is the pair both of the first two use;
* :func:`coarse_scene` is the demo scene coarsened to a few hundred particles, the tiny cut of
  ``test_resume``, ``test_run_lifecycle`` and ``test_implicit_speed``.

The plain functions are imported where a module needs them at import time or in a child process
(``from conftest import validation_script``: pytest puts ``tests/`` on ``sys.path`` to import this
file); the fixtures are for test functions.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
VALIDATION = ROOT / "validation"
#: folders of validation/ that hold data, not scripts
_NOT_SCRIPTS = ("scenes", "studies", "results")


# ------------------------------------------------------------------------------ validation scripts
def validation_scripts() -> dict[str, Path]:
    """Every script of ``validation/`` by module name: ``{"reduced_cut": validation/paper/reduced_cut.py,
    ...}`` (the shared ``common.py`` and ``readme_status.py`` at the top level included)."""
    out = {}
    for path in sorted(VALIDATION.rglob("*.py")):
        rel = path.relative_to(VALIDATION)
        if rel.parts[0] in _NOT_SCRIPTS or "__pycache__" in rel.parts:
            continue
        if path.stem in out:
            raise RuntimeError(f"two validation scripts named {path.stem}: {out[path.stem]}, {path}")
        out[path.stem] = path
    return out


def validation_script(name: str):
    """The module ``validation/<group>/<name>.py``, freshly executed.

    It is registered in ``sys.modules`` under its name before it runs (its dataclasses look their
    module up there); ``validation/`` (for ``common.py``) and the script's folder are put on
    ``sys.path``, as running the script puts them."""
    path = validation_scripts()[name]
    for folder in (path.parent, VALIDATION):
        if str(folder) not in sys.path:
            sys.path.insert(0, str(folder))
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


# ---------------------------------------------------------------------------------- distorted mesh
def grid_mesh(xs, ys):
    """Delaunay triangles of the tensor grid ``xs`` × ``ys`` (mm), counter-clockwise: (points, triangles)."""
    from scipy.spatial import Delaunay

    X, Y = np.meshgrid(xs, ys)
    pts = np.stack([X.ravel(), Y.ravel()], 1)
    tri = Delaunay(pts).simplices
    a = pts[tri]
    d = (a[:, 1, 0] - a[:, 0, 0]) * (a[:, 2, 1] - a[:, 0, 1]) - (a[:, 2, 0] - a[:, 0, 0]) * (a[:, 1, 1] - a[:, 0, 1])
    tri[d < 0] = tri[d < 0][:, [0, 2, 1]]
    return pts, np.ascontiguousarray(tri)


def distorted_points(nx: int = 8, ny: int = 5, amplitude: float = 0.06, seed: int = 3):
    """(points (n, 2), triangles (m, 3)) of the 2 × 1 rectangle, ``nx`` × ``ny`` cells with
    alternating diagonals, interior nodes moved at random by up to ``amplitude`` (mm)."""
    from pfem_skfem.pfem import clouds

    p, t = clouds.rectangle(2.0, 1.0, nx, ny, diagonal="alternate")
    return clouds.distort(p, amplitude, seed=seed), t


def smooth_deformation(X: np.ndarray) -> np.ndarray:
    """Current positions x(X) of a finite, non-affine deformation of the reference ``X`` (mm)."""
    return X + np.column_stack([0.1 * X[:, 1] ** 2 + 0.05 * X[:, 0], -0.08 * X[:, 0] * X[:, 1]])


@pytest.fixture(scope="module")
def distorted_deformation():
    """(X, x, t): the default :func:`distorted_points` and its :func:`smooth_deformation`."""
    X, t = distorted_points()
    return X, smooth_deformation(X), t


# ------------------------------------------------------------------------------------- coarse cut
#: tool travel of the coarse cut (mm)
TRAVEL = 0.02


def coarse_scene(scheme, travel=TRAVEL, **sections):
    """The demo scene coarsened to ~300 particles, the tool touching from the start."""
    from pfem_skfem.cutting import demo_scene_path, load_scene

    edits = {"scheme": {"name": scheme}, "cut": {"travel_mm": travel, "start_gap_mm": 0.0},
             "mesh": {"spacing_fine_mm": 0.05, "spacing_coarse_mm": 0.2, "h_min_mm": 0.012},
             "output": {"plots": False, "checkpoint_every_mm": 0.004, "frame_every_mm": 0.005,
                        "steady_window_mm": None}}
    for section, values in sections.items():
        edits[section] = {**edits.get(section, {}), **values}
    return load_scene(demo_scene_path()).replace(**edits)


def interrupted_run(folder, scene, until_mm: float = 0.005):
    """``folder`` holding ``scene``'s run stopped at ``until_mm`` of travel, as a killed run leaves
    it: its checkpoints (the start's and the regular ones before ``until_mm``), rows and frames
    past the last one, no summary."""
    from pfem_skfem.cutting import CuttingRun

    run = CuttingRun(scene, folder, progress=False)
    run._frame()
    run._checkpoint()
    while run.travel < until_mm:
        run.step()
    run.close()
    return folder
