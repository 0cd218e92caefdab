# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # The rigid tool and its contact: penalty vs predictor–corrector
#
# The cutting tool is a rigid body made of a rake face, a tip arc of radius R and a flank face
# (paper Sect. 6, Fig. 3). The workpiece particles that cross its surface are pushed back: by a
# **penalty** force in the implicit scheme (Eq. 86, κ = m/h²), by a **predictor–corrector** in the
# explicit one (the predicted position is projected onto the surface, a_corr = −g n/h²). It
# illustrates how to:
#
# * build a `Tool`, draw its three regions, its signed distance field and its outward normals
#   (`Tool.closest`);
# * plug the tool into both integrators with one `ToolContact` object (candidates, penalty scale,
#   friction, a smooth tool travel);
# * push an elastic block with the rake face and compare the two schemes' force histories with the
#   support reaction and the linear-elastic estimate E/(1 − ν²)·δ/L·H;
# * see how the penalty penetration shrinks with the penalty scale, and what it costs in force.
#
# Environment: `PFEM_TUTORIAL_OUT` (directory for the PNGs a script run writes, default `.`),
# `PFEM_TUTORIAL_QUICK=1` (coarser mesh, fewer implicit steps). Runs in a few seconds. Each figure
# is drawn in the section it belongs to and left open (a notebook shows it under its cell). The
# numbers it teaches are collected in `key_numbers`, which `tests/test_tutorials.py` checks against
# the elastic solution.

# %%
import os
import sys

import matplotlib

if "ipykernel" not in sys.modules:       # a script run: draw into files, never open windows
    matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from pfem_skfem.integrators import explicit, implicit
from pfem_skfem.pfem import clouds as meshes
from pfem_skfem.contact import ToolContact
from pfem_skfem.integrators import reaction
from pfem_skfem.material import AISI_4340
from pfem_skfem.fem import Dirichlet, Problem, State
from pfem_skfem.contact import Region, Tool

OUT = os.environ.get("PFEM_TUTORIAL_OUT", ".")
QUICK = os.environ.get("PFEM_TUTORIAL_QUICK", "0") == "1"
os.makedirs(OUT, exist_ok=True)

# %% [markdown]
# ## 1. The tool: regions, signed distance, normals
#
# The paper's cutting tool: rake angle 0° (a vertical rake face), flank angle 5°, tip radius
# 0.025 mm, lowest point at depth of cut d = 0.1 mm below the free surface y = H = 0.5 mm.
# `Tool.closest(points)` returns, for any points, the signed distance g (negative inside the tool),
# the closest feature (region I flank, II arc, III rake), the outward normal n and the closest point
# q, with x = q + g n. The regions are derived from the geometry (the paper's printed inequalities
# are garbled): the arc owns the wedge between the two normals at the tangent points, the rake and
# flank faces share the rest along the bisector of the tool wedge.

# %%
tool = Tool.from_cut(height=0.5, depth_of_cut=0.1, x_tip=1.0, rake_angle=0.0, flank_angle=5.0,
                     radius=0.025)
n_grid = 121 if QUICK else 301
X, Y = np.meshgrid(np.linspace(0.85, 1.15, n_grid), np.linspace(0.30, 0.55, n_grid))
g, region, normal, q = tool.closest(np.stack([X, Y], axis=-1))


def plot_tool_regions(path):
    """Closest feature with the outward normals, and the signed distance field."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    ax = axes[0]
    cmap = matplotlib.colors.ListedColormap(["tab:blue", "tab:orange", "tab:green", "tab:grey"])
    ax.pcolormesh(X, Y, region, cmap=cmap, vmin=0.5, vmax=4.5, shading="auto", alpha=0.35)
    outline = tool.outline()
    ax.fill(outline[:, 0], outline[:, 1], color="k", alpha=0.25)
    for r, name in ((Region.FLANK, "I flank"), (Region.ARC, "II arc"), (Region.RAKE, "III rake")):
        ax.plot([], [], "s", color=cmap(int(r) - 1), alpha=0.6, label=name)
    ax.legend(loc="upper left", fontsize=8)
    step = max(n_grid // 12, 1)
    sl = (slice(None, None, step), slice(None, None, step))
    ax.quiver(X[sl], Y[sl], normal[sl][..., 0], normal[sl][..., 1], angles="xy", scale=30,
              width=0.003)
    ax.set(aspect="equal", xlabel="x (mm)", ylabel="y (mm)",
           title="closest feature and outward normal", xlim=(X.min(), X.max()),
           ylim=(Y.min(), Y.max()))
    ax = axes[1]
    cs = ax.contourf(X, Y, g, levels=21, cmap="RdBu")
    ax.contour(X, Y, g, levels=[0.0], colors="k", linewidths=1.5)
    fig.colorbar(cs, ax=ax, label="signed distance g (mm), < 0 inside")
    ax.set(aspect="equal", xlabel="x (mm)", title="signed distance to the tool")
    fig.savefig(path, dpi=110)
    return fig


if __name__ == "__main__":
    plot_tool_regions(os.path.join(OUT, "04_tool_regions.png"))

# The normal is the gradient of g: check it by finite differences on the grid.
dgdy, dgdx = np.gradient(g, Y[:, 0], X[0])
inner = (slice(2, -2), slice(2, -2))
err = np.hypot(dgdx - normal[..., 0], dgdy - normal[..., 1])[inner]
grad_error_median = float(np.median(err))
print(f"|∇g − n| on the grid: median {grad_error_median:.1e} (large only along the region seams)")

# %% [markdown]
# ## 2. One contact object for both integrators
#
# `ToolContact` holds the tool at t = 0 and evaluates it at any time (`tool.position(t)`, or a
# `travel(t)` function for a smooth start). Its `correction(...)` is what the explicit integrator
# calls with the predicted positions: it returns a_corr = −g n/h² for the penetrating candidates,
# which the integrator applies as x += h² a_corr (onto the surface) and v_{n+½} += h a_corr (the
# impulse); the contact force of the step is m·a_corr. Its `penalty(...)` is what the implicit
# Newton calls at every iterate: the force κ|g| n with κ = s·m/h² and its consistent stiffness.
# Both read the friction history from the start-of-step state only.
#
# The test case: an elastic block L × H = 1 × 0.5 mm, held at its left edge in x and on rollers at
# its bottom, pushed by the rake face by δ = 1 µm along a smooth ramp over 4 µs (≈ 20 wave
# transits: quasi-static), then held. The exact small-strain answer is uniform uniaxial stress in
# plane strain: F = E/(1 − ν²)·δ/L·H.

# %%
ELASTIC = AISI_4340.replace(A=1e9, B=0.0, C=0.0)       # never yields at these strains
L, HB = 1.0, 0.5
NX, NY = (4, 2) if QUICK else (8, 4)
DELTA, T_RAMP, T_END = 1e-3, 4e-6, 5e-6
R_TIP = 0.025
push_tool = Tool(rake_angle=0.0, flank_angle=5.0, radius=R_TIP, x_c=L + R_TIP, y_c=-0.2)


def travel(t):
    """Tool travel (mm): quintic smoothstep from 0 to δ over T_RAMP, then held."""
    s = np.clip(t / T_RAMP, 0.0, 1.0)
    return DELTA * s ** 3 * (10 - 15 * s + 6 * s ** 2)


points, tri = meshes.rectangle(L, HB, NX, NY, diagonal="crossed")
left, bottom, right = (meshes.edge_nodes(points, side) for side in ("left", "bottom", "right"))
problem = Problem(tri, ELASTIC, formulation="mixed", thermal=False, rate_dependent=False,
                  dirichlet=(Dirichlet(left, 0, 0.0), Dirichlet(bottom, 1, 0.0)))
F_linear = ELASTIC.E / (1 - ELASTIC.nu ** 2) * DELTA / L * HB
state0 = State.initial(points, problem.nelem, 293.0)
h_min = explicit.stable_time_step(problem, points).min_distance
print(f"{points.shape[0]} particles, {problem.nelem} elements, h_min = {h_min:.3f} mm; "
      f"linear estimate F = {F_linear:.2f} N/mm")


def record(states, contact):
    rows = []
    for s in states:
        F_c, F_f = contact.forces(s)
        rows.append((s.t, F_c, F_f, reaction(problem, s)[left, 0].sum(),
                     max(-contact.gaps(s.x, s.t)[0].min(), 0.0)))
    return np.array(rows)


histories = {}
dt_exp = explicit.stable_time_step(problem, points).used
n_exp = int(np.ceil(T_END / dt_exp))
contact = ToolContact(push_tool, candidates=right, travel=travel)
histories["explicit (predictor-corrector)"] = record(
    explicit.evolve(problem, state0, T_END / n_exp, n_exp, contact=contact),
    contact)
n_imp = 40 if QUICK else 100
for scale in (1.0, 100.0, 1000.0):
    contact = ToolContact(push_tool, candidates=right, travel=travel, penalty_scale=scale)
    histories[f"implicit, penalty s = {scale:g}"] = record(
        implicit.evolve(problem, state0, T_END / n_imp, n_imp, contact=contact), contact)

print(f"{'scheme':34s} {'steps':>6s} {'F_c (N/mm)':>11s} {'F_c/F_lin':>9s} {'|F_c-R|/F':>9s} "
      f"{'max pen./h_min':>14s}")
for name, rec in histories.items():
    end = rec[-1]
    print(f"{name:34s} {len(rec):6d} {end[1]:11.3f} {end[1] / F_linear:9.4f} "
          f"{abs(end[1] - end[3]) / F_linear:9.1e} {rec[:, 4].max() / h_min:14.2e}")

# %% [markdown]
# The predictor–corrector leaves no penetration at all (the nodes end every step on the surface)
# and its force matches the linear estimate to the finite-strain terms, O(δ/L) = 0.1 %. The penalty
# with the paper's κ = m/h² (s = 1) is *soft* at implicit step sizes: the block's stiffness per
# contact node is comparable to m/h² as soon as the step is well above the explicit stable step, so
# the tool sinks into the block by a large part of δ and the force is far too low. The penetration
# is g = F_node h²/(s m): it falls as 1/s, and the force error g/δ with it.

# %% [markdown]
# The penalty force is even predictable in closed form. The right-edge nodes carry the lumped mass
# Σm = ρ H (L/NX)/3 (each gets a third of its triangles: a third of the last column of cells) and
# share one penetration g, so F_c = s Σm g/h²; with F_c = E/(1 − ν²)(δ − g)/L·H this gives
# F_c = F_lin / (1 + E/(1 − ν²)·H h²/(L s Σm)).

# %%
mass_right = ELASTIC.density * HB * (L / NX) / 3.0
h_imp = T_END / n_imp
F_penalty = {scale: F_linear / (1.0 + ELASTIC.E / (1 - ELASTIC.nu ** 2) * HB * h_imp ** 2
                                / (L * scale * mass_right))
             for scale in (1.0, 100.0, 1000.0)}
for scale, F in F_penalty.items():
    print(f"s = {scale:6g}: closed form F_c = {F:8.3f} N/mm, computed "
          f"{histories[f'implicit, penalty s = {scale:g}'][-1, 1]:8.3f} N/mm")


def plot_pushed_block(path):
    """Force histories of the four runs, and their penetration."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for name, rec in histories.items():
        axes[0].plot(rec[:, 0] * 1e6, rec[:, 1], label=name)
        axes[1].semilogy(rec[:, 0] * 1e6, np.maximum(rec[:, 4], 1e-18) / h_min, label=name)
    axes[0].plot(histories["explicit (predictor-corrector)"][:, 0] * 1e6,
                 histories["explicit (predictor-corrector)"][:, 3], "k:",
                 label="support reaction (explicit)")
    axes[0].axhline(F_linear, color="grey", lw=0.8, ls="--", label="E/(1-ν²) δ/L H")
    axes[0].set(xlabel="t (µs)", ylabel="F_c on the tool (N/mm)", title="force histories")
    axes[0].legend(fontsize=7)
    axes[1].set(xlabel="t (µs)", ylabel="max penetration / h_min",
                title="penetration (explicit: 0)", ylim=(1e-8, 1))
    fig.savefig(path, dpi=110)
    return fig


if __name__ == "__main__":
    plot_pushed_block(os.path.join(OUT, "04_pushed_block.png"))


# the numbers this tutorial is about (tests/test_tutorials.py checks them)
key_numbers = {
    "grad_error_median": grad_error_median,            # |∇g − n| away from the seams
    "F_linear": F_linear,                              # N/mm, E/(1 − ν²) δ/L H
    "F_c": {name: float(rec[-1, 1]) for name, rec in histories.items()},
    "reaction": {name: float(rec[-1, 3]) for name, rec in histories.items()},
    "max_penetration": {name: float(rec[:, 4].max()) for name, rec in histories.items()},  # mm
    "F_penalty_closed_form": {f"implicit, penalty s = {k:g}": v for k, v in F_penalty.items()},
    "h_min": h_min,
}

# %% [markdown]
# ## Exercises
#
# 1. **Penalty scale and conditioning.** Run the implicit push with s = 1e4 and 1e6. Does the
#    penetration keep falling as 1/s? Watch the Newton iteration counts (`state.newton_iterations`):
#    when does the penalty start to hurt convergence?
# 2. **Step size.** Halve and double the implicit step count at s = 1. Explain with κ = m/h² why
#    the penetration changes by a factor 4 per halving of h.
# 3. **Friction.** Give the block a prescribed upward velocity on its left edge after the push
#    (`Dirichlet(left, 1, v(t))`, remove the rollers) and `ToolContact(..., mu=0.2)`. Plot F_f/F_c:
#    it reaches μ while the edge slides and falls below μ when it sticks
#    (`tests/test_contact_integration.py` does exactly this).
# 4. **The tip.** Lower the block under the tip arc (y_c = 0.3 instead of −0.2) so that the arc
#    indents its top-right corner. Which regions do the contact nodes report
#    (`contact.last.region`)?
# 5. **The first step.** A node pressed onto the tool by a steady force f reports m f/2 on its first
#    contact step, then m f. Reproduce it on one triangle and explain it from the central-difference
#    velocity v_{n+1} = v_{n+½} + h/2 a_{n+1} (see the docstring of `predictor_corrector`).
