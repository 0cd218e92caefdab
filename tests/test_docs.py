"""The documentation: README promises, the physics page every docstring cites, the Sphinx site.

The site build runs the six tutorials on their quick settings (≈ 1 min on 2 cores) and is skipped
where Sphinx and its extensions are not installed (``pip install -e ".[docs]"``).
"""

import ast
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import pfem_skfem.io as pio

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
PHYSICS = ROOT / "docs" / "physics.md"
OLD_DOC = "DESIGN" + ".md"  # the physics document's old name (spelled so that this file is no hit)


def test_readme_keeps_the_two_commands_and_states_what_it_promises():
    for command in (
        "python3 -m venv .venv && . .venv/bin/activate && pip install -e . && pfem-skfem run",
        'python3 -m venv .venv && . .venv/bin/activate && pip install -e ".[test]" && python -m pytest',
    ):
        assert f"```bash\n{command}\n```" in README
    assert "Python ≥ 3.11" in README
    setup = (ROOT / "setup.cfg").read_text()
    assert "python_requires = >=3.11" in setup
    # the paper whose tables are reproduced, with its DOI
    assert "Rodríguez" in README and "Computational Particle" in README
    assert "10.1007/s40571-021-00439-5" in README
    # no hand-copied demo run time: the time is measured (summary.json) or estimated (check)
    assert "about a minute" not in README and "wall_time_s" in README


def test_readme_field_table_matches_the_written_fields():
    rows = {}
    for line in README.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[1] in ("point", "cell"):
            for name in re.findall(r"`([^`]+)`", cells[0]):
                rows[name] = (cells[1], cells[2])
    assert rows == {name: (loc, unit) for name, (loc, unit, _) in pio.FIELDS.items()}


def test_readme_python_example_names_exist():
    block = README.split("## From Python (a notebook)", 1)[1].split("```python\n", 1)[1]
    code = block.split("```", 1)[0]
    tree = ast.parse(code)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            module = importlib.import_module(node.module)
            for alias in node.names:
                assert hasattr(module, alias.name), f"{node.module}.{alias.name}"


def _physics_sections():
    return {int(m) for m in re.findall(r"^## (\d+)\. ", PHYSICS.read_text(), flags=re.M)}


def test_every_physics_reference_points_to_a_section():
    sections = _physics_sections()
    assert sections == set(range(1, 10))
    text = PHYSICS.read_text()
    for eq in ("Eq. 3a", "Eq. 4", "Eqs. 77–80", "Eq. 86", "Eq. 69", "Eq. 76", "Eqs. 88–92"):
        assert eq in text
    cited, missing = 0, []
    files = [ROOT / "README.md"] + [p for folder in ("pfem_skfem", "tests", "tutorials", "validation",
                                                    "benchmarks", "docs")
                                    for ext in ("*.py", "*.md", "*.toml")
                                    for p in (ROOT / folder).rglob(ext)]
    for path in files:
        if "_build" in path.parts or "_tutorials_src" in path.parts:
            continue
        src = path.read_text()
        assert OLD_DOC not in src, f"{path} cites {OLD_DOC}, which is not in the repository"
        for m in re.finditer(r"docs/physics\.md §(\d+)(?:[–-](\d+))?", src):
            cited += 1
            for n in {int(m.group(1)), int(m.group(2) or m.group(1))}:
                if n not in sections:
                    missing.append(f"{path.name}: §{n}")
    assert cited > 40 and not missing


def _has(module):
    return importlib.util.find_spec(module) is not None


@pytest.mark.slow
@pytest.mark.skipif(not all(_has(m) for m in ("sphinx", "sphinx_gallery", "numpydoc",
                                              "myst_parser")),
                    reason="the docs extra is not installed (pip install -e '.[docs]')")
def test_sphinx_site_builds_without_warnings(tmp_path):
    env = dict(os.environ, PFEM_TUTORIAL_QUICK="1", MPLBACKEND="Agg", PYVISTA_OFF_SCREEN="true",
               PYTHONPATH=os.pathsep.join([str(ROOT)] + sys.path))
    out = tmp_path / "html"
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(ROOT / "docs"),
                           str(out)], env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert (out / "physics.html").is_file() and (out / "reference.html").is_file()
    for k in range(1, 7):
        page = next((out / "tutorials").glob(f"tutorial_0{k}_*.html"))
        assert "sphx-glr-single-img" in page.read_text() or "sphx-glr-multi-img" in page.read_text()
    assert (out / "api" / "pfem_skfem.cutting.run.replot.html").is_file()
