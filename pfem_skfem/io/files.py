"""Files a run writes whole: atomic writes (a killed run never leaves a truncated file), the JSON
summary, and what a summary says about itself (provenance, units, rounding)."""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import json
import math
import os
import shlex
import sys
import tempfile
from pathlib import Path
from typing import Mapping

import numpy as np

__all__ = ["atomic_write_bytes", "read_text_input", "round_to_resolution", "run_metadata", "SUMMARY_UNITS",
           "write_summary"]


def _umask() -> int:
    mask = os.umask(0)  # the only portable way to read it is to set it and restore it
    os.umask(mask)
    return mask


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same directory + os.replace.

    os.replace is atomic on POSIX and Windows within one file system, so a reader (or a run killed
    mid-write) sees either the old file or the new one, never a truncated one.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600 files; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_text_input(path, what: str, error: type[Exception] = ValueError) -> str:
    """The text of an input file the user names (a scene, a study), or ``error`` saying why not.

    Refused: a missing path, a folder, anything that is not a regular file (``/dev/null``, a FIFO,
    a socket: reading it would return nothing or block), text that is not UTF-8, NUL bytes. A
    leading byte-order mark (written by some editors) is dropped.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What it is, for the messages ("scene", "study").
    error : type
        The exception to raise (the caller's: ``SceneError``, ``StudyError``).
    """
    path = Path(path)
    if path.is_dir():
        raise error(f"{what} file {path} is a directory, not a TOML file")
    if not path.exists():
        raise error(f"{what} file not found: {path}")
    if not path.is_file():
        raise error(f"{what} file {path} is not a regular file (a device, pipe or socket): a "
                    f"{what} is a TOML text file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise error(f"{what} file {path} is not UTF-8 text (byte {err.object[err.start]:#04x} at "
                    f"offset {err.start}): a {what} is a TOML text file") from None
    if "\x00" in text:
        raise error(f"{what} file {path} holds NUL bytes: a {what} is a TOML text file")
    return text.removeprefix("\ufeff")


def _jsonable(obj):
    """Recursively convert numpy scalars/arrays, paths, dataclasses and non-finite floats."""
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return _jsonable(dataclasses.asdict(obj))
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (list, tuple, set)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None  # strict JSON has no NaN/Infinity
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return obj


def write_summary(path, data: Mapping) -> Path:
    """Write ``data`` as indented JSON, atomically.

    numpy scalars become Python numbers, arrays nested lists, paths strings, dataclasses dicts;
    NaN and ±inf become ``null`` (strict JSON has no representation for them).

    Parameters
    ----------
    path : str or Path
        Output file (conventionally ``summary.json``).
    data : dict
        Summary values.

    Returns
    -------
    Path
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n"
    atomic_write_bytes(path, text.encode())
    return path


#: Units of the summary's values, written as its ``"units"`` block. Forces are per unit thickness:
#: a 2D plane-strain model of a 1 mm wide cut (the force keys and the ``forces.csv`` columns end
#: in ``_N_per_mm``: N per mm of thickness, the paper's Table 6 unit).
SUMMARY_UNITS: dict[str, str] = {
    "force": "N/mm (per mm of thickness; keys and CSV columns ending in _N_per_mm)",
    "length, travel": "mm",
    "time": "s",
    "speed": "m/s (cutting_speed_m_s)",
    "stress, pressure": "MPa",
    "temperature": "K",
    "strain rate": "1/s",
    "area": "mm² (per mm of thickness: mm³)",
    "energy, work": "mJ = N·mm (per mm of thickness)",
    "wall time": "s",
}


def round_to_resolution(value: float, resolution: float) -> float:
    """``value`` rounded to the decimals of a sampling ``resolution`` (plus one guard digit).

    A travel accumulated step by step (V·t) carries round-off such as 0.19999999999999998 mm; the
    decimals that mean something are those of the interval it was sampled at.

    Parameters
    ----------
    value : float
        The value to round (e.g. a travel, mm).
    resolution : float
        Its sampling interval, > 0 (e.g. ``output.force_every_mm``), same unit.

    Returns
    -------
    float
        Rounded to ``ceil(-log10(resolution)) + 1`` decimals (at least 0).

    Examples
    --------
    >>> round_to_resolution(0.19999999999999998, 0.001)
    0.2
    >>> round_to_resolution(0.123456, 0.0005)
    0.12346
    """
    value, resolution = float(value), float(resolution)
    if not math.isfinite(value):
        return value
    if not (math.isfinite(resolution) and resolution > 0.0):
        raise ValueError(f"resolution must be finite and > 0, got {resolution!r}")
    decimals = max(0, math.ceil(-math.log10(resolution) - 1e-9)) + 1
    return round(value, decimals)


def run_metadata(scene_text: str, argv=None, *, now=None) -> dict:
    """Provenance of a run, for the ``"provenance"`` block of its summary.

    Parameters
    ----------
    scene_text : str
        The scene exactly as the run wrote it (``scene.toml``): its SHA-256 identifies the input.
    argv : sequence of str, optional
        The command line (default ``sys.argv``); written as one shell-quoted string, with
        ``pfem-skfem`` for the program when it ran as ``python -m``.
    now : datetime.datetime, optional
        The date to record (default: now, UTC).

    Returns
    -------
    dict
        ``package``, ``version``, ``python``, ``date`` (ISO 8601, UTC), ``scene_sha256``,
        ``command``.

    Examples
    --------
    >>> import datetime
    >>> m = run_metadata("x = 1\\n", ["pfem-skfem", "run", "a b.toml"],
    ...                  now=datetime.datetime(2026, 1, 2, tzinfo=datetime.timezone.utc))
    >>> m["command"], m["date"], m["scene_sha256"][:12]
    ("pfem-skfem run 'a b.toml'", '2026-01-02T00:00:00+00:00', '9e26bf369911')
    """
    from .. import __version__

    argv = list(sys.argv if argv is None else argv)
    if argv and Path(argv[0]).name == "__main__.py":
        argv[0] = "pfem-skfem"  # python -m pfem_skfem: the same command
    now = datetime.datetime.now(datetime.timezone.utc) if now is None else now
    return {
        "package": "pfem_skfem",
        "version": __version__,
        "python": ".".join(map(str, sys.version_info[:3])),
        "date": now.isoformat(timespec="seconds"),
        "scene_sha256": hashlib.sha256(scene_text.encode()).hexdigest(),
        "command": shlex.join(str(a) for a in argv),
    }
