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

__all__ = ["paper_mesh_rows", "mesh_error_bars", "with_bar"]


#: the columns of converged_reference.csv read as numbers (an empty cell is None)
_NUMBERS = ("speed_m_s", "value", "error_bar", "order", "extrapolated", "paper_value")


def paper_mesh_rows(path: Path | None = None) -> list[dict]:
    """The rows of ``validation/results/converged_reference.csv`` (written by
    ``converged_reference.py``) on the paper's mesh and of the paper's model, with the columns of
    :data:`_NUMBERS` as floats (None where the script wrote an empty cell: a number it has not
    got); [] without the table. A mesh study of another model (e.g. isothermal) is left out: its
    bars are not those of the paper's numbers."""
    path = path or HERE / "results" / "converged_reference.csv"
    if not path.is_file():
        return []
    rows = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            if r.get("paper_mesh") != "True" or r.get("model", "paper") != "paper":
                continue
            rows.append({k: (float(v) if v not in (None, "") else None) if k in _NUMBERS else v
                         for k, v in r.items()})
    return rows


def mesh_error_bars(path: Path | None = None) -> dict[tuple[float, str, str], dict]:
    """The mesh error bar of the paper's mesh per (speed, scheme, output), relative, from
    :func:`paper_mesh_rows` (issue 15 item 1): ``{"rel": error bar / value, "study": name of the
    mesh study}``. Speeds without a mesh study are absent."""
    return {(r["speed_m_s"], r["scheme"], r["output"]): {"rel": abs(r["error_bar"] / r["value"]),
                                                         "study": r["study"]}
            for r in paper_mesh_rows(path)
            if r.get("state") == "done" and r["error_bar"] is not None and r["value"]}


def with_bar(cell: str, bars: dict, v: float, scheme: str, output: str) -> str:
    """``cell`` with ``± x %``, the mesh error bar of the paper's mesh, inserted after the value."""
    b = bars.get((float(v), scheme, output))
    if b is None or cell.startswith(("pending", "failed", "partial")):
        return cell
    head, sep, tail = cell.partition(" (")
    return f"{head} ±{100 * b['rel']:.1f} %{sep}{tail}"
