"""The averaged nodal pressure element in the cut (issue 16): forces, pressure field and cost.

The reduced 10 m/s cut of ``validation/paper/reduced_cut.py`` (initial spacing 0.025 mm, h_min 0.008 mm)
run with the explicit scheme and each formulation: ``mixed`` (P1/P1 + PPP, a pressure solve per
step), ``nodal_pressure`` (averaged nodal pressure, no solve) and ``irreducible`` (P1, locks).
Printed and written to ``validation/results/nodal_pressure_cut.{md,csv}``: steady F_c and F_f, steps,
wall time and ms per step, particles, and the roughness of the final pressure field — the RMS
jump of the nodal pressure across mesh edges over the RMS of the field about its mean (a
checkerboard, the failure mode of equal-order elements without stabilization, shows as a
roughness near or above 1; a smooth field on a fine mesh as a small one). With ``--plot`` the
pressure maps of the cutting zone are drawn beside each other (``nodal_pressure_cut_fields.png``).

Usage::

    python validation/decisions/nodal_pressure_cut.py --quick    # 0.2 mm of travel (minutes)
    python validation/decisions/nodal_pressure_cut.py            # 0.4 mm
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS, reduced_scene  # noqa: E402

FORMULATIONS = ("mixed", "nodal_pressure", "irreducible")


def pressure_roughness(p: np.ndarray, triangles: np.ndarray) -> float:
    """RMS of p_i − p_j over the mesh edges, over the RMS of p − mean(p) (dimensionless)."""
    edges = np.unique(np.sort(np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]],
                                              triangles[:, [2, 0]]]), axis=1), axis=0)
    jump = np.sqrt(np.mean((p[edges[:, 0]] - p[edges[:, 1]]) ** 2))
    spread = np.sqrt(np.mean((p - p.mean()) ** 2))
    return float(jump / spread)


def run(quick: bool = False, out: str | Path = "runs/nodal_pressure_cut", progress: bool = False) -> dict:
    """Run the reduced cut once per formulation; return the measured numbers per formulation."""
    from pfem_skfem.cutting import run_scene

    travel = 0.2 if quick else 0.4
    rows = {}
    for formulation in FORMULATIONS:
        scene = reduced_scene(travel).replace(scheme={"name": "explicit", "formulation": formulation})
        folder = Path(out) / formulation
        summary = run_scene(scene, folder, scheme="explicit", progress=progress, overwrite=True)
        with np.load(folder / "checkpoint.npz") as ck:
            rough = pressure_roughness(ck["p"], ck["triangles"]) if formulation != "irreducible" else None
        wall = summary["wall_time_s"]["total"]
        rows[formulation] = {
            "Fc_N_per_mm": summary["steady"]["Fc_N_per_mm"], "Ff_N_per_mm": summary["steady"]["Ff_N_per_mm"],
            "steps": summary["steps"], "wall_s": wall, "ms_per_step": 1e3 * wall / summary["steps"],
            "solve_ms_per_step": 1e3 * summary["wall_time_s"]["solve"] / summary["steps"],
            "particles_end": summary["particles_end"], "pressure_roughness": rough,
            "max_temperature_K": summary["max_temperature_K"], "folder": str(folder)}
    return {"travel_mm": travel, "rows": rows}


def table(results: dict) -> str:
    r = results["rows"]
    lines = [f"Reduced 10 m/s cut, explicit, {results['travel_mm']} mm (initial spacing 0.025 mm, h_min "
             f"0.008 mm; steady window = second half)", "",
             "| formulation | F_c (N/mm) | F_f (N/mm) | F_c / mixed | steps | ms per step | solve ms per step "
             "| particles | pressure roughness |", "|---|---|---|---|---|---|---|---|---|"]
    for f, row in r.items():
        rough = "–" if row["pressure_roughness"] is None else f"{row['pressure_roughness']:.2f}"
        lines.append(f"| {f} | {row['Fc_N_per_mm']:.1f} | {row['Ff_N_per_mm']:.1f} | "
                     f"{row['Fc_N_per_mm'] / r['mixed']['Fc_N_per_mm']:.3f} | "
                     f"{row['steps']} | {row['ms_per_step']:.3f} | {row['solve_ms_per_step']:.3f} | "
                     f"{row['particles_end']} | {rough} |")
    return "\n".join(lines)


def plot(results: dict, png: Path) -> None:
    """Pressure maps of the cutting zone of the final states, one panel per formulation."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.tri import Triangulation

    forms_ = [f for f in FORMULATIONS if results["rows"][f]["pressure_roughness"] is not None]
    fig, axes = plt.subplots(1, len(forms_), figsize=(5 * len(forms_), 4.2), squeeze=False)
    for ax, f in zip(axes[0], forms_):
        with np.load(Path(results["rows"][f]["folder"]) / "checkpoint.npz") as ck:
            x, t, p = ck["x"], ck["triangles"], ck["p"]
        tr = Triangulation(x[:, 0], x[:, 1], t)
        lim = np.percentile(np.abs(p), 99)
        im = ax.tripcolor(tr, p, shading="gouraud", cmap="RdBu_r", vmin=-lim, vmax=lim)
        xc = x[np.abs(p) > 0.5 * lim, 0].mean() if np.any(np.abs(p) > 0.5 * lim) else x[:, 0].mean()
        ax.set_xlim(xc - 0.35, xc + 0.35)
        ax.set_ylim(0.2, 0.75)
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title(f"{f}: pressure (MPa)")
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="0.2 mm of travel instead of 0.4")
    ap.add_argument("--out", default="runs/nodal_pressure_cut", help="output folder of the runs")
    ap.add_argument("--plot", action="store_true", help="write the pressure maps PNG")
    ap.add_argument("--no-write", action="store_true", help="do not write validation/results/")
    args = ap.parse_args(argv)
    results = run(args.quick, args.out)
    text = table(results)
    print(text)
    if not args.no_write:
        res = RESULTS
        res.mkdir(exist_ok=True)
        (res / "nodal_pressure_cut.md").write_text(text + "\n")
        with open(res / "nodal_pressure_cut.csv", "w") as fh:
            fh.write("formulation,travel_mm,Fc_N_per_mm,Ff_N_per_mm,steps,ms_per_step,solve_ms_per_step,"
                     "particles_end,"
                     "pressure_roughness\n")
            for f, row in results["rows"].items():
                fh.write(f"{f},{results['travel_mm']},{row['Fc_N_per_mm']:.3f},{row['Ff_N_per_mm']:.3f},"
                         f"{row['steps']},"
                         f"{row['ms_per_step']:.4f},{row['solve_ms_per_step']:.4f},{row['particles_end']},"
                         f"{'' if row['pressure_roughness'] is None else round(row['pressure_roughness'], 4)}\n")
        if args.plot:
            plot(results, res / "nodal_pressure_cut_fields.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
