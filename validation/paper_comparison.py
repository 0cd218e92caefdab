"""Compare full-scale runs with the paper's Tables 4–6 and field maxima (DESIGN.md §8).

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
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: Table 4 (1 mm of travel): computing time (h) and steps, implicit / explicit, per speed (m/s)
TABLE4 = {1: (0.96, 37.47, 2500, 2199931), 3: (0.88, 11.80, 2500, 754218),
          5: (0.87, 6.74, 2500, 441179), 7: (0.88, 5.40, 2500, 331578),
          10: (0.87, 3.53, 2500, 230956), 13: (0.88, 2.73, 2500, 176825),
          15: (0.87, 2.18, 2500, 145634), 17: (0.89, 2.11, 2500, 128194),
          20: (0.97, 1.70, 2500, 110751)}
#: Table 6: steady cutting / feed force (N), implicit and explicit, per speed (m/s); only the
#: 10 m/s row is quoted in DESIGN.md, other rows are left for the reader to fill from the paper
TABLE6 = {10: {"implicit": (180.2, 61.3), "explicit": (179.7, 59.6)}}
#: field maxima quoted in DESIGN.md §8: von Mises (MPa), temperature (K), strain rate (1/s)
FIELDS = {1: (1377.0, 686.0, 5e4), 10: (1344.0, 920.0, 7e5)}


def row(run_dir: Path) -> dict:
    s = json.loads((run_dir / "summary.json").read_text())
    speed = round(s["cutting_speed_m_s"])
    scheme = s["scheme"]
    paper_t = TABLE4.get(speed)
    paper_f = TABLE6.get(speed, {}).get(scheme)
    paper_fields = FIELDS.get(speed)
    wall = s["wall_time_s"]
    # a run still going (summary from its last checkpoint) has no total yet: sum of the phases
    hours = wall.get("total", sum(wall.values())) / 3600.0
    out = {"run": str(run_dir), "status": s["status"], "scheme": scheme, "speed_m_s": speed,
           "travel_mm": s["travel_mm"], "steps": s["steps"], "wall_h": hours,
           "Fc_N": s["steady"].get("Fc_N"), "Ff_N": s["steady"].get("Ff_N"),
           "particles": f"{s['particles_start']}→{s['particles_end']}",
           "max_von_mises_MPa": s["max_von_mises_MPa"], "max_temperature_K": s["max_temperature_K"],
           "max_strain_rate_1_s": s["max_strain_rate_1_s"],
           "newton_per_step": s.get("newton_iterations_per_step")}
    if paper_t:
        i = 0 if scheme == "implicit" else 1
        out["paper_wall_h"] = paper_t[i]
        out["paper_steps"] = paper_t[2 + i]
    if paper_f:
        out["paper_Fc_N"], out["paper_Ff_N"] = paper_f
    if paper_fields:
        out["paper_fields"] = paper_fields
    return out


def table(rows: list[dict]) -> str:
    fmt = lambda v, f: "–" if v is None else format(v, f)  # noqa: E731
    lines = ["| run | scheme | V (m/s) | travel (mm) | steps (paper) | wall h (paper) | F_c N (paper) | "
             "F_f N (paper) | max σ_vM MPa | max T K | max ė 1/s | particles |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        pf = r.get("paper_fields", (None, None, None))
        lines.append(
            f"| {Path(r['run']).name} ({r['status'].split(':')[0]}) | {r['scheme']} | {r['speed_m_s']} | "
            f"{r['travel_mm']:.3f} | {r['steps']} ({r.get('paper_steps', '–')}) | "
            f"{r['wall_h']:.2f} ({r.get('paper_wall_h', '–')}) | {fmt(r['Fc_N'], '.1f')} "
            f"({r.get('paper_Fc_N', '–')}) | {fmt(r['Ff_N'], '.1f')} ({r.get('paper_Ff_N', '–')}) | "
            f"{r['max_von_mises_MPa']:.0f} ({fmt(pf[0], '.0f')}) | {r['max_temperature_K']:.0f} "
            f"({fmt(pf[1], '.0f')}) | {r['max_strain_rate_1_s']:.1e} ({fmt(pf[2], '.0e')}) | "
            f"{r['particles']} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="output folders of runs (with summary.json)")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args(argv)
    rows = [row(Path(r)) for r in args.runs]
    text = table(rows)
    print(text)
    if not args.no_write:
        (HERE / "results").mkdir(exist_ok=True)
        (HERE / "results" / "paper_comparison.md").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
