"""The one interface both schemes give the driver: :class:`TimeIntegrator`.

A driver (``pfem_skfem.cutting.run``) asks an integrator to cover an interval of time,
``advance(state, h)``, and gets back the states it reached; each scheme owns its step size
(:attr:`TimeIntegrator.step_size`: the explicit stable step, the implicit nominal step) and
decides how to cover ``h`` with it. What only one scheme has goes through typed hooks with a
neutral default, so the driver reads the same for both and never writes into an integrator:

* :meth:`TimeIntegrator.carried_increment` / :meth:`TimeIntegrator.seed_increment` — the last
  accepted increment that starts the next mesh's Newton iterations (:class:`CarriedIncrement`;
  implicit only, None / no-op for the explicit scheme);
* :attr:`TimeIntegrator.repeat_rescue` — whether a step that fails on a remeshed state may be
  rescued by yet another remesh before the next regular one;
* :attr:`TimeIntegrator.quality_check_every` — every how many steps the driver judges element
  quality (a pass over all elements).

Units: s, mm, MPa.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, Iterator

import numpy as np

from ..fem import State

__all__ = ["CarriedIncrement", "TimeIntegrator", "equal_substeps"]


@dataclass(frozen=True)
class CarriedIncrement:
    """An accepted step's increment, the predictor of the next step's Newton iterations.

    Attributes
    ----------
    h
        Step size of the increment (s).
    du
        Displacement increment ū = x_{n+1} − x_n per particle, shape (nnodes, 2), mm.
    dp
        Pressure increment per particle, shape (nnodes,), MPa; None without a pressure unknown.
    """

    h: float
    du: np.ndarray
    dp: np.ndarray | None = None


class TimeIntegrator(ABC):
    """A time-stepping scheme on one mesh (build a new one after each remesh)."""

    #: a failure on a freshly remeshed state may be rescued by another remesh before the next
    #: regular one (False: at most one rescue per remesh interval)
    repeat_rescue: ClassVar[bool] = True
    #: the driver judges element quality every this many steps
    quality_check_every: ClassVar[int] = 1

    @property
    @abstractmethod
    def step_size(self) -> float:
        """The scheme's own step, s: the largest step :meth:`advance` takes.

        The explicit stable step of the mesh, or the implicit nominal step; ``inf`` for a scheme
        that covers any interval in one step.
        """

    @abstractmethod
    def advance(self, state: State, h: float) -> list[State]:
        """Cover the interval [t, t + h] from ``state``, in steps the scheme chooses.

        Parameters
        ----------
        state : State
            The start state, at time t = ``state.t`` (s), on this integrator's mesh.
        h : float
            Length of the interval, s (> 0). The scheme covers it in one or more steps of at most
            :attr:`step_size` (and cuts a step that fails, where it can).

        Returns
        -------
        list of State
            Every state reached, in order; the last is at t + h. ``state`` is not changed.

        Raises
        ------
        NumericalFailure
            When the scheme cannot cover the interval (NaN, an inverted element, Newton failing
            after its step cuts, an energy blow-up); it carries the last good state.
        """

    def carried_increment(self, state: State) -> CarriedIncrement | None:
        """The increment that ended at ``state``, for the integrator of the next mesh (None if the
        scheme has none, or if it does not end at ``state``)."""
        return None

    def seed_increment(self, state: State, carried: CarriedIncrement) -> None:
        """Start the next step from ``carried`` (transferred to this mesh's particles); a scheme
        without a predictor ignores it."""

    def evolve(self, state: State, h: float, intervals: int) -> Iterator[State]:
        """Yield every state reached in ``intervals`` successive :meth:`advance` calls of ``h``
        (s) from ``state`` (several per interval where the scheme cuts a step)."""
        if not h > 0.0:
            raise ValueError(f"the interval h must be > 0 s, got {h}")
        if intervals < 0:
            raise ValueError(f"the number of intervals must be >= 0, got {intervals}")
        s = state
        for _ in range(intervals):
            for s in self.advance(s, h):
                yield s


def equal_substeps(h: float, step: float) -> tuple[int, float]:
    """(n, h/n): the fewest equal steps of at most ``step`` (s) that cover ``h`` (s).

    ``h`` up to ``k · step`` (1 + 1e-9) is k steps, so round-off in the driver's remaining time
    (or its factor 1 + 1e-12 that lands the last state on the travel) never adds a step."""
    n = max(1, math.ceil(h / (step * (1.0 + 1e-9))))
    return n, h / n
