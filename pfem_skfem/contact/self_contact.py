"""Self-contact of the workpiece: one part of its boundary touching another (a curled chip landing
on the uncut surface, paper Sect. 7.4).

The PFEM boundary is carried from mesh to mesh as oriented segments (:mod:`pfem_skfem.pfem.boundary`),
so two parts of it that meet are never glued by the remeshing; nothing stops them from passing
through each other either. This module finds boundary particles that face another part of the
boundary (node-to-segment pairs) and enforces the contact between them:

* :func:`facing_pairs` — the candidate pairs: a boundary node and a boundary segment closer than a
  search radius, not neighbours along the boundary, whose outward normals face each other;
* :func:`closest_facing_gap` — the smallest such distance, for the driver's detection (a run that
  does not model self-contact stops when it falls below h_min);
* :class:`SelfContact` — the contact model of both integrators with the tool's contact inside it:
  the explicit correction is a momentum-conserving predictor–corrector (the node and the segment's
  two end nodes are moved apart along the segment normal, in inverse proportion to their masses,
  until the node is a skin ``g_skin`` outside the segment), the implicit one a penalty
  κ⟨g_skin − g⟩ between the node and the segment, with the stiffness of fixed normal and
  projection (the geometric terms are left out: Newton stays convergent, at a linear rate while a
  pair is active).

Why a skin and not g = 0: a particle that lies exactly on a segment would split it at the next
constrained triangulation (Triangle takes it as a vertex of the segment), which glues the chip to
the workpiece. A skin of 0.1 h_min keeps the two parts apart by much less than an element while the
remesh still sees two boundaries.

Conventions: segments ``(2, nseg)`` with the domain on the left of ``a -> b``, so the outward
normal of a segment is its direction turned by −90°; positions ``(n, 2)`` in mm; forces in N (per
mm of thickness); the gap g of a pair is the distance of the node from the segment's line along
the segment's outward normal (positive outside). The pair forces sum to zero: the contact is
internal to the workpiece and does not change the force on the tool.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse
from scipy.spatial import cKDTree

__all__ = ["FacingPairs", "SelfContact", "closest_facing_gap", "facing_pairs"]

#: outward normals facing each other: n_node · n_segment below this (cos 120°). A concave corner
#: of the boundary (the chip root's elbow, ~90°) is not contact; a chip curled back onto the
#: surface (normals nearly opposite) is.
FACING_COS = -0.5


@dataclasses.dataclass
class FacingPairs:
    """Node-to-segment pairs of facing boundary parts.

    Attributes
    ----------
    node : ndarray of int, shape (k,)
        Boundary node of each pair.
    a, b : ndarray of int, shape (k,)
        End nodes of the pair's segment (domain on the left of a -> b).
    """

    node: np.ndarray
    a: np.ndarray
    b: np.ndarray

    def __len__(self) -> int:
        return int(self.node.size)


def _outward(x, a, b):
    """Unit outward normals (k, 2) and lengths (k,) of segments a -> b (domain on the left)."""
    d = x[b] - x[a]
    length = np.hypot(d[:, 0], d[:, 1])
    n = np.stack([d[:, 1], -d[:, 0]], axis=1) / np.maximum(length, 1e-300)[:, None]
    return n, length


def _neighbourhood(segments: np.ndarray, nnodes: int) -> tuple[np.ndarray, np.ndarray]:
    """(previous, next) boundary node of every node along its loop (−1 off the boundary)."""
    prev = np.full(nnodes, -1, dtype=np.intp)
    nxt = np.full(nnodes, -1, dtype=np.intp)
    nxt[segments[0]] = segments[1]
    prev[segments[1]] = segments[0]
    return prev, nxt


def facing_pairs(x: np.ndarray, segments: np.ndarray, radius: float, *, hops: int = 2) -> FacingPairs:
    """Boundary node–segment pairs closer than ``radius`` whose parts of the boundary face each other.

    A pair counts when the node's closest point on the segment is within ``radius`` (mm), the
    segment is not one of the node's own or of its neighbours up to ``hops`` nodes along the
    boundary, and the outward normals face each other (node normal · segment normal <
    :data:`FACING_COS`; the node normal is the mean of its two segments' normals).

    Parameters
    ----------
    x : ndarray, shape (n, 2)
        Positions, mm.
    segments : ndarray of int, shape (2, nseg)
        Oriented boundary segments.
    radius : float
        Search distance, mm.
    hops : int
        Neighbours along the boundary whose segments are never paired with a node.

    Returns
    -------
    FacingPairs
    """
    x = np.asarray(x, dtype=float)
    segments = np.asarray(segments, dtype=np.intp)
    a, b = segments
    n_seg, length = _outward(x, a, b)
    prev, nxt = _neighbourhood(segments, x.shape[0])
    nodes = np.unique(segments)
    node_normal = np.zeros((x.shape[0], 2))
    np.add.at(node_normal, a, n_seg)
    np.add.at(node_normal, b, n_seg)
    node_normal /= np.maximum(np.hypot(node_normal[:, 0], node_normal[:, 1]), 1e-300)[:, None]
    tree = cKDTree(0.5 * (x[a] + x[b]))
    reach = radius + 0.5 * float(length.max(initial=0.0))
    lists = tree.query_ball_point(x[nodes], reach)
    counts = np.fromiter((len(l) for l in lists), dtype=np.intp, count=len(lists))
    if counts.sum() == 0:
        empty = np.zeros(0, dtype=np.intp)
        return FacingPairs(empty, empty, empty)
    pi = np.repeat(nodes, counts)
    ps = np.fromiter((j for l in lists for j in l), dtype=np.intp, count=int(counts.sum()))
    # the node's own neighbourhood along the boundary is never contact
    near = np.stack([pi] + [np.zeros_like(pi)] * (2 * hops), axis=0)
    fwd, back = pi.copy(), pi.copy()
    for h in range(hops):
        fwd = np.where(fwd >= 0, nxt[np.maximum(fwd, 0)], -1)
        back = np.where(back >= 0, prev[np.maximum(back, 0)], -1)
        near[1 + 2 * h], near[2 + 2 * h] = fwd, back
    own = np.any((a[ps][None, :] == near) | (b[ps][None, :] == near), axis=0)
    facing = np.einsum("ij,ij->i", node_normal[pi], n_seg[ps]) < FACING_COS
    keep = ~own & facing
    pi, ps = pi[keep], ps[keep]
    d = _distance(x, pi, a[ps], b[ps])[0]
    keep = d < radius
    return FacingPairs(pi[keep], a[ps][keep], b[ps][keep])


def _distance(x, node, a, b, *, clip=True):
    """(distance to the segment (k,), projection ξ (k,), signed gap along the outward normal (k,),
    outward normal (k, 2)) of nodes from segments a -> b; ξ clipped to [0, 1] unless ``clip`` is
    False (the distance is always to the segment)."""
    n, length = _outward(x, a, b)
    d = x[b] - x[a]
    r = x[node] - x[a]
    raw = np.einsum("ij,ij->i", r, d) / np.maximum(length, 1e-300) ** 2
    xi = np.clip(raw, 0.0, 1.0)
    rel = r - xi[:, None] * d
    return np.hypot(rel[:, 0], rel[:, 1]), (xi if clip else raw), np.einsum("ij,ij->i", r, n), n


def closest_facing_gap(x: np.ndarray, segments: np.ndarray, radius: float):
    """The closest pair of facing boundary parts within ``radius`` mm, or None.

    Returns
    -------
    (distance mm, node, (a, b)) or None
    """
    pairs = facing_pairs(x, segments, radius)
    if not len(pairs):
        return None
    d = _distance(np.asarray(x, dtype=float), pairs.node, pairs.a, pairs.b)[0]
    k = int(np.argmin(d))
    return float(d[k]), int(pairs.node[k]), (int(pairs.a[k]), int(pairs.b[k]))


def _active(x, pairs: FacingPairs, skin: float):
    """The pairs closer than the skin whose node projects onto the segment (ends included: two
    meshes whose nodes face each other exactly touch vertex to vertex), one per node (its deepest):
    (node, a, b, ξ, gap, normal)."""
    if not len(pairs):
        return None
    _, xi, g, n = _distance(x, pairs.node, pairs.a, pairs.b, clip=False)
    on = (g < skin) & (xi >= -1e-9) & (xi <= 1.0 + 1e-9)
    xi = np.clip(xi, 0.0, 1.0)
    if not np.any(on):
        return None
    idx = np.flatnonzero(on)
    idx = idx[np.lexsort((g[idx], pairs.node[idx]))]
    first = np.r_[True, pairs.node[idx][1:] != pairs.node[idx][:-1]]
    idx = idx[first]
    return pairs.node[idx], pairs.a[idx], pairs.b[idx], xi[idx], g[idx], n[idx]


class SelfContact:
    """Self-contact of the workpiece boundary beside the tool's contact, for both integrators.

    Wraps the tool's contact model (``inner``, a :class:`~pfem_skfem.contact.ToolContact` or None):
    :meth:`correction` and :meth:`penalty` add the self-contact of this mesh's boundary to the
    tool's; everything else is the inner model's. Built once per mesh (the segments are the mesh's).

    Parameters
    ----------
    inner : ToolContact or None
        The tool's contact.
    segments : ndarray of int, shape (2, nseg)
        Boundary segments of the current mesh.
    h_min : float
        Critical distance of the mesh, mm: the skin is ``skin_hmin·h_min`` and pairs are searched
        within ``search_hmin·h_min``.
    kappa : float
        Implicit penalty, N/mm (the driver gives the tool's c·E·h_min).
    skin_hmin, search_hmin : float
        Skin and search radius in units of h_min.
    refresh_every : int
        Steps between two searches for candidate pairs (the search is the expensive part; pairs
        farther than the search radius cannot close it in so few steps). Counted from the first
        step on this mesh, so a run resumed from a remesh finds the same pairs.

    Attributes
    ----------
    last_force : ndarray, shape (n, 2)
        Self-contact forces of the latest evaluation, N (their sum is zero).
    active_pairs, max_penetration
        Diagnostics: pairs in contact at the latest evaluation, deepest gap below the skin (mm).
    """

    def __init__(self, inner, segments, h_min: float, *, kappa: float = 0.0, skin_hmin: float = 0.1,
                 search_hmin: float = 2.0, refresh_every: int = 25):
        if not (np.isfinite(h_min) and h_min > 0):
            raise ValueError(f"h_min must be > 0 mm, got {h_min!r}")
        if not (0.0 < skin_hmin < search_hmin):
            raise ValueError(f"need 0 < skin_hmin < search_hmin, got {skin_hmin!r}, {search_hmin!r}")
        self.inner = inner
        self.segments = np.ascontiguousarray(segments, dtype=np.intp)
        self.skin = skin_hmin * h_min
        self.radius = search_hmin * h_min
        self.kappa = float(kappa)
        self.refresh_every = int(refresh_every)
        self._pairs = None
        self._age = 0
        self._tool_force = None
        self.last_force = None
        self.active_pairs = 0
        self.max_penetration = 0.0

    def _candidates(self, x_start):
        if self._pairs is None or self._age >= self.refresh_every:
            self._pairs = facing_pairs(x_start, self.segments, self.radius)
            self._age = 0
        self._age += 1
        return self._pairs

    # ------------------------------------------------------------------ explicit
    def correction(self, x_pred, dt, t_new, mass, start):
        """The tool's acceleration correction plus the self-contact one, (n, 2) mm/s².

        Each active pair (node closer than the skin to a facing segment, after the tool's
        correction) gets a normal impulse λ that moves the node out and the segment's end nodes
        in, a_i = λ n/m_i, a_a = −(1−ξ) λ n/m_a, a_b = −ξ λ n/m_b, with λ chosen so that the gap
        becomes the skin: λ = (g_skin − g)/(h² (1/m_i + (1−ξ)²/m_a + ξ²/m_b)). Σ m a = 0: momentum
        is conserved. Pairs are corrected one after the other (Gauss–Seidel), twice, since a
        segment node may belong to several pairs.
        """
        a_corr = (self.inner.correction(x_pred, dt, t_new, mass, start) if self.inner is not None
                  else np.zeros_like(x_pred))
        pairs = self._candidates(start.x)
        self.active_pairs, self.last_force = 0, None
        if not len(pairs):
            return a_corr
        h2 = dt * dt
        x = x_pred + h2 * a_corr
        act = _active(x, pairs, self.skin)
        if act is None:
            return a_corr
        node, a, b, xi, g, _ = act
        self.active_pairs = int(node.size)
        self.max_penetration = max(self.max_penetration, float(np.max(self.skin - g)))
        m = np.asarray(mass, dtype=float)
        a_self = np.zeros_like(x_pred)
        for _sweep in range(2):
            for i, ia, ib, s in zip(node, a, b, xi):
                _, _, g_now, n_now = _distance(x, np.array([i]), np.array([ia]), np.array([ib]))
                if g_now[0] >= self.skin:
                    continue
                n_vec = n_now[0]
                lam = (self.skin - g_now[0]) / (h2 * (1 / m[i] + (1 - s) ** 2 / m[ia] + s ** 2 / m[ib]))
                for j, w in ((i, 1.0), (ia, -(1 - s)), (ib, -s)):
                    da = w * lam * n_vec / m[j]
                    a_self[j] += da
                    x[j] += h2 * da
        self.last_force = m[:, None] * a_self
        return a_corr + a_self

    # ------------------------------------------------------------------ implicit
    def penalty(self, x, dt, t_new, mass, start, multiplier=None):
        """(tool + self-contact force on the workpiece (n, 2) N, sparse −∂force/∂x), interleaved DOFs.

        Each active pair carries P = κ (g_skin − g) along the segment's outward normal n: +P n on
        the node, −(1−ξ) P n and −ξ P n on the segment's ends; its stiffness is κ wwᵀ ⊗ nnᵀ with
        w = (1, −(1−ξ), −ξ), the derivative at fixed n and ξ.
        """
        x = np.asarray(x, dtype=float)
        if self.inner is not None:
            force, K = self.inner.penalty(x, dt, t_new, mass, start, multiplier)
        else:
            force, K = np.zeros_like(x), scipy.sparse.csr_matrix((2 * len(x), 2 * len(x)))
        self._tool_force = force
        self.active_pairs, self.last_force = 0, np.zeros_like(x)
        act = _active(x, self._candidates(start.x), self.skin)
        if act is None:
            return force, K
        node, a, b, xi, g, n = act
        self.active_pairs = int(node.size)
        self.max_penetration = max(self.max_penetration, float(np.max(self.skin - g)))
        P = self.kappa * (self.skin - g)
        w = np.stack([np.ones_like(xi), -(1 - xi), -xi], axis=1)             # (k, 3)
        nodes3 = np.stack([node, a, b], axis=1)                              # (k, 3)
        f_self = np.zeros_like(x)
        np.add.at(f_self, nodes3.ravel(), (w[:, :, None] * (P[:, None] * n)[:, None, :]).reshape(-1, 2))
        self.last_force = f_self
        # K[(j, c), (k, d)] = κ w_j w_k n_c n_d
        blocks = self.kappa * (w[:, :, None, None, None] * w[:, None, :, None, None]
                               * n[:, None, None, :, None] * n[:, None, None, None, :])  # (k,3,3,2,2)
        dof = 2 * nodes3[:, :, None] + np.arange(2)[None, None, :]                  # (k, 3, 2)
        rows = np.broadcast_to(dof[:, :, None, :, None], blocks.shape).ravel()
        cols = np.broadcast_to(dof[:, None, :, None, :], blocks.shape).ravel()
        Ks = scipy.sparse.coo_matrix((blocks.ravel(), (rows, cols)), shape=K.shape).tocsr()
        return force + f_self, K + Ks

    def impact_velocity(self, x, v, t_prev, t_new, contact_force):
        """The tool's velocity update on the tool's own contact force only (the self-contact
        forces of the state's contact force are taken out: they do not touch the tool)."""
        if self.inner is None or not hasattr(self.inner, "impact_velocity"):
            return v
        tool_force = getattr(self, "_tool_force", None)
        if tool_force is None or np.shape(tool_force) != np.shape(contact_force):
            tool_force = contact_force
        return self.inner.impact_velocity(x, v, t_prev, t_new, tool_force)

    def __getattr__(self, name):
        # augmented, initial_multiplier, augment, forces, gaps, ... are the tool's
        if name == "inner":
            raise AttributeError(name)
        if self.inner is None:
            raise AttributeError(name)
        return getattr(self.inner, name)
