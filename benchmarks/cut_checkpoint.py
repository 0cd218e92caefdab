"""Generate (once) the checkpoint of the full-scale 10 m/s cut that ``bench_cut.py`` starts from.

The scene is ``validation/scenes/aisi4340_10.toml`` (the paper's mesh), run with ``--scheme``
until the cloud has ``--particles`` particles (the profile of issue 11 was taken at 5,426) or the
travel ``--travel`` is reached; the state right after the next remesh is written as
``checkpoint.npz`` by the run's own writer (:func:`pfem_skfem.cutting.run.checkpoint.write_checkpoint`),
into ``benchmarks/results/cut10_checkpoint[_implicit]/`` (gitignored).

Each scheme is timed from a state its own scheme made: an explicit state carries the velocity
field of central differences, and the trapezoidal rule started from it keeps a period-2
alternation of the contact forces at the tool tip (35 N ↔ 2 N per node from step to step, never
damped: the rule has no numerical dissipation), which costs 2–3 Uzawa updates and ~18 Newton
iterations per step where the implicit run itself takes ~6.

    python benchmarks/cut_checkpoint.py                     # explicit, ~15 min of CPU
    python benchmarks/cut_checkpoint.py --scheme implicit   # ~8 min of CPU
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SCENE = ROOT / "validation" / "scenes" / "aisi4340_10.toml"
DEFAULT_DIR = HERE / "results" / "cut10_checkpoint"


def default_dir(scheme: str) -> Path:
    """Where the checkpoint of ``scheme`` is cached."""
    return DEFAULT_DIR if scheme == "explicit" else DEFAULT_DIR.with_name(DEFAULT_DIR.name + "_" + scheme)


def generate(out: Path = DEFAULT_DIR, particles: int = 5400, travel: float = 1.0,
             scheme: str = "explicit") -> Path:
    """Run the scene until ``particles`` particles (checked right after each remesh) or ``travel``
    mm; write ``out/checkpoint.npz`` and return its path."""
    from pfem_skfem import CuttingRun, load_scene

    scene = load_scene(SCENE).replace(cut={"travel_mm": travel},
                                      output={"plots": False, "frame_every_mm": 10.0,
                                              "checkpoint_every_mm": 10.0})  # only the final one below
    work = out.with_name(out.name + ".partial")
    shutil.rmtree(work, ignore_errors=True)
    run = CuttingRun(scene, work, scheme=scheme, progress=False)
    tic, last = time.process_time(), 0.0
    run._wall_mark = time.perf_counter()
    while run.travel < travel * (1 - 1e-12):
        remeshes = run.c.remeshes
        run.step()
        if run.c.remeshes > remeshes:
            n = run.state.x.shape[0]
            if time.process_time() - last > 30:
                last = time.process_time()
                print(f"travel {run.travel:.4f} mm, step {run.c.step}, {n} particles, "
                      f"{time.process_time() - tic:.0f} s CPU", flush=True)
            if n >= particles:
                break
    run._checkpoint()
    run.forces.flush()
    shutil.rmtree(out, ignore_errors=True)
    work.rename(out)
    print(f"checkpoint at travel {run.travel:.4f} mm, {run.state.x.shape[0]} particles, "
          f"{run.triangles.shape[0]} triangles, {time.process_time() - tic:.0f} s CPU", flush=True)
    return out / "checkpoint.npz"


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scheme", choices=("explicit", "implicit"), default="explicit")
    ap.add_argument("--out", type=Path, default=None, help="default: benchmarks/results/cut10_checkpoint[_SCHEME]")
    ap.add_argument("--particles", type=int, default=5400)
    ap.add_argument("--travel", type=float, default=1.0)
    a = ap.parse_args()
    generate(a.out or default_dir(a.scheme), a.particles, a.travel, a.scheme)
