"""Implicit scheme: trapezoidal Newmark with a monolithic u–p Newton, staggered with backward-Euler heat.

Paper Sect. 2.4.2 and 3.1 (Eqs. 30–43, 60–68). Per step t_n → t_{n+1} = t_n + h, with the unknown
positions x_{n+1} (displacement increment ū = x_{n+1} − x_n) and, for the mixed formulation, the
nodal pressure p_{n+1}:

    R_u = M a_{n+1} + P_u(x_{n+1}, p_{n+1}) − f_ext − f_contact(x_{n+1}) = 0,
          a_{n+1} = 4/h² ū − 4/h v_n − a_n              (β = 1/4, γ = 1/2, Eq. 31)
    R_p = (M_p + M_stab) p_{n+1} − F_vol(J_{n+1}) = 0   (Eq. 35b)

Newton matrix (Eq. 36/60):

    [ 4/h² M + K_mat + K_geo + K_c    K_up        ] [Δū]   [−R_u]
    [ −K_pu                           M_p + M_stab] [Δp] = [−R_p]

with the consistent (Box 9.2 / App. B) moduli from :func:`pfem_skfem.material.spatial_tangent`,
the consistent mass, a line search on the update (Eq. 61), a sparse direct solve and the
convergence tests Eqs. 63–64 (TOL = 1e-4). The thermal step (Eq. 65) follows on x_{n+1}.

The scikit-fem bases are built once per mesh, on the positions X the integrator is created with;
every form receives F = ∂x/∂X, and the return mapping the relative gradient f = F_{n+1} F_n⁻¹.

A step whose Newton does not converge (or that inverts an element) is cut in half and retried, at
most ``max_cuts`` times; then :class:`pfem_skfem.integrators.failure.NumericalFailure` names the step, the time
and the residual history. An unconverged step is never accepted.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, Protocol

import numpy as np
import scipy.sparse as sp

from ..fem import (Problem, State, forms, kinematics, lumped_mass, particle_bases, pressure_matrix,
                   volumetric_load)
from ..fem import assembly as fast
from ..material import ReturnMappingWorkspace, mixed_cauchy, return_mapping, spatial_tangent
from .base import CarriedIncrement, TimeIntegrator, equal_substeps
from .failure import NumericalFailure
from .newton import NewtonOptions, NotConverged, line_search, residual_ratio
from .thermal import ImplicitHeat, check_assembly, staggered_heat_step

__all__ = ["ImplicitContact", "NewtonOptions", "ImplicitIntegrator", "evolve"]


class ImplicitContact(Protocol):
    """What the implicit scheme asks of a contact model (penalty, Sect. 6, Eq. 86)."""

    def penalty(self, x: np.ndarray, dt: float, t_new: float, mass: np.ndarray, start: State
                ) -> tuple[np.ndarray, sp.spmatrix]:
        """Return (force on the workpiece (nnodes, 2) in N, stiffness −∂force/∂x (2n × 2n) in N/mm).

        ``x`` is the Newton iterate at ``t_new``; ``start`` the converged state at the beginning of
        the step (friction reads its positions and ``contact_force`` as the tangential history, so
        a cut and retried step never sees a half-finished history).

        A model with ``augmented = True`` (the augmented Lagrangian) also provides
        ``initial_multiplier(start)`` → λ (n,), takes ``multiplier=λ`` here (held fixed in a Newton
        solve), ``augment(x, dt, t_new, mass, start, λ)`` → (converged, λ) after each converged
        solve, and ``max_augmentations`` (see :class:`pfem_skfem.contact.ToolContact`).
        """
        ...


@dataclass
class _Evaluation:
    """Everything the residual evaluation at one iterate produces."""

    R: np.ndarray
    norms: dict
    rm: object
    sigma: np.ndarray
    F: np.ndarray
    J_new: np.ndarray
    a_new: np.ndarray
    contact_force: np.ndarray
    contact_stiffness: object
    p_elem: np.ndarray
    grads: np.ndarray
    areas: np.ndarray


class ImplicitIntegrator(TimeIntegrator):
    """Trapezoidal Newton stepper on one mesh (build a new one after each remesh).

    Parameters
    ----------
    problem : Problem
        The mesh (triangles), material, formulation (``"mixed"`` or ``"irreducible"``), boundary
        conditions and body force.
    state : State
        The state the integrator starts from; its positions are the mesh's reference for the
        consistent mass and the pressure matrix.
    contact : ImplicitContact, optional
        The tool's penalty or augmented-Lagrangian contact (``ToolContact``); None: no contact.
    options : NewtonOptions, optional
        Tolerance (TOL of Eqs. 63–64), iterations, step cuts, line search and predictor of the
        mechanical Newton iteration.
    thermal_tol : float, optional
        Relative tolerance of the heat equation's Newton iteration (Eqs. 67–68), paper 1e-4.
    step_size : float, optional
        The nominal step (s): :meth:`advance` covers an interval in equal steps of at most this
        (a cutting run's 1/(steps_per_mm·V)); None (default): each :meth:`advance` is one step.
    assembly : {"kernels", "forms"}, optional
        ``"kernels"`` (default): the residual from the compiled element loops of
        :mod:`pfem_skfem.fem.kinematics`, the Newton matrix filled by the compiled kernels of
        :mod:`pfem_skfem.fem.assembly` into a sparsity pattern computed once per mesh;
        ``"forms"``: every operator — lumped and consistent mass, internal force, F_vol, Newton
        matrix, heat capacity, conduction and source — from the scikit-fem forms (the definition)
        at every iteration. The return mapping is the same in both; both give the same step to
        round-off (``tests/test_assembly.py``, ``tests/test_integrators.py``).
    solver : {"auto", "pardiso", "splu", "spsolve"}, optional
        Linear solver (:class:`pfem_skfem.fem.assembly.PatternSolver`): ``"auto"`` (default:
        ``"pardiso"`` where pypardiso imports, else ``"splu"``), ``"pardiso"`` (MKL PARDISO, the
        pattern analysed once per mesh), ``"splu"`` (SuperLU on a fill-reducing order computed once
        per mesh) or ``"spsolve"`` (scipy's default SuperLU call, COLAMD with partial pivoting).

    Raises
    ------
    ValueError
        For a ``step_size`` ≤ 0, an unknown ``assembly`` or ``solver``, or the explicit-only
        ``"nodal_pressure"`` formulation.
    """

    def __init__(self, problem: Problem, state: State, *, contact: ImplicitContact | None = None,
                 options: NewtonOptions = NewtonOptions(), thermal_tol: float = 1e-4,
                 assembly: str = "kernels", solver: str = "auto", step_size: float | None = None):
        check_assembly(assembly)
        if step_size is not None and not step_size > 0.0:
            raise ValueError(f"step_size must be > 0 s, got {step_size}")
        self._step_size = step_size
        if problem.formulation == "nodal_pressure":
            raise ValueError("formulation 'nodal_pressure' is explicit only (its pressure is a "
                             "nodal average, not an unknown of the Newton system): use 'mixed'")
        if solver not in fast.SOLVERS:
            raise ValueError(f"solver must be one of {fast.SOLVERS}, got {solver!r}")
        solver = fast.resolve_solver(solver)   # "auto" -> "pardiso" or "splu"
        self.problem = problem
        self.contact = contact
        self.options = options
        self.assembly = assembly
        self.solver = solver
        t = problem.triangles
        self.t = t
        self.nn = state.x.shape[0]
        self.X = state.x.copy()
        self.bases = particle_bases(self.X, t)
        self.grads_X, areas_X = kinematics.element_gradients(self.X, t)
        mat = problem.material
        J_X = state.material.J
        self.dV0 = areas_X / J_X
        # Lagrangian consistent mass ∫ρ₀ NN dV₀ and lumped mass (for contact penalties)
        self.M = forms.mass_matrix(self.bases, mat.density / J_X).tocsr()
        if assembly == "kernels":
            self.mass_node = lumped_mass(self.dV0, t, mat.density, self.nn)
        else:
            self.mass_node = forms.lumped_mass(self.bases, mat.density / J_X)[1]
        nu = 2 * self.nn
        self.nu = nu
        self.np_ = self.nn if problem.mixed else 0
        if problem.mixed:
            self.Mpp = pressure_matrix(self.bases, J_X, mat.kappa, mat.mu, problem.stabilization_alpha).tocsr()
        dir_dofs = problem.dirichlet_dofs()
        free_u = np.ones(nu, dtype=bool)
        free_u[dir_dofs] = False
        self.dir_dofs = dir_dofs
        self.free = np.concatenate([free_u, np.ones(self.np_, dtype=bool)])
        self.free_idx = np.flatnonzero(self.free)
        self.free_u_idx = np.flatnonzero(free_u)
        self.f_body = np.repeat(self.mass_node, 2) * np.tile(problem.body_force, self.nn)
        # matrix order of the free DOFs (fill-reducing, fixed per mesh) and the fixed pattern
        edofs = fast.element_dofs(t, self.nn, problem.mixed)
        ndofs = nu + self.np_
        pattern = fast.FixedPattern(edofs, self.free_idx, ndofs)
        if solver == "splu":
            pattern = fast.FixedPattern(edofs, self.free_idx[fast.fill_reducing_order(pattern)], ndofs)
        self.pattern = pattern
        self.order = pattern.order
        # one solver per pattern (PARDISO analyses it once, then only refactorizes)
        self._linear = fast.PatternSolver(pattern, solver)
        # the last accepted increment on this mesh and the (time, step) it ended at: the predictor
        self._last: tuple[float, int, CarriedIncrement] | None = None
        # constant parts of the matrix: the mass (times 4/h²) and M_p + M_stab
        self._mass_data = pattern.scatter_matrix(self.M)
        self._pp_data = (pattern.scatter_matrix(sp.block_diag([sp.csr_matrix((nu, nu)), self.Mpp]))
                         if problem.mixed else np.zeros(pattern.nnz))
        self._base_data = None         # (h, (4/h²) M + M_pp) in the pattern's order (_tangent)
        self._T_elem = None            # (T array, its centroid values) of the step in progress
        # the return mapping's work arrays, kept over the evaluations on this mesh
        self._rm_workspace = ReturnMappingWorkspace(problem.nelem, mat, rate_dependent=problem.rate_dependent)
        # contact: multipliers λ (n,) of the augmented Lagrangian during a step (None: plain penalty)
        self._lam = None
        self._full_newton = False      # set while a step is retried without reused factorizations
        self._mesh_steps = 0           # steps accepted on this mesh (0: the first after a remesh)
        self.evaluations = 0           # residual evaluations so far (line-search trials included)
        self.factorizations = 0        # Newton matrices factorized so far
        self.krylov_iterations = 0     # GMRES iterations so far (NewtonOptions.krylov)
        self._refresh = False          # factorize at the next iteration (NewtonOptions.krylov_refresh)
        #: per-step Newton records (:meth:`_try_step`), appended only when a list is set here;
        #: None (default) records nothing and costs nothing
        self.trace: list | None = None
        self.heat = (ImplicitHeat(problem, state, self.dV0, tol=thermal_tol, assembly=assembly, solver=solver)
                     if problem.thermal else None)

    # ------------------------------------------------------------------ the driver's interface
    @property
    def step_size(self) -> float:
        """The nominal step, s; ``inf`` when built without one (each :meth:`advance` one step)."""
        return float("inf") if self._step_size is None else self._step_size

    def carried_increment(self, s: State) -> CarriedIncrement | None:
        """The last accepted increment if it ends at ``s`` (same time and step), else None: what
        the next step's predictor (``NewtonOptions.predictor="previous"``) starts from. A run hands
        it, transferred per particle, to the integrator of the next mesh (:meth:`seed_increment`)."""
        if self._last is None or self._last[:2] != (s.t, s.step):
            return None
        inc = self._last[2]
        return inc if self.np_ else CarriedIncrement(inc.h, inc.du, None)

    def seed_increment(self, s: State, carried: CarriedIncrement) -> None:
        """Start the predictor of this mesh from ``carried``, an increment that ended at ``s``, on
        this mesh's particles (the previous mesh's :meth:`carried_increment`, transferred)."""
        du = np.asarray(carried.du, dtype=float)
        if du.shape != (self.nn, 2) or not carried.h > 0.0:
            raise ValueError(f"seed_increment: du must be ({self.nn}, 2) and h > 0, got {du.shape}, "
                             f"{carried.h}")
        if self.np_:
            dp = np.zeros(self.np_) if carried.dp is None else np.asarray(carried.dp, dtype=float)
            if dp.shape != (self.np_,):
                raise ValueError(f"seed_increment: dp must be ({self.np_},), got {dp.shape}")
        else:
            dp = np.zeros(0)
        self._last = (s.t, s.step, CarriedIncrement(float(carried.h), du, dp))

    # ------------------------------------------------------------------ residual and tangent
    def _evaluate(self, s: State, x: np.ndarray, p: np.ndarray, h: float, t_new: float, F_n_inv) -> _Evaluation:
        self.evaluations += 1
        prob = self.problem
        t = self.t
        F, f_rel, inverted = kinematics.step_deformation_gradients(self.grads_X, x, t, F_n_inv)
        if inverted:
            detF = F[:, 0, 0] * F[:, 1, 1] - F[:, 0, 1] * F[:, 1, 0]
            raise NotConverged(f"inverted element(s) {np.flatnonzero(~(detF > 0))[:5].tolist()}", [])
        # the temperature is held during the mechanical step (isothermal split): its centroid
        # values are those of the step's start state at every evaluation of the step
        if self._T_elem is None or self._T_elem[0] is not s.T:
            self._T_elem = (s.T, s.T[t].mean(axis=1))
        T_elem = self._T_elem[1]
        # the start state's plastic rate starts the Δγ Newton: fewer iterations, same root; the
        # mesh's workspace keeps the start-of-step powers over the step's evaluations
        rm = return_mapping(f_rel, s.material, T_elem, h, prob.material, rate_dependent=prob.rate_dependent,
                            rate_guess=s.eps_p_rate, workspace=self._rm_workspace)
        if prob.mixed:
            p_elem = p[t].mean(axis=1)
            sigma = mixed_cauchy(rm, p_elem)
        else:
            p_elem = None
            sigma = rm.cauchy
        if self.assembly == "kernels":
            grads, areas = kinematics.element_gradients(x, t)
            P_u = kinematics.internal_force(grads, areas, t, sigma, self.nn).reshape(-1)
        else:
            grads = areas = None
            P_u = forms.internal_force(self.bases, sigma, F)
        du = (x - s.x).reshape(-1)
        a_new = 4.0 / h**2 * du - 4.0 / h * s.v.reshape(-1) - s.a.reshape(-1)
        Ma = self.M @ a_new
        f_ext = self.f_body
        contact_force = np.zeros(self.nu)
        Kc = None
        if self.contact is not None:
            # contact: the augmented Lagrangian's multipliers of this Newton solve (fixed in it)
            kw = {} if self._lam is None else {"multiplier": self._lam}
            cf, Kc = self.contact.penalty(x, h, t_new, self.mass_node, s, **kw)
            contact_force = cf.reshape(-1)
        R_u = Ma + P_u - f_ext - contact_force
        fu = self.free_u_idx
        norms = {"R_u": np.linalg.norm(R_u[fu]),
                 "scale_u": max(np.linalg.norm(Ma[fu]), np.linalg.norm(P_u[fu]),
                                np.linalg.norm((f_ext + contact_force)[fu]))}
        J_new = rm.state.J
        if prob.mixed:
            Fvol = (volumetric_load(self.dV0, t, J_new, self.nn) if self.assembly == "kernels"
                    else forms.volumetric_force(self.bases, J_new, F))
            Mp_p = self.Mpp @ p
            R_p = Mp_p - Fvol
            norms["R_p"] = np.linalg.norm(R_p)
            norms["scale_p"] = max(np.linalg.norm(Mp_p), np.linalg.norm(Fvol))
            R = np.concatenate([R_u, R_p])
        else:
            R = R_u
        if not np.all(np.isfinite(R)):
            raise NotConverged("non-finite residual", [])
        return _Evaluation(R, norms, rm, sigma, F, J_new, a_new, contact_force, Kc, p_elem, grads, areas)

    def _tangent(self, ev: _Evaluation, h: float) -> sp.csc_matrix:
        """Newton matrix of Eq. 36/60 on the free DOFs, rows and columns in ``self.order``."""
        prob = self.problem
        form = "mixed" if prob.mixed else "irreducible"
        c = spatial_tangent(ev.rm, prob.material, formulation=form, pressure=ev.p_elem)
        if self.assembly == "forms":
            return self._tangent_forms(ev, c, h)
        pat = self.pattern
        if self._base_data is None or self._base_data[0] != h:
            # the step's constant part, (4/h²) M + M_p + M_stab, formed once per step size
            self._base_data = (h, (4.0 / h**2) * self._mass_data + self._pp_data)
        data = self._base_data[1].copy()
        J = ev.J_new if prob.mixed else np.ones(prob.nelem)
        fast.fill_mechanical(data, pat.scatter, ev.grads, ev.areas, np.ascontiguousarray(c),
                             np.ascontiguousarray(ev.sigma), J, prob.mixed)
        if ev.contact_stiffness is not None and not pat.add_matrix(data, ev.contact_stiffness):
            Kc = sp.csr_matrix(ev.contact_stiffness)
            Kc = sp.block_diag([Kc, sp.csr_matrix((self.np_, self.np_))]).tocsr() if self.np_ else Kc
            return (pat.matrix(data) + Kc[self.order][:, self.order]).tocsc()
        return pat.matrix(data)

    def _tangent_forms(self, ev: _Evaluation, c, h: float) -> sp.csc_matrix:
        """The same matrix from the scikit-fem forms (the definition; slow)."""
        prob = self.problem
        b = self.bases
        Kuu = (4.0 / h**2) * self.M + forms.tangent_stiffness(b, c, ev.sigma, F=ev.F)
        if ev.contact_stiffness is not None:
            Kuu = Kuu + ev.contact_stiffness
        if prob.mixed:
            Kup = forms.up_coupling(b, F=ev.F)
            Kpu = forms.pu_coupling(b, ev.J_new, F=ev.F)
            A = sp.bmat([[Kuu, Kup], [-Kpu, self.Mpp]], format="csr")
        else:
            A = Kuu.tocsr()
        return A[self.order][:, self.order].tocsc()

    # ------------------------------------------------------------------ one step
    def _try_step(self, s: State, h: float) -> State:
        """One trapezoidal step of ``h`` (s) from ``s``: Newton on R(x, p) = 0 (Eq. 36/60) from the
        predictor, each iteration a line-searched correction (:meth:`_iterate`), until the tests of
        Eqs. 63–64 pass (:meth:`_converged`); with augmented-Lagrangian contact (Simo & Laursen
        1992) the multipliers λ are fixed in a Newton solve and updated by Uzawa,
        λ ← ⟨λ − κ g⟩, after each converged one, until every contact node is within the contact's
        penetration tolerance. Raises :class:`NotConverged` with the residual history."""
        opt = self.options
        t_new = s.t + h
        F_n_inv = kinematics.inverse_2x2(kinematics.relative_deformation_gradient(self.grads_X, s.x, self.t))
        # λ starts from the start state's contact force (warm start); the start is evaluated with it
        augmented = self.contact is not None and getattr(self.contact, "augmented", False)
        self._lam = self.contact.initial_multiplier(s) if augmented else None
        counts = (self.evaluations, self.factorizations)
        s, x, p, ev = self._start(s, h, t_new, F_n_inv)
        history, augmentations, budget, it = [], 0, opt.max_iterations, 0
        rec = None if self.trace is None else self._record_start(s, h, ev, history, counts)
        reuse = False          # modified Newton: solve with the last factorization (NewtonOptions)
        try:
            while it < budget:
                it += 1
                x, p, ev, reuse = self._iterate(s, x, p, ev, h, t_new, F_n_inv, reuse, history, it)
                if rec is not None:
                    rec["active"].append(_active_nodes(ev))
                    rec["increment"].append((float(np.linalg.norm(x - s.x)), float(np.linalg.norm(p))))
                if not self._converged(s, x, p, ev, history):
                    continue
                if not augmented:
                    return self._finish(s, x, p, ev, h, t_new, it)
                # contact: Uzawa update; a new Newton solve (fresh iteration budget) from this x
                done, self._lam = self.contact.augment(x, h, t_new, self.mass_node, s, self._lam)
                if rec is not None:
                    rec["uzawa"].append((it, float(getattr(self.contact, "last_violation", np.nan))))
                if done:
                    return self._finish(s, x, p, ev, h, t_new, it)
                augmentations += 1
                if augmentations > self.contact.max_augmentations:
                    raise NotConverged(f"contact not within tolerance after {augmentations - 1} "
                                       "Uzawa updates", history)
                budget = it + opt.max_iterations
                ev = self._evaluate(s, x, p, h, t_new, F_n_inv)
                if rec is not None:
                    rec["restart_norms"].append({k: float(v) for k, v in ev.norms.items()})
            raise NotConverged(f"no convergence in {opt.max_iterations} iterations", history)
        except NotConverged:
            if rec is not None:
                rec["converged"] = False
            raise
        finally:
            if rec is not None:
                rec["iterations"] = len(history)
                rec["evaluations"] = self.evaluations - rec["evaluations"]
                rec["factorizations"] = self.factorizations - rec["factorizations"]

    def _record_start(self, s: State, h: float, ev: _Evaluation, history: list, counts: tuple) -> dict:
        """A new per-step record in :attr:`trace` (appended now, so a failed attempt stays): the
        step, its size h (s), whether it is the first on this mesh, the start's residual norms,
        and lists the Newton loop fills — ``history`` (one dict per iteration: γ, reused,
        norms, corrections), ``active`` (contact nodes after each iteration), ``increment``
        ((‖ū‖ mm, ‖p‖ MPa) after each iteration: the scales of the correction test), ``uzawa``
        ((iteration, violation mm) at each Uzawa check), ``restart_norms`` (norms after each
        Uzawa update)."""
        rec = {"step": s.step + 1, "h": h, "mesh_step": self._mesh_steps,
               "full_newton": self._full_newton, "start_norms": {k: float(v) for k, v in ev.norms.items()},
               "start_active": _active_nodes(ev), "history": history, "active": [], "increment": [], "uzawa": [],
               "restart_norms": [], "converged": True,
               # counters at the start (the loop's exit turns them into this step's counts)
               "evaluations": counts[0], "factorizations": counts[1]}
        self.trace.append(rec)
        return rec

    def _start(self, s: State, h: float, t_new: float, F_n_inv):
        """The start of Newton: (start state with its supports' velocity, x, p, evaluation there).

        The predictor is ū = 0 (the paper's) or, with ``NewtonOptions.predictor="previous"``, the
        last accepted increment of this mesh scaled to ``h``; the prescribed DOFs move by the
        trapezoidal rule. A predicted increment that inverts an element falls back to ū = 0."""
        prob = self.problem
        v_d = 0.5 * (prob.dirichlet_velocity(s.t) + prob.dirichlet_velocity(t_new))

        def start_at(inc: CarriedIncrement | None):
            x, p = s.x.copy(), s.p.copy()
            if inc is not None:
                x += (h / inc.h) * inc.du
                if self.np_:
                    p += (h / inc.h) * inc.dp
            x.reshape(-1)[self.dir_dofs] = s.x.reshape(-1)[self.dir_dofs] + h * v_d
            return x, p

        inc = self.carried_increment(s) if self.options.predictor == "previous" else None
        # the start state's supports move at their prescribed velocity (a state built at rest may
        # not say so); otherwise Eq. 62b would make them oscillate about it
        if self.dir_dofs.size:
            s = s.copy()
            s.v.reshape(-1)[self.dir_dofs] = prob.dirichlet_velocity(s.t)
        x, p = start_at(inc)
        try:
            return s, x, p, self._evaluate(s, x, p, h, t_new, F_n_inv)
        except NotConverged:
            if inc is None:
                raise
            x, p = start_at(None)
            return s, x, p, self._evaluate(s, x, p, h, t_new, F_n_inv)

    def _iterate(self, s, x, p, ev, h, t_new, F_n_inv, reuse: bool, history: list, it: int):
        """One Newton iteration: the correction (with the last factorization if ``reuse``, else a
        new Newton matrix), its line search, and whether the next iteration may reuse the
        factorization. Returns (x, p, evaluation, reuse)."""
        rhs = -ev.R[self.order]
        gamma, A, k = None, None, 0
        krylov = self.options.krylov and not self._full_newton
        if krylov:
            # Newton's matrix, solved by GMRES on the old factors (NewtonOptions.krylov)
            A = self._tangent(ev, h)
            d, k = None, 0
            if not self._refresh:
                d, k = self._linear.krylov(A, rhs, self.options.forcing_term, self.options.krylov_maxiter)
            self.krylov_iterations += k
            refresh = self.options.krylov_refresh
            self._refresh = d is not None and refresh is not None and k > refresh
            reuse = d is not None
        elif reuse:
            d = self._linear.solve_again(rhs)
        if reuse and d is not None and np.all(np.isfinite(d)):
            delta = self._full_vector(d)
            try:
                gamma, ev_new = self._line_search(s, x, p, delta, ev, h, t_new, F_n_inv)
            except NotConverged:
                gamma = None     # the old factors' direction is of no use here: Newton
        reused = gamma is not None
        if not reused:
            try:
                d = self._solve(self._tangent(ev, h) if A is None else A, rhs)
            except RuntimeError as err:  # singular matrix
                raise NotConverged(f"linear solve failed: {err}", history)
            if not np.all(np.isfinite(d)):
                raise NotConverged("non-finite Newton correction", history)
            delta = self._full_vector(d)
            try:
                gamma, ev_new = self._line_search(s, x, p, delta, ev, h, t_new, F_n_inv)
            except NotConverged as err:  # keep the residual history for the error message
                raise NotConverged(f"iteration {it}: {err.reason}", history) from None
        if self.options.reuse_factorization and not self._full_newton and not krylov:
            # reuse after a quadratic-looking iteration, keep it while it converges fast
            reuse = residual_ratio(ev.norms, ev_new.norms) <= (0.25 if reused else 0.1)
        x = x + gamma * delta[: self.nu].reshape(-1, 2)
        if self.np_:
            p = p + gamma * delta[self.nu:]
        history.append({"iteration": it, "gamma": gamma, "reused": reused, "krylov": k,
                        "corr_u": gamma * float(np.linalg.norm(delta[: self.nu])),
                        "corr_p": gamma * float(np.linalg.norm(delta[self.nu:])) if self.np_ else 0.0,
                        **{k: float(v) for k, v in ev_new.norms.items()}})
        return x, p, ev_new, reuse

    def _converged(self, s: State, x, p, ev: _Evaluation, history: list) -> bool:
        """The convergence tests of Eqs. 63–64 on the last iteration (``history[-1]``): the
        correction (``correction_tolerance``) and the residual (``tol``) of u, and of p."""
        opt, last, eps = self.options, history[-1], np.finfo(float).eps
        corr_u = last["corr_u"]
        # a correction below the round-off of the positions cannot reduce R_u any further
        at_roundoff = corr_u <= 64 * eps * np.linalg.norm(x)
        ok_u = at_roundoff or (corr_u <= opt.correction_tolerance * max(np.linalg.norm(x - s.x), 1e-30)
                               and ev.norms["R_u"] <= opt.tol * max(ev.norms["scale_u"], 1e-30))
        if not self.np_:
            return bool(ok_u)
        # round-off floors: a body at rest has p ≈ 0 and R_p ≈ 0, relative tests then fail
        p_floor = 1e3 * eps * self.problem.material.E * np.sqrt(self.np_)
        ok_p = (last["corr_p"] <= max(opt.correction_tolerance * np.linalg.norm(p), p_floor)
                and ev.norms["R_p"] <= max(opt.tol * ev.norms["scale_p"], 1e3 * eps * self.dV0.sum()))
        return bool(ok_u and ok_p)

    def _step_full_newton_on_failure(self, s: State, h: float) -> State:
        """:meth:`_try_step`; if it fails with reused factorizations, once more in full Newton
        before the caller cuts the step (a reused factorization may only save work, never cost a
        step cut that full Newton would not need)."""
        try:
            return self._try_step(s, h)
        except NotConverged as err:
            if not (self.options.reuse_factorization or self.options.krylov):
                raise
            spent = len(err.history)
        self._full_newton = True
        try:
            new = self._try_step(s, h)
        finally:
            self._full_newton = False
        new.newton_iterations += spent     # the failed attempt's iterations are work done too
        return new

    def _full_vector(self, d: np.ndarray) -> np.ndarray:
        """A solution on the free DOFs in matrix order, as the update of all u–p DOFs (0 on fixed)."""
        delta = np.zeros(self.nu + self.np_)
        delta[self.order] = d
        return delta

    def _solve(self, A, rhs):
        self.factorizations += 1
        return self._linear.solve(A, rhs)

    def _line_search(self, s, x, p, delta, ev0, h, t_new, F_n_inv):
        """Line search on the update ``delta`` (:func:`.newton.line_search`); returns (γ, evaluation)."""
        def at(gamma):
            xg = x + gamma * delta[: self.nu].reshape(-1, 2)
            pg = p + gamma * delta[self.nu:] if self.np_ else p
            return self._evaluate(s, xg, pg, h, t_new, F_n_inv)

        return line_search(at, ev0.norms, delta, x, nu=self.nu, E=self.problem.material.E,
                           volume=float(self.dV0.sum()), enabled=self.options.line_search)

    def _finish(self, s: State, x, p, ev: _Evaluation, h, t_new, iterations) -> State:
        prob = self.problem
        du = x - s.x
        self._mesh_steps += 1
        v_new = -s.v + 2.0 / h * du                               # Eq. 62b
        self._last = (t_new, s.step + 1, CarriedIncrement(h, du, p - s.p))  # the next predictor
        a_new = ev.a_new.reshape(-1, 2)                           # Eq. 62c
        # contact: the trapezoidal rule reflects the normal velocity of a node stopped on the tool
        # (v_{n+1} = 2 v_tool − v_n); a contact model may make the impact inelastic, as the
        # explicit predictor–corrector is (Laursen & Love 2002 velocity update)
        if self.contact is not None and hasattr(self.contact, "impact_velocity"):
            v_new = self.contact.impact_velocity(x, v_new, s.t, t_new, ev.contact_force.reshape(-1, 2))
        rm = ev.rm
        T_new, th_it = s.T, 0
        if self.heat is not None:
            try:
                T_new, th_it, heat, power = staggered_heat_step(self.heat, prob.material, rm, s.T, x, h, self.t)
            except RuntimeError as err:
                raise NotConverged(str(err), [])
        else:
            heat = rm.heat_source
            power = rm.plastic_power
        return State(
            t=t_new, step=s.step + 1, x=x, u=s.u + du, v=v_new, a=a_new, p=p, T=T_new,
            material=rm.state, stress=ev.sigma, eps_p_rate=rm.eps_p_rate, heat_source=heat,
            contact_force=ev.contact_force.reshape(-1, 2), newton_iterations=iterations,
            thermal_iterations=th_it, dt=h, plastic_power=power,
        )

    def advance(self, s: State, h: float) -> list[State]:
        """Cover [t, t + h] in the fewest equal steps of at most :attr:`step_size`.

        Each step is cut in halves and retried when its Newton iteration fails, at most
        ``options.max_cuts`` times.

        Parameters
        ----------
        s : State
            The start state, on this integrator's mesh.
        h : float
            Length of the interval, s (> 0).

        Returns
        -------
        list of State
            The state after each accepted step (more than the equal steps where a step was cut);
            the last is at ``s.t + h``.

        Raises
        ------
        NumericalFailure
            When a step still fails after its last cut, or inverts an element, with the last good
            state: the run never continues on an unconverged step.
        """
        n, hs = equal_substeps(h, self.step_size)
        out = []
        for _ in range(n):
            out += self._advance_one(out[-1] if out else s, hs)
        return out

    def _advance_one(self, s: State, h: float) -> list[State]:
        """One step of ``h``, cut in 2, 4, … equal steps while Newton fails."""
        failures = []
        for cut in range(self.options.max_cuts + 1):
            hc = h / 2**cut
            try:
                out, cur = [], s
                for _ in range(2**cut):
                    cur = self._step_full_newton_on_failure(cur, hc)
                    out.append(cur)
                return out
            except NotConverged as err:
                failures.append((hc, err.reason, err.history))
        lines = "; ".join(
            f"dt={hc:.3e} s: {reason}"
            + (f" (last |R_u|={hist[-1]['R_u']:.3e} of scale {hist[-1]['scale_u']:.3e})" if hist else "")
            for hc, reason, hist in failures)
        raise NumericalFailure(f"Newton failed after {self.options.max_cuts} step cuts: {lines}",
                               kind="newton", step=s.step + 1, time=s.t + h, last_good=s)


def _active_nodes(ev: _Evaluation) -> np.ndarray:
    """The nodes that carry a contact force in an evaluation (indices, for the Newton trace)."""
    return np.flatnonzero(np.any(ev.contact_force.reshape(-1, 2) != 0.0, axis=1))


def evolve(problem: Problem, state: State, dt: float, nsteps: int, *,
           contact: ImplicitContact | None = None, options: NewtonOptions = NewtonOptions(),
           assembly: str = "kernels", solver: str = "auto") -> Iterator[State]:
    """Generator: yield every accepted state of ``nsteps`` trapezoidal steps of size ``dt`` (s)
    (:meth:`TimeIntegrator.evolve <pfem_skfem.integrators.TimeIntegrator.evolve>`; a cut step
    yields its sub-steps, whose ``dt`` attribute says how long each was)."""
    yield from ImplicitIntegrator(problem, state, contact=contact, options=options, assembly=assembly,
                                  solver=solver, step_size=dt).evolve(state, dt, nsteps)
