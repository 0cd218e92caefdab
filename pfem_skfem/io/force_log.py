"""The force history of a run: an append-only CSV of cutting and feed forces, raw and filtered.

:class:`ForceLog` appends the forces (raw and causally low-pass filtered with
:class:`pfem_skfem.io.signal.LowPassFilter`) to a CSV file; reopened, it appends and restarts the
filter from the last filtered value, or from the exact filter state a checkpoint saved
(:attr:`ForceLog.filter_state`). Units in the column names (s, mm, N/mm: N per mm of thickness).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .files import atomic_write_bytes
from .signal import LowPassFilter

__all__ = ["FORCE_COLUMNS", "SCHEME_COLUMN", "ForceLog", "read_forces"]

FORCE_COLUMNS = ("time_s", "travel_mm", "Fc_N_per_mm", "Ff_N_per_mm", "Fc_filtered_N_per_mm",
                 "Ff_filtered_N_per_mm")
#: the optional last column: the time integrator of the row ("explicit"/"implicit"), so that a
#: run that changed scheme (a fallback, a resume with another scheme) says where in its own log
SCHEME_COLUMN = "scheme"


class ForceLog:
    """Append-only CSV log of the cutting and feed forces, with a causal low-pass filtered copy.

    Columns (:data:`FORCE_COLUMNS`): ``time_s`` (s), ``travel_mm`` (mm), ``Fc_N_per_mm``,
    ``Ff_N_per_mm`` (N per mm of thickness, from
    :func:`pfem_skfem.contact.tool_contact.tool_forces`), ``Fc_filtered_N_per_mm``,
    ``Ff_filtered_N_per_mm`` (the same through :class:`pfem_skfem.io.signal.LowPassFilter`, one sample per
    call of :meth:`log`, paper Fig. 15), and with ``scheme`` the :data:`SCHEME_COLUMN`.

    The filter is specified either by ``cutoff`` (Hz) and ``fs`` (Hz), or by a ``wavelength`` of tool
    travel (mm) with the cutting ``speed`` (mm/s) and the sampling interval ``dt`` (s), see
    :meth:`LowPassFilter.from_travel`. Without either, the filtered columns repeat the raw ones. The
    filter assumes one sample per ``dt``: log every step (or every k-th step with ``dt`` = k h).

    Parameters
    ----------
    path : str or Path
        CSV file (conventionally ``forces.csv``).
    cutoff, fs : float, optional
        Filter cut-off and sampling frequencies, Hz.
    wavelength, speed, dt : float, optional
        Alternative filter specification from tool travel.
    order : int
        Butterworth order.
    flush_every : int
        Rows buffered between flushes to disk (a killed run loses at most this many rows).
    resume : bool
        If True (default) and the file exists, append to it: a partial last line is discarded and
        the filter restarts at steady state on the last filtered value (no start-up transient).
        If False, the file is overwritten.
    truncate_after : float, optional
        When resuming from a checkpoint at time t_c (s), drop rows with time > t_c first.
    filter_state : ndarray, optional
        When resuming, the :attr:`filter_state` saved with the checkpoint: the filter continues
        from it exactly (a resumed run's filtered column equals the uninterrupted one's) instead
        of restarting at steady state on the last filtered value (a kink of a few N).
    fmt : str
        printf format of the numbers (10 significant digits keep Δt ~ 1e-10 s resolvable at t ~ 1 s).
    scheme : str, optional
        Write the :data:`SCHEME_COLUMN` with this value (:attr:`scheme` may change it between
        rows). A resumed file keeps the columns it has: one written without the column goes on
        without it.
    """

    def __init__(self, path, *, cutoff=None, fs=None, wavelength=None, speed=None, dt=None,
                 order: int = 2, flush_every: int = 100, resume: bool = True,
                 truncate_after: float | None = None, fmt: str = "%.10g",
                 filter_state: np.ndarray | None = None, scheme: str | None = None):
        self.path = Path(path)
        self.scheme = scheme
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if wavelength is not None:
            if speed is None or dt is None:
                raise ValueError("ForceLog: wavelength needs speed (mm/s) and dt (s)")
            self.filter = LowPassFilter.from_travel(wavelength, speed, dt, order=order)
        elif cutoff is not None:
            if fs is None:
                raise ValueError("ForceLog: cutoff needs fs (Hz)")
            self.filter = LowPassFilter(cutoff, fs, order=order)
        else:
            self.filter = None
        if flush_every < 1:
            raise ValueError(f"flush_every must be >= 1, got {flush_every}")
        self.flush_every = int(flush_every)
        self.fmt = fmt
        self.rows = 0
        self._pending = 0

        last = None
        self._with_scheme = scheme is not None
        if resume and self.path.exists():
            lines = self._clean_lines(self.path.read_text())
            self._with_scheme = lines[0].strip().endswith("," + SCHEME_COLUMN)
            if truncate_after is not None:
                # times are printed to 10 significant digits, which can round a row at t_c up:
                # compare with the same relative slack
                limit = truncate_after * (1.0 + 1e-9)
                lines = [lines[0]] + [ln for ln in lines[1:] if float(ln.split(",", 1)[0]) <= limit]
            atomic_write_bytes(self.path, "".join(lines).encode())
            self.rows = len(lines) - 1
            if self.rows:
                last = [float(v) for v in lines[-1].split(",")[:len(FORCE_COLUMNS)]]
        else:
            columns = FORCE_COLUMNS + ((SCHEME_COLUMN,) if self._with_scheme else ())
            atomic_write_bytes(self.path, (",".join(columns) + "\n").encode())
        if last is not None and self.filter is not None and filter_state is not None:
            self.filter.state = filter_state
        elif last is not None and self.filter is not None:
            # The first sample fed to LowPassFilter sets its state to steady state on it: feeding
            # the last filtered value (and discarding the output) restarts the filter there.
            self.filter.step(np.array(last[4:6]))
        self._file = open(self.path, "a", newline="")

    @property
    def filter_state(self) -> np.ndarray | None:
        """A copy of the low-pass filter's causal state after the last logged row (None without a
        filter or before the first row); pass it back as ``filter_state`` to resume."""
        return None if self.filter is None else self.filter.state

    @staticmethod
    def rows_until(path, time: float) -> int:
        """The complete rows of the log at ``path`` with a time up to ``time`` (s), with the
        1e-9 relative slack of the printed times; read only (what a resume would keep)."""
        lines = ForceLog._clean_lines(Path(path).read_text())
        limit = time * (1.0 + 1e-9)
        return sum(float(ln.split(",", 1)[0]) <= limit for ln in lines[1:])

    @staticmethod
    def _clean_lines(text: str) -> list[str]:
        """Header + complete data lines of an existing log (an interrupted write may leave a
        partial last line, without its newline or with a missing field)."""
        lines = text.splitlines(keepends=True)
        plain = ",".join(FORCE_COLUMNS)
        if not lines or lines[0].strip() not in (plain, plain + "," + SCHEME_COLUMN):
            raise ValueError(f"{text[:80]!r}... is not a ForceLog file (header "
                             f"{plain!r}, optionally with ',{SCHEME_COLUMN}', expected)")
        fields = len(lines[0].split(","))
        good = [lines[0]]
        for ln in lines[1:]:
            if ln.endswith("\n") and len(ln.split(",")) == fields:
                good.append(ln)
        return good

    def log(self, time: float, travel: float, Fc: float, Ff: float) -> tuple[float, float]:
        """Append one sample; return the filtered ``(Fc, Ff)`` in N/mm."""
        if self.filter is not None:
            fc_f, ff_f = self.filter.step(np.array([Fc, Ff], dtype=float))
        else:
            fc_f, ff_f = Fc, Ff
        vals = (time, travel, Fc, Ff, fc_f, ff_f)
        label = f",{self.scheme}" if self._with_scheme else ""
        self._file.write(",".join(self.fmt % float(v) for v in vals) + label + "\n")
        self.rows += 1
        self._pending += 1
        if self._pending >= self.flush_every:
            self.flush()
        return float(fc_f), float(ff_f)

    def flush(self) -> None:
        """Push buffered rows to disk."""
        self._file.flush()
        self._pending = 0

    def close(self) -> None:
        """Flush and close (idempotent)."""
        if not self._file.closed:
            self._file.flush()
            self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):  # a forgotten close() must not lose the buffered rows
        try:
            self.close()
        except Exception:
            pass


def read_forces(path) -> dict[str, np.ndarray]:
    """Read a :class:`ForceLog` CSV into ``{column: array}`` (partial last line ignored).

    Parameters
    ----------
    path : str or Path
        The log, a run's ``forces.csv``: one row per force sample, the mean tool force over the
        interval (per mm of thickness), raw and causally low-pass filtered.

    Returns
    -------
    dict of str -> ndarray, shape (m,)
        Keys :data:`FORCE_COLUMNS` with the units in their names: ``time_s`` (s),
        ``travel_mm`` (mm), ``Fc_N_per_mm``, ``Ff_N_per_mm`` and their ``_filtered`` copies
        (N/mm); and :data:`SCHEME_COLUMN` (strings) when the log has it. A log with its header
        only gives empty arrays.

    Raises
    ------
    OSError
        If the file cannot be read (FileNotFoundError for a missing one).
    ValueError
        If its header is not a force log's.
    """
    lines = ForceLog._clean_lines(Path(path).read_text())
    with_scheme = lines[0].strip().endswith("," + SCHEME_COLUMN)
    if len(lines) == 1:
        out = {c: np.zeros(0) for c in FORCE_COLUMNS}
        return out | ({SCHEME_COLUMN: np.zeros(0, dtype=str)} if with_scheme else {})
    n = len(FORCE_COLUMNS)
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2, usecols=range(n))
    out = {c: data[:, k].copy() for k, c in enumerate(FORCE_COLUMNS)}
    if with_scheme:
        out[SCHEME_COLUMN] = np.array([ln.rstrip("\r\n").rsplit(",", 1)[1] for ln in lines[1:]])
    return out
