"""Compare full-scale runs with the paper's Tables 4–6 and field maxima (docs/physics.md §8).

Run the paper's case first (hours for the explicit scheme at low speeds), e.g.::

    pfem-skfem run validation/scenes/aisi4340_10.toml --scheme implicit --out runs/aisi4340_10_implicit
    pfem-skfem run validation/scenes/aisi4340_10.toml --scheme explicit --out runs/aisi4340_10_explicit

then::

    python validation/paper_comparison.py runs/aisi4340_10_implicit runs/aisi4340_10_explicit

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
sys.path.insert(0, str(HERE))

from legacy_names import read_forces, read_summary  # noqa: E402  (runs made before the rename)

#: Table 4 (1 mm of travel): computing time (h) and steps, implicit / explicit, per speed (m/s)
TABLE4 = {1: (0.96, 37.47, 2500, 2199931), 3: (0.88, 11.80, 2500, 754218),
          5: (0.87, 6.74, 2500, 441179), 7: (0.88, 5.40, 2500, 331578),
          10: (0.87, 3.53, 2500, 230956), 13: (0.88, 2.73, 2500, 176825),
          15: (0.87, 2.18, 2500, 145634), 17: (0.89, 2.11, 2500, 128194),
          20: (0.97, 1.70, 2500, 110751)}
#: Table 5 (0.5 mm of travel): computing time (h) and steps, implicit / explicit, per speed (m/s)
TABLE5 = {20: (0.43, 0.57, 1250, 49415), 23: (0.42, 0.51, 1250, 45725), 25: (0.46, 0.50, 1250, 43456),
          26: (0.43, 0.43, 1250, 39278), 27: (0.45, 0.41, 1250, 38348),
          28: (0.43, 0.40, 1250, 37967), 29: (0.44, 0.38, 1250, 36719), 30: (0.43, 0.33, 1250, 33430)}
#: Table 6: steady cutting / feed force (N), implicit and explicit, per speed (m/s)
TABLE6 = {1: {"implicit": (195.5, 45.4), "explicit": (192.0, 45.2)},
          3: {"implicit": (181.9, 55.1), "explicit": (180.4, 53.9)},
          5: {"implicit": (180.0, 58.7), "explicit": (179.2, 57.1)},
          7: {"implicit": (179.8, 60.2), "explicit": (179.2, 58.5)},
          10: {"implicit": (180.2, 61.3), "explicit": (179.7, 59.6)},
          13: {"implicit": (180.6, 61.7), "explicit": (180.2, 60.1)},
          15: {"implicit": (180.7, 62.0), "explicit": (180.4, 60.2)},
          17: {"implicit": (180.1, 62.3), "explicit": (180.7, 60.4)},
          20: {"implicit": (181.2, 62.3), "explicit": (180.9, 60.7)}}
#: field maxima quoted in docs/physics.md §8: von Mises (MPa), temperature (K), strain rate (1/s)
FIELDS = {1: (1377.0, 686.0, 5e4), 10: (1344.0, 920.0, 7e5)}


def wall_seconds(wall: dict) -> float:
    """Wall time of a run (s): its ``total``, or the sum of the phases if that is larger.

    The phases are timed inside the loop and always carried across a resume; ``total`` of runs
    started before the resume accounting was fixed misses the segments before a resume, so it
    can be the smaller of the two."""
    phases = sum(v for k, v in wall.items() if k != "total")
    return max(wall.get("total", 0.0), phases)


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
    """The runs' table; ``bars`` (:func:`mesh_error_bar.mesh_error_bars`) puts the mesh error bar
    of the paper's mesh beside the forces and the maximum temperature of a mixed-element run at a
    speed that has a mesh study."""
    from mesh_error_bar import with_bar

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


def speed_model(explicit: dict, implicit: dict) -> tuple[list[dict], float]:
    """Table 4 predicted from one explicit and one implicit run at the same speed V₀.

    Per mm of travel, an explicit run takes ``steps(V) = steps(V₀)·V₀/V`` steps (its stable step is
    set by the mesh, not by the speed), each costing what it cost at V₀ (solve + contact), plus
    remeshing and output, which are paid per mm; an implicit run takes the same 2500 steps per mm at
    every speed, so its time per mm is taken as constant. Both assume the mesh (particle count)
    does not depend on the speed. Returns the rows for the paper's speeds and the crossover speed
    where the two times are equal.
    """
    v0, per_step_e, steps_mm_e0, fixed_mm_e, implicit_mm = _model_terms(explicit, implicit)
    rows = []
    for v, paper in sorted(TABLE4.items()):
        steps_e = steps_mm_e0 * v0 / v
        rows.append({"speed_m_s": v, "implicit_h": implicit_mm / 3600.0,
                     "explicit_h": (per_step_e * steps_e + fixed_mm_e) / 3600.0,
                     "explicit_steps": steps_e, "paper": paper})
    crossover = per_step_e * steps_mm_e0 * v0 / max(implicit_mm - fixed_mm_e, 1e-30)
    return rows, crossover


def _model_terms(explicit: dict, implicit: dict):
    """(V₀, explicit s per step, explicit steps per mm at V₀, explicit remesh + output s per mm,
    implicit s per mm) of the measured pair, the terms of :func:`speed_model`."""
    v0 = explicit["speed_m_s"]
    if implicit["speed_m_s"] != v0:
        raise ValueError("the speed model needs an explicit and an implicit run at the same speed")
    we, wi = explicit["wall_s"], implicit["wall_s"]
    per_step_e = (we["solve"] + we.get("contact", 0.0)) / explicit["steps"]
    steps_mm_e0 = explicit["steps"] / explicit["travel_mm"]
    fixed_mm_e = (we.get("remesh", 0.0) + we.get("output", 0.0)) / explicit["travel_mm"]
    return v0, per_step_e, steps_mm_e0, fixed_mm_e, wall_seconds(wi) / implicit["travel_mm"]


def predict_seconds(explicit: dict, implicit: dict, speed: float, travel_mm: float) -> tuple[float, float]:
    """The model of :func:`speed_model` at any ``speed`` (m/s) and ``travel_mm``: the predicted wall
    time (s) of an (implicit, explicit) run, from the pair ``explicit``, ``implicit`` measured at one
    speed (same keys as for :func:`speed_model`). A predictor only: ``validation/paper_tables.py``
    checks it against the measured rows."""
    v0, per_step_e, steps_mm_e0, fixed_mm_e, implicit_mm = _model_terms(explicit, implicit)
    return implicit_mm * travel_mm, (per_step_e * steps_mm_e0 * v0 / speed + fixed_mm_e) * travel_mm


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
    from mesh_error_bar import mesh_error_bars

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
        (HERE / "results").mkdir(exist_ok=True)
        (HERE / "results" / "paper_comparison.md").write_text(text + "\n")
        write_csv(rows, HERE / "results" / "paper_comparison.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
