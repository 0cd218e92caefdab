"""The measured speed-accuracy trade that ``pfem-skfem plan --tolerance`` draws its settings from.

``validation/verification/speed_accuracy.py`` measures every knob of the paper's 10 m/s cut (AISI
4340, the reduced 0.4 mm cut of ``validation/studies/speed_accuracy_10.toml``) against the
converged reference and publishes the table twice: ``validation/results/speed_accuracy.csv`` for
its page, and the copy beside this module (:data:`TRADE_TABLE`), package data, so that a wheel,
which has no ``validation/`` folder, plans with it too. Columns: ``case``, ``scheme``, ``knob``,
``value``, ``Fc_N_per_mm``, ``Ff_N_per_mm`` (N/mm), ``err_F_c``, ``err_F_f`` (relative errors
against the converged reference, fractions), ``cpu_s_per_mm``, ``wall_s_per_mm`` (s per mm of
travel), ``steps`` and ``settings`` (the scene keys of the case, ``"[section] key = value; ..."``).
"""

from __future__ import annotations

import csv
from pathlib import Path

__all__ = ["TRADE_TABLE", "TRADE_SCENE", "read_trade_table", "cheapest_within"]

#: the shipped table (package data)
TRADE_TABLE = Path(__file__).resolve().parent / "data" / "speed_accuracy_10.csv"
#: what the table was measured on, as the plan says it
TRADE_SCENE = "the paper's AISI 4340 cut at 10 m/s (depth 0.1 mm, rake 0, tip radius 0.025 mm)"


def read_trade_table(path: str | Path | None = None) -> list[dict] | None:
    """The rows of the trade table (default :data:`TRADE_TABLE`), or None without one."""
    path = TRADE_TABLE if path is None else Path(path)
    if not path.is_file():
        return None
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def cheapest_within(rows: list[dict], tolerance_pct: float, scheme: str | None = None) -> dict | None:
    """The row of least CPU time per mm whose F_c and F_f both lie within ``tolerance_pct`` % of
    the converged reference (of ``scheme`` only, if given); None if no row does."""
    def ok(r):
        try:
            return (abs(float(r["err_F_c"])) * 100 <= tolerance_pct
                    and abs(float(r["err_F_f"])) * 100 <= tolerance_pct)
        except (TypeError, ValueError, KeyError):    # a case without an error (no reference)
            return False
    good = [r for r in rows if ok(r) and (scheme is None or r.get("scheme") == scheme)]
    return min(good, key=lambda r: float(r["cpu_s_per_mm"])) if good else None
