"""``pfem-skfem verify`` on three scenes that are not the paper's, checked by a finer run.

Issue 29 item 4. A verification states, per output, the finest level's value and an error bar:
the claim is that the mesh-converged value lies within value ± bar. A run one level finer than the
verification's finest (h_min / R, the initial spacings alike) is closer to that value, so it is
the check: per scene and output the page says whether the finer run lies within the stated bar,
and how far the extrapolated value is from it, in units of the bar.

The scenes are the demo cut (10 m/s, depth 0.1 mm, its coarse mesh, implicit) changed where the
paper's scenes never go, over a short travel so that each verification takes minutes:

* ``al6061``: another material, aluminium 6061-T6 by Johnson–Cook overrides (Johnson & Cook 1985:
  A 324 MPa, B 114 MPa, n 0.42, C 0.002, m 1.34, T_melt 925 K; E 68.9 GPa, ν 0.33, 2700 kg/m³,
  167 W/(m K), 896 J/(kg K));
* ``rake10``: a positive rake of 10°;
* ``depth005``: half the depth of cut, 0.05 mm (spacing 0.015 mm, h_min 0.005 mm, so that the
  coarsest level keeps more than one spacing across the depth).

The base mesh is the demo's made a little finer (spacing 0.025 mm, h_min 0.00625 mm), so that four
√2 levels fit the scene's bounds (the coarsest, spacing 0.071 mm, within the depth of cut).

Each verification asks for 2 % on F_c, F_f and the maximum temperature (the chip is barely formed
in 0.1 mm and is left out) with four √2 levels, the scene's mesh the finest, and the implicit
step check. ``--quick``: 0.02 mm of travel and three levels (a few minutes in all; its page goes
to ``--out`` only). ``--estimate``: the run model's CPU time of every run, nothing run.

Usage::

    python validation/verification/verify_unseen.py --estimate
    python validation/verification/verify_unseen.py --quick
    python validation/verification/verify_unseen.py [--out runs/verify_unseen] [--workers 1]

Resumable: each verification is a study folder and the finer run is skipped once done. Writes
``validation/results/verify_unseen.md`` and ``.csv`` (full run).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS  # noqa: E402

R = math.sqrt(2.0)
OUTPUTS = ("Fc", "Ff", "Tmax")
AL6061 = {"E_MPa": 68900.0, "nu": 0.33, "density_kg_m3": 2700.0, "conductivity_W_mK": 167.0,
          "specific_heat_J_kgK": 896.0, "A_MPa": 324.0, "B_MPa": 114.0, "n": 0.42, "C": 0.002,
          "m": 1.34, "T_melt_K": 925.0}


def scenes(travel: float) -> dict:
    """The three scenes (:mod:`pfem_skfem.cutting.scene.Scene`), travel ``travel`` mm, the steady
    window its second half."""
    from pfem_skfem.cutting import demo_scene_path, load_scene

    # the demo's mesh a little finer (spacing 0.025 mm, h_min 0.00625 mm), so that the coarsest of
    # four √2 levels (spacing 0.071 mm) keeps more than one spacing across the 0.1 mm depth
    base = load_scene(demo_scene_path()).replace(
        cut={"travel_mm": travel},
        mesh={"spacing_fine_mm": 0.025, "spacing_coarse_mm": 0.125, "h_min_mm": 0.00625},
        output={"steady_window_mm": [travel / 2, travel], "frame_every_mm": travel / 2,
                "checkpoint_every_mm": travel / 4, "plots": False})
    return {
        "al6061": base.replace(scene={"name": "al6061"}, material=AL6061),
        "rake10": base.replace(scene={"name": "rake10"}, tool={"rake_angle_deg": 10.0}),
        # half the depth: spacing 0.015 mm (0.042 mm at k = 3, within the 0.05 mm depth)
        "depth005": base.replace(scene={"name": "depth005"}, cut={"depth_mm": 0.05},
                                 mesh={"spacing_fine_mm": 0.015, "spacing_coarse_mm": 0.075,
                                       "h_min_mm": 0.005}),
    }


def estimates(travel: float, levels: int) -> list[dict]:
    """The run model's CPU time (s) of every run of every scene: its levels, the step check and
    the finer run (the verification's worst case: every level runs)."""
    from pfem_skfem.cutting.planning import estimate
    from pfem_skfem.verify import level_scene, plan_levels

    rows = []
    for name, scene in scenes(travel).items():
        lv = [x for x in plan_levels(scene, ratio=R, levels=levels) if x.refused is None]
        runs = [estimate(x.scene, "implicit").wall_s for x in lv]
        step = estimate(scene.replace(implicit={"steps_per_mm": 2 * scene.implicit.steps_per_mm}),
                        "implicit").wall_s
        finer = estimate(level_scene(scene, R, -1), "implicit").wall_s
        rows.append({"scene": name, "levels": len(lv), "levels_s": sum(runs), "step_check_s": step,
                     "finer_s": finer, "total_s": sum(runs) + step + finer})
    return rows


def check(name: str, scene, out: Path, levels: int, workers: int | None) -> dict:
    """Verify one scene, run the level one finer than its finest, and compare."""
    from pfem_skfem.cutting import run_scene
    from pfem_skfem.verify import level_scene, verify, write_report
    from pfem_skfem.verify.analysis import OUTPUTS as ALL, output_value

    folder = out / name
    report = verify(scene, folder, tolerance_pct=2.0, outputs=OUTPUTS, levels=levels, ratio=R,
                    workers=workers, scheme="implicit")
    write_report(report, folder)
    done = [r for r in report["levels"] if r["state"] == "done"]
    k_f = min(r["k"] for r in done)
    finer_scene = level_scene(scene, R, k_f - 1)
    finer_dir = folder / "finer"
    if (finer_dir / "summary.json").is_file():
        summary = json.loads((finer_dir / "summary.json").read_text())
    else:
        summary = run_scene(finer_scene, finer_dir, progress=False, overwrite=True)
    result = {"scene": name, "finest_k": k_f, "finer_h_min_mm": finer_scene.mesh.h_min_mm,
              "stopped": report["stopped"], "recommended": report["recommended"], "outputs": {},
              "levels": []}
    # every level's values with what the scene is, for the error model of `plan`
    # (validation/verification/error_model.py): the levels of the verification and the finer run
    about = {"scene": name, "scheme": report["scheme"], "speed_m_s": scene.cut.speed_m_s,
             "depth_mm": scene.cut.depth_mm, "tip_radius_mm": scene.tool_section.radius_mm,
             "rake_deg": scene.tool_section.rake_angle_deg, "material": _material_of(scene)}
    for r in done:
        for short in OUTPUTS:
            key = ALL[short].key
            result["levels"].append({**about, "h_min_mm": r["h_min_mm"], "run": f"k={r['k']:+d}",
                                     "output": key, "value": r["outputs"].get(key),
                                     "extrapolated": report["outputs"][key]["extrapolated"]})
    for short in OUTPUTS:
        key = ALL[short].key
        result["levels"].append({**about, "h_min_mm": finer_scene.mesh.h_min_mm, "run": "finer",
                                 "output": key, "value": output_value(summary, key),
                                 "extrapolated": report["outputs"][key]["extrapolated"]})
    for short in OUTPUTS:
        key = ALL[short].key
        o = report["outputs"][key]
        fine = output_value(summary, key)
        row = {"value": o["value"], "error_bar": o["error_bar"], "error_bar_pct": o["error_bar_pct"],
               "extrapolated": o["extrapolated"], "convergence": o["convergence"], "finer": fine,
               "within": None, "extrapolated_off_bars": None}
        if fine is not None and o["error_bar"] is not None:
            row["within"] = abs(fine - o["value"]) <= o["error_bar"]
            if o["extrapolated"] is not None and o["error_bar"] > 0:
                row["extrapolated_off_bars"] = abs(o["extrapolated"] - fine) / o["error_bar"]
        result["outputs"][key] = row
    return result


def _material_of(scene) -> str:
    """The material by its Johnson–Cook flow stress constants (A, B in MPa; n, C, m)."""
    jc = scene.material()
    return f"JC A={jc.A:g} B={jc.B:g} n={jc.n:g} C={jc.C:g} m={jc.m:g}"


LEVEL_COLUMNS = ["scene", "scheme", "speed_m_s", "depth_mm", "tip_radius_mm", "rake_deg", "material",
                 "h_min_mm", "run", "output", "value", "extrapolated"]


def _num(x, d=4):
    return "–" if x is None else f"{x:.{d}g}"


def markdown(results: list[dict], travel: float, levels: int, argv: list[str]) -> str:
    lines = ["# `pfem-skfem verify` on scenes that are not the paper's, checked by a finer run", "",
             f"Generated by `python validation/verification/verify_unseen.py {' '.join(argv)}` "
             f"(issue 29 item 4): the demo cut (10 m/s, implicit) with another material, a positive "
             f"rake and half the depth of cut, {travel:g} mm of travel, verified to 2 % on {levels} "
             f"√2 levels (the scene's mesh the finest) with the step check; then one run a level "
             f"finer than the verification's finest. *Within*: the finer run lies within the finest "
             f"level's value ± its error bar (what the bar claims of any finer mesh); *ext. off*: "
             f"|extrapolated − finer| in units of the bar.", "",
             "| scene | output | finest value ± bar | convergence | extrapolated | finer run "
             "(h_min) | within | ext. off (bars) |", "|---|---|---|---|---|---|---|---|"]
    for res in results:
        for key, o in res["outputs"].items():
            bar = ("–" if o["error_bar"] is None else
                   f"{_num(o['value'], 5)} ± {_num(o['error_bar'], 2)} ({_num(o['error_bar_pct'], 2)} %)")
            within = {True: "yes", False: "**no**", None: "–"}[o["within"]]
            lines.append(f"| {res['scene']} | {key} | {bar} | {o['convergence']} | "
                         f"{_num(o['extrapolated'], 5)} | {_num(o['finer'], 5)} "
                         f"({res['finer_h_min_mm']:.3g}) | {within} | "
                         f"{_num(o['extrapolated_off_bars'], 2)} |")
    lines += ["", "Stopped and recommended:", ""]
    for res in results:
        rec = res["recommended"]
        lines.append(f"- {res['scene']}: {res['stopped']}; recommended "
                     + (f"h_min {rec['h_min_mm']:.4g} mm" if rec["h_min_mm"] is not None
                        else f"none ({rec['reason']})"))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    ap = argparse.ArgumentParser(description="pfem-skfem verify on three unseen scenes, checked by "
                                             "a finer run")
    ap.add_argument("--quick", action="store_true", help="0.02 mm of travel, three levels")
    ap.add_argument("--estimate", action="store_true", help="print the estimated CPU time only")
    ap.add_argument("--out", default=None, help="runs folder (default runs/verify_unseen[_quick])")
    ap.add_argument("--workers", type=int, default=None, help="LocalCluster workers")
    args = ap.parse_args(argv)
    travel, levels = (0.02, 3) if args.quick else (0.1, 4)
    if args.estimate:
        rows = estimates(travel, levels)
        for r in rows:
            print(f"{r['scene']:10s} {r['levels']} levels {r['levels_s'] / 60:6.1f} min, step check "
                  f"{r['step_check_s'] / 60:5.1f} min, finer run {r['finer_s'] / 60:5.1f} min: "
                  f"{r['total_s'] / 60:6.1f} min")
        print(f"total about {sum(r['total_s'] for r in rows) / 3600:.2f} h of CPU (run model at "
              f"nominal costs; every level run)")
        return 0
    out = Path(args.out or f"runs/verify_unseen{'_quick' if args.quick else ''}")
    results = [check(name, scene, out, levels, args.workers)
               for name, scene in scenes(travel).items()]
    text = markdown(results, travel, levels, argv)
    page = (out if args.quick else RESULTS) / "verify_unseen.md"
    page.parent.mkdir(parents=True, exist_ok=True)
    page.write_text(text)
    with open(page.with_suffix(".csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["scene", "output", "value", "error_bar", "convergence", "extrapolated", "finer",
                    "finer_h_min_mm", "within"])
        for res in results:
            for key, o in res["outputs"].items():
                w.writerow([res["scene"], key, o["value"], o["error_bar"], o["convergence"],
                            o["extrapolated"], o["finer"], res["finer_h_min_mm"], o["within"]])
    with open(page.with_name("verify_unseen_levels.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, LEVEL_COLUMNS)
        w.writeheader()
        for res in results:
            w.writerows(res["levels"])
    print(text)
    print(f"wrote {page}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
