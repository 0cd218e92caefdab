"""Which physics each output needs (issue 15 item 3): the reduced cut with each switch turned off.

For each cutting speed, the reduced cut of ``reduced_cut.py`` (the paper's scene on the coarse
mesh, explicit) runs with the full physics and with one simplification at a time:

* ``adiabatic`` — ``[physics] conduction = false``: the plastic heat is generated but not conducted;
* ``isothermal`` — ``[physics] thermal = false``: no heat at all (the flow stress at room temperature);
* ``rate_independent`` — ``[physics] rate_dependent = false``: no Johnson-Cook rate term;
* ``isothermal_rate_independent`` — both, the cheapest model;
* ``friction_0.1``, ``friction_0.3`` — ``[tool] friction`` μ = 0.1, 0.3 on the rake and flank faces,
  against the paper's frictionless tool: the other way round, the error of modelling a cut whose
  real interface has that friction as frictionless (and what the friction costs).

Each output (steady F_c and F_f over the second half of the travel, maximum temperature, chip
thickness) is compared with the full-physics run of the same speed and mesh: this is the
*modelling* error of the simplification, apart from the discretization error (which
``converged_reference.py`` measures). The page gives the change of every output, the wall and CPU
time, and a verdict per output: a switch "may be dropped" for an output when the change is within
the tolerance (default 1 %).

Usage::

    python validation/decisions/physics_need.py                 # 10 and 27 m/s, 0.4 mm (about 20 min)
    python validation/decisions/physics_need.py --quick         # 10 m/s, 0.1 mm, three variants (the test's)
    python validation/decisions/physics_need.py --speeds 1 10 27 --travel 0.4

Writes ``validation/results/physics_need.md`` and ``.csv`` (unless ``--no-write``; ``--quick``
writes nothing unless ``--out-page`` is given) and the runs under ``--out``
(default ``runs/physics_need``).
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

#: each variant's overrides of the scene, by section; "full" is the paper's model
VARIANTS = {
    "full": {},
    "adiabatic": {"physics": {"conduction": False}},
    "isothermal": {"physics": {"thermal": False}},
    "rate_independent": {"physics": {"rate_dependent": False}},
    "isothermal_rate_independent": {"physics": {"thermal": False, "rate_dependent": False}},
    "friction_0.1": {"tool": {"friction": 0.1}},
    "friction_0.3": {"tool": {"friction": 0.3}},
}
#: the variants of ``--quick`` (tests/test_physics_need.py)
QUICK_VARIANTS = ("full", "adiabatic", "friction_0.3")
OUTPUTS = (("Fc_N_per_mm", "F_c (N/mm)"), ("Ff_N_per_mm", "F_f (N/mm)"),
           ("max_temperature_K", "T_max (K)"), ("chip_thickness_mm", "chip thickness (mm)"))


def run(speeds=(10.0, 27.0), travel: float = 0.4, scheme: str = "explicit",
        out: str | Path = "runs/physics_need", progress: bool = False, variants=None) -> list[dict]:
    """One row per (speed, variant): the measured outputs, wall and CPU time. ``variants``: names
    of :data:`VARIANTS` (default all, "full" first)."""
    from pfem_skfem.cutting import run_scene
    from common import reduced_scene

    # a short cut first, so that no variant's time includes loading the compiled kernels
    run_scene(reduced_scene(0.005), Path(out) / "warm_up", scheme=scheme, progress=False, overwrite=True)
    rows = []
    for speed in speeds:
        for name in variants or VARIANTS:
            overrides = VARIANTS[name]
            sc = reduced_scene(travel, speed=float(speed))
            sc = sc.replace(**overrides)
            tic, cpu = time.perf_counter(), time.process_time()
            s = run_scene(sc, Path(out) / f"{speed:g}_{name}", scheme=scheme, progress=progress, overwrite=True)
            steady = s.get("steady") or {}
            rows.append({"speed_m_s": float(speed), "variant": name, "scheme": scheme, "travel_mm": travel,
                         "status": s["status"], "steps": s["steps"],
                         "Fc_N_per_mm": steady.get("Fc_N_per_mm"), "Ff_N_per_mm": steady.get("Ff_N_per_mm"),
                         "max_temperature_K": s.get("max_temperature_K"),
                         "chip_thickness_mm": (s.get("chip") or {}).get("thickness_mm"),
                         "wall_s": time.perf_counter() - tic, "cpu_s": time.process_time() - cpu})
    return rows


def changes(rows: list[dict]) -> list[dict]:
    """Each row's relative change of every output against the full-physics row of its speed
    ((variant − full)/full; for the temperature, of the rise above the room temperature 293 K)."""
    full = {r["speed_m_s"]: r for r in rows if r["variant"] == "full"}
    out = []
    for r in rows:
        ref = full.get(r["speed_m_s"])
        ch = {}
        for key, _ in OUTPUTS:
            a, b = r.get(key), (ref or {}).get(key)
            if a is None or b is None:
                ch[key] = None
            elif key == "max_temperature_K":
                ch[key] = (a - b) / (b - 293.0)
            else:
                ch[key] = (a - b) / b
        # CPU time, not wall: the studies share a loaded machine
        ch["cost"] = r["cpu_s"] / ref["cpu_s"] if ref else None
        out.append({**r, "change": ch})
    return out


def page(rows: list[dict], tol: float, command: str) -> str:
    """The Markdown page: one table per speed and the verdict table."""
    rows = changes(rows)
    P = ["# Which physics each output needs", "",
         f"Generated by `{command}` (the reduced cut of `reduced_cut.py`: the paper's scene on the coarse "
         f"mesh, h_min 0.008 mm, {rows[0]['scheme']}, {rows[0]['travel_mm']:g} mm, steady values over the "
         "second half). Changes are against the full-physics run of the same speed and mesh: the modelling "
         "error of each simplification, apart from the mesh error. The temperature's change is that of its "
         "rise above 293 K. CPU times of one process, measured with other jobs on the machine.", ""]
    pct = lambda v: "–" if v is None else f"{100 * v:+.1f} %"  # noqa: E731
    num = lambda v, p: "–" if v is None else f"{v:.{p}f}"  # noqa: E731
    for speed in sorted({r["speed_m_s"] for r in rows}):
        P += [f"## {speed:g} m/s", "",
              "| physics | F_c (N/mm) | F_f (N/mm) | T_max (K) | chip (mm) | steps | CPU (s) | CPU vs full |",
              "|---|---|---|---|---|---|---|---|"]
        for r in rows:
            if r["speed_m_s"] != speed:
                continue
            c = r["change"]
            P.append(f"| {r['variant']} | {num(r['Fc_N_per_mm'], 1)} ({pct(c['Fc_N_per_mm'])}) | "
                     f"{num(r['Ff_N_per_mm'], 1)} ({pct(c['Ff_N_per_mm'])}) | "
                     f"{num(r['max_temperature_K'], 0)} ({pct(c['max_temperature_K'])}) | "
                     f"{num(r['chip_thickness_mm'], 3)} ({pct(c['chip_thickness_mm'])}) | "
                     f"{r['steps']} | {r['cpu_s']:.0f} | {num(c['cost'], 2)} |")
        P.append("")
    P += [f"## Verdict: may the switch be dropped for this output (|change| ≤ {100 * tol:g} %)?", "",
          "| speed | physics | " + " | ".join(label for _, label in OUTPUTS) + " | CPU vs full |",
          "|---|---|" + "---|" * (len(OUTPUTS) + 1)]
    for r in rows:
        if r["variant"] == "full":
            continue
        c = r["change"]
        cells = ["–" if c[k] is None else ("yes" if abs(c[k]) <= tol else "no") + f" ({pct(c[k])})"
                 for k, _ in OUTPUTS]
        P.append(f"| {r['speed_m_s']:g} | {r['variant']} | " + " | ".join(cells) + f" | {num(c['cost'], 2)} |")
    P += ["", "## What it means", ""]
    from pfem_skfem.material import AISI_4340

    t_melt = AISI_4340.T_melt
    for r in rows:
        T = r.get("max_temperature_K")
        if T is not None and T > t_melt:
            P.append(f"- {r['variant']} at {r['speed_m_s']:g} m/s: T_max {T:.0f} K is above the melt temperature "
                     f"{t_melt:g} K, where the Johnson-Cook strength is zero: without conduction the plastic heat of "
                     "where it is generated is not carried away.")
    kept = [(r["speed_m_s"], r["variant"]) for r in rows if r["variant"] != "full"
            and all(r["change"][k] is not None and abs(r["change"][k]) <= tol for k in ("Fc_N_per_mm", "Ff_N_per_mm"))]
    if kept:
        P.append("- Within the tolerance in both forces: " + ", ".join(f"{v} at {s:g} m/s" for s, v in kept) + ".")
    else:
        P.append(f"- No simplification keeps both forces within {100 * tol:g} % at any speed measured: "
                 "the cut needs the heat equation with conduction and the rate term, as the paper models it.")
    for r in rows:
        if r["variant"].startswith("friction_"):
            c = r["change"]
            P.append(f"- {r['variant']} at {r['speed_m_s']:g} m/s (μ = {r['variant'].split('_')[1]} against the "
                     f"frictionless tool): F_c {pct(c['Fc_N_per_mm'])}, F_f {pct(c['Ff_N_per_mm'])}; this is the "
                     "error of a frictionless model of a cut with that friction, not a simplification of the "
                     "paper's frictionless cut. The frictional work is not a heat source of the model (only "
                     "the plastic work is, docs/physics.md), so its temperatures are those of a cut whose "
                     "friction heats nothing.")
    P += ["", "Every switch is a scene key: `[physics]` `thermal`, `conduction`, `rate_dependent`, and "
          "`[tool]` `friction`."]
    return "\n".join(P) + "\n"


def read_rows(path: Path) -> list[dict]:
    """The rows of a ``--json`` output (a list of rows) or of a CSV written by :func:`write_csv`."""
    if path.suffix != ".csv":
        return json.loads(path.read_text())
    rows = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            row = {}
            for k, v in r.items():
                if k in ("variant", "scheme", "status"):
                    row[k] = v
                elif k == "steps":
                    row[k] = int(v)
                else:
                    row[k] = float(v) if v not in ("", "None") else None
            rows.append(row)
    return rows


def remeasure_chips(rows: list[dict], out: Path) -> int:
    """Measure the chip thickness of every row whose run (``out/<speed>_<variant>``) left a
    checkpoint again, by the current :func:`pfem_skfem.cutting.run.chip.chip_thickness`, in place;
    the number of rows measured."""
    from pfem_skfem.cutting.run.chip import chip_of_checkpoint

    n = 0
    for r in rows:
        run_dir = out / f"{r['speed_m_s']:g}_{r['variant']}"
        if (run_dir / "checkpoint.npz").is_file() and (run_dir / "scene.toml").is_file():
            r["chip_thickness_mm"] = chip_of_checkpoint(run_dir)["thickness_mm"]
            n += 1
    return n


def write_csv(rows: list[dict], path: Path) -> None:
    cols = ["speed_m_s", "variant", "scheme", "travel_mm", "status", "steps", "Fc_N_per_mm", "Ff_N_per_mm",
            "max_temperature_K", "chip_thickness_mm", "wall_s", "cpu_s"]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k) for k in cols})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10 m/s, 0.1 mm, the variants QUICK_VARIANTS")
    ap.add_argument("--speeds", type=float, nargs="+", default=None)
    ap.add_argument("--travel", type=float, default=None)
    ap.add_argument("--tolerance", type=float, default=1.0, help="percent (default 1)")
    ap.add_argument("--out", default="runs/physics_need")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--reread", metavar="FILE",
                    help="the page again from the rows of a --json run's output or of physics_need.csv; "
                         "the chip thickness of a row whose run folder is under --out is measured "
                         "again there by the current code (its checkpoint.npz)")
    args = ap.parse_args(argv)
    speeds = args.speeds or ([10.0] if args.quick else [10.0, 27.0])
    travel = args.travel or (0.1 if args.quick else 0.4)
    if args.reread:
        rows = read_rows(Path(args.reread))
        remeasure_chips(rows, Path(args.out))
        speeds, travel = sorted({r["speed_m_s"] for r in rows}), rows[0]["travel_mm"]
    else:
        rows = run(speeds, travel, out=args.out, progress=not args.json,
                   variants=QUICK_VARIANTS if args.quick else None)
    command = "python validation/decisions/physics_need.py" + (" --quick" if args.quick else "") + (
        f" --speeds {' '.join(f'{s:g}' for s in speeds)}" if args.speeds else "") + (
        f" --travel {travel:g}" if args.travel else "")
    text = page(rows, args.tolerance / 100.0, command)
    if not args.no_write and not args.quick:
        (RESULTS / "physics_need.md").write_text(text)
        write_csv(rows, RESULTS / "physics_need.csv")
    print(json.dumps(changes(rows), indent=1, default=str) if args.json else text)
    return 0 if all(r["status"] == "completed" for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
