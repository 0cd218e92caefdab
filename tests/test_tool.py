"""Tool geometry against a brute-force closest point on a densely sampled outline."""

import math

import numpy as np
import pytest
from matplotlib.path import Path
from scipy.spatial import cKDTree

from pfem_skfem.contact import Region, Tool
from tool_oracle import closest_reference

N_SAMPLES = 200_000


def sampled_outline(tool):
    """Dense samples of each feature, built from the docs/physics.md §6 formulas (not from Tool.frame)."""
    tr, tf = math.radians(tool.rake_angle), math.radians(tool.flank_angle)
    xc, yc, R, L = tool.x_c, tool.y_c, tool.radius, tool.length
    T_r = np.array([xc - R * math.cos(tr), yc + R * math.sin(tr)])
    T_f = np.array([xc + R * math.sin(tf), yc - R * math.cos(tf)])
    P_r = T_r + L * np.array([math.sin(tr), math.cos(tr)])
    P_f = T_f + L * np.array([math.cos(tf), math.sin(tf)])
    s = np.linspace(0.0, 1.0, N_SAMPLES)[:, None]
    phi = np.linspace(math.pi - tr, 1.5 * math.pi + tf, N_SAMPLES)
    feats = {
        Region.RAKE: T_r + s * (P_r - T_r),
        Region.ARC: np.column_stack([xc + R * np.cos(phi), yc + R * np.sin(phi)]),
        Region.FLANK: T_f + s * (P_f - T_f),
        Region.BACK: P_f + s * (P_r - P_f),
    }
    # Polygon for the independent inside test: a coarser arc (chord sagitta ≤ R·1e-9) keeps
    # point-in-polygon cheap.
    polygon = np.vstack([P_r, feats[Region.ARC][:: N_SAMPLES // 20_000], feats[Region.ARC][-1], P_f])
    spacing = max(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) for p in feats.values())
    return feats, polygon, spacing


def brute_force(tool, pts):
    feats, polygon, spacing = sampled_outline(tool)
    dists, idx = [], []
    for pts_f in feats.values():
        # (collinear samples make the default balanced, compact tree very slow to query)
        d, i = cKDTree(pts_f, balanced_tree=False, compact_nodes=False).query(pts)
        dists.append(d)
        idx.append(i)
    dists = np.array(dists)
    order = np.argsort(dists, axis=0)
    best = order[0]
    cols = np.arange(len(pts))
    keys = list(feats)
    region = np.array([int(keys[k]) for k in best])
    q = np.array([feats[keys[k]][idx[k][j]] for j, k in enumerate(best)])
    d = dists[best, cols]
    margin = dists[order[1], cols] - d
    inside = Path(polygon).contains_points(pts)
    g = np.where(inside, -d, d)
    return g, region, q, margin, spacing, inside


TOOLS = [
    Tool(rake_angle=0.0, flank_angle=5.0, radius=0.025),
    Tool(rake_angle=20.0, flank_angle=10.0, radius=0.05, x_c=0.3, y_c=-0.2),
    Tool(rake_angle=-30.0, flank_angle=25.0, radius=0.01),
    Tool(rake_angle=-10.0, flank_angle=5.0, radius=0.0),
    Tool(rake_angle=15.0, flank_angle=3.0, radius=0.0, length=0.3),
]


@pytest.mark.parametrize("tool", TOOLS, ids=lambda t: f"rake{t.rake_angle:g}_R{t.radius:g}")
def test_closest_matches_brute_force(tool):
    rng = np.random.default_rng(1)
    # Around the tip (inside and outside) plus a few around the whole body, incl. the far ends.
    near = tool.centre + rng.uniform(-0.12, 0.12, size=(3000, 2))
    far = tool.centre + rng.uniform(-0.4, 1.6 * tool.length, size=(1000, 2))
    pts = np.vstack([near, far])
    g, region, n, q = tool.closest(pts)
    g_bf, region_bf, q_bf, margin, spacing, inside = brute_force(tool, pts)
    # Sampling error of the brute force: ≤ spacing²/(8|g|) for a smooth feature, ≤ spacing/2 at worst.
    tol = np.minimum(spacing**2 / (8 * np.maximum(np.abs(g), 1e-12)), spacing / 2) + 1e-12
    assert np.all(np.abs(g - g_bf) <= tol + 1e-12)
    assert np.max(np.abs(g - g_bf)[np.abs(g) > 1e-3]) < 1e-6
    # Signed distance sign from an independent point-in-polygon test.
    clear = np.abs(g) > 1e-8
    assert np.array_equal(g[clear] < 0, inside[clear])
    # Closest point, region and normal where the closest feature is unambiguous.
    assert np.all(np.linalg.norm(q - q_bf, axis=1) <= spacing)
    sure = margin > 1e-5
    assert np.array_equal(region[sure], region_bf[sure])
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-14)
    big = np.abs(g) > 2e-3
    n_bf = (pts[big] - q_bf[big]) / g_bf[big, None]
    assert np.max(np.linalg.norm(n[big] - n_bf, axis=1)) < 5e-3
    # x = q + g n exactly, and q lies on the tool surface.
    np.testing.assert_allclose(q + g[:, None] * n, pts, atol=1e-14)
    assert np.max(np.abs(tool.gap(q))) < 1e-13


def test_regions_face_normals_and_tip():
    tool = Tool(rake_angle=10.0, flank_angle=5.0, radius=0.02)
    tr, tf = math.radians(10.0), math.radians(5.0)
    n_r = np.array([-math.cos(tr), math.sin(tr)])
    n_f = np.array([math.sin(tf), -math.cos(tf)])
    T_f, T_r = tool.tangent_points
    pts = np.array([T_r + 0.01 * n_r + 0.1 * np.array([math.sin(tr), math.cos(tr)]),
                    T_f + 0.01 * n_f + 0.1 * np.array([math.cos(tf), math.sin(tf)]),
                    tool.lowest_point - [0.0, 0.01]])
    g, region, n, _ = tool.closest(pts)
    np.testing.assert_allclose(g, 0.01, atol=1e-15)
    assert list(region) == [Region.RAKE, Region.FLANK, Region.ARC]
    np.testing.assert_allclose(n, [n_r, n_f, [0.0, -1.0]], atol=1e-15)
    # Scalar point, and a grid shape, are preserved.
    assert np.ndim(tool.closest([0.0, -0.5])[0]) == 0
    assert tool.closest(np.zeros((3, 4, 2)))[2].shape == (3, 4, 2)


def test_from_cut_motion_and_velocity():
    tool = Tool.from_cut(0.5, 0.1, x_tip=1.9, rake_angle=0.0, flank_angle=5.0, radius=0.025,
                         speed=1000.0)
    np.testing.assert_allclose(tool.lowest_point, [1.9, 0.4])
    # The lowest point is the lowest point of the outline.
    assert tool.outline(4001)[:, 1].min() >= 0.4 - 1e-15
    later = tool.position(1e-4)
    np.testing.assert_allclose(later.centre, tool.centre + [-0.1, 0.0])
    np.testing.assert_allclose(tool.velocity, [-1000.0, 0.0])
    assert tool.moved(0.2, 0.1).centre.tolist() == pytest.approx([2.1, 0.525])
    # Frozen.
    with pytest.raises(Exception):
        tool.radius = 1.0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(radius=-0.01), "radius"),
        (dict(rake_angle=45.0), "rake_angle"),
        (dict(rake_angle=-50.0), "rake_angle"),
        (dict(flank_angle=0.0), "flank_angle"),
        (dict(flank_angle=30.0), "flank_angle"),
        (dict(length=0.0), "length"),
        (dict(length=-1.0), "length"),
        (dict(speed=-1.0), "speed"),
        (dict(x_c=float("nan")), "x_c"),
    ],
)
def test_validation_names_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name) as err:
        Tool(**kwargs)
    assert "must be in" in str(err.value) or "finite" in str(err.value)


def test_from_cut_validation():
    with pytest.raises(ValueError, match="depth_of_cut"):
        Tool.from_cut(0.5, 0.6, 0.0)
    with pytest.raises(ValueError, match="height"):
        Tool.from_cut(-0.5, 0.1, 0.0)


@pytest.mark.parametrize("tool", TOOLS, ids=lambda t: f"rake{t.rake_angle:g}_R{t.radius:g}")
def test_compiled_closest_equals_numpy_reference(tool):
    """The compiled closest point (the default) is the numpy definition to round-off, in every
    region: around the tip, beyond the face ends, near and inside the back face, and moved."""
    rng = np.random.default_rng(7)
    for t in (tool, tool.moved(-1.234567, 0.1)):
        pts = np.vstack([t.centre + rng.uniform(-0.12, 0.12, size=(4000, 2)),
                         t.centre + rng.uniform(-0.4, 1.6 * t.length, size=(4000, 2)),
                         closest_reference(t, t.centre + rng.uniform(-0.1, 1.2, (500, 2)))[3]])
        g, region, n, q = t.closest(pts)
        g_ref, region_ref, n_ref, q_ref = closest_reference(t, pts)
        # coordinates are O(1) mm: round-off of the face ends and of the dot products is a few ulp
        np.testing.assert_allclose(g, g_ref, rtol=0, atol=1e-14)
        np.testing.assert_allclose(q, q_ref, rtol=0, atol=1e-14)
        # a normal from a vertex is a difference of O(1) coordinates divided by the distance |g|:
        # its round-off is ~1e-16/|g|
        clear = np.abs(g_ref) > 1e-9
        err = np.linalg.norm(n - n_ref, axis=1)[clear]
        assert np.all(err <= 1e-14 + 1e-14 / np.abs(g_ref[clear]))
        # the region differs only in a tie: beyond a face end both that face and the back face
        # have their closest point at the shared vertex P_r or P_f (equal distances; round-off
        # picks one)
        f = t.frame()
        differ = region != region_ref
        at_end = np.minimum(np.linalg.norm(q - f["P_r"], axis=1), np.linalg.norm(q - f["P_f"], axis=1))
        assert np.all(at_end[differ] < 1e-12)
        assert np.mean(differ) < 0.1
        assert g.shape == (len(pts),) and region.dtype.kind == "i"
    # shapes: one point, and a (k, m, 2) block
    assert np.shape(tool.closest([0.0, 0.0])[0]) == ()
    assert tool.closest(np.zeros((3, 4, 2)))[2].shape == (3, 4, 2)
