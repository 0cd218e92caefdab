"""The paper's whole study beside ours: Tables 3-6, the locking effect, the field maxima, the time.

Each shipped study of ``validation/studies/`` (``pfem-skfem study validation/studies/paper_table5.toml
--out DIR``) writes ``DIR/results.csv``. Given study folders, this script copies each one's table
to ``validation/results/studies/<study>.csv`` (old force names renamed, ``common.renamed_csv``) and, for
the studies not given, reads the copies committed there; it then writes
``validation/results/paper_tables.md`` and the figures of ``validation/results/figures/``:

* every run of the paper's study as one row, the paper's value beside each measured number (in
  brackets), ``pending`` where the run has not been made: Tables 4 and 5 (computing time and
  steps, 34 runs), Table 6 (forces), Table 3 (implicit steps against time), the locking effect
  (Sect. 7.5, Figs. 18-19), the field maxima of Sect. 7.3 and the total wall and CPU time against
  the paper's 88.75 h;
* the cost model of ``paper_comparison.py`` (a prediction from one measured pair) as a predictor
  only: its prediction and its error (predicted - measured) / measured on every row;
* the measured crossover speed (linear interpolation of the measured explicit - implicit wall
  time) and, where it differs from the paper's 27 m/s, the measured per-step costs that make it;
* figures: forces against speed, wall time against speed with the crossover, Table 3's time
  against steps, and the final chip outlines of each speed (Fig. 5): drawn from the run folders
  given, whose outlines near the tool tip are kept as small CSVs in
  ``validation/results/studies/outlines/<study>/`` so that the figure can be drawn again (and grow)
  when a study goes on on another machine.

Usage::

    python validation/paper/paper_tables.py [STUDY_FOLDER ...] [--out validation/results]
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import sys
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS  # noqa: E402

from common import renamed, renamed_csv  # noqa: E402
from common import mesh_error_bars, with_bar  # noqa: E402
from common import FIELDS, TABLE4, TABLE5, TABLE6, predict_seconds, speed_model  # noqa: E402

#: Table 3 (implicit, 20 m/s, 1 mm of travel): computing time (h) per number of time steps
TABLE3 = {2500: 0.97, 5000: 1.12, 10000: 2.0, 15000: 2.58}
#: Sect. 7.1: mean Newton iterations per mechanical and per thermal implicit step
PAPER_NEWTON_PER_STEP = 3.0
PAPER_THERMAL_PER_STEP = 2.0
#: Sects. 7.1, 8: the speed above which the explicit scheme is the faster (m/s)
PAPER_CROSSOVER_M_S = 27.0
#: Sect. 7.3: difference of the maxima between the schemes, von Mises (MPa) and temperature (K)
FIELD_SCHEME_DIFFERENCE = {1: (4.0, 3.0), 10: (2.0, 30.0)}
#: Sect. 7.5 (Figs. 18-19, 10 m/s): the irreducible element over-predicts F_c by about 10 N (6 %),
#: explicit and implicit alike; its feed force is "correctly predicted"
LOCKING_FC_EXCESS_N = 10.0
LOCKING_FC_EXCESS = 0.06
#: Table 6's printed differences |implicit - explicit| / implicit (%), cutting and feed force, per
#: speed; its 13 m/s cutting-force value (0.33) does not follow from its forces (180.6, 180.2: 0.22)
TABLE6_DIFFERENCE_PERCENT = {1: (1.79, 0.44), 3: (0.82, 2.18), 5: (0.44, 2.73), 7: (0.33, 2.82),
                             10: (0.28, 2.77), 13: (0.33, 2.59), 15: (0.17, 2.90), 17: (0.33, 3.05),
                             20: (0.17, 2.57)}
#: the paper's total computing time of its 34 runs (Tables 4 and 5), h
PAPER_TOTAL_H = round(sum(a + b for a, b, _, _ in TABLE4.values())
                      + sum(a + b for a, b, _, _ in TABLE5.values()), 2)
assert PAPER_TOTAL_H == 88.75

SCHEMES = ("explicit", "implicit")
STUDIES = ("paper_table4", "paper_table5", "paper_table3", "paper_locking")
TRAVEL_MM = {"paper_table4": 1.0, "paper_table5": 0.5, "paper_table3": 1.0, "paper_locking": 1.0}
PHASES = ("solve_s", "contact_s", "remesh_s", "output_s")


# --------------------------------------------------------------------------- reading
def _float(v) -> float | None:
    try:
        return None if v in (None, "") else float(v)
    except ValueError:
        return None


def parse_overrides(text: str) -> dict[str, str]:
    """The ``overrides`` cell of a study table (``"cut.travel_mm=0.5 output.plots=False"``) as a
    dict; a value may hold spaces (``output.steady_window_mm=[0.25, 0.5]``)."""
    text = text or ""
    keys = list(re.finditer(r"(?:^|\s)([A-Za-z_]\w*\.[\w.]+)=", text))
    out = {}
    for m, nxt in zip(keys, keys[1:] + [None]):
        out[m.group(1)] = text[m.end():nxt.start() if nxt else len(text)].strip()
    return out


def _speed(row: dict) -> float | None:
    """The case's speed: the table's, or the scene's name (``aisi4340_10_...``) for a case not run yet."""
    v = _float(row.get("speed_m_s"))
    if v is None:
        m = re.match(r"aisi4340_(\d+(?:\.\d+)?)_", row.get("case", ""))
        v = float(m.group(1)) if m else None
    return v


def row_key(study: str, row: dict):
    """The run of the paper's study a row of ``study``'s table is: ``(speed, scheme)`` for Tables
    4 and 5, the steps per mm for Table 3, ``(scheme, formulation)`` for the locking study."""
    ov = parse_overrides(row.get("overrides", ""))
    if study == "paper_table3":
        return int(float(ov.get("implicit.steps_per_mm", 2500)))
    if study == "paper_locking":
        return (row.get("scheme"), ov.get("scheme.formulation", "mixed"))
    v = _speed(row)
    return (None if v is None else round(v), row.get("scheme"))


def wall_s(row: dict) -> float | None:
    """A row's wall time (s): ``wall_s``, or the sum of its phases if larger (as
    ``paper_comparison.wall_seconds``: phases are carried across a resume)."""
    total = _float(row.get("wall_s"))
    phases = sum(_float(row.get(k)) or 0.0 for k in PHASES)
    if total is None and not phases:
        return None
    return max(total or 0.0, phases)


def study_name(folder: Path) -> str:
    """``[study] name`` of the folder's ``study.toml``, else the folder's name."""
    try:
        return tomllib.loads((folder / "study.toml").read_text())["study"]["name"]
    except (OSError, KeyError, tomllib.TOMLDecodeError):
        return folder.name


def read_table(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return [renamed(r) for r in csv.DictReader(fh)]  # a table made before the rename


def load(folders: list[Path], out: Path) -> dict[str, dict]:
    """``{study: {"rows", "folder", "source"}}``: the tables of the study folders given (copied to
    ``out/studies/``), else the copies there."""
    found = {}
    (out / "studies").mkdir(parents=True, exist_ok=True)
    for folder in folders:
        name = study_name(folder)
        data = (folder / "results.csv").read_bytes()
        copy = out / "studies" / f"{name}.csv"
        copy.write_bytes(renamed_csv(data))
        found[name] = {"rows": read_table(copy), "folder": folder, "source": str(folder)}
    for name in STUDIES:
        copy = out / "studies" / f"{name}.csv"
        if name not in found and copy.is_file():
            found[name] = {"rows": read_table(copy), "folder": None,
                           "source": f"validation/results/studies/{name}.csv"}
    return found


# --------------------------------------------------------------------------- the paper's runs
def paper_runs(study: str) -> list[tuple]:
    """``[(key, paper values)]`` of the runs of ``study`` in the paper's order."""
    if study in ("paper_table4", "paper_table5"):
        table = TABLE4 if study == "paper_table4" else TABLE5
        return [((v, s), {"wall_h": p[1 if s == "explicit" else 0], "steps": p[3 if s == "explicit" else 2]})
                for v, p in table.items() for s in SCHEMES]
    if study == "paper_table3":
        return [(n, {"wall_h": h, "steps": n}) for n, h in TABLE3.items()]
    return [((s, f), {"Fc": TABLE6[10][s][0] + (LOCKING_FC_EXCESS_N if f == "irreducible" else 0.0),
                      "Ff": TABLE6[10][s][1]}) for s in SCHEMES for f in ("mixed", "irreducible")]


class Run:
    """One run of the paper's study: its key, the paper's values and our row (None: not in the table)."""

    def __init__(self, study, key, paper, row, folder):
        self.study, self.key, self.paper, self.row = study, key, paper, row
        self.run_dir = (folder / "cases" / row["case"] / "run") if (row and folder) else None

    @property
    def state(self) -> str:
        return (self.row or {}).get("state") or "pending"

    @property
    def done(self) -> bool:
        return self.state == "done"

    def get(self, col) -> float | None:
        return _float(self.row.get(col)) if self.done else None

    @property
    def wall_s(self) -> float | None:
        return wall_s(self.row) if self.done else None

    @property
    def cpu_s(self) -> float | None:
        return self.get("cpu_s")

    @property
    def ms_per_step(self) -> float | None:
        w, n = self.wall_s, self.get("steps")
        return 1e3 * w / n if (w is not None and n) else None


def runs(study: str, data: dict | None) -> list[Run]:
    """The paper's runs of ``study`` with our rows; a case of the table the paper does not have is
    appended with no paper values."""
    rows = (data or {}).get("rows", [])
    folder = (data or {}).get("folder")
    by_key = {}
    for r in rows:
        by_key.setdefault(row_key(study, r), r)
    out = [Run(study, k, p, by_key.pop(k, None), folder) for k, p in paper_runs(study)]
    return out + [Run(study, k, {}, r, folder) for k, r in by_key.items()]


# --------------------------------------------------------------------------- numbers
def crossover(speeds, differences) -> float | None:
    """The first speed where the measured wall-time difference (explicit - implicit) changes sign,
    by linear interpolation between the two speeds around it (None: no change of sign)."""
    pts = sorted(zip(speeds, differences))
    for (v0, d0), (v1, d1) in zip(pts, pts[1:]):
        if d0 == 0:
            return float(v0)
        if d0 * d1 < 0:
            return v0 + (v1 - v0) * d0 / (d0 - d1)
    if pts and pts[-1][1] == 0:
        return float(pts[-1][0])
    return None


def pairs(rs: list[Run]) -> dict[int, dict[str, Run]]:
    """``{speed: {scheme: run}}`` of the speeds with both schemes done (Tables 4, 5)."""
    by = {}
    for r in rs:
        if r.done and r.paper:
            by.setdefault(r.key[0], {})[r.key[1]] = r
    return {v: p for v, p in sorted(by.items()) if len(p) == 2}


def measured_crossover(rs: list[Run]) -> float | None:
    p = pairs(rs)
    return crossover(list(p), [p[v]["explicit"].wall_s - p[v]["implicit"].wall_s for v in p])


def model_input(r: Run) -> dict:
    """A run as the input of ``paper_comparison.speed_model``."""
    wall = {k[:-2]: _float(r.row.get(k)) or 0.0 for k in PHASES}
    wall["total"] = _float(r.row.get("wall_s")) or 0.0
    return {"speed_m_s": round(_speed(r.row)), "steps": int(float(r.row["steps"])),
            "travel_mm": _float(r.row.get("travel_mm")) or TRAVEL_MM[r.study], "wall_s": wall}


def fitted_pair(all_runs: dict[str, list[Run]]) -> tuple[str, int, dict[str, Run]] | None:
    """The pair the cost model is fitted to: Table 4 at the paper's reference 10 m/s, else the
    locking study's mixed pair (the same cut), else the slowest measured pair of Table 4, then 5."""
    t4 = pairs(all_runs["paper_table4"])
    if 10 in t4:
        return "paper_table4", 10, t4[10]
    lock = {r.key[0]: r for r in all_runs["paper_locking"] if r.done and r.key[1] == "mixed"}
    if len(lock) == 2:
        return "paper_locking", 10, lock
    for study in ("paper_table4", "paper_table5"):
        p = pairs(all_runs[study])
        if p:
            v = min(p)
            return study, v, p[v]
    return None


def predictions(all_runs: dict[str, list[Run]]) -> tuple[dict, str | None, float | None]:
    """``({(study, key): predicted wall s}, description of the fit, model crossover m/s)``."""
    fit = fitted_pair(all_runs)
    if fit is None:
        return {}, None, None
    study, v0, pair = fit
    e, i = model_input(pair["explicit"]), model_input(pair["implicit"])
    out = {}
    for s in ("paper_table4", "paper_table5"):
        for r in all_runs[s]:
            if r.paper:
                v, scheme = r.key
                pi, pe = predict_seconds(e, i, v, TRAVEL_MM[s])
                out[(s, r.key)] = pe if scheme == "explicit" else pi
    what = f"{study}'s {v0} m/s pair ({e['steps']} explicit / {i['steps']} implicit steps over {e['travel_mm']:g} mm)"
    return out, what, speed_model(e, i)[1]


def predictor_error(predicted: float, measured: float) -> float:
    """(predicted - measured) / measured."""
    return (predicted - measured) / measured


def totals(rs: list[Run]) -> tuple[float, float, float, int]:
    """(wall h, CPU h, the paper's h of the same runs, runs) over the measured runs."""
    done = [r for r in rs if r.done]
    return (sum(r.wall_s for r in done) / 3600, sum(r.cpu_s or 0.0 for r in done) / 3600,
            sum(r.paper.get("wall_h", 0.0) for r in done), len(done))


# --------------------------------------------------------------------------- formatting
def _n(v, fmt) -> str:
    return "–" if v is None else format(v, fmt)


def _pair(ours, paper, fmt, paper_fmt=None) -> str:
    """``ours (paper)``; ``pending (paper)`` when ours is missing."""
    p = "" if paper is None else f" ({format(paper, paper_fmt or fmt) if isinstance(paper, (int, float)) else paper})"
    return f"{'pending' if ours is None else format(ours, fmt)}{p}"


def _state(r: Run) -> str:
    if r.state == "failed":
        cause = (r.row.get("cause") or "no cause recorded").replace("|", "/").replace("\n", " ")
        return f"failed: {cause[:120]}"
    if r.state == "partial":
        return "partial (running or interrupted)"
    return r.state


def _cell(r: Run, value, paper, fmt, paper_fmt=None) -> str:
    """A measured number with the paper's beside it; a run not done says its state instead."""
    p = "" if paper is None else f" ({format(paper, paper_fmt or fmt) if isinstance(paper, (int, float)) else paper})"
    if r.done:
        return f"{_n(value, fmt)}{p}"
    return f"{'pending' if r.state in ('pending', 'partial') else r.state}{p}"


def timing_table(study: str, rs: list[Run], pred: dict, fitted: set = frozenset()) -> list[str]:
    travel = TRAVEL_MM[study]
    lines = [f"| V (m/s) | scheme | state | steps (paper) | wall h (paper) | CPU h | ms/step (paper) | "
             f"model h | model error |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rs:
        v, scheme = r.key
        p = r.paper
        paper_ms = 3.6e6 * p["wall_h"] / p["steps"] if p else None
        ph = pred.get((study, r.key))
        err = predictor_error(ph, r.wall_s) if (ph is not None and r.wall_s) else None
        lines.append(
            f"| {v} | {scheme} | {_state(r)} | {_cell(r, r.get('steps'), p.get('steps'), '.0f')} | "
            f"{_cell(r, None if r.wall_s is None else r.wall_s / 3600, p.get('wall_h'), '.3f', 'g')} | "
            f"{_n(None if r.cpu_s is None else r.cpu_s / 3600, '.3f')} | "
            f"{_cell(r, r.ms_per_step, paper_ms, '.1f')} | {_n(None if ph is None else ph / 3600, '.3f')} | "
            f"{_n(None if err is None else 100 * err, '+.1f')}{'' if err is None else ' %'}"
            f"{' (fitted)' if (study, r.key) in fitted else ''} |")
    w, c, pw, n = totals(rs)
    allp = sum(p["wall_h"] for _, p in paper_runs(study))
    lines += ["", f"Measured {n} of {len(paper_runs(study))} runs ({travel:g} mm of travel): {w:.2f} h of wall "
              f"time, {c:.2f} h of CPU time (one single-threaded worker per case); the paper took "
              f"{pw:.2f} h for the same runs, {allp:.2f} h for all of them."]
    return lines


def forces_table(rs: list[Run], extra: dict[str, Run], bars: dict | None = None) -> list[str]:
    """Table 6 (Table 4's runs); ``extra``: runs of the same cut from another study (†); ``bars``:
    :func:`mesh_error_bars`, printed beside the values of the speeds that have them."""
    bars = bars or {}
    lines = ["| V (m/s) | F_c implicit (paper) | F_c explicit (paper) | ΔF_c % (paper) | "
             "F_f implicit (paper) | F_f explicit (paper) | ΔF_f % (paper) |", "|---|---|---|---|---|---|---|"]
    by = {r.key: r for r in rs}
    for v, paper in TABLE6.items():
        cells, vals = [], {}
        for k, name in ((0, "Fc_N_per_mm"), (1, "Ff_N_per_mm")):
            for s in ("implicit", "explicit"):
                r = by.get((v, s))
                mark = ""
                if (r is None or not r.done) and v == 10 and s in extra:
                    r, mark = extra[s], "†"
                vals[(k, s)] = r.get(name) if r else None
                cell = _cell(r, vals[(k, s)], paper[s][k], '.1f') if r else f"pending ({paper[s][k]})"
                cells.append(with_bar(cell, bars, v, s, name) + mark)
            pi, pe = paper["implicit"][k], paper["explicit"][k]
            mi, me = vals[(k, "implicit")], vals[(k, "explicit")]
            d = None if (mi is None or me is None) else 100 * abs(mi - me) / mi
            cells.append(_pair(d, TABLE6_DIFFERENCE_PERCENT[v][k], '.2f'))
        lines.append(f"| {v} | " + " | ".join(cells) + " |")
    return lines


def table5_forces(rs: list[Run], bars: dict | None = None) -> list[str]:
    bars = bars or {}
    lines = ["| V (m/s) | F_c implicit | F_c explicit | F_f implicit | F_f explicit |", "|---|---|---|---|---|"]
    by = {r.key: r for r in rs}
    for v in TABLE5:
        cells = []
        for name in ("Fc_N_per_mm", "Ff_N_per_mm"):
            for s in ("implicit", "explicit"):
                r = by[(v, s)]
                cells.append(with_bar(_n(r.get(name), ".1f"), bars, v, s, name) if r.done
                             else _state(r).split(":")[0])
        lines.append(f"| {v} | " + " | ".join(cells) + " |")
    return lines


def table3_table(rs: list[Run]) -> list[str]:
    lines = ["| steps | state | wall h (paper) | CPU h | ms/step | Newton / step (paper) | thermal / step (paper) | "
             "F_c N/mm | F_f N/mm |", "|---|---|---|---|---|---|---|---|---|"]
    marked = False
    for r in rs:
        sc = "physics.self_contact=True" in str(r.row.get("overrides") or "") if r.row else False
        marked |= sc
        lines.append(
            f"| {r.key}{' ‡' if sc else ''} | {_state(r)} | {_cell(r, None if r.wall_s is None else r.wall_s / 3600, r.paper.get('wall_h'), '.3f', 'g')} | "
            f"{_n(None if r.cpu_s is None else r.cpu_s / 3600, '.3f')} | {_n(r.ms_per_step, '.1f')} | "
            f"{_cell(r, r.get('newton_per_step'), PAPER_NEWTON_PER_STEP, '.2f', 'g')} | "
            f"{_cell(r, r.get('thermal_per_step'), PAPER_THERMAL_PER_STEP, '.2f', 'g')} | "
            f"{_n(r.get('Fc_N_per_mm'), '.1f')} | {_n(r.get('Ff_N_per_mm'), '.1f')} |")
    w, c, pw, n = totals(rs)
    lines += ["", f"Measured {n} of {len(TABLE3)} runs: {w:.2f} h of wall time, {c:.2f} h of CPU time "
              f"(paper: {pw:.2f} h for the same runs, {sum(TABLE3.values()):.2f} h for all four)."
              + (" ‡: with `[physics] self_contact = true`: without it the chip came within h_min of the uncut "
                 "surface near the end of the 1 mm and the run stopped by name (`validation/studies/paper_table3.toml` "
                 "says where and why the other runs are unaffected)." if marked else "")]
    return lines


def locking_table(rs: list[Run]) -> list[str]:
    lines = ["| scheme | formulation | state | F_c N/mm (paper) | F_f N/mm (paper) | steps | wall h | particles |",
             "|---|---|---|---|---|---|---|---|"]
    by = {r.key: r for r in rs}
    for r in rs:
        s, f = r.key
        pfc = f"≈{r.paper['Fc']:.0f}" if f == "irreducible" else r.paper.get("Fc")
        pff = f"≈{r.paper['Ff']}" if f == "irreducible" else r.paper.get("Ff")
        lines.append(f"| {s} | {f} | {_state(r)} | {_cell(r, r.get('Fc_N_per_mm'), pfc, '.1f')} | "
                     f"{_cell(r, r.get('Ff_N_per_mm'), pff, '.1f')} | {_n(r.get('steps'), '.0f')} | "
                     f"{_n(None if r.wall_s is None else r.wall_s / 3600, '.3f')} | {_n(r.get('particles_end'), '.0f')} |")
    lines += ["", "| scheme | F_c irreducible − mixed (paper) | F_f irreducible − mixed (paper) |", "|---|---|---|"]
    for s in SCHEMES:
        m, i = by.get((s, "mixed")), by.get((s, "irreducible"))
        cells = []
        for name, paper in (("Fc_N_per_mm", f"≈+{LOCKING_FC_EXCESS_N:.0f} N/mm, +{100 * LOCKING_FC_EXCESS:.0f} %"),
                            ("Ff_N_per_mm", "≈0: correctly predicted")):
            a, b = (m.get(name) if m else None), (i.get(name) if i else None)
            cells.append(f"pending ({paper})" if (a is None or b is None) else
                         f"{b - a:+.1f} N/mm, {100 * (b / a - 1):+.1f} % ({paper})")
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
    return lines


def fields_table(rs4: list[Run], extra: dict[str, Run], bars: dict | None = None) -> list[str]:
    bars = bars or {}
    lines = ["| V (m/s) | scheme | max σ_vM MPa (paper) | max T K (paper) | max ε̇ 1/s (paper) |", "|---|---|---|---|---|"]
    by = {r.key: r for r in rs4}
    diff = []
    for v, (sig, temp, rate) in FIELDS.items():
        got = {}
        for s in SCHEMES:
            r, mark = by.get((v, s)), ""
            if (r is None or not r.done) and v == 10 and s in extra:
                r, mark = extra[s], "†"
            got[s] = r
            lines.append(f"| {v} | {s}{mark} | {_cell(r, r.get('max_von_mises_MPa'), sig, '.0f')} | "
                         f"{with_bar(_cell(r, r.get('max_temperature_K'), temp, '.0f'), bars, v, s, 'max_temperature_K')} | "
                         f"{_cell(r, r.get('max_strain_rate_1_s'), rate, '.2g', '.0e')} |")
        ds, dt = FIELD_SCHEME_DIFFERENCE[v]
        e, i = got["explicit"], got["implicit"]
        if e.done and i.done:
            diff.append(f"{v} m/s: {abs(e.get('max_von_mises_MPa') - i.get('max_von_mises_MPa')):.0f} MPa "
                        f"(paper {ds:g}), {abs(e.get('max_temperature_K') - i.get('max_temperature_K')):.0f} K (paper {dt:g})")
        else:
            diff.append(f"{v} m/s: pending (paper {ds:g} MPa, {dt:g} K)")
    return lines + ["", "Difference of the maxima between the schemes: " + "; ".join(diff) + "."]


def cost_table(all_runs: dict[str, list[Run]]) -> list[str]:
    """Per measured pair: steps and ms per step of each scheme, ours and the paper's, and the
    crossover those costs imply (V·t_explicit/t_implicit: explicit steps scale as 1/V)."""
    lines = ["| study | V (m/s) | explicit steps (paper) | explicit ms/step (paper) | implicit steps (paper) | "
             "implicit ms/step (paper) | Newton / implicit step (paper) | ms per Newton iteration (paper) | "
             "V·t_e/t_i m/s (paper) |", "|---|---|---|---|---|---|---|---|---|"]
    for study in ("paper_table4", "paper_table5"):
        for v, p in pairs(all_runs[study]).items():
            e, i = p["explicit"], p["implicit"]
            pe, pi = e.paper, i.paper
            pe_ms, pi_ms = 3.6e6 * pe["wall_h"] / pe["steps"], 3.6e6 * pi["wall_h"] / pi["steps"]
            nw = i.get("newton_per_step")
            lines.append(
                f"| {study} | {v} | {e.get('steps'):.0f} ({pe['steps']}) | {e.ms_per_step:.2f} ({pe_ms:.1f}) | "
                f"{i.get('steps'):.0f} ({pi['steps']}) | {i.ms_per_step:.0f} ({pi_ms:.0f}) | "
                f"{_n(nw, '.2f')} ({PAPER_NEWTON_PER_STEP:g}) | {_n(None if not nw else i.ms_per_step / nw, '.1f')} "
                f"({pi_ms / PAPER_NEWTON_PER_STEP:.0f}) | {v * e.wall_s / i.wall_s:.1f} "
                f"({v * pe['wall_h'] / pi['wall_h']:.1f}) |")
    return lines


def why_crossover(all_runs: dict[str, list[Run]], measured: dict[str, float | None]) -> list[str]:
    """Why our crossover is not the paper's 27 m/s, in the measured per-step costs of one pair."""
    for study in ("paper_table5", "paper_table4"):
        p = pairs(all_runs[study])
        if p:
            v = max(p) if study == "paper_table4" else min(p)
            break
    else:
        return ["No speed has both schemes measured yet: the per-step costs that set the crossover are pending."]
    e, i = p[v]["explicit"], p[v]["implicit"]
    pe, pi = e.paper, i.paper
    ce, cp_e = e.ms_per_step, 3.6e6 * pe["wall_h"] / pe["steps"]
    nw = i.get("newton_per_step") or float("nan")
    it, it_p = i.ms_per_step / nw, 3.6e6 * pi["wall_h"] / pi["steps"] / PAPER_NEWTON_PER_STEP
    f_steps = (e.get("steps") / pe["steps"]) / (i.get("steps") / pi["steps"])
    f_newton = nw / PAPER_NEWTON_PER_STEP
    f_iter = (it / ce) / (it_p / cp_e)
    ours, paper = v * e.wall_s / i.wall_s, v * pe["wall_h"] / pi["wall_h"]
    found = [f"{s.replace('paper_', 'Table ').replace('table', '')}: {c:.1f} m/s" for s, c in measured.items() if c]
    lines = [
        f"An explicit run takes steps in proportion to 1/V (its stable step is set by the mesh), an implicit "
        f"one the same steps at every speed; with per-step costs independent of the speed the two times "
        f"are equal at V_c = V·t_explicit(V)/t_implicit(V), the last column above. "
        f"Measured at {v} m/s ({study}): explicit {e.get('steps'):.0f} steps of {ce:.2f} ms (paper "
        f"{pe['steps']} of {cp_e:.1f} ms), implicit {i.get('steps'):.0f} steps of {i.ms_per_step:.0f} ms "
        f"(paper {pi['steps']} of {3.6e6 * pi['wall_h'] / pi['steps']:.0f} ms): V_c = {ours:.1f} m/s "
        f"against the paper's {paper:.1f} m/s at the same speed"
        + (f" (measured crossover, {'; '.join(found)})." if found else
           " (no change of sign among the measured speeds yet)."),
        "",
        f"The ratio {ours / paper:.2f} of the two is the product of three measured factors: "
        f"(1) our explicit run takes {f_steps:.2f}× the paper's steps relative to the implicit one "
        f"(×{f_steps:.2f}); (2) our implicit step takes {nw:.2f} Newton iterations against the paper's "
        f"{PAPER_NEWTON_PER_STEP:g} (÷{f_newton:.2f}); (3) one Newton iteration costs {it / ce:.1f} explicit "
        f"steps here ({it:.1f} ms / {ce:.2f} ms) against {it_p / cp_e:.1f} in the paper ({it_p:.0f} ms / "
        f"{cp_e:.1f} ms), ÷{f_iter:.2f}: our explicit step is {cp_e / ce:.0f}× faster than the paper's, "
        f"a Newton iteration only {it_p / it:.0f}× ({f_steps:.2f} / {f_newton:.2f} / {f_iter:.2f} = "
        f"{f_steps / f_newton / f_iter:.2f}). On factor (2): both codes test the correction and the residual "
        f"of Eqs. 63-64 at 1e-4 (the paper's TOL_u = TOL_p), yet ours takes {f_newton:.1f}× the paper's "
        f"iterations. The cause, measured by `validation/decisions/newton_iterations.py` (these runs predate "
        f"it): the modified Newton of `[implicit] reuse_factorization`, whose frozen factorizations make the "
        f"iteration linear (5.30 iterations per step on the reduced cut against full Newton's 3.72; 4.95 "
        f"against 3.20 on the paper's mesh); `[implicit] krylov` now keeps Newton's count at a third of the "
        f"factorizations. On factor (3), "
        f"a likely reading, not measured on the paper's machine: our explicit step is element "
        f"loops compiled by numba, where vectorized MATLAB pays interpreter and temporary-array "
        f"overhead per step, while an implicit iteration is dominated by the assembly and sparse "
        f"factorization of the tangent, compiled code in both. Crossover speeds are a ratio of two "
        f"codes' costs, not a property of the schemes: the paper's own Tables 4 and 5 put V·t_e/t_i between "
        f"{min(v * p[1] / p[0] for t in (TABLE4, TABLE5) for v, p in t.items()):.0f} and "
        f"{max(v * p[1] / p[0] for t in (TABLE4, TABLE5) for v, p in t.items()):.0f} m/s."]
    return lines


# --------------------------------------------------------------------------- figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _log_ticks(ax) -> None:
    from matplotlib.ticker import FixedLocator, FormatStrFormatter, NullFormatter

    ax.yaxis.set_major_locator(FixedLocator([a * 10.0 ** e for e in range(-3, 3) for a in (1, 2, 5)]))
    ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def fig_forces(all_runs, path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2), dpi=90)
    colors = {"explicit": "tab:red", "implicit": "tab:blue"}
    for ax, (k, name, label) in zip(axes, ((0, "Fc_N_per_mm", "F_c"), (1, "Ff_N_per_mm", "F_f"))):
        for s in SCHEMES:
            ax.plot(list(TABLE6), [TABLE6[v][s][k] for v in TABLE6], "o", mfc="none", color=colors[s],
                    label=f"paper {s} (Table 6)")
            for study, marker in (("paper_table4", "o"), ("paper_table5", "s")):
                pts = [(r.key[0], r.get(name)) for r in all_runs[study] if r.done and r.key[1] == s and r.paper]
                if pts:
                    ax.plot(*zip(*sorted(pts)), marker + "-", color=colors[s], ms=4,
                            label=f"{s}, {TRAVEL_MM[study]:g} mm ({study[6:]})")
            lock = [r.get(name) for r in all_runs["paper_locking"] if r.done and r.key == (s, "mixed")]
            if lock:
                ax.plot([10], lock, "^", color=colors[s], ms=5, label=f"{s}, 1 mm (locking study, mixed)")
        ax.set_xlabel("cutting speed (m/s)")
        ax.set_ylabel(f"{label} (N/mm)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def fig_wall(all_runs, pred, model_cross, measured_cross, path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2), dpi=90)
    colors = {"explicit": "tab:red", "implicit": "tab:blue"}
    for ax, study, table in ((axes[0], "paper_table4", TABLE4), (axes[1], "paper_table5", TABLE5)):
        for s in SCHEMES:
            j = 1 if s == "explicit" else 0
            ax.plot(list(table), [p[j] for p in table.values()], "o--", mfc="none", color=colors[s], lw=0.8,
                    label=f"paper {s}")
            pts = [(r.key[0], r.wall_s / 3600) for r in all_runs[study] if r.done and r.key[1] == s and r.paper]
            if pts:
                ax.plot(*zip(*sorted(pts)), "o-", color=colors[s], ms=4, label=f"measured {s}")
            mp = sorted((r.key[0], pred[(study, r.key)] / 3600) for r in all_runs[study]
                        if r.key[1] == s and (study, r.key) in pred)
            if mp:
                ax.plot(*zip(*mp), ":", color=colors[s], lw=1, label=f"model {s}")
        ax.axvline(PAPER_CROSSOVER_M_S, color="grey", ls="--", lw=0.8)
        c = measured_cross.get(study)
        if c:
            ax.axvline(c, color="k", lw=1)
            ax.annotate(f"crossover {c:.1f} m/s", (c, 0.5), xycoords=("data", "axes fraction"), fontsize=7)
        ax.set_yscale("log")
        _log_ticks(ax)
        ax.set_xlabel("cutting speed (m/s)")
        ax.set_ylabel(f"wall time (h), {TRAVEL_MM[study]:g} mm")
        ax.set_title(f"Table {study[-1]} (paper crossover 27 m/s dashed)", fontsize=8)
        ax.grid(alpha=0.3, which="both")
    handles = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.set_size_inches(8, 3.8)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    fig.savefig(path)
    plt.close(fig)


def fig_table3(rs: list[Run], path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(4.5, 3.2), dpi=90)
    ax.plot(list(TABLE3), list(TABLE3.values()), "o--", mfc="none", color="tab:blue", label="paper (Table 3)")
    pts = [(r.key, r.wall_s / 3600) for r in rs if r.done and r.paper]
    if pts:
        ax.plot(*zip(*sorted(pts)), "o-", color="tab:blue", label="measured")
    ax.set_xlabel("implicit time steps (20 m/s, 1 mm)")
    ax.set_ylabel("wall time (h)")
    ax.set_yscale("log")
    _log_ticks(ax)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _last_file(pvd: Path) -> Path | None:
    try:
        sets = list(ET.parse(pvd).getroot().iter("DataSet"))
    except (OSError, ET.ParseError):
        return None
    return pvd.parent / sets[-1].get("file") if sets else None


def chip_outline(run_dir: Path):
    """(boundary edges (m, 2, 2) in mm, tool outline (k, 2) or None) of a run's final state: its last
    frame (``frames/frame.pvd``), else its checkpoint; None if it has neither."""
    import numpy as np

    frame = _last_file(run_dir / "frames" / "frame.pvd")
    if frame is not None and frame.is_file():
        import meshio

        m = meshio.read(frame)
        x, tri = m.points[:, :2], m.cells_dict["triangle"]
        tool_file = _last_file(run_dir / "frames" / "tool.pvd")
        tool = meshio.read(tool_file).points[:, :2] if tool_file is not None and tool_file.is_file() else None
    elif (run_dir / "checkpoint.npz").is_file():
        with np.load(run_dir / "checkpoint.npz") as ck:
            x, tri = ck["x"], ck["triangles"]
        tool = None
    else:
        return None
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    uniq, count = np.unique(edges, axis=0, return_counts=True)
    return x[uniq[count == 1]], tool


#: the window of the chip figure, mm from the tool tip; outlines are kept only there
_CHIP_WINDOW = ((-1.2, 0.4), (0.2, 2.0))


def save_outline(got, path: Path) -> None:
    """The chip outline near the tool tip as a small CSV (``kind,x0,y0,x1,y1`` in mm, x from the
    tip; kind ``edge`` of the workpiece boundary or ``tool``), so that Fig. 5 can be drawn again
    when the run folders are gone (a study spans machines; only its tables are committed)."""
    import numpy as np

    segs, tool = got
    tip = float(tool[:, 0].min()) if tool is not None else 0.0
    segs = segs - np.array([tip, 0.0])
    (x0, x1), (y0, y1) = _CHIP_WINDOW
    inside = ((segs[:, :, 0] > x0) & (segs[:, :, 0] < x1) & (segs[:, :, 1] > y0) & (segs[:, :, 1] < y1)).all(axis=1)
    lines = ["kind,x0,y0,x1,y1"] + [f"edge,{a:.5f},{b:.5f},{c:.5f},{d:.5f}" for (a, b), (c, d) in segs[inside]]
    if tool is not None:
        t = tool - np.array([tip, 0.0])
        lines += [f"tool,{a:.5f},{b:.5f},{c:.5f},{d:.5f}" for (a, b), (c, d) in zip(t, np.roll(t, -1, axis=0))]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def read_outline(path: Path):
    """(edges (m, 2, 2), tool polygon (k, 2) or None), x from the tool tip, of :func:`save_outline`."""
    import numpy as np

    edges, tool = [], []
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            seg = [[float(row["x0"]), float(row["y0"])], [float(row["x1"]), float(row["y1"])]]
            (edges if row["kind"] == "edge" else tool).append(seg)
    return np.array(edges).reshape(-1, 2, 2), (np.array(tool)[:, 0] if tool else None)


def fig_chips(study: str, rs: list[Run], path: Path, outlines: Path) -> int:
    """Final chip of each speed, both schemes overlaid (x from the tool tip); returns the panels
    drawn. A run whose folder is given has its outline saved under ``outlines/`` first; a run
    without one is drawn from the outline saved there before."""
    import numpy as np
    from matplotlib.collections import LineCollection

    by = {}
    for r in rs:
        if not (r.done and r.paper):
            continue
        saved = outlines / study / f"{r.row['case']}.csv"
        got = chip_outline(r.run_dir) if r.run_dir is not None and r.run_dir.is_dir() else None
        if got is not None:
            save_outline(got, saved)
        if saved.is_file():
            by.setdefault(r.key[0], {})[r.key[1]] = read_outline(saved)
    if not by:
        return 0
    plt = _plt()
    speeds = sorted(by)
    ncol = min(3, len(speeds))
    nrow = math.ceil(len(speeds) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3 * ncol, 2.4 * nrow), dpi=80, squeeze=False)
    colors = {"explicit": "tab:red", "implicit": "tab:blue"}
    for ax, v in zip(axes.flat, speeds):
        top = 0.0
        for s, (segs, tool) in by[v].items():
            ax.add_collection(LineCollection(segs, colors=colors[s], linewidths=0.6, label=s))
            if tool is not None:
                ax.fill(tool[:, 0], tool[:, 1], color="0.85", zorder=0)
            near = segs[(segs[:, :, 0] > -1.0).all(axis=1) & (segs[:, :, 0] < 0.3).all(axis=1)]
            top = max(top, float(near[:, :, 1].max()) if near.size else 0.0)
        ax.set_xlim(-1.0, 0.3)
        ax.set_ylim(0.3, max(top, 0.6) + 0.05)
        ax.set_aspect("equal")
        ax.set_title(f"{v} m/s", fontsize=8)
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[len(speeds):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=6, loc="upper left")
    fig.suptitle(f"{study}: final chip, explicit (red) and implicit (blue); x from the tool tip (mm)", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return len(speeds)


# --------------------------------------------------------------------------- the page
def build(folders: list[Path], out: Path) -> str:
    """Write ``out/paper_tables.md`` and ``out/figures/*.png`` from the study folders given and
    the tables of ``out/studies/``; return the page."""
    data = load(folders, out)
    all_runs = {s: runs(s, data.get(s)) for s in STUDIES}
    pred, fit_what, model_cross = predictions(all_runs)
    fit = fitted_pair(all_runs)
    fitted = {(fit[0], (fit[1], s)) for s in SCHEMES} if fit else set()
    measured_cross = {s: measured_crossover(all_runs[s]) for s in ("paper_table4", "paper_table5")}
    lock_mixed = {r.key[0]: r for r in all_runs["paper_locking"] if r.done and r.key[1] == "mixed"}
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)

    n34 = sum(r.done for s in ("paper_table4", "paper_table5") for r in all_runs[s] if r.paper)
    count = {s: (sum(r.done for r in all_runs[s] if r.paper), len(paper_runs(s))) for s in STUDIES}
    failed = [r for s in STUDIES for r in all_runs[s] if r.state == "failed"]
    partial = [r for s in STUDIES for r in all_runs[s] if r.state == "partial"]
    sources = ", ".join(f"{s}: `{data[s]['source']}`" for s in STUDIES if s in data) or "none"
    P = [
        "# The paper's study, measured",
        "",
        f"**Measured: {n34} of the paper's 34 runs** (Table 4: {count['paper_table4'][0]} of 18, Table 5: "
        f"{count['paper_table5'][0]} of 16), **Table 3: {count['paper_table3'][0]} of 4**, **locking: "
        f"{count['paper_locking'][0]} of 4**"
        + (f"; {len(failed)} failed" if failed else "") + (f"; {len(partial)} running or interrupted" if partial else "")
        + ". A run not made yet shows the paper's value and `pending`.",
        "",
        "Each run is one case of `pfem-skfem study validation/studies/<study>.toml`, on this machine (2 "
        "cores, one single-threaded worker per case); the paper's values are in brackets (vectorized "
        "MATLAB on a Xeon E5-1660 v3; forces per mm of thickness). Generated by "
        "`python validation/paper/paper_tables.py [STUDY_FOLDER ...]` from " + sources + ". Times are those of "
        "the code at the commit each study ran at.",
        "",
    ]
    # totals
    every = [r for s in STUDIES for r in all_runs[s]]
    w34, c34, p34, _ = totals([r for s in ("paper_table4", "paper_table5") for r in all_runs[s] if r.paper])
    wall_all, cpu_all, _, n_all = totals(every)
    P += ["## Total time", "",
          f"The 34 runs of Tables 4 and 5: **{w34:.2f} h of wall time, {c34:.2f} h of CPU time** over the "
          f"{n34} measured (the paper: {p34:.2f} h for those runs, **{PAPER_TOTAL_H} h** for all 34). The whole "
          f"study with Table 3 and the locking runs: {wall_all:.2f} h of wall, {cpu_all:.2f} h of CPU time over "
          f"{n_all} measured runs (the paper gives 6.67 h for Table 3 and no time for the locking runs). "
          f"Wall time is each case's own, summed (cases run side by side, one per worker); where the "
          f"machine also ran other jobs it includes waiting for a core, which the CPU time does not.", ""]

    # Tables 4, 5 and the model
    P += ["## Tables 4 and 5: computing time and steps", "",
          "`model h`: the cost model of `validation/paper/paper_comparison.py` (`speed_model`, "
          "`predict_seconds`), a predictor only: fitted to "
          + (f"{fit_what}, it predicts every other run (explicit steps ∝ 1/V at the fitted per-step "
             f"cost plus remeshing and output per mm; implicit time per mm constant); `model error` = "
             f"(predicted − measured) / measured. The model's crossover: {model_cross:.1f} m/s."
             if fit_what else "no speed has both schemes measured yet, so it is not fitted.")
          + "", ""]
    for study in ("paper_table4", "paper_table5"):
        P += [f"### Table {study[-1]} ({TRAVEL_MM[study]:g} mm of travel)", ""] + timing_table(
            study, all_runs[study], pred, fitted) + [""]
    fig_wall(all_runs, pred, model_cross, measured_cross, figs / "wall_time_vs_speed.png")
    P += ["![wall time against speed](figures/wall_time_vs_speed.png)", "", "## The crossover speed", ""]
    for study in ("paper_table4", "paper_table5"):
        p = pairs(all_runs[study])
        c = measured_cross[study]
        if c is not None:
            P.append(f"- Table {study[-1]}: the measured explicit − implicit wall time changes sign at "
                     f"**{c:.1f} m/s** (linear interpolation; paper: {PAPER_CROSSOVER_M_S:g} m/s).")
        elif p:
            d = {v: q["explicit"].wall_s - q["implicit"].wall_s for v, q in p.items()}
            side = "faster" if all(x < 0 for x in d.values()) else "slower"
            at = f"{len(p)} measured speeds ({min(p)}–{max(p)} m/s)" if len(p) > 1 else f"1 measured speed ({min(p)} m/s)"
            P.append(f"- Table {study[-1]}: no change of sign at the {at}: "
                     f"the explicit scheme is {side} at all of them, so the crossover is "
                     f"{'below' if side == 'faster' else 'above'} {min(p) if side == 'faster' else max(p)} m/s "
                     f"(paper: {PAPER_CROSSOVER_M_S:g} m/s).")
        else:
            P.append(f"- Table {study[-1]}: pending (no speed with both schemes measured).")
    P += ["", "Measured per-step costs (ms per step = the run's wall time / its steps):", ""]
    P += cost_table(all_runs) + [""] + why_crossover(all_runs, measured_cross) + [""]

    # Table 6
    P += ["## Table 6: steady cutting and feed forces (N/mm), Table 4's runs (1 mm)", ""]
    bars = mesh_error_bars(out / "converged_reference.csv")
    with_bars = sorted({int(v) if v == int(v) else v for v, _, _ in bars})
    P += forces_table(all_runs["paper_table4"], lock_mixed, bars)
    P += ["", "Δ = |implicit − explicit| / implicit; the paper's Δ as printed (its 13 m/s ΔF_c, 0.33, "
          "does not follow from its forces: 0.22)."
          + (f" ±: the mesh error bar of the paper's mesh, relative, measured at "
             f"{', '.join(f'{v:g}' for v in with_bars)} m/s by a mesh-convergence study of the same cut "
             f"(GCI of the finest three levels, or the spread of the levels where they do not converge "
             f"monotonically: `validation/results/converged_reference.md`); the other speeds have "
             f"none measured. A difference from the paper smaller than it is not resolved by the "
             f"mesh." if bars else "")
          + (" †: the locking study's mixed case at 10 m/s, the same cut (scene, 1 mm, mixed element) "
             "as Table 4's, while Table 4's own is pending." if lock_mixed else ""),
          "", "Forces of Table 5's runs (0.5 mm, steady window 0.25–0.5 mm; the paper gives none):", ""]
    P += table5_forces(all_runs["paper_table5"], bars) + [""]
    fig_forces(all_runs, figs / "forces_vs_speed.png")
    P += ["![forces against speed](figures/forces_vs_speed.png)", ""]

    # Table 3
    P += ["## Table 3: implicit time steps against computing time (20 m/s, 1 mm)", ""]
    P += table3_table(all_runs["paper_table3"])
    P += ["", "Its 2500-step run is the cut of Table 4's 20 m/s implicit run (the paper gives 0.97 h for both)."]
    fig_table3(all_runs["paper_table3"], figs / "table3_time_vs_steps.png")
    P += ["", "![Table 3](figures/table3_time_vs_steps.png)", ""]

    # locking
    P += ["## Locking: mixed against irreducible element (Sect. 7.5, Figs. 18–19; 10 m/s, 1 mm)", ""]
    P += locking_table(all_runs["paper_locking"])
    P += ["", "The paper's mixed values are Table 6's 10 m/s row; for the irreducible element it gives only "
          "the excess (≈10 N, 6 %). The same comparison on a sequence of meshes: `validation/results/locking.md`.", ""]

    # fields
    P += ["## Field maxima (Sect. 7.3; Table 4's runs at 1 and 10 m/s)", ""]
    P += fields_table(all_runs["paper_table4"], lock_mixed, bars)
    P += ["", "Ours are maxima over the whole run (`summary.json`); the paper's are read off its contour plots "
          "(Figs. 7–12), \"around\"." + (" †: as in Table 6." if lock_mixed else "")
          + (" ±: as in Table 6, the relative mesh error bar of the maximum temperature on the paper's "
             "mesh (at 1 m/s the mesh study cuts 0.5 mm, not 1 mm: its relative bar is applied)."
             if any(k[2] == "max_temperature_K" and k[0] in (1.0, 10.0) for k in bars) else ""), ""]

    # chips
    P += ["## Chip shapes (Fig. 5)", ""]
    for study in ("paper_table4", "paper_table5"):
        png = figs / f"chip_outlines_{study}.png"
        drawn = fig_chips(study, all_runs[study], png, out / "studies" / "outlines")
        if drawn:
            P += [f"Table {study[-1]}: {drawn} speed{'s' if drawn > 1 else ''}, from the final state of each "
                  f"run (outlines kept in `studies/outlines/{study}/`).", "",
                  f"![chips {study}](figures/{png.name})", ""]
        else:
            P += [f"Table {study[-1]}: not available — the chip outlines come from the run folders "
                  f"(`python validation/paper/paper_tables.py /path/to/{study}`), "
                  + ("which were not kept." if study in data else "and the study has not been run."), ""]

    if failed:
        P += ["## Failed runs", ""] + [f"- {r.study} {r.key}: {r.row.get('cause') or 'no cause recorded'}"
                                       for r in failed] + [""]
    text = "\n".join(P)
    (out / "paper_tables.md").write_text(text)
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folders", nargs="*", type=Path, help="study folders (with results.csv)")
    ap.add_argument("--out", type=Path, default=RESULTS,
                    help="results folder: the page, figures/ and studies/ (default validation/results)")
    args = ap.parse_args(argv)
    print(build(args.folders, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
