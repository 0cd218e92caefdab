"""Belytschko's energy check of the explicit scheme: the start-up windows it does not judge, and
the growing imbalance it must stop (issue 14: the first tool contact of a run is a sudden start)."""

from types import SimpleNamespace

import numpy as np
import pytest

from pfem_skfem.integrators import NumericalFailure
from pfem_skfem.integrators.energy_balance import EnergyBalance

N = 4


def E(k):
    """The balanced energy: zero until the first contact at step 134, then growing linearly."""
    return 0.0 if k < 134 else 1e-8 * (k - 133)


def _drive(balance, ke_of_step, contact_step, nsteps):
    """Feed ``nsteps`` checks: kinetic energy ke_of_step(k) and the external work E(k) (a balanced
    run has KE = E), a contact force on node 0 from ``contact_step`` on (the impact) that does no
    work (the node does not move)."""
    for k in range(1, nsteps + 1):
        fc = np.zeros((N, 2))
        if k >= contact_step:
            fc[0, 1] = 1.0
        balance.check(SimpleNamespace(t=k * 1e-9, step=k, dt=1e-9), ke_of_step(k), fc)
        balance.add_work(0.0, E(k + 1) - E(k), np.zeros((N, 2)), fc)


def test_first_contact_transient_is_not_judged():
    # the body is at rest until the tool touches at step 134; the step after the impact carries
    # a 10 % offset (the kinetic energy of the impacted node, not yet matched by work) that
    # decays to < 1 % two steps later (as in validation/decisions/extremes.py's rake −30° cut): the run's
    # first contact is a sudden start, like step 1
    def ke(k):
        return E(k) * (1.0 + (0.1 * np.exp(-1.2 * (k - 135)) if k >= 135 else 0.0))
    b = EnergyBalance(0.0, (N, 2), 0.05, 0.0)
    _drive(b, ke, contact_step=134, nsteps=200)
    assert b.steps == 200
    assert abs(b.last[1]) < 1e-6 * b.last[2]          # balanced again


def test_growing_imbalance_after_the_window_still_stops():
    # an unstable mode after first contact: the kinetic energy outgrows the work exponentially
    def ke(k):
        return E(k) * 1.3 ** (k - 134)
    b = EnergyBalance(0.0, (N, 2), 0.05, 0.0)
    with pytest.raises(NumericalFailure) as err:
        _drive(b, ke, contact_step=134, nsteps=200)
    assert err.value.kind == "energy"
    assert 144 <= err.value.step <= 146               # judged again right after the 10-step window


def test_no_window_at_a_later_contact_on_a_new_mesh():
    # a mesh built after the tool has done work (scale_floor > 0): a new contact is an ordinary
    # impact (one step unjudged), not a start; an imbalance of 10 % of the floor stops the run
    def ke(k):
        return 0.0 if k < 50 else 1e-7
    b = EnergyBalance(0.0, (N, 2), 0.05, 1e-6)
    with pytest.raises(NumericalFailure) as err:
        for k in range(1, 81):
            fc = np.zeros((N, 2))
            if k >= 50:
                fc[0, 1] = 1.0
            b.check(SimpleNamespace(t=k * 1e-9, step=k, dt=1e-9), ke(k), fc)
            b.add_work(0.0, 0.0, np.zeros((N, 2)), fc)
    assert err.value.step == 51
