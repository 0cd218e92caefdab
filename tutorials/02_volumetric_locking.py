# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Volumetric locking and the P1/P1-PPP mixed element
#
# Metal plasticity is isochoric: once the workpiece yields, the material is nearly
# incompressible. Linear triangles (P1) with displacement unknowns only — the *irreducible*
# formulation — cannot represent an incompressible deformation field on a general mesh: the
# constraint div u ≈ 0 at every element leaves almost no freedom, the mesh "locks", and it comes
# out far too stiff. The paper (Sect. 2.2, 7.5) therefore uses a mixed formulation with a nodal
# P1 pressure, stabilized by the Polynomial Pressure Projection (PPP) of Dohrmann & Bochev.
#
# It illustrates how to:
#
# * assemble the mechanical operators of `pfem_skfem.fem.forms` on a P1 mesh (with `F = I`, the
#   small-strain limit);
# * build the stabilized saddle-point system
#   `[[K_dev, K_up], [K_pu, −(M_p + M_stab)]]` of Eqs. 36–40 linearized at J = 1;
# * see locking in numbers on Cook's membrane, a classic bending-dominated benchmark, and
#   measure how fast each formulation converges;
# * inspect the pressure field that the mixed element gives you for free.
#
# Settings: `PFEM_TUTORIAL_QUICK=1` uses fewer meshes. Each figure is drawn in the section it
# belongs to and left open (a notebook shows it under its cell); run as a script, it also writes
# its figures to the folder named by `PFEM_TUTORIAL_OUT` (default: the current directory). The
# numbers it teaches are collected in `key_numbers`, which `tests/test_tutorials.py` checks.

# %%
import importlib.util
import os
import pathlib
import sys

import matplotlib

if "ipykernel" not in sys.modules:       # a script run: draw into files, never open windows
    matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pfem_skfem.fem import forms  # noqa: E402

QUICK = os.environ.get("PFEM_TUTORIAL_QUICK", "0") == "1"
OUT = pathlib.Path(os.environ.get("PFEM_TUTORIAL_OUT", "."))
OUT.mkdir(parents=True, exist_ok=True)

# The Cook's membrane problem lives in the validation script; load it from its file.
_here = pathlib.Path(__file__).resolve().parent if "__file__" in globals() else pathlib.Path.cwd()
_spec = importlib.util.spec_from_file_location(
    "cook_membrane", _here.parent / "validation" / "analytic" / "cook_membrane.py")
cook = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cook)

# %% [markdown]
# ## The problem
#
# A tapered panel, corners (0, 0), (48, 44), (48, 60), (0, 44), clamped on the left and sheared
# by a unit total vertical force on the right edge. Linear plane strain with λ = 7500 and
# G = 0.375, i.e. ν ≈ 0.49998: the bulk modulus is 20 000 times the shear modulus, as in a
# yielding metal. We look at the vertical displacement of (48, 52); the converged value is
# 16.4326.

# %%
print(f"lambda = {cook.LAMBDA}, G = {cook.SHEAR}, kappa = {cook.KAPPA:.2f}, "
      f"nu = {cook.LAMBDA / (2 * (cook.LAMBDA + cook.SHEAR)):.6f}")
mesh = cook.cook_mesh(8)
print(f"n = 8: {mesh.p.shape[1]} nodes, {mesh.t.shape[1]} triangles")

# %% [markdown]
# ## The operators
#
# Both formulations share the P1 bases (`forms.build_bases`) and the material stiffness form
# `∫ Bᵀ c B dv` (Eq. 89). The irreducible one uses the full isotropic moduli
# `c = λ 1⊗1 + 2G I_sym`; the mixed one only their deviatoric part `2G (I_sym − ⅓ 1⊗1)` and
# carries the volumetric response in the pressure unknown:
#
# * `K_up = ∫ div(w) p dv` (Eq. 37) and `K_pu` (Eq. 38, equal to `K_upᵀ` at J = 1),
# * `M_p = ∫ q p / κ dv` (Eq. 22): the pressure "constitutive law" p = κ div u,
# * `M_stab = (α/G) ∫ (q p − q̃ p̃) dv` (Eq. 40), where `q̃, p̃` are element means. P1/P1 violates
#   the inf-sup condition; this term penalizes the part of the pressure that the element mean
#   does not see, which is exactly where spurious checkerboard modes live. It needs no mesh-size
#   parameter: in scikit-fem it is the same mass form assembled twice, once exactly
#   (`intorder=2`) and once with the centroid rule.

# %%
bases = forms.build_bases(mesh)
Ms = forms.stabilization_matrix(bases, G=cook.SHEAR).toarray()
eig = np.linalg.eigvalsh(Ms)
print(f"M_stab: symmetric, smallest eigenvalue {eig[0]:.1e} (constants are in its kernel), "
      f"{np.sum(eig < 1e-12 * eig[-1])} zero eigenvalue(s)")

# %% [markdown]
# ## Convergence study

# %%
ns = [4, 8, 16, 32] if QUICK else [4, 8, 16, 32, 64, 128]
results = {f: np.array([cook.tip_displacement(n, f) for n in ns]) for f in cook.FORMULATIONS}
print(f"{'n':>5} {'irreducible':>12} {'mixed':>10}   (reference {cook.REFERENCE})")
for k, n in enumerate(ns):
    print(f"{n:>5} {results['irreducible'][k]:>12.4f} {results['mixed'][k]:>10.4f}")

# %% [markdown]
# The irreducible element barely moves: refining the mesh from 4 to 32 elements per side changes
# the tip displacement by a few percent, still ~70 % too stiff. The mixed element converges.
# Observed rate of the mixed error, `log(E[k+1]/E[k]) / log(h[k+1]/h[k])`:

# %%
err = np.abs(results["mixed"] - cook.REFERENCE) / cook.REFERENCE
h = 1.0 / np.array(ns)
rates = np.log(err[1:] / err[:-1]) / np.log(h[1:] / h[:-1])
print("mixed relative errors:", np.array2string(err, precision=4))
print("observed rates       :", np.array2string(rates, precision=2))

# %%
def plot_convergence(path):
    """Tip displacement of both formulations and the mixed element's error against h."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for f, marker in zip(cook.FORMULATIONS, "os"):
        ax1.plot(ns, results[f], marker=marker, label=f)
    ax1.axhline(cook.REFERENCE, color="k", ls="--", lw=0.8, label="reference")
    ax1.set_xscale("log", base=2)
    ax1.set_xlabel("elements per side n")
    ax1.set_ylabel("v(48, 52)")
    ax1.legend()
    ax1.set_title("tip displacement")
    ax2.loglog(h, err, "s-", color="C1", label="mixed P1/P1-PPP")
    ax2.set_xlabel("h = 1/n")
    ax2.set_ylabel("relative error")
    ax2.legend()
    ax2.set_title("convergence of the mixed element")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return fig


if __name__ == "__main__":
    plot_convergence(OUT / "02_volumetric_locking_convergence.png")

# %% [markdown]
# ## The pressure field
#
# The mixed solve returns a nodal pressure (positive in tension). It is smooth: the PPP term
# removed the checkerboard modes that an unstabilized P1/P1 pair would show. For comparison we
# compute the irreducible "pressure" `κ div u`, element by element.

# %%
n_plot = 16
m, u_mixed, p_mixed = cook.solve(n_plot, "mixed")
_, u_irr, _ = cook.solve(n_plot, "irreducible")
b_plot = forms.build_bases(m)
div_irr = np.asarray(b_plot.u1.interpolate(u_irr.ravel()).grad)
p_irr = cook.KAPPA * (div_irr[0, 0] + div_irr[1, 1])[:, 0]
print(f"pressure range mixed [{p_mixed.min():.3f}, {p_mixed.max():.3f}], "
      f"irreducible [{p_irr.min():.3f}, {p_irr.max():.3f}]")


def plot_pressure(path):
    """Nodal pressure of the mixed element beside κ div u of the irreducible one."""
    vmax = np.abs(p_irr).max()  # one symmetric colour scale for both
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    tc = axes[0].tripcolor(m.p[0], m.p[1], m.t.T, p_mixed, shading="gouraud", cmap="coolwarm",
                           vmin=-vmax, vmax=vmax)
    fig.colorbar(tc, ax=axes[0])
    axes[0].set_title("mixed: nodal pressure")
    tc = axes[1].tripcolor(m.p[0], m.p[1], m.t.T, facecolors=p_irr, cmap="coolwarm",
                           vmin=-vmax, vmax=vmax)
    fig.colorbar(tc, ax=axes[1])
    axes[1].set_title("irreducible: κ div u per element")
    for ax in axes:
        ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return fig


if __name__ == "__main__":
    plot_pressure(OUT / "02_volumetric_locking_pressure.png")

# the numbers this tutorial is about (tests/test_tutorials.py checks them)
key_numbers = {
    "ns": list(ns),
    "tip_mixed": results["mixed"].tolist(),            # → 16.4326
    "tip_irreducible": results["irreducible"].tolist(),  # locked: ~30 % of it
    "reference": cook.REFERENCE,
    "mixed_rates": rates.tolist(),                     # observed convergence rates
    "stab_zero_eigenvalues": int(np.sum(eig < 1e-12 * eig[-1])),  # constants only
    "pressure_irreducible_range": float(np.ptp(p_irr)),
    "pressure_mixed_range": float(np.ptp(p_mixed)),
}

# %% [markdown]
# ## Exercises
#
# 1. **Compressibility.** Edit `cook.LAMBDA` to 1.0 (ν ≈ 0.36) and rerun: the irreducible
#    element is then fine. At what ν does it start to lose more than 10 % at n = 16?
# 2. **Stabilization strength.** `forms.stabilization_matrix` takes `alpha`. Solve the mixed
#    problem with α = 0.01, 1 and 100 (copy `cook.solve` and change the call). What happens to
#    the pressure field for small α, and to the tip displacement for large α?
# 3. **No stabilization.** Remove `M_stab` entirely. Does the system stay solvable? Plot the
#    pressure: where do the oscillations appear?
# 4. **Mesh pattern.** `cook.cook_mesh` splits every quad along the same diagonal. Build a
#    crossed or alternating pattern: does the irreducible element still lock?
# 5. **Paper link.** Sect. 7.5 of the paper reports that the irreducible formulation
#    over-predicts the cutting force by ~6 % and produces an oscillating pressure (Fig. 20). Which
#    of the two pictures above is the analogue?
