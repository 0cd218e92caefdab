"""The mesh error of the forces as a function of the mesh, learnt from verified scenes.

``pfem-skfem plan --tolerance PCT`` says which ``h_min`` keeps F_c and F_f within PCT % of their
mesh-converged values. It reads that from the points of :data:`ERROR_POINTS` (package data, so a
wheel has them): every mesh level of the verified scenes with its relative error against that
scene's converged value, written by ``validation/verification/error_model.py`` from the paper's
10 m/s mesh study (``validation/results/speed_accuracy.csv``, the error against the Richardson
reference of the mesh studies) and from the scenes ``pfem-skfem verify`` checked
(``validation/results/verify_unseen_levels.csv``: another material, a positive rake, half the
depth; the error against each verification's extrapolated value, else against the run one level
finer).

The error is expressed in a quantity that carries from scene to scene: ``h_min`` over the depth
of cut d, or over the tool's tip radius r (the feed force forms at the tip). Per output the model
is the power law :math:`|e| = C x^p` fitted by least squares in log-log over every point of every
scene (points below :data:`ERROR_FLOOR`, where a run's error is not resolved, left out), with
its spread over the scenes: the factor :math:`S = \\exp(\\max_i r_i) \\ge 1` of the largest
positive residual :math:`r_i` in log, so that :math:`S C x^p` bounds every fitted point. Of the
two quantities, the one with the smaller spread is used. The largest ``h_min`` within a
tolerance T is :math:`x_{max} = (T / (S C))^{1/p}` times d or r.

The model knows only the scenes it was fitted on: :func:`mesh_for_tolerance` says when a scene
lies outside them (speed, depth, rake, tip radius, material, or an ``h_min`` beyond the fitted
range of x) and that ``pfem-skfem verify SCENE`` measures its error bar instead.
"""

from __future__ import annotations

import csv
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["ERROR_FLOOR", "ERROR_POINTS", "ErrorFit", "VARIABLES", "fit", "mesh_for_tolerance",
           "read_error_points"]

#: the shipped points (package data)
ERROR_POINTS = Path(__file__).resolve().parent / "data" / "error_model.csv"
#: relative errors below this are not resolved by one run (a point at 1e-5 would weigh as much as
#: a measured 10 % one in log-log); validation/results/error_model.md shows the fit's answer for
#: half and twice this floor
ERROR_FLOOR = 1e-3
#: the quantities the error is expressed in: name -> (what it is, the scene's length it divides)
VARIABLES = {"h_over_depth": ("h_min / depth of cut", "depth_mm"),
             "h_over_tip_radius": ("h_min / tip radius", "tip_radius_mm")}
#: the outputs the model covers (the summary's names)
OUTPUTS = ("Fc_N_per_mm", "Ff_N_per_mm")


@dataclass(frozen=True)
class ErrorFit:
    """The error law of one output in one quantity, and what it was fitted on."""

    output: str
    variable: str
    C: float                 #: |e| = C x^p (relative error, a fraction)
    p: float                 #: the observed order in x
    spread: float            #: S >= 1: S C x^p bounds every fitted point
    points: int
    scenes: list = field(default_factory=list)
    x_range: tuple = (math.nan, math.nan)
    ranges: dict = field(default_factory=dict)   #: scene key -> [least, greatest] fitted
    materials: list = field(default_factory=list)

    def bound(self, x: float) -> float:
        """The error bound S C x^p at x (a fraction)."""
        return self.spread * self.C * x ** self.p

    def x_for(self, tolerance: float) -> float:
        """The largest x whose bound is ``tolerance`` (a fraction)."""
        return (tolerance / (self.spread * self.C)) ** (1.0 / self.p)


def read_error_points(path: str | Path | None = None) -> list[dict]:
    """The points of the error model (default :data:`ERROR_POINTS`), numbers as floats; [] if
    there is no table."""
    path = ERROR_POINTS if path is None else Path(path)
    if not path.is_file():
        return []
    rows = []
    with open(path, newline="", encoding="utf-8") as fh:
        for r in csv.DictReader(fh):
            for k in ("speed_m_s", "depth_mm", "tip_radius_mm", "rake_deg", "h_min_mm", "error"):
                r[k] = float(r[k])
            rows.append(r)
    return rows


def fit(points: list[dict], output: str, variable: str, floor: float = ERROR_FLOOR) -> ErrorFit | None:
    """Fit |e| = C x^p to the points of ``output`` in ``variable`` (module docstring); None with
    fewer than three resolved points or a non-positive order."""
    _, length = VARIABLES[variable]
    use = [r for r in points if r["output"] == output and abs(r["error"]) >= floor]
    if len(use) < 3:
        return None
    x = np.array([r["h_min_mm"] / r[length] for r in use])
    e = np.abs([r["error"] for r in use])
    A = np.column_stack([np.ones(len(x)), np.log(x)])
    (logC, p), *_ = np.linalg.lstsq(A, np.log(e), rcond=None)
    if not p > 0:
        return None
    resid = np.log(e) - (logC + p * np.log(x))
    ranges = {k: [min(r[k] for r in use), max(r[k] for r in use)]
              for k in ("speed_m_s", "depth_mm", "tip_radius_mm", "rake_deg")}
    return ErrorFit(output, variable, float(math.exp(logC)), float(p),
                    float(math.exp(max(0.0, resid.max()))), len(use),
                    sorted({r["scene"] for r in use}), (float(x.min()), float(x.max())), ranges,
                    sorted({r["material"] for r in use}))


def best_fits(points: list[dict], floor: float = ERROR_FLOOR) -> dict[str, ErrorFit]:
    """Per output, the fit of the quantity with the smaller spread."""
    out = {}
    for output in OUTPUTS:
        fits = [f for v in VARIABLES if (f := fit(points, output, v, floor)) is not None]
        if fits:
            out[output] = min(fits, key=lambda f: f.spread)
    return out


def _material(scene) -> str:
    jc = scene.material()
    return f"JC A={jc.A:g} B={jc.B:g} n={jc.n:g} C={jc.C:g} m={jc.m:g}"


def mesh_for_tolerance(scene, tolerance_pct: float, points: list[dict] | None = None) -> dict:
    """The largest ``h_min`` (mm) that keeps F_c and F_f within ``tolerance_pct`` % by the error
    model, and whether the scene lies within what the model was fitted on.

    Parameters
    ----------
    scene : Scene
        The scene to plan.
    tolerance_pct : float
        Error allowed in each force, % (> 0).
    points : list of dict, optional
        The model's points (default the shipped ones, :func:`read_error_points`).

    Returns
    -------
    dict
        ``h_min_mm`` (the least over the outputs, or None without a model), ``per_output``
        (output -> ``h_min_mm``, ``variable``, ``C``, ``p``, ``spread``, ``scenes``,
        ``bound_pct_at_scene``: the bound at the scene's own h_min), ``outside`` (list of
        reasons, empty when the scene is within the fitted scenes) and ``advice``.
    """
    pts = read_error_points() if points is None else points
    fits = best_fits(pts)
    if not fits:
        return {"h_min_mm": None, "per_output": {}, "outside": ["no error model measured"],
                "advice": "`pfem-skfem verify SCENE` measures the error bar of this scene"}
    lengths = {"depth_mm": scene.cut.depth_mm, "tip_radius_mm": scene.tool_section.radius_mm,
               "speed_m_s": scene.cut.speed_m_s, "rake_deg": scene.tool_section.rake_angle_deg}
    per, outside = {}, []
    for output, f in fits.items():
        _, length = VARIABLES[f.variable]
        scale = lengths[length]
        if not scale > 0:      # a sharp tool: h_min / r is not defined
            outside.append(f"{output}: the model is in h_min / tip radius and the tool is sharp")
            continue
        x = f.x_for(tolerance_pct / 100.0)
        per[output] = asdict(f) | {"h_min_mm": x * scale,
                                   "bound_pct_at_scene": 100 * f.bound(scene.mesh.h_min_mm / scale)}
        if not f.x_range[0] <= x <= f.x_range[1]:
            outside.append(f"{output}: {VARIABLES[f.variable][0]} = {x:.3g} lies outside the "
                           f"fitted {f.x_range[0]:.3g}-{f.x_range[1]:.3g} (an extrapolation)")
        for key, (lo, hi) in f.ranges.items():
            if not lo - 1e-12 <= lengths[key] <= hi + 1e-12:
                outside.append(f"{output}: {key} = {lengths[key]:g} outside the fitted "
                               f"{lo:g}-{hi:g}")
        if _material(scene) not in f.materials:
            outside.append(f"{output}: the material ({_material(scene)}) is none of the fitted "
                           f"{len(f.materials)}")
    h = min((v["h_min_mm"] for v in per.values()), default=None)
    outside = sorted(set(outside))
    advice = ("within the scenes the model was fitted on" if not outside else
              "outside the scenes the model was fitted on: `pfem-skfem verify SCENE` measures "
              "this scene's own error bar")
    return {"h_min_mm": h, "per_output": per, "outside": outside, "advice": advice}
