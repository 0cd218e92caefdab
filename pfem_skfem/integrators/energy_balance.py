"""Belytschko's energy balance of the explicit scheme (Belytschko, Liu & Moran, Sect. 6.2.3).

|ΔKE + W_int − W_ext| ≤ tol · max(KE, |W_int|, |W_ext|, KE₀, floor): the works are trapezoidal
sums over the steps of one mesh, ½Δu·(f_n + f_{n+1}); a step above the stable one grows the
imbalance exponentially and is stopped before it produces garbage.

Units: energies in mJ (= N·mm) per mm of thickness.
"""

from __future__ import annotations

import numba
import numpy as np

from ..fem import State
from .failure import NumericalFailure

__all__ = ["EnergyBalance"]


class EnergyBalance:
    """The works and the check of one mesh's explicit run.

    Parameters
    ----------
    ke0
        Kinetic energy of the start state (mJ).
    x_shape
        Shape of the nodal arrays, (nnodes, 2).
    tolerance
        tol of the check (0.05 = 5 %).
    scale_floor
        Lower bound (mJ) of the energy scale (see :meth:`check`).
    """

    def __init__(self, ke0: float, x_shape, tolerance: float, scale_floor: float):
        if not scale_floor >= 0.0:
            raise ValueError(f"energy_scale_floor must be >= 0 mJ, got {scale_floor}")
        self.ke0 = ke0
        self.tolerance = tolerance
        self.scale_floor = float(scale_floor)
        self.w_int = 0.0
        self.w_ext = 0.0
        self.w_contact = 0.0
        self.steps = 0
        #: last step of the start-up window in which the balance is not judged (see :meth:`check`)
        self._grace_until = 10
        #: (t, ΔKE + W_int − W_ext, energy scale) of the last check [s, mJ, mJ]
        self.last = (float("nan"), 0.0, 0.0)
        self._dx_prev = np.zeros(x_shape)
        self._fc_prev = np.zeros(x_shape)

    def add_work(self, dw_int: float, dw_ext: float, dx: np.ndarray, contact_force: np.ndarray):
        """Trapezoidal work of the interval [t_n, t_{n+1}] just stepped (the contact part is booked
        by :meth:`check` once the force at t_{n+1} is known)."""
        self.w_int += dw_int
        self.w_ext += dw_ext
        self._fc_prev = contact_force
        self._dx_prev = dx

    def check(self, s: State, ke: float, contact_force: np.ndarray, judge: bool = True):
        """Judge the balance of state ``s``; raise :class:`NumericalFailure` (kind ``"energy"``).

        ``judge=False`` books the contact work of the step and records the balance in
        :attr:`last` without judging it: a subcycled step (:mod:`.subcycling`) is balanced only
        where every class is synchronised, between those states the velocity of a slow node and
        the work of a slow element are half a step of their class away from each other.

        The balance is kept per mesh (a remesh's transfer does not conserve energy), but Belytschko
        judges it against the energies accumulated since the start of the run: a caller that
        rebuilds the integrator at each remesh passes those as ``scale_floor`` (mJ), or the
        first steps on a new mesh, whose own work is tiny, are judged against almost nothing.

        It runs one step late, when the contact force at t_n (found while predicting t_{n+1}) is
        known: the kinetic energy ``ke`` uses v_n + h/2·a_corr,n, the velocity that includes the
        impulse acting at t_n, and the contact force enters the work like every other force at a
        step, trapezoidally, ½(F_c,n−1 + F_c,n)·(x_n − x_{n−1}). Without that, a node resting on the
        tool carries a spurious h·a_corr/2 in its velocity and the balance drifts by its energy (≈1 %).
        """
        # impact: a node hitting the tool gets the impulse at t_n while its force only starts to
        # work over [t_n, t_{n+1}], booked at the next check: the balance is off by that node's new
        # kinetic energy for exactly one step. Such steps are not judged (instability grows for many).
        w_c, impact = _contact_work_and_impact(self._fc_prev, np.ascontiguousarray(contact_force),
                                               self._dx_prev)
        # the first contact of a run is a sudden start too: the tool has done no work before it
        # (scale_floor = 0: no work on earlier meshes either), so its O(h) start-up imbalance
        # would be judged against the impact energy alone (10 % at rake −30°, < 1 % two steps
        # later; validation/decisions/extremes.py). Give it the same 10-step window as the run's start.
        if impact and self.w_contact == 0.0 and self.scale_floor == 0.0:
            self._grace_until = max(self._grace_until, self.steps + 10)
        if self.steps > 0:
            self.w_contact += w_c
        w_ext = self.w_ext + self.w_contact
        signed = ke - self.ke0 + self.w_int - w_ext
        imbalance = abs(signed)
        scale = max(ke, abs(self.w_int), abs(w_ext), self.ke0, self.scale_floor)
        self.steps += 1
        self.last = (float(s.t), float(signed), float(scale))
        # the first steps after a sudden start carry an O(h) start-up imbalance (≈10 % at step 1,
        # < 1 % by step 10 for an impulsive velocity); an unstable mode grows without bound
        if judge and self.steps > self._grace_until and not impact and scale > 0.0 \
                and imbalance > self.tolerance * scale and imbalance > 1e-15:
            raise NumericalFailure(
                f"energy balance violated: |ΔKE + W_int − W_ext| = {imbalance:.3e} mJ is "
                f"{imbalance / scale:.1%} of the largest energy term (tolerance "
                f"{self.tolerance:.0%}); the time step {s.dt:.3e} s is probably above "
                f"the stable step", kind="energy", step=s.step, time=s.t, last_good=s)


@numba.njit(cache=True)
def _contact_work_and_impact(fc_prev, fc, dx_prev):
    """(½ Σ (F_c,n−1 + F_c,n)·(x_n − x_{n−1}), whether a node is in contact at n but not at n−1),
    one pass over the nodes instead of the five array expressions it replaces."""
    w = 0.0
    impact = False
    for i in range(fc.shape[0]):
        now = fc[i, 0] != 0.0 or fc[i, 1] != 0.0
        if now and not (fc_prev[i, 0] != 0.0 or fc_prev[i, 1] != 0.0):
            impact = True
        w += (fc_prev[i, 0] + fc[i, 0]) * dx_prev[i, 0] + (fc_prev[i, 1] + fc[i, 1]) * dx_prev[i, 1]
    return 0.5 * w, impact
