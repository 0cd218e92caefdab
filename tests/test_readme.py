"""The README's Python code runs as written (issue 26): every ```python block is executed
verbatim in a fresh working directory, and the files the notebook example says it writes exist.

The notebook block is a 0.05 mm explicit cut of the demo scene with its steady window moved
with the travel (the demo's [0.05, 0.1] mm would be refused by ``Scene.replace``)."""

import os
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"^```python\n(.*?)^```", README.read_text(encoding="utf-8"), flags=re.M | re.S)


def test_the_readme_has_python_blocks():
    assert BLOCKS and any("scene.replace(" in b for b in BLOCKS)


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_python_block_runs_verbatim(index, tmp_path, monkeypatch):
    block = BLOCKS[index]
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": f"readme_block_{index}"}
    exec(compile(block, f"README.md python block {index}", "exec"), namespace)
    # the files a block names as outputs (quoted relative paths with a file suffix) exist
    for path in re.findall(r"[\"']((?:runs|out)/[^\"']+\.[a-z]+)[\"']", block):
        assert (tmp_path / path).is_file(), path
    if "runs/notebook" in block:
        run = tmp_path / "runs" / "notebook"
        for name in ("forces.csv", "forces.png", "fields.png", "summary.json", "scene.toml"):
            assert (run / name).is_file(), name
        summary, forces = namespace["summary"], namespace["forces"]
        assert summary["status"] == "completed"
        assert summary["travel_mm"] == pytest.approx(namespace["scene"].cut.travel_mm, rel=1e-9)
        # the steady force is a mean over the window, not one sample (issue 26)
        a, b = namespace["scene"].steady_window
        inside = (forces["travel_mm"] >= a) & (forces["travel_mm"] <= b)
        assert inside.sum() > 10 and summary["steady"]["Fc_N_per_mm"] > 0.0
    assert os.getcwd() == str(tmp_path)
