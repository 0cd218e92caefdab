"""``pfem-skfem plan`` on six scenes its model was not built on: predicted against measured.

Issue 15 item 4 asks for the plan's check on at least six unseen scenes (other speeds, another
material, another rake angle): the predicted CPU time of each whole run within 25 % of the
measured one, and the recommended scheme the faster one wherever the two differ by more than
25 %. The committed study tables (``validation/verification/plan_check.py``) ran at other revisions and under
other loads; here each scene's calibration segments (:func:`pfem_skfem.cutting.planning.recommend.plan`) and
then its two whole runs are made one after the other in one process, at this revision, on the
machine as it is, so the prediction is judged under the conditions it was made in.

The scenes are the reduced cut of ``reduced_cut.py`` (the paper's 10 m/s scene on a coarser
cloud, h_min 0.008 mm) over 0.3 mm, changed one way each: 5 and 40 m/s, AISI 1045 (Johnson–Cook
constants of Jaspers & Dautzenberg 2002 through the scene's ``[material]`` overrides), a rake
angle of +8°, half the depth of cut at 15 m/s, friction 0.3 at 20 m/s. The model's constants
were fitted on AISI 4340 at rake 0°, depth 0.1 mm, frictionless, on the paper's mesh over 1 mm
(:mod:`pfem_skfem.cutting.planning.run_model`).

Usage::

    python validation/verification/plan_unseen.py            # the six scenes (about half an hour on one core)
    python validation/verification/plan_unseen.py --quick    # two scenes over 0.05 mm (the test suite's)

Resumable: each finished run is a row of ``validation/results/plan_unseen.csv``; a row already
there at this revision is not run again. The page is ``validation/results/plan_unseen.md``.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS  # noqa: E402

BOUND = 0.25
#: scene name -> (speed m/s, {section: {key: value}})
SCENES = {
    "v5": (5.0, {}),
    "v40": (40.0, {}),
    # AISI 1045: Jaspers & Dautzenberg (2002), J. Mater. Process. Technol. 122, 322-330
    "aisi1045": (10.0, {"material": {"A_MPa": 553.1, "B_MPa": 600.8, "n": 0.234, "C": 0.0134,
                                     "m": 1.0, "T_melt_K": 1733.0}}),
    "rake8": (10.0, {"tool": {"rake_angle_deg": 8.0}}),
    "depth005_v15": (15.0, {"cut": {"depth_mm": 0.05}}),
    "friction03_v20": (20.0, {"tool": {"friction": 0.3}}),
}
QUICK = ("v40", "aisi1045")
FIELDS = ("scene", "scheme", "revision", "travel_mm", "steps_predicted", "steps", "particles_end_predicted",
          "particles_end", "wall_s_predicted", "wall_s", "wall_error", "cpu_s_predicted", "cpu_s", "error",
          "status")


def scene_of(name: str, travel: float):
    from common import reduced_scene

    speed, changes = SCENES[name]
    scene = reduced_scene(travel, speed=speed)
    return scene.replace(**changes, scene={"name": f"unseen_{name}"}, output={"plots": False})


def _read(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def measure(names, travel: float, out: Path, table: Path) -> list[dict]:
    """Plan and run each scene (both schemes); rows appended to ``table`` as they finish."""
    from pfem_skfem.cutting import run_scene
    from pfem_skfem.cutting.planning.recommend import plan
    from pfem_skfem.cutting.study.case import code_revision

    rev = code_revision()
    rows = _read(table)
    done = {(r["scene"], r["scheme"]) for r in rows if r["revision"] == rev and float(r["travel_mm"]) == travel}
    for name in names:
        if all((name, s) in done for s in ("explicit", "implicit")):
            continue
        scene = scene_of(name, travel)
        pl = plan(scene)
        for scheme in ("explicit", "implicit"):
            if (name, scheme) in done:
                continue
            pred = pl["schemes"][scheme]["prediction"]
            w0, c0 = time.perf_counter(), time.process_time()
            summary = run_scene(scene, out / f"{name}_{scheme}", scheme=scheme, progress=False, overwrite=True)
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
            row = {"scene": name, "scheme": scheme, "revision": rev, "travel_mm": travel,
                   "steps_predicted": pred["steps"], "steps": summary.get("steps"),
                   "particles_end_predicted": round(pred["particles_end"]),
                   "particles_end": summary.get("particles_end"),
                   "wall_s_predicted": round(pred["wall_s"], 2), "wall_s": round(wall, 2),
                   "wall_error": round(pred["wall_s"] / wall - 1.0, 4),
                   "cpu_s_predicted": round(pred["cpu_s"], 2),
                   "cpu_s": round(cpu, 2), "error": round(pred["cpu_s"] / cpu - 1.0, 4),
                   "status": summary.get("status")}
            rows = [r for r in rows if not (r["scene"] == name and r["scheme"] == scheme)] + [row]
            table.parent.mkdir(parents=True, exist_ok=True)
            with open(table, "w", newline="") as fh:
                w = csv.DictWriter(fh, FIELDS)
                w.writeheader()
                w.writerows(rows)
            print(f"{name} {scheme}: predicted {pred['wall_s']:.1f} s wall / {pred['cpu_s']:.1f} s CPU, "
                  f"measured {wall:.1f} / {cpu:.1f} s ({100 * row['wall_error']:+.1f} / "
                  f"{100 * row['error']:+.1f} %)", flush=True)
    return rows


def page(rows: list[dict]) -> str:
    lines = ["# `pfem-skfem plan` on six unseen scenes", "",
             "Generated by `python validation/verification/plan_unseen.py` (module docstring: the scenes and why "
             "they are unseen). For each scene, the plan's calibration segments and then the two "
             "whole runs, one after the other in one process: predicted against measured wall and CPU "
             f"time (bound ±{100 * BOUND:.0f} % on each; the plan's wall time is its CPU time at the "
             "wall/CPU ratio of its own calibration), and whether the recommended scheme is the faster "
             "one where the measured runs differ by more than 25 %.", "",
             "| scene | scheme | revision | steps predicted (measured) | particles at the end predicted (measured) "
             "| wall s measured | predicted | error | CPU s measured | predicted | error | status |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    wall_known = [r for r in rows if r.get("wall_error") not in (None, "")]
    for r in rows:
        w = (f"{float(r['wall_s']):.1f} | {float(r['wall_s_predicted']):.1f} | {100 * float(r['wall_error']):+.1f} %"
             if r in wall_known else "– | – | –")
        lines.append(f"| {r['scene']} | {r['scheme']} | {r['revision']} | {r['steps_predicted']} ({r['steps']}) | "
                     f"{r['particles_end_predicted']} ({r['particles_end']}) | {w} | {float(r['cpu_s']):.1f} | "
                     f"{float(r['cpu_s_predicted']):.1f} | {100 * float(r['error']):+.1f} % | {r['status']} |")
    for label, key, these in (("wall", "wall_error", wall_known), ("CPU", "error", rows)):
        ok = [r for r in these if abs(float(r[key])) <= BOUND]
        lines += ["", f"{len(ok)} of {len(these)} predictions within {100 * BOUND:.0f} % of the measured {label} time"
                  + (f" (largest error {100 * max(abs(float(r[key])) for r in these):.1f} %)." if these else ".")]
    lines += ["", "## The recommended scheme", "",
              "| scene | measured explicit/implicit (wall time) | predicted | decisive (> 25 %) | right |",
              "|---|---|---|---|---|"]
    by = {}
    for r in rows:
        by.setdefault(r["scene"], {})[r["scheme"]] = r
    right = decisive = 0
    for name, d in by.items():
        if len(d) < 2:
            continue
        # the plan recommends by wall time; rows measured before it predicted one, by CPU time
        key = "wall_s" if all(x.get("wall_error") not in (None, "") for x in d.values()) else "cpu_s"
        m = float(d["explicit"][key]) / float(d["implicit"][key])
        p = float(d["explicit"][f"{key}_predicted"]) / float(d["implicit"][f"{key}_predicted"])
        dec = max(m, 1 / m) > 1.25
        good = (m < 1) == (p < 1) if dec else None
        decisive += dec
        right += bool(good)
        lines.append(f"| {name} | {m:.2f} | {p:.2f} | {'yes' if dec else 'no'} | "
                     f"{'–' if good is None else ('yes' if good else 'no')} |")
    lines += ["", f"Recommendation right in {right} of {decisive} decisive cases."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two scenes over 0.05 mm, nothing written to results")
    ap.add_argument("--out", type=Path, default=Path("runs/plan_unseen"), help="folder of the runs")
    ap.add_argument("--travel", type=float, default=0.3, help="tool travel of each run, mm")
    args = ap.parse_args(argv)
    if args.quick:
        table = args.out / "plan_unseen_quick.csv"
        rows = measure(QUICK, 0.05, args.out, table)
        print(page(rows))
        return 0
    table = RESULTS / "plan_unseen.csv"
    rows = measure(list(SCENES), args.travel, args.out, table)
    (RESULTS / "plan_unseen.md").write_text(page(rows))
    print(page(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
