"""Initial particle clouds and meshes for tests, tutorials and scenes.

All meshes are returned as ``points`` (nnodes, 2) in mm and counter-clockwise ``triangles``
(nelem, 3), the layout of docs/ARCHITECTURE.md.
"""

from __future__ import annotations

import numpy as np

__all__ = ["rectangle", "edge_nodes", "distort"]


def rectangle(lx: float, ly: float, nx: int, ny: int, *, origin=(0.0, 0.0),
              diagonal: str = "crossed") -> tuple[np.ndarray, np.ndarray]:
    """Structured triangulation of the rectangle [x0, x0+lx] × [y0, y0+ly].

    Parameters
    ----------
    lx, ly
        Side lengths (mm), > 0.
    nx, ny
        Number of cells along x and y, >= 1.
    diagonal
        ``"right"`` (every cell split along the same diagonal), ``"alternate"`` (alternating
        diagonals, a less anisotropic pattern) or ``"crossed"`` (a centre node per cell, 4
        triangles: the pattern that least over-constrains nearly incompressible P1 flow).
    """
    if not (lx > 0 and ly > 0):
        raise ValueError(f"lx and ly must be > 0, got {lx}, {ly}")
    if nx < 1 or ny < 1:
        raise ValueError(f"nx and ny must be >= 1, got {nx}, {ny}")
    if diagonal not in ("right", "alternate", "crossed"):
        raise ValueError(f"diagonal must be 'right', 'alternate' or 'crossed', got {diagonal!r}")
    xs = origin[0] + np.linspace(0.0, lx, nx + 1)
    ys = origin[1] + np.linspace(0.0, ly, ny + 1)
    X, Y = np.meshgrid(xs, ys, indexing="xy")
    points = np.column_stack([X.ravel(), Y.ravel()])
    node = lambda i, j: j * (nx + 1) + i  # noqa: E731
    tris = []
    centres = []
    for j in range(ny):
        for i in range(nx):
            a, b, c, d = node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)
            if diagonal == "crossed":
                m = points.shape[0] + len(centres)
                centres.append(0.25 * (points[a] + points[b] + points[c] + points[d]))
                tris += [(a, b, m), (b, c, m), (c, d, m), (d, a, m)]
            elif diagonal == "right" or (i + j) % 2 == 0:
                tris += [(a, b, c), (a, c, d)]
            else:
                tris += [(a, b, d), (b, c, d)]
    if centres:
        points = np.vstack([points, np.array(centres)])
    return points, np.array(tris, dtype=np.int64)


def edge_nodes(points: np.ndarray, side: str, *, tol: float = 1e-9) -> np.ndarray:
    """Indices of the nodes on one side of the bounding box: ``left``, ``right``, ``bottom``, ``top``."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    col, val = {"left": (0, lo[0]), "right": (0, hi[0]), "bottom": (1, lo[1]), "top": (1, hi[1])}[side]
    return np.flatnonzero(np.abs(points[:, col] - val) <= tol * max(1.0, abs(val)) + tol)


def distort(points: np.ndarray, amplitude: float, seed: int = 0) -> np.ndarray:
    """Randomly move the interior nodes of a mesh by up to ``amplitude`` (mm) in each direction."""
    rng = np.random.default_rng(seed)
    out = points.copy()
    lo, hi = points.min(axis=0), points.max(axis=0)
    tol = 1e-9 * max(1.0, float(np.abs(hi - lo).max()))
    interior = np.all((points > lo + tol) & (points < hi - tol), axis=1)
    out[interior] += rng.uniform(-amplitude, amplitude, size=(int(interior.sum()), 2))
    return out
