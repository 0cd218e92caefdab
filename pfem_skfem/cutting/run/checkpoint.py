"""Run state on disk: the driver's counters and the resumable ``checkpoint.npz`` (the folder that
holds them: :mod:`.folder`).

A checkpoint holds the mesh (triangles, boundary segments), every field of the state
(:mod:`.state_fields`), the force log's low-pass filter state (``filter_zi``, when it has one) and, as
JSON, the time, step, time step, the driver's :class:`Counters`, the remesh cadence's quality
threshold and the scheme: everything a resumed run needs to continue as the uninterrupted one. It is written atomically (a temporary file renamed over the old one), so a run killed while
writing keeps the previous checkpoint.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...fem import State
from .folder import RunFolderError
from .state_fields import pack_state, unpack_state

__all__ = ["Counters", "write_checkpoint", "read_checkpoint", "metadata", "restore",
           "restore_predictor"]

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


def write_checkpoint(path: Path, state: State, x0: np.ndarray, triangles: np.ndarray,
                     segments: np.ndarray, counters: Counters, scheme: str, *,
                     filter_state: np.ndarray | None = None,
                     cadence_min_quality: float | None = None, predictor: dict | None = None) -> None:
    """Write ``path`` (``.npz``) atomically: mesh, fields, time, counters and scheme, the force
    filter's state ``filter_state``, the remesh cadence's current ``cadence_min_quality`` and
    the implicit predictor's carried increment ``predictor`` (``{"t", "step", "h", "du", "dp"}``,
    :meth:`CuttingRun.remesh`; a resumed run then starts Newton from it as the uninterrupted one)."""
    path = Path(path)
    meta = {"t": state.t, "step": state.step, "dt": state.dt, "counters": counters.__dict__,
            "cadence_travel": counters.travel_since_remesh, "scheme": scheme,
            "cadence_min_quality": cadence_min_quality}
    extra = {} if filter_state is None else {"filter_zi": np.asarray(filter_state, dtype=float)}
    if predictor is not None:
        meta["predictor"] = {"t": predictor["t"], "step": predictor["step"], "h": predictor["h"]}
        extra["predictor_du"] = np.asarray(predictor["du"], dtype=float)
        if predictor.get("dp") is not None:
            extra["predictor_dp"] = np.asarray(predictor["dp"], dtype=float)
    tmp = path.with_name(path.stem + ".tmp.npz")
    try:
        np.savez(tmp, meta=np.array(json.dumps(meta)), triangles=triangles, segments=segments,
                 **pack_state(state, x0), **extra)
        tmp.replace(path)
    except BaseException:
        # a full disk (or a kill) mid-write: the previous checkpoint stands, no half file beside it
        tmp.unlink(missing_ok=True)
        raise


def read_checkpoint(path: Path) -> dict:
    """The arrays of a checkpoint by name (``"meta"`` holds the JSON string); a file that is not
    a complete checkpoint (truncated, empty, garbage) raises :class:`RunFolderError`."""
    try:
        with np.load(path) as data:
            ck = {k: data[k] for k in data.files}
        metadata(ck)["t"]
    except (OSError, ValueError, EOFError, KeyError, TypeError, zipfile.BadZipFile) as err:
        raise RunFolderError(f"{path} is not a readable checkpoint ({type(err).__name__}: {err})") from None
    return ck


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
