"""Rigid cutting tool: geometry, signed distance and closest feature (paper Sect. 6, Fig. 3).

The tool is a rigid, closed, convex body made of four features (docs/physics.md §6):

* the **rake face** (paper region III), a segment of length ``L`` leaving the tip circle at the rake
  tangent point ``T_r = (x_c − R cos θ_r, y_c + R sin θ_r)`` upwards, along
  ``t_r = (sin θ_r, cos θ_r)``; θ_r is measured from the vertical, positive = the usual positive rake
  (the face leans back, towards +x, as it rises);
* the **tip arc** (region II), radius ``R`` centred at ``c = (x_c, y_c)``, from ``T_r`` round the bottom
  to ``T_f``;
* the **flank face** (region I), a segment of length ``L`` leaving the flank tangent point
  ``T_f = (x_c + R sin θ_f, y_c − R cos θ_f)`` along ``t_f = (cos θ_f, sin θ_f)``; θ_f is measured
  from the horizontal (the clearance angle);
* a **back face** closing the body between the far ends ``P_r = T_r + L t_r`` and
  ``P_f = T_f + L t_f``. It is not in the paper (whose faces are unbounded); with the default
  ``L = 1 mm`` no workpiece particle comes near it, but it makes the signed distance exact
  everywhere.

The body lies on the +x side of the rake face and above the flank face; the workpiece is at x < tool
and the tool moves with velocity ``(−V, 0)``.

Outward normals (pointing out of the tool, into the workpiece): rake ``n_r = (−cos θ_r, sin θ_r)``,
flank ``n_f = (sin θ_f, −cos θ_f)``, arc ``(x − c)/|x − c|``. The arc spans the normal angles from
``π − θ_r`` (at ``T_r``) counter-clockwise to ``3π/2 + θ_f`` (at ``T_f``); it contains the straight
down direction because θ_f > 0, so the lowest point of the tool is ``(x_c, y_c − R)``.

Derivation of the three regions (replaces the garbled Eqs. 81–83)
-----------------------------------------------------------------
Near the tip the tool is the Minkowski sum ``W0 ⊕ B_R`` of the disk of radius R and the *sharp*
wedge ``W0`` with apex ``c`` bounded by the rays ``c + s t_r`` and ``c + s t_f`` (s ≥ 0), wedge
angle ``β = 90° − θ_r − θ_f`` (15° < β < 135° for the admissible angles). Hence, with
``u = x − c``, the signed distance to the tool is the signed distance to ``W0`` minus R, and the
closest feature of the tool is the image of the closest feature of ``W0``:

* **Region II (arc)**: the normal cone of ``W0`` at its apex, ``u·t_r < 0`` and ``u·t_f < 0``, i.e.
  the wedge at ``c`` bounded by the two normal rays ``c + s n_r`` and ``c + s n_f`` (the normals at
  the tangent points). These are the paper's lines through ``c`` (Eqs. 82b, 82c):
  ``y − y_c + cot θ_f (x − x_c) < 0`` and ``y − y_c + tan θ_r (x − x_c) < 0``. There
  ``g = |u| − R``, ``n = u/|u|``; the cone never meets the interior of ``W0``, so this holds for points
  inside the disk too.
* Everywhere else the closest feature is a face, and the rake/flank split is the line through ``c``
  along the wedge bisector ``b = (t_r + t_f)/|t_r + t_f|``: inside ``W0`` it is the medial axis (equal
  distance to both face lines); outside it runs inside region II, so it separates the rake quadrant
  ``{u·t_r ≥ 0, u·n_r ≥ 0}`` from the flank quadrant. **Region III (rake)**: ``b × u ≥ 0`` (left of the
  bisector), ``g = u·n_r − R``. **Region I (flank)**: ``b × u < 0``, ``g = u·n_f − R``. The paper's
  ``tan(π/4)`` line (Eqs. 81b, 83b) is this bisector only for θ_r = θ_f = 0.

In regions I and III the foot of the perpendicular lies at arc length ``s = u·t ≥ 0`` from the
tangent point. The finite extent is then handled exactly: for ``s > L`` the closest point of the face
is its end vertex, and the back face competes through ``min`` (outside) / ``max`` of the negative
depths (inside). Because the body is convex, this is the exact signed distance; the tests check it
against a brute-force closest point on a densely sampled outline.
"""

from __future__ import annotations

import dataclasses
import math
from enum import IntEnum
from functools import lru_cache

import numba
import numpy as np

__all__ = ["Region", "Tool"]


class Region(IntEnum):
    """Closest tool feature, numbered as the paper's regions (Fig. 3)."""

    FLANK = 1  #: region I
    ARC = 2  #: region II, the tip circle (a single vertex if R = 0)
    RAKE = 3  #: region III
    BACK = 4  #: closing face of the finite body (not in the paper)


def _check_range(name, value, lo, hi, unit, lo_open=True, hi_open=True):
    """Raise ValueError naming ``name`` unless ``value`` lies in the stated interval."""
    value = float(value)
    ok_lo = value > lo if lo_open else value >= lo
    ok_hi = value < hi if hi_open else value <= hi
    if not (math.isfinite(value) and ok_lo and ok_hi):
        interval = f"{'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"
        raise ValueError(f"{name} must be in {interval} {unit}, got {value!r}")
    return value


@dataclasses.dataclass(frozen=True)
class Tool:
    """Rigid orthogonal-cutting tool (rake line, tip arc, flank line; paper Sect. 6).

    Parameters
    ----------
    rake_angle : float
        Rake angle θ_r in degrees, from the vertical, positive = usual positive rake; in (−45, 45).
    flank_angle : float
        Flank (clearance) angle θ_f in degrees, from the horizontal; in (0, 30).
    radius : float
        Tip radius R in mm, ≥ 0 (0 = sharp tool).
    x_c, y_c : float
        Tip-circle centre in mm at this tool's reference time (see :meth:`position`).
    speed : float
        Cutting speed V ≥ 0 in mm/s; the tool velocity is ``(−V, 0)``.
    length : float
        Length L > 0 in mm of the rake and flank faces, measured from the tangent points.

    Raises
    ------
    ValueError
        For an angle, radius, speed or length outside its range, or a non-finite centre.

    Notes
    -----
    Instances are immutable; :meth:`position` and :meth:`moved` return translated copies.
    The module docstring derives the regions used by :meth:`closest`.

    Examples
    --------
    >>> tool = Tool.from_cut(0.5, 0.1, x_tip=1.9, radius=0.025, speed=1000.0)
    >>> g, region, n, q = tool.closest([[1.9, 0.39], [1.85, 0.45]])
    >>> [round(float(v), 12) for v in g], [Region(r).name for r in region]
    ([0.01, 0.025], ['ARC', 'RAKE'])
    >>> tool.position(1e-4).lowest_point.round(12).tolist()
    [1.8, 0.4]
    """

    rake_angle: float = 0.0
    flank_angle: float = 5.0
    radius: float = 0.025
    x_c: float = 0.0
    y_c: float = 0.0
    speed: float = 0.0
    length: float = 1.0

    def __post_init__(self):
        # object.__setattr__ because the dataclass is frozen; normalising to float once here keeps
        # numpy scalars or ints from leaking into the geometry.
        for name, lo, hi, unit, lo_open, hi_open in (
            ("rake_angle", -45.0, 45.0, "degrees", True, True),
            ("flank_angle", 0.0, 30.0, "degrees", True, True),
            ("radius", 0.0, math.inf, "mm", False, True),
            ("speed", 0.0, math.inf, "mm/s", False, True),
            ("length", 0.0, math.inf, "mm", True, True),
        ):
            object.__setattr__(
                self, name, _check_range(name, getattr(self, name), lo, hi, unit, lo_open, hi_open)
            )
        for name in ("x_c", "y_c"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"{name} must be a finite coordinate in mm, got {value!r}")
            object.__setattr__(self, name, value)

    # ------------------------------------------------------------------ construction / motion
    @classmethod
    def from_cut(cls, height, depth_of_cut, x_tip, rake_angle=0.0, flank_angle=5.0, radius=0.025,
                 speed=0.0, length=1.0):
        """Tool whose lowest point ``(x_tip, y_c − R)`` sits at ``y = H − d``.

        Parameters
        ----------
        height : float
            Workpiece height H in mm (> 0); the free surface is y = H.
        depth_of_cut : float
            Depth of cut d in mm, in (0, H).
        x_tip : float
            x of the lowest point of the tool (= x_c) in mm.
        rake_angle, flank_angle, radius, speed, length
            As in :class:`Tool`.

        Returns
        -------
        Tool
        """
        height = _check_range("height", height, 0.0, math.inf, "mm")
        d = _check_range("depth_of_cut", depth_of_cut, 0.0, height, "mm (0 < d < height)")
        return cls(rake_angle=rake_angle, flank_angle=flank_angle, radius=radius, x_c=float(x_tip),
                   y_c=height - d + float(radius), speed=speed, length=length)

    def moved(self, dx, dy=0.0):
        """Copy translated by ``(dx, dy)`` mm."""
        x_c, y_c = self.x_c + float(dx), self.y_c + float(dy)
        if not (math.isfinite(x_c) and math.isfinite(y_c)):
            raise ValueError(f"moved tool centre must be finite, got ({x_c!r}, {y_c!r})")
        # the other parameters were validated when this tool was built: a translated copy skips
        # __post_init__ (the explicit scheme moves the tool every step, ~1e5 times per run)
        new = object.__new__(Tool)
        new.__dict__.update(self.__dict__, x_c=x_c, y_c=y_c)
        return new

    def position(self, t):
        """The tool ``t`` seconds after this one: centre moved by ``(−V t, 0)`` mm."""
        return self.moved(-self.speed * float(t))

    # ------------------------------------------------------------------ derived geometry
    @property
    def velocity(self):
        """Rigid velocity ``(−V, 0)`` in mm/s, shape (2,)."""
        return np.array([-self.speed, 0.0])

    @property
    def centre(self):
        """Tip-circle centre ``(x_c, y_c)`` in mm, shape (2,)."""
        return np.array([self.x_c, self.y_c])

    @property
    def lowest_point(self):
        """Lowest point of the tool ``(x_c, y_c − R)`` in mm."""
        return np.array([self.x_c, self.y_c - self.radius])

    def frame(self):
        """Unit vectors and points of the geometry.

        Returns
        -------
        dict
            ``n_r, t_r, n_f, t_f`` (outward normals and face directions away from the tip),
            ``b`` (interior wedge bisector), ``T_r, T_f`` (tangent points), ``P_r, P_f`` (far face
            ends), ``n_b`` (outward normal of the back face), all shape (2,), lengths in mm.
        """
        tr, tf = math.radians(self.rake_angle), math.radians(self.flank_angle)
        c, R, L = self.centre, self.radius, self.length
        n_r = np.array([-math.cos(tr), math.sin(tr)])
        t_r = np.array([math.sin(tr), math.cos(tr)])
        n_f = np.array([math.sin(tf), -math.cos(tf)])
        t_f = np.array([math.cos(tf), math.sin(tf)])
        b = (t_r + t_f) / np.linalg.norm(t_r + t_f)
        T_r, T_f = c + R * n_r, c + R * n_f
        P_r, P_f = T_r + L * t_r, T_f + L * t_f
        d = P_r - P_f
        n_b = np.array([d[1], -d[0]]) / np.linalg.norm(d)  # right of P_f→P_r: outline is CCW
        return dict(n_r=n_r, t_r=t_r, n_f=n_f, t_f=t_f, b=b, T_r=T_r, T_f=T_f, P_r=P_r, P_f=P_f,
                    n_b=n_b)

    @property
    def tangent_points(self):
        """``(T_f, T_r)``: flank and rake tangent points (Eqs. 84, 85), mm."""
        f = self.frame()
        return f["T_f"], f["T_r"]

    def outline(self, n_arc=64):
        """Closed counter-clockwise polyline of the tool, shape (k, 2) mm, for plots and output.

        Order: ``P_r`` → rake → ``T_r`` → arc → ``T_f`` → flank → ``P_f`` (→ back to ``P_r``).
        """
        f = self.frame()
        phi = np.linspace(math.pi - math.radians(self.rake_angle),
                          1.5 * math.pi + math.radians(self.flank_angle), n_arc)
        arc = self.centre + self.radius * np.column_stack([np.cos(phi), np.sin(phi)])
        return np.vstack([f["P_r"], arc, f["P_f"]])

    # ------------------------------------------------------------------ closest point
    def closest(self, points):
        """Signed distance, closest feature, outward normal and closest point (compiled).

        One compiled loop over the points (≈ 20× faster than the vectorized numpy definition,
        ``tests/tool_oracle.py``, which ``tests/test_tool.py`` holds it equal to, to round-off).

        Parameters
        ----------
        points : array_like, shape (..., 2)
            Query points in mm.

        Returns
        -------
        g : ndarray, shape (...)
            Signed distance in mm: > 0 outside the tool, < 0 inside (penetration).
        region : ndarray of int, shape (...)
            :class:`Region` value of the closest feature.
        normal : ndarray, shape (..., 2)
            Unit outward normal of the tool (from the tool into the workpiece) at the closest point;
            ``x = q + g n``. At a convex vertex (face end, or the tip of a sharp tool) it is the
            direction from the vertex to the point. It is the gradient of ``g``.
        q : ndarray, shape (..., 2)
            Closest point on the tool surface in mm.
        """
        X = np.ascontiguousarray(points, dtype=float)
        shape = X.shape[:-1]
        X = X.reshape(-1, 2)
        m = X.shape[0]
        g, region, n = np.empty(m), np.empty(m, dtype=np.int64), np.empty((m, 2))
        _closest_kernel(X, self._geometry(), self.x_c, self.y_c, g, region, n)
        q = X - g[:, None] * n
        return g.reshape(shape), region.reshape(shape), n.reshape(shape + (2,)), q.reshape(shape + (2,))

    def _geometry(self) -> np.ndarray:
        """Frame vectors relative to the centre, packed for :func:`_closest_kernel` (cached)."""
        return _packed_geometry(self.rake_angle, self.flank_angle, self.radius, self.length)

    def gap(self, points):
        """Signed distance only (mm), see :meth:`closest`."""
        return self.closest(points)[0]

    def distance_to_polygon(self, vertices, *, refinements: int = 14, samples: int = 32) -> float:
        """True distance (mm) between the tool and a convex polygon it does not contain.

        The signed distance to a convex body is a convex function along any segment, so its
        minimum over each polygon edge is found by repeatedly sampling ``samples + 1`` points and
        zooming on the neighbours of the smallest (each pass shrinks the bracket by
        ``samples / 2``; 14 passes of 32 reach round-off). For two separated convex bodies the
        smallest of these minima is their distance; a value ≤ 0 means they touch or overlap (its
        magnitude is then not a penetration depth).

        Parameters
        ----------
        vertices : array_like, shape (k, 2)
            Polygon vertices in mm, in order (closed implicitly).

        Returns
        -------
        float
            Distance in mm (≤ 0 if the bodies touch or overlap).
        """
        P = np.asarray(vertices, dtype=float)
        best = math.inf
        for a, b in zip(P, np.roll(P, -1, axis=0)):
            lo, hi = 0.0, 1.0
            for _ in range(refinements):
                s = np.linspace(lo, hi, samples + 1)
                g = self.gap(a + s[:, None] * (b - a))
                k = int(np.argmin(g))
                best = min(best, float(g[k]))
                lo, hi = s[max(k - 1, 0)], s[min(k + 1, samples)]
        return best

@lru_cache(maxsize=64)
def _packed_geometry(rake_angle, flank_angle, radius, length) -> np.ndarray:
    """[R, L, t_r, t_f, b, n_r, n_f, P_r − c, P_f − c, n_b] (19 floats) of :meth:`Tool.frame`,
    the points relative to the tip centre (a moved tool shares them)."""
    f = Tool(rake_angle=rake_angle, flank_angle=flank_angle, radius=radius, length=length).frame()
    out = np.concatenate([[radius, length], f["t_r"], f["t_f"], f["b"], f["n_r"], f["n_f"],
                          f["P_r"], f["P_f"], f["n_b"]])
    out.flags.writeable = False
    return out


@numba.njit(cache=True)
def _closest_kernel(X, geo, xc, yc, g_out, region_out, n_out):
    """Per point, the branches of the numpy definition (``tests/tool_oracle.py``; same formulas,
    same order)."""
    R, L = geo[0], geo[1]
    trx, try_, tfx, tfy, bx, by = geo[2], geo[3], geo[4], geo[5], geo[6], geo[7]
    nrx, nry, nfx, nfy = geo[8], geo[9], geo[10], geo[11]
    # face ends in absolute coordinates: centre + (P − c) rounds like the reference's T + L t
    prx, pry, pfx, pfy = xc + geo[12], yc + geo[13], xc + geo[14], yc + geo[15]
    nbx, nby = geo[16], geo[17]
    segx, segy = prx - pfx, pry - pfy
    seg_len2 = math.hypot(segx, segy) ** 2
    for i in range(X.shape[0]):
        x, y = X[i, 0], X[i, 1]
        ux, uy = x - xc, y - yc
        ur = ux * trx + uy * try_
        uf = ux * tfx + uy * tfy
        if ur < 0.0 and uf < 0.0:
            r = math.hypot(ux, uy)
            g, nx, ny, reg = r - R, ux / r, uy / r, 2
        else:
            if bx * uy - by * ux >= 0.0:
                fx, fy, s, px, py, reg = nrx, nry, ur, prx, pry, 3
            else:
                fx, fy, s, px, py, reg = nfx, nfy, uf, pfx, pfy, 1
            g, nx, ny = ux * fx + uy * fy - R, fx, fy
            if s > L and g > 0.0:
                dvx, dvy = x - px, y - py
                dist = math.hypot(dvx, dvy)
                g = dist
                if dist > 0.0:
                    nx, ny = dvx / dist, dvy / dist
        # back face: signed distance to its line, clamped distance to the segment
        g_line = (x - pfx) * nbx + (y - pfy) * nby
        inside = g < 0.0 and g_line < 0.0
        s_b = min(max(((x - pfx) * segx + (y - pfy) * segy) / seg_len2, 0.0), 1.0)
        dbx, dby = x - (pfx + s_b * segx), y - (pfy + s_b * segy)
        d_b = math.hypot(dbx, dby)
        if not inside and (d_b < g or g < 0.0):
            g, reg = d_b, 4
            if d_b > 0.0:
                nx, ny = dbx / d_b, dby / d_b
            else:
                nx, ny = nbx, nby
        elif inside and g_line > g:
            g, nx, ny, reg = g_line, nbx, nby, 4
        g_out[i] = g
        region_out[i] = reg
        n_out[i, 0] = nx
        n_out[i, 1] = ny
