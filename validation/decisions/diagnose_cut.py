"""Where does a cut's force go? Frame-by-frame diagnostics of a finished (or running) run.

For every VTK frame of a run folder this prints, against the tool travel:

* the cutting force ``F_c`` (mean of ``forces.csv`` over the 0.05 mm before the frame), and
  the plastic power ``∫ σ_JC ė^p dV`` of the frame divided by the cutting speed, an equivalent
  force: in a steady cut nearly all of ``F_c V`` is dissipated plastically (heat), so the split
  of the plastic power by zone says which part of the workpiece pays for the force;
* that split: *ahead* of the tool centre (primary shear zone and chip) and *at or behind* it
  (the tip, the flank and the machined surface, where a sharp frictionless tool dissipates
  nothing);
* the width of the chip leg at the tool (distance from the tool across the leg, d/2 to 3d/2 above
  the original surface; not the chip thickness, which frames cannot give: it needs the particles'
  start positions, :func:`pfem_skfem.cutting.run.chip.chip_thickness`) and the length of the rake
  face in contact (highest rake contact above the rake's tangent point);
* the mean horizontal stress of the uncut layer 0.2–0.4 mm ahead of the tool, a measure of how far
  the tool's load reaches ahead of the shear zone;
* the root-mean-square velocity of the bulk (y < H − 2d): elastic waves that no damping removes.

A single frame is one step: its plastic power is as noisy as the step's contact force, so read the
trend over frames rather than one row. Usage::

    python validation/decisions/diagnose_cut.py runs/aisi4340_10_implicit [--write validation/results/x.md]
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # validation/: common.py

from common import read_forces  # noqa: E402  (runs made before the rename)


def _frames(run_dir: Path):
    pvd = (run_dir / "frames" / "frame.pvd").read_text()
    items = [(float(m.group(1)), m.group(2))
             for m in re.finditer(r'timestep="([^"]+)"[^>]*file="([^"]+)"', pvd)]
    return sorted(items)


def _leg_width(gaps: np.ndarray, max_hole: float) -> float:
    """Width (mm) of the chip leg at the tool from the distances to the tool of the particles in
    the band: the largest distance reached without a hole wider than ``max_hole``. Not the chip
    thickness (:func:`pfem_skfem.cutting.run.chip.chip_thickness`): it grows as the chip leans
    away from the rake, and it reads the two legs of a curl whose eye has closed as one."""
    g = np.sort(np.asarray(gaps, dtype=float))
    holes = np.flatnonzero(np.diff(g) > max_hole)
    return float(g[holes[0]] if holes.size else g[-1])


def diagnose(run_dir: str | Path) -> list[dict]:
    """One dict of diagnostics per frame of ``run_dir`` (see the module docstring)."""
    from pfem_skfem.io import read_frame

    from pfem_skfem.cutting import parse_scene
    from pfem_skfem.contact import Region

    run_dir = Path(run_dir)
    scene = parse_scene((run_dir / "scene.toml").read_text())
    H = scene.workpiece.height_mm
    d = scene.cut.depth_mm
    R = scene.tool_section.radius_mm
    rake = scene.tool_section.rake_angle_deg
    V = scene.speed
    tool0 = scene.tool()
    forces = read_forces(run_dir / "forces.csv")
    rows = []
    for t, name in _frames(run_dir):
        travel = V * t
        if travel <= 0.0:
            continue
        x, tri, point_data, cell_data, _ = read_frame(run_dir / "frames" / Path(name).name)
        v = point_data["velocity"][:, :2]
        cf = point_data["contact_force"][:, :2]
        power_density = cell_data["plastic_power"]
        sxx = cell_data["stress_xx"]
        e1, e2 = x[tri[:, 1]] - x[tri[:, 0]], x[tri[:, 2]] - x[tri[:, 0]]
        area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        centre = x[tri].mean(axis=1)
        tool = tool0.position(t)
        xc = tool.centre[0]
        # plastic power per element, N·mm/s per mm of thickness: σ_JC ė^p / J per current volume,
        # stored as such (not rebuilt from the heat source, which would divide by η_p)
        power = power_density * area
        ahead = centre[:, 0] < xc
        window = (forces["travel_mm"] > travel - 0.05) & (forces["travel_mm"] <= travel)
        Fc = float(np.mean(forces["Fc_N_per_mm"][window])) if window.any() else float("nan")
        Ff = float(np.mean(forces["Ff_N_per_mm"][window])) if window.any() else float("nan")
        band = (x[:, 1] > H + 0.5 * d) & (x[:, 1] < H + 1.5 * d)        # the band of the leg width
        width = (_leg_width(tool.gap(x[band]), 2.0 * scene.mesh.spacing_fine_mm)
                 if band.any() else float("nan"))
        touching = np.flatnonzero(np.abs(cf).sum(axis=1) > 0.0)
        rake_len = 0.0
        if touching.size:
            _, region, _, _ = tool.closest(x[touching])
            on_rake = touching[region == Region.RAKE]
            if on_rake.size:
                rake_len = float(x[on_rake, 1].max() - (tool.centre[1] + R * np.sin(np.deg2rad(rake))))
        layer = (centre[:, 0] < xc - R - 0.2) & (centre[:, 0] > xc - R - 0.4) & (centre[:, 1] > H - d)
        bulk = centre[:, 1] < H - 2 * d
        v2 = (v[tri] ** 2).sum(axis=2).mean(axis=1)
        rows.append({
            "travel_mm": travel, "Fc_N_per_mm": Fc, "Ff_N_per_mm": Ff,
            "plastic_power_N_per_mm": float(power.sum() / V),
            "ahead_N_per_mm": float(power[ahead].sum() / V),
            "behind_N_per_mm": float(power[~ahead].sum() / V),
            "leg_width_mm": width, "rake_contact_mm": rake_len,
            "sxx_ahead_MPa": float(np.average(sxx[layer], weights=area[layer])) if layer.any() else float("nan"),
            "bulk_rms_velocity_m_s": float(np.sqrt(np.average(v2[bulk], weights=area[bulk])) / 1e3)
            if bulk.any() else float("nan"),
        })
    return rows


def table(rows: list[dict], title: str) -> str:
    lines = [f"{title}", "",
             "| travel mm | F_c N/mm | F_f N/mm | plastic power / V, N/mm | ahead of tool centre | at/behind it | "
             "chip leg width mm | rake contact mm | σ_xx 0.2–0.4 mm ahead, MPa | bulk rms v, m/s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['travel_mm']:.2f} | {r['Fc_N_per_mm']:.0f} | {r['Ff_N_per_mm']:.0f} | "
                     f"{r['plastic_power_N_per_mm']:.0f} | "
                     f"{r['ahead_N_per_mm']:.0f} | {r['behind_N_per_mm']:.0f} | {r['leg_width_mm']:.3f} | "
                     f"{r['rake_contact_mm']:.3f} | {r['sxx_ahead_MPa']:.0f} | {r['bulk_rms_velocity_m_s']:.2f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="output folder of a run (scene.toml, forces.csv, frames/)")
    ap.add_argument("--write", help="also write the table to this Markdown file")
    args = ap.parse_args(argv)
    text = table(diagnose(args.run), f"Diagnostics of `{Path(args.run).name}`")
    print(text)
    if args.write:
        Path(args.write).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
