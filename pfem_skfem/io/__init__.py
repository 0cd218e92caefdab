"""What a run writes and reads: VTK series, force log, signal filtering, plots, atomic files.

* :mod:`.frame_fields` — the fields of a state as written per frame (names, units), von Mises stress;
* :mod:`.vtk` — :class:`VTKSeries` (``.vtu`` frames and a ``.pvd`` collection), :func:`write_vtu`;
* :mod:`.force_log` — :class:`ForceLog` (the force CSV), :func:`read_forces`;
* :mod:`.signal` — Butterworth low-pass filter, smoothing and steady value of force histories;
* :mod:`.plots` — PNG plots of forces, fields (zoomed on the cutting zone) and meshes;
* :mod:`.files` — atomic writes, the JSON summary, its provenance and units.

Units: as in the package (mm, s, MPa, K; forces N per mm of thickness, written N/mm).
"""

from .frame_fields import FIELDS, FRAME_VALUES, field_name, frame_fields, von_mises, vtk_array_name
from .files import (SUMMARY_UNITS, atomic_write_bytes, read_text_input, round_to_resolution, run_metadata,
                    write_summary)
from .force_log import FORCE_COLUMNS, SCHEME_COLUMN, ForceLog, read_forces
from .plots import cutting_zone, plot_field_data, plot_fields, plot_forces, plot_mesh
from .signal import LowPassFilter, smooth_history, steady_value
from .vtk import Frame, VTKSeries, read_frame, write_tool_vtu, write_vtu

__all__ = [
    "atomic_write_bytes", "read_text_input", "cutting_zone", "FIELDS", "FORCE_COLUMNS", "SCHEME_COLUMN", "ForceLog", "Frame",
    "frame_fields", "FRAME_VALUES", "LowPassFilter", "plot_field_data", "plot_fields", "plot_forces",
    "plot_mesh", "read_forces", "round_to_resolution", "run_metadata", "smooth_history",
    "steady_value", "SUMMARY_UNITS", "vtk_array_name", "field_name", "von_mises", "VTKSeries", "write_summary",
    "read_frame", "write_tool_vtu", "write_vtu",
]
