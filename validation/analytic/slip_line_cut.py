"""Frictionless cutting of a perfectly plastic material against the slip-line solution.

For a rigid–perfectly-plastic material cut by a sharp, frictionless tool of rake angle 0, the
slip-line field of Lee & Shaffer (1951) (and Merchant's minimum-work shear plane) has a straight
shear plane at φ = 45°, a chip as thick as the cut layer, and the forces

    F_c = 2 k d w,   F_f = 0,   k = σ_y / √3 (von Mises),

per unit width w. This script runs the paper's geometry with the material reduced to that case:
Johnson–Cook with B = 0 (no hardening), rate independent, isothermal (σ_y = A = 792 MPa,
k = 457.3 MPa, so 2kd = 91.5 N for d = 0.1 mm), a tool radius of 0.002 mm (below the resolution
h_min, so the tool acts as sharp), explicit. Elasticity (E/σ_y = 253) and a shear zone spread
over a few elements make the discrete force somewhat higher; it must be steady and fall towards
2kd as the mesh is refined.

Usage::

    python validation/analytic/slip_line_cut.py            # two meshes, 0.3 / 0.2 mm of travel (minutes)
    python validation/analytic/slip_line_cut.py --quick    # the coarse mesh and one √2 coarser, 0.2 mm each (the test's)

Results go to ``validation/results/slip_line_cut.md`` (``--no-write`` to skip).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS  # noqa: E402

#: material and tool of the slip-line case, applied on top of the reduced 10 m/s scene
SLIP_LINE = {"material": {"B_MPa": 0.0},
             "physics": {"thermal": False, "rate_dependent": False},
             "tool": {"radius_mm": 0.002}}
#: meshes of the study: (label, mesh overrides, travel in mm)
MESHES = [("coarse: spacing 0.025, h_min 0.008", {}, 0.3),
          ("fine: spacing 0.0125, h_min 0.004", {"spacing_fine_mm": 0.0125, "h_min_mm": 0.004}, 0.2)]
#: the quick study (the test's setting): the coarse mesh and one √2 coarser, 0.2 mm each (about a
#: minute together)
QUICK_MESHES = [("coarser: spacing 0.035, h_min 0.011", {"spacing_fine_mm": 0.035, "h_min_mm": 0.011}, 0.2),
                ("coarse: spacing 0.025, h_min 0.008", {}, 0.2)]


def slip_line_force(scene) -> float:
    """2 k d (N per mm of width) for the scene's material and depth of cut."""
    return 2.0 * scene.material().A / np.sqrt(3.0) * scene.cut.depth_mm


def scene_for(travel: float, mesh: dict | None = None):
    """The reduced 10 m/s scene turned into the slip-line case."""
    from common import reduced_scene

    return reduced_scene(travel).replace(**SLIP_LINE, mesh=mesh or {}, output={"plots": False})


def run(quick: bool = False, out: str | Path = "runs/slip_line_cut", progress: bool = False) -> dict:
    """Run the study; return the measured forces per mesh beside 2kd."""
    from pfem_skfem.io import read_forces
    from pfem_skfem.cutting import run_scene

    meshes = QUICK_MESHES if quick else MESHES
    rows = []
    for k, (label, mesh, travel) in enumerate(meshes):
        scene = scene_for(travel, mesh)
        folder = Path(out) / f"mesh{k}"
        summary = run_scene(scene, folder, scheme="explicit", progress=progress, overwrite=True)
        forces = read_forces(folder / "forces.csv")
        tr, fc = forces["travel_mm"], forces["Fc_N_per_mm"]
        # steadiness: means over the two halves of the steady window
        lo, hi = summary["steady"]["window_mm"]
        mid = 0.5 * (lo + hi)
        first = float(fc[(tr >= lo) & (tr < mid)].mean())
        second = float(fc[(tr >= mid) & (tr <= hi)].mean())
        ref = slip_line_force(scene)
        rows.append({"mesh": label, "travel_mm": travel, "Fc_N_per_mm": summary["steady"]["Fc_N_per_mm"],
                     "Ff_N_per_mm": summary["steady"]["Ff_N_per_mm"], "slip_line_Fc_N_per_mm": ref,
                     "ratio": summary["steady"]["Fc_N_per_mm"] / ref, "Fc_first_half_N_per_mm": first,
                     "Fc_second_half_N_per_mm": second, "particles_end": summary["particles_end"],
                     "wall_s": summary["wall_time_s"]["total"]})
    return {"rows": rows}


def table(results: dict) -> str:
    lines = ["Frictionless cut of a perfectly plastic material (σ_y = 792 MPa, isothermal, rate "
             "independent, sharp tool, rake 0°, d = 0.1 mm, explicit), steady window = second half "
             "of the travel", "",
             "| mesh | travel mm | F_c N/mm | 2kd N/mm (Lee & Shaffer) | F_c / 2kd | F_c 1st / 2nd half of window | F_f N/mm | "
             "particles | wall s |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in results["rows"]:
        lines.append(f"| {r['mesh']} | {r['travel_mm']} | {r['Fc_N_per_mm']:.1f} | "
                     f"{r['slip_line_Fc_N_per_mm']:.1f} | "
                     f"{r['ratio']:.3f} | {r['Fc_first_half_N_per_mm']:.1f} / {r['Fc_second_half_N_per_mm']:.1f} | "
                     f"{r['Ff_N_per_mm']:.2f} | {r['particles_end']} | {r['wall_s']:.0f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="the coarse mesh and one √2 coarser, 0.2 mm each")
    ap.add_argument("--out", default="runs/slip_line_cut", help="output folder of the runs")
    ap.add_argument("--no-write", action="store_true", help="do not write validation/results/")
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    args = ap.parse_args(argv)
    results = run(args.quick, args.out, progress=not args.json)
    text = table(results)
    print(json.dumps(results, indent=1) if args.json else text)
    if not args.no_write:
        (RESULTS).mkdir(exist_ok=True)
        (RESULTS / "slip_line_cut.md").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
