"""Cook's membrane locking validation (validation/analytic/cook_membrane.py) against the issue's targets.

Reference v(48, 52) = 16.4326. Mixed P1/P1-PPP: within 3 % at n = 32 and 1 % at n = 128 (measured
-2.16 % and -0.21 %). Irreducible P1 locks: below half the reference on every mesh
(measured 4.6-4.8 for n = 8 … 32).
"""

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from conftest import validation_script

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "validation" / "analytic" / "cook_membrane.py"


cook = validation_script("cook_membrane")
REF = cook.REFERENCE


@pytest.mark.parametrize("n, tol", [(32, 0.03), (128, 0.01)])
def test_mixed_converges(n, tol):
    v = cook.tip_displacement(n, "mixed")
    assert abs(v - REF) / REF < tol, v


@pytest.mark.parametrize("n", [8, 16, 32])
def test_irreducible_locks(n):
    v = cook.tip_displacement(n, "irreducible")
    assert 0 < v < 0.5 * REF, v


def test_mesh_and_solution():
    mesh = cook.cook_mesh(8)
    x, y = mesh.p[0, mesh.t], mesh.p[1, mesh.t]
    area = 0.5 * ((x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]))
    assert np.all(area > 0)  # counter-clockwise, unsorted
    assert np.isclose(area.sum(), 48 * (44 + 16) / 2)  # trapezoid with parallel sides 44 and 16
    mesh, u, p = cook.solve(16, "mixed")
    assert np.all(u[np.isclose(mesh.p[0], 0.0)] == 0.0)  # clamped edge
    assert p.shape == (mesh.p.shape[1],) and np.all(np.isfinite(p))
    with pytest.raises(ValueError):
        cook.cook_mesh(7)


def test_cli_json():
    out = subprocess.run([sys.executable, str(SCRIPT), "--n", "8", "--formulation", "mixed",
                          "--json"], capture_output=True, text=True, check=True).stdout
    rec = json.loads(out)
    assert set(rec) == {"n", "formulation", "tip_displacement", "reference", "relative_error"}
    assert rec["n"] == 8 and rec["formulation"] == "mixed" and rec["reference"] == REF
    assert np.isclose(rec["relative_error"], (rec["tip_displacement"] - REF) / REF)
