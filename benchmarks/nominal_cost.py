"""The nominal costs of the run model, measured: CPU time per particle-step and per particle-remesh.

``pfem-skfem check``, the ``run`` preflight and a study's ``--dry-run`` predict a run without
running it: the run model of :mod:`pfem_skfem.cutting.planning.run_model` at its nominal costs per particle
of the initial cloud (``NOMINAL_S_PER_PARTICLE_STEP``, ``NOMINAL_S_PER_PARTICLE_REMESH``). This
script measures them on this machine and code with ``pfem-skfem plan``'s calibration segments
(:func:`pfem_skfem.cutting.planning.recommend.calibrate`) on the demo scene and the paper's 1 and 10 m/s scenes,
single-threaded, and prints them beside the nominal values and the estimate each scene gets from
them against the plan's prediction.

    python benchmarks/nominal_cost.py            # about a minute
    python benchmarks/nominal_cost.py --json
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parent.parent
SCENES = ("pfem_skfem/scenes/demo.toml", "validation/scenes/aisi4340_10.toml",
          "validation/scenes/aisi4340_1.toml")


def measure(scenes=SCENES) -> list[dict]:
    from pfem_skfem.cutting.planning import budget as preflight
    from pfem_skfem.cutting.planning.recommend import calibrate
    from pfem_skfem.cutting.planning.run_model import predict
    from pfem_skfem.cutting.scene.loader import load_scene

    rows = []
    for path in scenes:
        scene = load_scene(ROOT / path)
        for scheme in ("explicit", "implicit"):
            cal = calibrate(scene, scheme)
            rows.append({"scene": path, "scheme": scheme, "particles": cal.particles,
                         "us_per_particle_step": 1e6 * cal.cpu_s_per_step / cal.particles,
                         "ms_per_particle_remesh": 1e3 * cal.cpu_s_per_remesh / cal.particles,
                         "plan_cpu_s": predict(scene, cal).cpu_s,
                         "estimate_s": preflight.estimate(scene, scheme).wall_s})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = ap.parse_args(argv)
    from pfem_skfem.cutting.planning.run_model import NOMINAL_S_PER_PARTICLE_REMESH, NOMINAL_S_PER_PARTICLE_STEP

    rows = measure()
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    print(f"nominal: explicit {1e6 * NOMINAL_S_PER_PARTICLE_STEP['explicit']:.3g} us, implicit "
          f"{1e6 * NOMINAL_S_PER_PARTICLE_STEP['implicit']:.3g} us per particle-step; "
          f"{1e3 * NOMINAL_S_PER_PARTICLE_REMESH:.3g} ms per particle-remesh")
    print(f"{'scene':38s} {'scheme':9s} {'N0':>5s} {'us/p-step':>10s} {'ms/p-remesh':>12s} "
          f"{'plan CPU s':>11s} {'estimate s':>11s}")
    for r in rows:
        print(f"{r['scene']:38s} {r['scheme']:9s} {r['particles']:5d} {r['us_per_particle_step']:10.3f} "
              f"{r['ms_per_particle_remesh']:12.4f} {r['plan_cpu_s']:11.0f} {r['estimate_s']:11.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
