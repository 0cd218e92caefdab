"""The moving rigid tool as the contact model of both integrators, and the forces on the tool.

:class:`ToolContact` wraps :func:`pfem_skfem.contact.penalty.penalty_contact` (implicit) and
:func:`pfem_skfem.contact.predictor_corrector.predictor_corrector` (explicit) into the contact model
the integrators call (:class:`pfem_skfem.integrators.explicit.ExplicitContact`,
:class:`pfem_skfem.integrators.implicit.ImplicitContact`). Conventions: :mod:`.penalty`.
"""

from __future__ import annotations

import numpy as np

from ._nodes import candidate_indices as _candidate_indices, rot90 as _rot90
from .penalty import penalty_contact, uzawa_update
from .predictor_corrector import predictor_corrector
from .tool import Tool

__all__ = ["ToolContact", "tool_forces"]


def tool_forces(contact_force_on_workpiece):
    """Cutting and feed force on the tool, N per mm of thickness.

    Parameters
    ----------
    contact_force_on_workpiece : ndarray, shape (n, 2)
        Contact forces on the workpiece nodes (``PenaltyResult.force`` or
        ``CorrectorResult.force``), N.

    Returns
    -------
    (F_c, F_f) : tuple of float
        Minus the x and y sums (action–reaction). With the tool moving in −x both are positive in
        ordinary cutting: F_c resists the motion, F_f pushes the tool up.
    """
    f = np.asarray(contact_force_on_workpiece, dtype=float).reshape(-1, 2)
    # one column at a time: numpy's sum(axis=0) of an (n, 2) array loops over n rows of two
    # (105 against 6 µs at 5.3k particles: 5 % of an explicit step)
    return -float(f[:, 0].sum()), -float(f[:, 1].sum())


class ToolContact:
    """The moving rigid tool as the contact model of both integrators.

    Implements :class:`pfem_skfem.integrators.explicit.ExplicitContact` (:meth:`correction`, the
    predictor–corrector with the force acting at the start of the step, a_corr = −g n/h²) and
    :class:`pfem_skfem.integrators.implicit.ImplicitContact` (:meth:`penalty`, the penalty of Eq. 86 with its
    consistent stiffness, or with ``penetration_tol`` the augmented Lagrangian: :meth:`augment`). Both read only their arguments and the start-of-step state: the object
    holds no contact history, so a step that is cut and retried, or two integrators sharing one
    ``ToolContact``, see the same contact law. (:attr:`last` keeps the latest evaluation for
    diagnostics only.)

    Parameters
    ----------
    tool : Tool
        The tool at t = 0; the tool at time t is ``tool.position(t)`` (centre moved by −V t).
    candidates : array_like, optional
        Nodes that may touch the tool (index array or boolean mask, normally the boundary
        particles); ``None`` = all nodes. Set it again after each remesh (:meth:`set_candidates`).
    penalty_scale : float
        s in κ = s·m_node/h² (paper Eq. 86: s = 1), implicit only, > 0.
    mu : float
        Coulomb friction coefficient, ≥ 0 (0 = frictionless, the paper's case).
    tangential_scale : float
        κ_T/κ of the implicit stick spring (see :func:`penalty_contact`).
    travel : callable, optional
        ``travel(t)`` → tool travel in mm along −x at time t (s), replacing ``V t``, e.g. a smooth
        start. With it, ``tool.speed`` is ignored.
    penalty_dt : float, optional
        Time step (s) that sets the implicit penalty κ = scale·m/h²; ``None``: the step being
        taken. A driver gives its nominal step, so that a cut (halved) step does not stiffen the
        penalty 4× (that only makes the retried step harder for a node already inside).
    smoothing : float
        C¹ smoothing gap of the implicit penalty kink, mm (:func:`penalty_contact`); 0 = plain.
    kappa_min : float
        Lower bound of the implicit penalty κ per node, N/mm (:func:`penalty_contact`); 0 = none.
    kappa : float, optional
        Fixed implicit penalty κ, N/mm, for every node (replaces scale·m/h² and ``kappa_min``; the
        cutting driver sets it from the material and mesh, c·E·h_min).
    penetration_tol : float, optional
        Enables the augmented Lagrangian (implicit): the integrator repeats Newton with Uzawa
        updates of the normal multipliers (:meth:`augment`) until no contact node is farther than
        this from the tool surface, mm. ``None``: plain penalty (no multipliers).
    max_augmentations : int
        Uzawa updates allowed per step before the step counts as failed (it is then cut).
    inelastic_impact : bool
        Implicit: zero the normal velocity relative to the tool of the contact nodes at the end of
        each step (:meth:`impact_velocity`); False keeps the trapezoidal rule's reflection.

    Notes
    -----
    Friction history. Explicit: the stick trial cancels the slip of the step relative to the tool,
    measured from ``start.x`` (:func:`predictor_corrector`); nothing else is
    needed. Implicit: the elastic–plastic tangential force of :func:`penalty_contact` needs
    f_T,prev, read from ``start.contact_force`` projected on the tangent ``t = R₉₀ n`` of the
    tool at ``start.t`` (:meth:`tangential_history`), with ``x_prev = start.x`` and
    ``tool_prev = tool_at(start.t)``.

    Multipliers (augmented Lagrangian). The multipliers of a step start from the normal force of
    the start state (``start.contact_force`` projected on the tool normal, :meth:`initial_multiplier`),
    so they survive steps and remeshes (a remesh transfers the contact force like every nodal
    field) without the object holding a history: a resumed run, whose state is the checkpoint's,
    starts each step from the same multipliers as the uninterrupted one.

    Examples
    --------
    >>> import numpy as np
    >>> from pfem_skfem.fem.problem import State
    >>> contact = ToolContact(Tool(rake_angle=0.0, radius=0.0, x_c=1.0, y_c=-0.5, speed=1000.0))
    >>> s = State.initial(np.array([[0.99, 0.0], [0.5, 0.0]]), 0, 293.0)
    >>> h = 2e-5                      # the rake face x = 1 − 1000 t is at x = 0.98 at t = h
    >>> a = contact.correction(s.x, h, h, np.ones(2), s)
    >>> (a * h**2).round(12).tolist()  # moves the first node onto the face, leaves the other
    [[-0.01, 0.0], [0.0, 0.0]]
    """

    def __init__(self, tool: Tool, candidates=None, *, penalty_scale=1.0, mu=0.0,
                 tangential_scale=1.0, travel=None, penalty_dt=None, smoothing=0.0, kappa_min=0.0,
                 kappa=None, penetration_tol=None, max_augmentations=30, inelastic_impact=False):
        if not isinstance(tool, Tool):
            raise TypeError(f"tool must be a pfem_skfem.contact.tool.Tool, got {type(tool).__name__}")
        if not (np.isfinite(penalty_scale) and penalty_scale > 0):
            raise ValueError(f"penalty_scale must be > 0, got {penalty_scale!r}")
        if not (np.isfinite(mu) and mu >= 0):
            raise ValueError(f"mu must be >= 0, got {mu!r}")
        if not (np.isfinite(tangential_scale) and tangential_scale > 0):
            raise ValueError(f"tangential_scale must be > 0, got {tangential_scale!r}")
        if travel is not None and not callable(travel):
            raise TypeError("travel must be a callable travel(t) -> mm, or None")
        if penalty_dt is not None and not (np.isfinite(penalty_dt) and penalty_dt > 0):
            raise ValueError(f"penalty_dt must be > 0 s or None, got {penalty_dt!r}")
        if not (np.isfinite(smoothing) and smoothing >= 0):
            raise ValueError(f"smoothing must be >= 0 mm, got {smoothing!r}")
        if not (np.isfinite(kappa_min) and kappa_min >= 0):
            raise ValueError(f"kappa_min must be >= 0 N/mm, got {kappa_min!r}")
        if kappa is not None and not (np.isfinite(kappa) and kappa > 0):
            raise ValueError(f"kappa must be > 0 N/mm or None, got {kappa!r}")
        if penetration_tol is not None and not (np.isfinite(penetration_tol) and penetration_tol > 0):
            raise ValueError(f"penetration_tol must be > 0 mm or None, got {penetration_tol!r}")
        if int(max_augmentations) < 1:
            raise ValueError(f"max_augmentations must be >= 1, got {max_augmentations!r}")
        self.kappa = None if kappa is None else float(kappa)
        self.inelastic_impact = bool(inelastic_impact)
        self.penetration_tol = None if penetration_tol is None else float(penetration_tol)
        self.max_augmentations = int(max_augmentations)
        self.augmentations = 0         # Uzawa updates done so far (diagnostics)
        self.tool = tool
        self.penalty_scale = float(penalty_scale)
        self.mu = float(mu)
        self.tangential_scale = float(tangential_scale)
        self.travel = travel
        self.candidates = None
        self.set_candidates(candidates)
        self.last = None
        self.penalty_dt = None if penalty_dt is None else float(penalty_dt)
        self.smoothing = float(smoothing)
        self.kappa_min = float(kappa_min)

    def set_candidates(self, candidates):
        """Nodes to test from now on (index array, boolean mask or None = all); call per mesh."""
        self.candidates = None if candidates is None else np.asarray(candidates)

    def tool_at(self, t):
        """The tool at time ``t`` (s)."""
        if self.travel is None:
            return self.tool.position(t)
        return self.tool.moved(-float(self.travel(float(t))))

    # ------------------------------------------------------------------ explicit
    def correction(self, x_pred, dt, t_new, mass, start):
        """Acceleration correction a_corr (n, 2) in mm/s², see ``ExplicitContact.correction``.

        a_N = −g/dt² along the tool normal for every candidate with predicted gap g < 0 (tool at
        ``t_new``); with μ > 0 the tangential correction of :func:`predictor_corrector`
        limited to μ a_N, stopping the slip relative to the tool when it can.
        """
        kw = {}
        if self.mu > 0:
            kw = dict(x_prev=start.x, tool_prev=self.tool_at(start.t))
        res = predictor_corrector(x_pred, None, dt, self.tool_at(t_new), self.candidates, mass,
                                  mu=self.mu, **kw)
        self.last = res
        return res.a_corr

    # ------------------------------------------------------------------ implicit
    def _start_force(self, start):
        """Normal and tangential parts (n,) in N of the start state's contact force, on the tool's
        normal n and tangent t = R₉₀ n at ``start.t`` (zero where there is no force)."""
        n_nodes = len(start.x)
        fN, fT = np.zeros(n_nodes), np.zeros(n_nodes)
        F = np.asarray(start.contact_force, dtype=float)
        idx = _candidate_indices(self.candidates, n_nodes)
        idx = idx[np.any(F[idx] != 0.0, axis=1)]
        if idx.size:
            _, _, n, _ = self.tool_at(start.t).closest(start.x[idx])
            fN[idx] = np.einsum("ij,ij->i", F[idx], n)
            fT[idx] = np.einsum("ij,ij->i", F[idx], _rot90(n))
        return fN, fT

    def tangential_history(self, start):
        """Tangential contact force f_T (n,) in N of the start state, along t = R₉₀ n at start.t."""
        return self._start_force(start)[1]

    @property
    def augmented(self) -> bool:
        """True if the implicit contact is the augmented Lagrangian (``penetration_tol`` set)."""
        return self.penetration_tol is not None

    def initial_multiplier(self, start):
        """Multipliers λ (n,) in N at the start of a step: the normal force of ``start`` (zero
        where it carries none)."""
        return np.maximum(0.0, self._start_force(start)[0])

    def _evaluate(self, x, dt, t_new, mass, start, multiplier):
        kw = {}
        if self.mu > 0:
            kw = dict(x_prev=start.x, tool_prev=self.tool_at(start.t),
                      tangential_prev=self.tangential_history(start))
        h_kappa = self.penalty_dt if self.penalty_dt is not None else dt
        return penalty_contact(x, mass, h_kappa, self.tool_at(t_new), self.candidates,
                               smoothing=self.smoothing, kappa_min=self.kappa_min,
                               penalty_scale=self.penalty_scale, mu=self.mu, kappa=self.kappa,
                               tangential_scale=self.tangential_scale, multiplier=multiplier, **kw)

    def penalty(self, x, dt, t_new, mass, start, multiplier=None):
        """(force on the workpiece (n, 2) N, sparse −∂force/∂x (2n × 2n) N/mm), interleaved DOFs.

        :func:`penalty_contact` with κ = ``kappa`` or penalty_scale·m/dt², the multipliers
        ``multiplier`` (held fixed: the matrix is the exact derivative at fixed λ) and the tool at
        ``t_new``; the friction history comes from ``start`` only (see the class notes).
        """
        res = self._evaluate(x, dt, t_new, mass, start, multiplier)
        self.last = res
        return res.force, res.stiffness()

    def augment(self, x, dt, t_new, mass, start, multiplier):
        """One Uzawa update at the converged positions ``x`` of a Newton solve.

        Returns ``(converged, multiplier)``: ``converged`` if no node that carries a force is
        farther than ``penetration_tol`` from the tool (the forces of this solve are then kept, and
        the next step starts from them through its start state's contact force); otherwise the updated multipliers
        λ ← ⟨λ − κ g⟩ (:func:`uzawa_update`) for the next solve.
        """
        res = self._evaluate(x, dt, t_new, mass, start, multiplier)
        lam, violation = uzawa_update(res, multiplier)
        self.last_violation = violation
        if violation <= self.penetration_tol:
            return True, multiplier
        self.augmentations += 1
        return False, lam

    def impact_velocity(self, x, v, t_prev, t_new, contact_force):
        """Velocities (n, 2) mm/s after an inelastic impact (``inelastic_impact``), else ``v``.

        On every node that carries a contact force at ``t_new``, the normal velocity relative to the
        tool is set to zero (the tangential one is kept): the velocity update of Laursen & Love
        (2002), which makes the implicit impact inelastic like the explicit predictor–corrector's
        (there v_{n+1/2} is the velocity of the corrected position, on the tool).
        """
        if not self.inelastic_impact:
            return v
        F = np.asarray(contact_force, dtype=float)
        nodes = np.flatnonzero(np.any(F != 0.0, axis=1))
        if nodes.size == 0:
            return v
        tool = self.tool_at(t_new)
        v_tool = (tool.centre - self.tool_at(t_prev).centre) / (t_new - t_prev)
        _, _, n, _ = tool.closest(np.asarray(x, dtype=float)[nodes])
        rel = v[nodes] - v_tool
        vn = np.einsum("ij,ij->i", rel, n)
        out = np.array(v, dtype=float, copy=True)
        out[nodes] -= vn[:, None] * n
        return out

    # ------------------------------------------------------------------ output
    def forces(self, state):
        """(F_c, F_f) in N per mm thickness on the tool from ``state.contact_force`` (:func:`tool_forces`)."""
        return tool_forces(state.contact_force)

    def gaps(self, x, t):
        """Signed distance (mm) of the candidate nodes to the tool at time ``t``, and their indices."""
        idx = _candidate_indices(self.candidates, len(x))
        return self.tool_at(t).gap(np.asarray(x, dtype=float)[idx]), idx

