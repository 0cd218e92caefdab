"""VTK output: one ``.vtu`` per frame (meshio) and a ParaView ``.pvd`` collection, plus the tool.

:class:`VTKSeries` rewrites the collection atomically after every frame, so a killed run always
leaves a valid collection listing only complete frames. Constructed on a directory that already
holds its ``.pvd``, it keeps the listed frames and appends. Fields: :mod:`pfem_skfem.io.frame_fields`.

Given the tool of a frame, it also writes the tool's outline as a second series in the same
directory (``tool.pvd``, ``tool_<index>.vtu`` with the frame's index): open both collections in
ParaView to see the tool move with the chip.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Mapping

import numpy as np

from .frame_fields import field_name, frame_fields, vec3, vtk_array_name
from .files import atomic_write_bytes

__all__ = ["Frame", "VTKSeries", "read_frame", "read_vtu_mesh", "write_tool_vtu", "write_vtu"]


@dataclasses.dataclass(frozen=True)
class Frame:
    """One entry of a :class:`VTKSeries` collection: ``time`` (s) and ``file`` (relative to the .pvd)."""

    time: float
    file: str


class VTKSeries:
    """A ParaView time series: one ``.vtu`` per frame plus a ``.pvd`` collection.

    Files are ``<directory>/<name>.pvd`` and ``<directory>/<name>_<index:06d>.vtu``. Each ``.vtu``
    holds the points as 3D with z = 0 (mm), ``triangle`` cells, the fields of :func:`frame_fields`
    and FieldData ``TimeValue``/``time`` (s), ``travel`` (mm), ``step``. The ``.pvd`` lists every
    frame with ``timestep`` = time in s and is rewritten atomically after each frame; the ``.vtu``
    itself is written atomically too, so the collection never lists a partial file.

    Parameters
    ----------
    directory : str or Path
        Output directory (created if missing).
    name : str
        Base name of the files.
    resume : bool
        If True (default) and ``<name>.pvd`` exists, keep its frames and append after them;
        if False, start an empty collection (old ``.vtu`` files are overwritten as frames come).
    truncate_after : float, optional
        When resuming from a checkpoint at time t_c, pass t_c: frames listed with time > t_c are
        dropped from the collection (their files are left on disk but no longer listed).
    tool_name : str
        Base name of the tool series (``<tool_name>.pvd``), written by :meth:`write` when it is
        given a tool; resumed and truncated like the frames.

    Notes
    -----
    A frame written with a time not after the last listed one (a run restarted from an earlier
    checkpoint without ``truncate_after``) supersedes the listed frames at or after that time, with a
    warning, so the collection stays strictly increasing in time.
    """

    def __init__(self, directory, name: str = "frame", *, resume: bool = True,
                 truncate_after: float | None = None, tool_name: str = "tool"):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.name = name
        self.pvd_path = self.directory / f"{name}.pvd"
        self.tool_pvd_path = self.directory / f"{tool_name}.pvd"
        self.tool_name = tool_name
        self.frames: list[Frame] = []
        self.tool_frames: list[Frame] = []
        self._next_index = 0
        if resume and self.pvd_path.exists():
            self.frames = self._read_pvd(self.pvd_path)
            self._next_index = 1 + max((self._index_of(f.file) for f in self.frames), default=-1)
            if self.tool_pvd_path.exists():
                self.tool_frames = self._read_pvd(self.tool_pvd_path)
            if truncate_after is not None:
                self.frames = [f for f in self.frames if f.time <= truncate_after]
                self.tool_frames = [f for f in self.tool_frames if f.time <= truncate_after]
        # Written at once so that the directory always holds a valid collection (an empty one for a
        # fresh start, replacing the listing of an earlier run).
        self._write_pvd()
        if self.tool_frames or self.tool_pvd_path.exists():
            self._write_pvd(self.tool_pvd_path, self.tool_frames)

    @staticmethod
    def listed(directory, name: str = "frame", until: float | None = None) -> list[Frame] | None:
        """The frames the collection ``<directory>/<name>.pvd`` lists (up to time ``until`` s,
        with the 1e-9 relative slack of the times it prints), read only; None without one."""
        path = Path(directory) / f"{name}.pvd"
        if not path.is_file():
            return None
        frames = VTKSeries._read_pvd(path)
        return frames if until is None else [f for f in frames if f.time <= until * (1 + 1e-9)]

    # ------------------------------------------------------------------ pvd
    @staticmethod
    def _read_pvd(path: Path) -> list[Frame]:
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError as err:      # a SyntaxError: say it is a damaged file instead
            raise ValueError(f"{path} is not a ParaView collection (.pvd) file: {err}") from None
        coll = root.find("Collection")
        if root.tag != "VTKFile" or root.get("type") != "Collection" or coll is None:
            raise ValueError(f"{path} is not a ParaView collection (.pvd) file")
        return [Frame(float(d.get("timestep")), d.get("file")) for d in coll.iter("DataSet")]

    def _index_of(self, file: str) -> int:
        stem = Path(file).stem
        prefix = f"{self.name}_"
        try:
            return int(stem[len(prefix):]) if stem.startswith(prefix) else -1
        except ValueError:
            return -1

    def _write_pvd(self, path: Path | None = None, frames: list[Frame] | None = None) -> None:
        path = self.pvd_path if path is None else path
        frames = self.frames if frames is None else frames
        root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
        coll = ET.SubElement(root, "Collection")
        for f in frames:
            # repr: the shortest string that round-trips the float exactly (resume re-reads it)
            ET.SubElement(coll, "DataSet", timestep=repr(float(f.time)), group="", part="0",
                          file=f.file)
        ET.indent(root)
        data = b'<?xml version="1.0"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"
        atomic_write_bytes(path, data)

    # ------------------------------------------------------------------ frames
    def write(self, state, triangles, *, travel: float = float("nan"),
              point_data: Mapping[str, np.ndarray] | None = None,
              cell_data: Mapping[str, np.ndarray] | None = None, tool=None) -> Path:
        """Write one frame and update the collection (and the tool's, given a tool).

        Parameters
        ----------
        state : pfem_skfem.fem.problem.State
            Frame time is ``state.t`` (s); positions ``state.x`` (mm).
        triangles : ndarray, shape (nelem, 3)
            Current connectivity.
        travel : float
            Tool travel at this frame, mm (stored as FieldData).
        point_data, cell_data : dict, optional
            Extra fields (e.g. a boundary flag), added to those of :func:`frame_fields`.
        tool : pfem_skfem.contact.tool.Tool, optional
            The tool at this frame's time (``tool0.position(state.t)``): its outline is written as
            ``<tool_name>_<index>.vtu`` and listed in ``<tool_name>.pvd`` at the same time.

        Returns
        -------
        Path
            The ``.vtu`` written.
        """
        pd, cd = frame_fields(state, triangles)
        pd.update({k: np.asarray(v) for k, v in (point_data or {}).items()})
        cd.update({k: np.asarray(v) for k, v in (cell_data or {}).items()})
        t = float(state.t)
        if self.frames and t <= self.frames[-1].time:
            warnings.warn(f"VTKSeries: frame at t = {t:.6e} s supersedes "
                          f"{sum(f.time >= t for f in self.frames)} listed frame(s) at or after it",
                          stacklevel=2)
            self.frames = [f for f in self.frames if f.time < t]
        self.tool_frames = [f for f in self.tool_frames if f.time < t]
        index = self._next_index
        file = f"{self.name}_{index:06d}.vtu"
        field = {"TimeValue": np.array([t]), "time": np.array([t]),
                 "travel": np.array([float(travel)]), "step": np.array([int(state.step)])}
        if tool is not None:
            # the tool first: a collection listing a frame always has its tool on disk
            tool_file = f"{self.tool_name}_{index:06d}.vtu"
            write_tool_vtu(self.directory / tool_file, tool, time=t, travel=travel)
            self.tool_frames.append(Frame(t, tool_file))
            self._write_pvd(self.tool_pvd_path, self.tool_frames)
        write_vtu(self.directory / file, state.x, triangles, pd, cd, field)
        self._next_index += 1
        self.frames.append(Frame(t, file))
        self._write_pvd()
        return self.directory / file

    @property
    def times(self) -> np.ndarray:
        """Times of the listed frames, s."""
        return np.array([f.time for f in self.frames])

    def __len__(self) -> int:
        return len(self.frames)


def write_vtu(path, points, triangles, point_data, cell_data, field_data=None) -> None:
    """Write a triangle mesh with fields to a ``.vtu`` file, atomically.

    meshio (5.3) reads FieldData from ``.vtu`` but does not write it; it is inserted into the XML
    here as ASCII DataArrays (meshio, pyvista and ParaView read it back; ``TimeValue`` is the name
    ParaView uses for the time of a single file). Every field is written under
    :func:`~pfem_skfem.io.frame_fields.vtk_array_name`, its name with its unit (``temperature
    [K]``); :func:`read_frame` reads them back under their plain names.

    Parameters
    ----------
    path : str or Path
        Output file.
    points : ndarray, shape (n, 2)
        Node positions, mm (written with z = 0).
    triangles : ndarray, shape (nelem, 3)
        Connectivity.
    point_data, cell_data : dict of str -> ndarray
        Fields; cell arrays are plain (nelem, ...) arrays.
    field_data : dict of str -> ndarray of shape (k,), optional
        Frame-level values (float or int).
    """
    import meshio

    path = Path(path)
    mesh = meshio.Mesh(vec3(points), [("triangle", np.asarray(triangles, dtype=np.int64))],
                       point_data={vtk_array_name(k): v for k, v in point_data.items()},
                       cell_data={vtk_array_name(k): [np.asarray(v)] for k, v in cell_data.items()})
    atomic_write_bytes(path, _with_field_data(_meshio_bytes(path, mesh), field_data))


def read_vtu_mesh(path):
    """``meshio.read`` of a ``.vtu`` file, with a damaged file reported as a ValueError naming it.

    meshio ends the process (``sys.exit(1)``) on a file it cannot parse, and raises many other
    kinds on a cut one: here each is a ValueError that says which file, so that a command can
    refuse it in one line. A missing file or a folder stays an OSError.
    """
    import meshio

    try:
        return meshio.read(path)
    except OSError:
        raise
    except (Exception, SystemExit) as err:  # noqa: BLE001 - see the docstring
        why = "" if isinstance(err, SystemExit) else f" ({type(err).__name__}: {err})"
        raise ValueError(f"{path} is not a readable .vtu file{why}: it is truncated or "
                         f"overwritten") from None


def read_frame(path) -> tuple[np.ndarray, np.ndarray, dict, dict, dict]:
    """Read a ``.vtu`` frame written by :func:`write_vtu`, its fields under their plain names.

    Parameters
    ----------
    path : str or Path
        A ``frame_*.vtu`` (or ``failure.vtu``) file.

    Returns
    -------
    points : ndarray, shape (n, 2)
        Node positions, mm.
    triangles : ndarray, shape (nelem, 3)
        Connectivity.
    point_data, cell_data : dict of str -> ndarray
        Fields by plain name (``"temperature"``, not ``"temperature [K]"``), in the units of
        :data:`~pfem_skfem.io.frame_fields.FIELDS`; cell arrays are plain (nelem, ...) arrays.
    field_data : dict of str -> ndarray
        Frame-level values: ``time`` (s), ``travel`` (mm), ``step``.
    """
    m = read_vtu_mesh(path)
    cell = {field_name(k): np.asarray(v[0]) for k, v in m.cell_data.items()}
    point = {field_name(k): np.asarray(v) for k, v in m.point_data.items()}
    return (np.asarray(m.points)[:, :2], np.asarray(m.cells_dict["triangle"]), point, cell,
            {k: np.asarray(v) for k, v in m.field_data.items()})


def _meshio_bytes(path: Path, mesh) -> bytes:
    """The ``.vtu`` bytes meshio writes for ``mesh`` (through a temporary file beside ``path``)."""
    import meshio

    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        meshio.write(tmp, mesh, file_format="vtu")
        return Path(tmp).read_bytes()
    finally:
        os.unlink(tmp)


def _with_field_data(data: bytes, field_data) -> bytes:
    """Insert ``field_data`` as ASCII FieldData DataArrays after ``<UnstructuredGrid>``."""
    if field_data:
        arrays = []
        for k, v in field_data.items():
            v = np.atleast_1d(np.asarray(v))
            if np.issubdtype(v.dtype, np.integer):
                typ, text = "Int64", " ".join(str(int(e)) for e in v)
            else:
                typ, text = "Float64", " ".join(repr(float(e)) for e in v)
            arrays.append(f'<DataArray type="{typ}" Name="{k}" NumberOfTuples="{v.size}" '
                          f'format="ascii">\n{text}\n</DataArray>\n')
        block = ("<FieldData>\n" + "".join(arrays) + "</FieldData>\n").encode()
        tag = b"<UnstructuredGrid>\n"
        if data.count(tag) != 1:  # pragma: no cover - meshio layout changed
            raise RuntimeError("unexpected meshio .vtu layout: cannot insert FieldData")
        data = data.replace(tag, tag + block, 1)
    return data


def write_tool_vtu(path, tool, *, time: float = float("nan"), travel: float = float("nan"),
                   n_arc: int = 64) -> None:
    """Write a tool's outline as a closed polyline (``line`` cells) to a ``.vtu``, atomically.

    Parameters
    ----------
    path : str or Path
        Output file.
    tool : pfem_skfem.contact.tool.Tool
        The tool where it is at the frame's time (mm).
    time, travel : float
        FieldData ``TimeValue``/``time`` (s) and ``travel`` (mm).
    n_arc : int
        Points on the tip arc (:meth:`~pfem_skfem.contact.tool.Tool.outline`).
    """
    import meshio

    path = Path(path)
    outline = np.asarray(tool.outline(n_arc=n_arc), dtype=float)
    n = len(outline)
    lines = np.column_stack([np.arange(n), (np.arange(n) + 1) % n])
    mesh = meshio.Mesh(vec3(outline), [("line", lines)])
    data = _meshio_bytes(path, mesh)
    field = {"TimeValue": np.array([float(time)]), "time": np.array([float(time)]),
             "travel": np.array([float(travel)])}
    atomic_write_bytes(path, _with_field_data(data, field))
