"""The results table of a study, rebuilt from its case folders alone; and the cost estimate of a case.

One row per case: state (and the named cause of a failure), steps, Newton and thermal iterations
per step, wall time per phase, CPU time, particles, steady F_c and F_f, field maxima. Written as
``results.csv`` and ``results.md`` in the study folder.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

from ..planning import estimate
from ..run import read_failure
from .case import adopted_row, case_state, read_case

__all__ = ["collect", "write_tables", "estimate_case", "read_table", "COLUMNS"]

COLUMNS = ("case", "scheme", "speed_m_s", "overrides", "state", "travel_mm", "steps",
           "newton_per_step", "thermal_per_step", "wall_s", "solve_s", "contact_s", "remesh_s",
           "output_s", "cpu_s", "particles_start", "particles_end", "Fc_N_per_mm",
           "Ff_N_per_mm", "max_temperature_K", "max_von_mises_MPa", "max_strain_rate_1_s", "cause", "revision")

def estimate_case(scene, scheme: str) -> dict:
    """Steps and wall time of a case from the cost model of :func:`~pfem_skfem.cutting.planning.estimate` (one
    single-threaded worker): ``{"estimated_steps", "estimated_wall_s"}``. A guide for ordering and
    planning (``--dry-run``), not a measurement."""
    est = estimate(scene, scheme)
    return {"estimated_steps": int(est.steps), "estimated_wall_s": float(est.wall_s)}


def read_table(path: str | Path) -> list[dict]:
    """The rows of a ``results.csv`` as written by :func:`write_tables`: numbers as numbers, empty
    cells as None."""
    rows = []
    with open(path, newline="") as fh:
        for raw in csv.DictReader(fh):
            row = {}
            for key, text in raw.items():
                if text is None or text == "":
                    row[key] = None
                    continue
                try:
                    value = float(text)
                except ValueError:
                    row[key] = text
                    continue
                row[key] = int(value) if key in ("steps", "particles_start", "particles_end") else value
            rows.append(row)
    return rows


def _row(case_dir: Path) -> dict:
    meta = read_case(case_dir)
    adopted = adopted_row(case_dir)
    if adopted is not None and case_state(case_dir) == "done" and not (case_dir / "run").is_dir():
        row = {k: adopted[0].get(k) for k in COLUMNS}
        row["state"], row["adopted_from"] = "done", adopted[1]
        return row
    try:
        s = json.loads((case_dir / "run" / "summary.json").read_text())
    except (OSError, ValueError):
        s = {}
    wall = s.get("wall_time_s", {})
    steady = s.get("steady", {}) or {}
    state = case_state(case_dir)
    cause = meta.get("failure")
    if state == "failed" and not cause:
        try:
            record = read_failure(case_dir / "run")
        except OSError:
            record = None
        cause = None if record is None else record[1]
    return {
        "case": meta.get("name", case_dir.name), "scheme": meta.get("scheme"),
        "speed_m_s": s.get("cutting_speed_m_s"),
        "overrides": " ".join(f"{k}={v}" for k, v in meta.get("overrides", {}).items()),
        "state": state, "travel_mm": s.get("travel_mm"), "steps": s.get("steps"),
        "newton_per_step": s.get("newton_iterations_per_step"),
        "thermal_per_step": s.get("thermal_iterations_per_step"),
        "wall_s": wall.get("total"), "solve_s": wall.get("solve"), "contact_s": wall.get("contact"),
        "remesh_s": wall.get("remesh"), "output_s": wall.get("output"), "cpu_s": s.get("cpu_time_s") or meta.get("cpu_s"),
        "particles_start": s.get("particles_start"), "particles_end": s.get("particles_end"),
        "Fc_N_per_mm": steady.get("Fc_N_per_mm"), "Ff_N_per_mm": steady.get("Ff_N_per_mm"),
        "max_temperature_K": s.get("max_temperature_K"), "max_von_mises_MPa": s.get("max_von_mises_MPa"),
        "max_strain_rate_1_s": s.get("max_strain_rate_1_s"), "cause": cause,
        "revision": meta.get("revision"),
    }


def collect(folder: str | Path) -> list[dict]:
    """One row per case folder of the study folder, in name order."""
    cases = Path(folder) / "cases"
    if not cases.is_dir():
        return []
    return [_row(d) for d in sorted(cases.iterdir()) if (d / "case.json").is_file()]


def _fmt(value) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def write_tables(folder: str | Path, rows: list[dict]) -> None:
    """``results.csv`` (every column) and ``results.md`` (the columns a reader compares)."""
    folder = Path(folder)
    with open(folder / "results.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r[k]) for k in COLUMNS})
    cols = ("case", "state", "steps", "newton_per_step", "wall_s", "cpu_s", "particles_end",
            "Fc_N_per_mm", "Ff_N_per_mm", "max_temperature_K")
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c)) for c in cols) + " |")
    adopted = [r for r in rows if r.get("adopted_from")]
    if adopted:
        lines += ["", "Adopted from an earlier study's table (not run on this machine; no run folder):"]
        lines += [f"- {r['case']}: {r['adopted_from']}" for r in adopted]
    failed = [r for r in rows if r["state"] == "failed"]
    if failed:
        lines += ["", "Failed cases:"] + [f"- {r['case']}: {r['cause']}" for r in failed]
    (folder / "results.md").write_text("\n".join(lines) + "\n")
