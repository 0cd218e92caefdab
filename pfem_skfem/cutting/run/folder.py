"""The run folder: what a run writes there, the marker that says a run of this package made it,
and the lock that lets one process at a time write it.

A run folder holds only files a run writes (:data:`RUN_OUTPUTS`, the ``frames/`` series and the
temporaries of atomic writes) and the marker :data:`MARKER`, written when the folder is prepared.
``overwrite`` clears such a folder, and nothing else: a folder that holds anything a run does not
write (a user's notes, the file a shell redirects output into, a subfolder) or that no run of this
package made is refused by name, and nothing in it is deleted.

The lock (:class:`RunFolderLock`, the file :data:`LOCK`) is held by a run, a resume, a plot and a
study case for as long as they write the folder; a second writer is refused with the pid of the
first. It is an OS advisory lock (``flock``; ``msvcrt.locking`` on Windows) on an open file, so
the operating system releases it when its process dies: a lock left by a killed process is
recognised as free without any clean-up.
"""

from __future__ import annotations

import json
import os
import re
import socket
import sys
from datetime import datetime, timezone
from pathlib import Path

__all__ = ["FAILURE_KINDS", "FRAMES", "LOCK", "MARKER", "RUN_FILES", "RUN_OUTPUTS", "RunFolderError",
           "RunFolderLock", "RunFolderUnwritable", "foreign_entries", "lock_run_folder", "lost_outputs", "made_by_a_run",
           "prepare_run_folder",
           "read_failure", "write_failure"]

#: marker file of a folder a run of this package made (JSON: package, version, date)
MARKER = ".pfem_skfem_run"
#: lock file of a run folder (holds the pid and host of the process writing the folder)
LOCK = ".pfem_skfem_lock"
#: files whose presence makes a folder a run folder (one of them is written at a run's start)
RUN_FILES = ("scene.toml", "summary.json", "checkpoint.npz", "forces.csv")
#: every file a run writes at the top of its folder (besides :data:`FRAMES`)
RUN_OUTPUTS = frozenset(RUN_FILES + ("checkpoint.tmp.npz", "forces.png", "fields.png", "FAILED.txt",
                                     "failure.vtu", MARKER, LOCK))
#: the kinds of a run's failure record (``FAILED.txt``): a numerical failure (its last good state is
#: the checkpoint, resumed on a fresh mesh), an unexpected error of the code (the same), an I/O
#: error (the disk, not the physics: resumed exactly from the last checkpoint)
FAILURE_KINDS = ("numerical", "unexpected", "io")
#: the subfolder of the VTK series (``frame.pvd``, ``frame_NNNNNN.vtu``, ``tool.pvd``, ``tool_*.vtu``)
FRAMES = "frames"
_FRAME_FILE = re.compile(r"(frame|tool)(_\d{6,})?\.(vtu|pvd)\Z")
#: the plots ``pfem-skfem plot`` draws beside the run's own (:mod:`.replot`) and the default file
#: of ``pfem-skfem animate`` (:mod:`.animate`)
_REPLOT_FILE = re.compile(r"((fields_frame\d{3,}|forces_replot)\.png|chip_\w+\.(gif|mp4))\Z")
#: temporaries of the atomic writes (``io.files``: ``.<name>.<random>.tmp``)
_TEMPORARY = re.compile(r"\..+\.tmp\Z")


class RunFolderError(ValueError):
    """An output folder that cannot take this run: it already holds one (and overwrite was not
    asked), it holds files no run writes, another process is writing it, it is not a folder, or
    its run cannot be resumed (completed, no readable checkpoint). Raised before any work; the
    CLI reports it as invalid input (exit code 2)."""


class RunFolderUnwritable(RunFolderError, OSError):
    """An output folder (or its lock) that cannot be created or written: the disk's or the
    permissions' fault, not the input's; the CLI reports it as an I/O error (exit code 3)."""


def _is_run_output(path: Path, top: bool) -> bool:
    if path.is_symlink():
        return False                  # a link is the user's: never followed, never deleted
    name = path.name
    if _TEMPORARY.match(name):
        return path.is_file()
    if top:
        if name == FRAMES:
            return path.is_dir()
        return (name in RUN_OUTPUTS or bool(_REPLOT_FILE.match(name))) and path.is_file()
    return bool(_FRAME_FILE.match(name)) and path.is_file()


def foreign_entries(folder: str | Path) -> list[str]:
    """What in ``folder`` no run writes, as paths relative to it (a folder with a trailing ``/``),
    sorted; empty for a folder that holds only a run's files."""
    folder = Path(folder)
    foreign = []
    for entry in sorted(folder.iterdir()):
        if not _is_run_output(entry, top=True):
            foreign.append(entry.name + ("/" if entry.is_dir() and not entry.is_symlink() else ""))
        elif entry.name == FRAMES:
            foreign += [f"{FRAMES}/{e.name}" + ("/" if e.is_dir() else "")
                        for e in sorted(entry.iterdir()) if not _is_run_output(e, top=False)]
    return foreign


def made_by_a_run(folder: str | Path) -> bool:
    """Whether a run of this package made ``folder``: its :data:`MARKER`, or, for a folder written
    before the marker existed, a ``summary.json`` whose provenance names this package."""
    folder = Path(folder)
    if (folder / MARKER).is_file():
        return True
    try:
        summary = json.loads((folder / "summary.json").read_text())
        return summary.get("provenance", {}).get("package") == "pfem_skfem"
    except (OSError, ValueError, AttributeError):
        return False


def _listing(names: list[str], most: int = 6) -> str:
    shown = ", ".join(names[:most])
    return shown + (f" and {len(names) - most} more" if len(names) > most else "")


class RunFolderLock:
    """The exclusive lock of a run folder, held from construction until :meth:`release`.

    Parameters
    ----------
    folder : str or Path
        An existing folder.
    what : str
        What takes the lock (``"run"``, ``"resume"``, ``"plot"``), for the refusal's message.

    Raises
    ------
    RunFolderError
        If another live process holds the lock (the message names its pid and host).
    """

    def __init__(self, folder: str | Path, what: str = "run"):
        self._fd: int | None = None
        self.path = Path(folder) / LOCK
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise RunFolderUnwritable(f"cannot create the lock {str(self.path)!r} of the run folder: "
                                 f"{err.strerror or err}") from None
        if not _try_lock(fd):
            holder = _read_holder(fd)
            os.close(fd)
            raise RunFolderError(
                f"run folder {str(self.path.parent)!r} is being written by another process "
                f"({holder}): a second {what} into it is refused; wait for that one to end, or "
                f"choose another folder")
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "what": what,
                                 "since": datetime.now(timezone.utc).isoformat(timespec="seconds")},
                                ).encode() + b"\n")
        self._fd = fd

    @property
    def held(self) -> bool:
        """Whether this object still holds the lock."""
        return self._fd is not None

    def release(self) -> None:
        """Release the lock. The file stays, emptied (removing it would race a process opening
        it; emptied, a folder's files are the same before and after a refused resume or a plot)."""
        if self._fd is not None:
            fd, self._fd = self._fd, None
            try:
                os.ftruncate(fd, 0)
            finally:
                _unlock(fd)
                os.close(fd)

    def __enter__(self) -> "RunFolderLock":
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def __del__(self):
        try:
            self.release()
        except OSError:
            pass


if sys.platform == "win32":                                       # pragma: no cover
    import msvcrt

    def _try_lock(fd: int) -> bool:
        try:
            os.lseek(fd, 0, os.SEEK_SET)
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
            return True
        except OSError:
            return False

    def _unlock(fd: int) -> None:
        os.lseek(fd, 0, os.SEEK_SET)
        msvcrt.locking(fd, msvcrt.LK_UNLCK, 1)
else:
    import fcntl

    def _try_lock(fd: int) -> bool:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            return False

    def _unlock(fd: int) -> None:
        fcntl.flock(fd, fcntl.LOCK_UN)


def _read_holder(fd: int) -> str:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        info = json.loads(os.read(fd, 4096).decode() or "{}")
        return (f"pid {info['pid']} on {info['host']}, a {info.get('what', 'run')} since "
                f"{info.get('since', '?')}")
    except (OSError, ValueError, KeyError, TypeError):
        return "pid unknown"


def lock_run_folder(out: str | Path, what: str) -> RunFolderLock:
    """The lock of the existing run folder ``out`` (a resume, a plot), or :class:`RunFolderError`."""
    out = Path(out)
    if not out.is_dir():
        raise RunFolderError(f"run folder {str(out)!r} not found")
    return RunFolderLock(out, what)


def prepare_run_folder(out: str | Path, overwrite: bool = False) -> RunFolderLock:
    """Create (or, with ``overwrite``, clear) the folder ``out`` of a new run and lock it.

    Parameters
    ----------
    out : str or Path
        The run's folder; created with its parents when missing.
    overwrite : bool
        Clear a folder that holds an earlier run. Only a folder that a run of this package made
        (:func:`made_by_a_run`) and that holds nothing but a run's files (:func:`foreign_entries`
        is empty) is cleared, and only of those files; anything else is refused.

    Returns
    -------
    RunFolderLock
        The folder's lock, held: the caller releases it when the run ends.

    Raises
    ------
    RunFolderError
        If ``out`` is a file, cannot be created, is being written by another process, holds a
        run and ``overwrite`` is False, or holds anything that is not a run's output.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise RunFolderError(f"output folder {str(out)!r} is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise RunFolderUnwritable(f"cannot create output folder {str(out)!r}: {err.strerror or err}") from None
    # the lock first: a folder another process writes is neither judged nor cleared
    lock = RunFolderLock(out, "run")
    try:
        entries = [e for e in out.iterdir() if e.name != LOCK]
        if entries:
            _check_clearable(out, overwrite)
            _clear(out)
        _write_marker(out)
    except BaseException:
        lock.release()
        raise
    return lock


def _check_clearable(out: Path, overwrite: bool) -> None:
    foreign = foreign_entries(out)
    runs = made_by_a_run(out)
    if not overwrite:
        held = "a run" + (" and other files" if foreign else "") if runs else "other files"
        raise RunFolderError(
            f"output folder {str(out)!r} already holds {held}: choose another folder"
            + (f", continue it with `pfem-skfem resume {out}`, or replace it with --overwrite "
               f"(overwrite=True)" if runs and not foreign else ""))
    if foreign:
        raise RunFolderError(
            f"output folder {str(out)!r} holds files no run writes ({_listing(foreign)}): "
            f"--overwrite clears only a folder that holds nothing but a run's outputs, so nothing "
            f"is deleted; move them or choose another folder")
    if not runs:
        raise RunFolderError(
            f"output folder {str(out)!r} was not made by a run of this package (no {MARKER} "
            f"marker, no summary.json of pfem_skfem): it is not cleared; choose another folder")


def _clear(out: Path) -> None:
    """Remove a run's outputs from ``out`` (already judged to hold nothing else)."""
    for entry in out.iterdir():
        if entry.name in (LOCK, MARKER):
            continue
        if entry.name == FRAMES:
            for f in entry.iterdir():
                f.unlink()
            entry.rmdir()
        else:
            entry.unlink()


def _write_marker(out: Path) -> None:
    from ... import __version__

    if not (out / MARKER).is_file():
        (out / MARKER).write_text(json.dumps({
            "package": "pfem_skfem", "version": __version__,
            "created": datetime.now(timezone.utc).isoformat(timespec="seconds")}) + "\n")


def write_failure(folder: str | Path, kind: str, message: str) -> bool:
    """Write the failure record ``FAILED.txt`` (``kind: <kind>`` then the message), atomically:
    a full disk leaves no record rather than an empty one. Returns whether it was written."""
    from ...io import atomic_write_bytes

    if kind not in FAILURE_KINDS:
        raise ValueError(f"failure kind must be one of {FAILURE_KINDS}, got {kind!r}")
    try:
        atomic_write_bytes(Path(folder) / "FAILED.txt", f"kind: {kind}\n{message}\n".encode())
        return True
    except OSError:
        return False


def read_failure(folder: str | Path) -> tuple[str, str] | None:
    """(kind, message) of the failure record of ``folder``, or None without one. A record written
    before records had a kind is a numerical failure's (the only kind a run recorded then)."""
    try:
        text = (Path(folder) / "FAILED.txt").read_text(errors="replace")
    except FileNotFoundError:
        return None
    first, _, rest = text.partition("\n")
    if first.startswith("kind: ") and first[6:].strip() in FAILURE_KINDS:
        return first[6:].strip(), rest.strip()
    return "numerical", text.strip()


def lost_outputs(folder: str | Path, counters, t: float, *, forces: bool = True) -> str | None:
    """What of the force log (with ``forces``) and the frame series of the run folder ``folder``
    no longer holds what the checkpoint's ``counters`` say was written up to its time ``t`` (s);
    None: all there. Read only. Checkpoints written before the counters held the row count
    check the frames only."""
    from ...io import ForceLog, VTKSeries

    folder = Path(folder)
    rows_counted = getattr(counters, "force_rows", None)
    if forces and rows_counted is not None:
        try:
            rows = ForceLog.rows_until(folder / "forces.csv", t)
        except (OSError, ValueError):
            rows = None
        if rows is None:
            return f"forces.csv is missing or unreadable (the run had logged {rows_counted} rows)"
        if rows != rows_counted:
            return (f"forces.csv holds {rows} rows up to the checkpoint's time, the run had "
                    f"logged {rows_counted}")
    try:
        frames = VTKSeries.listed(folder / "frames", "frame", until=t)
    except (OSError, ValueError) as err:
        return f"frames/frame.pvd is unreadable ({err})"
    if counters.frames and frames is None:
        return f"frames/frame.pvd is missing (the run had written {counters.frames} frames)"
    if frames is not None:
        if len(frames) != counters.frames:
            return (f"frames/frame.pvd lists {len(frames)} frames up to the checkpoint's time, "
                    f"the run had written {counters.frames}")
        gone = [f.file for f in frames if not (folder / "frames" / f.file).is_file()]
        if gone:
            return f"frames/{gone[0]} is missing ({len(gone)} listed frame file(s) in all)"
    return None
