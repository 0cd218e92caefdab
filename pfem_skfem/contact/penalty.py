"""Penalty and augmented-Lagrangian contact of the implicit scheme and its consistent stiffness.

The paper's penalty (Eq. 86, docs/physics.md §6) makes the contact force a function of κ, and with
κ = m/h² of the time step; the augmented Lagrangian (Simo & Laursen 1992) adds per-node multipliers
λ updated between Newton solves (:func:`uzawa_update`) until the gap is within a tolerance, so the
force is that of the constraint whatever κ.

Conventions of the whole contact package: ``x`` nodal positions (mm), shape (n, 2); ``g`` signed
distance to the tool (mm, :meth:`pfem_skfem.contact.tool.Tool.closest`), **negative = penetration**;
``n`` the unit normal out of the tool into the workpiece; ``t = R₉₀ n = (−n_y, n_x)`` the tangent (on
the rake face it points down the face, towards the tip); forces are the forces **on the workpiece**
in N per mm of thickness (plane strain); ``candidates`` the nodes to test (index array, boolean mask
of length n, or ``None`` for all). Coulomb friction is an extension (the paper's cases are
frictionless): ``mu = 0`` by default does no tangential work at all.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse

from ._nodes import candidate_indices as _candidate_indices, check_step_and_friction, outer as _outer, rot90 as _rot90
from .tool import Region, Tool

__all__ = ["PenaltyResult", "penalty_contact", "blocks_to_sparse", "uzawa_update"]


def blocks_to_sparse(nodes, blocks, n_nodes, dofs=None):
    """Assemble per-node 2×2 blocks into a sparse (2 n_nodes)×(2 n_nodes) CSR matrix.

    Parameters
    ----------
    nodes : ndarray of int, shape (k,)
        Node of each block (a node appears at most once).
    blocks : ndarray, shape (k, 2, 2)
        ``blocks[j, a, b]`` couples component a of node ``nodes[j]`` with its component b.
    n_nodes : int
        Number of nodes n.
    dofs : ndarray of int, shape (2, n), optional
        DOF of component a of node i, e.g. ``basis.nodal_dofs`` of a scikit-fem vector P1 basis.
        Default: interleaved, ``dofs[a, i] = 2 i + a``.

    Returns
    -------
    scipy.sparse.csr_matrix
    """
    nodes = np.asarray(nodes, dtype=np.intp)
    if dofs is None:
        d = np.vstack([2 * nodes, 2 * nodes + 1])
    else:
        d = np.asarray(dofs)[:, nodes]
    rows = np.broadcast_to(d.T[:, :, None], blocks.shape).ravel()
    cols = np.broadcast_to(d.T[:, None, :], blocks.shape).ravel()
    return scipy.sparse.coo_matrix((blocks.ravel(), (rows, cols)),
                                   shape=(2 * n_nodes, 2 * n_nodes)).tocsr()



@dataclasses.dataclass
class PenaltyResult:
    """Output of :func:`penalty_contact`.

    Attributes
    ----------
    force : ndarray, shape (n, 2)
        Contact force on the workpiece nodes, N (zero for nodes not in contact).
    nodes : ndarray of int, shape (k,)
        Nodes in contact (g < 0).
    blocks : ndarray, shape (k, 2, 2)
        Contact stiffness ``K = −∂F/∂x`` of each contact node, N/mm (only the node's own 2×2 block
        is non-zero: the tool is rigid). Add it to the Newton matrix of a residual
        ``R = f_int − f_ext − F_contact``.
    gap, normal, region : ndarray, shapes (k,), (k, 2), (k,)
        Signed distance (mm), outward tool normal and :class:`~pfem_skfem.contact.tool.Region` of the
        contact nodes.
    tangential : ndarray, shape (n,)
        Tangential force state along ``t = R₉₀ n`` in N after this evaluation (zero off contact).
        Store it as ``tangential_prev`` when the step converges. All zero if ``mu = 0``.
    stick : ndarray of bool, shape (k,)
        Stick (True) or slip (False) for the contact nodes (all True if ``mu = 0``).
    kappa, pressure : ndarray, shape (k,)
        Penalty κ (N/mm) and normal force magnitude P (N, > 0) of the contact nodes.
    n_nodes : int
        Total number of nodes n.
    """

    force: np.ndarray
    nodes: np.ndarray
    blocks: np.ndarray
    gap: np.ndarray
    normal: np.ndarray
    region: np.ndarray
    tangential: np.ndarray
    stick: np.ndarray
    kappa: np.ndarray
    pressure: np.ndarray
    n_nodes: int

    def stiffness(self, dofs=None):
        """Sparse ``K = −∂F/∂x``, shape (2n, 2n), see :func:`blocks_to_sparse` for ``dofs``."""
        return blocks_to_sparse(self.nodes, self.blocks, self.n_nodes, dofs)


def penalty_contact(x, mass, h, tool: Tool, candidates=None, *, penalty_scale=1.0, mu=0.0,
                    tangential_scale=1.0, x_prev=None, tool_prev: Tool | None = None,
                    tangential_prev=None, smoothing=0.0, kappa_min=0.0, kappa=None,
                    multiplier=None):
    """Penalty (or augmented-Lagrangian) contact force and its consistent linearization.

    Normal part, for each node with ``z = λ − κ g > 0``::

        F_N = P n,  P = ⟨λ − κ g⟩  (pushes the node out of the tool)
        κ   = s m / h²             (paper Eq. 86, s = penalty_scale = 1 by default), or ``kappa``

    With the multiplier λ = 0 (default) this is the plain penalty of Eq. 86 (P = −κg at g < 0, zero
    at g ≥ 0). With λ > 0 it is the augmented Lagrangian of Simo & Laursen (1992): λ is held
    fixed during a Newton solve and updated between solves by :func:`uzawa_update`
    (λ ← ⟨λ − κ g⟩) until every contact node is within a tolerance of the tool surface; the
    converged force is then that of the constraint g = 0, whatever κ. In the formulas below
    ``κ`` stands for −dP/dg (= κ r'(z) with smoothing).

    Linearization (``g`` and ``n`` both depend on x; ``∂g/∂x = n``; on a flat face ``∂n/∂x = 0``; on the
    arc ``n = (x − c)/r`` with ``r = |x − c| = R + g`` so ``∂n/∂x = (I − n⊗n)/r = t⊗t/r``)::

        K_N = −∂F_N/∂x = κ n⊗n + (κ g / r)(I − n⊗n)

    The curvature term is negative (g < 0): the force direction turns with the node, which softens
    the tangential direction. Flat faces have 1/r = 0.

    Coulomb friction (optional, ``mu > 0``): the tangential force is a scalar ``f_T`` along ``t``,
    from an elastic-predictor / return-mapping on the tangential trial force::

        Δg_T    = t · [(x − x_prev) − (c − c_prev)]      relative slip increment of the step (mm)
        f_trial = f_T,prev − κ_T Δg_T,  κ_T = tangential_scale · κ
        stick  if |f_trial| ≤ μ κ |g|:  f_T = f_trial
        slip   otherwise:               f_T = μ κ |g| sign(f_trial)

    with linearization (``k = 1/r`` on the arc, 0 on faces; ``∂t/∂x = −k n⊗t``)::

        stick: K_T =  κ_T (1 − k n·Δx_rel) t⊗t + k f_T n⊗t
        slip:  K_T =  μ κ sign(f_trial) t⊗n + k f_T n⊗t          (non-symmetric)

    The state ``f_T,prev`` is carried in the local basis t, which is continuous along the tool
    surface, so it transports correctly round the arc.

    Parameters
    ----------
    x : ndarray, shape (n, 2)
        Current nodal positions (Newton iterate at t_{n+1}), mm.
    mass : ndarray, shape (n,)
        Lumped nodal masses, t (tonne). κ = m/h² is then in N/mm.
    h : float
        Time step, s.
    tool : Tool
        Tool at t_{n+1}.
    candidates : array_like, optional
        Nodes to test (see module docstring).
    penalty_scale : float
        Multiplier s of the paper's κ = m/h².
    mu : float
        Coulomb friction coefficient (0 = frictionless, the paper's case).
    tangential_scale : float
        κ_T / κ.
    x_prev : ndarray, shape (n, 2)
        Positions at t_n (needed if mu > 0).
    tool_prev : Tool
        Tool at t_n (needed if mu > 0).
    tangential_prev : ndarray, shape (n,), optional
        Tangential force state at t_n in N (``PenaltyResult.tangential`` of the last converged step);
        zeros by default.
    kappa_min : float
        Lower bound of κ per node, N/mm. κ = scale·m/h² falls with the square of the step, so a
        slow cut at the same steps per mm (1 m/s: h = 4e-7 s) gets a penalty 100× softer than at
        10 m/s and loses particles through the tool; a bound from the material's stiffness
        (E × a length) keeps the penetration at the level of the fast cuts. 0: no bound.
    smoothing : float
        Width g0 (mm) of a one-sided C¹ blend of the kink of P = ⟨z⟩, z = λ − κ g: with
        w = κ g0, P = z²/(2w) on 0 < z < w and z − w/2 above. It never acts where z ≤ 0 (at λ = 0:
        never at positive gap, so it does not enlarge the tool). 0 (default): plain.
    kappa : float, optional
        Penalty κ in N/mm for every node, replacing scale·m/h² and ``kappa_min`` (the augmented
        scheme sets it from the material and mesh: κ = c·E·h_min).
    multiplier : ndarray, shape (n,), optional
        Normal contact multiplier λ per node, N (augmented Lagrangian); zeros by default.

    Returns
    -------
    PenaltyResult
    """
    x = np.asarray(x, dtype=float)
    n_nodes = len(x)
    check_step_and_friction(h, mu, x_prev, tool_prev)
    if kappa_min < 0:
        raise ValueError(f"kappa_min must be >= 0 N/mm, got {kappa_min!r}")
    if kappa is not None and not kappa > 0:
        raise ValueError(f"kappa must be > 0 N/mm, got {kappa!r}")
    idx = _candidate_indices(candidates, n_nodes)
    g, region, n, _ = tool.closest(x[idx])
    g0 = float(smoothing)
    if kappa is None:
        kap = np.maximum(penalty_scale * np.asarray(mass, dtype=float)[idx] / h**2, kappa_min)
    else:
        kap = np.full(idx.size, float(kappa))
    lam = np.zeros(idx.size) if multiplier is None else np.asarray(multiplier, dtype=float)[idx]
    z = lam - kap * g
    act = z > 0.0
    nodes, g, region, n, kappa, z = idx[act], g[act], region[act], n[act], kap[act], z[act]
    t = _rot90(n)
    # Curvature of the contact feature: only the arc is curved (r = R + g > 0 for active nodes).
    k = np.where(region == Region.ARC, 1.0 / np.maximum(tool.radius + g, 1e-300), 0.0)
    nn, tt = _outer(n, n), _outer(t, t)

    # normal force magnitude P (N, > 0) and dP/dg: ⟨z⟩, or with smoothing g0 > 0 its one-sided C¹
    # blend z²/(2w) on 0 < z < w = κ g0 (zero with zero slope at z = 0, z − w/2 and slope 1 at w)
    if g0 > 0.0:
        w = kappa * g0
        blend = z < w
        p = np.where(blend, z**2 / (2.0 * w), z - 0.5 * w)
        dp = -kappa * np.where(blend, z / w, 1.0)
    else:
        p, dp = z, -kappa
    force_nodes = p[:, None] * n
    # K = −∂(P n)/∂x = −P' n⊗n − P ∂n/∂x, ∂n/∂x = k t⊗t
    blocks = (-dp)[:, None, None] * nn + (-p * k)[:, None, None] * tt
    tangential = np.zeros(n_nodes)
    stick = np.ones(len(nodes), dtype=bool)

    if mu > 0:
        fT_prev = (np.zeros(n_nodes) if tangential_prev is None
                   else np.asarray(tangential_prev, dtype=float))[nodes]
        dx_rel = (x[nodes] - np.asarray(x_prev, dtype=float)[nodes]) - (tool.centre - tool_prev.centre)
        kT = tangential_scale * kappa
        f_trial = fT_prev - kT * np.einsum("ij,ij->i", t, dx_rel)
        limit = mu * p
        # the stick spring stays a penalty (κ_T = scale·κ): the tangential constraint is not
        # augmented, which is consistent with Coulomb's law as a regularized stick
        stick = np.abs(f_trial) <= limit
        sgn = np.sign(f_trial)
        fT = np.where(stick, f_trial, limit * sgn)
        nt, tn = _outer(n, t), _outer(t, n)
        K_stick = (kT * (1.0 - k * np.einsum("ij,ij->i", n, dx_rel)))[:, None, None] * tt
        K_slip = (-mu * dp * sgn)[:, None, None] * tn
        blocks = blocks + np.where(stick[:, None, None], K_stick, K_slip) + (k * fT)[:, None, None] * nt
        force_nodes = force_nodes + fT[:, None] * t
        tangential[nodes] = fT

    force = np.zeros_like(x)
    force[nodes] = force_nodes
    return PenaltyResult(force=force, nodes=nodes, blocks=blocks, gap=g, normal=n, region=region,
                         tangential=tangential, stick=stick, kappa=kappa, pressure=p,
                         n_nodes=n_nodes)


def uzawa_update(result: PenaltyResult, multiplier=None):
    """Uzawa update of the normal multipliers after a converged Newton solve (Simo & Laursen 1992).

    λ ← ⟨λ − κ g⟩ on the contact nodes of ``result`` (the evaluation at the converged positions),
    zero elsewhere (a node off the active set has g ≥ λ/κ, so its update is 0). The update uses the
    unsmoothed bracket, so its fixed point is g = 0 on every node that keeps a force.

    Parameters
    ----------
    result : PenaltyResult
        :func:`penalty_contact` at the converged positions with the multipliers ``multiplier``.
    multiplier : ndarray, shape (n,), optional
        The multipliers λ of that evaluation, N (zeros if None).

    Returns
    -------
    (multiplier, violation) : (ndarray, shape (n,), float)
        The updated λ (N) and the constraint violation of ``result``: the largest |g| (mm) over
        the nodes that carry a force (a penetration, or a push at a positive gap).
    """
    lam_old = np.zeros(result.n_nodes) if multiplier is None else np.asarray(multiplier, dtype=float)
    lam = np.zeros(result.n_nodes)
    nodes = result.nodes
    lam[nodes] = np.maximum(0.0, lam_old[nodes] - result.kappa * result.gap)
    violation = float(np.max(np.abs(result.gap))) if nodes.size else 0.0
    return lam, violation

