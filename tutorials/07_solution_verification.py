# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Solution verification: how wrong is my mesh?
#
# Tutorial 06 ran a cut and put its forces beside the paper's. Before such a comparison means
# anything, the number needs an error bar: how far is the value of *this* mesh from the value the
# equations give on an infinitely fine one? That is **solution verification** (is the equation
# solved well enough?), which comes before **validation** (is it the right equation?). The answer
# is measured, not guessed: run the cut on a sequence of meshes, watch how the output changes, and
# extrapolate. It illustrates how to:
#
# * build mesh levels h_min·R^k (the initial particle spacings scaled alike) from a scene;
# * read the observed order of convergence, the Richardson extrapolation and the grid convergence
#   index (GCI, Celik et al. 2008) of a sequence, first on a made-up one whose answer is known;
# * see why the safety factor is 1.25 only when the observed order is near the formal one;
# * run `pfem_skfem.verify.verify` (the engine of `pfem-skfem verify`) on a small cut, read its
#   report and its recommendation, and draw the error against the cost;
# * see why the feed force needs the tool tip resolved.
#
# Environment: `PFEM_TUTORIAL_OUT` (output folder, default `./tutorial07_out`),
# `PFEM_TUTORIAL_QUICK=1` (0.012 mm of travel, three levels: seconds). Without it the cut is
# 0.05 mm long on four levels: a few minutes on 2 cores. The numbers it teaches are collected in
# `key_numbers`, which `tests/test_tutorials.py` checks.

# %%
import json
import math
import os
import sys
from pathlib import Path

import matplotlib

if "ipykernel" not in sys.modules:       # a script run: draw into files, never open windows
    matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from pfem_skfem.cutting import demo_scene_path, load_scene
from pfem_skfem.verify import analyse, plan_levels, richardson, verify

OUT = Path(os.environ.get("PFEM_TUTORIAL_OUT", "tutorial07_out"))
QUICK = os.environ.get("PFEM_TUTORIAL_QUICK", "0") == "1"
OUT.mkdir(parents=True, exist_ok=True)

TRAVEL = 0.012 if QUICK else 0.05       # mm of tool travel
LEVELS = 3 if QUICK else 4
R = math.sqrt(2.0)                       # refinement ratio between levels

# %% [markdown]
# ## 1. Levels, order and extrapolation on a sequence whose answer is known
#
# Suppose an output behaves like φ(h) = φ₀ + C h^p for small mesh sizes h: φ₀ is the exact
# value, p the order of convergence. Three levels h₁ < h₂ < h₃ with ratio r = h₂/h₁ = h₃/h₂
# give the differences ε₂₁ = φ₂ − φ₁ and ε₃₂ = φ₃ − φ₂, whose ratio is r^p: so
# p = ln(ε₃₂/ε₂₁)/ln r is *observed*, not assumed, and the extrapolation
# φ_ext = φ₁ − ε₂₁/(r^p − 1) recovers φ₀.
#
# A force of 180 N/mm with a first-order error of 900 h (h in mm, about 2 % at h = 0.004 mm):

# %%
h = 0.004 * R ** np.arange(3)            # finest first
phi = 180.0 + 900.0 * h
res = richardson(h, phi)
print(res.describe())
print(f"observed order {res.order:.12g}, extrapolated {res.extrapolated:.12g} N/mm")

# %% [markdown]
# The **GCI** turns the extrapolation into an error bar: F_s |φ_ext − φ₁|, with a safety
# factor F_s because φ_ext is itself an estimate. Celik et al. take F_s = 1.25 for three or more
# levels. But that factor was calibrated on sequences in the *asymptotic range*, where the
# leading term C h^p really dominates; the evidence of it is that the observed order is near the
# **formal** one of the discretization. For P1 elements the stresses, strain rates and plastic
# power are constant per element, first order in h, so every output here has formal order 1.
# `analyse` uses 1.25 when the observed p is within 10 % of it and F_s = 3 otherwise (Roache;
# Oberkampf & Roy 2010), with the order in the bar limited to at most the formal one:

# %%
for p in (1.0, 1.05, 2.0):
    out = analyse("Fc_N_per_mm", h, 180.0 + 900.0 * 0.004 ** (1 - p) * h ** p)
    exact = abs(out.value - 180.0)
    print(f"p = {p:4}: observed {out.order:.4f}, F_s = {out.safety_factor}, "
          f"bar {out.error_bar:.3f} N/mm against the exact error {exact:.3f} N/mm")
synthetic = {p: analyse("Fc_N_per_mm", h, 180.0 + 900.0 * 0.004 ** (1 - p) * h ** p)
             for p in (1.0, 2.0)}

# %% [markdown]
# The bar always contains the exact error; with p = 2 it is generous (F_s = 3 and order 1 in the
# bar), because nothing in three numbers proves that second order is not a coincidence. A real
# cut adds two things this sequence lacks: **noise** (a steady force still wanders in its window:
# differences between levels smaller than that are not resolved) and **oscillation** (a sequence
# whose differences change sign has no order; with four or more levels `analyse` fits φ₀ + C h
# by least squares with a scatter term, Eça & Hoekstra 2014).
#
# ## 2. The mesh levels of a scene
#
# A level scales `[mesh] h_min_mm` and both initial particle spacings by R^k, as the committed
# mesh studies do; everything else (remesh cadence, implicit steps per mm) stays the scene's. A
# level outside the scene's bounds is reported, not moved to the bound:

# %%
scene = load_scene(demo_scene_path()).replace(
    cut={"travel_mm": TRAVEL}, scene={"name": "tutorial07"},
    output={"steady_window_mm": [TRAVEL / 2, TRAVEL], "frame_every_mm": TRAVEL / 2,
            "checkpoint_every_mm": TRAVEL / 3, "plots": False})
for lv in plan_levels(scene, ratio=R, levels=5):
    state = "ok" if lv.refused is None else f"refused: {lv.refused[:70]}..."
    print(f"k = {lv.k:+d}: h_min {lv.h_min_mm:.4f} mm, "
          f"spacing {lv.spacing_fine_mm:.4f} mm  {state}")

# %% [markdown]
# ## 3. A verification of a small cut
#
# `verify` runs the levels coarsest first as a study (one folder per level under `OUT/verify`,
# resumable: run this cell again and nothing reruns), judges every output after each level, and
# stops when every bar is below the tolerance, when the levels are spent, or before a level that
# would pass `max_hours`. For the implicit scheme it also runs the finest level with twice the
# steps per mm: that difference is the time-step error, added to every bar. From a shell the same
# is `pfem-skfem verify SCENE --tolerance 2 --out DIR`.
#
# The levels run on dask: by default on a LocalCluster of worker *processes*, which start by
# re-importing the script that made them, so a script doing so keeps its work under
# `if __name__ == "__main__":`. A notebook cell cannot, so here the levels run on an in-process
# cluster of one thread, handed to `verify` by its address (as a remote scheduler would be).

# %%
from dask.distributed import LocalCluster

with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                  dashboard_address=":0") as cluster:
    report = verify(scene, OUT / "verify", tolerance_pct=2.0, levels=LEVELS, ratio=R,
                    scheduler=cluster.scheduler_address, progress=False)
for key, o in report["outputs"].items():
    bar = "pending" if o["error_bar_pct"] is None else f"±{o['error_bar_pct']:.3g} %"
    value = "–" if o["value"] is None else f"{o['value']:.5g}"
    print(f"{key:18s} {value:>9s} {bar:>10s}  {o['convergence']}: {o['message'][:60]}")
print("stopped:", report["stopped"])
print("recommended:", json.dumps(report["recommended"]))

# %% [markdown]
# On so short a cut the verdicts are sobering, and that is the lesson: the steady window is a few
# hundredths of a millimetre, the forces still drift in it, and the differences between levels sit
# within that drift ("constant": mesh-independent *to the noise*, which is then the bar). The chip
# has not formed yet, so its thickness has no value at all, and the report says so instead of
# inventing one. A verification earns its keep on a cut long enough to be steady.
#
# ## 4. Error against cost
#
# Every level has a cost (CPU seconds per mm of travel) and, once three levels are done, an error
# bar. The recommendation is the cheapest level whose bars are all below the tolerance.

# %%
levels = sorted(report["levels"], key=lambda r: r["h_min_mm"])
cost = np.array([r["cpu_s_per_mm"] for r in levels])
fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
for key, o in report["outputs"].items():
    pct = [r["error_pct"].get(key) for r in levels]
    ok = [(c, e) for c, e in zip(cost, pct) if e is not None and math.isfinite(e)]
    if ok:
        ax.loglog(*zip(*sorted(ok)), "o-", label=key)
ax.axhline(report["tolerance_pct"], color="k", ls="--", lw=1, label="tolerance")
ax.set_xlabel("CPU time per mm of travel (s/mm)")
ax.set_ylabel("error bar (% of the value)")
ax.set_title(f"demo cut, {TRAVEL} mm: error against cost")
ax.legend(fontsize=8)
fig.savefig(OUT / "07_error_vs_cost.png", dpi=110)

# %% [markdown]
# ## 5. Why the feed force needs the tip resolved
#
# The cutting force F_c is carried by the whole shear plane, tens of elements long: even a coarse
# mesh integrates it well. The feed force F_f is different: it is mostly the push of the rounded
# cutting edge (radius 0.025 mm in the demo) and the flank on the machined surface, a region only
# a few h_min across. With h_min = 0.02 mm there is about one particle along the tip radius, so F_f
# comes from a crude polygon of the edge; halving h_min doubles that resolution. The relative bars
# show it: F_f's relative error is several times F_c's on the same level.

# %%
radius = scene.tool_section.radius_mm
for r in levels:
    fc, ff = r["outputs"]["Fc_N_per_mm"], r["outputs"]["Ff_N_per_mm"]
    print(f"h_min {r['h_min_mm']:.4f} mm: {radius / r['h_min_mm']:.2f} h_min per tip radius, "
          f"F_c {fc:7.2f}, F_f {ff:6.2f} N/mm, F_f/F_c {ff / fc:.3f}")

# %%
finest = levels[0]
key_numbers = {
    "synthetic_order": res.order,
    "synthetic_extrapolated": res.extrapolated,
    "synthetic_fs": {p: r.safety_factor for p, r in synthetic.items()},
    "synthetic_bar_covers": all(r.error_bar >= abs(r.value - 180.0) for r in synthetic.values()),
    "levels_h_min_mm": [r["h_min_mm"] for r in levels],
    "levels_cpu_s_per_mm": cost.tolist(),
    "finest_case": finest["case"],
    "outputs": report["outputs"],
    "recommended": report["recommended"],
    "step_check": report["step_check"],
    "folder": report["folder"],
}

# %% [markdown]
# ## Exercises
#
# 1. **A steady cut.** Rerun section 3 with `TRAVEL = 0.2` (window [0.1, 0.2] mm) and `LEVELS = 4`.
#    Which outputs now converge monotonically, and at which observed orders? Is the GCI's F_s 1.25
#    or 3?
# 2. **Finer, not coarser.** `verify(..., refine=True, levels=4)` runs two levels coarser than
#    the scene, the scene, and one finer. How much does the finer level cost against the scene's,
#    and does its bar justify it?
# 3. **The ratio.** Use `ratio=2` instead of √2. Fewer levels fit in the bounds (section 2): why,
#    and what does a larger ratio do to the sensitivity of the observed order to noise?
# 4. **The time step.** Compare the step check's difference with the mesh bar. Which dominates on
#    the demo, and what would you change first to reach 1 %?
# 5. **Tip radius.** Make the tool sharper (`tool.radius_mm = 0.01`). Does the feed force's bar
#    grow or shrink on the same levels? Relate the answer to section 5.
