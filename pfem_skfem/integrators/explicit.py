"""Explicit scheme: central difference with lumped mass, staggered with forward-Euler heat.

Paper Sect. 2.4.3 and 3.2 (Eqs. 44–47, 69–75). One step from t_n to t_{n+1} = t_n + h:

1. predictor (Eq. 70): x_{n+1} = x_n + h v_n + h²/2 a_n; prescribed velocities on Dirichlet DOFs;
2. contact (Sect. 6): the contact hook projects predicted positions that penetrate the tool back
   onto its surface (predictor–corrector; no penalty stiffness, so it does not limit h);
3. relative deformation gradient f = ∂x_{n+1}/∂x_n and return mapping at θ_n (isothermal split);
4. pressure (Eq. 74, mixed only): (M_p + M_stab) p_{n+1} = F_vol(u_{n+1}) — the matrix is constant
   between remeshes (it is integrated over dV₀), so it is factorized once per mesh;
5. acceleration (Eq. 72): a_{n+1} = M_L⁻¹ (f_ext − P_u(u_{n+1}, p_{n+1}));
6. velocity (Eq. 73): v_{n+1} = v_n + h/2 (a_n + a_{n+1});
7. heat (Eq. 75): θ_{n+1} = θ_n + h M_θ,L⁻¹ (f_θ − K_θ θ_n).

Pressure ordering — a deliberate departure from the paper. The paper (and docs/physics.md §5) evaluates
the acceleration with the pressure of the previous step, P_u(u_{n+1}, p_n), and solves Eq. 74
afterwards. That lag makes the scheme unstable at *any* step size: for one mode with deviatoric
and volumetric frequencies ω_d, ω_v the recurrence u_{n+1} − 2u_n + u_{n−1} = −h²(ω_d² u_n + ω_v² u_{n−1})
has characteristic roots whose product is 1 + (ω_v h)² > 1, so the highest volumetric modes grow by
≈ √(1 + (ω_v h)²) per step (an elastic strip at the stable step inverts elements within ~150
steps; ``tests/test_integrators.py::test_lagged_pressure_is_unstable``). Solving Eq. 74 *before*
Eq. 72 costs the same single solve per step and gives ordinary central-difference stability with the
projected bulk stiffness, which is below the irreducible one. The paper's ordering stays available
(``lagged_pressure=True``) for comparison.

Design decision (the paper corrects contact nodes after step 5): we correct the predicted position
*before* the stress update, so the material sees the position the node actually ends the step at
and no strain is lost. The correction a_corr = −g_N n / h² is a force m·a_corr acting at t_n: it is
added to a_n and (retroactively) h/2·a_corr to v_n, which in the central-difference predictor moves
the node by h²·a_corr, exactly onto the tool surface. The contact force of the step is m·a_corr.

Stability (:mod:`.stable_step`): the step is the smaller of Eq. 69 and the global eigenvalue bound
of the mesh. An energy-balance check (Belytschko, Liu & Moran, Sect. 6.2.3) stops a run whose step
was too large before it produces garbage.

Mass scaling (opt-in, ``mass_scaling = f``): the lumped mass M_L is f times the physical one in
Eqs. 72–73, the contact force m·a_corr and the kinetic energy of the energy balance, so the stable
step grows by √f; gravity keeps the physical weight (ρ b, not fρ b), the heat capacity ρc of
Eq. 75 is not scaled. The chip then carries f times its physical inertia (the paper's warning);
:mod:`pfem_skfem.cutting.run.inertia_guard` watches its kinetic energy.

Assembly: ``assembly="kernels"`` (default) runs the step as a few compiled passes
(:mod:`.explicit_kernels`) over arrays allocated once per mesh; ``assembly="forms"`` evaluates every
operator — lumped mass, internal force, F_vol, heat capacity, source and conduction — with the
scikit-fem forms of :mod:`pfem_skfem.fem.forms` on the bases of the mesh's start positions and the
deformation gradient F to x_{n+1} (slow; the definition). The return mapping is the material law
in both. ``tests/test_integrators.py::test_kernels_equal_forms_over_steps`` compares the two.
"""

from __future__ import annotations

from typing import Iterator, Protocol

import numpy as np

from ..fem import Problem, State, forms, kinematics, lumped_mass, particle_bases
from ..fem import NodalPressure
from ..fem import pressure as pressure_ops
from ..material import (SIGMA_IRREDUCIBLE, SIGMA_NONE, MaterialState, ReturnMappingWorkspace,
                        mixed_cauchy, return_mapping)
from . import explicit_kernels as kernels
from . import thermal as thermal_ops
from .base import TimeIntegrator, equal_substeps
from .energy_balance import EnergyBalance
from .failure import NumericalFailure
# the stable step belongs with the scheme for its users (explicit.stable_time_step(...))
from .stable_step import StableStep, stable_time_step

__all__ = ["StableStep", "stable_time_step", "ExplicitContact", "evolve", "ExplicitIntegrator"]


class ExplicitContact(Protocol):
    """What the explicit scheme asks of a contact model (the predictor–corrector of Sect. 6)."""

    def correction(self, x_pred: np.ndarray, dt: float, t_new: float, mass: np.ndarray,
                   start: State) -> np.ndarray:
        """Acceleration correction a_corr (nnodes, 2), mm/s², zero for nodes not in contact.

        ``x_pred`` are the predicted positions at ``t_new``; a node with gap g_N < 0 (penetration)
        gets a_corr = −g_N n / dt² (n the tool's outward normal), which moves it onto the tool
        surface at the tool position of ``t_new``. ``start`` is the state at the beginning of the
        step (its ``contact_force`` and ``v`` carry what friction needs).
        """
        ...


class ExplicitIntegrator(TimeIntegrator):
    """Central-difference stepper on one mesh; everything mesh-dependent is built in ``__init__``.

    Use :func:`evolve` for the generator interface. After a remesh, build a new integrator.
    The step size ``dt`` (s) is the integrator's own (:attr:`step_size`); :meth:`advance` covers
    any interval in equal steps of at most ``dt``, :meth:`step` takes one step of ``dt``.

    Parameters
    ----------
    problem : Problem
        The mesh (triangles), material, formulation, boundary conditions and body force.
    state : State
        The state the integrator starts from (positions in mm, velocities in mm/s, …); its
        positions are the mesh's reference for the lumped mass and the pressure matrix.
    dt : float
        The step, s (> 0): in a run the stable step of the mesh (Eq. 69 or the eigenvalue bound,
        :mod:`.stable_step`).
    contact : ExplicitContact, optional
        The tool's predictor–corrector (``ToolContact``); None: no contact.
    energy_tolerance : float, optional
        Tolerance of the energy balance, relative (0.05 = 5 %): a step above the stable one is
        stopped with :class:`NumericalFailure` before it produces garbage.
    lagged_pressure : bool, optional
        True: the paper's order, the acceleration with the previous step's pressure (unstable at
        any step size, module docstring); False (default): Eq. 74 solved first.
    assembly : {"kernels", "forms"}, optional
        ``"kernels"`` (default): the step as a few compiled passes over preallocated work arrays
        (:mod:`.explicit_kernels`, :mod:`pfem_skfem.material.radial_return_kernel`); ``"forms"``:
        every operator through the scikit-fem forms (module docstring). Both compute the same step
        in the same order, equal to round-off.
    energy_scale_floor : float, optional
        Lower bound (mJ, per mm of thickness) of the energy scale the balance is judged against
        (:meth:`.energy_balance.EnergyBalance.check`).
    mass_scaling : float or ndarray of shape (nelem,), optional
        Factor f ≥ 1 on the lumped inertial mass (module docstring); 1 (default) is the
        unscaled scheme, bit for bit. One factor per element is variable mass scaling
        (:func:`.mass_scaling.target_step_factors`): each element's density f_e ρ enters the
        lumped mass, the weight stays physical per node.

    Raises
    ------
    ValueError
        For ``dt`` ≤ 0, ``mass_scaling`` < 1, an unknown ``assembly`` or a negative
        ``energy_scale_floor``.
    """

    def __init__(self, problem: Problem, state: State, dt: float, *, contact: ExplicitContact | None = None,
                 energy_tolerance: float = 0.05, lagged_pressure: bool = False,
                 assembly: str = "kernels", energy_scale_floor: float = 0.0, mass_scaling: float = 1.0):
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        f = np.asarray(mass_scaling, dtype=float)
        if f.ndim not in (0, 1) or (f.ndim == 1 and f.shape != (problem.nelem,)) or not np.all(f >= 1.0):
            raise ValueError(f"mass_scaling must be >= 1, a number or one per element "
                             f"({problem.nelem}), got {mass_scaling if f.ndim == 0 else f.shape}")
        #: the factor on the inertial density: a number, or one per element (variable mass
        #: scaling, :mod:`.mass_scaling`)
        self.mass_scaling = float(f) if f.ndim == 0 else np.ascontiguousarray(f)
        self.assembly = thermal_ops.check_assembly(assembly)
        self.problem = problem
        self._dt = float(dt)
        self.contact = contact
        self.lagged_pressure = lagged_pressure
        t = problem.triangles
        self.nnodes = state.x.shape[0]
        self.dV0 = problem.reference_volumes(state)
        # the inertial density fρ (f = 1: ρ itself, bit for bit); the heat capacity keeps ρc
        rho = problem.material.density * self.mass_scaling
        # Lagrangian lumped mass: ρ dV₀/3 per vertex (row-sum of the consistent P1 mass)
        if self.assembly == "kernels":
            self.mass = (lumped_mass(self.dV0, t, rho, self.nnodes) if np.ndim(rho) == 0
                         else kinematics.nodal_scalar_load(self.dV0, t, rho, self.nnodes))
        else:
            # bases on the start positions X; every form gets F = ∂x/∂X
            self.bases = particle_bases(state.x, t)
            self._grads_X = kinematics.element_gradients(state.x, t)[0]
            self.mass = forms.lumped_mass(self.bases, rho / state.material.J)[1]
        # body force per unit of the scaled mass, per node: M_L·b_scaled is the physical weight
        # (uniform f: fρ·(b/f) = ρb; per element: b times the node's physical over scaled mass)
        if np.ndim(self.mass_scaling) == 0:
            self._b_scaled = np.ascontiguousarray(np.broadcast_to(problem.body_force / self.mass_scaling,
                                                                  (self.nnodes, 2)))
            #: the lumped mass the scaling added per node, t (the guards of a scaled run read it)
            self.added_mass = (1.0 - 1.0 / self.mass_scaling) * self.mass
        else:
            m_phys = lumped_mass(self.dV0, t, problem.material.density, self.nnodes)
            self._b_scaled = (m_phys / self.mass)[:, None] * problem.body_force[None, :]
            self.added_mass = self.mass - m_phys
        self.free = np.ones(2 * self.nnodes, dtype=bool)
        self.dir_dofs = problem.dirichlet_dofs()
        self.free[self.dir_dofs] = False
        if problem.formulation == "nodal_pressure":
            self.pressure = NodalPressure(problem, state, self.dV0, assembly=assembly)
        elif problem.mixed:
            self.pressure = pressure_ops.PressureProjection(problem, state, self.dV0)
        else:
            self.pressure = None
        self.heat = (thermal_ops.ExplicitHeat(problem, state, self.dV0, assembly=self.assembly)
                     if problem.thermal else None)
        # energy bookkeeping (Belytschko's energy balance), reset per mesh. Kinetic energy counts
        # the free DOFs only: the supports' own motion is imposed, their reaction does the work.
        self._mass_free = np.repeat(self.mass, 2) * self.free
        self._f_int_prev = self._internal_force(state.x, state.stress)
        self._f_ext_prev = self._external_with_reaction(self._f_int_prev, self.mass[:, None] * self._b_scaled)
        self.balance = EnergyBalance(self.kinetic_energy(state.v), state.x.shape, energy_tolerance,
                                     energy_scale_floor)
        if self.assembly == "kernels":
            self._allocate_kernels(problem)

    def _internal_force(self, x: np.ndarray, sigma: np.ndarray, F=None) -> np.ndarray:
        """P_u (nnodes, 2) [N] at positions ``x`` (kernels) or through the form with F (forms)."""
        t = self.problem.triangles
        if self.assembly == "kernels":
            grads, areas = kinematics.element_gradients(x, t)
            return kinematics.internal_force(grads, areas, t, sigma, self.nnodes)
        return forms.internal_force(self.bases, sigma, F).reshape(-1, 2)

    def _allocate_kernels(self, problem: Problem):
        """Work arrays of the kernels path, once per mesh (the step allocates only its output state)."""
        ne, nn = problem.nelem, self.nnodes
        self._rm = ReturnMappingWorkspace(ne, problem.material, rate_dependent=problem.rate_dependent)
        # gradients on x_{n+1} of the last two steps: this step's x_n is the last one's x_{n+1}
        self._grads_bufs = (np.empty((ne, 3, 2)), np.empty((ne, 3, 2)))
        self._grads = self._grads_bufs[0]
        self._grads_of = None              # the positions array self._grads was computed on
        self._no_grads = np.empty((0, 3, 2))
        self._areas = np.empty(ne)
        self._s_dev = np.empty((ne, 4))
        self._vol_share = np.empty(ne)
        self._no_p = np.zeros(ne)          # element pressure argument, unused (σ formed later)
        self._f_vol = np.zeros(nn)
        self._v_half = np.empty((nn, 2))
        self._heat_load = np.empty(nn)
        self._heat_cond = np.empty(nn)
        self._dir_dofs = np.ascontiguousarray(self.dir_dofs, dtype=np.int64)
        self._body_force = np.ascontiguousarray(self._b_scaled, dtype=float)
        # internal / external force of the last two steps (energy balance), swapped every step
        self._f_int_bufs = (np.array(self._f_int_prev), np.empty((nn, 2)))
        self._f_ext_bufs = (np.array(self._f_ext_prev), np.empty((nn, 2)))
        self._f_int_prev, self._f_ext_prev = self._f_int_bufs[0], self._f_ext_bufs[0]
        if self.heat is not None:
            self._heat_fixed = np.ascontiguousarray(self.heat.fixed, dtype=np.int64)
            self._heat_fixed_values = np.ascontiguousarray(self.heat.fixed_values, dtype=float)
        # prescribed velocities: constants filled once, callables evaluated into their slice
        # (the values of Problem.dirichlet_velocity, without its per-call concatenation)
        self._v_dir = np.zeros(self._dir_dofs.shape[0])
        self._v_dir_callables = []
        start = 0
        for d in problem.dirichlet:
            sl = slice(start, start + d.nodes.shape[0])
            if callable(d.velocity):
                self._v_dir_callables.append((sl, d))
            else:
                self._v_dir[sl] = d.velocity_at(0.0)
            start = sl.stop

    def _rate_guess(self, s: State):
        """The start state's plastic rate as the Newton start of the return mapping, if it is one
        per element (7 instead of 11 sweeps a step on the 5.4k-particle cut of
        ``benchmarks/bench_cut.py``)."""
        r = s.eps_p_rate
        if r is None or r.shape != (self.problem.nelem,):
            return None
        return r if r.flags.c_contiguous and r.dtype == np.float64 else np.ascontiguousarray(r, dtype=float)

    def _dirichlet_velocity(self, t: float) -> np.ndarray:
        """Problem.dirichlet_velocity(t) into a reused array (kernels path)."""
        for sl, d in self._v_dir_callables:
            self._v_dir[sl] = d.velocity_at(t)
        return self._v_dir

    @property
    def w_int(self) -> float:
        """Internal work on this mesh so far (mJ)."""
        return self.balance.w_int

    @property
    def w_ext(self) -> float:
        """External work on this mesh so far, supports included, contact excluded (mJ)."""
        return self.balance.w_ext

    def kinetic_energy(self, v: np.ndarray) -> float:
        """½ Σ m v² over the free DOFs (mJ per mm thickness)."""
        vf = v.reshape(-1)
        return 0.5 * float(np.sum(self._mass_free * vf * vf))

    def _external_with_reaction(self, f_int: np.ndarray, f_ext: np.ndarray) -> np.ndarray:
        """External force plus the support reactions (= f_int − f_ext at prescribed DOFs)."""
        total = f_ext.copy()
        tf = total.reshape(-1)
        tf[self.dir_dofs] = f_int.reshape(-1)[self.dir_dofs]
        return total

    #: an unstable step inverts elements on every new mesh: one rescue remesh per interval
    repeat_rescue = False
    #: an explicit step moves particles by ~1e-3 h_min: element quality is judged every 16 steps
    quality_check_every = 16

    @property
    def step_size(self) -> float:
        """The step, s, this integrator was built with (the stable step of its mesh, in a run)."""
        return self._dt

    def advance(self, s: State, h: float) -> list[State]:
        """Cover ``h`` in the fewest equal steps of at most :attr:`step_size`.

        A driver hands the last interval of a cut, shorter than two steps, whole: it is split in
        equal steps in (dt/2, dt] instead of a full step and a sliver. The kinematic contact
        moves a node onto the tool with a_corr = −g/h², a velocity jump g/h: a last step of
        1e-12 s after steps of 1e-9 s turns the residual gap into a kinetic energy 1000× too
        large, and the energy balance stops the cut.

        Parameters
        ----------
        s : State
            The start state, on this integrator's mesh.
        h : float
            Length of the interval, s (> 0).

        Returns
        -------
        list of State
            The state after each step; the last is at ``s.t + h``.

        Raises
        ------
        NumericalFailure
            On NaN, an inverted element or an energy blow-up (the step was above the stable
            one), with the last good state.
        """
        n, hs = equal_substeps(h, self._dt)
        out = []
        for _ in range(n):
            s = self._step(s, hs)
            out.append(s)
        return out

    def step(self, s: State) -> State:
        """One step of :attr:`step_size`; raises :class:`NumericalFailure` on NaN, inversion or
        energy blow-up."""
        return self._step(s, self._dt)

    def _step(self, s: State, h: float) -> State:
        return self._step_kernels(s, h) if self.assembly == "kernels" else self._step_forms(s, h)

    def _step_forms(self, s: State, h: float) -> State:
        """The step with every operator from the scikit-fem forms (module docstring, steps 1–7)."""
        p = self.problem
        t_new = s.t + h
        t = p.triangles
        x_n = s.x
        # 1. predictor (Eq. 70)
        x_new = x_n + h * s.v + 0.5 * h * h * s.a
        v_d = p.dirichlet_velocity(s.t + 0.5 * h)
        xf = x_new.reshape(-1)
        xf[self.dir_dofs] = x_n.reshape(-1)[self.dir_dofs] + h * v_d
        # 2. contact correction of the prediction (Sect. 6); energy balance of state n
        v_half = s.v + 0.5 * h * s.a
        x_new, v_half, contact_force = self._contact(s, x_new, v_half, h, t_new)
        # 3. kinematics and return mapping at θ_n
        f = kinematics.relative_deformation_gradient(kinematics.element_gradients(x_n, t)[0], x_new, t)
        F = kinematics.relative_deformation_gradient(self._grads_X, x_new, t)
        detF = F[:, 0, 0] * F[:, 1, 1] - F[:, 0, 1] * F[:, 1, 0]
        if not np.all(detF > 0.0):
            bad = np.flatnonzero(~(detF > 0.0))
            raise NumericalFailure(f"inverted element(s) {bad[:5].tolist()}", kind="inversion",
                                   step=s.step + 1, time=t_new, last_good=s)
        T_elem = s.T[t].mean(axis=1)
        rm = return_mapping(f, s.material, T_elem, h, p.material, rate_dependent=p.rate_dependent)
        if p.mixed:
            if self.lagged_pressure:
                p_new = s.p
            else:
                # 4. the pressure of u_{n+1} before the acceleration (see the module docstring)
                p_new = self.pressure.solve_load(forms.volumetric_force(self.bases, rm.state.J, F))
            sigma = mixed_cauchy(rm, p_new[t].mean(axis=1))
        else:
            p_new = s.p
            sigma = rm.cauchy
        # 5. acceleration (Eq. 72)
        f_int = self._internal_force(x_new, sigma, F)
        f_ext = self.mass[:, None] * self._b_scaled
        a_new = (f_ext - f_int) / self.mass[:, None]
        af = a_new.reshape(-1)
        af[self.dir_dofs] = 0.0
        # 6. velocity (Eq. 73)
        v_new = v_half + 0.5 * h * a_new
        vf = v_new.reshape(-1)
        vf[self.dir_dofs] = p.dirichlet_velocity(t_new)
        # paper ordering (lagged_pressure=True): Eq. 74 after the acceleration, used next step
        if p.mixed and self.lagged_pressure:
            p_new = self.pressure.solve_load(forms.volumetric_force(self.bases, rm.state.J, F))
        # 7. heat (Eq. 75)
        T_new = self.heat.step_forms(s.T, F, rm.heat_source, h) if self.heat is not None else s.T
        new = State(
            t=t_new, step=s.step + 1, x=x_new, u=s.u + (x_new - x_n), v=v_new, a=a_new, p=p_new,
            T=T_new, material=rm.state, stress=sigma, eps_p_rate=rm.eps_p_rate,
            heat_source=rm.heat_source, contact_force=contact_force, dt=h,
            plastic_power=rm.plastic_power,
        )
        if not (np.all(np.isfinite(new.x)) and np.all(np.isfinite(new.v)) and np.all(np.isfinite(new.p))):
            raise NumericalFailure("non-finite displacement, velocity or pressure", kind="nan", step=new.step,
                                   time=new.t, last_good=s)
        du = x_new - x_n
        f_ext_total = self._external_with_reaction(f_int, f_ext)
        dw_int = 0.5 * float(np.sum(du * (self._f_int_prev + f_int)))
        dw_ext = 0.5 * float(np.sum(du * (self._f_ext_prev + f_ext_total)))
        self._f_int_prev, self._f_ext_prev = f_int, f_ext_total
        self.balance.add_work(dw_int, dw_ext, du, contact_force)
        return new

    def _step_kernels(self, s: State, h: float) -> State:
        """The same step as :meth:`_step_forms`, in compiled passes over preallocated arrays."""
        p, nn = self.problem, self.nnodes
        t_new = s.t + h
        # 1. predictor (Eq. 70) and v_n + h/2 a_n
        x_new, v_half = np.empty((nn, 2)), self._v_half
        kernels.explicit_predictor(s.x, s.v, s.a, h, self._dir_dofs, self._dirichlet_velocity(s.t + 0.5 * h),
                                   x_new, v_half)
        # 2. contact correction of the prediction (Sect. 6); energy balance of state n
        x_new, v_half, contact_force = self._contact(s, x_new, v_half, h, t_new)
        # 3. gradients, f and return mapping at θ_n; F_vol of J_{n+1} (mixed)
        material, sigma, rate, heat, power = self._return_mapping_kernels(s, x_new, h)
        # 4. pressure of u_{n+1} (Eq. 74) before the acceleration, or the lagged one
        p_new = self.pressure.solve_load(self._f_vol) if p.mixed and not self.lagged_pressure else s.p
        # 5.–6. stress, internal force, acceleration (Eq. 72), velocity (Eq. 73)
        f_int = self._f_int_bufs[1] if self._f_int_prev is self._f_int_bufs[0] else self._f_int_bufs[0]
        a_new, v_new = np.empty((nn, 2)), np.empty((nn, 2))
        kernels.explicit_node_pass(
            self._grads, self._areas, p.triangles, self._s_dev, material.J, p_new, p.mixed, self.mass,
            self._body_force, v_half, self._dir_dofs, self._dirichlet_velocity(t_new), h, sigma, f_int,
            a_new, v_new)
        if p.mixed and self.lagged_pressure:
            p_new = self.pressure.solve_load(self._f_vol)
        # 7. heat (Eq. 75)
        T_new = self._heat_kernels(s.T, heat, h)
        # energy balance and NaN checks, u_{n+1}
        f_ext = self._f_ext_bufs[1] if self._f_ext_prev is self._f_ext_bufs[0] else self._f_ext_bufs[0]
        np.multiply(self.mass[:, None], self._body_force, out=f_ext)
        u_new = np.empty((nn, 2))
        dw_int, dw_ext, _, finite = kernels.explicit_energy_pass(
            x_new, s.x, s.u, f_int, self._f_int_prev, f_ext, self._f_ext_prev, self._dir_dofs,
            self._mass_free, v_new, p_new, u_new)
        new = State(t=t_new, step=s.step + 1, x=x_new, u=u_new, v=v_new, a=a_new, p=p_new, T=T_new,
                    material=material, stress=sigma, eps_p_rate=rate, heat_source=heat,
                    contact_force=contact_force, dt=h, plastic_power=power)
        if not finite:
            raise NumericalFailure("non-finite displacement, velocity or pressure", kind="nan", step=new.step,
                                   time=new.t, last_good=s)
        self._f_int_prev, self._f_ext_prev = f_int, f_ext
        self.balance.add_work(dw_int, dw_ext, x_new - s.x, contact_force)
        self._grads_of = x_new
        return new

    def _return_mapping_kernels(self, s: State, x_new: np.ndarray, h: float):
        """Step 3 of the kernels path: gradients on x_{n+1} and the relative deformation gradient
        (one pass), the radial return at θ_n, and (mixed) the nodal F_vol of J_{n+1} into
        ``self._f_vol``. Returns (material state, σ (ne, 4) MPa, ė^p (1/s), heat source (MPa/s),
        plastic power (MPa/s)); the deviatoric stress stays in ``self._s_dev`` for the node pass."""
        p = self.problem
        ne = p.nelem
        be, eps = np.empty((ne, 4)), np.empty(ne)
        sigma, rate, heat, power = np.empty((ne, 4)), np.empty(ne), np.empty(ne), np.empty(ne)
        ms, rm = s.material, self._rm
        # the gradients on x_n are the last step's on its x_{n+1} if this x_n is that very array
        grads_n = self._grads if self._grads_of is s.x else self._no_grads
        self._grads = self._grads_bufs[1] if self._grads is self._grads_bufs[0] else self._grads_bufs[0]
        self._grads_of = None
        inverted, bad_T = kernels.explicit_kinematics_pass(
            s.x, x_new, p.triangles, s.T, ms.eps_p, ms.J, rm.prm, self._grads, self._areas, rm.f4,
            rm.det, rm.J, rm.theta, rm.eps0, grads_n)
        if inverted:
            bad = np.flatnonzero(~(self._areas > 0.0))
            raise NumericalFailure(f"inverted element(s) {bad[:5].tolist()}", kind="inversion",
                                   step=s.step + 1, time=s.t + h, last_good=s)
        if bad_T:
            raise ValueError("T must be finite and > 0 [K]")
        failed = rm.run(ms.be_bar, ms.eps_p, h, SIGMA_NONE if p.mixed else SIGMA_IRREDUCIBLE, self._no_p,
                        self.dV0, be, eps, self._s_dev, sigma, rate, heat, self._vol_share, power,
                        rate_guess=self._rate_guess(s))
        if failed:
            raise RuntimeError(f"return_mapping: Δγ Newton did not converge for {failed} points "
                               f"in {rm.max_iter} iterations")
        if p.mixed:
            kernels.scatter_thirds(self._vol_share, p.triangles, self._f_vol)
        return MaterialState(be, eps, rm.J.copy()), sigma, rate, heat, power

    def _heat_kernels(self, T: np.ndarray, heat: np.ndarray, h: float) -> np.ndarray:
        """Step 7 of the kernels path: forward-Euler heat (Eq. 75) on x_{n+1}, sub-cycled where
        ``h`` exceeds the heat's own stable step; ``T`` unchanged without heat."""
        heat_op = self.heat
        if heat_op is None:
            return T
        if h > heat_op.stable_step:
            return heat_op.step(T, self._grads, self._areas, heat, h)
        T_new = np.empty(self.nnodes)
        kernels.explicit_heat_update(self._grads, self._areas, self.problem.triangles, heat,
                                     self.problem.material.conductivity, T, h, heat_op.capacity,
                                     self._heat_fixed, self._heat_fixed_values, self._heat_load,
                                     self._heat_cond, T_new)
        return T_new

    def _contact(self, s: State, x_new, v_half, h: float, t_new: float):
        """Contact correction of the prediction, then the energy balance of the start state.

        The tool's force acts at t_n: a_corr is added to a_n and h/2·a_corr to v_n retroactively,
        so the predictor moves the node by h²·a_corr more, onto the tool surface for
        a_corr = −g_N n / h². Returns (x_{n+1}, v_{n+½}, contact force m·a_corr on the workpiece).
        """
        if self.contact is None:
            contact_force = np.zeros_like(x_new)
            self.balance.check(s, self.kinetic_energy(s.v), contact_force)
            return x_new, v_half, contact_force
        a_corr = self.contact.correction(x_new, h, t_new, self.mass, s)
        if self.assembly == "kernels":
            # one compiled pass, in place on the step's own prediction arrays
            contact_force = np.empty_like(x_new)
            ke = kernels.explicit_contact_apply(np.ascontiguousarray(a_corr), self._dir_dofs, self.mass,
                                                self._mass_free, s.v, h, x_new, v_half, contact_force)
            self.balance.check(s, ke, contact_force)
            return x_new, v_half, contact_force
        a_corr.reshape(-1)[self.dir_dofs] = 0.0
        contact_force = self.mass[:, None] * a_corr
        self.balance.check(s, self.kinetic_energy(s.v + 0.5 * h * a_corr), contact_force)
        return x_new + h * h * a_corr, v_half + h * a_corr, contact_force


def evolve(problem: Problem, state: State, dt: float, nsteps: int, *,
           contact: ExplicitContact | None = None, energy_tolerance: float = 0.05,
           lagged_pressure: bool = False, assembly: str = "kernels",
           energy_scale_floor: float = 0.0, mass_scaling: float = 1.0) -> Iterator[State]:
    """Generator: yield the state after each of ``nsteps`` central-difference steps of size ``dt``.

    ``assembly`` selects the compiled kernels (default) or the scikit-fem forms, ``mass_scaling``
    the factor on the inertial mass (:class:`ExplicitIntegrator`).

    >>> # for s in evolve(problem, state0, dt, 1000): ...
    """
    stepper = ExplicitIntegrator(problem, state, dt, contact=contact, energy_tolerance=energy_tolerance,
                                 lagged_pressure=lagged_pressure, assembly=assembly,
                                 energy_scale_floor=energy_scale_floor, mass_scaling=mass_scaling)
    yield from stepper.evolve(state, dt, nsteps)
