"""Reduced validation: the paper's 10 m/s case on a coarse mesh and a short cut, both schemes.

docs/physics.md §8 / issue 6 item 6. The reference scene ``validation/scenes/aisi4340_10.toml`` is run
with a coarser particle cloud (0.025 mm in the cut layer as in the paper's 787-particle start,
0.15 mm at the bottom, but h_min 0.008 mm instead of 0.004 so refinement stops earlier) over a short
tool travel, once explicit and once implicit, and the steady cutting and feed forces are printed
beside the paper's Table 6 row (10 m/s: F_c 180.2 N implicit / 179.7 N explicit, F_f 61.3 / 59.6 N).
Also checked: the chip forms (particles lifted above the original surface, chip thickness > depth
of cut), the area is conserved through every remesh, no particle ends inside the tool.

Usage::

    python validation/reduced_cut.py            # 0.4 mm of travel, both schemes (minutes)
    python validation/reduced_cut.py --quick    # 0.2 mm (the test suite's setting)
    python validation/reduced_cut.py --json     # one JSON object with every number

Writes ``validation/results/reduced_cut.{md,csv}`` (unless ``--no-write``) and the runs' output
folders under ``--out`` (default ``runs/reduced_cut``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
PAPER_TABLE6_10MS = {"implicit": {"Fc_N_per_mm": 180.2, "Ff_N_per_mm": 61.3},
                     "explicit": {"Fc_N_per_mm": 179.7, "Ff_N_per_mm": 59.6}}

COARSE = {"mesh": {"spacing_fine_mm": 0.025, "spacing_coarse_mm": 0.15, "h_min_mm": 0.008},
          "output": {"frame_every_mm": 0.05, "plots": False, "checkpoint_every_mm": 1.0}}


def reduced_scene(travel: float, speed: float = 10.0):
    """The paper's scene at ``speed`` m/s (``scenes/aisi4340_<speed>.toml``, or the 10 m/s scene
    at that speed if there is none), coarsened (``COARSE``) and cut short to ``travel`` mm."""
    from pfem_skfem.cutting import load_scene

    path = HERE / "scenes" / f"aisi4340_{speed:g}.toml"
    scene = load_scene(path if path.exists() else HERE / "scenes" / "aisi4340_10.toml")
    edits = {section: dict(values) for section, values in COARSE.items()}
    edits["cut"] = {"speed_m_s": float(speed), "travel_mm": travel}
    edits["output"]["steady_window_mm"] = [0.5 * travel, travel]
    return scene.replace(**edits)


def run(quick: bool = False, schemes=("explicit", "implicit"), out: str | Path = "runs/reduced_cut",
        progress: bool = False) -> dict:
    """Run the reduced cut for each scheme; return a dict of the measured numbers."""
    from pfem_skfem.cutting import run_scene

    travel = 0.2 if quick else 0.4
    results = {"travel_mm": travel, "paper_table6_10ms": PAPER_TABLE6_10MS, "runs": {}}
    for scheme in schemes:
        summary = run_scene(reduced_scene(travel), Path(out) / scheme, scheme=scheme, progress=progress,
                            overwrite=True)
        results["runs"][scheme] = {
            "Fc_N_per_mm": summary["steady"]["Fc_N_per_mm"], "Ff_N_per_mm": summary["steady"]["Ff_N_per_mm"],
            "window_mm": summary["steady"]["window_mm"],
            "steps": summary["steps"], "remeshes": summary["remeshes"],
            "particles_start": summary["particles_start"], "particles_end": summary["particles_end"],
            "max_rel_area_change": summary["max_rel_area_change"],
            "tool_overlap_removed_mm2": summary["tool_overlap_removed_mm2"],
            "max_penetration_mm": summary["max_penetration_mm"],
            "chip": summary["chip"], "wall_time_s": summary["wall_time_s"],
            "max_von_mises_MPa": summary["max_von_mises_MPa"],
            "max_temperature_K": summary["max_temperature_K"],
            "max_strain_rate_1_s": summary["max_strain_rate_1_s"],
            "newton_iterations_per_step": summary.get("newton_iterations_per_step"),
        }
    if {"explicit", "implicit"} <= set(results["runs"]):
        e, i = results["runs"]["explicit"], results["runs"]["implicit"]
        results["Fc_relative_difference"] = abs(e["Fc_N_per_mm"] - i["Fc_N_per_mm"]) / i["Fc_N_per_mm"]
        results["Ff_relative_difference"] = abs(e["Ff_N_per_mm"] - i["Ff_N_per_mm"]) / i["Ff_N_per_mm"]
    return results


def table(results: dict) -> str:
    """Markdown table of the steady forces beside the paper's Table 6 row."""
    lines = [f"Reduced cut, 10 m/s, {results['travel_mm']} mm of travel (initial spacing 0.025 mm, h_min 0.008 mm), "
             f"steady window = second half of the travel",
             "", "| scheme | F_c (N/mm) | paper F_c | F_f (N/mm) | paper F_f | steps | particles | wall (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for scheme, r in results["runs"].items():
        p = PAPER_TABLE6_10MS[scheme]
        lines.append(f"| {scheme} | {r['Fc_N_per_mm']:.1f} | {p['Fc_N_per_mm']} | {r['Ff_N_per_mm']:.1f} | "
                     f"{p['Ff_N_per_mm']} | "
                     f"{r['steps']} | {r['particles_start']}→{r['particles_end']} | "
                     f"{r['wall_time_s']['total']:.0f} |")
    if "Fc_relative_difference" in results:
        lines.append("")
        lines.append(f"explicit vs implicit: F_c differs by {100 * results['Fc_relative_difference']:.2f} %, "
                     f"F_f by {100 * results['Ff_relative_difference']:.2f} % (paper: < 3.5 N)")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="0.2 mm of travel instead of 0.4")
    ap.add_argument("--scheme", choices=("both", "explicit", "implicit"), default="both")
    ap.add_argument("--out", default="runs/reduced_cut", help="output folder of the runs")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--no-write", action="store_true", help="do not write validation/results/")
    args = ap.parse_args(argv)
    schemes = ("explicit", "implicit") if args.scheme == "both" else (args.scheme,)
    results = run(args.quick, schemes, args.out, progress=not args.json)
    if args.json:
        print(json.dumps(results, indent=1))
    else:
        print(table(results))
    if not args.no_write:
        res = HERE / "results"
        res.mkdir(exist_ok=True)
        (res / "reduced_cut.md").write_text(table(results) + "\n")
        with open(res / "reduced_cut.csv", "w") as fh:
            fh.write("scheme,travel_mm,Fc_N_per_mm,Ff_N_per_mm,paper_Fc_N_per_mm,paper_Ff_N_per_mm,steps,"
                     "particles_end,wall_s\n")
            for scheme, r in results["runs"].items():
                p = PAPER_TABLE6_10MS[scheme]
                fh.write(f"{scheme},{results['travel_mm']},{r['Fc_N_per_mm']:.3f},{r['Ff_N_per_mm']:.3f},"
                         f"{p['Fc_N_per_mm']},"
                         f"{p['Ff_N_per_mm']},{r['steps']},{r['particles_end']},{r['wall_time_s']['total']:.1f}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
