"""The README's shell commands work as a user copies them (issue 30 item 7).

* The main job, `pfem-skfem run` (the shipped demo), runs from a fresh working folder through the
  installed console script and completes, writing the folder the README names.
* Every other `pfem-skfem ...` line of the README's shell blocks is accepted by the command's own
  parser (a renamed option or command fails here, not in a user's terminal); every
  `python <script>` line names a script of the checkout whose `--help` works.

The Python blocks are run in tests/test_readme.py, the tutorials in tests/test_tutorials.py and
the documentation site in tests/test_docs.py.
"""

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
BASH = re.findall(r"^```bash\n(.*?)^```", README, flags=re.M | re.S)


def _commands():
    """Each command of the shell blocks: continuation lines joined, `&&` chains split, comments
    and environment assignments dropped."""
    out = []
    for block in BASH:
        text = block.replace("\\\n", " ")
        for line in text.splitlines():
            line = line.split("  #", 1)[0].strip()
            if not line or line.startswith("#"):
                continue
            for part in line.split("&&"):
                words = shlex.split(part.strip())
                while words and re.match(r"^[A-Z_]+=", words[0]):
                    words = words[1:]
                if words:
                    out.append(words)
    return out


COMMANDS = _commands()
CLI = [w for w in COMMANDS if w[0] == "pfem-skfem"]
SCRIPTS = sorted({w[1] for w in COMMANDS if w[0] == "python" and w[1].endswith(".py")})


def test_the_readme_has_the_commands_it_documents():
    assert ["pfem-skfem", "run"] in CLI
    assert {w[1] for w in CLI} >= {"run", "resume", "check", "plan", "plot", "animate", "study"}
    assert len(SCRIPTS) >= 8


@pytest.mark.parametrize("words", CLI, ids=[" ".join(w[1:3]) for w in CLI])
def test_every_cli_line_parses(words):
    from pfem_skfem.cutting.cli.commands import _parser

    args = _parser().parse_args(words[1:])      # argparse exits (2) on an unknown option
    assert args.command == words[1]


@pytest.mark.parametrize("script", SCRIPTS)
def test_every_script_line_names_a_script_with_help(script):
    path = ROOT / script
    assert path.is_file(), script
    res = subprocess.run([sys.executable, str(path), "--help"], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-500:]
    assert "usage" in res.stdout.lower()


def test_the_main_job_runs_as_the_readme_says(tmp_path):
    """`pfem-skfem run` in a fresh folder: the demo completes into runs/demo_implicit/."""
    exe = shutil.which("pfem-skfem") or str(Path(sys.executable).parent / "pfem-skfem")
    if not Path(exe).is_file():
        pytest.skip("the console script is not installed (pip install -e . makes it)")
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    res = subprocess.run([exe, "run"], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-1000:]
    out = tmp_path / "runs" / "demo_implicit"
    assert f"outputs in {Path('runs') / 'demo_implicit'}" in res.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["scheme"] == "implicit"
    for name in ("forces.csv", "forces.png", "fields.png", "frames/frame.pvd", "scene.toml"):
        assert (out / name).is_file(), name
