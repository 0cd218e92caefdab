"""Multi-time-step (subcycled) explicit integration: each element at the step of its own class.

The explicit step of a cut is set by the smallest element at the tool tip (h_min 0.004 mm: 0.36 ns)
and every element pays it. Here the elements are grouped in classes c = 0 … K whose steps are
Δt_c = 2^c Δt (Δt the step of the mesh's critical element, :attr:`step_size` / 2^K), and an element
of class c runs its kinematics, return mapping and internal force only every 2^c steps Δt.

Scheme: impulse multi-time-step central differences
----------------------------------------------------
The scheme is the central difference (velocity Verlet) of :mod:`.explicit` at the smallest step Δt,
in which the internal force of a class c element acts only at its own update times t = m Δt_c, as an
impulse Δt_c f_e(x(t)) on its three nodes (its force is 2^c f_e at those steps and zero in between):

    a_j = M⁻¹ (f_ext − Σ_{c due at j} 2^c f_c(x_j)),
    x_{j+1} = x_j + Δt v_j + Δt²/2 a_j,   v_{j+1} = v_j + Δt/2 (a_j + a_{j+1}).

This is the impulse (Verlet-I / r-RESPA) multiple-time-step method of molecular dynamics
(Grubmüller et al. 1991; Tuckerman, Berne & Martyna 1992) and, for one step per element, the
asynchronous variational integrator of Lew, Marsden, Ortiz & West (2003, IJNME 60): every node
moves at every step Δt (a drift costs an axpy per node, nothing beside the element update), only
the element updates, where the cost is, are subcycled. Why this form and not a nodal partition
(Belytschko, Yen & Mullen 1979; Smolinski 1989) or LS-DYNA's held element forces:

* **momentum is exact**: each element's impulse Δt_c f_e sums to zero over its nodes (Σ_a ∇N_a = 0)
  and its moment too (σ symmetric), so the momentum changes by the external impulse alone, at
  any class layout (``tests/test_subcycling.py``: a free-flying body, to round-off). A nodal
  partition that interpolates the displacements of its large-step nodes applies at the interface
  the small-step force to one side and the large-step one to the other: their impulses do not cancel.
* **the held force is unstable, the impulse is not**: holding f_e constant over Δt_c while its
  nodes move at Δt (zero-order hold) is, for one class alone, x_{n+1} = x_n + Δt_c v_n + Δt_c²/2 a_n,
  v_{n+1} = v_n + Δt_c a_n, whose amplification matrix has determinant 1 + (ωΔt_c)²/2 > 1. The
  impulse form is exactly the central difference at Δt_c for one class alone (the positions at
  the update times are the Δt_c-step ones to round-off), stable for ω_e Δt_c < 2.
* **the nodal pressure is not lagged**: the element stress of the nodal-pressure element takes
  the mean of its nodal pressures, each the average of ln J / J over the elements around the node
  (:mod:`pfem_skfem.fem.nodal_pressure`), so an element's force depends on the J of its
  neighbours. Every node has a position at every step, so a due element's neighbours of a slower
  class have their J of *now*, J_last · det(∂x/∂x_last), kinematic and cheap (no return mapping).
  Their J held from their last update would be the lagged pressure that :mod:`.explicit` shows
  unstable at any step.
* all elements in one class (K = 0) is the single-step scheme, to round-off.

What it gives up: a uniform stress is not kept exactly at a node between classes. Such a node
takes its fast elements' impulses every step and its slow elements' every 2^c steps, each
balancing the other only on average over the slow step; the node departs from the homogeneous
field by O(Δt² f/m) ≈ C² h ε (h the element size, ε the strain) within a slow step and returns.
Measured on the free block of ``tests/test_subcycling.py``: the stress at the interface off the
single-step one by 13 % of the largest stress (the estimate's bound is C² ≈ 64 %). A nodal partition that holds a slow node's impulses until its
own step keeps the uniform stress, and was measured unstable (the held impulses are a lag).

Known limitation: multi-time-step impulse methods have resonances (Biesiadecki & Skeel 1993;
Fong, Darve & Lew 2008 for AVI), slow growth where the impulse period of a slow class meets a
half period of a fast mode. Here each element's impulse period is inside its own stability limit
and the classes are at most a factor 2 apart in step across an interface (the node rule below);
the energy balance of Belytschko (:mod:`.energy_balance`), judged at every synchronisation,
stops a run in which a resonance grows.

Classes
-------
The element step is the element eigenvalue bound Δt_e = 2C/ω_e (:func:`.stable_step.element_max_frequency`,
with the inertial mass, mass-scaled where the run scales it). The ratio r_e = Δt_e / min Δt_e gives
the natural class ĉ_e = ⌊log₂ r_e⌋ (at most ``max_class``). Nodes take the smallest class of their
elements, the nodes of the tool contact (``contact_nodes``: the contact's candidates) class 0; an
element then takes the smallest class of its nodes (≤ ĉ_e), so an element is updated at least as
often as each of its nodes' fastest element, and a contact node's elements are updated every step
Δt: the contact's correction a_corr = −g/Δt² acts on class 0 only. The classes are built on the
mesh the integrator is built on (graded, so that the classes of an element's nodes differ by one
at most), and rebuilt at each remesh (a new integrator per mesh). Δt = the
step the integrator is given (the mesh's stable step, the global eigenvalue bound in a run): class
c runs at 2^c Δt ≤ r_e Δt, so every element is as far from its own element bound as the critical
element is in the single-step run; that assumes the global bound's margin over the element bound
(≈ 2.5 on PFEM meshes, whose slivers are stiff alone and not in the assembly) is not smaller
away from the tip; the energy balance is the check.

Synchronisation, energy and heat
--------------------------------
:meth:`advance` covers its interval in *macro steps* of 2^K steps Δt, after which every class has
just been updated: the states there are synchronised (the velocity is the central-difference one
of each class), the energy balance is judged there only, with the work of class c booked
trapezoidally over its own step, ½ (x_now − x_last,c)·(f_c,last + f_c,now) (the single-step
formula for K = 0). The states between carry the positions at their time and the held stress of
the slow elements. The heat equation (forward Euler, sub-cycled to its own stable step by
:class:`~.thermal.ExplicitHeat`) is stepped once per macro step with the plastic heat each element
made over it (rate × step summed over its updates, so no heat is lost); the return mapping sees
the temperature of the macro step's start (the isothermal split at the macro step, ~2^K Δt ≈ ns).

The mixed element's global pressure solve: its (M_p + M_stab) p = F_vol couples every node each
step; subcycled, the right-hand side of a slow element would be its held J — the lagged
pressure, unstable — or its kinematic J of now (cheap, as here), but the solve itself still runs
every Δt over the whole mesh, which is half the step's cost on the paper's mesh, so only the
return mapping would be saved. A partitioned solve (the fast region's pressure with the slow
region's held as a Dirichlet condition) changes the operator and needs its own stability proof;
not done: this integrator takes ``formulation = "nodal_pressure"`` (and ``"irreducible"``).

Units: s, mm, N, MPa, t/mm³, mJ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ..fem import NodalPressure, Problem, State, element_gradients, internal_force_into, lumped_mass
from ..material import SIGMA_IRREDUCIBLE, SIGMA_NONE, MaterialState, ReturnMappingWorkspace
from . import explicit_kernels as kernels
from . import thermal as thermal_ops
from .base import TimeIntegrator, equal_substeps
from .energy_balance import EnergyBalance
from .failure import NumericalFailure
from .stable_step import element_max_frequency

__all__ = ["ElementClasses", "element_classes", "SubcycledExplicitIntegrator"]


@dataclass(frozen=True)
class ElementClasses:
    """The class layout of one mesh (module docstring, *Classes*).

    Attributes
    ----------
    element : ndarray of int, shape (nelem,)
        Class c of each element: it is updated every 2^c steps Δt.
    node : ndarray of int, shape (nnodes,)
        Class of each node (the smallest of its elements', 0 for contact nodes).
    element_step : ndarray, shape (nelem,)
        The element eigenvalue bound 2C/ω_e of each element, s.
    """

    element: np.ndarray
    node: np.ndarray
    element_step: np.ndarray

    @property
    def top(self) -> int:
        """K, the largest class: a macro step is 2^K steps Δt."""
        return int(self.element.max()) if self.element.size else 0

    def counts(self) -> list[int]:
        """Number of elements in each class 0 … K."""
        return np.bincount(self.element, minlength=self.top + 1).tolist()

    def speedup(self) -> float:
        """Element updates of the single-step scheme over those of the subcycled one, per macro
        step: nelem·2^K / Σ_c n_c 2^(K−c) (the return mapping and force are per element update)."""
        K = self.top
        n = np.bincount(self.element, minlength=K + 1)
        return float(self.element.size * 2 ** K / np.sum(n * 2.0 ** (K - np.arange(K + 1))))


def element_classes(problem: Problem, x: np.ndarray, *, cfl: float = 0.8, density_factor=1.0,
                    contact_nodes=None, max_class: int = 6) -> ElementClasses:
    """Group the elements of the mesh at positions ``x`` (mm) by their stable step.

    Parameters
    ----------
    problem : Problem
        Triangles and material (its density ρ, t/mm³, and Lamé moduli, MPa).
    x : ndarray, shape (nnodes, 2)
        Positions, mm.
    cfl : float, optional
        C of the element bound 2C/ω_e.
    density_factor : float or ndarray of shape (nelem,), optional
        Factor on ρ of the inertial mass (mass scaling: uniform f, or the per-element factors of
        :func:`.mass_scaling.target_step_factors`).
    contact_nodes : array_like of int, optional
        Nodes that take class 0 (the tool contact's candidates).
    max_class : int, optional
        Largest class K (steps up to 2^K Δt).

    Returns
    -------
    ElementClasses
    """
    t = problem.triangles
    mat = problem.material
    omega = element_max_frequency(x, t, mat.lame_lambda, mat.mu, mat.density)
    step = 2.0 * cfl / omega * np.sqrt(np.broadcast_to(np.asarray(density_factor, dtype=float), omega.shape))
    ratio = step / step.min()
    # 1e-12: an element exactly 2^c times the smallest is class c despite round-off in the ratio
    natural = np.clip(np.floor(np.log2(ratio * (1.0 + 1e-12))).astype(np.int64), 0, int(max_class))
    node = np.full(x.shape[0], int(max_class), dtype=np.int64)
    np.minimum.at(node, t.ravel(), np.repeat(natural, 3))
    if contact_nodes is not None:
        node[np.asarray(contact_nodes, dtype=np.int64)] = 0
    # graded: the classes of two nodes of an element differ by at most one, so that a node's
    # impulses from its faster elements wait at most one step of its own class (a jump 0 → 2
    # across an element was measured unstable: tests/test_subcycling.py)
    while True:
        limit = node[t].min(axis=1) + 1
        graded = node.copy()
        np.minimum.at(graded, t.ravel(), np.repeat(limit, 3))
        if np.array_equal(graded, node):
            break
        node = graded
    element = node[t].min(axis=1)
    return ElementClasses(element=element, node=node, element_step=step)


@numba.njit(cache=True)
def _kinematic_J_share(idx, t, x, grads_last, J_last, dV0, J_out, share):
    """For the elements ``idx``: J = J_last det(∂x/∂x_last) (the gradients on x_last given) and
    the pressure load share dV₀ ln J / (3J) of the nodal-pressure element into ``share[idx]``."""
    for k in range(idx.shape[0]):
        e = idx[k]
        a, b, c = t[e, 0], t[e, 1], t[e, 2]
        g = grads_last[e]
        f11 = x[a, 0] * g[0, 0] + x[b, 0] * g[1, 0] + x[c, 0] * g[2, 0]
        f12 = x[a, 0] * g[0, 1] + x[b, 0] * g[1, 1] + x[c, 0] * g[2, 1]
        f21 = x[a, 1] * g[0, 0] + x[b, 1] * g[1, 0] + x[c, 1] * g[2, 0]
        f22 = x[a, 1] * g[0, 1] + x[b, 1] * g[1, 1] + x[c, 1] * g[2, 1]
        J = J_last[e] * (f11 * f22 - f12 * f21)
        J_out[k] = J
        share[e] = dV0[e] * np.log(J) / (3.0 * J)


@numba.njit(cache=True)
def _nodal_stress_force(grads, areas, t, s_dev, J, p_nodal, sigma, f_out):
    """σ = s/J + p̄ 1 (p̄ the mean of the nodal pressures, as ``explicit_node_pass``) and the
    internal force of these elements into ``f_out`` (zeroed)."""
    kernels.mixed_cauchy_stress(t, s_dev, J, p_nodal, sigma)
    internal_force_into(grads, areas, t, sigma, f_out)


def _due_level(j: int, top: int) -> int:
    """Largest class due at step j of a macro step (j = 1 … 2^K): the 2-adic order of j."""
    return min(top, (j & -j).bit_length() - 1)


class _Class:
    """Arrays of one class: its elements, triangles, reference volumes and work space."""

    def __init__(self, c: int, idx: np.ndarray, problem: Problem, dV0: np.ndarray, nnodes: int):
        self.c, self.idx, self.weight = c, idx, float(2 ** c)
        self.t = np.ascontiguousarray(problem.triangles[idx])
        self.dV0 = np.ascontiguousarray(dV0[idx])
        n = idx.size
        self.rm = ReturnMappingWorkspace(n, problem.material, rate_dependent=problem.rate_dependent)
        self.grads, self.areas = np.empty((n, 3, 2)), np.empty(n)
        self.s_dev, self.vol_share, self.no_p = np.empty((n, 4)), np.empty(n), np.zeros(n)
        self.f = np.zeros((nnodes, 2))       # the internal force of the class at its last update
        self.x_last = None                   # the positions of that update


class SubcycledExplicitIntegrator(TimeIntegrator):
    """Impulse multi-time-step central differences on one mesh (module docstring).

    Parameters
    ----------
    problem : Problem
        Its formulation must be ``"nodal_pressure"`` or ``"irreducible"`` (no global solve).
    state : State
        The start state (its positions are the mesh's reference).
    dt : float
        Δt, the step of class 0, s (the mesh's stable step in a run).
    classes : ElementClasses, optional
        The layout; default :func:`element_classes` on the start positions, with ``cfl``.
    contact : ExplicitContact, optional
        The tool's predictor–corrector (:class:`~.explicit.ExplicitContact`).
    energy_tolerance, energy_scale_floor : float, optional
        As :class:`~.explicit.ExplicitIntegrator` (relative; mJ).
    density_factor : float or ndarray of shape (nelem,), optional
        Factor on the inertial density ρ: the uniform mass scaling f, or per element (target-step
        scaling, :mod:`.mass_scaling`); ρc and the weight ρb stay physical.
    cfl : float, optional
        C of the element bound that sets the default classes.
    max_class : int, optional
        Largest class of the default layout.

    Raises
    ------
    ValueError
        For the mixed formulation, ``dt`` ≤ 0 or a density factor below 1.
    """

    repeat_rescue = False
    quality_check_every = 16

    def __init__(self, problem: Problem, state: State, dt: float, *, classes: ElementClasses | None = None,
                 contact=None, energy_tolerance: float = 0.05, energy_scale_floor: float = 0.0,
                 density_factor=1.0, cfl: float = 0.8, max_class: int = 6):
        if problem.formulation == "mixed":
            raise ValueError("subcycling needs an element without a global pressure solve: formulation "
                             "'nodal_pressure' or 'irreducible', not 'mixed' (module docstring)")
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        factor = np.broadcast_to(np.asarray(density_factor, dtype=float), (problem.nelem,))
        if not np.all(factor >= 1.0):
            raise ValueError("density_factor must be >= 1")
        self.problem, self.contact, self._dt = problem, contact, float(dt)
        t, nn = problem.triangles, state.x.shape[0]
        self.nnodes = nn
        self.classes = classes if classes is not None else element_classes(
            problem, state.x, cfl=cfl, density_factor=factor,
            contact_nodes=getattr(contact, "candidates", None), max_class=max_class)
        self.top = self.classes.top
        self.dV0 = problem.reference_volumes(state)
        rho = problem.material.density
        self.mass = lumped_mass(self.dV0 * factor, t, rho, nn)
        # the weight stays physical: ρb per unit of volume whatever the inertial factor
        self._weight = lumped_mass(self.dV0, t, rho, nn)[:, None] * problem.body_force[None, :]
        self.added_mass = self.mass - lumped_mass(self.dV0, t, rho, nn)
        self.dir_dofs = problem.dirichlet_dofs()
        free = np.ones(2 * nn, dtype=bool)
        free[self.dir_dofs] = False
        self._free = free.reshape(nn, 2)
        self._mass_free = np.repeat(self.mass, 2) * free
        self.pressure = NodalPressure(problem, state, self.dV0) if problem.formulation == "nodal_pressure" else None
        self.heat = thermal_ops.ExplicitHeat(problem, state, self.dV0) if problem.thermal else None
        self._cls = [_Class(c, np.flatnonzero(self.classes.element == c), problem, self.dV0, nn)
                     for c in range(self.top + 1)]
        self._cls = [k for k in self._cls if k.idx.size]
        # per level L (classes ≤ L due): the slower elements touching a due node, whose J of now
        # completes the nodal pressure of the due nodes
        self._halo = []
        for L in range(self.top + 1):
            due = self.classes.element <= L
            touched = np.zeros(nn, dtype=bool)
            touched[t[due].ravel()] = True
            self._halo.append(np.flatnonzero(~due & touched[t].any(axis=1)))
        self._grads_last = element_gradients(state.x, t)[0]
        self._share = np.zeros(problem.nelem)
        self._J_halo = np.empty(problem.nelem)
        self._f_vol = np.empty(nn)
        self._heat_made = np.zeros(problem.nelem)    # plastic heat made in this macro step, MPa
        # every node takes its impulses when they are made (the impulse scheme of the module
        # docstring). Holding a slow node's impulses of its faster elements until its own step
        # (a nodal partition, which keeps a uniform stress exactly) was measured unstable on the
        # refined block of tests/test_subcycling.py (classes 0/1/2, blow-up within 1000 steps)
        self._due_nodes = [np.arange(nn)] * (self.top + 1)
        self._idle_nodes = []
        for L in range(self.top + 1):
            idle = np.ones(nn, dtype=bool)
            idle[t[self.classes.element <= L].ravel()] = False
            self._idle_nodes.append(np.flatnonzero(idle))
        self._pending = np.zeros((nn, 2))            # impulses not yet given to their node, N·s
        self._dir_dofs = np.ascontiguousarray(self.dir_dofs, dtype=np.int64)
        self._last = None
        #: element updates done on this mesh, and the single-step scheme's for the same steps
        self.element_updates = 0
        self.element_updates_single = 0
        self.balance = EnergyBalance(self.kinetic_energy(state.v), state.x.shape, energy_tolerance,
                                     energy_scale_floor)

    @property
    def step_size(self) -> float:
        """The macro step 2^K Δt, s: :meth:`advance` covers an interval in macro steps, after
        each of which every class is synchronised."""
        return self._dt * 2 ** self.top

    def kinetic_energy(self, v: np.ndarray) -> float:
        """½ Σ m v² over the free DOFs (mJ per mm thickness)."""
        vf = v.reshape(-1)
        return 0.5 * float(np.sum(self._mass_free * vf * vf))

    def schedule(self) -> dict:
        """The class layout and the element updates so far (the summary's ``subcycling``)."""
        return {"classes": self.classes.counts(), "macro_step_s": self.step_size, "class0_step_s": self._dt,
                "speedup_element_updates": self.classes.speedup(),
                "element_updates": self.element_updates,
                "element_updates_single_step": self.element_updates_single}

    # ------------------------------------------------------------------ synchronisation
    def _synchronise(self, s: State):
        """Start from ``s`` (a mesh's first state, or one not from :meth:`advance`): every class's
        force of ``s`` (its stress on its positions) and the half of the impulses at t_0,
        v_{1/2} = v_0 + ½ Δt M⁻¹ (f_ext − Σ_c 2^c f_c) (every class is due at t_0)."""
        t = self.problem.triangles
        grads, areas = element_gradients(s.x, t)
        self._grads_last = grads
        for k in self._cls:
            internal_force_into(np.ascontiguousarray(grads[k.idx]), np.ascontiguousarray(areas[k.idx]), k.t,
                                np.ascontiguousarray(s.stress[k.idx]), k.f)
            k.x_last = s.x
        self._pending[:] = 0.0
        f = self._weight.copy()
        for k in self._cls:
            f -= k.weight * k.f
        self._start_kick = 0.5 * f / self.mass[:, None]
        self._start_kick.reshape(-1)[self.dir_dofs] = 0.0

    def _acceleration(self) -> np.ndarray:
        """M⁻¹ (f_ext − Σ_c f_c) with each class's last force, zero on prescribed DOFs (mm/s²)."""
        f = self._weight.copy()
        for k in self._cls:
            f -= k.f
        a = f / self.mass[:, None]
        a.reshape(-1)[self.dir_dofs] = 0.0
        return a

    # ------------------------------------------------------------------ stepping
    def advance(self, s: State, h: float) -> list[State]:
        """Cover ``h`` (s) in the fewest equal macro steps of at most :attr:`step_size`, each of
        2^K steps; every state is returned, the last (synchronised) at ``s.t + h``.

        Raises
        ------
        NumericalFailure
            On NaN, an inverted element or an energy blow-up, with the last good state.
        """
        n, H = equal_substeps(h, self.step_size)
        nsub = 2 ** self.top
        dt = H / nsub
        out = []
        for _ in range(n):
            if s is not self._last:
                self._synchronise(s)
                v_half = s.v + dt * self._start_kick
            else:
                v_half = self._v_half
            for j in range(1, nsub + 1):
                s, v_half = self._step(s, v_half, dt, j, nsub)
                out.append(s)
            self._last, self._v_half = s, v_half
        return out

    def _step(self, s: State, v_half: np.ndarray, dt: float, j: int, nsub: int):
        """Step j (1 … 2^K) of a macro step, from t_{j−1} to t_j (module docstring), from the
        drift velocity ``v_half`` (v_{j−1/2}); returns (state at t_j, v_{j+1/2})."""
        p, nn = self.problem, self.nnodes
        t_new = s.t + dt
        dirf = self._dir_dofs
        # drift (Eq. 70 with the half kick inside v_half); prescribed DOFs at v_D(t + dt/2)
        v_half = v_half.copy()
        v_half.reshape(-1)[dirf] = p.dirichlet_velocity(s.t + 0.5 * dt)
        x_new = s.x + dt * v_half
        # contact on class 0, every step; the balance judged where all classes are synchronised
        sync = j == 1
        if self.contact is None:
            contact_force = np.zeros((nn, 2))
            self.balance.check(s, self.kinetic_energy(s.v), contact_force, judge=sync)
        else:
            a_corr = self.contact.correction(x_new, dt, t_new, self.mass, s)
            contact_force = np.empty((nn, 2))
            ke = kernels.explicit_contact_apply(np.ascontiguousarray(a_corr), dirf, self.mass,
                                                self._mass_free, s.v, dt, x_new, v_half, contact_force)
            self.balance.check(s, ke, contact_force, judge=sync)
        L = _due_level(j, self.top)
        due = [k for k in self._cls if k.c <= L]
        ms = s.material
        be, eps, J = ms.be_bar.copy(), ms.eps_p.copy(), ms.J.copy()
        sigma, rate = s.stress.copy(), s.eps_p_rate.copy()
        heat, power = s.heat_source.copy(), s.plastic_power.copy()
        # 1. kinematics and return mapping of each due class over its own step 2^c Δt, at θ of
        #    the macro step's start
        for k in due:
            hk = k.weight * dt
            rm, idx = k.rm, k.idx
            inverted, bad_T = kernels.explicit_kinematics_pass(
                s.x, x_new, k.t, s.T, np.ascontiguousarray(ms.eps_p[idx]), np.ascontiguousarray(ms.J[idx]),
                rm.prm, k.grads, k.areas, rm.f4, rm.det, rm.J, rm.theta, rm.eps0,
                np.ascontiguousarray(self._grads_last[idx]))
            if inverted:
                bad = idx[np.flatnonzero(~(k.areas > 0.0))]
                raise NumericalFailure(f"inverted element(s) {bad[:5].tolist()}", kind="inversion",
                                       step=s.step + 1, time=t_new, last_good=s)
            if bad_T:
                raise ValueError("T must be finite and > 0 [K]")
            n = idx.size
            be_c, eps_c, sig_c = np.empty((n, 4)), np.empty(n), np.empty((n, 4))
            rate_c, heat_c, pow_c = np.empty(n), np.empty(n), np.empty(n)
            rg = s.eps_p_rate[idx] if s.eps_p_rate is not None and s.eps_p_rate.shape == (p.nelem,) else None
            failed = rm.run(np.ascontiguousarray(ms.be_bar[idx]), np.ascontiguousarray(ms.eps_p[idx]), hk,
                            SIGMA_NONE if self.pressure is not None else SIGMA_IRREDUCIBLE, k.no_p, k.dV0,
                            be_c, eps_c, k.s_dev, sig_c, rate_c, heat_c, k.vol_share, pow_c, rate_guess=rg)
            if failed:
                raise RuntimeError(f"return_mapping: Δγ Newton did not converge for {failed} points")
            be[idx], eps[idx], J[idx] = be_c, eps_c, rm.J
            sigma[idx], rate[idx], heat[idx], power[idx] = sig_c, rate_c, heat_c, pow_c
            self._share[idx] = k.vol_share
            self._heat_made[idx] += heat_c * hk
            self.element_updates += n
        self.element_updates_single += p.nelem
        # 2. nodal pressure of the due nodes: due elements' J_{n+1}, the slower neighbours' J of now
        p_new = s.p
        if self.pressure is not None:
            halo = self._halo[L]
            _kinematic_J_share(halo, p.triangles, x_new, self._grads_last, ms.J, self.dV0, self._J_halo,
                               self._share)
            kernels.scatter_thirds(self._share, p.triangles, self._f_vol)
            p_new = self.pressure.solve_load(self._f_vol)
            if L < self.top:
                # the nodes of no due element keep their pressure (their value is incomplete)
                p_new[self._idle_nodes[L]] = s.p[self._idle_nodes[L]]
        # 3. stress and force of each due class, its impulse 2^c Δt f_c pending on its nodes; its
        #    work over its own step (trapezoid)
        dw_int = dw_reac = 0.0
        pending = self._pending
        pending += dt * self._weight
        for k in due:
            f_new = np.empty((nn, 2))
            if self.pressure is not None:
                sig_c = np.empty((k.idx.size, 4))
                _nodal_stress_force(k.grads, k.areas, k.t, k.s_dev, J[k.idx], p_new, sig_c, f_new)
                sigma[k.idx] = sig_c
            else:
                internal_force_into(k.grads, k.areas, k.t, np.ascontiguousarray(sigma[k.idx]), f_new)
            dx = (x_new - k.x_last).reshape(-1)
            fs = (k.f + f_new).reshape(-1)
            dw_int += 0.5 * float(dx @ fs)
            dw_reac += 0.5 * float(dx[dirf] @ fs[dirf])
            pending -= (k.weight * dt) * f_new
            k.f, k.x_last = f_new, x_new
            self._grads_last[k.idx] = k.grads
        # 4. the nodes take the impulses (leapfrog kick); the velocity of the state is the mean
        #    of the drift velocities either side of it (velocity Verlet's)
        nodes = self._due_nodes[L]
        kick = pending[nodes] / self.mass[nodes, None]
        pending[nodes] = 0.0
        v_new = v_half.copy()
        v_new[nodes] += 0.5 * kick
        v_half[nodes] += kick
        v_new.reshape(-1)[dirf] = p.dirichlet_velocity(t_new)
        # 5. heat, once per macro step, with the plastic heat made over it
        T_new = s.T
        if self.heat is not None and L == self.top:
            H = dt * nsub
            grads, areas = element_gradients(x_new, p.triangles)
            T_new = self.heat.step(s.T, grads, areas, self._heat_made / H, H)
            self._heat_made[:] = 0.0
        du = x_new - s.x
        # the body force works at every step (constant: the trapezoid is exact), reactions with
        # their class
        dw_ext = float(np.sum(du[self._free] * self._weight[self._free])) + dw_reac
        self.balance.add_work(dw_int, dw_ext, du, contact_force)
        new = State(t=t_new, step=s.step + 1, x=x_new, u=s.u + du, v=v_new, a=self._acceleration(),
                    p=p_new, T=T_new, material=MaterialState(be, eps, J), stress=sigma, eps_p_rate=rate,
                    heat_source=heat, contact_force=contact_force, dt=dt, plastic_power=power)
        if not (np.all(np.isfinite(x_new)) and np.all(np.isfinite(v_new)) and np.all(np.isfinite(p_new))):
            raise NumericalFailure("non-finite displacement, velocity or pressure", kind="nan", step=new.step,
                                   time=new.t, last_good=s)
        return new, v_half
