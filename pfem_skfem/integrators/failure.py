"""The one exception of a run that went numerically wrong, with the kind of failure it was."""

from __future__ import annotations

__all__ = ["NumericalFailure", "FAILURE_KINDS"]

#: What can go wrong in a step, and what the driver may do about it:
#: ``inversion`` (an element turned inside out: a fresh mesh may cure it), ``newton`` (the implicit
#: Newton did not converge after its step cuts: likewise), ``energy`` (the explicit energy balance
#: is violated: an unstable step, which a new mesh would only hide), ``nan`` (a non-finite field),
#: ``contact`` (a particle was lost through the tool), ``remesh`` (the cloud could not be
#: triangulated), ``self_contact`` (two parts of the workpiece boundary met, e.g. the chip landed
#: on the uncut surface, in a run that does not model self-contact), ``inertia`` (a mass-scaled
#: run whose chip carries more kinetic energy than its guard allows: the result is the artificial
#: inertia's, and no new mesh changes that).
FAILURE_KINDS = ("inversion", "newton", "energy", "nan", "contact", "remesh", "self_contact", "inertia")


class NumericalFailure(RuntimeError):
    """A run went numerically wrong (NaN, inverted element, Newton failure, instability, or
    a mass-scaled chip too heavy to trust).

    Parameters
    ----------
    message : str
        What happened, in words.
    kind : str
        One of :data:`FAILURE_KINDS`; callers decide on it, never on the message text.
    step, time
        Where it happened (step index, time in s).
    last_good : State, optional
        The last state that passed every check (to be written to disk by the driver).
    """

    def __init__(self, message: str, *, kind: str, step: int, time: float, last_good=None):
        if kind not in FAILURE_KINDS:
            raise ValueError(f"NumericalFailure kind must be one of {FAILURE_KINDS}, got {kind!r}")
        super().__init__(f"{message} (step {step}, t = {time:.6e} s)")
        self.kind = kind
        self.step = step
        self.time = time
        self.last_good = last_good
