"""What the validation scripts share: paths, old force names, the paper's numbers, the reduced cut.

The one module the scripts of ``validation/<group>/`` import from each other's work (each puts
``validation/`` on ``sys.path`` and does ``from common import ...``); no script imports another
script (the Richardson extrapolation that ``verification/converged_reference.py`` and
``verification/speed_accuracy.py`` use is the package's, :mod:`pfem_skfem.verify.richardson`;
``verification/richardson.py`` is its command line). Sections:

* paths: ``VALIDATION``, ``RESULTS`` (``validation/results/``, the pages), ``SCENES``, ``STUDIES``;
* the force names of folders written before forces were renamed to ``_N_per_mm`` (issue 12):
  the package writes and reads one set of names (``Fc_N_per_mm``, ...), but the scripts are pointed
  at run folders, study folders and row caches that took hours to make and may predate the rename
  (``forces.csv`` with ``Fc_N``, ``summary.json`` with ``steady.Fc_N``, a study's ``results.csv``,
  the ``rows.json`` of :func:`run_one`), so they read them through :func:`renamed`,
  :func:`read_summary`, :func:`read_forces`, :func:`renamed_csv`;
* the mesh error bar of the paper's mesh (issue 15 item 1), from
  ``validation/results/converged_reference.csv`` (written by ``verification/converged_reference.py``),
  printed beside every comparison with the paper: :func:`paper_mesh_rows`, :func:`mesh_error_bars`,
  :func:`with_bar`;
* the paper's Tables 4-6 and field maxima (``TABLE4``, ``TABLE5``, ``TABLE6``, ``FIELDS``) and the
  speed model that predicts Table 4 from one pair of runs (:func:`speed_model`,
  :func:`predict_seconds`);
* the reduced cut (``COARSE``, :func:`reduced_scene`: the paper's scene on a coarse mesh and a short
  travel) and one cached run of it (:func:`run_one`, :func:`sampling_error`), the unit of the
  decision studies of ``validation/decisions/``.

Units: mm, s, N/mm (forces per mm of thickness), h or s for times as named.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

#: ``validation/``
VALIDATION = Path(__file__).resolve().parent
#: the results pages and tables (``validation/results/``; the package reads a trade table from here)
RESULTS = VALIDATION / "results"
#: the paper's reference scenes (``validation/scenes/aisi4340_<speed>.toml``)
SCENES = VALIDATION / "scenes"
#: the shipped study files (``validation/studies/*.toml``)
STUDIES = VALIDATION / "studies"


# ------------------------------------------------------------------------------ old force names
#: old name -> new name (forces per mm of thickness)
OLD_TO_NEW = {"Fc_N": "Fc_N_per_mm", "Ff_N": "Ff_N_per_mm",
              "Fc_filtered_N": "Fc_filtered_N_per_mm", "Ff_filtered_N": "Ff_filtered_N_per_mm",
              "Fc_se_N": "Fc_se_N_per_mm", "Ff_se_N": "Ff_se_N_per_mm"}


def renamed(row: dict) -> dict:
    """``row`` with its old keys renamed (a copy; other keys as they are)."""
    return {OLD_TO_NEW.get(k, k): v for k, v in row.items()}


def read_summary(run_dir) -> dict:
    """A run's ``summary.json``, its ``steady`` block with the new names."""
    s = json.loads((Path(run_dir) / "summary.json").read_text())
    if isinstance(s.get("steady"), dict):
        s["steady"] = renamed(s["steady"])
    return s


def read_forces(path) -> dict[str, np.ndarray]:
    """:func:`pfem_skfem.io.read_forces` of a ``forces.csv`` with either header."""
    from pfem_skfem.io import read_forces as read_new
    from pfem_skfem.io.force_log import FORCE_COLUMNS

    text = Path(path).read_text()
    head = text.split("\n", 1)[0].strip().split(",")
    if head == list(FORCE_COLUMNS) or [OLD_TO_NEW.get(c, c) for c in head] != list(FORCE_COLUMNS):
        return read_new(path)  # a current log, or not a force log (read_forces says so)
    # the same columns in the same order under the old names: complete data lines only, as read_forces
    rows = [ln for ln in text.splitlines(keepends=True)[1:]
            if ln.endswith("\n") and len(ln.split(",")) == len(FORCE_COLUMNS)]
    data = np.loadtxt(rows, delimiter=",", ndmin=2) if rows else np.zeros((0, len(FORCE_COLUMNS)))
    return {c: data[:, k].copy() for k, c in enumerate(FORCE_COLUMNS)}


def renamed_csv(data: bytes) -> bytes:
    """CSV bytes with the old names of the header line renamed; the rest byte for byte."""
    head, nl, rest = data.partition(b"\n")
    cr = b"\r" if head.endswith(b"\r") else b""
    names = head[:len(head) - len(cr)].decode().split(",")
    return ",".join(OLD_TO_NEW.get(c, c) for c in names).encode() + cr + nl + rest


# ---------------------------------------------------------------- mesh error bar of the paper's mesh
#: the columns of converged_reference.csv read as numbers (an empty cell is None)
_NUMBERS = ("speed_m_s", "value", "error_bar", "order", "extrapolated", "paper_value")


def paper_mesh_rows(path: Path | None = None) -> list[dict]:
    """The rows of ``validation/results/converged_reference.csv`` (written by
    ``converged_reference.py``) on the paper's mesh and of the paper's model, with the columns of
    :data:`_NUMBERS` as floats (None where the script wrote an empty cell: a number it has not
    got); [] without the table. A mesh study of another model (e.g. isothermal) is left out: its
    bars are not those of the paper's numbers."""
    path = path or RESULTS / "converged_reference.csv"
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


# ------------------------------------------------------------------- the paper's numbers and model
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
    speed (same keys as for :func:`speed_model`). A predictor only: ``validation/paper/paper_tables.py``
    checks it against the measured rows."""
    v0, per_step_e, steps_mm_e0, fixed_mm_e, implicit_mm = _model_terms(explicit, implicit)
    return implicit_mm * travel_mm, (per_step_e * steps_mm_e0 * v0 / speed + fixed_mm_e) * travel_mm


# ------------------------------------------------------------------------------------ reduced cut
COARSE = {"mesh": {"spacing_fine_mm": 0.025, "spacing_coarse_mm": 0.15, "h_min_mm": 0.008},
          "output": {"frame_every_mm": 0.05, "plots": False, "checkpoint_every_mm": 1.0}}


def reduced_scene(travel: float, speed: float = 10.0):
    """The paper's scene at ``speed`` m/s (``scenes/aisi4340_<speed>.toml``, or the 10 m/s scene
    at that speed if there is none), coarsened (``COARSE``) and cut short to ``travel`` mm."""
    from pfem_skfem.cutting import load_scene

    path = SCENES / f"aisi4340_{speed:g}.toml"
    scene = load_scene(path if path.exists() else SCENES / "aisi4340_10.toml")
    edits = {section: dict(values) for section, values in COARSE.items()}
    edits["cut"] = {"speed_m_s": float(speed), "travel_mm": travel}
    edits["output"]["steady_window_mm"] = [0.5 * travel, travel]
    return scene.replace(**edits)


def run_one(travel, steps_per_mm=2500, penalty_E_hmin=100.0, contact="augmented", out="runs/contact_convergence",
            scheme="implicit", speed=None, edits=None, impact=None):
    """One reduced cut; returns the row of the table (dict). Rows are cached in ``out/rows.json``
    by tag, so an interrupted sweep resumes (delete the file to recompute)."""
    from pfem_skfem.cutting import run_scene

    scene = reduced_scene(travel)
    change = {"implicit": {"steps_per_mm": float(steps_per_mm)},
              "tool": {"penalty_E_hmin": float(penalty_E_hmin), "contact": contact}}
    if speed is not None:
        change["cut"] = {"speed_m_s": float(speed)}
    for (section, key), value in (edits or {}).items():
        change.setdefault(section, {})[key] = value
    edits = {k: v for k, v in (edits or {}).items() if k != ("tool", "implicit_impact")}
    if impact is not None:
        change["tool"]["implicit_impact"] = impact
    scene = scene.replace(**change)
    tag = f"{scheme}_{contact}_{steps_per_mm}_{penalty_E_hmin:g}_{travel:g}" + "".join(
        f"_{k}={v}" for (_, k), v in sorted(edits.items())) + ("" if speed in (None, 10.0) else f"_v{speed:g}")
    if scheme == "implicit":
        tag += "_" + scene.tool_section.implicit_impact
    cache = Path(out) / "rows.json"
    rows = {t: renamed(r) for t, r in json.loads(cache.read_text()).items()} if cache.exists() else {}
    if tag in rows:
        rows[tag].update(sampling_error(Path(out) / tag, scene))
        return rows[tag]
    s = run_scene(scene, Path(out) / tag, scheme=scheme, progress=False, overwrite=True)
    rows[tag] = {"scheme": scheme, "contact": contact, "impact": scene.tool_section.implicit_impact,
                 "steps_per_mm": steps_per_mm, "penalty_E_hmin": penalty_E_hmin,
                 "Fc_N_per_mm": s["steady"]["Fc_N_per_mm"], "Ff_N_per_mm": s["steady"]["Ff_N_per_mm"],
                 "steps": s["steps"], "particles_end": s["particles_end"],
                 "newton_per_step": s.get("newton_iterations_per_step"),
                 "max_penetration_mm": s["max_penetration_mm"], "wall_s": s["wall_time_s"]["total"]}
    rows[tag].update(sampling_error(Path(out) / tag, scene))
    cache.write_text(json.dumps(rows, indent=1))
    return rows[tag]


def sampling_error(folder, scene):
    """Standard error (N) of the steady means F_c, F_f of a run from its ``forces.csv``: the standard
    deviation of the low-pass filtered force over the window divided by √(window / wavelength),
    the number of independent samples the filter leaves. Run-to-run differences below about twice
    this are the sampling noise of the window, not a systematic effect."""
    d = read_forces(Path(folder) / "forces.csv")
    a, b = scene.steady_window
    w = (d["travel_mm"] >= a) & (d["travel_mm"] <= b)
    n = max((b - a) / scene.output.filter_wavelength_mm, 1.0)
    return {"Fc_se_N_per_mm": float(d["Fc_filtered_N_per_mm"][w].std() / np.sqrt(n)),
            "Ff_se_N_per_mm": float(d["Ff_filtered_N_per_mm"][w].std() / np.sqrt(n))}
