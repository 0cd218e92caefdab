"""The driver's contact checks at every remesh: a particle lost through the tool, and two parts of
the workpiece boundary meeting in a run that does not model self-contact.

Both stop the run with a :class:`~pfem_skfem.integrators.NumericalFailure` that names the cause,
the step and the travel, and hands the state checked (the last good one) to the driver, which
writes it to disk. Checked at every remesh (every ``remesh.every_mm`` of travel, 0.002 mm by
default): between two checks the chip moves a fraction of h_min, so a contact is seen before the
two boundaries cross.
"""

from __future__ import annotations

import numpy as np

from ...contact import Tool, closest_facing_gap
from ...fem import State
from ...integrators import NumericalFailure

__all__ = ["check_tool_penetration", "check_self_contact"]


def check_tool_penetration(tool: Tool, s: State, h_min: float) -> float:
    """The deepest penetration of a particle into ``tool`` (mm, ≥ 0 when any is inside); a
    particle deeper than h_min/2 is lost through the tool: NumericalFailure kind ``contact``."""
    g = tool.gap(s.x)
    worst = int(np.argmin(g))
    limit = 0.5 * h_min
    if g[worst] < -limit:
        raise NumericalFailure(
            f"particle {worst} lost through the tool: it is {-g[worst]:.2e} mm inside "
            f"(limit {limit:.2e} mm = h_min/2)", kind="contact", step=s.step, time=s.t, last_good=s)
    return float(-g[worst])


def check_self_contact(s: State, segments: np.ndarray, h_min: float, travel: float) -> None:
    """Stop (NumericalFailure kind ``self_contact``) when a boundary particle faces another part
    of the workpiece boundary closer than h_min (:func:`~pfem_skfem.contact.closest_facing_gap`):
    the chip has landed on the workpiece, which this run does not model."""
    got = closest_facing_gap(s.x, segments, h_min)
    if got is None:
        return
    d, node, _ = got
    x, y = s.x[node]
    raise NumericalFailure(
        f"self-contact at {travel:.4f} mm of travel: boundary particle {node} at ({x:.4f}, {y:.4f}) mm "
        f"is {d:.2e} mm from another part of the workpiece boundary (limit h_min = {h_min:.2e} mm), "
        f"e.g. the chip landing on the uncut surface; [physics] self_contact = true models it",
        kind="self_contact", step=s.step, time=s.t, last_good=s)
