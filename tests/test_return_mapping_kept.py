"""A workspace kept over calls (the implicit scheme's, one per mesh) gives the return mapping of a
fresh one: the same plastic set and sweeps, the stresses and state to a few ulp (the powers θ*ᵐ,
max(ēᵖ_n, 0)ⁿ are then binomial series about the last pow, a few ulp from it), Δγ = 0 at the
elastic points, and results that are copies (the next call does not change them)."""

import numpy as np
import pytest

from pfem_skfem.material import AISI_4340, MaterialState, ReturnMappingWorkspace, return_mapping


def _state(n, rng):
    st = MaterialState.initial(n)
    st.eps_p[:] = rng.uniform(0.0, 0.5, n)
    return st


def test_kept_workspace_equals_fresh_over_calls():
    rng = np.random.default_rng(11)
    n = 400
    st = _state(n, rng)
    T = rng.uniform(300.0, 900.0, n)
    ws = ReturnMappingWorkspace(n, AISI_4340)
    first = None
    for k, amp in enumerate((0.02, 0.021, 0.0)):      # plastic, plastic, then elastic (f = I)
        f = np.eye(2) + amp * rng.normal(size=(n, 2, 2))
        kept = return_mapping(f, st, T, 1e-8, AISI_4340, workspace=ws)
        fresh = return_mapping(f, st, T, 1e-8, AISI_4340)
        assert np.array_equal(kept.plastic, fresh.plastic)
        if amp:
            assert kept.plastic.sum() > n // 4
        for name in ("cauchy", "dev_kirchhoff", "flow_stress", "delta_gamma", "eps_p_rate", "heat_source"):
            a, b = getattr(kept, name), getattr(fresh, name)
            assert np.max(np.abs(a - b)) <= 1e-13 * max(np.max(np.abs(b)), 1e-300), name
        assert np.max(np.abs(kept.state.be_bar - fresh.state.be_bar)) <= 1e-14
        assert not kept.delta_gamma[~kept.plastic].any()
        if first is None:
            first = (kept, kept.cauchy.copy(), kept.flow_stress.copy(), kept.state.J.copy())
    # the first call's result was not overwritten by the later ones
    r, c, fs, J = first
    assert np.array_equal(r.cauchy, c) and np.array_equal(r.flow_stress, fs) and np.array_equal(r.state.J, J)


def test_kept_workspace_of_another_size_is_refused():
    rng = np.random.default_rng(1)
    with pytest.raises(ValueError, match="workspace: built for 10 points"):
        return_mapping(np.tile(np.eye(2), (5, 1, 1)), _state(5, rng), 300.0, 1e-8, AISI_4340,
                       workspace=ReturnMappingWorkspace(10, AISI_4340))
