# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # PFEM remeshing: a boundary that is carried, not guessed
#
# In the particle finite element method the particles are the mesh nodes; every 0.002 mm of tool
# travel the cloud is remeshed (paper Sect. 4). This tutorial works on a curled, chip-like
# particle cloud. It illustrates how to:
#
# * mesh a particle cloud with a **constrained** Delaunay triangulation whose boundary segments are
#   the previous boundary (`pfem_skfem.pfem.remesh.constrained_delaunay`), and why an **alpha
#   shape** adds mass across the gap between chip and workpiece (the purple elements of the paper's
#   Fig. 1);
# * **insert** particles at the integration points of plastically active elements and **remove**
#   particles closer than the critical distance `h_min` (paper Eq. 76);
# * **transfer** integration-point variables by closest-point projection (paper Fig. 2) and nodal
#   fields by the old shape functions;
# * check that the area (mass) is conserved to round-off over many remeshes.
#
# Environment: `PFEM_TUTORIAL_OUT` (directory for the PNGs a script run writes, default `.`),
# `PFEM_TUTORIAL_QUICK=1` (fewer remeshes). Runs in a few seconds. Each figure is drawn in the
# section it belongs to and left open (a notebook shows it under its cell). The numbers it teaches
# are collected in `key_numbers`, which `tests/test_tutorials.py` checks.

# %%
import logging
import os
import sys

import matplotlib

if "ipykernel" not in sys.modules:       # a script run: draw into files, never open windows
    matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy.spatial import Delaunay

from pfem_skfem.pfem import boundary_loops, boundary_nodes, element_areas, polygon_area
from pfem_skfem.pfem.remesh import (RemeshOptions, constrained_delaunay, critical_distance,
                                    mesh_polygon, remesh)

OUT = os.environ.get("PFEM_TUTORIAL_OUT", ".")
QUICK = os.environ.get("PFEM_TUTORIAL_QUICK", "0") == "1"
os.makedirs(OUT, exist_ok=True)
logging.getLogger("pfem_skfem.pfem.remesh").setLevel(logging.WARNING)

# %% [markdown]
# ## 1. A chip-like particle cloud
#
# A rectangular workpiece (1 mm × 0.3 mm) with a chip arm rising from its top and curling back over
# it. The curl's tip hangs one particle spacing above the workpiece: a narrow, open gap. The
# initial particles come from a quality mesh of the outline; the boundary is the set of oriented
# segments of that mesh (domain on the left, counter-clockwise).

# %%
H = 0.02                                   # particle spacing, mm
CENTRE, R_IN, R_OUT = np.array([0.5, 0.45]), 0.12, 0.2
TIP = np.deg2rad(220.0)                    # the curl ends 0.021 mm above the workpiece


def chip_outline(ds=H):
    """Counter-clockwise outline (2, nv) of workpiece + curled chip, mm."""
    tho = np.linspace(0.0, TIP, int(np.ceil(R_OUT * TIP / ds)) + 1)
    thi = np.linspace(TIP, 0.0, int(np.ceil(R_IN * TIP / ds)) + 1)
    outer = CENTRE[:, None] + R_OUT * np.stack([np.cos(tho), np.sin(tho)])
    inner = CENTRE[:, None] + R_IN * np.stack([np.cos(thi), np.sin(thi)])
    return np.hstack([[[0, 1, 1, 0.7], [0, 0, 0.3, 0.3]], outer, inner, [[0.62, 0], [0.3, 0.3]]])


points, tri, segments = mesh_polygon(chip_outline(), max_area=0.5 * H ** 2)
rng = np.random.default_rng(0)
interior = ~boundary_nodes(segments, points.shape[1])
points[:, interior] += 0.15 * H * rng.uniform(-1, 1, (2, interior.sum()))   # "deformed" cloud
true_area = polygon_area(points, segments)
print(f"{points.shape[1]} particles, {segments.shape[1]} boundary segments, "
      f"{len(boundary_loops(segments))} loop, enclosed area {true_area:.6f} mm²")

# %% [markdown]
# ## 2. Constrained Delaunay vs alpha shape
#
# The constrained Delaunay triangulation uses the carried segments as constraints; Triangle
# (`-pYY`, no Steiner points) eats every triangle outside them, so concavities and the gap stay
# empty. The classic PFEM instead recovers the domain from the bare cloud with an alpha shape:
# Delaunay-triangulate the points and keep the triangles whose circumradius is below
# α·h. That is a dozen lines:

# %%
def alpha_shape(x, alpha):
    """Triangles (3, m) of the Delaunay triangulation of x (2, n) with circumradius < alpha."""
    t = Delaunay(x.T).simplices.T
    a, b, c = (np.hypot(*(x[:, t[i]] - x[:, t[j]])) for i, j in ((1, 2), (2, 0), (0, 1)))
    area = np.abs(element_areas(x, t))
    with np.errstate(divide="ignore"):
        radius = a * b * c / (4.0 * area)
    return t[:, radius < alpha]


cdt = constrained_delaunay(points, segments)
alpha = alpha_shape(points, 1.4 * H)
cdt_area = element_areas(points, cdt).sum()
alpha_area = np.abs(element_areas(points, alpha)).sum()
print(f"constrained Delaunay: {cdt.shape[1]} elements, area {cdt_area:.6f} mm² "
      f"(rel. to enclosed {cdt_area / true_area - 1:+.1e})")
print(f"alpha shape (α = 1.4 h): {alpha.shape[1]} elements, area {alpha_area:.6f} mm² "
      f"(added {alpha_area - true_area:+.2e} mm² = {100 * (alpha_area / true_area - 1):+.2f} %)")

# %% [markdown]
# The alpha shape glues the chip to the workpiece (and fills corners of the curl's eye): added
# mass, and a chip that suddenly carries bending moments through a bridge that does not exist.
# The triangles it adds are those whose centroid lies outside the carried boundary:

# %%
def outside_boundary(x, t, segs):
    """Mask of triangles t whose centroid lies outside the polygon of the oriented segments."""
    from matplotlib.path import Path
    loops = boundary_loops(segs)
    c = x[:, t].mean(axis=1).T
    inside = np.zeros(c.shape[0], dtype=bool)
    for loop in loops:   # one outer loop here; holes would toggle
        inside ^= Path(x[:, loop].T).contains_points(c)
    return ~inside


added = outside_boundary(points, alpha, segments)
print(f"alpha-shape elements outside the boundary: {added.sum()}, "
      f"area {np.abs(element_areas(points, alpha[:, added])).sum():.2e} mm²")


def plot_cdt_vs_alpha(path):
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, t, title in ((axs[0], cdt, "constrained Delaunay (carried boundary)"),
                         (axs[1], alpha, "alpha shape, α = 1.4 h: purple = added mass")):
        ax.triplot(points[0], points[1], t.T, lw=0.3, color="0.4")
        ax.set_title(title)
        ax.set_aspect("equal")
    axs[1].tripcolor(points[0], points[1], alpha[:, added].T,
                     facecolors=np.ones(added.sum()), cmap="Purples", vmin=0, vmax=1.2)
    for loop in boundary_loops(segments):
        xy = points[:, np.append(loop, loop[0])]
        for ax in axs:
            ax.plot(xy[0], xy[1], "k-", lw=1)
    for ax in axs:
        ax.set_xlim(0.2, 0.8)
        ax.set_ylim(0.15, 0.7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return fig


if __name__ == "__main__":
    plot_cdt_vs_alpha(os.path.join(OUT, "05_cdt_vs_alpha.png"))


# %% [markdown]
# ## 3. Insertion and removal
#
# The plastic power of a cutting simulation concentrates in the primary shear zone at the chip
# root. Here a made-up indicator peaks there; elements above `refine_tol` get a particle at their
# centroid (if it is at least `h_min` from their vertices), then particles closer than `h_min` are
# removed: inserted first, then interior, then boundary particles on straight stretches only. The
# paper's `h_min` for d = 0.1 mm, R = 0.025 mm:

# %%
print(f"critical_distance(0.1, 0.025) = {critical_distance(0.1, 0.025):.5f} mm "
      "(the paper's runs use 0.004 mm)")
c_old = points[:, cdt].mean(axis=1)
power = np.exp(-((c_old[0] - 0.66) ** 2 + (c_old[1] - 0.32) ** 2) / 0.06 ** 2)   # indicator
h_min = 0.45 * H                                   # scaled to this coarse demo cloud
eps_p = np.where(c_old[0] - c_old[1] > 0.3, 1.0, 0.2)   # a sharp plastic-strain front
T = 293.0 + 400.0 * points[0]                      # a linear temperature field, K
res = remesh(points, segments, {"eps_p": eps_p}, {"T": T}, cdt,
             RemeshOptions(h_min=h_min, refine_tol=0.5), plastic_power=power)
rec = res.record
print(f"inserted {rec.n_inserted}, removed {rec.n_removed_interior} interior and "
      f"{rec.n_removed_boundary} boundary particles; {rec.n_nodes_before} -> {rec.n_nodes} nodes; "
      f"area {rec.area_before:.9f} -> {rec.area_after:.9f} mm² (rel. {rec.rel_area_change:+.1e}); "
      f"{1e3 * rec.wall_time:.1f} ms")

# %% [markdown]
# ## 4. Closest-point transfer
#
# Each new integration point copies the values of the nearest old one (paper Fig. 2): no
# averaging, so a sharp front is moved by at most an element but never smeared, and the set of
# values after the transfer is a subset of the set before. Inserted particles get the old P1
# interpolant of nodal fields, which reproduces the linear temperature exactly.

# %%
new_vals = np.unique(res.element_fields["eps_p"]).tolist()
print(f"eps_p values before {np.unique(eps_p).tolist()}, after {sorted(new_vals)}")
ins = res.node_source < 0
T_exact = 293.0 + 400.0 * res.points[0]
T_transfer_error = float(np.abs(res.nodal_fields['T'][ins] - T_exact[ins]).max())
print(f"max |T - T_linear| at the {ins.sum()} inserted particles: {T_transfer_error:.1e} K")


def plot_insert_remove_transfer(path):
    survivors = res.node_source[res.node_source >= 0]
    removed = np.setdiff1d(np.arange(points.shape[1]), survivors)
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.5))
    axs[0].triplot(res.points[0], res.points[1], res.triangles.T, lw=0.3, color="0.5")
    axs[0].plot(res.points[0, ins], res.points[1, ins], "r.", ms=4, label="inserted")
    axs[0].plot(points[0, removed], points[1, removed], "bx", ms=4, label="removed")
    axs[0].legend(loc="lower left")
    axs[0].set_title("insertion (plastic zone) and removal (h_min)")
    for ax, x, t, f, title in ((axs[1], res.points, res.triangles, res.element_fields["eps_p"],
                                "eps_p after closest-point transfer"),):
        ax.tripcolor(x[0], x[1], t.T, facecolors=f, cmap="viridis", edgecolors="none")
        ax.set_title(title)
    for ax in axs:
        ax.set_aspect("equal")
        ax.set_xlim(0.3, 0.9)
        ax.set_ylim(0.1, 0.7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return fig


if __name__ == "__main__":
    plot_insert_remove_transfer(os.path.join(OUT, "05_insert_remove_transfer.png"))


# %% [markdown]
# ## 5. Many remeshes: the area stays put
#
# A PFEM run remeshes ~500 times per mm of cut. Here each cycle jiggles the interior particles (a
# stand-in for a time step), then remeshes with insertion and removal active. The boundary
# particles do not move, so only exactly straight boundary stretches may lose particles, and the
# area must stay at round-off.

# %%
n_cycles = 20 if QUICK else 200
x, t, s = res.points, res.triangles, res.segments
rel_change, n_nodes = [], []
for _ in range(n_cycles):
    inner = ~boundary_nodes(s, x.shape[1])
    x = x.copy()
    x[:, inner] += 0.03 * H * rng.uniform(-1, 1, (2, inner.sum()))
    r = remesh(x, s, {}, {}, t, RemeshOptions(h_min=h_min, refine_tol=0.98),
               plastic_power=rng.random(t.shape[1]), build_mesh=False)
    x, t, s = r.points, r.triangles, r.segments
    rel_change.append(element_areas(x, t).sum() / true_area - 1.0)
    n_nodes.append(x.shape[1])
print(f"after {n_cycles} remeshes: {n_nodes[-1]} particles, "
      f"max |relative area change| {np.max(np.abs(rel_change)):.1e}")


def plot_area_history(path):
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.plot(np.abs(rel_change) + 1e-17, ".-")
    ax.set_yscale("log")
    ax.set_xlabel("remesh")
    ax.set_ylabel("|A / A_0 - 1|")
    ax.set_title("area drift over repeated remeshing")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return fig


if __name__ == "__main__":
    plot_area_history(os.path.join(OUT, "05_area_history.png"))


# the numbers this tutorial is about (tests/test_tutorials.py checks them)
key_numbers = {
    "area_enclosed": float(true_area),                 # mm², polygon of the carried boundary
    "area_cdt_rel": float(cdt_area / true_area - 1),   # round-off: CDT fills exactly the polygon
    "area_alpha_added": float(alpha_area - true_area),  # mm², > 0: the bridged gap
    "alpha_elements_outside": int(added.sum()),
    "n_inserted": int(rec.n_inserted),
    "remesh_rel_area_change": float(rec.rel_area_change),
    "eps_p_before": sorted(np.unique(eps_p).tolist()),
    "eps_p_after": sorted(new_vals),                   # a subset: closest-point transfer
    "T_transfer_error": T_transfer_error,              # K, P1 interpolation of a linear field
    "n_cycles": n_cycles,
    "cycles_max_rel_area_change": float(np.max(np.abs(rel_change))),
}

# %% [markdown]
# ## Exercises
#
# 1. Vary α in `alpha_shape` from 1.1 h to 3 h: plot the added area against α. Is there a value
#    that neither bridges the gap nor opens holes in the bulk? What if the particle spacing is
#    non-uniform (refined near the tool)?
# 2. Replace the closest-point transfer of `eps_p` by an average of the three nearest old values
#    and repeat Section 5 with `eps_p` carried: measure how the width of the front grows with the
#    number of remeshes (this is the diffusion the paper's Fig. 2 avoids).
# 3. Move the boundary particles too (e.g. a uniform shear of the whole cloud) and run with
#    `keep_boundary=False` and a `boundary_angle_tol_deg` of 1°, then 5°: how does
#    `record.boundary_area_change` accumulate? When is `keep_boundary=True` worth its cost in
#    particle count?
# 4. Push one interior particle across the boundary into the gap before a remesh. What does
#    `record.n_orphans` report, and why is dropping the particle the right thing for a contact
#    algorithm that only looks at boundary particles?
# 5. Time `remesh` as the cloud grows (`benchmarks/bench_remesh.py --nodes N`) and fit the
#    exponent: is it the O(n log n) of Delaunay?
