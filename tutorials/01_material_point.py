# %% [markdown]
# # Tutorial 01 — one material point of AISI 4340
#
# The smallest piece of the cutting simulation: a single integration point of the workpiece.
# It illustrates how to:
#
# * build a Johnson–Cook material (`JohnsonCook`, the `AISI_4340` preset of the paper's Tables
#   1–2) and change a parameter with `replace`;
# * evaluate the flow stress σ_JC(ε, ė, T) (paper Eqs. 77–80) at several strain rates and
#   temperatures and plot it;
# * drive the finite-strain J2 return mapping (Simo & Hughes Box 9.1) through a simple-shear
#   history with `drive` and read the Kirchhoff stress, plastic strain and plastic heat source;
# * call `return_mapping` and `spatial_tangent` directly on many points at once.
#
# Units: mm, s, N, MPa, K (docs/physics.md §2). Runs headless in a couple of seconds; run as a
# script (or in a notebook) it draws its figure where it is made, leaves it open (a notebook shows
# it under its cell) and writes it to the directory in `$PFEM_TUTORIAL_OUT` (default: the current
# directory). The numbers it teaches are collected in `key_numbers`, which
# `tests/test_tutorials.py` checks against their closed forms.

# %%
import os
import sys

import matplotlib

if "ipykernel" not in sys.modules:       # a script run: draw into files, never open windows
    matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from pfem_skfem.material import AISI_4340, MaterialState, drive, return_mapping, spatial_tangent

out_dir = os.environ.get("PFEM_TUTORIAL_OUT", ".")
os.makedirs(out_dir, exist_ok=True)
mat = AISI_4340
print(mat)
print(f"mu = {mat.mu:.1f} MPa, kappa = {mat.kappa:.1f} MPa, "
      f"diffusivity = {mat.diffusivity:.2f} mm²/s")

# %% [markdown]
# ## 1. The Johnson–Cook flow stress
#
# σ_JC = (A + B εⁿ)(1 + C ln((ė + ė₀)/ė₀))(1 − θ*ᵐ), θ* = (T − T_room)/(T_melt − T_room) ∈ [0, 1].
# The rate term is the paper's regularized one (Eq. 80): it equals 1 at zero plastic rate, so the
# elastic trial check of the return mapping uses the static curve. Strain rates in cutting reach
# 1e4–1e6 1/s (docs/physics.md §8), temperatures several hundred kelvin above room.

# %%
def plot_flow_stress(path):
    """σ_JC against ε at several rates (T = T_room) and temperatures (ė = 1e4 1/s)."""
    eps = np.linspace(0.0, 2.0, 201)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for rate in [0.0, 1e2, 1e4, 1e6]:
        ax1.plot(eps, mat.flow_stress(eps, rate, mat.T_room), label=f"ė = {rate:g} 1/s")
    for T in [293.0, 600.0, 900.0, 1200.0, 1500.0]:
        ax2.plot(eps, mat.flow_stress(eps, 1e4, T), label=f"T = {T:g} K")
    ax1.set(xlabel="equivalent plastic strain ε", ylabel="σ_JC [MPa]", title="T = T_room")
    ax2.set(xlabel="equivalent plastic strain ε", title="ė = 1e4 1/s")
    ax1.legend()
    ax2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    print("wrote", path)
    return fig


for rate, T in [(0.0, 293.0), (1e5, 293.0), (1e5, 900.0)]:
    print(f"σ_JC(ε=0.5, ė={rate:g}, T={T:g}) = {mat.flow_stress(0.5, rate, T):.1f} MPa")
# the static curve at room temperature is A + B εⁿ: 792 + 510 · 0.5^0.26 = 1217.9 MPa
sigma_static_half = float(mat.flow_stress(0.5, 0.0, mat.T_room))
if __name__ == "__main__":
    plot_flow_stress(os.path.join(out_dir, "01_flow_stress.png"))

# %% [markdown]
# ## 2. Simple shear through the return mapping
#
# `drive` starts from the undeformed state and applies the total deformation gradients
# F_k = [[1, γ_k], [0, 1]] one step at a time (relative gradient f = F_k F_{k−1}⁻¹). A shear
# rate γ̇ = 1e4 1/s (a cutting-like rate) at room temperature: the point yields at
# τ12 ≈ A/√3 ≈ 457 MPa, then hardens (B εⁿ) and gains rate strength (C ln …).

# %%
gamma_rate, gamma_max, nsteps = 1e4, 1.0, 200
gamma = np.linspace(0.0, gamma_max, nsteps + 1)[1:]
F = np.tile(np.eye(2), (nsteps, 1, 1))
F[:, 0, 1] = gamma
dt = (gamma_max / nsteps) / gamma_rate
hist = drive(F, dt, mat.T_room, mat)
print(f"first plastic step: γ = {gamma[np.argmax(hist.plastic)]:.4f}")
print(" γ      τ11      τ22      τ33      τ12    [MPa]   ε_p     ė_p [1/s]   r [MPa/s]")
for k in [4, 9, 49, 99, 199]:
    t = hist.kirchhoff[k]
    print(f"{gamma[k]:.3f} {t[0, 0]:8.2f} {t[1, 1]:8.2f} {t[2, 2]:8.2f} {t[0, 1]:8.2f}   "
          f"{hist.eps_p[k]:.4f}  {hist.eps_p_rate[k]:9.3e}  {hist.heat_source[k]:9.3e}")

# %% [markdown]
# Where exactly did it yield? On the elastic branch ‖s‖ = √2 μ γ (1 + O(γ²)), so the onset
# ‖s‖ = √(2/3) A — von Mises stress equal to A — lies at γ_y = A/(√3 μ) ≈ 0.0059. The steps are
# 0.005 wide; extrapolating the last elastic step along its own line to ‖s‖ = √(2/3) A locates
# it to O(γ²) ≈ 4e-5.

# %%
k_el = np.flatnonzero(~hist.plastic)[-1]          # last elastic step
gamma_yield = gamma[k_el] * np.sqrt(2 / 3) * mat.A / np.linalg.norm(hist.kirchhoff[k_el])
gamma_yield_closed = mat.A / (np.sqrt(3) * mat.mu)
print(f"yield onset γ_y = {gamma_yield:.6f}, closed form A/(√3 μ) = {gamma_yield_closed:.6f}")

# %% [markdown]
# On the yield surface the deviatoric Kirchhoff stress has norm √(2/3) σ_JC(ε, ė, T) (J = 1 in
# simple shear, so τ = s). The plastic rate is ė^p ≈ γ̇/√3 ≈ 5.8e3 1/s. The heat source
# r = η_p σ_JC ė^p / J feeds the thermal step: with σ_JC ≈ 1.4 GPa it is ≈ 7e6 MPa/s
# (= mW/mm³), i.e. with ρc_p = 4.02 N/(mm²K) an adiabatic heating rate of ≈ 1.8e6 K/s —
# over the 1e-4 s of this history that would be ~180 K, which is why cutting is thermo-mechanical.

# %%
k = nsteps - 1
norm_s = np.linalg.norm(hist.kirchhoff[k])
print(f"‖s‖ = {norm_s:.4f} MPa,  √(2/3) σ_JC = {np.sqrt(2 / 3) * hist.flow_stress[k]:.4f} MPa")
print(f"adiabatic heating rate r/(ρc_p) = {hist.heat_source[k] / mat.rho_cp:.3e} K/s")

# the numbers this tutorial is about (tests/test_tutorials.py checks them)
key_numbers = {
    "sigma_static_eps_0.5": sigma_static_half,         # MPa, = A + B 0.5ⁿ
    "gamma_yield": float(gamma_yield),                 # -, = A/(√3 μ)
    "norm_s_final": float(norm_s),                     # MPa, = √(2/3) σ_JC on the yield surface
    "flow_stress_final": float(hist.flow_stress[k]),   # MPa
    "eps_p_rate_final": float(hist.eps_p_rate[k]),     # 1/s, ≈ γ̇/√3
    "gamma_rate": gamma_rate,                          # 1/s
}

# %% [markdown]
# ## 3. Many points at once, and the tangent
#
# In the solvers `return_mapping` runs on every element of the mesh in one vectorized call and
# `spatial_tangent` returns the Cauchy-based moduli (n, 3, 3) in Voigt [xx, yy, xy] for the
# implicit stiffness. The mixed formulation replaces the volumetric part by the nodal pressure.

# %%
rng = np.random.default_rng(0)
n = 5
f = np.eye(2) + 0.01 * rng.standard_normal((n, 2, 2))
res = return_mapping(f, MaterialState.initial(n), 293.0, 1e-6, mat)
print("plastic:", res.plastic)
print("Cauchy σ [xx, yy, xy, zz] of point 0:", np.round(res.cauchy[0], 2))
c = spatial_tangent(res, mat)
print("irreducible moduli of point 0 [GPa]:\n", np.round(c[0] / 1e3, 2))
c_mix = spatial_tangent(res, mat, "mixed", pressure=res.cauchy[:, :2].mean(axis=1))
print("mixed moduli of point 0 [GPa]:\n", np.round(c_mix[0] / 1e3, 2))

# %% [markdown]
# ## Exercises
#
# 1. Plane-strain compression: drive F = diag(λ, 1/λ) with `mat.replace(B=0, C=0)` and check that
#    τxx − τyy saturates near −2A/√3. Why is it not exactly that? (Hint: look at τzz and at
#    det b̄ᵉ of `hist.state.be_bar`.)
# 2. Repeat the simple shear at γ̇ = 1, 1e2, 1e6 1/s. How much does the rate term add at the
#    strain rates of the paper (5e4–7e5 1/s)?
# 3. Make the shear adiabatic: update T after every step with ΔT = r Δt / (ρc_p) (call
#    `return_mapping` in your own loop). At which strain does thermal softening beat hardening?
# 4. Switch rate dependence off (`rate_dependent=False` or `mat.rate_independent()`) and compare
#    the stress–strain curve with exercise 2.
# 5. Check the tangent yourself: perturb f ← (I + εh) f and compare the finite-difference rate of
#    τ with J c : sym(h) + hτ + τhᵀ (tests/test_material.py does exactly this).
