"""Does the Newton correction test change the answer? The reduced implicit cut at three values.

Issue 11 item 3: the implicit step's convergence test (Eqs. 63–64) has a residual half
(‖R‖ ≤ TOL · scale) and a correction half (‖Δū‖ ≤ TOL ‖ū‖, ‖Δp‖ ≤ TOL ‖p‖). The residual half stays
at ``[implicit] tolerance`` = 1e-4; this script runs the reduced 10 m/s cut of
``paper/reduced_cut.py`` (0.2 mm with ``--quick``, 0.4 mm otherwise) with ``[implicit]
correction_tolerance`` = 1e-4, 1e-3 and 1e-2 and reports the steady forces, their change against
1e-4, the Newton iterations per step and the wall and CPU time of each run. The scene default may
be looser than 1e-4 only where the forces move by less than 0.5 % (the issue's bound).

    python validation/decisions/newton_tolerance.py --quick      # 3 runs of 0.2 mm (minutes)

Writes ``validation/results/newton_tolerance.{md,csv}`` (unless ``--no-write``).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS  # noqa: E402

from common import reduced_scene  # noqa: E402

VALUES = (1e-4, 1e-3, 1e-2)
COLUMNS = ("correction_tolerance", "Fc", "Ff", "dFc_pct", "dFf_pct", "newton_per_step", "steps",
           "wall_s", "cpu_s")


def run(quick: bool = False, out: str | Path = "runs/newton_tolerance", values=VALUES) -> dict:
    """Run the reduced implicit cut once per correction tolerance; return the rows."""
    from pfem_skfem.cutting import run_scene

    travel = 0.2 if quick else 0.4
    rows = []
    for tol in values:
        scene = reduced_scene(travel).replace(implicit={"tolerance": 1e-4, "correction_tolerance": tol})
        cpu0 = time.process_time()
        s = run_scene(scene, Path(out) / f"correction_{tol:g}", scheme="implicit", overwrite=True)
        cpu = time.process_time() - cpu0
        # the steady keys' names carry the unit (Fc_..., Ff_...): take them by their prefix
        fc = next(v for k, v in s["steady"].items() if k.startswith("Fc"))
        ff = next(v for k, v in s["steady"].items() if k.startswith("Ff"))
        rows.append({"correction_tolerance": tol, "Fc": fc, "Ff": ff,
                     "newton_per_step": s["newton_iterations_per_step"], "steps": s["steps"],
                     "wall_s": s["wall_time_s"]["total"], "cpu_s": cpu})
    ref = rows[0]
    for r in rows:
        r["dFc_pct"] = 100.0 * (r["Fc"] - ref["Fc"]) / ref["Fc"]
        r["dFf_pct"] = 100.0 * (r["Ff"] - ref["Ff"]) / ref["Ff"]
    return {"travel_mm": travel, "residual_tolerance": 1e-4, "rows": rows}


def write(res: dict, folder: Path = RESULTS) -> None:
    """``newton_tolerance.csv`` (every column) and ``.md`` (the table and how it was made)."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "newton_tolerance.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for r in res["rows"]:
            w.writerow({k: r[k] for k in COLUMNS})
    lines = [
        "# Newton correction tolerance: forces and cost",
        "",
        f"Reduced 10 m/s implicit cut ({res['travel_mm']} mm of travel, `validation/paper/reduced_cut.py`'s "
        f"mesh), residual tolerance {res['residual_tolerance']:g} kept; only `[implicit] "
        "correction_tolerance` changes. Changes are against 1e-4. Written by "
        "`python validation/decisions/newton_tolerance.py" + (" --quick" if res["travel_mm"] < 0.3 else "") + "`.",
        "",
        "| correction tol | F_c (N/mm) | F_f (N/mm) | ΔF_c (%) | ΔF_f (%) | Newton it./step | steps | wall (s) | CPU (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in res["rows"]:
        lines.append(f"| {r['correction_tolerance']:g} | {r['Fc']:.3f} | {r['Ff']:.3f} | "
                     f"{r['dFc_pct']:+.4f} | {r['dFf_pct']:+.4f} | {r['newton_per_step']:.2f} | "
                     f"{r['steps']} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} |")
    (folder / "newton_tolerance.md").write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.2 mm of travel instead of 0.4")
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    ap.add_argument("--no-write", action="store_true", help="do not write validation/results")
    ap.add_argument("--out", default="runs/newton_tolerance")
    a = ap.parse_args(argv)
    res = run(a.quick, a.out)
    if not a.no_write:
        write(res)
    if a.json:
        print(json.dumps(res, indent=2))
    else:
        for r in res["rows"]:
            print(f"correction {r['correction_tolerance']:g}: F_c {r['Fc']:.3f} ({r['dFc_pct']:+.4f} %), "
                  f"F_f {r['Ff']:.3f} ({r['dFf_pct']:+.4f} %), {r['newton_per_step']:.2f} it/step, "
                  f"{r['wall_s']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
