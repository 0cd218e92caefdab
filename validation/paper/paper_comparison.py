"""Compare full-scale runs with the paper's Tables 4–6 and field maxima (docs/physics.md §8).

Run the paper's case first (hours for the explicit scheme at low speeds), e.g.::

    pfem-skfem run validation/scenes/aisi4340_10.toml --scheme implicit --out runs/aisi4340_10_implicit
    pfem-skfem run validation/scenes/aisi4340_10.toml --scheme explicit --out runs/aisi4340_10_explicit

then::

    python validation/paper/paper_comparison.py runs/aisi4340_10_implicit runs/aisi4340_10_explicit

prints one row per run beside the paper's numbers and writes ``validation/results/paper_comparison.md``
(``--no-write`` to skip). A run that is still going (or was interrupted) is reported with the
travel it reached; its steady force is then over the part of the window it covered.
The paper's computing times are from vectorized MATLAB on a Xeon E5-1660 v3; ours are shown
beside them as a ratio, never as a pass/fail criterion.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import (FIELDS, RESULTS, TABLE4, TABLE5, TABLE6, predict_seconds,  # noqa: E402,F401  (the paper's
                    read_forces, read_summary, speed_model, wall_seconds)       # numbers; old force names)


def row(run_dir: Path) -> dict:
    s = read_summary(run_dir)
    speed = round(s["cutting_speed_m_s"])
    scheme = s["scheme"]
    # runs of 0.5 mm at 20 m/s and above are the paper's Table 5, longer ones Table 4
    paper_t = TABLE5.get(speed) if s["travel_mm"] <= 0.5 + 1e-9 and speed in TABLE5 else TABLE4.get(speed)
    paper_f = TABLE6.get(speed, {}).get(scheme)
    paper_fields = FIELDS.get(speed)
    wall = s["wall_time_s"]
    hours = wall_seconds(wall) / 3600.0
    out = {"run": str(run_dir), "status": s["status"], "scheme": scheme, "speed_m_s": speed,
           "formulation": s.get("formulation", "mixed"),
           "travel_mm": s["travel_mm"], "steps": s["steps"], "wall_h": hours,
           "Fc_N_per_mm": s["steady"].get("Fc_N_per_mm"), "Ff_N_per_mm": s["steady"].get("Ff_N_per_mm"),
           "particles": f"{s['particles_start']}→{s['particles_end']}",
           "max_von_mises_MPa": s["max_von_mises_MPa"], "max_temperature_K": s["max_temperature_K"],
           "max_strain_rate_1_s": s["max_strain_rate_1_s"],
           "newton_per_step": s.get("newton_iterations_per_step"), "wall_s": wall}
    if paper_t:
        i = 0 if scheme == "implicit" else 1
        out["paper_wall_h"] = paper_t[i]
        out["paper_steps"] = paper_t[2 + i]
    if paper_f:
        out["paper_Fc_N_per_mm"], out["paper_Ff_N_per_mm"] = paper_f
    if paper_fields:
        out["paper_fields"] = paper_fields
    return out


def table(rows: list[dict], bars: dict | None = None) -> str:
    """The runs' table; ``bars`` (:func:`common.mesh_error_bars`) puts the mesh error bar
    of the paper's mesh beside the forces and the maximum temperature of a mixed-element run at a
    speed that has a mesh study."""
    from common import with_bar

    bars = bars or {}
    fmt = lambda v, f: "–" if v is None else format(v, f)  # noqa: E731
    lines = ["| run | scheme | V (m/s) | travel (mm) | steps (paper) | wall h (paper) | F_c N/mm (paper) | "
             "F_f N/mm (paper) | max σ_vM MPa | max T K | max ė 1/s | particles |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        pf = r.get("paper_fields", (None, None, None))
        own = bars if r.get("formulation", "mixed") == "mixed" else {}

        def cell(value, paper, key, f):
            return with_bar(f"{fmt(value, f)} ({paper})", own, r["speed_m_s"], r["scheme"], key)
        lines.append(
            f"| {Path(r['run']).name} ({r['status'].split(':')[0]}) | {r['scheme']} | {r['speed_m_s']} | "
            f"{r['travel_mm']:.3f} | {r['steps']} ({r.get('paper_steps', '–')}) | "
            f"{r['wall_h']:.2f} ({r.get('paper_wall_h', '–')}) | "
            f"{cell(r['Fc_N_per_mm'], r.get('paper_Fc_N_per_mm', '–'), 'Fc_N_per_mm', '.1f')} | "
            f"{cell(r['Ff_N_per_mm'], r.get('paper_Ff_N_per_mm', '–'), 'Ff_N_per_mm', '.1f')} | "
            f"{r['max_von_mises_MPa']:.0f} ({fmt(pf[0], '.0f')}) | "
            f"{cell(r['max_temperature_K'], fmt(pf[1], '.0f'), 'max_temperature_K', '.0f')} | "
            f"{r['max_strain_rate_1_s']:.1e} ({fmt(pf[2], '.0e')}) | {r['particles']} |")
    return "\n".join(lines)


def speed_table(rows: list[dict], crossover: float) -> str:
    lines = ["Table 4 (1 mm of travel) predicted from the explicit and implicit runs at one speed "
             "(model in `speed_model`; paper in brackets):", "",
             "| V (m/s) | implicit h (paper) | explicit h (paper) | explicit steps (paper) |",
             "|---|---|---|---|"]
    for r in rows:
        p = r["paper"]
        lines.append(f"| {r['speed_m_s']} | {r['implicit_h']:.2f} ({p[0]}) | {r['explicit_h']:.2f} "
                     f"({p[1]}) | {r['explicit_steps']:.0f} ({p[3]}) |")
    lines += ["", f"Crossover (explicit as fast as implicit): {crossover:.0f} m/s (paper: about 27 m/s)."]
    return "\n".join(lines)


def travel_table(rows: list[dict], bin_mm: float = 0.1) -> str:
    """Mean F_c / F_f (N) of each run per ``bin_mm`` of travel, from its ``forces.csv``: shows
    whether and where the forces reach their steady state."""
    import numpy as np

    series = []
    for r in rows:
        f = read_forces(Path(r["run"]) / "forces.csv")
        series.append((r, f))
    top = max(float(f["travel_mm"].max()) for _, f in series if f["travel_mm"].size) if series else 0.0
    edges = np.arange(0.0, top + 1e-9, bin_mm)
    if edges.size < 2:
        return ""
    head = " | ".join(f"{a:.1f}–{b:.1f}" for a, b in zip(edges[:-1], edges[1:]))
    lines = [f"Mean F_c / F_f (N/mm) per {bin_mm} mm of travel:", "",
             f"| run | {head} |", "|---|" + "---|" * (edges.size - 1)]
    for r, f in series:
        cells = []
        for a, b in zip(edges[:-1], edges[1:]):
            m = (f["travel_mm"] > a) & (f["travel_mm"] <= b)
            cells.append(f"{f['Fc_N_per_mm'][m].mean():.0f} / {f['Ff_N_per_mm'][m].mean():.0f}" if m.any() else "–")
        lines.append(f"| {r['scheme']}, {r['speed_m_s']} m/s | " + " | ".join(cells) + " |")
    return "\n".join(lines)


CSV_COLUMNS = ("run", "status", "scheme", "formulation", "speed_m_s", "travel_mm", "steps", "paper_steps",
               "wall_h", "paper_wall_h", "ms_per_step", "newton_per_step", "Fc_N_per_mm", "paper_Fc_N_per_mm",
               "Ff_N_per_mm", "paper_Ff_N_per_mm", "max_temperature_K", "particles")


def write_csv(rows: list[dict], path: Path) -> None:
    """The rows as CSV (run = the folder's name), for the README's status block and other scripts."""
    import csv

    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_COLUMNS)
        w.writeheader()
        for r in rows:
            v = dict(r, run=Path(r["run"]).name, status=r["status"].split(":")[0],
                     ms_per_step=1e3 * r["wall_h"] * 3600.0 / max(r["steps"], 1))
            w.writerow({k: ("" if v.get(k) is None else (round(v[k], 4) if isinstance(v[k], float) else v[k]))
                        for k in CSV_COLUMNS})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="output folders of runs (with summary.json)")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args(argv)
    from common import mesh_error_bars

    rows = [row(Path(r)) for r in args.runs]
    bars = mesh_error_bars()
    text = table(rows, bars)
    if any((float(r["speed_m_s"]), r["scheme"], "Fc_N_per_mm") in bars for r in rows):
        text += ("\n\n±: the mesh error bar of the paper's mesh, relative, from the mesh-convergence study "
                 "of the same cut (`validation/results/converged_reference.md`): a difference from the "
                 "paper smaller than it is not resolved by the mesh.")
    per_travel = travel_table(rows)
    if per_travel:
        text += "\n\n" + per_travel
    by_scheme = {}
    for r in rows:
        # the paper's element is the mixed one: other formulations are shown, not modelled
        if r["travel_mm"] > 0 and r["steps"] > 0 and r["formulation"] == "mixed":
            by_scheme.setdefault((r["speed_m_s"], r["scheme"]), r)
    # the model is fitted to one pair at the same speed: the paper's reference 10 m/s if present
    pairs = sorted(v for (v, scheme) in by_scheme if scheme == "explicit" and (v, "implicit") in by_scheme)
    if pairs:
        v = 10 if 10 in pairs else pairs[0]
        text += "\n\n" + speed_table(*speed_model(by_scheme[(v, "explicit")], by_scheme[(v, "implicit")]))
    print(text)
    if not args.no_write:
        (RESULTS).mkdir(exist_ok=True)
        (RESULTS / "paper_comparison.md").write_text(text + "\n")
        write_csv(rows, RESULTS / "paper_comparison.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
