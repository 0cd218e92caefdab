"""The thermal half of the staggered (isothermal-split) step: forward and backward Euler.

Paper Sect. 2.5 and 3 (Eqs. 48–59, 65–68, 75). The mechanical step runs at θ_n; the heat equation
ρc_p θ̇ = ∇·(k∇θ) + r is then advanced on the configuration x_{n+1}, with the plastic heat
r = η_p σ_JC ė^p / J of that mechanical step (Eq. 4).

Capacity is lumped in both schemes (row-sum of the P1 capacity, Lagrangian: ρ₀c_p dV₀/3 per vertex,
constant between remeshes). For forward Euler the paper asks for it (Eq. 75); for backward Euler
it keeps the discrete maximum principle on the acute meshes of a Delaunay triangulation (no
undershoot below θ₀ at a heated surface), which the consistent capacity does not.

Temperature is evaluated per element at the centroid (mean of the three nodal values), like every
other integration-point quantity of the P1 mechanics; K_plast is therefore assembled with the same
one-point rule so that the Newton matrix is the exact Jacobian of the discrete residual.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from skfem import asm

from ..fem import assembly as fast
from ..fem import forms, kinematics, particle_bases
from ..fem.krylov import solve_on_factors
from ..material import plastic_heat, plastic_power
from .stable_step import thermal_stable_step

__all__ = ["ASSEMBLIES", "ExplicitHeat", "ImplicitHeat", "check_assembly", "staggered_heat_step",
           "thermal_stable_step"]

#: how the integrators evaluate their operators: the compiled kernels (default) or the scikit-fem
#: forms that define them (slow; for teaching and for checking the kernels)
ASSEMBLIES = ("kernels", "forms")

#: GMRES of the heat step's first Newton iteration on the factors of an earlier step: the
#: relative residual it stops at (far below the Newton test's 1e-4, so that the iteration count
#: of the heat Newton is the direct solve's) and the iterations before a fresh factorization
KRYLOV_RTOL = 1e-8
KRYLOV_MAXITER = 8


def check_assembly(assembly: str) -> str:
    """Return ``assembly`` if it is one of :data:`ASSEMBLIES`, else raise :class:`ValueError`."""
    if assembly not in ASSEMBLIES:
        raise ValueError(f"assembly must be 'kernels' or 'forms', got {assembly!r}")
    return assembly


def _lumped_capacity(problem, state, dV0: np.ndarray, assembly: str):
    """Lagrangian lumped capacity ρ₀c_p dV₀/3 per vertex (N·mm/K per mm), and the form bases on
    ``state.x`` for ``assembly="forms"`` (else None)."""
    rho_cp, t, nn = problem.material.rho_cp, problem.triangles, state.x.shape[0]
    if assembly == "kernels":
        return kinematics.lumped_mass(dV0, t, rho_cp, nn), None
    bases = particle_bases(state.x, t)
    areas = kinematics.element_gradients(state.x, t)[1]
    return forms.lumped_heat_capacity(bases, rho_cp * dV0 / areas), bases


class ExplicitHeat:
    """Forward Euler with lumped capacity (Eq. 75) on one mesh.

    ``assembly="kernels"``: :meth:`step` with the compiled load and conduction loops;
    ``"forms"``: :meth:`step_forms`, the same update with the scikit-fem forms on the bases of the
    positions this object is built on and the deformation gradient F to x_{n+1}.
    """

    def __init__(self, problem, state, dV0: np.ndarray, assembly: str = "kernels"):
        self.problem = problem
        self.t = problem.triangles
        self.nnodes = state.x.shape[0]
        self.assembly = check_assembly(assembly)
        self.capacity, self.bases = _lumped_capacity(problem, state, dV0, assembly)
        self.fixed, self.fixed_values = problem.thermal_dirichlet_nodes()
        self.stable_step = thermal_stable_step(problem, state.x, dV0)

    def _substeps(self, dt: float) -> tuple[int, float]:
        n_sub = 1 if dt <= self.stable_step else int(np.ceil(dt / (0.9 * self.stable_step)))
        return n_sub, dt / n_sub

    def step(self, T: np.ndarray, grads: np.ndarray, areas: np.ndarray, heat_source: np.ndarray,
             dt: float) -> np.ndarray:
        """θ_{n+1} = θ_n + h M_L⁻¹ (∫ N r dv − K_θ θ_n); ``grads``/``areas`` on x_{n+1}.

        A step above the forward-Euler limit of the mesh (a near-degenerate element has a tiny
        diffusion time ℓ²/α) is sub-cycled: ⌈dt/(0.9 h_θ)⌉ heat steps with the same plastic heat,
        so the mechanical step is never limited by conduction.
        """
        n_sub, h = self._substeps(dt)
        source = kinematics.nodal_scalar_load(areas, self.t, heat_source, self.nnodes)
        k = self.problem.material.conductivity
        T_new = T
        for _ in range(n_sub):
            load = source - kinematics.conduction_product(grads, areas, self.t, k, T_new)
            T_new = T_new + h * load / self.capacity
            T_new[self.fixed] = self.fixed_values
        return T_new

    def step_forms(self, T: np.ndarray, F: np.ndarray, heat_source: np.ndarray, dt: float) -> np.ndarray:
        """:meth:`step` with the forms (``assembly="forms"``); ``F`` (nelem, 2, 2) maps the positions
        this object was built on to x_{n+1}."""
        n_sub, h = self._substeps(dt)
        source = forms.heat_source(self.bases, heat_source, F)
        K = forms.conductivity(self.bases, self.problem.material.conductivity, F)
        T_new = T
        for _ in range(n_sub):
            load = source - K @ T_new
            T_new = T_new + h * load / self.capacity
            T_new[self.fixed] = self.fixed_values
        return T_new


class ImplicitHeat:
    """Backward Euler with Newton (Eqs. 53, 65–68) on one mesh.

    Parameters
    ----------
    tol
        TOL_θ of Eqs. 67–68 (paper 1e-4).
    max_iterations
        Newton iterations before :class:`RuntimeError` (the implicit driver cuts the step).
    assembly
        ``"kernels"`` (default): K_θθ − K_plast filled by :func:`pfem_skfem.fem.assembly.fill_thermal`
        into a pattern fixed per mesh, loads by the kernels of :mod:`pfem_skfem.fem.kinematics`;
        ``"forms"``: capacity, conductivity, heat source and K_plast from the scikit-fem forms
        (bases on x_{n+1} at every step; the definition).
    solver
        Linear solver of :class:`pfem_skfem.fem.assembly.PatternSolver` (kernels path; the forms
        path keeps ``spsolve``): ``"auto"`` (PARDISO where available, else SuperLU), ``"pardiso"``,
        ``"splu"``, ``"spsolve"``.
    """

    def __init__(self, problem, state, dV0: np.ndarray, tol: float = 1e-4, max_iterations: int = 20,
                 assembly: str = "kernels", solver: str = "auto"):
        self.problem = problem
        self.t = problem.triangles
        self.nnodes = state.x.shape[0]
        self.assembly = check_assembly(assembly)
        self.capacity, _ = _lumped_capacity(problem, state, dV0, assembly)
        self.fixed, self.fixed_values = problem.thermal_dirichlet_nodes()
        self.free = np.setdiff1d(np.arange(self.nnodes), self.fixed)
        self.tol = tol
        self.max_iterations = max_iterations
        # the scalar heat matrix (one DOF per node) is small: PARDISO's per-call overhead makes it
        # slower than SuperLU there (heat phase 4.2 → 15 ms per step on the 5.3k-particle cut),
        # so "auto" and "pardiso" (the u–p system's choice) mean SuperLU for the heat step
        self.solver = solver = "splu" if solver in ("auto", "pardiso") else solver
        if assembly == "kernels":
            pattern = fast.FixedPattern(self.t, self.free, self.nnodes)
            if solver == "splu":
                pattern = fast.FixedPattern(self.t, self.free[fast.fill_reducing_order(pattern)],
                                            self.nnodes)
            self.pattern = pattern
            self._capacity_data = pattern.scatter_matrix(sp.diags(self.capacity))
            # PARDISO analyses this pattern once; the iterations only refactorize
            self._linear = fast.PatternSolver(pattern, solver)
        self.factorizations = 0        # heat matrices factorized so far
        self.krylov_iterations = 0     # GMRES iterations on kept factors so far
        self._forms_lu = None          # the forms path's last factorization

    def solve(self, T_n: np.ndarray, x_new: np.ndarray, dt: float, heat_source_of) -> tuple[np.ndarray, int]:
        """Return (θ_{n+1}, Newton iterations).

        ``heat_source_of(T_elem) -> (r, dr/dθ)`` gives the plastic heat (MPa/s) and its temperature
        derivative (MPa/(s·K)) per element for centroid temperatures ``T_elem`` (the mechanical
        increment of the step held fixed).
        """
        if self.assembly == "kernels":
            return self._solve_kernels(T_n, x_new, dt, heat_source_of)
        mat = self.problem.material
        bases = particle_bases(x_new, self.t)
        K = forms.conductivity(bases, mat.conductivity)
        C = sp.diags(self.capacity / dt)
        T = T_n.copy()
        T[self.fixed] = self.fixed_values
        free = self.free
        for it in range(1, self.max_iterations + 1):
            r, drdT = heat_source_of(T[self.t].mean(axis=1))
            f = forms.heat_source(bases, r)
            KT = K @ T
            inertia = self.capacity * (T - T_n) / dt
            R = inertia + KT - f
            # K_plast with the centroid rule = exact Jacobian of f for centroid-evaluated r(θ)
            Kp = asm(forms.plastic_heat_tangent_form, bases.s1,
                     **forms.form_kwargs(bases.s1, None, drdtheta=drdT))
            # as the kernels path: iterations 2-3 solve with the first iteration's factorization,
            # the first by GMRES on the factors of the last step where they exist
            dT = None
            if not 2 <= it <= 3:
                A = (C + K - Kp).tocsr()[free][:, free].tocsc()
                if it == 1 and self._forms_lu is not None and self._forms_lu.shape == A.shape:
                    dT, kk = solve_on_factors(A, -R[free], self._forms_lu.solve, KRYLOV_RTOL, KRYLOV_MAXITER)
                    self.krylov_iterations += kk
                if dT is None:
                    self.factorizations += 1
                    self._forms_lu = spla.splu(A)
            if dT is None:
                dT = self._forms_lu.solve(-R[free])
            T[free] += dT
            # Eqs. 67–68
            r_new, _ = heat_source_of(T[self.t].mean(axis=1))
            R_new = (self.capacity * (T - T_n) / dt + K @ T - forms.heat_source(bases, r_new))[free]
            if self._converged(dT, T, T_n, R_new, (inertia, KT, f), dt):
                return T, it
        raise RuntimeError(f"thermal Newton did not converge in {self.max_iterations} iterations "
                           f"(last |ΔT| = {np.linalg.norm(dT):.3e} K)")

    def _converged(self, dT, T, T_n, R_new, terms, dt) -> bool:
        """Eqs. 67–68 on the free nodes: |ΔT| ≤ TOL |θ_n| and |R| ≤ TOL max(|M θ̇|, |K θ|, |f|);
        a correction at the round-off of T, or a residual below 1e-10 of the capacity term of a
        steady state (all terms at round-off), also counts as converged."""
        free = self.free
        inertia, KT, f = terms
        scale_R = max(np.linalg.norm(inertia[free]), np.linalg.norm(KT[free]), np.linalg.norm(f[free]),
                      1e-10 * np.linalg.norm(self.capacity[free] * T_n[free] / dt))
        if np.linalg.norm(dT) <= 64 * np.finfo(float).eps * np.linalg.norm(T):
            return True
        return (np.linalg.norm(dT) <= self.tol * max(np.linalg.norm(T_n), 1e-30)
                and np.linalg.norm(R_new) <= self.tol * scale_R)

    def _solve_kernels(self, T_n, x_new, dt, heat_source_of):
        """:meth:`solve` with the compiled kernels: the same residual, matrix and tests."""
        k = self.problem.material.conductivity
        t, nn, pat = self.t, self.nnodes, self.pattern
        grads, areas = kinematics.element_gradients(x_new, t)
        T = T_n.copy()
        T[self.fixed] = self.fixed_values
        free, order = self.free, pat.order
        cap = self.capacity
        r, drdT = heat_source_of(T[t].mean(axis=1))
        for it in range(1, self.max_iterations + 1):
            f = kinematics.nodal_scalar_load(areas, t, r, nn)
            KT = kinematics.conduction_product(grads, areas, t, k, T)
            inertia = cap * (T - T_n) / dt
            R = inertia + KT - f
            # iterations 2-3 solve with the first one's factorization: the matrix
            # changes only through the weak T-slope of the plastic heat; later ones refactor
            dT = self._linear.solve_again(-R[order]) if 2 <= it <= 3 else None
            if dT is None:
                data = self._capacity_data / dt
                fast.fill_thermal(data, pat.scatter, grads, areas, k, np.ascontiguousarray(drdT, dtype=float))
                A = pat.matrix(data)
                if it == 1:
                    # the matrix of the last step differs by the motion of the nodes and the
                    # plastic heat's slope; GMRES on its factors converges in 1-2 iterations (the
                    # capacity C/Δt dominates: k Δt/(ρc h²) ≈ 0.03 at the tool tip of the paper's
                    # cut), where a factorization costs as much as ~10 of them
                    dT, kk = self._linear.krylov(A, -R[order], KRYLOV_RTOL, KRYLOV_MAXITER)
                    self.krylov_iterations += kk
                if dT is None:
                    self.factorizations += 1
                    dT = self._linear.solve(A, -R[order])
            T[order] += dT
            # Eqs. 67–68
            r, drdT = heat_source_of(T[t].mean(axis=1))
            R_new = (cap * (T - T_n) / dt + kinematics.conduction_product(grads, areas, t, k, T)
                     - kinematics.nodal_scalar_load(areas, t, r, nn))[free]
            if self._converged(dT, T, T_n, R_new, (inertia, KT, f), dt):
                return T, it
        raise RuntimeError(f"thermal Newton did not converge in {self.max_iterations} iterations "
                           f"(last |ΔT| = {np.linalg.norm(dT):.3e} K)")


def staggered_heat_step(heat: ImplicitHeat, material, rm, T_n: np.ndarray, x_new: np.ndarray, dt: float,
                        triangles: np.ndarray) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """The heat step of the isothermal split, after a converged mechanical step (docs/physics.md
    §5): backward Euler on θ with the plastic heat η σ_JC(ēᵖ, ė, θ) ė / J of the step's return
    mapping ``rm`` at the new temperature (:meth:`ImplicitHeat.solve`), then the heat source and
    plastic power σ_JC ė / J of the state at θ_{n+1}.

    Returns (θ_{n+1} (nnodes,) K, heat Newton iterations, heat source (nelem,) MPa/s, plastic power
    (nelem,) MPa/s); raises RuntimeError when the heat Newton does not converge.

    The source and its θ-slope vanish where ė = 0: the law is evaluated at the flowing points only
    (a tenth of the elements in a cut; the same numbers elsewhere)."""
    eta = material.eta_p
    rate, eps, J = rm.eps_p_rate, rm.state.eps_p, rm.state.J
    flowing = np.flatnonzero(rate > 0.0)
    eps_f, rate_f, J_f = eps[flowing], rate[flowing], J[flowing]

    def heat_source_of(T_elem):
        src, slope = np.zeros(rate.shape[0]), np.zeros(rate.shape[0])
        sig, _, _, dsdT = material.flow_stress_derivatives(eps_f, rate_f, T_elem[flowing])
        src[flowing] = plastic_heat(eta, sig, rate_f, J_f)
        slope[flowing] = plastic_heat(eta, dsdT, rate_f, J_f)
        return src, slope

    T_new, iterations = heat.solve(T_n, x_new, dt, heat_source_of)
    T_elem = T_new[triangles].mean(axis=1)
    power = np.zeros(rate.shape[0])
    power[flowing] = plastic_power(material.flow_stress(eps_f, rate_f, T_elem[flowing]), rate_f, J_f)
    return T_new, iterations, heat_source_of(T_elem)[0], power
