"""Run state on disk: the driver's counters and the resumable ``checkpoint.npz`` (the folder that
holds them: :mod:`.folder`).

A checkpoint holds the mesh (triangles, boundary segments), every field of the state
(:mod:`.state_fields`), the force log's low-pass filter state (``filter_zi``, when it has one) and, as
JSON, the time, step, time step, the driver's :class:`Counters`, the remesh cadence's quality
threshold and the scheme: everything a resumed run needs to continue as the uninterrupted one. It is
written atomically (a temporary file renamed over the old one), so a run killed while writing keeps
the previous checkpoint.

A checkpoint is tied to its run: it carries the SHA-256 of its arrays and the resolved scene it was
written with. :func:`read_checkpoint` checks it whole (shapes, indices, finite values, ranges, the
checksum) and :func:`check_against_scene` that it is a state of the scene a resume is given;
either refuses with :class:`CheckpointError`, naming the cause.
"""

from __future__ import annotations

import hashlib
import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...fem import State
from .folder import RunFolderError
from .state_fields import ELEMENT_FIELDS, NODAL_FIELDS, pack_state, unpack_state

__all__ = ["CheckpointError", "Counters", "check_against_scene", "write_checkpoint", "read_checkpoint",
           "metadata", "restore", "restore_predictor"]


class CheckpointError(RunFolderError, OSError):
    """A checkpoint that is unreadable, inconsistent (shapes, indices, non-finite values, a
    checksum that does not match) or not this run's (another scene, a time outside the cut).
    Named by its cause; the CLI reports it as an I/O error (exit code 3)."""

@dataclass
class Counters:
    """Everything of the driver that a checkpoint must restore (plain numbers, JSON-serializable)."""

    step: int = 0
    travel_since_remesh: float = 0.0
    next_frame: float = 0.0
    next_force: float = 0.0
    next_checkpoint: float = 0.0
    remeshes: int = 0
    rescue_remeshes: int = 0
    inserted: int = 0
    removed: int = 0
    newton_iterations: int = 0
    thermal_iterations: int = 0
    implicit_steps: int = 0
    max_rel_area_change: float = 0.0
    boundary_splits: int = 0
    tool_work_mJ: float = 0.0
    tool_overlap_removed_mm2: float = 0.0
    max_von_mises: float = 0.0
    max_temperature: float = 0.0
    max_strain_rate: float = 0.0
    max_penetration: float = 0.0
    particles_start: int = 0
    wall: dict = field(default_factory=lambda: {"solve": 0.0, "contact": 0.0, "remesh": 0.0, "output": 0.0})
    #: CPU time of the run's process (s), over every segment of a resumed run up to its checkpoint
    cpu_s: float = 0.0
    force_acc: list = field(default_factory=lambda: [0.0, 0.0, 0.0])  # ∫F_c dt, ∫F_f dt, ∫dt
    frames: int = 0
    #: nodes above the melt temperature: the largest count seen, and the travels (mm) at which
    #: it was first and last seen (None: never)
    melt_nodes_max: int = 0
    melt_first_travel_mm: float | None = None
    melt_last_travel_mm: float | None = None
    #: the peak of the chip's kinetic over the internal energy (:mod:`.inertia_guard`), the travel
    #: (mm) where it was seen (None: no chip yet), the chip kinetic and internal energy there (mJ)
    inertia_peak_ratio: float = 0.0
    inertia_peak_travel_mm: float | None = None
    inertia_peak_chip_ke_mJ: float = 0.0
    inertia_peak_internal_mJ: float = 0.0
    #: variable mass scaling (:mod:`.inertia_guard`): the peak of the added mass's inertial force
    #: over the cutting force, the travel (mm) where it was seen; the last mesh's added-mass
    #: report (:func:`~pfem_skfem.integrators.mass_scaling.added_mass_report`) and the largest
    #: added share of the body's mass over the meshes
    added_inertia_peak_ratio: float = 0.0
    added_inertia_peak_travel_mm: float | None = None
    added_mass: dict | None = None
    added_mass_peak_fraction: float = 0.0
    #: rows of forces.csv logged so far (None in checkpoints written before it was counted)
    force_rows: int | None = None
    #: the run's changes of scheme: ``{"at_travel_mm", "at_step", "from", "to", "why"}`` each (an
    #: implicit run's fallback to the explicit scheme, or a resume with another scheme)
    scheme_changes: list = field(default_factory=list)


def write_checkpoint(path: Path, state: State, x0: np.ndarray, triangles: np.ndarray,
                     segments: np.ndarray, counters: Counters, scheme: str, *,
                     filter_state: np.ndarray | None = None,
                     cadence_min_quality: float | None = None, predictor: dict | None = None,
                     scene: dict | None = None) -> None:
    """Write ``path`` (``.npz``) atomically: mesh, fields, time, counters and scheme, the force
    filter's state ``filter_state``, the remesh cadence's current ``cadence_min_quality`` and
    the implicit predictor's carried increment ``predictor`` (``{"t", "step", "h", "du", "dp"}``,
    :meth:`CuttingRun.remesh`; a resumed run then starts Newton from it as the uninterrupted one).

    ``scene`` is the run's resolved scene (:meth:`~pfem_skfem.cutting.scene.loader.Scene.to_dict`,
    every key with its value), against which a resume checks the scene it is given
    (:func:`check_against_scene`); the SHA-256 of the arrays goes in too (:func:`read_checkpoint`
    checks it)."""
    path = Path(path)
    meta = {"t": state.t, "step": state.step, "dt": state.dt, "counters": counters.__dict__,
            "cadence_travel": counters.travel_since_remesh, "scheme": scheme,
            "cadence_min_quality": cadence_min_quality}
    if scene is not None:
        meta["scene"] = scene
    extra = {} if filter_state is None else {"filter_zi": np.asarray(filter_state, dtype=float)}
    if predictor is not None:
        meta["predictor"] = {"t": predictor["t"], "step": predictor["step"], "h": predictor["h"]}
        extra["predictor_du"] = np.asarray(predictor["du"], dtype=float)
        if predictor.get("dp") is not None:
            extra["predictor_dp"] = np.asarray(predictor["dp"], dtype=float)
    arrays = {"triangles": triangles, "segments": segments, **pack_state(state, x0), **extra}
    meta["sha256"] = _digest(arrays)
    tmp = path.with_name(path.stem + ".tmp.npz")
    try:
        np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays)
        tmp.replace(path)
    except BaseException:
        # a full disk (or a kill) mid-write: the previous checkpoint stands, no half file beside it
        tmp.unlink(missing_ok=True)
        raise


def read_checkpoint(path: Path) -> dict:
    """The arrays of a checkpoint by name (``"meta"`` holds the JSON string), checked whole.

    Raises :class:`CheckpointError` for a file that is not a complete checkpoint (truncated,
    empty, garbage) and for one that is inconsistent: a missing array, a shape that does not fit
    the mesh, a triangle or segment index outside the particles, a non-finite value, a time, step
    or step size out of range, an unknown scheme, or arrays that do not match their checksum."""
    try:
        with np.load(path) as data:
            ck = {k: data[k] for k in data.files}
        metadata(ck)["t"]
    except (OSError, ValueError, EOFError, KeyError, TypeError, zipfile.BadZipFile) as err:
        raise CheckpointError(f"checkpoint {path} is unreadable ({type(err).__name__}: {err}): it is "
                              f"truncated, empty or not a checkpoint; start the run again") from None
    problem = _inconsistency(ck)
    if problem:
        raise CheckpointError(f"checkpoint {path} is refused: {problem}")
    return ck


def _digest(arrays: dict) -> str:
    """SHA-256 of named arrays (name, dtype, shape and bytes, in name order)."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _inconsistency(ck: dict) -> str | None:
    """What is wrong with the arrays and metadata of a checkpoint (None: nothing)."""
    meta = metadata(ck)
    missing = [k for k in ("x", "triangles", "segments", *ELEMENT_FIELDS, *NODAL_FIELDS) if k not in ck]
    if missing:
        return f"it has no {', '.join(missing)}"
    for key in ("t", "step", "dt", "counters", "scheme"):
        if key not in meta:
            return f"its metadata has no {key!r}"
    if meta["scheme"] not in ("explicit", "implicit"):
        return f"its scheme {meta['scheme']!r} is not 'explicit' or 'implicit'"
    t, step, dt = meta["t"], meta["step"], meta["dt"]
    if not (isinstance(t, (int, float)) and math.isfinite(t) and t >= 0.0):
        return f"its time t = {t!r} s must be a finite number >= 0"
    if not (isinstance(step, int) and step >= 0):
        return f"its step = {step!r} must be an integer >= 0"
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0.0):
        return f"its step size dt = {dt!r} s must be a finite number > 0"
    x, tri, seg = ck["x"], ck["triangles"], ck["segments"]
    if x.ndim != 2 or x.shape[1] != 2 or x.shape[0] < 3 or x.dtype.kind != "f":
        return f"x has shape {x.shape} ({x.dtype}); particle positions are (n >= 3, 2) floats"
    n = x.shape[0]
    for name, a, shape in (("triangles", tri, "(nelem, 3)"), ("segments", seg, "(2, nseg)")):
        if a.dtype.kind not in "iu" or a.ndim != 2 or (a.shape[1] != 3 if name == "triangles" else a.shape[0] != 2) \
                or a.size == 0:
            return f"{name} has shape {a.shape} ({a.dtype}); expected {shape} integers"
        if a.min() < 0 or a.max() >= n:
            bad = int(a.max()) if a.max() >= n else int(a.min())
            return f"{name} holds the particle index {bad}, outside 0 … {n - 1} (the checkpoint has {n} particles)"
    m = tri.shape[0]
    for names, count, what in ((ELEMENT_FIELDS, m, "elements"), (NODAL_FIELDS, n, "particles")):
        for name in names:
            if ck[name].shape[:1] != (count,):
                return (f"{name} has {ck[name].shape[0] if ck[name].ndim else 0} rows for the "
                        f"checkpoint's {count} {what}")
    for name, a in ck.items():
        if name != "meta" and a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            return f"{name} holds non-finite values (NaN or inf)"
    expected = meta.get("sha256")
    if expected is not None and _digest({k: v for k, v in ck.items() if k != "meta"}) != expected:
        return "its arrays do not match their checksum (the file was edited or damaged)"
    return None


#: keys a resume may change without becoming another run: the description, the scheme (a
#: checkpoint's own scheme decides), whether plots are drawn
_FREE_KEYS = {("scene", "description"), ("scheme", "name"), ("output", "plots")}


def check_against_scene(ck: dict, scene, path: Path | str = "checkpoint", *,
                        scene_file: Path | str = "the scene") -> None:
    """Refuse (:class:`CheckpointError`) a checkpoint that is not a state of ``scene``'s run.

    Its time must lie in the cut (0 ≤ t ≤ travel / V), and the resolved scene it was written with
    (when it carries one: checkpoints written before did not) must equal ``scene``'s key by key,
    but for :data:`_FREE_KEYS`. A key the checkpoint's scene lacks (added to the schema after it
    was written) must hold its default: the resolved model is compared, not the file's text."""
    from ..scene import SCHEMA

    meta = metadata(ck)
    end = scene.cut.travel_mm / scene.derived.speed
    if meta["t"] > end * (1 + 1e-9):
        raise CheckpointError(f"checkpoint {path} is refused: its time t = {meta['t']:.6g} s lies "
                              f"beyond the cut's end {end:.6g} s (travel {scene.cut.travel_mm} mm at "
                              f"{scene.cut.speed_m_s} m/s): it is not a state of this run")
    saved = meta.get("scene")
    if saved is None:
        return
    now, changed = scene.to_dict(), []
    for section, keys in now.items():
        for key, value in keys.items():
            if (section, key) in _FREE_KEYS:
                continue
            old = saved.get(section, {}).get(key, SCHEMA[section][key].default)
            if _canonical(old) != _canonical(value):
                changed.append(f"[{section}] {key} = {old!r} in the checkpoint, {value!r} in the scene")
    if changed:
        shown = "; ".join(changed[:4]) + (f"; and {len(changed) - 4} more" if len(changed) > 4 else "")
        raise CheckpointError(f"checkpoint {path} is refused: it was written by another scene than "
                              f"{scene_file} ({shown}); use it with the scene it ran (a damaged or "
                              f"edited {Path(str(scene_file)).name} is not that scene), or start a new run")


def _canonical(v):
    """A key's value as compared: lists and tuples alike, ints as floats (as the loader reads them)."""
    if isinstance(v, (list, tuple)):
        return [_canonical(e) for e in v]
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    return float(v)


def metadata(ck: dict) -> dict:
    """Time, step, time step, counters and scheme of a checkpoint read by :func:`read_checkpoint`."""
    return json.loads(str(ck["meta"]))


def restore_predictor(ck: dict) -> dict | None:
    """The implicit predictor's carried increment of a checkpoint (:func:`write_checkpoint`), or
    None (none stored, or a checkpoint written before it was)."""
    pr = metadata(ck).get("predictor")
    if pr is None or "predictor_du" not in ck:
        return None
    return dict(pr, du=ck["predictor_du"], dp=ck.get("predictor_dp"))


def restore(ck: dict) -> tuple[State, np.ndarray, np.ndarray, np.ndarray, Counters, dict]:
    """(state, x0, triangles, segments, counters, meta) of a checkpoint read by :func:`read_checkpoint`."""
    meta = metadata(ck)
    state, x0 = unpack_state(ck, t=meta["t"], step=meta["step"], dt=meta["dt"])
    counters = Counters()
    for k, v in meta["counters"].items():
        setattr(counters, k, v)
    return state, x0, ck["triangles"], ck["segments"], counters, meta
