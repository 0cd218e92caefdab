"""PNG plots of a run: force history, fields on the mesh, the mesh itself.

matplotlib Agg for the forces, the mesh and (by default) the fields, with axes in mm; pyvista
off-screen on request, with a matplotlib fallback where no OpenGL context can be created. Units: mm, N/mm (forces per mm of thickness),
and those of :data:`~pfem_skfem.io.frame_fields.FIELDS`.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .frame_fields import FIELDS, frame_fields, vec3
from .force_log import read_forces
from .signal import steady_value

__all__ = ["cutting_zone", "DIVERGING", "plot_field_data", "plot_fields", "plot_forces", "plot_mesh"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # never needs a display; a no-op if Agg is already active
    import matplotlib.pyplot as plt

    return plt


def plot_forces(csv_path, png_path, window=None, paper=None, *, paper_label="paper",
                title=None, max_points=50_000):
    """Force history plot (paper Fig. 15 style): raw faint, filtered bold, steady window shaded.

    Parameters
    ----------
    csv_path : str or Path
        A :class:`ForceLog` file.
    png_path : str or Path
        Output PNG.
    window : tuple of float, optional
        Steady travel window ``(a, b)`` in mm: shaded, and the mean forces in it (raw samples, the
        definition of the run summary) are shown in the legend and returned.
    paper : dict, optional
        Reference values in N/mm, keys ``"Fc"`` and/or ``"Ff"``, drawn as dashed lines labelled
        ``"<paper_label> F_c = … N/mm"``.
    paper_label : str
        Label prefix of the reference lines.
    title : str, optional
        Axes title.
    max_points : int
        Raw curves are decimated to at most this many points (explicit runs log ~10⁵–10⁶ steps;
        the decimated raw curve is only a faint backdrop).

    Returns
    -------
    dict
        ``{"Fc": mean, "Ff": mean}`` over the window (N per mm of thickness, from the raw columns),
        or {} without a window.
    """
    plt = _pyplot()
    d = read_forces(csv_path)
    s = d["travel_mm"]
    stride = max(1, int(math.ceil(len(s) / max_points)))
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    steady = {}
    if window is not None and len(s):
        ax.axvspan(*window, color="0.85", zorder=0, label=f"steady window {window[0]:g}–{window[1]:g} mm")
        try:
            # the raw samples, as the run summary does: a causal filter lags by about its
            # wavelength, which biases the mean of a window near the start of a short run
            fc, ff = steady_value(s, np.column_stack([d["Fc_N_per_mm"], d["Ff_N_per_mm"]]), window)
            steady = {"Fc": float(fc), "Ff": float(ff)}
        except ValueError as err:
            warnings.warn(f"plot_forces: {err}", stacklevel=2)
    for key, label, color in (("Fc", "F_c (cutting)", "tab:blue"), ("Ff", "F_f (feed)", "tab:red")):
        ax.plot(s[::stride], d[f"{key}_N_per_mm"][::stride], color=color, alpha=0.25, lw=0.6)
        lab = label + (f", steady {steady[key]:.1f} N/mm" if key in steady else "")
        ax.plot(s, d[f"{key}_filtered_N_per_mm"], color=color, lw=2.0, label=lab)
        if paper and key in paper:
            ax.axhline(paper[key], color=color, ls="--", lw=1.2,
                       label=f"{paper_label} {label.split()[0]} = {paper[key]:g} N/mm")
    ax.set_xlabel("tool travel [mm]")
    ax.set_ylabel("force per unit thickness [N/mm]")
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(png_path)
    plt.close(fig)
    return steady


#: fields with a sign that means something: drawn with a diverging map centred at zero
DIVERGING = frozenset({"pressure", "stress_xx", "stress_yy", "stress_xy", "stress_zz"})


def _field_values(point_data, cell_data, name):
    """(values, location) of a named field; vectors are shown by magnitude."""
    if name in point_data:
        v, loc = np.asarray(point_data[name]), "point"
    elif name in cell_data:
        v, loc = np.asarray(cell_data[name]), "cell"
    else:
        raise KeyError(f"unknown field {name!r}; known: {sorted(FIELDS)}")
    if v.ndim == 2:
        v = np.linalg.norm(v, axis=1)
    return v, loc


def cutting_zone(tool, depth, *, ahead=5.0, behind=3.0, below=2.0, above=5.0):
    """Box ``(xmin, xmax, ymin, ymax)`` in mm around the tool tip, in depths of cut ``depth``.

    The tool moves in −x: the chip and the primary shear zone lie ahead of the tip (−x) and above
    it, the machined surface behind it. The default box is 8 d wide and 7 d high.

    Parameters
    ----------
    tool : pfem_skfem.contact.tool.Tool
        The tool at the frame's time.
    depth : float
        Depth of cut d, mm (> 0).
    ahead, behind, below, above : float
        Extent of the box from the tool's lowest point, in units of d.

    Examples
    --------
    >>> from pfem_skfem.contact import Tool
    >>> cutting_zone(Tool.from_cut(0.5, 0.1, x_tip=1.0), 0.1)
    (0.5, 1.3, 0.2, 0.9)
    """
    d = float(depth)
    if not d > 0.0:
        raise ValueError(f"depth of cut must be > 0 mm, got {depth!r}")
    cx, cy = map(float, tool.lowest_point)
    return tuple(round(v, 12) for v in (cx - ahead * d, cx + behind * d, cy - below * d,
                                        cy + above * d))


def _estimated_depth(points, tool):
    """Depth of cut read off the mesh: the free surface far ahead of the tool minus its tip."""
    cx, cy = map(float, tool.lowest_point)
    x0 = float(points[:, 0].min())
    ahead = points[points[:, 0] < x0 + 0.5 * (cx - x0)]
    if len(ahead) == 0:
        return None
    d = float(ahead[:, 1].max()) - cy
    return d if d > 0.0 else None


def _zoom_box(points, tool, zoom, depth=None):
    """(xmin, xmax, ymin, ymax) in mm from ``zoom``: None (whole mesh), ``"auto"`` (the cutting
    zone given a tool, else the whole mesh), a 4-tuple, or a half-width (mm) of a square centred
    on the tool tip."""
    if isinstance(zoom, str):
        if zoom != "auto":
            raise ValueError(f"zoom must be None, 'auto', a half-width or a box, got {zoom!r}")
        d = None if tool is None else (depth or _estimated_depth(points, tool))
        if d is None:
            return _zoom_box(points, None, None)
        return cutting_zone(tool, d)
    if zoom is None:
        lo, hi = points.min(axis=0), points.max(axis=0)
        pad = 0.02 * float(np.max(hi - lo))
        return lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad
    if np.ndim(zoom) == 0:
        if tool is None:
            raise ValueError("a scalar zoom (half-width around the tool tip) needs the tool")
        cx, cy = tool.lowest_point
        w = float(zoom)
        return cx - w, cx + w, cy - w, cy + w
    x0, x1, y0, y1 = map(float, zoom)
    return x0, x1, y0, y1


def _clim(values, loc, points, triangles, box, centred=False):
    """Colour range over what is visible in the box (so a zoom is not washed out by the far
    field); symmetric about zero if ``centred``, over the 1st–99th percentile."""
    xy = points if loc == "point" else points[triangles].mean(axis=1)
    x0, x1, y0, y1 = box
    vis = (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
    v = values[vis] if np.any(vis) else values
    lo, hi = float(np.min(v)), float(np.max(v))
    if centred:
        # a pressure spike at the tool tip (one node, several times the rest) would wash the map
        # out: the range is the 1st-99th percentile, symmetric (the caption gives the extremes)
        m = float(np.max(np.abs(np.percentile(v, [1.0, 99.0]))))
        lo, hi = -m, m
    if hi <= lo:
        hi = lo + max(1.0, abs(lo)) * 1e-6
    return lo, hi


def plot_fields(state, triangles, png_path, fields=("von_mises", "temperature", "eps_p_rate",
                                                    "pressure"),
                tool=None, zoom="auto", *, depth=None, backend="matplotlib", title=None,
                cmap="turbo", panel_size=(700, 520)):
    """Field panels like the paper's Figs. 5–17: one panel per field, colour bar with units.

    The fields of ``state`` (:func:`~pfem_skfem.io.frame_fields.frame_fields`) drawn by
    :func:`plot_field_data`; the parameters are those of :func:`plot_field_data`.

    Returns
    -------
    str
        The backend used.
    """
    pd, cd = frame_fields(state, triangles)
    return plot_field_data(state.x, triangles, pd, cd, png_path, fields, tool, zoom, depth=depth,
                           backend=backend, title=title, cmap=cmap, panel_size=panel_size)


def plot_field_data(points, triangles, point_data, cell_data, png_path,
                    fields=("von_mises", "temperature", "eps_p_rate", "pressure"), tool=None,
                    zoom="auto", *, depth=None, backend="matplotlib", title=None, cmap="turbo",
                    panel_size=(700, 520)):
    """Field panels from named arrays (a state's, or a saved frame's read back with meshio).

    Parameters
    ----------
    points : ndarray, shape (n, 2) or (n, 3)
        Node positions, mm (a z column is ignored).
    triangles : ndarray, shape (nelem, 3)
        Connectivity.
    point_data, cell_data : dict of str -> ndarray
        Fields by name (cell arrays plain (nelem,) arrays); vectors are shown by magnitude.
    png_path : str or Path
        Output PNG.
    fields : sequence of str
        Names to draw; their units come from :data:`FIELDS`. Signed stresses and the pressure
        (:data:`DIVERGING`) use a blue–red map centred at zero.
    tool : pfem_skfem.contact.tool.Tool, optional
        Drawn as a grey body with a black outline: pass the tool at the frame's time,
        ``tool0.position(t)``.
    zoom : "auto", None, float or (xmin, xmax, ymin, ymax)
        ``"auto"``: the cutting zone around the tool tip (:func:`cutting_zone`, 8 d × 7 d; whole
        mesh without a tool); None: whole mesh; a half-width (mm) around the tool tip; an
        explicit box (mm). The colour range covers what is visible.
    depth : float, optional
        Depth of cut d (mm) for ``zoom="auto"``; read off the mesh if not given.
    backend : {"matplotlib", "pyvista", "auto"}
        ``"matplotlib"`` (default): ``tripcolor`` with axes in mm and a scale bar. ``"pyvista"``
        renders off-screen (no axes); ``"auto"`` tries pyvista and falls back to matplotlib with a
        warning if no rendering context can be created (or the image comes back blank).
    title : str, optional
        Figure title (e.g. time and travel).
    cmap : str
        Colour map of the fields without a sign.
    panel_size : (int, int)
        Pixels per panel.

    Returns
    -------
    str
        The backend used.
    """
    points = np.asarray(points, dtype=float)[:, :2]
    triangles = np.asarray(triangles, dtype=np.int64)
    box = _zoom_box(points, tool, zoom, depth)
    panels = []
    for name in fields:
        v, loc = _field_values(point_data, cell_data, name)
        loc_, unit, label = FIELDS.get(name, (loc, "?", name))
        centred = name in DIVERGING
        panels.append(dict(name=name, values=v, loc=loc, unit=unit, label=label,
                           clim=_clim(v, loc, points, triangles, box, centred),
                           vmax=float(np.max(v)), vmin=float(np.min(v)),
                           cmap="RdBu_r" if centred else cmap))
    outline = None if tool is None else np.asarray(tool.outline())
    if backend not in ("auto", "pyvista", "matplotlib"):
        raise ValueError(f"backend must be 'auto', 'pyvista' or 'matplotlib', got {backend!r}")
    if backend in ("auto", "pyvista"):
        try:
            _plot_fields_pyvista(points, triangles, panels, outline, box, png_path, title,
                                 panel_size)
            return "pyvista"
        except Exception as err:  # no OpenGL context, VTK build without off-screen support, ...
            if backend == "pyvista":
                raise
            warnings.warn(f"plot_fields: pyvista off-screen rendering failed ({err!r}); "
                          "falling back to matplotlib tripcolor", stacklevel=2)
    _plot_fields_matplotlib(points, triangles, panels, outline, box, png_path, title, panel_size)
    return "matplotlib"


def _extremes(pan):
    """Panel caption: the extreme that matters (both for a signed field), of this frame only (the
    summary's ``max_*`` values are over every frame of the run: the words say which)."""
    if pan["name"] in DIVERGING:
        return (f"{pan['label']}, frame min {pan['vmin']:.4g}, frame max {pan['vmax']:.4g} "
                f"{pan['unit']}")
    return f"{pan['label']}, frame max {pan['vmax']:.4g} {pan['unit']}"


def _scale_length(width):
    """A round length (1, 2 or 5 × 10^k mm) of about a fifth of ``width``."""
    target = 0.2 * width
    k = math.floor(math.log10(target))
    for m in (5, 2, 1):
        if m * 10**k <= target:
            return m * 10**k
    return 10**k


def _grid(n):
    cols = 1 if n == 1 else 2
    return int(math.ceil(n / cols)), cols


def draw_field(ax, tri, values, loc: str, cmap: str, clim):
    """One field on a matplotlib Triangulation ``tri``: Gouraud-shaded at the nodes (``loc``
    "point") or flat per element ("cell"), colours fixed to ``clim``; returns the mappable."""
    kw = dict(cmap=cmap, vmin=clim[0], vmax=clim[1])
    if loc == "point":
        return ax.tripcolor(tri, values, shading="gouraud", **kw)
    return ax.tripcolor(tri, facecolors=values, **kw)


def cut_axes(ax, box, outline=None, *, lw: float = 1.2) -> None:
    """The axes of a picture of the cut: the tool's ``outline`` (n, 2) filled grey on top, the
    window ``box`` (x0, x1, y0, y1) in mm at equal scale, the axis labels."""
    if outline is not None:
        ax.fill(outline[:, 0], outline[:, 1], facecolor="lightgray", edgecolor="black", lw=lw)
    ax.set_xlim(box[0], box[1])
    ax.set_ylim(box[2], box[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")


def _plot_fields_pyvista(points, triangles, panels, outline, box, png_path, title, panel_size):
    import contextlib

    import pyvista as pv

    pv.OFF_SCREEN = True
    rows, cols = _grid(len(panels))
    W, H = panel_size[0] * cols, panel_size[1] * rows
    # VTK logs "bad X server connection" before it falls back to an off-screen context: mute it.
    quiet = pv.vtk_verbosity("off") if hasattr(pv, "vtk_verbosity") else contextlib.nullcontext()
    with quiet:
        pl = pv.Plotter(off_screen=True, shape=(rows, cols), window_size=(W, H), border=False)
        pl.set_background("white")
        x0, x1, y0, y1 = box
        cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        # The colour bar takes the right ~22% of a panel: the view is centred on the rest.
        aspect = 0.78 * panel_size[0] / panel_size[1]
        scale = 0.5 * max(y1 - y0, (x1 - x0) / aspect) * 1.02
        for k, pan in enumerate(panels):
            pl.subplot(k // cols, k % cols)
            mesh = pv.PolyData.from_regular_faces(vec3(points), triangles)
            data = mesh.point_data if pan["loc"] == "point" else mesh.cell_data
            data[pan["name"]] = pan["values"]
            # Clip to the box so nothing runs under the colour bar (matplotlib clips by its limits)
            bounds = (x0, x1, y0, y1, -1.0, 1.0)
            clipped = mesh.clip_box(bounds, invert=False)
            mesh = clipped if clipped.n_cells else mesh
            bar_title = f"{pan['label']} [{pan['unit']}]".replace("²", "^2")
            pl.add_mesh(mesh, scalars=pan["name"], cmap=pan["cmap"], clim=pan["clim"],
                        preference=pan["loc"], show_scalar_bar=True,
                        scalar_bar_args=dict(title=bar_title, vertical=True, position_x=0.80,
                                             position_y=0.12, height=0.76, width=0.06,
                                             color="black", fmt="%.3g", title_font_size=14,
                                             label_font_size=12))
            if outline is not None:
                z = np.full(len(outline), 1e-3 * scale)  # above the mesh, towards the camera
                body = pv.PolyData(np.column_stack([outline, z]),
                                   faces=np.r_[len(outline), np.arange(len(outline))])
                ring = np.vstack([outline, outline[:1]])
                line = pv.lines_from_points(np.column_stack([ring, np.full(len(ring), 2e-3 * scale)]))
                for part, kw in ((body.triangulate(), dict(color="lightgray")),
                                 (line, dict(color="black", line_width=2))):
                    part = part.clip_box(bounds, invert=False)
                    if part.n_points:
                        pl.add_mesh(part, **kw)
            pl.add_text(_extremes(pan).replace("²", "^2"),
                        position="upper_left", font_size=9, color="black")
            shift = 0.11 * 2.0 * scale * panel_size[0] / panel_size[1]  # box into the left 78%
            pl.camera_position = [(cx + shift, cy, 10.0), (cx + shift, cy, 0.0), (0.0, 1.0, 0.0)]
            pl.enable_parallel_projection()
            pl.camera.parallel_scale = scale
        if title:
            pl.subplot(0, 0)
            pl.add_text(title, position="lower_left", font_size=9, color="black")
        img = pl.screenshot(str(png_path), return_img=True)
        pl.close()
    if img is None or np.asarray(img).std() == 0:
        raise RuntimeError("pyvista returned a blank image")


def _plot_fields_matplotlib(points, triangles, panels, outline, box, png_path, title, panel_size):
    plt = _pyplot()
    from matplotlib.tri import Triangulation
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    rows, cols = _grid(len(panels))
    dpi = 100
    fig, axes = plt.subplots(rows, cols, squeeze=False, dpi=dpi, layout="constrained",
                             figsize=(panel_size[0] * cols / dpi, panel_size[1] * rows / dpi))
    tri = Triangulation(points[:, 0], points[:, 1], triangles)
    bar = _scale_length(box[1] - box[0])
    for k, pan in enumerate(panels):
        ax = axes[k // cols, k % cols]
        im = draw_field(ax, tri, pan["values"], pan["loc"], pan["cmap"], pan["clim"])
        cut_axes(ax, box, outline, lw=1.5)
        # the title is the bar's label, beside the ticks (rotated), so the two never overlap
        # arrows where a signed field's percentile range clips its extremes
        beyond = (pan["name"] in DIVERGING and pan["vmin"] < pan["clim"][0],
                  pan["name"] in DIVERGING and pan["vmax"] > pan["clim"][1])
        extend = {(True, True): "both", (True, False): "min", (False, True): "max"}.get(beyond, "neither")
        cb = fig.colorbar(im, ax=ax, shrink=0.9, pad=0.02, extend=extend)
        cb.set_label(f"{pan['label']} [{pan['unit']}]")
        cb.formatter.set_powerlimits((-3, 4))
        ax.add_artist(AnchoredSizeBar(ax.transData, bar, f"{bar:g} mm", "lower left", pad=0.4,
                                      frameon=True, size_vertical=0.004 * (box[3] - box[2])))
        ax.set_title(_extremes(pan), fontsize=9)
    for k in range(len(panels), rows * cols):
        axes[k // cols, k % cols].set_visible(False)
    if title:
        fig.suptitle(title)
    fig.savefig(png_path)
    plt.close(fig)


def plot_mesh(points, triangles, png_path, tool=None, zoom=None, *, title=None):
    """Draw a triangulation (and the tool), matplotlib Agg.

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        Node positions, mm.
    triangles : ndarray, shape (nelem, 3)
        Connectivity.
    png_path : str or Path
        Output PNG.
    tool : pfem_skfem.contact.tool.Tool, optional
        Drawn as a grey body.
    zoom : None, float or (xmin, xmax, ymin, ymax)
        As in :func:`plot_fields`.
    title : str, optional
        Axes title (default: particle and element counts).
    """
    plt = _pyplot()
    points = np.asarray(points, dtype=float)
    triangles = np.asarray(triangles, dtype=np.int64)
    box = _zoom_box(points, tool, zoom)
    w, h = box[1] - box[0], box[3] - box[2]
    fig, ax = plt.subplots(figsize=(8, max(2.5, min(8, 8 * h / w))), dpi=120)
    ax.triplot(points[:, 0], points[:, 1], triangles, color="k", lw=0.3)
    cut_axes(ax, box, None if tool is None else np.asarray(tool.outline()))
    ax.set_title(title or f"{len(points)} particles, {len(triangles)} elements")
    fig.tight_layout()
    fig.savefig(png_path)
    plt.close(fig)
