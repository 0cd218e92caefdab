"""Implicit contact converged in the time step and in κ: the reduced cut over steps/mm and penalty.

Issue 17 item 1. The reduced 10 m/s cut of ``validation/reduced_cut.py`` (0.2 mm with ``--quick``,
initial spacing 0.025 mm, h_min 0.008 mm) run implicit with the augmented-Lagrangian contact
(``[tool] contact = "augmented"``) for 500, 1,250, 2,500, 5,000 and 10,000 steps per mm at the
default κ = 100·E·h_min, and at 2,500 steps/mm for κ = 30, 100, 300 and 3,000·E·h_min (two decades).
The steady F_c and F_f (second half of the travel) must agree within 2 % over the step counts and
1 % over κ; the table also gives the Newton iterations per step (Uzawa passes included).

Usage::

    python validation/contact_convergence.py --quick       # 0.2 mm of travel (about 10 min)
    python validation/contact_convergence.py --quick --only steps

Writes ``validation/results/contact_convergence.{md,csv}``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

STEPS_PER_MM = (500, 1250, 2500, 5000, 10000)
PENALTY_E_HMIN = (30.0, 100.0, 300.0, 3000.0)


def run_one(travel, steps_per_mm=2500, penalty_E_hmin=100.0, contact="augmented", out="runs/contact_convergence",
            scheme="implicit", speed=None, edits=None, impact=None):
    """One reduced cut; returns the row of the table (dict). Rows are cached in ``out/rows.json``
    by tag, so an interrupted sweep resumes (delete the file to recompute)."""
    import json

    from legacy_names import renamed
    from pfem_skfem.cutting import run_scene
    from reduced_cut import reduced_scene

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
    rows[tag] = {"scheme": scheme, "contact": contact, "impact": scene.tool_section.implicit_impact, "steps_per_mm": steps_per_mm,
            "penalty_E_hmin": penalty_E_hmin, "Fc_N_per_mm": s["steady"]["Fc_N_per_mm"],
            "Ff_N_per_mm": s["steady"]["Ff_N_per_mm"],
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
    import numpy as np

    from legacy_names import read_forces

    d = read_forces(Path(folder) / "forces.csv")
    a, b = scene.steady_window
    w = (d["travel_mm"] >= a) & (d["travel_mm"] <= b)
    n = max((b - a) / scene.output.filter_wavelength_mm, 1.0)
    return {"Fc_se_N_per_mm": float(d["Fc_filtered_N_per_mm"][w].std() / np.sqrt(n)),
            "Ff_se_N_per_mm": float(d["Ff_filtered_N_per_mm"][w].std() / np.sqrt(n))}


def cached(travel, steps_per_mm=2500, penalty_E_hmin=100.0, impact=None, out="runs/contact_convergence"):
    """The cached row of an implicit run (see :func:`run_one`), or None if it was not run."""
    import json

    from legacy_names import renamed

    cache = Path(out) / "rows.json"
    rows = {t: renamed(r) for t, r in json.loads(cache.read_text()).items()} if cache.exists() else {}
    tag = f"implicit_augmented_{steps_per_mm}_{penalty_E_hmin:g}_{travel:g}_{impact}"
    row = rows.get(tag)
    if row is not None and "Ff_se_N_per_mm" not in row and (Path(out) / tag).exists():
        from reduced_cut import reduced_scene
        row.update(sampling_error(Path(out) / tag, reduced_scene(travel)))
    return row


def spread(rows, key):
    """(max − min)/mean of ``key`` over ``rows``."""
    v = [r[key] for r in rows]
    return (max(v) - min(v)) / (sum(v) / len(v))


def noise_line(rows, key) -> str:
    """The largest difference of ``key`` between two runs against the noise of a difference of two
    window means (2σ of a difference = 2·√2·the largest sampling error)."""
    v = [r[key] for r in rows]
    se = max(r[key.replace("_N_per_mm", "_se_N_per_mm")] for r in rows)
    return (f"{key[:2].replace('F', 'F_')}: largest difference {max(v) - min(v):.2f} N, "
            f"2σ of a difference of two means {2 * 2**0.5 * se:.2f} N")


def table(travel, by_steps, by_kappa) -> str:
    head = ("| steps/mm | κ / (E·h_min) | F_c (N/mm) | F_f (N/mm) | steps | particles | Newton it./step | "
            "max penetration (mm) | wall (s) |\n|---|---|---|---|---|---|---|---|---|")

    def row(r):
        nps = r["newton_per_step"]
        return (f"| {r['steps_per_mm']} | {r['penalty_E_hmin']:g} | "
                f"{r['Fc_N_per_mm']:.2f} ± {r['Fc_se_N_per_mm']:.2f} | "
                f"{r['Ff_N_per_mm']:.2f} ± {r['Ff_se_N_per_mm']:.2f} | "
                f"{r['steps']} | {r['particles_end']} | {nps if nps is None else f'{nps:.2f}'} | "
                f"{r['max_penetration_mm']:.2e} | {r['wall_s']:.0f} |")
    lines = [f"Reduced 10 m/s cut, implicit, augmented-Lagrangian contact, inelastic impact "
             f"(`[tool] implicit_impact`), {travel} mm of travel "
             "(initial spacing 0.025 mm, h_min 0.008 mm; steady window = second half). "
             "Penetration tolerance 0.005 h_min = 4e-5 mm. ± is the sampling error of the window's "
             "mean (std of the filtered force / √(window / filter wavelength)). Generated by "
             "`python validation/contact_convergence.py --quick`.", ""]
    if by_steps:
        lines += ["Over the time step (κ = 100 E·h_min = 1.6e5 N/mm):", "", head] + [row(r) for r in by_steps]
        lines += ["", f"spread (max − min)/mean: F_c {100 * spread(by_steps, 'Fc_N_per_mm'):.2f} %, "
                      f"F_f {100 * spread(by_steps, 'Ff_N_per_mm'):.2f} %; "
                      f"{noise_line(by_steps, 'Fc_N_per_mm')}; "
                      f"{noise_line(by_steps, 'Ff_N_per_mm')}", ""]
    if by_kappa:
        lines += ["Over the penalty (2,500 steps/mm):", "", head] + [row(r) for r in by_kappa]
        lines += ["", f"spread (max − min)/mean: F_c {100 * spread(by_kappa, 'Fc_N_per_mm'):.2f} %, "
                      f"F_f {100 * spread(by_kappa, 'Ff_N_per_mm'):.2f} %; "
                      f"{noise_line(by_kappa, 'Fc_N_per_mm')}; "
                      f"{noise_line(by_kappa, 'Ff_N_per_mm')}", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="0.2 mm of travel instead of 0.4")
    ap.add_argument("--only", choices=("steps", "kappa"), default=None)
    ap.add_argument("--out", default="runs/contact_convergence")
    args = ap.parse_args(argv)
    travel = 0.2 if args.quick else 0.4
    by_steps, by_kappa = [], []
    if args.only in (None, "steps"):
        for n in STEPS_PER_MM:
            by_steps.append(run_one(travel, n, out=args.out))
            print(by_steps[-1], flush=True)
    if args.only in (None, "kappa"):
        for k in PENALTY_E_HMIN:
            hit = [r for r in by_steps if r["steps_per_mm"] == 2500 and r["penalty_E_hmin"] == k]
            by_kappa.append(hit[0] if hit else run_one(travel, 2500, k, out=args.out))
            print(by_kappa[-1], flush=True)
    text = table(travel, by_steps, by_kappa)
    # the same sweep with the trapezoidal rule's reflected (elastic) impact, where it was run
    elastic = [r for r in (cached(travel, n, impact="elastic", out=args.out) for n in STEPS_PER_MM) if r]
    elastic_k = [r for r in (cached(travel, 2500, k, impact="elastic", out=args.out) for k in PENALTY_E_HMIN) if r]
    if elastic or elastic_k:
        text += ("\nFor comparison, the same runs with `[tool] implicit_impact = \"elastic\"` (the normal "
                 "velocity of a node the tool stops reflected by the trapezoidal rule, not zeroed):\n\n"
                 + table(travel, elastic, elastic_k).split("\n", 2)[2])
    text += ("\nBefore issue 17 (plain penalty κ = max(1000 m/h², 100 E h_min) with the blend that pushed "
             "from g = +0.05 h_min, elastic impact), the same cut gave F_f 60.0, 59.6, 59.8, 56.9, 53.2 N "
             "for 500 … 10,000 steps/mm (issue 17).\n")
    print(text)
    res = HERE / "results"
    res.mkdir(exist_ok=True)
    suffix = "" if args.only is None else f"_{args.only}"
    (res / f"contact_convergence{suffix}.md").write_text(text)
    with open(res / f"contact_convergence{suffix}.csv", "w") as fh:
        keys = list((by_steps or by_kappa)[0])
        fh.write(",".join(keys) + "\n")
        for r in by_steps + [r for r in by_kappa if r not in by_steps]:
            fh.write(",".join(str(r[k]) for k in keys) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
