"""The numpy definition of the tool's closest point, kept as the oracle of the compiled
:meth:`pfem_skfem.contact.Tool.closest` (``tests/test_tool.py`` holds the two equal to round-off)."""

import math

import numpy as np

from pfem_skfem.contact import Region


def closest_reference(self, points):  # self: a pfem_skfem.contact.Tool
    """(g, region, normal, q) of ``points`` (mm) as :meth:`pfem_skfem.contact.Tool.closest`
    returns them (its docstring: signs, regions, the normal at a vertex), in vectorized numpy."""
    X = np.asarray(points, dtype=float)
    shape = X.shape[:-1]
    X = X.reshape(-1, 2)
    f = self.frame()
    R, L = self.radius, self.length
    u = X - self.centre
    ur, uf = u @ f["t_r"], u @ f["t_f"]
    arc = (ur < 0.0) & (uf < 0.0)
    rake = ~arc & (f["b"][0] * u[:, 1] - f["b"][1] * u[:, 0] >= 0.0)
    flank = ~arc & ~rake

    g = np.empty(len(X))
    n = np.empty_like(X)
    region = np.where(arc, int(Region.ARC), np.where(rake, int(Region.RAKE), int(Region.FLANK)))

    # Region II: radial distance to the tip circle. ur < 0 guarantees |u| > 0.
    r = np.hypot(u[arc, 0], u[arc, 1])
    g[arc] = r - R
    n[arc] = u[arc] / r[:, None]

    # Regions III / I: distance to the face line; the foot is at s = u·t ≥ 0 from the tangent
    # point, so only the far end (s > L) needs clamping.
    for mask, nf, s_all, P in ((rake, f["n_r"], ur, f["P_r"]), (flank, f["n_f"], uf, f["P_f"])):
        g[mask] = u[mask] @ nf - R
        n[mask] = nf
        beyond = mask & (s_all > L) & (u @ nf - R > 0.0)
        # Outside beyond the face end the closest point of this face is its end vertex. (Inside
        # the rounded wedge beyond the end, the back face is closer and wins below.)
        dv = X[beyond] - P
        dist = np.hypot(dv[:, 0], dv[:, 1])
        g[beyond] = dist
        # dist = 0 only for the vertex itself (round-off puts it "beyond"): keep the face normal.
        n[beyond] = np.where((dist > 0.0)[:, None], dv / np.where(dist > 0.0, dist, 1.0)[:, None], nf)

    # Back face: signed distance to its line, and clamped distance to the segment.
    P_f, P_r, n_b = f["P_f"], f["P_r"], f["n_b"]
    seg = P_r - P_f
    seg_len = np.linalg.norm(seg)
    g_line = (X - P_f) @ n_b
    inside = (g < 0.0) & (g_line < 0.0)
    s_b = np.clip((X - P_f) @ seg / seg_len**2, 0.0, 1.0)
    qb = P_f + s_b[:, None] * seg
    db_vec = X - qb
    d_b = np.hypot(db_vec[:, 0], db_vec[:, 1])

    # Outside: the nearest of the two candidates. The (g < 0) & (g_line ≥ 0) points lie in the
    # wedge beyond the back face: their face candidate is not a distance, so the back face wins.
    out_back = ~inside & ((d_b < g) | (g < 0.0))
    # Inside: depth below the back face smaller than below the tip features.
    in_back = inside & (g_line > g)
    with np.errstate(invalid="ignore", divide="ignore"):
        # A point exactly on the back face has no direction to it: use the face normal.
        nb_out = np.where((d_b > 0.0)[:, None], db_vec / d_b[:, None], n_b)
    g = np.where(out_back, d_b, np.where(in_back, g_line, g))
    n = np.where(out_back[:, None], nb_out, np.where(in_back[:, None], n_b, n))
    region = np.where(out_back | in_back, int(Region.BACK), region)

    q = X - g[:, None] * n
    return g.reshape(shape), region.reshape(shape), n.reshape(shape + (2,)), q.reshape(shape + (2,))

