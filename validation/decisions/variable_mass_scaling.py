"""Variable mass scaling to a target step on the reduced 10 m/s cut (issue 28 item 2).

``[explicit] mass_scaling_target_step = k`` scales the density of every element whose stable step
is below k times the mesh's smallest up to reach it (:mod:`pfem_skfem.integrators.mass_scaling`).
This measures what it buys and what it costs on the reduced cut of ``validation/paper/reduced_cut.py``
(initial spacing 0.025 mm in the cut layer, h_min 0.008 mm) over 0.4 mm of travel (steady window
the second half; ``--quick``: 0.2 mm, window 0.1–0.2 mm), explicit with k = 1, 2, 3, 4, 8, and
implicit (2,500 steps/mm) as the second valid answer. Both guards are set to their largest limit,
1, so that every run finishes and its peaks are measured:

* the steps, the CPU time and its ratio to k = 1's;
* steady F_c, F_f and their change from k = 1;
* the peak of q, the added mass's mean inertial force over the tool force
  (:mod:`pfem_skfem.cutting.run.inertia_guard`), and of the chip's kinetic over the internal energy r;
* the added mass: its largest share of the body's mass over the meshes, and on the last mesh its
  share, the scaled elements and the share of the added mass within max(5 h_min, 2R) of the tip.

A run *changed* the result when it moved a force from k = 1's by more than the implicit run
moves it plus twice the sampling error of the difference (as ``mass_scaling.py`` judges uniform
scaling). The page then states the largest q of a run that changed nothing and the smallest q of
one that did, against the default of ``[explicit] mass_scaling_force_limit``.

    python validation/decisions/variable_mass_scaling.py           # 0.4 mm (~10 min of CPU)
    python validation/decisions/variable_mass_scaling.py --quick   # 0.2 mm

Writes ``validation/results/variable_mass_scaling[_quick].{md,csv}``; rows are cached in
``--out``/rows.json, so an interrupted sweep resumes (delete the file to recompute).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS  # noqa: E402

TARGETS = (1.0, 2.0, 3.0, 4.0, 8.0)


def run_one(travel: float, k: float | None, out: Path) -> dict:
    """One reduced cut at 10 m/s: explicit with target step ``k``, or implicit (``k`` None)."""
    from common import reduced_scene, sampling_error
    from pfem_skfem.cutting import RunFailure, run_scene

    scheme = "implicit" if k is None else "explicit"
    tag = f"{travel:g}_" + ("implicit" if k is None else f"k{k:g}")
    cache = out / "rows.json"
    rows = json.loads(cache.read_text()) if cache.exists() else {}
    if tag in rows:
        return rows[tag]
    scene = reduced_scene(travel)
    scene = scene.replace(output={"plots": False})
    if k is not None:
        scene = scene.replace(scheme={"name": "explicit"},
                              explicit={"mass_scaling_target_step": float(k), "mass_scaling_kinetic_limit": 1.0,
                                        "mass_scaling_force_limit": 1.0})
    tic, cpu = time.perf_counter(), time.process_time()
    try:
        s = run_scene(scene, out / tag, scheme=scheme, progress=False, overwrite=True)
    except RunFailure:
        s = json.loads((out / tag / "summary.json").read_text())
    inertia = s["inertia"]
    var = inertia.get("variable") or {}
    last = var.get("last_mesh") or {}
    row = {"scheme": scheme, "target_step": 1.0 if k is None else k, "status": s["status"],
           "Fc": s["steady"].get("Fc_N_per_mm"), "Ff": s["steady"].get("Ff_N_per_mm"),
           "steps": s["steps"], "time_step_s": s["time_step_s"],
           "cpu_s": time.process_time() - cpu, "wall_s": time.perf_counter() - tic,
           "peak_q": var.get("peak_added_inertia_ratio", 0.0), "peak_r": inertia["peak_chip_kinetic_ratio"],
           "peak_added_fraction": var.get("peak_added_fraction", 0.0),
           "last_added_fraction": last.get("added_fraction", 0.0),
           "last_scaled_elements": last.get("scaled_elements", 0),
           "last_max_factor": last.get("max_factor", 1.0),
           "last_near_tool_fraction": last.get("added_near_tool_fraction", 0.0)}
    if s["status"] == "completed":
        row.update(sampling_error(out / tag, scene))
    rows[tag] = row
    out.mkdir(parents=True, exist_ok=True)
    cache.write_text(json.dumps(rows, indent=1))
    return row


def run(quick: bool, out: Path) -> dict:
    travel = 0.2 if quick else 0.4
    rows = [run_one(travel, k, out) for k in TARGETS] + [run_one(travel, None, out)]
    base, imp = rows[0], rows[-1]
    for r in rows:
        for f in ("Fc", "Ff"):
            r[f"d{f}_pct"] = 100.0 * (r[f] - base[f]) / base[f] if r[f] is not None else None
            se = math.hypot(r.get(f"{f}_se_N_per_mm", 0.0), base.get(f"{f}_se_N_per_mm", 0.0))
            r[f"{f}_bound"] = abs(imp[f] - base[f]) + 2.0 * se
        r["speedup_cpu"] = base["cpu_s"] / r["cpu_s"]
        r["changed"] = r["scheme"] == "explicit" and r["status"] == "completed" and any(
            abs(r[f] - base[f]) > r[f"{f}_bound"] for f in ("Fc", "Ff"))
        print(json.dumps(r), flush=True)
    return {"travel_mm": travel, "rows": rows}


def page(res: dict, quick: bool) -> str:
    from pfem_skfem.cutting.scene.schema import SCHEMA

    limit = SCHEMA["explicit"]["mass_scaling_force_limit"].default
    travel = res["travel_mm"]
    lines = [
        "# Variable mass scaling to a target step: the reduced 10 m/s cut",
        "",
        f"Written by `python validation/decisions/variable_mass_scaling.py{' --quick' if quick else ''}`. "
        f"The reduced cut (h_min 0.008 mm, 10 m/s) over {travel:g} mm, steady window "
        f"{travel / 2:g}–{travel:g} mm; explicit with `[explicit] mass_scaling_target_step` k, both "
        "guards at their largest limit (every run finishes and is measured), and implicit. q: the "
        "peak of the added mass's mean inertial force over the tool force; r: the peak of the chip's "
        "kinetic over the internal energy; added: the largest share of the body's mass added on a "
        "mesh, and on the last mesh the share, the elements scaled, their largest factor and the share "
        "of the added mass near the tool tip. Changed: a force moved from k = 1's by more than the "
        "implicit run's distance plus twice the sampling error.",
        "",
        "| run | k | steps | CPU s | speed-up | F_c (N/mm) | ΔF_c % | F_f (N/mm) | ΔF_f % | q | r | added max | added last | scaled | max f_e | near tool | changed |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in res["rows"]:
        name = "implicit" if r["scheme"] == "implicit" else "explicit"
        lines.append(
            f"| {name} | {r['target_step']:g} | {r['steps']} | {r['cpu_s']:.1f} | {r['speedup_cpu']:.2f} | "
            f"{r['Fc']:.2f} | {r['dFc_pct']:+.2f} | {r['Ff']:.2f} | {r['dFf_pct']:+.2f} | "
            f"{r['peak_q']:.4f} | {r['peak_r']:.2e} | {r['peak_added_fraction']:.3f} | "
            f"{r['last_added_fraction']:.3f} | {r['last_scaled_elements']} | {r['last_max_factor']:.1f} | "
            f"{r['last_near_tool_fraction']:.2f} | {'yes' if r['changed'] else 'no'} |")
    ex = [r for r in res["rows"] if r["scheme"] == "explicit" and r["target_step"] > 1.0]
    ok = [r["peak_q"] for r in ex if not r["changed"]]
    bad = [r["peak_q"] for r in ex if r["changed"]]
    base, imp = res["rows"][0], res["rows"][-1]
    by_q = sorted(ex, key=lambda r: r["peak_q"])
    worst = [max(abs(r["dFc_pct"]), abs(r["dFf_pct"])) for r in by_q]
    ordered = all(b >= a for a, b in zip(worst, worst[1:]))
    lines += [
        "",
        f"The implicit run's distance from k = 1: F_c {100 * (imp['Fc'] - base['Fc']) / base['Fc']:+.2f} %, "
        f"F_f {100 * (imp['Ff'] - base['Ff']) / base['Ff']:+.2f} %.",
        "",
        (f"The largest q of a run that changed no force: {max(ok):.4f}" if ok else
         "Every scaled run changed a force") + "; " +
        (f"the smallest q of one that did: {min(bad):.4f}." if bad else "no scaled run changed a force."),
        ("The force changes are ordered by q (each larger q, a larger largest |ΔF|)." if ordered else
         "The force changes are not ordered by q: a larger q does not come with a larger change, so "
         "what the runs differ by is the remeshing's and the window's noise, not the added mass, "
         "up to the largest q measured here."),
        f"The default `[explicit] mass_scaling_force_limit` is {limit:g}: q is the share of the tool "
        "force that the added mass's mean inertia takes, so the limit is the force error a user "
        "accepts from it, set at half the 2 % of the trade study (`speed_accuracy.md`), not fitted "
        "to these rows; on this cut it would stop " +
        (", ".join(f"k = {r['target_step']:g}" for r in ex if r["peak_q"] > limit) or "no run") + ".",
    ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="0.2 mm instead of 0.4")
    ap.add_argument("--out", default="runs/variable_mass_scaling", help="output folder of the runs")
    ap.add_argument("--no-write", action="store_true")
    a = ap.parse_args(argv)
    res = run(a.quick, Path(a.out) / ("quick" if a.quick else "full"))
    text = page(res, a.quick)
    print(text)
    if not a.no_write:
        name = "variable_mass_scaling" + ("_quick" if a.quick else "")
        RESULTS.mkdir(exist_ok=True)
        (RESULTS / f"{name}.md").write_text(text)
        with open(RESULTS / f"{name}.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(res["rows"][0]))
            w.writeheader()
            w.writerows(res["rows"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
