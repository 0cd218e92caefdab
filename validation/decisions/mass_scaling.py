"""Mass scaling against the unscaled and the implicit cut at 1 and 5 m/s (issue 14, item 4).

The paper (Sect. 7.1) did not scale the mass: it "can change the results completely due to the
significant increase in the chip inertia". This measures how much. The reduced cut of
``validation/paper/reduced_cut.py`` (the paper's scene at that speed, initial spacing 0.025 mm in the
cut layer, 0.15 mm at the bottom, h_min 0.008 mm instead of 0.004) is run over 0.4 mm of tool
travel (steady window: the second half) explicitly with ``[explicit] mass_scaling`` f = 1, 10,
100 and, to find where it breaks, 300, 1000, 3000 and 10000, and implicitly (2,500 steps/mm), at
1 and 5 m/s. Each row: steady F_c, F_f (N/mm), the chip thickness of the final state (mm), the peak of
the chip's kinetic over the internal energy r (:mod:`pfem_skfem.cutting.run.inertia_guard`; the guard
is set to its largest limit, 1, so that every run finishes and is measured), steps, wall and CPU
time, and r estimated from the steady cut (:mod:`~pfem_skfem.cutting.run.inertia_guard`:
f ρ d (V² + v_c²) / 2F_c, v_c = V d/t_c).

A scaled run *changed* the result when it moved a force from the unscaled explicit run by more
than the implicit run moved it (a second valid answer) plus twice the sampling error of the
difference of the two window means (σ of ``contact_convergence.sampling_error``), or the chip
thickness by more than h_min (the resolution of particle positions). The recommendation on the
page is derived from the rows: the largest r below which no scaled run changed the result, the
smallest r of one that did, and the factor that keeps r below the limit at each speed (r ∝ f).

Usage::

    python validation/decisions/mass_scaling.py            # the full sweep (~20 min of CPU), writes the page
    python validation/decisions/mass_scaling.py --quick    # 5 m/s, 0.04 mm, f = 1 and 100 (the test's call)

The full sweep writes ``validation/results/mass_scaling.{md,csv}``; rows are cached in
``--out``/rows.json, so an interrupted sweep resumes (delete the file to recompute).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS  # noqa: E402

SPEEDS = (1.0, 5.0)
FACTORS = (1.0, 10.0, 100.0, 300.0, 1000.0, 3000.0, 10000.0)
TRAVEL_MM = 0.4
QUICK = {"speeds": (5.0,), "factors": (1.0, 100.0), "travel": 0.04, "implicit": False}


def run_one(speed: float, travel: float, factor: float | None, out: Path) -> dict:
    """One reduced cut, explicit with mass scaling ``factor`` or implicit (``factor`` None); the
    row of the table (cached in ``out/rows.json`` by tag)."""
    from common import sampling_error
    from pfem_skfem.cutting import RunFailure, run_scene
    from common import reduced_scene

    scheme = "implicit" if factor is None else "explicit"
    tag = f"v{speed:g}_{travel:g}_" + ("implicit" if factor is None else f"f{factor:g}")
    cache = out / "rows.json"
    rows = json.loads(cache.read_text()) if cache.exists() else {}
    scene = reduced_scene(travel, speed)
    if tag in rows:
        if "Fc_drift" not in rows[tag] and rows[tag]["status"] == "completed":   # rows of older sweeps
            rows[tag].update(drift(out / tag, scene))
            cache.write_text(json.dumps(rows, indent=1))
        return rows[tag]
    if factor is not None:
        # the guard at its largest limit: every run finishes and its peak ratio is measured
        scene = scene.replace(scheme={"name": scheme},
                              explicit={"mass_scaling": float(factor), "mass_scaling_kinetic_limit": 1.0})
    tic, cpu = time.perf_counter(), time.process_time()
    try:
        s = run_scene(scene, out / tag, scheme=scheme, progress=False, overwrite=True)
    except RunFailure:
        s = json.loads((out / tag / "summary.json").read_text())
    row = {"speed_m_s": speed, "scheme": scheme, "mass_scaling": 1.0 if factor is None else factor,
           "status": s["status"], "Fc_N_per_mm": s["steady"].get("Fc_N_per_mm"),
           "Ff_N_per_mm": s["steady"].get("Ff_N_per_mm"), "chip_mm": s["chip"]["thickness_mm"],
           "peak_ratio": s["inertia"]["peak_chip_kinetic_ratio"],
           "peak_travel_mm": s["inertia"]["peak_travel_mm"], "steps": s["steps"],
           "time_step_s": s["time_step_s"], "particles_end": s["particles_end"],
           "max_temperature_K": s["max_temperature_K"],
           "wall_s": time.perf_counter() - tic, "cpu_s": time.process_time() - cpu}
    if s["status"] == "completed":
        row.update(sampling_error(out / tag, scene))
        row.update(drift(out / tag, scene))
    rows[tag] = row
    out.mkdir(parents=True, exist_ok=True)
    cache.write_text(json.dumps(rows, indent=1))
    return row


def drift(folder: Path, scene) -> dict:
    """How steady the window is: the mean raw F_c and F_f of its second half less that of its first
    half, relative to the window mean (``Fc_drift``, ``Ff_drift``)."""
    import numpy as np

    from common import read_forces

    d = read_forces(Path(folder) / "forces.csv")
    a, b = scene.steady_window
    t, mid = d["travel_mm"], 0.5 * (a + b)
    first, second, both = (t >= a) & (t < mid), (t >= mid) & (t <= b), (t >= a) & (t <= b)
    return {f"{k}_drift": float((d[f"{k}_N_per_mm"][second].mean() - d[f"{k}_N_per_mm"][first].mean())
                                / d[f"{k}_N_per_mm"][both].mean()) for k in ("Fc", "Ff")}


def run(quick: bool = False, out: str | Path = "runs/mass_scaling") -> dict:
    """The sweep (``QUICK`` settings with ``quick``); rows per speed, explicit by factor first."""
    speeds, factors, travel, implicit = ((QUICK["speeds"], QUICK["factors"], QUICK["travel"], QUICK["implicit"])
                                         if quick else (SPEEDS, FACTORS, TRAVEL_MM, True))
    out = Path(out)
    by_speed = {}
    for v in speeds:
        rows = [run_one(v, travel, f, out) for f in factors]
        if implicit:
            rows.append(run_one(v, travel, None, out))
        for r in rows:
            print(json.dumps(r), flush=True)
        _compare(rows)
        by_speed[v] = rows
    return {"travel_mm": travel, "rows": by_speed}


def _compare(rows: list[dict]) -> None:
    """Add to each row its differences from the unscaled explicit run (relative), twice their
    sampling error, the estimate of r, and whether the run ``changed`` the result (module
    docstring: the implicit run's difference plus 2σ for the forces, h_min for the chip)."""
    from common import reduced_scene

    ref = rows[0]
    scene = reduced_scene(TRAVEL_MM, ref["speed_m_s"])
    rho, d, h_min = scene.material().density, scene.cut.depth_mm, scene.mesh.h_min_mm
    V = scene.speed
    for r in rows:
        for key in ("Fc", "Ff"):
            a, b = r[f"{key}_N_per_mm"], ref[f"{key}_N_per_mm"]
            r[f"d{key}"] = None if a is None or b is None else (a - b) / b
            se = [x.get(f"{key}_se_N_per_mm") for x in (r, ref)]
            r[f"d{key}_2sigma"] = (None if None in se or b is None
                                   else 2.0 * math.hypot(se[0], se[1] if r is not ref else 0.0) / b)
        r["dchip"] = (None if r["chip_mm"] is None or ref["chip_mm"] is None
                      else (r["chip_mm"] - ref["chip_mm"]) / ref["chip_mm"])
        r["chip_resolution"] = None if ref["chip_mm"] is None else h_min / ref["chip_mm"]
        # steady-cut estimate of r: the chip moves with the tool (V) and up the rake face (v_c)
        r["ratio_estimate"] = (None if r["chip_mm"] is None or not r["Fc_N_per_mm"] else
                               r["mass_scaling"] * rho * d * (V ** 2 + (V * d / r["chip_mm"]) ** 2)
                               / (2.0 * r["Fc_N_per_mm"]))
    imp = next((r for r in rows if r["scheme"] == "implicit"), None)
    for r in rows:
        moved = []
        for key in ("Fc", "Ff"):
            if r[f"d{key}"] is None or r[f"d{key}_2sigma"] is None:
                moved.append(key)
                continue
            spread = abs(imp[f"d{key}"]) if imp is not None and imp[f"d{key}"] is not None else 0.0
            if abs(r[f"d{key}"]) > spread + r[f"d{key}_2sigma"]:
                moved.append(key)
        if r["dchip"] is not None and abs(r["dchip"]) > r["chip_resolution"]:
            moved.append("chip")
        r["changed"] = moved if r["status"] == "completed" else ["status"]
        r["within_noise"] = not r["changed"]


def recommendation(results: dict, limit: float) -> dict:
    """The safe ratio derived from the rows, and per speed the largest safe measured factor and
    the factor that keeps r below the safe ratio (r ∝ f, from the unscaled run's r)."""
    scaled = sorted((r for rows in results["rows"].values() for r in rows
                     if r["scheme"] == "explicit" and r["mass_scaling"] > 1.0), key=lambda r: r["peak_ratio"])
    safe_ratio = 0.0
    for r in scaled:   # the largest r below which no scaled run changed the result
        if not r["within_noise"]:
            break
        safe_ratio = r["peak_ratio"]
    first_bad = next((r for r in scaled if not r["within_noise"]), None)
    # within the rule, but a force beyond 2σ of the unscaled run alone (the implicit run's spread
    # let it pass): named on the page
    borderline = [r for r in scaled if r["within_noise"] and r["peak_ratio"] <= safe_ratio and any(
        abs(r[f"d{k}"]) > r[f"d{k}_2sigma"] for k in ("Fc", "Ff"))]
    per_speed = {}
    for v, rows in results["rows"].items():
        r1 = rows[0]["peak_ratio"]
        ok = [r["mass_scaling"] for r in rows if r["scheme"] == "explicit" and r["within_noise"]
              and r["peak_ratio"] <= safe_ratio]
        per_speed[v] = {"largest_safe_factor": max(ok, default=1.0),
                        "factor_at_safe_ratio": safe_ratio / r1 if r1 > 0 else None,
                        "factor_at_limit": limit / r1 if r1 > 0 else None}
    return {"safe_ratio": safe_ratio, "first_bad": first_bad, "per_speed": per_speed, "borderline": borderline,
            "stopped_by_default": [r for r in scaled if r["peak_ratio"] > limit]}


def _pct(x, sigma=None):
    if x is None:
        return "–"
    s = f"{100 * x:+.1f} %"
    return s + (f" (±{100 * sigma:.1f})" if sigma is not None else "")


def _drift_text(rows) -> str:
    rows = list(rows)
    return (f"{100 * max(abs(r['Fc_drift']) for r in rows):.1f} % in F_c and "
            f"{100 * max(abs(r['Ff_drift']) for r in rows):.1f} % in F_f")


def _name(r: dict) -> str:
    return "implicit" if r["scheme"] == "implicit" else f"f = {r['mass_scaling']:g}"


def table(results: dict) -> str:
    """The page: the rows per speed, what they mean, and the recommendation (all from the rows)."""
    from pfem_skfem.cutting import SCHEMA

    limit = SCHEMA["explicit"]["mass_scaling_kinetic_limit"].default
    rec = recommendation(results, limit)
    travel = results["travel_mm"]
    fmt = lambda x, p: "–" if x is None else f"{x:.{p}f}"
    steady = [r for rows in results["rows"].values() for r in rows if r["within_noise"] and "Fc_drift" in r]
    lines = [
        "# Mass scaling: forces, chip and chip inertia against the unscaled and implicit cuts", "",
        f"Generated by `python validation/decisions/mass_scaling.py` (every number from the runs). The reduced "
        f"cut of `validation/paper/reduced_cut.py`: the paper's scene at the speed on a coarser mesh "
        f"(initial spacing 0.025 mm, h_min 0.008 mm instead of 0.004) and {travel:g} mm of travel "
        f"instead of 1 mm, which keeps the sweep's CPU time within a few tens of minutes; the steady "
        f"window is the second half, whose two halves differ by at most "
        f"{_drift_text(r for r in steady if r['mass_scaling'] == 1.0)} in the unscaled and implicit "
        f"runs, {_drift_text(steady)} with the scaled runs that kept the result. Explicit (CFL 0.8) "
        f"with `[explicit] mass_scaling` f, the guard's limit raised to 1 so that every run finishes "
        f"and is measured; implicit at 2,500 steps/mm.", "",
        "Δ: relative to the unscaled explicit run (f = 1); (±): twice the sampling error of the "
        "difference of the two window means. chip: thickness of the final state. r: peak of the "
        "chip's kinetic energy (scaled mass) over the internal energy (the tool's work less the "
        "kinetic energy), as the guard measures it; r est.: f ρ d (V² + v_c²) / 2F_c with "
        "v_c = V d/t_c, the chip's kinetic energy flux over the tool's power in a steady cut. "
        "changed: the quantities a run moved by more than the implicit run did plus (±) (forces), "
        "or by more than h_min (chip).", ""]
    for v, rows in results["rows"].items():
        lines += [f"## {v:g} m/s", "",
                  "| run | F_c (N/mm) | ΔF_c | F_f (N/mm) | ΔF_f | chip (mm) | Δchip | r | r est. | changed | "
                  "steps | step (s) | wall (s) | CPU (s) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            changed = "–" if r["scheme"] == "implicit" or r is rows[0] else (", ".join(r["changed"]) or "no")
            est = "–" if r["ratio_estimate"] is None else f"{r['ratio_estimate']:.1e}"
            lines.append(
                f"| {'explicit ' if r['scheme'] == 'explicit' else ''}{_name(r)} | {fmt(r['Fc_N_per_mm'], 1)} | "
                f"{_pct(r['dFc'], r['dFc_2sigma'])} | {fmt(r['Ff_N_per_mm'], 1)} | "
                f"{_pct(r['dFf'], r['dFf_2sigma'])} | {fmt(r['chip_mm'], 4)} | {_pct(r['dchip'])} | "
                f"{r['peak_ratio']:.1e} | {est} | {changed} | {r['steps']} | {r['time_step_s']:.3g} | "
                f"{r['wall_s']:.0f} | {r['cpu_s']:.0f} |")
            if r["status"] != "completed":
                lines.append(f"|  | {r['status'][:120]} |")
        lines.append("")
    all_rows = [r for rows in results["rows"].values() for r in rows]
    lines += [f"Total CPU time of the sweep: {sum(r['cpu_s'] for r in all_rows) / 60:.1f} min "
              f"(another job was running on the machine's second core).", "", "## What it means", ""]
    unscaled = ", ".join(f"{rows[0]['peak_ratio']:.1e} at {v:g} m/s" for v, rows in results["rows"].items())
    est = [r["peak_ratio"] / r["ratio_estimate"] for r in all_rows
           if r["scheme"] == "explicit" and r["ratio_estimate"] and r["within_noise"]]
    lines.append(f"* r is the physical chip inertia times f: unscaled {unscaled}. It grows as f V²; "
                 f"the steady-cut estimate predicts it within a factor "
                 f"{min(est):.2g}–{max(est):.2g} in the runs that kept the result (the peak includes "
                 f"the start-up and the chip's vibration)." if est else "* r: no estimate.")
    bad = rec["first_bad"]
    lines.append(
        f"* No scaled run with r ≤ {rec['safe_ratio']:.2g} changed the result"
        + (f"; the smallest r that did is {bad['peak_ratio']:.2g} (f = {bad['mass_scaling']:g} at "
           f"{bad['speed_m_s']:g} m/s: ΔF_c {_pct(bad['dFc'])}, ΔF_f {_pct(bad['dFf'])}, Δchip "
           f"{_pct(bad['dchip'])}; changed: {', '.join(bad['changed'])})." if bad else
           "; none of the measured runs did."))
    worst = sorted((r for r in all_rows if not r["within_noise"]), key=lambda r: -r["peak_ratio"])[:1]
    for r in worst:
        lines.append(f"* At the largest r, {r['peak_ratio']:.2g} (f = {r['mass_scaling']:g} at "
                     f"{r['speed_m_s']:g} m/s), the result is the artificial inertia's: F_c "
                     f"{_pct(r['dFc'])}, F_f {_pct(r['dFf'])}, chip {_pct(r['dchip'])} — the paper's "
                     f"\"change the results completely\".")
    growth = []
    for v, rows in results["rows"].items():
        kept = [r for r in rows if r["scheme"] == "explicit" and r["within_noise"] and "Fc_se_N_per_mm" in r]
        if len(kept) > 1:
            a, b = kept[0], kept[-1]
            growth.append(f"from {100 * a['Fc_se_N_per_mm'] / a['Fc_N_per_mm']:.2f} % (f = 1) to "
                          f"{100 * b['Fc_se_N_per_mm'] / b['Fc_N_per_mm']:.2f} % (f = {b['mass_scaling']:g}) "
                          f"at {v:g} m/s")
    if growth:
        lines.append("* The filtered force oscillates more with a heavier chip (slower oscillations "
                     "pass the low-pass filter): the sampling error of F_c grows " + ", ".join(growth) + ".")
    for r in rec["borderline"]:
        lines.append(f"* Borderline: f = {r['mass_scaling']:g} at {r['speed_m_s']:g} m/s (r = "
                     f"{r['peak_ratio']:.2g}) moved F_c by {_pct(r['dFc'])} and F_f by "
                     f"{_pct(r['dFf'])}, beyond 2σ of the unscaled run alone (±{100 * r['dFc_2sigma']:.1f} / "
                     f"±{100 * r['dFf_2sigma']:.1f} %) but within the implicit run's distance from it.")
    for v, rows in results["rows"].items():
        p = rec["per_speed"][v]
        fast = max((r for r in rows if r["scheme"] == "explicit" and r["mass_scaling"] == p["largest_safe_factor"]),
                   key=lambda r: r["mass_scaling"])
        imp = next((r for r in rows if r["scheme"] == "implicit"), None)
        lines.append(
            f"* {v:g} m/s: the largest measured factor that kept the result is f = "
            f"{p['largest_safe_factor']:g}, {rows[0]['steps'] / fast['steps']:.1f}× fewer steps and "
            f"{rows[0]['cpu_s'] / fast['cpu_s']:.1f}× less CPU than unscaled ({fast['cpu_s']:.0f} s"
            + (f" against the implicit run's {imp['cpu_s']:.0f} s" if imp else "") + "); the guard's "
            f"default limit is reached near f ≈ {p['factor_at_limit']:.2g} (limit / unscaled r).")
    stopped = ", ".join(f"f = {r['mass_scaling']:g} at {r['speed_m_s']:g} m/s (r = {r['peak_ratio']:.2g})"
                        for r in rec["stopped_by_default"]) or "none"
    missed = [r for r in all_rows if not r["within_noise"] and r["peak_ratio"] <= limit]
    kept = [r for r in rec["stopped_by_default"] if r["within_noise"]]
    margin = (f" (also {len(kept)} that had kept it, r ≤ {max(r['peak_ratio'] for r in kept):.2g}: the "
              f"limit stays a factor {bad['peak_ratio'] / limit:.1f} below the first r that changed "
              f"the result)" if kept and bad else "")
    lines += ["", "## Recommendation", "",
              f"Mass scaling is safe while the chip's kinetic energy stays below about "
              f"{rec['safe_ratio']:.2g} of the internal energy: below it no measured force moved by "
              f"more than the implicit scheme's distance from the unscaled explicit one plus the "
              f"sampling noise, nor the chip by more than h_min"
              + (f", and from {bad['peak_ratio']:.2g} on they did" if bad else "") + ". "
              f"The guard's default `[explicit] mass_scaling_kinetic_limit = {limit:g}` stops a run "
              f"above that; of the measured runs it stops {stopped}{margin}"
              + (f", and it lets through {len(missed)} that changed the result"
                 if missed else ", and every run it lets through kept the result") + ". "
              f"Since r ∝ f V², the safe factor falls with the square of the speed: read r of a "
              f"short unscaled run (summary.json `inertia.peak_chip_kinetic_ratio`) and take "
              f"f ≲ {limit:g} / r; on this cut that is f ≲ "
              + ", ".join(f"{rec['per_speed'][v]['factor_at_limit']:.2g} at {v:g} m/s" for v in results["rows"])
              + ". The heat equation is not scaled (ρc stays), so the temperatures stay physical "
              "whatever f; the implicit scheme refuses f ≠ 1."]
    return "\n".join(lines) + "\n"


def write_csv(results: dict, path: Path) -> None:
    keys = ("speed_m_s", "scheme", "mass_scaling", "status", "Fc_N_per_mm", "Ff_N_per_mm", "chip_mm",
            "peak_ratio", "ratio_estimate", "dFc", "dFc_2sigma", "dFf", "dFf_2sigma", "dchip", "steps",
            "time_step_s", "wall_s", "cpu_s")
    with open(path, "w") as fh:
        fh.write(",".join(keys) + "\n")
        for rows in results["rows"].values():
            for r in rows:
                fh.write(",".join("" if r.get(k) is None else (f"{r[k]:.6g}" if isinstance(r[k], float)
                                                                else str(r[k])) for k in keys) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="5 m/s, 0.04 mm, f = 1 and 100 (no page)")
    ap.add_argument("--out", default="runs/mass_scaling", help="output folder of the runs")
    args = ap.parse_args(argv)
    results = run(args.quick, args.out)
    text = table(results)
    print(text)
    if not args.quick:
        res = RESULTS
        res.mkdir(exist_ok=True)
        (res / "mass_scaling.md").write_text(text)
        write_csv(results, res / "mass_scaling.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
