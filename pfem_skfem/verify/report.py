"""The pages of a verification: ``verify.md``, ``verify.csv`` and ``verify.json`` in its folder.

``verify.json`` is the report of :func:`~.procedure.verify` as it is (every number); ``verify.csv``
has one row per level and output (long format: h_min, steps, particles, CPU s per mm, the value
and its error bar); ``verify.md`` is for a reader: the levels, the verdict per output (value, bar,
order, convergence kind), the recommendation and why the verification stopped. Units: mm, s,
N/mm, K; bars in the output's unit and in percent.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from ..io import atomic_write_bytes
from .analysis import OUTPUTS

__all__ = ["dumps", "write_report", "markdown", "CSV_COLUMNS"]

CSV_COLUMNS = ("k", "case", "state", "h_min_mm", "spacing_fine_mm", "spacing_coarse_mm", "steps",
               "particles_start", "particles_end", "cpu_s", "cpu_s_per_mm", "output", "unit", "value",
               "error_bar_pct")

_BY_KEY = {o.key: o for o in OUTPUTS.values()}


def _num(x, digits=4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}g}"


def markdown(report: dict) -> str:
    """The page ``verify.md`` of a report."""
    tol = report["tolerance_pct"]
    keys = report["outputs_requested"]
    lines = [f"# Solution verification of `{report['scene']}` ({report['scheme']})", "",
             f"Mesh levels h_min·R^k with R = {report['ratio']:.6g} (the initial spacings scaled "
             f"alike), coarsest first, tolerance {tol:g} %. Stopped: {report['stopped']}.", "",
             "## Outputs", "",
             "| output | finest level's value | error bar | extrapolated (h → 0) | order "
             "(formal) | convergence | how |", "|---|---|---|---|---|---|---|"]
    for key in keys:
        o = report["outputs"][key]
        unit = _BY_KEY[key].unit
        bar = ("–" if o["error_bar"] is None else
               f"± {_num(o['error_bar'], 3)} {unit} ({_num(o['error_bar_pct'], 3)} %)")
        lines.append(f"| {_BY_KEY[key].label} | {_num(o['value'], 6)} {unit} | {bar} | "
                     f"{_num(o['extrapolated'], 6)} | {_num(o['order'], 3)} ({o['formal_order']:g}) | "
                     f"{o['convergence']} | {o['message']} |")
    rec = report["recommended"]
    lines += ["", "## Recommendation", ""]
    if rec["h_min_mm"] is None:
        lines.append(f"None: {rec['reason']}.")
    else:
        lines.append(f"h_min = {rec['h_min_mm']:.6g} mm at {_num(rec['cpu_s_per_mm'], 3)} CPU s per "
                     f"mm of travel, estimated error {_num(rec['estimated_error_pct'], 3)} % "
                     f"({rec['reason']}).")
    lines += ["", "## Levels", "",
              "| k | h_min (mm) | spacing fine / bottom (mm) | state | steps | particles start / "
              "end | CPU s per mm | " + " | ".join(f"{_BY_KEY[k].label} ({_BY_KEY[k].unit}) ± %"
                                                    for k in keys) + " |",
              "|---|---|---|---|---|---|---|" + "---|" * len(keys)]
    for r in sorted(report["levels"], key=lambda r: -r["h_min_mm"]):
        cells = []
        for k in keys:
            v, e = r["outputs"].get(k), (r.get("error_pct") or {}).get(k)
            cells.append(_num(v, 6) + ("" if e is None else f" ± {_num(e, 2)} %"))
        lines.append(f"| {r['k']:+d} | {r['h_min_mm']:.4g} | {r['spacing_fine_mm']:.4g} / "
                     f"{r['spacing_coarse_mm']:.4g} | {r['state']} | {_num(r['steps'], 8)} | "
                     f"{_num(r['particles_start'], 8)} / {_num(r['particles_end'], 8)} | "
                     f"{_num(r['cpu_s_per_mm'], 4)} | " + " | ".join(cells) + " |")
    sc = report.get("step_check")
    lines += ["", "## Step check", ""]
    if sc is None:
        lines.append("None (the explicit step follows the mesh, or --no-step-check).")
    elif sc.get("state") != "done":
        lines.append(f"Level k = {sc['k']:+d} at {sc['steps_per_mm']:g} steps/mm: {sc['state']} "
                     f"({sc.get('reason') or sc.get('cause')}).")
    else:
        diffs = ", ".join(f"{_BY_KEY[k].label} {_num(v, 3)} {_BY_KEY[k].unit}"
                          for k, v in sc["difference"].items())
        lines.append(f"Level k = {sc['k']:+d} at {sc['steps_per_mm']:g} steps/mm (twice "
                     f"{sc['base_steps_per_mm']:g}): differences {diffs}, added to every bar.")
    if report["refused_levels"] or report["not_run"]:
        lines += ["", "## Levels not run", ""]
        lines += [f"- k = {r['k']:+d} (h_min {r['h_min_mm']:.4g} mm): refused by the scene's "
                  f"bounds: {r['reason']}" for r in report["refused_levels"]]
        lines += [f"- k = {r['k']:+d} (h_min {r['h_min_mm']:.4g} mm): {r['reason']}"
                  for r in report["not_run"]]
    return "\n".join(lines) + "\n"


def _csv_rows(report: dict) -> list[dict]:
    rows = []
    for r in report["levels"]:
        for k in report["outputs_requested"]:
            rows.append({**{c: r.get(c) for c in CSV_COLUMNS[:11]}, "output": k,
                         "unit": _BY_KEY[k].unit, "value": r["outputs"].get(k),
                         "error_bar_pct": (r.get("error_pct") or {}).get(k)})
    return rows


def write_report(report: dict, folder: str | Path) -> dict:
    """Write ``verify.md``, ``verify.csv`` and ``verify.json`` in ``folder``; return their paths."""
    folder = Path(folder)
    paths = {"md": folder / "verify.md", "csv": folder / "verify.csv", "json": folder / "verify.json"}
    paths["md"].write_text(markdown(report))
    with open(paths["csv"], "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_COLUMNS)
        w.writeheader()
        for row in _csv_rows(report):
            w.writerow({c: "" if row[c] is None else row[c] for c in CSV_COLUMNS})
    atomic_write_bytes(paths["json"], (dumps(report) + "\n").encode())
    return paths


def dumps(report: dict) -> str:
    """The report as JSON text (NaN and infinities as null)."""
    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x
    return json.dumps(clean(report), indent=1)
