"""Stability matrix over the axes a user varies (issue 14): every case ends sane or stopped by name.

Each case is the paper's scene (``validation/scenes/aisi4340_10.toml``) on a reduced workpiece and
mesh (``BASE``: 1 mm × 0.5 mm instead of 2 mm × 0.5 mm, the coarse cloud of
``validation/paper/reduced_cut.py``: spacing 0.025 mm in the cut layer, h_min 0.008 mm) over a short
tool travel (0.04 mm unless the case says otherwise), with one axis moved: cutting speed, explicit
CFL factor and step rule, implicit steps per mm, tool radius, rake and flank angles, depth of cut,
initial temperature, friction, mesh size, formulation. Both schemes where the cost allows.

Every case runs in its own process (``--worker``) under a timeout, and ends in one of:

* ``completed`` — status "completed" in ``summary.json`` and the results are sane: steady F_c > 0
  and finite, F_f finite, F_c below a nonsense ceiling of 20 (A + B) d, a chip (a particle of the
  cut layer risen above the original surface by a quarter of min(depth, travel)), no particle
  inside the tool at the end (gap ≥ −0.05 h_min), and (explicit) the last energy balance within
  its tolerance;
* ``SceneError`` — refused before the start; the message names the key;
* ``TooLong`` — an explicit run refused by :func:`~pfem_skfem.cutting.planning.budget.preflight` (its
  estimated wall time is above ``--max-hours``: the matrix uses ``BUDGET_S``, 0.5 h for the
  paper-size cases);
* ``failed:<kind>`` — a :class:`~pfem_skfem.integrators.NumericalFailure` of that kind stopped the
  run, with the step and travel in the message and ``FAILED.txt``, ``failure.vtu``,
  ``checkpoint.npz`` and a "failed" ``summary.json`` on disk (checked);
* ``FAIL`` — anything else: an unexpected exception (also one the run wraps as an "unexpected"
  failure), a missing last good state, a timeout, or a "completed" run with results that are not
  sane.

Usage::

    python validation/decisions/extremes.py                    # the whole matrix, one case at a time (86 cases, ~11 min)
    python validation/decisions/extremes.py --quick            # the fast subset of tests/test_extremes.py (~30 s)
    python validation/decisions/extremes.py --only speed       # cases whose name contains "speed"
    python validation/decisions/extremes.py --list             # the case names
    python validation/decisions/extremes.py --json --no-write  # one JSON object on stdout, no results page
    python validation/decisions/extremes.py --reread          # rewrite the results page from the records in --out

Writes ``validation/results/extremes.{md,csv}`` (unless ``--no-write``; never for ``--quick`` or
``--only``, which are partial) and each case's run folder under ``--out`` (default
``runs/extremes``).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import subprocess
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS, SCENES  # noqa: E402
ROOT = HERE.parents[1]

#: The reduced scene every case starts from: the reduced cut's coarse cloud (validation/paper/reduced_cut.py
#: COARSE) on half the workpiece length (the far edge is 0.9 mm from the tool at the end of the
#: travel), output reduced to what the checks read.
BASE = {
    "workpiece": {"length_mm": 1.0},
    "mesh": {"spacing_fine_mm": 0.025, "spacing_coarse_mm": 0.15, "h_min_mm": 0.008},
    "output": {"plots": False, "checkpoint_every_mm": 10.0},
}
TRAVEL = 0.04          # mm, default travel of a case
TIMEOUT = 180.0        # s, default wall-time limit of a case's process (a hang is a FAIL)
BUDGET_S = 120.0       # s, the --max-hours the matrix gives an explicit case (as hours)

OUTCOMES = ("completed", "SceneError", "TooLong", "failed", "FAIL")


@dataclass
class Case:
    name: str
    axis: str
    value: object
    scheme: str
    edits: dict = field(default_factory=dict)      # section -> key -> value, over BASE
    travel: float = TRAVEL
    max_hours: float | None = None                 # explicit preflight limit (None: BUDGET_S)
    paper_size: bool = False                       # the paper's scene (no BASE), e.g. for TooLong
    timeout: float = TIMEOUT
    expect: str | None = None                      # the outcome documented by the matrix (quick test)


def _both(name, axis, value, edits, schemes=("explicit", "implicit"), **kw):
    return [Case(f"{name}_{s[:3]}", axis, value, s, copy.deepcopy(edits), **kw) for s in schemes]


def cases() -> list[Case]:
    """The matrix, cheapest axis first within each group."""
    c: list[Case] = []
    c += _both("baseline", "baseline", "10 m/s", {})
    # cutting speed (m/s): explicit steps grow as 1/V; the slowest meets the preflight refusal
    for v in (0.05, 0.5, 1.0, 30.0, 100.0, 300.0):
        c += _both(f"speed_{v:g}", "speed_m_s", v, {"cut": {"speed_m_s": v}})
    c.append(Case("speed_300.5_imp", "speed_m_s", 300.5, "implicit", {"cut": {"speed_m_s": 300.5}}))
    # the explicit scheme at 1 m/s on a travel it can afford (7,000 steps for 0.01 mm)
    c.append(Case("speed_1_short_exp", "speed_m_s", 1.0, "explicit", {"cut": {"speed_m_s": 1.0}},
                  travel=0.01))
    # the paper-size scene (h_min 0.004 mm, 2 mm workpiece, 1 mm of travel) at slow speeds: the
    # preflight refuses the explicit run above --max-hours 0.5 (its estimate: about 1 and 2 h; the
    # paper's 1 m/s explicit cut measured 0.84 h, validation/results/paper_tables.md)
    for v in (0.5, 1.0):
        c.append(Case(f"paper_size_speed_{v:g}_exp", "speed_m_s", v, "explicit",
                      {"cut": {"speed_m_s": v}}, travel=1.0, max_hours=0.5, paper_size=True))
    # explicit CFL factor and step rule (10 m/s)
    for cfl in (0.3, 0.95, 1.0, 1.5, 3.0):
        c.append(Case(f"cfl_{cfl:g}_exp", "explicit.cfl", cfl, "explicit", {"explicit": {"cfl": cfl}},
                      travel=0.02 if cfl < 0.5 else TRAVEL))
    for rule, cfl in (("paper", 0.8), ("paper", 1.0), ("global", 1.0), ("element", 1.0)):
        c.append(Case(f"cfl_{cfl:g}_{rule}_exp", "explicit.time_step_rule", f"{rule}, cfl {cfl:g}",
                      "explicit", {"explicit": {"cfl": cfl, "time_step_rule": rule}}))
    # implicit steps per mm (10 m/s); the finest on a shorter travel
    for n in (25, 100, 250, 1000, 5000, 20000):
        c.append(Case(f"steps_{n}_imp", "implicit.steps_per_mm", n, "implicit",
                      {"implicit": {"steps_per_mm": float(n)}}, travel=0.01 if n >= 20000 else TRAVEL))
    # Newton allowed one iteration and no step cut: the first contact stops the run by name
    c.append(Case("newton_1it_imp", "implicit.max_iterations", "1, max_cuts 0", "implicit",
                  {"implicit": {"max_iterations": 1, "max_cuts": 0}}))
    # start gap: the first contact at another travel than the first remesh (default: both 0.002 mm)
    for g in (0.0, 0.001, 0.003, 0.005):
        c += _both(f"start_gap_{g:g}", "cut.start_gap_mm", g, {"cut": {"start_gap_mm": g}})
    # tool radius (depth 0.1 mm): sharp, default d/4, d/2, d
    for r in (0.0, 0.05, 0.1):
        c += _both(f"radius_{r:g}", "tool.radius_mm", r, {"tool": {"radius_mm": r}})
    # rake and flank angles
    for a in (-30.0, 30.0):
        c += _both(f"rake_{a:g}", "tool.rake_angle_deg", a, {"tool": {"rake_angle_deg": a}})
    # the ends of the range (-45, 45); at -44° the chip rises above d/4 only after ~0.05 mm
    c += _both("rake_-44", "tool.rake_angle_deg", -44.0, {"tool": {"rake_angle_deg": -44.0}}, travel=0.1)
    c += _both("rake_44", "tool.rake_angle_deg", 44.0, {"tool": {"rake_angle_deg": 44.0}})
    c.append(Case("rake_45_exp", "tool.rake_angle_deg", 45.0, "explicit", {"tool": {"rake_angle_deg": 45.0}}))
    for a in (1.0, 29.0):
        c += _both(f"flank_{a:g}", "tool.flank_angle_deg", a, {"tool": {"flank_angle_deg": a}})
    c.append(Case("flank_30_exp", "tool.flank_angle_deg", 30.0, "explicit", {"tool": {"flank_angle_deg": 30.0}}))
    # depth of cut: 2 h_min (with the sharp tool and the default one), 3× the default
    c += _both("depth_2hmin", "cut.depth_mm", 0.016, {"cut": {"depth_mm": 0.016}})
    c += _both("depth_2hmin_sharp", "cut.depth_mm", "0.016, R 0", {"cut": {"depth_mm": 0.016},
                                                                  "tool": {"radius_mm": 0.0}})
    c += _both("depth_0.3", "cut.depth_mm", 0.3, {"cut": {"depth_mm": 0.3}, "mesh": {"fine_depth_mm": 0.35}})
    # initial temperature (T_melt 1648 K)
    for frac in (0.5, 0.95):
        T = round(frac * 1648.0, 1)
        c += _both(f"temperature_{frac:g}Tm", "workpiece.temperature_K", T, {"workpiece": {"temperature_K": T}})
    c.append(Case("temperature_1Tm_exp", "workpiece.temperature_K", 1648.0, "explicit",
                  {"workpiece": {"temperature_K": 1648.0}}))
    # friction
    for mu in (0.5, 1.0):
        c += _both(f"friction_{mu:g}", "tool.friction", mu, {"tool": {"friction": mu}})
    c.append(Case("friction_1.5_imp", "tool.friction", 1.5, "implicit", {"tool": {"friction": 1.5}}))
    # mesh: very coarse (2.5 particles across the depth), very fine (the paper's h_min) on a tiny travel
    coarse = {"mesh": {"spacing_fine_mm": 0.05, "spacing_coarse_mm": 0.2, "h_min_mm": 0.02}}
    fine = {"mesh": {"spacing_fine_mm": 0.01, "spacing_coarse_mm": 0.1, "h_min_mm": 0.004}}
    c += _both("mesh_coarse", "mesh", "0.05 / h_min 0.02", coarse)
    coarsest = {"mesh": {"spacing_fine_mm": 0.1, "spacing_coarse_mm": 0.2, "h_min_mm": 0.05}}
    c += _both("mesh_coarsest", "mesh", "0.1 / h_min 0.05", coarsest)
    c += _both("mesh_fine", "mesh", "0.01 / h_min 0.004", fine, travel=0.005)
    # formulation
    c += _both("irreducible", "scheme.formulation", "irreducible", {"scheme": {"formulation": "irreducible"}})
    c += _both("nodal_pressure", "scheme.formulation", "nodal_pressure",
               {"scheme": {"formulation": "nodal_pressure"}})
    # physics switches: adiabatic, isothermal, self-contact modelled (nothing lands in 0.04 mm:
    # the model is on, validation/decisions/self_contact_cut.py shows the landing)
    c += _both("adiabatic", "physics.conduction", False, {"physics": {"conduction": False}})
    c += _both("isothermal", "physics.thermal", False, {"physics": {"thermal": False}})
    c += _both("self_contact_on", "physics.self_contact", True, {"physics": {"self_contact": True}})
    # mass scaling (explicit only): within the measured safe range at 5 m/s, the guard's stop far
    # above it, the end of the range, and the implicit refusal
    for f in (100.0, 1e4):
        c.append(Case(f"mass_scaling_{f:g}_exp", "explicit.mass_scaling", f, "explicit",
                      {"cut": {"speed_m_s": 5.0}, "explicit": {"mass_scaling": f}}))
    c.append(Case("mass_scaling_1e4+_exp", "explicit.mass_scaling", 1.5e4, "explicit",
                  {"explicit": {"mass_scaling": 1.5e4}}))
    c.append(Case("mass_scaling_10_imp", "explicit.mass_scaling", 10.0, "implicit",
                  {"explicit": {"mass_scaling": 10.0}}))
    return c


#: the fast subset of tests/test_extremes.py: a SceneError, a TooLong refusal, a completed-sane
#: case of each scheme and a named NumericalFailure (no explicit step size above the stable one
#: is left to try: the scene refuses cfl > 1, and every rule at cfl 1 completes)
QUICK = ("cfl_1.5_exp", "speed_0.05_exp", "speed_300_exp", "speed_300_imp", "newton_1it_imp")


def case_by_name(name: str) -> Case:
    for c in cases():
        if c.name == name:
            return c
    raise KeyError(f"no case {name!r}; see --list")


# ---------------------------------------------------------------------------------------- worker
def scene_text(case: Case) -> str:
    """The case's scene as TOML text: the paper's 10 m/s scene, ``BASE`` (unless paper-size), the
    travel, cadences fitted to it, and the case's edits. Validated only when parsed, so that an
    out-of-range edit is refused by the scene schema as a user's file would be."""
    from pfem_skfem.cutting import load_scene
    from pfem_skfem.cutting.scene import toml_text

    scene = load_scene(SCENES / "aisi4340_10.toml")
    data = scene.to_dict()
    data["scene"]["name"] = case.name
    data["scheme"]["name"] = case.scheme      # the scene declares its scheme (no override)
    if not case.paper_size:
        for section, values in BASE.items():
            data[section].update(values)
        T = case.travel
        data["cut"]["travel_mm"] = T
        data["output"]["steady_window_mm"] = [0.5 * T, T]
        data["output"]["frame_every_mm"] = T
    for section, values in case.edits.items():
        data[section].update(values)
    return toml_text(data)


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def _sanity(run, summary: dict) -> list[str]:
    """The reasons the completed ``run`` is not sane (empty: sane)."""
    import numpy as np

    sc = run.scene
    bad = []
    st = summary.get("steady", {})
    Fc, Ff = st.get("Fc_N_per_mm"), st.get("Ff_N_per_mm")
    mat = run.material
    d, H, h_min = sc.cut.depth_mm, sc.workpiece.height_mm, sc.mesh.h_min_mm
    if not (_finite(Fc) and Fc > 0.0):
        bad.append(f"steady F_c = {Fc!r} is not positive and finite")
    elif Fc > 20.0 * (mat.A + mat.B) * d:
        bad.append(f"steady F_c = {Fc:.4g} N/mm is above 20 (A + B) d = {20 * (mat.A + mat.B) * d:.4g}")
    if not _finite(Ff):
        bad.append(f"steady F_f = {Ff!r} is not finite")
    s = run.state
    if not (np.all(np.isfinite(s.x)) and np.all(np.isfinite(s.T))):
        bad.append("non-finite positions or temperatures in the final state")
    cut_layer = run.x0[:, 1] > H - d
    rise = float((s.x[cut_layer, 1] - H).max()) if cut_layer.any() else float("nan")
    need = 0.25 * min(d, sc.cut.travel_mm)
    if not rise > need:
        bad.append(f"no chip: the cut layer rose {rise:.3g} mm above the surface (need > {need:.3g})")
    gap = float(run.tool0.position(s.t).gap(s.x).min())
    if gap < -0.05 * h_min:
        bad.append(f"a particle is {-gap:.3g} mm inside the tool at the end (> 0.05 h_min)")
    if run.scheme == "explicit":
        bal = run.integrator.balance
        _, signed, scale = bal.last
        if scale > 0 and abs(signed) > bal.tolerance * scale:
            bad.append(f"energy balance {abs(signed) / scale:.2%} of the largest term > {bal.tolerance:.0%}")
    status = json.loads((run.out / "summary.json").read_text()).get("status")
    if status != "completed":
        bad.append(f"summary.json status is {status!r}")
    return bad


def work(case: Case, out: Path) -> dict:
    """Run one case in this process; return its record (never raises)."""
    res = {"case": case.name, "axis": case.axis, "value": case.value, "scheme": case.scheme,
           "travel_mm": case.travel, "outcome": "FAIL", "cause": "", "steps": None, "wall_s": None,
           "Fc_N_per_mm": None, "Ff_N_per_mm": None, "particles": None, "estimate_s": None, "warnings": []}
    try:
        _work(case, out, res)
    except Exception as err:  # noqa: BLE001 - an unexpected exception is the FAIL outcome
        res["outcome"] = "FAIL"
        res["cause"] = f"unexpected {type(err).__name__}: {err}"
        res["traceback"] = traceback.format_exc()[-3000:]
    return res


def _work(case: Case, out: Path, res: dict) -> None:
    from pfem_skfem.cutting import CuttingRun, RunFailure, SceneError, parse_scene
    from pfem_skfem.cutting.planning.budget import TooLong, OutOfMemory, preflight
    from pfem_skfem.cutting.scene.meaning import scene_warnings
    from pfem_skfem.integrators import NumericalFailure

    try:
        scene = parse_scene(scene_text(case))
    except SceneError as err:
        res.update(outcome="SceneError", cause=str(err))
        return
    res["warnings"] = scene_warnings(scene)
    max_hours = case.max_hours if case.max_hours is not None else BUDGET_S / 3600.0
    try:
        est = preflight(scene, case.scheme, max_hours=max_hours)
    except TooLong as err:
        res.update(outcome="TooLong", cause=str(err))
        return
    except OutOfMemory as err:
        res.update(outcome="FAIL", cause=f"OutOfMemory: {err}")
        return
    except SceneError as err:
        res.update(outcome="SceneError", cause=str(err))
        return
    res["estimate_s"] = est.wall_s
    folder = out / case.name
    tic = time.perf_counter()
    run = CuttingRun(scene, folder, scheme=case.scheme, progress=False, overwrite=True)
    try:
        summary = run.run()
    except RunFailure as err:
        res["wall_s"] = time.perf_counter() - tic
        summary = json.loads((folder / "summary.json").read_text())
        res["steps"] = summary.get("steps")
        cause = err.__cause__
        files = [f for f in ("FAILED.txt", "failure.vtu", "checkpoint.npz") if not (folder / f).is_file()]
        status = summary.get("status", "")
        if not isinstance(cause, NumericalFailure):
            res.update(outcome="FAIL", cause=f"run failed on a non-numerical error: {err}")
        elif files or not status.startswith("failed"):
            res.update(outcome="FAIL", cause=f"{cause.kind} failure without its record "
                                             f"(missing {files}, status {status!r}): {err}")
        else:
            res.update(outcome=f"failed:{cause.kind}", kind=cause.kind, failed_step=cause.step,
                       failed_travel_mm=scene.speed * cause.time,
                       cause=f"{cause} at {scene.speed * cause.time:.4g} mm of travel")
        return
    except NumericalFailure as err:  # raised outside the run's own handler: not recorded
        res.update(outcome="FAIL", cause=f"NumericalFailure escaped the run's handler: {err}")
        return
    res["wall_s"] = time.perf_counter() - tic
    st = summary.get("steady", {})
    res.update(steps=summary["steps"], Fc_N_per_mm=st.get("Fc_N_per_mm"),
               Ff_N_per_mm=st.get("Ff_N_per_mm"),
               particles=f"{summary['particles_start']}→{summary['particles_end']}",
               remeshes=summary["remeshes"], rescue_remeshes=summary["rescue_remeshes"],
               max_penetration_mm=summary["max_penetration_mm"],
               max_temperature_K=summary["max_temperature_K"])
    bad = _sanity(run, summary)
    if bad:
        res.update(outcome="FAIL", cause="completed with results that are not sane: " + "; ".join(bad))
    else:
        res.update(outcome="completed", cause="sane")


# ---------------------------------------------------------------------------------------- driver
def run_case(case: Case, out: Path) -> dict:
    """Run ``case`` in a subprocess under its timeout; return its record."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    result_file = folder / f"{case.name}.result.json"
    result_file.unlink(missing_ok=True)
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(var, "1")
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", case.name, "--out", str(folder)]
    tic = time.perf_counter()
    try:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=case.timeout)
    except subprocess.TimeoutExpired:
        res = {"case": case.name, "axis": case.axis, "value": case.value, "scheme": case.scheme,
               "travel_mm": case.travel, "outcome": "FAIL",
               "cause": f"timeout: no result after {case.timeout:.0f} s"}
    else:
        if result_file.is_file():
            res = json.loads(result_file.read_text())
        else:
            res = {"case": case.name, "axis": case.axis, "value": case.value, "scheme": case.scheme,
                   "travel_mm": case.travel, "outcome": "FAIL",
                   "cause": f"worker exited {proc.returncode} without a result: "
                            f"{(proc.stderr or '').strip()[-500:]}"}
    res["process_s"] = time.perf_counter() - tic
    return res


def select(only: str | None = None, quick: bool = False) -> list[Case]:
    return [c for c in cases() if (not quick or c.name in QUICK) and (only is None or only in c.name)]


def run(only: str | None = None, quick: bool = False, out: str | Path = "runs/extremes",
        echo=None) -> dict:
    """Run the selected cases one at a time; return ``{"cases": [record, ...], "counts": {...}}``."""
    records = []
    for case in select(only, quick):
        r = run_case(case, Path(out))
        (Path(out) / f"{case.name}.result.json").write_text(json.dumps(r, indent=1, default=str))
        records.append(r)
        if echo:
            echo(f"{case.name:28s} {r['outcome']:18s} {r.get('process_s', 0):6.1f} s  "
                 f"{(r.get('cause') or '')[:150]}")
    return collect(records)


def collect(records: list[dict]) -> dict:
    """The results of ``records``: the records and their outcome counts."""
    counts = {"completed-sane": 0, "stopped-by-name": 0, "FAIL": 0}
    for r in records:
        counts[_group(r["outcome"])] += 1
    return {"travel_mm": TRAVEL, "base": BASE, "cases": records, "counts": counts}


def reread(only: str | None = None, quick: bool = False, out: str | Path = "runs/extremes") -> dict:
    """The results of the selected cases from their records in ``out`` (``--reread``: the page
    rewritten without running anything); a case without a record is a FAIL."""
    records = []
    for case in select(only, quick):
        f = Path(out) / f"{case.name}.result.json"
        records.append(json.loads(f.read_text()) if f.is_file() else
                       {"case": case.name, "axis": case.axis, "value": case.value, "scheme": case.scheme,
                        "travel_mm": case.travel, "outcome": "FAIL", "cause": f"no record {f}"})
    return collect(records)


def _group(outcome: str) -> str:
    if outcome == "completed":
        return "completed-sane"
    if outcome == "FAIL":
        return "FAIL"
    return "stopped-by-name"


COLUMNS = ("case", "axis", "value", "scheme", "travel_mm", "outcome", "cause", "steps", "wall_s",
           "estimate_s", "Fc_N_per_mm", "Ff_N_per_mm")


def _fmt(v, digits=1):
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def table(results: dict) -> str:
    """The results page (markdown)."""
    c = results["counts"]
    lines = [
        "# Stability matrix (validation/decisions/extremes.py)",
        "",
        f"The paper's scene on a reduced workpiece and mesh ({json.dumps(BASE['workpiece'])}, "
        f"{json.dumps(BASE['mesh'])}), {TRAVEL} mm of travel unless the travel column says "
        f"otherwise, one axis moved per case; steady forces over the second half of the travel "
        f"(N per mm of width). Explicit cases are refused above an estimated {BUDGET_S:.0f} s "
        f"(`--max-hours` {BUDGET_S / 3600:.3g}) except the paper-size ones (`--max-hours` 0.5).",
        "",
        f"Outcomes: {c['completed-sane']} completed with sane results, {c['stopped-by-name']} "
        f"stopped by name, {c['FAIL']} FAIL. Written by `python validation/decisions/extremes.py` (each case in "
        f"its own process, one at a time; the outcomes are defined in its docstring); wall = the "
        f"run in its process, estimate = the preflight estimate.",
        "",
        "| case | axis | value | scheme | travel (mm) | outcome | cause / kind | steps | wall (s) | "
        "estimate (s) | F_c | F_f |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results["cases"]:
        cause = (r.get("cause") or "").replace("|", "\\|").replace("\n", " ")
        if len(cause) > 300:
            cause = cause[:297] + "..."
        if r.get("warnings"):
            cause += " (warning: " + "; ".join(w.split(":")[0] for w in r["warnings"]) + ")"
        lines.append(f"| {r['case']} | {r['axis']} | {r['value']} | {r['scheme']} | {r['travel_mm']:g} | "
                     f"{r['outcome']} | {cause} | {_fmt(r.get('steps'))} | {_fmt(r.get('wall_s'))} | "
                     f"{_fmt(r.get('estimate_s'), 0)} | {_fmt(r.get('Fc_N_per_mm'))} | {_fmt(r.get('Ff_N_per_mm'))} |")
    pairs = scheme_pairs(results)
    if pairs:
        lines += ["", "## The two schemes side by side (cases completed with both)", "",
                  "| case | F_c explicit | F_c implicit | ΔF_c | F_f explicit | F_f implicit | ΔF_f |",
                  "|---|---|---|---|---|---|---|"]
        for p in pairs:
            lines.append(f"| {p['case']} | {p['Fc_exp']:.1f} | {p['Fc_imp']:.1f} | {p['dFc_pct']:+.1f} % | "
                         f"{p['Ff_exp']:.1f} | {p['Ff_imp']:.1f} | {p['dFf_N']:+.1f} N |")
    notes = [f"* **{k}**: {v}" for k, v in NOTES.items()
             if any(r["case"].startswith(k) for r in results["cases"])]
    if notes:
        lines += ["", "## Notes", ""] + notes
    return "\n".join(lines) + "\n"


#: what the matrix found, by case-name prefix (written under the table)
NOTES: dict[str, str] = {
    # what the matrix found, in words; every number of the page is in its table, made by this script
    "speed_0.05_exp": (
        "TooLong under the matrix's budget. The estimate column is the preflight model, the run model of "
        "`pfem-skfem plan` at nominal costs per particle (no calibration run): compare it with the wall "
        "column of the completed cases, which includes the process start and the first compilation."),
    "start_gap_0.001_exp": (
        "The start-gap and negative-rake explicit cases stopped with kind `energy` at their first tool "
        "contact before the fix of issue 14: the balance skipped the first 10 steps of a mesh (the "
        "start-up transient of a sudden start) but not the first contact of a run, whose transient was "
        "judged against the impact's own energy. The first contact now gets the same window "
        "(`tests/test_energy_balance.py`); these cases are rows of the table above."),
    "rake_-44": (
        "at -44° the chip rises above a quarter of the depth later than at 0°, hence the longer travel."),
    "steps_25_imp": (
        "refused by the scene's bound of 2 h_min of tool advance per implicit step (5 h_min here): before "
        "the bound it completed with F_c 158 N/mm, 12 % below the 179 N/mm of 250 steps/mm, a wrong "
        "answer that passed the checks (validation/results/scene_bounds.md). 100 steps/mm (1.25 h_min) "
        "is a step longer than the remesh cadence: Newton halves it and completes."),
    "depth_2hmin": (
        "refused by the scene's bound of at least one particle spacing across the depth of cut (0.64 "
        "here): before the bound these cases completed \"sane\" by the matrix's loose checks, but at "
        "this resolution the reduced cut's F_c is 7 % high (validation/results/scene_bounds.md)."),
    "newton_1it_imp": "a named failure by construction (one Newton iteration, no step cut).",
    "mesh_coarsest": (
        "one particle spacing across the depth (the scene's lower bound, with a warning: F_c 3 % and "
        "F_f 12 % high there on the reduced cut, validation/results/scene_bounds.md) and h_min = 2R: sane by the "
        "checks, but compare its F_f between the schemes in the table: not a usable mesh."),
    "cfl_1_paper_exp": (
        "Eq. 69 alone at cfl 1 is above the global estimate of the stable step and completes sane over "
        "this travel; cfl > 1 is refused, so the matrix's cheap named failure is `newton_1it_imp`."),
    "nodal_pressure_imp": (
        "refused at parse time: the implicit scheme has no nodal-pressure element. The same file "
        "run with `--scheme explicit` is accepted (the override is applied before the scene's "
        "meaning is checked; `tests/test_nodal_pressure.py`)."),
}


def scheme_pairs(results: dict) -> list[dict]:
    """Cases completed with both schemes: forces side by side (ΔF_c in % of the implicit one,
    ΔF_f in N: F_f can be near 0)."""
    done = {r["case"]: r for r in results["cases"] if r["outcome"] == "completed"}
    out = []
    for name, e in done.items():
        if not name.endswith("_exp") or name[:-4] + "_imp" not in done:
            continue
        i = done[name[:-4] + "_imp"]
        fc_e, fc_i = e["Fc_N_per_mm"], i["Fc_N_per_mm"]
        ff_e, ff_i = e["Ff_N_per_mm"], i["Ff_N_per_mm"]
        out.append({"case": name[:-4], "Fc_exp": fc_e, "Fc_imp": fc_i, "Ff_exp": ff_e, "Ff_imp": ff_i,
                    "dFc_pct": 100.0 * (fc_e - fc_i) / fc_i, "dFf_N": ff_e - ff_i})
    return out


def write_csv(results: dict, path: Path) -> None:
    import csv

    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS + ("process_s",))
        for r in results["cases"]:
            w.writerow([r.get(k) if not isinstance(r.get(k), float) else f"{r[k]:.4g}"
                        for k in COLUMNS + ("process_s",)])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="the fast subset (tests/test_extremes.py)")
    ap.add_argument("--only", metavar="SUBSTRING", help="only the cases whose name contains it")
    ap.add_argument("--out", default="runs/extremes", help="folder of the cases' runs")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--no-write", action="store_true", help="do not write validation/results/")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    ap.add_argument("--reread", action="store_true",
                    help="rewrite the results from the case records in --out, run nothing")
    ap.add_argument("--worker", metavar="CASE", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.list:
        for c in cases():
            print(f"{c.name:28s} {c.axis:26s} {c.value!s:22s} {c.scheme:9s} {c.travel:g} mm")
        return 0
    if args.worker:
        out = Path(args.out)
        res = work(case_by_name(args.worker), out)
        (out / f"{args.worker}.result.json").write_text(json.dumps(res, indent=1, default=str))
        return 0
    echo = None if args.json else print
    if args.reread:
        results = reread(args.only, args.quick, args.out)
    else:
        results = run(args.only, args.quick, args.out, echo=echo)
    if args.json:
        print(json.dumps(results, indent=1, default=str))
    else:
        print(table(results))
    if not args.no_write and not args.quick and args.only is None:
        res = RESULTS
        res.mkdir(exist_ok=True)
        (res / "extremes.md").write_text(table(results))
        write_csv(results, res / "extremes.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
