"""Converged references of the paper's cuts: Richardson extrapolation of a mesh-convergence study.

Issue 15 item 1. A study of ``validation/studies/mesh_convergence_*.toml`` runs one cut on several
meshes whose initial spacing and h_min are refined together; this script reads the study's results
table, groups the finished cases by cutting speed and scheme, and for each output

* ``F_c``, ``F_f``: the steady cutting and feed force (N/mm; the table's ``*_N_per_mm`` columns),
* ``max temperature``: the running maximum of the temperature over the cut (K),
* ``chip thickness``: the thickness of the chip cut in the steady window, at the end of the cut
  (mm; :func:`pfem_skfem.cutting.run.chip.chip_thickness`, measured by the current code on the
  case's last state, ``run/checkpoint.npz``, or else read from the ``chip`` block of its
  ``run/summary.json``; the study table does not hold it)

computes, with :mod:`pfem_skfem.verify.richardson` (Celik et al. 2008), the observed order of convergence, the value
extrapolated to h → 0 and the error bar of every level, above all of the paper's mesh (initial
spacing 0.025 mm, h_min 0.004 mm): the error bar to print beside every comparison with the paper.

What is computed from what:

* the representative mesh size of a level is its h_min (the studies refine the initial spacings by
  the same ratio; a sequence that does not is reported in the notes);
* the order, the extrapolation and their flags (oscillatory, divergent, within the noise) come from
  the **finest three** finished levels, Celik's procedure; with four or more levels the
  least-squares fit of all of them (Eça & Hoekstra 2014) and the order of each consecutive triple
  are shown beside it, so a coarse level outside the asymptotic range is seen without spoiling the
  extrapolation of the fine ones;
* the noise of a steady force is the drift of its window, |mean over the first half − mean over
  the second half| of the raw samples in ``run/forces.csv`` (largest over the levels used): a
  difference between levels not larger than it is not resolved (``richardson(noise=...)``); that
  of the chip thickness is the standard error of its median, 1.253 σ / √n with σ = IQR / 1.349
  over the n face pairs (the measure is a median along the chip), and its sensitivity to the
  face layer (0.10, 0.15, 0.25 of the depth of cut) is printed beside it;
* without a monotone convergence no extrapolation is claimed and the error bar is the spread of
  the levels (see :mod:`pfem_skfem.verify.richardson`);
* a level not finished (pending, running, failed) is listed with its state, and an output with
  fewer than three finished levels is "pending".

Usage::

    pfem-skfem study validation/studies/mesh_convergence_10.toml      # hours; resumable
    python validation/verification/converged_reference.py runs/mesh_convergence_10 [runs/mesh_convergence_1 ...]
    python validation/verification/converged_reference.py runs/mesh_convergence_10 --json   # every number
    python validation/verification/converged_reference.py FOLDER --no-write                 # print only

A study folder is read from its case folders (``cases/*/case.json``: the table rebuilt as
:func:`pfem_skfem.cutting.study.table.collect` does, so a study still running is read as far as it
got), or from its ``results.csv`` alone if it has no case folders. Writes
``validation/results/converged_reference.md`` and ``.csv`` (``--out-dir`` elsewhere).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
import tomllib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS  # noqa: E402

from common import read_forces, renamed  # noqa: E402  (folders made before the _N_per_mm rename)
from pfem_skfem.verify import least_squares, richardson  # noqa: E402

RESULTS = RESULTS

#: (column, label, unit, has a window drift)
OUTPUTS = (("Fc_N_per_mm", "F_c", "N/mm", True), ("Ff_N_per_mm", "F_f", "N/mm", True),
           ("max_temperature_K", "max temperature", "K", False),
           ("chip_thickness_mm", "chip thickness", "mm", True))
#: face layers (fractions of the depth of cut) whose chip thicknesses show the measure's
#: sensitivity to it (pfem_skfem.cutting.run.chip.FACE_LAYER is the one used)
CHIP_LAYERS = (0.10, 0.15, 0.25)
#: the paper's mesh (docs/physics.md §8): initial spacing in the cut layer and h_min (mm)
PAPER_MESH = {"spacing_fine_mm": 0.025, "h_min_mm": 0.004}
#: the paper's numbers per speed (m/s) and scheme: Table 6 forces (N/mm), field maxima (K)
PAPER_FORCES = {1: {"implicit": (195.5, 45.4), "explicit": (192.0, 45.2)},
                10: {"implicit": (180.2, 61.3), "explicit": (179.7, 59.6)}}
PAPER_MAX_T = {1: 686.0, 10: 920.0}

_MESH_KEYS = ("spacing_fine_mm", "spacing_coarse_mm", "h_min_mm")
_OVERRIDE = re.compile(r"mesh\.(spacing_fine_mm|spacing_coarse_mm|h_min_mm)=([-+0-9.eE]+)")
_WINDOW = re.compile(r"output\.steady_window_mm=\[([-+0-9.eE]+),\s*([-+0-9.eE]+)\]")
_NUMERIC = ("speed_m_s", "travel_mm", "Fc_N_per_mm", "Ff_N_per_mm", "max_temperature_K",
            "chip_thickness_mm", "particles_end", "wall_s", "cpu_s", "steps")


def _float(v):
    if v is None or v == "":
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _same(a, b, rtol=1e-6):
    return a is not None and b is not None and abs(a - b) <= rtol * max(abs(a), abs(b))


def _paper(speed, scheme, column):
    if speed is None:
        return None
    v = round(speed)
    if abs(speed - v) > 1e-9:
        return None
    if column in ("Fc_N_per_mm", "Ff_N_per_mm") and v in PAPER_FORCES:
        return PAPER_FORCES[v][scheme][0 if column == "Fc_N_per_mm" else 1]
    if column == "max_temperature_K":
        return PAPER_MAX_T.get(v)
    return None


def _enrich(folder: Path, row: dict) -> dict:
    """A table row with its mesh, speed, travel, window, chip thickness and window drift."""
    r = renamed(dict(row))
    for k in _NUMERIC:
        if k in r:
            r[k] = _float(r[k])
    case_dir = folder / "cases" / str(r.get("case"))
    for key, value in _OVERRIDE.findall(r.get("overrides") or ""):
        r[key] = float(value)
    w = _WINDOW.search(r.get("overrides") or "")
    override_window = [float(w.group(1)), float(w.group(2))] if w else None
    scene = {}
    try:
        scene = tomllib.loads((case_dir / "scene.toml").read_text())
    except (OSError, tomllib.TOMLDecodeError):
        pass
    for key in _MESH_KEYS:
        if r.get(key) is None:
            r[key] = _float(scene.get("mesh", {}).get(key))
    r["model"] = model_of(scene)
    if r.get("speed_m_s") is None:
        r["speed_m_s"] = _float(scene.get("cut", {}).get("speed_m_s"))
    if r.get("travel_mm") is None or r.get("state") != "done":
        r["travel_mm"] = _float(scene.get("cut", {}).get("travel_mm")) or r.get("travel_mm")
    summary = {}
    try:
        summary = json.loads((case_dir / "run" / "summary.json").read_text())
    except (OSError, ValueError):
        pass
    window = ((summary.get("steady") or {}).get("window_mm") or override_window
              or scene.get("output", {}).get("steady_window_mm"))
    r["window_mm"] = list(window) if window else None
    from pfem_skfem.verify.study import window_drift

    r["drift"] = window_drift(case_dir / "run", window) if window else {}
    chip_now = _chip_now(case_dir / "run") if r.get("state") == "done" else None
    if chip_now:
        r["chip_thickness_mm"] = chip_now["thickness_mm"]
        r["drift"]["chip_thickness_mm"] = chip_now["standard_error"]
        r["chip_layers"] = chip_now["layers"]
    elif r.get("chip_thickness_mm") is None:
        r["chip_thickness_mm"] = _float((summary.get("chip") or {}).get("thickness_mm"))
    r["paper_mesh"] = (_same(r.get("h_min_mm"), PAPER_MESH["h_min_mm"])
                       and _same(r.get("spacing_fine_mm"), PAPER_MESH["spacing_fine_mm"]))
    return r


def model_of(scene: dict) -> str:
    """"paper" for the paper's model (heat with conduction, the rate term, a frictionless tool),
    else the switches that differ (e.g. "isothermal"), from a case's scene.toml; a scene that
    does not say is the paper's."""
    ph, tool = scene.get("physics", {}), scene.get("tool", {})
    parts = []
    if ph.get("thermal", True) is False:
        parts.append("isothermal")
    elif ph.get("conduction", True) is False:
        parts.append("adiabatic")
    if ph.get("rate_dependent", True) is False:
        parts.append("rate-independent")
    if float(tool.get("friction", 0.0) or 0.0) > 0.0:
        parts.append(f"friction {float(tool['friction']):g}")
    return ", ".join(parts) or "paper"


def _chip_now(run_dir: Path) -> dict | None:
    """The chip thickness of a run's last state by the current measure, with the standard error
    of its median and its value at each of :data:`CHIP_LAYERS`; None without a checkpoint."""
    if not (run_dir / "checkpoint.npz").is_file() or not (run_dir / "scene.toml").is_file():
        return None
    from pfem_skfem.cutting.run.chip import FACE_LAYER, chip_of_checkpoint

    layers = {layer: chip_of_checkpoint(run_dir, layer=layer) for layer in {*CHIP_LAYERS, FACE_LAYER}}
    c = layers[FACE_LAYER]
    if c["thickness_mm"] is None:
        return None
    q25, q75 = c["thickness_quartiles_mm"]
    se = 1.253 * ((q75 - q25) / 1.349) / math.sqrt(c["thickness_pairs"])
    return {"thickness_mm": c["thickness_mm"], "standard_error": se,
            "layers": {layer: layers[layer]["thickness_mm"] for layer in CHIP_LAYERS}}


def read_rows(folder: str | Path) -> list[dict]:
    """The rows of a study folder (every case, whatever its state), enriched (module docstring)."""
    folder = Path(folder)
    cases = folder / "cases"
    if cases.is_dir() and any((d / "case.json").is_file() for d in cases.iterdir()):
        from pfem_skfem.cutting.study.table import collect

        rows = collect(folder)
    elif (folder / "results.csv").is_file():
        with open(folder / "results.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
    else:
        raise FileNotFoundError(f"{folder}: neither case folders (cases/*/case.json) nor results.csv")
    return [_enrich(folder, r) for r in rows]


def _fit(h, values, noise):
    out = {"celik": None, "least_squares": None}
    if len(h) >= 3:
        out["celik"] = richardson(h[:3], values[:3], noise=noise)
        out["all_triplets"] = richardson(h, values, noise=noise).triplet_orders
    if len(h) >= 4:
        out["least_squares"] = least_squares(h, values, noise=noise)
    return out


def analyse_group(rows: list[dict]) -> dict:
    """Levels and the Richardson result of every output, for the rows of one speed and scheme."""
    levels = {}
    notes = []
    for r in rows:
        if r.get("h_min_mm") is None:
            notes.append(f"case {r.get('case')}: no h_min found (overrides or scene.toml): left out")
            continue
        key = next((k for k in levels if _same(k, r["h_min_mm"])), r["h_min_mm"])
        levels.setdefault(key, []).append(r)
    hs = sorted(levels)
    ratios = {r["spacing_fine_mm"] / r["h_min_mm"] for k in hs for r in levels[k][:1]
              if r.get("spacing_fine_mm")}
    if len(ratios) > 1 and (max(ratios) - min(ratios)) > 1e-6 * max(ratios):
        notes.append("the initial spacing is not refined in proportion to h_min "
                     f"(spacing/h_min = {', '.join(f'{x:.4g}' for x in sorted(ratios))}): h = h_min")
    level_rows = []
    for k in hs:
        done = [r for r in levels[k] if r.get("state") == "done"]
        if len(levels[k]) > 1:
            notes.append(f"h_min {k:g}: {len(levels[k])} cases ({', '.join(r['case'] for r in levels[k])});"
                         f" the first finished one is used")
        r = done[0] if done else levels[k][0]
        level_rows.append(r)
    outputs = {}
    for column, label, unit, has_drift in OUTPUTS:
        per_level = []
        for r in level_rows:
            value = r.get(column) if r.get("state") == "done" else None
            per_level.append({"h_min_mm": r["h_min_mm"], "spacing_fine_mm": r.get("spacing_fine_mm"),
                              "case": r.get("case"), "state": r.get("state"), "value": value,
                              "paper_mesh": r["paper_mesh"],
                              "drift": r["drift"].get(column) if has_drift else None})
            if column == "chip_thickness_mm" and r.get("state") == "done" and r.get("chip_layers"):
                per_level[-1]["layers"] = r["chip_layers"]
        done = [lv for lv in per_level if lv["value"] is not None]
        h = np.array([lv["h_min_mm"] for lv in done])
        v = np.array([lv["value"] for lv in done])
        used = done[:3]
        drifts = [lv["drift"] for lv in used if lv["drift"] is not None]
        noise = max(drifts) if drifts else 0.0
        fit = _fit(h, v, noise) if len(done) >= 3 else {"celik": None, "least_squares": None}
        cel, lsq = fit["celik"], fit["least_squares"]
        for lv in per_level:
            lv.update({"gci": None, "error_bar": None, "approx_rel_error": None, "lsq_error_bar": None})
            if cel is not None and lv["value"] is not None and any(_same(lv["h_min_mm"], x) for x in cel.h):
                i = cel.level(lv["h_min_mm"])
                lv.update({"gci": float(cel.gci[i]), "error_bar": float(cel.error_bar[i]),
                           "approx_rel_error": _float(cel.approx_rel_error[i])})
            if lsq is not None and lv["value"] is not None:
                lv["lsq_error_bar"] = float(lsq.error_bar[lsq.level(lv["h_min_mm"])])
        paper = next((lv for lv in per_level if lv["paper_mesh"]), None)
        outputs[column] = {
            "label": label, "unit": unit, "levels": per_level, "levels_done": len(done),
            "noise": noise,
            "celik": cel.to_dict() if cel is not None else None,
            "least_squares": lsq.to_dict() if lsq is not None else None,
            "triplet_orders": list(fit.get("all_triplets", ())),
            "paper_mesh_level": paper,
            "pending": cel is None,
        }
    first = level_rows[0] if level_rows else {}
    return {"speed_m_s": first.get("speed_m_s"), "scheme": first.get("scheme"),
            "travel_mm": first.get("travel_mm"), "window_mm": first.get("window_mm"),
            "levels": [{k: r.get(k) for k in ("case", "state", "h_min_mm", "spacing_fine_mm",
                                             "spacing_coarse_mm", "particles_end", "wall_s", "cause")}
                       for r in level_rows],
            "outputs": outputs, "notes": notes}


def analyse(folder: str | Path) -> dict:
    """Every speed and scheme of one study folder: ``{"study", "folder", "groups": [...]}``."""
    folder = Path(folder)
    rows = read_rows(folder)
    speeds = {r["speed_m_s"] for r in rows if r.get("speed_m_s") is not None}
    groups = {}
    for r in rows:
        speed = r.get("speed_m_s")
        if speed is None and len(speeds) == 1:
            speed = next(iter(speeds))      # a pending case of the study's one speed
        groups.setdefault((speed, r.get("scheme"), r.get("model", "paper")), []).append(r)
    out = []
    for (speed, scheme, model), grp in sorted(groups.items(),
                                              key=lambda kv: (kv[0][0] or 0, kv[0][2] != "paper",
                                                              kv[0][2], str(kv[0][1]))):
        g = analyse_group(grp)
        g["speed_m_s"], g["scheme"], g["model"] = speed, scheme, model
        for column, o in g["outputs"].items():
            # the paper's numbers are of its model: beside another one they would read as its error
            o["paper_value"] = _paper(speed, scheme, column) if model == "paper" else None
        out.append(g)
    return {"study": folder.name, "folder": str(folder), "groups": out}


# --------------------------------------------------------------------------- tables

def _who(g) -> str:
    """The scheme of a group, with its model when it is not the paper's."""
    model = g.get("model", "paper")
    return g["scheme"] + ("" if model == "paper" else f" ({model})")


def _num(x, digits=4):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}g}"


def _bar(value, bar, digits=4):
    if value is None:
        return "pending"
    if bar is None:
        return _num(value, digits)
    return f"{_num(value, digits)} ± {_num(bar, 2)} ({100 * bar / abs(value):.2g} %)"


def _verdict(o) -> str:
    if o["pending"]:
        finished = sum(lv["state"] == "done" for lv in o["levels"])
        blank = finished - o["levels_done"]
        why = f"; {blank} finished without a value" if blank else ""
        return f"pending ({o['levels_done']} of {len(o['levels'])} levels with a value, 3 needed{why})"
    c = o["celik"]
    if c["convergence"] == "monotone":
        return f"monotone, p = {c['order']:.3g}"
    return c["convergence"] + " (spread as error bar)"


def _summary_lines(groups) -> list[str]:
    lines = ["| output | scheme | paper's mesh ± error bar (GCI) | extrapolated (h → 0) "
             "| convergence (finest 3) | least squares (all levels) | paper |",
             "|---|---|---|---|---|---|---|"]
    for column, *_ in OUTPUTS:
        for g in groups:
            o = g["outputs"][column]
            p = o["paper_mesh_level"]
            here = "no level on the paper's mesh" if p is None else (
                _bar(p["value"], p["error_bar"]) if p["value"] is not None else p["state"])
            c, ls = o["celik"], o["least_squares"]
            ext = "pending" if c is None else (_num(c["extrapolated"], 5) if c["extrapolated"] is not None
                                               else "none claimed")
            lsq = "–" if ls is None else (f"{_num(ls['extrapolated'], 5)}, p = {ls['order']:.3g}"
                                          if ls["extrapolated"] is not None else ls["convergence"])
            lines.append(f"| {o['label']} ({o['unit']}) | {_who(g)} | {here} | {ext} | {_verdict(o)} "
                         f"| {lsq} | {_num(o['paper_value'])} |")
    return lines


def _detail_lines(groups) -> list[str]:
    out = []
    for column, label, unit, _ in OUTPUTS:
        hs = sorted({lv["h_min_mm"] for g in groups for lv in g["outputs"][column]["levels"]})
        if not hs:
            continue
        head = " | ".join(f"h_min {h:.3g}" + (" (paper)" if _same(h, PAPER_MESH["h_min_mm"]) else "")
                          for h in hs)
        out += ["", f"**{label}** ({unit}) per level (h_min in mm): value ± error bar on the three "
                    "levels of the extrapolation; the order of each consecutive triple, finest first; "
                    "the noise used (forces: the window drift; chip: the standard error of its median)", "",
                f"| scheme | {head} | triplet orders | noise |", "|---|" + "---|" * (len(hs) + 2)]
        for g in groups:
            o = g["outputs"][column]
            cells = []
            for h in hs:
                lv = next((x for x in o["levels"] if _same(x["h_min_mm"], h)), None)
                if lv is None:
                    cells.append("–")
                elif lv["value"] is None:
                    cells.append(lv["state"] if lv["state"] != "done" else "no value")
                else:
                    cells.append(_bar(lv["value"], lv["error_bar"]) if lv["error_bar"] is not None
                                 else _num(lv["value"], 5))
            trip = ", ".join("–" if t is None else f"{t:.3g}" for t in o["triplet_orders"]) or "–"
            out.append(f"| {_who(g)} | " + " | ".join(cells) + f" | {trip} | {_num(o['noise'], 2)} |")
        if column == "chip_thickness_mm":
            out += _layer_lines(groups, hs)
    return out


def _layer_lines(groups, hs) -> list[str]:
    """The chip thickness of every level with each face layer of :data:`CHIP_LAYERS`, and the
    largest relative difference between them: what the choice of the layer moves."""
    rows = []
    for g in groups:
        for lv in g["outputs"]["chip_thickness_mm"]["levels"]:
            layers = lv.get("layers") or {}
            vals = [layers.get(x) for x in CHIP_LAYERS]
            if any(v is None for v in vals):
                continue
            spread = (max(vals) - min(vals)) / lv["value"]
            rows.append(f"| {_who(g)} | {lv['h_min_mm']:.3g} | "
                        + " | ".join(f"{v:.4f}" for v in vals) + f" | {100 * spread:.2f} % |")
    if not rows:
        return []
    head = " | ".join(f"layer {x:.2f} d" for x in CHIP_LAYERS)
    return ["", "The chip thickness by the face layer that defines the chip's faces (fractions of "
                "the depth of cut d; the measure uses 0.15), and the largest relative difference:", "",
            f"| scheme | h_min | {head} | difference |", "|---|---|" + "---|" * (len(CHIP_LAYERS) + 1)] + rows


def markdown(results: list[dict], argv: list[str]) -> str:
    """The page ``converged_reference.md`` for the analysed study folders."""
    lines = [
        "# Converged references: mesh convergence and Richardson extrapolation",
        "",
        f"Generated by `python validation/verification/converged_reference.py {' '.join(argv)}` (issue 15 item 1) "
        "from the study folders of `validation/studies/mesh_convergence_*.toml`: each cut on meshes "
        "whose initial spacing and h_min are refined together, h = h_min. Order, extrapolation and "
        "error bars by the GCI procedure of Celik et al. (2008, J. Fluids Eng. 130, 078001) on the "
        "finest three finished levels (`pfem_skfem/verify/richardson.py`), safety factor 1.25: the error bar "
        "of a level is 1.25 |φ_ext − φ| (for the finest level Celik's GCI_fine). Without monotone "
        "convergence (oscillatory, divergent, or level differences within the noise) no extrapolation "
        "is claimed and the error bar is the spread of the levels. The least-squares column fits "
        "φ0 + C h^p to all finished levels (Eça & Hoekstra 2014). The noise of a steady force is the "
        "drift of its window (first half against second half). The paper's mesh is spacing "
        f"{PAPER_MESH['spacing_fine_mm']} mm, h_min {PAPER_MESH['h_min_mm']} mm; its error bar is the "
        "one to print beside every comparison with the paper.",
    ]
    for res in results:
        groups = res["groups"]
        g0 = groups[0] if groups else {}
        window = g0.get("window_mm")
        speeds = sorted({g["speed_m_s"] for g in groups if g["speed_m_s"] is not None})
        models = sorted({g.get("model", "paper") for g in groups} - {"paper"})
        lines += ["", f"## {', '.join(f'{s:g}' for s in speeds) or '?'} m/s"
                      + (f" ({'; '.join(models)}, not the paper's model)" if models else "")
                      + f": study `{res['study']}`", "",
                  f"Travel {_num(g0.get('travel_mm'))} mm, steady window "
                  f"{'–' if not window else f'[{window[0]:g}, {window[1]:g}]'} mm.", ""]
        travel = g0.get("travel_mm")
        paper_travel = [1.0 if s <= 20 else 0.5 for s in speeds]
        if travel is not None and any(abs(travel - t) > 1e-9 for t in paper_travel):
            lines += [f"The paper's values are of its {paper_travel[0]:g} mm cut, these of a "
                      f"{travel:g} mm cut: compare the relative error bars, and the values with care.", ""]
        lines += _summary_lines(groups)
        lines += _detail_lines(groups)
        lines += ["", "Cases:", "", "| scheme | h_min (mm) | spacing fine / bottom (mm) | state | particles "
                  "at the end | wall (s) |", "|---|---|---|---|---|---|"]
        for g in groups:
            for lv in g["levels"]:
                state = lv["state"] + (f": {lv['cause']}" if lv.get("cause") else "")
                lines.append(f"| {_who(g)} | {_num(lv['h_min_mm'])} | {_num(lv['spacing_fine_mm'])} / "
                             f"{_num(lv['spacing_coarse_mm'])} | {state} | {_num(lv['particles_end'], 6)} "
                             f"| {_num(lv['wall_s'])} |")
        notes = [n for g in groups for n in g["notes"]]
        if notes:
            lines += ["", "Notes:"] + [f"- {n}" for n in notes]
    return "\n".join(lines) + "\n"


CSV_COLUMNS = ("study", "speed_m_s", "scheme", "model", "output", "unit", "h_min_mm", "spacing_fine_mm",
               "paper_mesh", "case", "state", "value", "error_bar", "gci", "approx_rel_error",
               "window_drift", "convergence", "order", "extrapolated", "lsq_convergence", "lsq_order",
               "lsq_extrapolated", "lsq_error_bar", "levels_done", "paper_value")


def csv_rows(results: list[dict]) -> list[dict]:
    """One row per study, speed, scheme, output and level (long format)."""
    out = []
    for res in results:
        for g in res["groups"]:
            for column, o in g["outputs"].items():
                c, ls = o["celik"] or {}, o["least_squares"] or {}
                for lv in o["levels"]:
                    out.append({
                        "study": res["study"], "speed_m_s": g["speed_m_s"], "scheme": g["scheme"],
                        "model": g.get("model", "paper"),
                        "output": column, "unit": o["unit"], "h_min_mm": lv["h_min_mm"],
                        "spacing_fine_mm": lv["spacing_fine_mm"], "paper_mesh": lv["paper_mesh"],
                        "case": lv["case"], "state": lv["state"], "value": lv["value"],
                        "error_bar": lv["error_bar"], "gci": lv["gci"],
                        "approx_rel_error": lv["approx_rel_error"], "window_drift": lv["drift"],
                        "convergence": c.get("convergence", "pending"), "order": c.get("order"),
                        "extrapolated": c.get("extrapolated"), "lsq_convergence": ls.get("convergence"),
                        "lsq_order": ls.get("order"), "lsq_extrapolated": ls.get("extrapolated"),
                        "lsq_error_bar": lv["lsq_error_bar"], "levels_done": o["levels_done"],
                        "paper_value": o["paper_value"]})
    return out


def write(results: list[dict], out_dir: str | Path, argv: list[str]) -> tuple[Path, Path]:
    """Write ``converged_reference.md`` and ``.csv`` in ``out_dir``; return their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    md, cs = out_dir / "converged_reference.md", out_dir / "converged_reference.csv"
    md.write_text(markdown(results, argv))
    with open(cs, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_COLUMNS)
        w.writeheader()
        for r in csv_rows(results):
            w.writerow({k: "" if r[k] is None else r[k] for k in CSV_COLUMNS})
    return md, cs


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    ap = argparse.ArgumentParser(description="Converged references (Richardson / GCI) of mesh-convergence "
                                             "study folders.")
    ap.add_argument("folders", nargs="+", help="study folders (e.g. runs/mesh_convergence_10)")
    ap.add_argument("--json", action="store_true", help="print every number as one JSON object")
    ap.add_argument("--no-write", action="store_true", help="do not write the results page")
    ap.add_argument("--out-dir", default=str(RESULTS),
                    help="where the page goes (default validation/results)")
    args = ap.parse_args(argv)
    try:
        results = [analyse(f) for f in args.folders]
    except FileNotFoundError as err:
        print(f"converged_reference: error: {err}", file=sys.stderr)
        return 2
    shown = [a for a in argv if a not in ("--json", "--no-write")]
    if not args.no_write:
        md, cs = write(results, args.out_dir, shown)
        if not args.json:
            print(f"wrote {md} and {cs}", file=sys.stderr)
    if args.json:
        print(json.dumps(results, indent=1, default=float))
    else:
        print(markdown(results, shown))
    return 0


if __name__ == "__main__":
    sys.exit(main())
