"""The mesh error bar of the paper's mesh, to print beside every comparison with the paper.

Issue 15 item 1: ``converged_reference.py`` measures, from a mesh-convergence study of a cut, the
error bar of each output on the paper's mesh (initial spacing 0.025 mm, h_min 0.004 mm) and writes
it to ``validation/results/converged_reference.csv``. The pages that compare our numbers with the
paper's (``paper_tables.py``, ``paper_comparison.py``) read it from here and print ``± x %``
beside the value, at the speeds that have a mesh study.
"""

from __future__ import annotations

import csv
from pathlib import Path

HERE = Path(__file__).resolve().parent

__all__ = ["mesh_error_bars", "with_bar"]


def mesh_error_bars(path: Path | None = None) -> dict[tuple[float, str, str], dict]:
    """The mesh error bar of the paper's mesh per (speed, scheme, output), relative, from
    ``validation/results/converged_reference.csv`` (issue 15 item 1; written by
    ``converged_reference.py``): ``{"rel": error bar / value, "study": name of the mesh study}``. Speeds
    without a mesh study are absent."""
    path = path or HERE / "results" / "converged_reference.csv"
    out: dict = {}
    if not path.is_file():
        return out
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            # converged_reference.py writes an empty cell for a number it has not got
            if r.get("paper_mesh") != "True" or r.get("state") != "done" or not r.get("error_bar") \
                    or not r.get("value") or float(r["value"]) == 0.0:
                continue
            if r.get("model", "paper") != "paper":   # a mesh study of another model than the paper's
                continue
            rel = abs(float(r["error_bar"]) / float(r["value"]))
            out[(float(r["speed_m_s"]), r["scheme"], r["output"])] = {"rel": rel, "study": r["study"]}
    return out


def with_bar(cell: str, bars: dict, v: float, scheme: str, output: str) -> str:
    """``cell`` with ``± x %``, the mesh error bar of the paper's mesh, inserted after the value."""
    b = bars.get((float(v), scheme, output))
    if b is None or cell.startswith(("pending", "failed", "partial")):
        return cell
    head, sep, tail = cell.partition(" (")
    return f"{head} ±{100 * b['rel']:.1f} %{sep}{tail}"
