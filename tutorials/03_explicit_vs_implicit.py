# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Explicit or implicit? Time steps, cost and accuracy
#
# The toolkit has two time integrators for the same discrete equations (paper Sect. 3):
# the **explicit** central-difference scheme with lumped mass
# (`pfem_skfem.integrators.explicit`), cheap per step but only conditionally stable, and the
# **implicit** trapezoidal rule with a monolithic u–p Newton (`pfem_skfem.integrators.implicit`),
# unconditionally stable for linear problems but with a sparse factorization per Newton iteration.
#
# It illustrates how to:
#
# * run the same problem — a plane-strain block compressed at a prescribed velocity — with both
#   schemes, as generators that yield one state per step;
# * compute the explicit stable step with `explicit.stable_time_step`, and compare the paper's rule
#   (Eq. 69, C·l/√(E/ρ) with the shortest particle distance l) with the element eigenvalue bound;
# * measure cost per step and total cost of the implicit scheme as its step grows, against the
#   accuracy of the reaction force (the explicit run is the reference);
# * check the period errors of both schemes on a one-degree-of-freedom oscillator against the
#   closed forms ωh / (2 asin(ωh/2)) (central difference) and ωh / (2 atan(ωh/2)) (trapezoidal).
#
# Settings: `PFEM_TUTORIAL_QUICK=1` uses a coarser mesh, a shorter run and fewer step sizes. Each
# figure is drawn in the section it belongs to and left open (a notebook shows it under its cell);
# run as a script, it also writes its figures to the folder named by `PFEM_TUTORIAL_OUT` (default:
# the current directory). The numbers it teaches are collected in `key_numbers`, which
# `tests/test_tutorials.py` checks against their closed forms.

# %%
import os
import pathlib
import sys
import time

import matplotlib

if "ipykernel" not in sys.modules:       # a script run: draw into files, never open windows
    matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter  # noqa: E402
import numpy as np  # noqa: E402

from pfem_skfem.integrators import explicit, implicit
from pfem_skfem.pfem import clouds as meshes  # noqa: E402
from pfem_skfem.integrators import reaction  # noqa: E402
from pfem_skfem.fem import element_gradients  # noqa: E402
from pfem_skfem.material import AISI_4340  # noqa: E402
from pfem_skfem.fem import Dirichlet, Problem, State  # noqa: E402

QUICK = os.environ.get("PFEM_TUTORIAL_QUICK", "0") == "1"
OUT = pathlib.Path(os.environ.get("PFEM_TUTORIAL_OUT", "."))
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The problem
#
# A 1 mm × 1 mm block of AISI 4340 (Johnson–Cook, rate dependent, isothermal here), mixed u–p
# formulation, on rollers at the bottom and on the left; the top moves down at V = 1 m/s after a
# smooth 2 µs ramp (a sudden start would send a stress wave that dominates everything). At 1 m/s
# the nominal strain rate is 1000/s; by t = 20 µs the block has yielded.

# %%
NX = 4 if QUICK else 6
T_END = 1.2e-5 if QUICK else 3e-5
V, RAMP = 1000.0, 2e-6  # mm/s, s


def v_top(t):
    s = np.clip(t / RAMP, 0.0, 1.0)
    return -V * s * s * (3 - 2 * s)


points, tri = meshes.rectangle(1.0, 1.0, NX, NX, diagonal="crossed")
bottom, top, left = (meshes.edge_nodes(points, s) for s in ("bottom", "top", "left"))
prob = Problem(tri, AISI_4340, formulation="mixed", thermal=False, rate_dependent=True,
               dirichlet=(Dirichlet(bottom, 1, 0.0), Dirichlet(left, 0, 0.0),
                          Dirichlet(top, 1, v_top)))
s0 = State.initial(points, tri.shape[0], 293.0)
print(f"{points.shape[0]} nodes, {tri.shape[0]} triangles, t_end = {T_END:.1e} s")

# %% [markdown]
# ## The explicit stable step
#
# Eq. 69 of the paper takes h = C·l/√(E/ρ) with C = 0.8. The fastest wave of a plane-strain solid
# is the dilatational one, √((λ + 2μ)/ρ) = 1.16 √(E/ρ) for ν = 0.3, and the highest frequency of a
# P1 element with lumped mass depends on its shape, not just on its shortest edge: the element
# bound C·2/max ω_e is the safe one. `stable_time_step` returns both and, by default, uses the
# smaller.

# %%
est = explicit.stable_time_step(prob, points)
print(f"shortest particle distance l = {est.min_distance:.4f} mm")
print(f"paper (Eq. 69)  h = {est.paper:.3e} s")
print(f"element bound   h = {est.element:.3e} s   ({est.element / est.paper:.2f} of Eq. 69)")
print(f"used            h = {est.used:.3e} s")

# %% [markdown]
# ## Explicit reference run
#
# The support reaction at the top edge (`energy.reaction`, the internal force at the prescribed
# DOFs) is the quantity we compare.

# %%
n_exp = int(np.ceil(T_END / est.used))
t0 = time.perf_counter()
rec = [(0.0, 0.0)]
for s in explicit.evolve(prob, s0, T_END / n_exp, n_exp):
    rec.append((s.t, reaction(prob, s)[top, 1].sum()))
wall_exp = time.perf_counter() - t0
rec_exp = np.array(rec)
print(f"explicit: {n_exp} steps in {wall_exp:.2f} s ({1e3 * wall_exp / n_exp:.3f} ms/step), "
      f"final force {rec_exp[-1, 1]:.1f} N")

# %% [markdown]
# Is the final force right? On rollers at the bottom and the left, with the right edge free, the
# block deforms homogeneously in plane-strain compression; once it flows, the von Mises condition
# with σ_zz = (σ_xx + σ_yy)/2 gives |σ_yy| = (2/√3) σ_JC(ēᵖ, ė^p, T), times the current width.

# %%
s_end = s
width_end = s_end.x[:, 0].max() - s_end.x[:, 0].min()
flow_end = AISI_4340.flow_stress(s_end.material.eps_p.mean(), s_end.eps_p_rate.mean(), 293.0)
force_plastic = -2.0 / np.sqrt(3.0) * flow_end * width_end
print(f"plane-strain flow estimate (2/√3) σ_JC · width = {force_plastic:.1f} N "
      f"(ēᵖ = {s_end.material.eps_p.mean():.4f}, ė^p = {s_end.eps_p_rate.mean():.0f} 1/s)")

# %% [markdown]
# ## Implicit runs with growing steps
#
# The trapezoidal rule has no stability limit, so its step is chosen for accuracy alone. Each
# step costs a few Newton iterations, each a sparse LU of the u–p matrix; fewer, larger steps are
# cheaper until the Newton iteration needs more iterations (or step cuts) and the error of the
# force history grows. The error is measured at a few probe times after the ramp.

# %%
probes = np.linspace(0.3, 1.0, 5) * T_END
f_ref = np.interp(probes, rec_exp[:, 0], rec_exp[:, 1])
step_counts = [10, 20, 40] if QUICK else [12, 25, 50, 100, 200]
rows = []
histories = {}
for n in step_counts:
    t0 = time.perf_counter()
    rec, iters = [(0.0, 0.0)], []
    for s in implicit.evolve(prob, s0, T_END / n, n):
        rec.append((s.t, reaction(prob, s)[top, 1].sum()))
        iters.append(s.newton_iterations)
    wall = time.perf_counter() - t0
    rec = np.array(rec)
    histories[n] = rec
    err = np.max(np.abs(np.interp(probes, rec[:, 0], rec[:, 1]) - f_ref)) / np.max(np.abs(f_ref))
    rows.append((n, T_END / n, T_END / n / est.used, len(iters), np.mean(iters), wall,
                 1e3 * wall / len(iters), err))

print(f"{'steps':>6} {'h [s]':>10} {'h/h_exp':>8} {'accepted':>8} {'Newton/step':>11} "
      f"{'wall [s]':>9} {'ms/step':>8} {'force err':>10}")
for n, h, ratio, acc, it, wall, ms, err in rows:
    print(f"{n:6d} {h:10.2e} {ratio:8.1f} {acc:8d} {it:11.2f} {wall:9.2f} {ms:8.1f} {err:10.2e}")
print(f"explicit reference: {n_exp} steps, {wall_exp:.2f} s")

# %% [markdown]
# Two things to read in the table. The difference first falls roughly like h² (second-order
# schemes), then levels off at a few 1e-4: the explicit run is a reference, not the exact
# solution — it has its own (lumped-mass, central-difference) error, and below that level the two
# schemes just disagree by it. And the cost per implicit step is roughly constant (a few Newton
# iterations, each with one sparse LU), so the total cost is proportional to the number of steps;
# on this tiny mesh an implicit step costs as much as ~30 explicit ones, and the ratio grows with
# the mesh (the sparse LU grows faster than linearly with the number of unknowns).

# %%
def plot_cost_vs_accuracy(path):
    """Force histories of all runs, and the implicit force difference against wall time."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ax1.plot(1e6 * rec_exp[:, 0], rec_exp[:, 1], "k-", lw=2, label=f"explicit ({n_exp} steps)")
    for n, rec in histories.items():
        ax1.plot(1e6 * rec[:, 0], rec[:, 1], "--", label=f"implicit, {n} steps")
    ax1.set_xlabel("t [µs]")
    ax1.set_ylabel("top reaction force [N/mm]")
    ax1.legend(fontsize=8)
    walls = [r[5] for r in rows]
    errs = [r[7] for r in rows]
    ax2.loglog(walls, errs, "o-")
    for r in rows:
        ax2.annotate(f"{r[0]}", (r[5], r[7]), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax2.axvline(wall_exp, color="k", ls=":", label="explicit wall time")
    ax2.set_xlabel("implicit wall time [s]")
    ax2.set_ylabel("max relative force difference")
    # log axes spanning less than a decade label their minor ticks in 10^x notation, and the
    # labels run into each other: tick at 1, 2, 5 × 10^k instead, labelled as plain numbers
    for axis in (ax2.xaxis, ax2.yaxis):
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(NullFormatter())
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return fig


if __name__ == "__main__":
    plot_cost_vs_accuracy(OUT / "03_cost_vs_accuracy.png")

# %% [markdown]
# ## Period error on a single-DOF oscillator
#
# One triangle with two nodes fixed and the third free along y only is a linear oscillator (at
# small amplitude) with ω² = K_yy/m. The explicit scheme lumps the mass (m = ρA/3), the implicit
# one uses the consistent mass (m = ρA/6 on the diagonal). Both schemes are exactly periodic for
# this linear problem; their discrete period T_h relative to the exact T = 2π/ω is
#
# * central difference: T_h/T = ωh / (2 asin(ωh/2)) < 1 (the period shortens; ωh > 2 is unstable);
# * trapezoidal:        T_h/T = ωh / (2 atan(ωh/2)) > 1 (the period lengthens, for every h).
#
# We measure T_h from the upward zero crossings over several periods.

# %%
ELASTIC = AISI_4340.replace(A=1e9, B=0.0, C=0.0)  # a yield stress never reached
osc_points = np.array([[0.0, 0.0], [1.0, 0.0], [0.3, 1.0]])
osc_tri = np.array([[0, 1, 2]])
osc = Problem(osc_tri, ELASTIC, formulation="irreducible", thermal=False, rate_dependent=False,
              dirichlet=(Dirichlet(nodes=[0, 0, 1, 1, 2], components=[0, 1, 0, 1, 0]),))


def omega_of(consistent):
    g, a = element_gradients(osc_points, osc_tri)
    gx, gy = g[0, 2]
    k = a[0] * ((ELASTIC.lame_lambda + 2 * ELASTIC.mu) * gy * gy + ELASTIC.mu * gx * gx)
    m = ELASTIC.density * a[0] * (1 / 6 if consistent else 1 / 3)
    return np.sqrt(k / m)


def measured_period_ratio(scheme, wh, periods):
    omega = omega_of(consistent=(scheme == "implicit"))
    h = wh / omega
    s = State.initial(osc_points, 1, 293.0)
    s.v[2, 1] = 1e-7 * omega  # strain ~1e-7: linear
    n = int(np.ceil(periods * 2 * np.pi / wh))
    if scheme == "explicit":
        # the energy-balance guard measures the true energy, which central difference conserves
        # only up to O((ωh)²) (it conserves a "shadow" energy); near ωh = 2 that exceeds 5 %
        states = explicit.evolve(osc, s, h, n, energy_tolerance=1.0)
    else:
        states = implicit.evolve(osc, s, h, n, options=implicit.NewtonOptions(tol=1e-10))
    t, y = [0.0], [0.0]
    for st in states:
        t.append(st.t)
        y.append(st.x[2, 1] - osc_points[2, 1])
    t, y = np.array(t), np.array(y)
    sg = np.sign(y)
    i = np.flatnonzero((sg[:-1] < 0) & (sg[1:] >= 0))
    tc = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    return np.mean(np.diff(tc)) / (2 * np.pi / omega)


wh_list = [0.3, 0.8, 1.5] if QUICK else [0.1, 0.3, 0.6, 1.0, 1.5, 1.9]
periods = 4 if QUICK else 12
meas = {sc: [measured_period_ratio(sc, wh, periods) for wh in wh_list]
        for sc in ("explicit", "implicit")}
print(f"{'omega h':>8} {'CD exact':>9} {'CD meas':>9} {'TR exact':>9} {'TR meas':>9}")
for k, wh in enumerate(wh_list):
    print(f"{wh:8.2f} {wh / (2 * np.arcsin(wh / 2)):9.5f} {meas['explicit'][k]:9.5f} "
          f"{wh / (2 * np.arctan(wh / 2)):9.5f} {meas['implicit'][k]:9.5f}")

# %%
def plot_period_error(path):
    """Measured period ratios of both schemes on their closed forms."""
    w = np.linspace(1e-3, 1.99, 300)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(w, w / (2 * np.arcsin(w / 2)), "C0-", label="central difference ωh/(2 asin(ωh/2))")
    ax.plot(w, w / (2 * np.arctan(w / 2)), "C1-", label="trapezoidal ωh/(2 atan(ωh/2))")
    ax.plot(wh_list, meas["explicit"], "C0o", label="explicit, measured")
    ax.plot(wh_list, meas["implicit"], "C1s", label="implicit, measured")
    ax.axhline(1.0, color="k", lw=0.5)
    ax.set_xlabel("ωh")
    ax.set_ylabel("T_h / T")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return fig


if __name__ == "__main__":
    plot_period_error(OUT / "03_period_error.png")

# the numbers this tutorial is about (tests/test_tutorials.py checks them)
key_numbers = {
    "h_paper": est.paper,                              # s, Eq. 69: 0.8 l / √(E/ρ)
    "min_distance": est.min_distance,                  # mm
    "force_explicit_end": float(rec_exp[-1, 1]),       # N, top reaction at T_END
    "force_plastic_estimate": float(force_plastic),    # N, (2/√3) σ_JC · width
    "implicit_steps": [r[0] for r in rows],
    "implicit_force_error": [float(r[7]) for r in rows],  # vs the explicit run
    "omega_h": list(wh_list),
    "period_ratio_explicit": [float(v) for v in meas["explicit"]],  # ωh/(2 asin(ωh/2))
    "period_ratio_implicit": [float(v) for v in meas["implicit"]],  # ωh/(2 atan(ωh/2))
}

# %% [markdown]
# ## What to take away
#
# * The explicit step is fixed by the mesh (the shortest element and the dilatational wave
#   speed); halving the smallest element halves it, whatever the physics needs.
# * An implicit step costs hundreds of explicit steps (a Newton loop with a sparse LU each
#   iteration), but it can be tens to hundreds of explicit steps long: which scheme is cheaper
#   depends on how large a step the accuracy of the quantity you care about allows. On the
#   paper's 5,700-node workpiece, `benchmarks/bench_implicit.py` measures the split of an
#   implicit step (return mapping, assembly, solve, line search, heat).
# * Both schemes are second order: for ωh ≪ 1 the period errors are ∓(ωh)²/24. Only the
#   trapezoidal rule stays bounded (and dissipation-free) for ωh ≥ 2, which is why the stiff
#   high-frequency modes of a fine mesh do not limit its step.
#
# ## Exercises
#
# 1. Refine the block (`NX = 12`): how do the explicit stable step, the explicit wall time and the
#    implicit cost per step scale with the number of nodes?
# 2. Run the explicit scheme with `stable_time_step(prob, points, rule="paper")` and then at
#    1.2× the element bound. Which one is really stable? (`tests/test_integrators.py` has a test
#    for the instability detection.)
# 3. Remove the ramp (`RAMP = 1e-12`): the top now starts with a velocity jump. Which scheme's
#    force history oscillates more, and why does the trapezoidal rule not damp the oscillation?
# 4. Change the Newton tolerance (`implicit.NewtonOptions(tol=...)`) for the largest implicit step:
#    how do the iteration count and the force error change?
# 5. Derive the trapezoidal period formula: write the scheme for ẍ + ω²x = 0 as a two-step
#    recurrence, find its eigenvalues e^{±iωₕh}, and show tan(ωₕh/2) = ωh/2.
