"""Tests of the Johnson–Cook law, the J2 return mapping and its consistent tangent.

Reference values are closed forms computed in the tests, and the numpy oracle
``tests/material_oracle.py`` (the vectorized implementations the package ran before issue 10)
for the compiled kernels; tolerances are justified next to each assertion. Runs in a few seconds.
"""

import numpy as np
import pytest

import material_oracle as oracle
from pfem_skfem.material import (AISI_4340, EPS_P_TINY, MaterialState, drive, mixed_cauchy, return_mapping,
                                 spatial_tangent)

SQ23 = np.sqrt(2.0 / 3.0)
ONE4 = np.array([1.0, 1.0, 0.0, 1.0])


def jc_by_hand(mat, eps, rate, T):
    """Johnson–Cook (Eqs. 77, 78, 80) written out once more, scalar by scalar."""
    theta = min(max((T - mat.T_room) / (mat.T_melt - mat.T_room), 0.0), 1.0)
    value = ((mat.A + mat.B * eps**mat.n) * (1.0 + mat.C * np.log((rate + mat.eps_rate0)
                                                                  / mat.eps_rate0))
             * (1.0 - theta**mat.m))
    return max(value, mat.sigma_floor)


def sym2(a):
    """(n, 4) → in-plane (n, 2, 2)."""
    m = np.empty((a.shape[0], 2, 2))
    m[:, 0, 0], m[:, 1, 1] = a[:, 0], a[:, 1]
    m[:, 0, 1] = m[:, 1, 0] = a[:, 2]
    return m


def shear_history(gamma_max, nsteps):
    g = np.linspace(0.0, gamma_max, nsteps + 1)[1:]
    F = np.tile(np.eye(2), (nsteps, 1, 1))
    F[:, 0, 1] = g
    return F


# --------------------------------------------------------------------------- Johnson–Cook law
def test_aisi_4340_constants():
    m = AISI_4340
    assert (m.A, m.B, m.n, m.C, m.m, m.eps_rate0) == (792.0, 510.0, 0.26, 0.014, 1.03, 1.0)
    assert (m.T_melt, m.T_room, m.E, m.nu, m.eta_p) == (1648.0, 293.0, 200.5e3, 0.3, 0.9)
    assert m.density == 7.9e-9 and m.conductivity == 50.0 and m.rho_cp == 4.02
    # closed-form elastic constants, exact up to round-off
    assert m.mu == pytest.approx(200.5e3 / 2.6, rel=1e-14)
    assert m.kappa == pytest.approx(200.5e3 / 1.2, rel=1e-14)
    assert m.lame_lambda == pytest.approx(200.5e3 * 0.3 / (1.3 * 0.4), rel=1e-14)
    assert m.diffusivity == pytest.approx(50.0 / 4.02, rel=1e-14)        # mm²/s
    assert m.specific_heat * m.density == pytest.approx(4.02, rel=1e-14)


@pytest.mark.parametrize("eps, rate, T", [
    (0.0, 0.0, 293.0), (0.1, 0.0, 293.0), (0.5, 1e4, 293.0), (0.3, 1e6, 900.0),
    (1.2, 3.0, 1500.0), (2e-9, 0.5, 700.0)])
def test_flow_stress_closed_form(eps, rate, T):
    got = AISI_4340.flow_stress(eps, rate, T)
    # same formula evaluated differently (log vs log1p, scalar vs array): round-off only
    assert got == pytest.approx(jc_by_hand(AISI_4340, eps, rate, T), rel=1e-13)


def test_flow_stress_limits():
    m = AISI_4340
    eps = np.array([0.0, 0.2, 1.0])
    # below room temperature θ* clamps to 0: no softening, no extra hardening
    np.testing.assert_array_equal(m.flow_stress(eps, 0.0, 200.0), m.flow_stress(eps, 0.0, m.T_room))
    np.testing.assert_allclose(m.flow_stress(eps, 0.0, 200.0), m.A + m.B * eps**m.n, rtol=1e-15)
    # at and above melt the JC strength is zero: the floor remains
    np.testing.assert_array_equal(m.flow_stress(eps, 1e5, m.T_melt), m.sigma_floor)
    np.testing.assert_array_equal(m.flow_stress(eps, 1e5, 3000.0), m.sigma_floor)
    # zero plastic rate: the regularized rate factor (Eq. 80) is exactly 1
    T = 800.0
    theta = (T - m.T_room) / (m.T_melt - m.T_room)
    static = (m.A + m.B * eps**m.n) * (1.0 - theta**m.m)
    np.testing.assert_array_equal(m.flow_stress(eps, 0.0, T), static)
    np.testing.assert_array_equal(m.flow_stress(eps, 0.0, T), m.rate_independent().flow_stress(eps, 1e6, T))
    # broadcasting
    assert m.flow_stress(np.zeros((3, 1)), np.zeros(4), 293.0).shape == (3, 4)


def test_flow_stress_derivatives_vs_fd():
    m = AISI_4340
    rng = np.random.default_rng(1)
    eps = rng.uniform(0.01, 2.0, 50)
    rate = rng.uniform(0.0, 1e5, 50)
    T = rng.uniform(300.0, 1600.0, 50)        # strictly inside (T_room, T_melt): smooth region
    s, de, dr, dT = m.flow_stress_derivatives(eps, rate, T)
    # central differences with relative steps h: truncation O(h²) ~ 1e-12, round-off ~ 1e-16/h
    h = 1e-6
    fd_e = (m.flow_stress(eps * (1 + h), rate, T) - m.flow_stress(eps * (1 - h), rate, T)) / (2 * h * eps)
    fd_r = (m.flow_stress(eps, rate + h * (rate + 1), T) - m.flow_stress(eps, rate - h * (rate + 1), T)) \
        / (2 * h * (rate + 1))
    fd_T = (m.flow_stress(eps, rate, T + 1e-3) - m.flow_stress(eps, rate, T - 1e-3)) / 2e-3
    np.testing.assert_allclose(de, fd_e, rtol=1e-7)
    np.testing.assert_allclose(dr, fd_r, rtol=1e-7)
    np.testing.assert_allclose(dT, fd_T, rtol=1e-7)
    # clamped temperatures: zero T-derivative; ε = 0: slope taken at EPS_P_TINY (finite)
    _, de0, _, dT0 = m.flow_stress_derivatives([0.0, 0.1, 0.1], 0.0, [293.0, 250.0, 1700.0])
    assert dT0.tolist() == [0.0, 0.0, 0.0]
    assert de0[0] == pytest.approx(m.n * m.B * EPS_P_TINY ** (m.n - 1), rel=1e-14)
    assert np.isfinite(de0[0])
    # in the floor all derivatives vanish
    assert all(float(d) == 0.0 for d in m.flow_stress_derivatives(0.5, 10.0, 1700.0)[1:])


@pytest.mark.parametrize("name, value", [
    ("E", 0.0), ("nu", 0.5), ("nu", -1.0), ("density", 0.0), ("conductivity", -1.0),
    ("rho_cp", 0.0), ("A", -1.0), ("B", -1.0), ("n", -0.1), ("C", -0.01), ("m", 0.0),
    ("eps_rate0", 0.0), ("T_melt", 293.0), ("T_room", 0.0), ("eta_p", 1.1), ("eta_p", -0.1),
    ("sigma_floor", -1.0), ("A", float("nan"))])
def test_parameter_validation_names_the_parameter(name, value):
    with pytest.raises(ValueError, match=name):
        AISI_4340.replace(**{name: value})


def test_replace_keeps_frozen_preset():
    hot = AISI_4340.replace(T_room=400.0)
    assert hot.T_room == 400.0 and AISI_4340.T_room == 293.0
    with pytest.raises(Exception):
        AISI_4340.A = 1.0                     # frozen dataclass


# ------------------------------------------------------------------------------- state object
def test_material_state_roundtrip():
    st = MaterialState.initial(5)
    np.testing.assert_array_equal(st.be_bar, np.tile(ONE4, (5, 1)))
    st.eps_p[:] = np.arange(5.0)
    sub = st.take([4, 0, 0])
    assert len(sub) == 3 and sub.eps_p.tolist() == [4.0, 0.0, 0.0]
    back = MaterialState.from_dict(st.as_dict())
    np.testing.assert_array_equal(back.eps_p, st.eps_p)
    c = st.copy()
    c.J[0] = 2.0
    assert st.J[0] == 1.0
    with pytest.raises(ValueError, match="be_bar"):
        MaterialState(np.ones((3, 3)), np.zeros(3), np.ones(3))


# ---------------------------------------------------------------------------- return mapping
def test_input_validation():
    st = MaterialState.initial(2)
    f = np.tile(np.eye(2), (2, 1, 1))
    with pytest.raises(ValueError, match="dt"):
        return_mapping(f, st, 293.0, 0.0, AISI_4340)
    bad = f.copy()
    bad[1] = [[0.0, 1.0], [1.0, 0.0]]         # det = -1
    with pytest.raises(ValueError, match="f"):
        return_mapping(bad, st, 293.0, 1e-6, AISI_4340)
    with pytest.raises(ValueError, match="f"):
        return_mapping(f[:1], st, 293.0, 1e-6, AISI_4340)
    r = return_mapping(f, st, 293.0, 1e-6, AISI_4340)
    with pytest.raises(ValueError, match="pressure"):
        spatial_tangent(r, AISI_4340, "mixed")


def test_elastic_simple_shear_is_neo_hookean():
    mat = AISI_4340.replace(A=1e9)            # never yields
    mu, g = mat.mu, 0.01
    out = drive(shear_history(g, 10), 1e-6, 293.0, mat)
    assert not out.plastic.any()
    tau = out.kirchhoff[-1]
    # J = 1 exactly, b̄ᵉ = F Fᵀ: τ = μ dev(F Fᵀ) exactly; the only error is round-off in the
    # accumulated product of 10 increments (~1e-16 relative of μγ)
    assert tau[0, 1] == pytest.approx(mu * g, rel=1e-12)
    scale = mu * g**2
    np.testing.assert_allclose(np.diag(tau) / scale, [2 / 3, -1 / 3, -1 / 3], atol=1e-10)
    assert out.J[-1] == 1.0 and out.eps_p[-1] == 0.0


def test_perfect_plasticity_simple_shear_saturates():
    mat = AISI_4340.replace(B=0.0, C=0.0)     # σ_y = A at T_room
    sy = mat.A
    out = drive(shear_history(2.0, 1000), 1e-6, 293.0, mat, rate_dependent=False)
    assert out.plastic[-500:].all()
    # J = 1: τ = s; on the yield surface ‖s‖ = √(2/3) σ_y to the Newton tolerance
    norm = np.sqrt(np.einsum("kij,kij->k", out.kirchhoff, out.kirchhoff))
    np.testing.assert_allclose(norm[out.plastic], SQ23 * sy, rtol=1e-10)
    # τ12 → σ_y/√3 up to the normal stresses, which are O(σ_y²/μ): their share of ‖s‖ is
    # O((σ_y/μ)²) ≈ 1.1e-4 relative (measured 2.7e-5)
    assert abs(out.kirchhoff[-1, 0, 1] / (sy / np.sqrt(3)) - 1) < (sy / mat.mu) ** 2
    # saturated: no drift over the last half
    assert np.ptp(out.kirchhoff[-500:, 0, 1]) < 1e-5 * sy


def test_perfect_plasticity_plane_strain_compression_saturates():
    mat = AISI_4340.replace(B=0.0, C=0.0)
    sy = mat.A
    lam = np.exp(-np.linspace(0.0, 0.5, 501)[1:])
    F = np.zeros((lam.size, 2, 2))
    F[:, 0, 0], F[:, 1, 1] = lam, 1.0 / lam
    out = drive(F, 1e-6, 293.0, mat, rate_dependent=False)
    tau = out.kirchhoff
    assert out.plastic[5:].all()
    norm = np.sqrt(np.einsum("kij,kij->k", tau, tau))
    np.testing.assert_allclose(norm[out.plastic], SQ23 * sy, rtol=1e-10)
    D = tau[-1, 0, 0] - tau[-1, 1, 1]
    # If s_zz were 0, D = −2σ_y/√3 exactly. Box 9.1's radial return in plane strain leaves a
    # small s_zz (≈ −2 MPa here, with det b̄ᵉ = 1 kept exactly); with s deviatoric and ‖s‖ = √(2/3)σ_y,
    # D² = (4/3)σ_y² − 3 s_zz² exactly, so D/(−2σ_y/√3) − 1 ≈ −(9/8)(s_zz/σ_y)² ≈ −8e-6.
    szz = tau[-1, 2, 2]
    assert abs(szz) < 5e-3 * sy
    assert D == pytest.approx(-np.sqrt(4 / 3 * sy**2 - 3 * szz**2), rel=1e-10)
    assert abs(D / (-2 * sy / np.sqrt(3)) - 1) < 1e-4


def test_consistency_rate_dependent_hardening():
    """Every plastic point lands on the rate-dependent yield surface of its new state."""
    mat = AISI_4340
    rng = np.random.default_rng(2)
    n, dt = 400, 1e-6
    st = MaterialState.initial(n)
    st.eps_p[:] = rng.uniform(0.0, 1.0, n)
    st.eps_p[:50] = 0.0                       # virgin points: infinite slope of εⁿ at ε = 0
    T = rng.uniform(293.0, 1200.0, n)
    # step sizes from well inside to far outside the elastic range (yield strain ~ σ/μ ~ 1e-2)
    amp = rng.uniform(0.0, 0.03, n)[:, None, None]
    f = np.eye(2) + amp * rng.standard_normal((n, 2, 2))
    r = return_mapping(f, st, T, dt, mat)
    p = r.plastic
    assert 0.3 * n < p.sum() < n
    s_norm = np.sqrt(np.sum(r.dev_kirchhoff**2 * np.array([1, 1, 2, 1]), axis=1))
    sig = mat.flow_stress(r.state.eps_p, r.eps_p_rate, T)
    # the Newton stops at |R| ≤ 1e-12 ‖s_tr‖; ‖s_tr‖/σ ≤ ~100 here, so 1e-10 relative is safe
    np.testing.assert_allclose(s_norm[p], SQ23 * sig[p], rtol=1e-10)
    # the return mapping inlines the law JohnsonCook.flow_stress calls: equal to a few ulp (its εⁿ
    # is a binomial series about ε_nⁿ, issue 11); this also catches a stale numba cache of
    # radial_return_kernel after an edit of flow_stress_kernel, which moves σ by far more
    np.testing.assert_allclose(r.flow_stress, sig, rtol=4 * np.finfo(float).eps, atol=0)
    # elastic points: state untouched apart from the trial b̄ᵉ, stress inside the static surface
    assert np.all(r.state.eps_p[~p] == st.eps_p[~p])
    assert np.all(s_norm[~p] <= SQ23 * mat.flow_stress(st.eps_p[~p], 0.0, T[~p]))
    # plastic heat r = η_p σ ė / J and isochoric flow: tr-free s, J from det f only
    np.testing.assert_allclose(r.heat_source, mat.eta_p * sig * r.eps_p_rate / r.J, rtol=1e-15)
    np.testing.assert_allclose(r.eps_p_rate, SQ23 * r.delta_gamma / dt, rtol=1e-15)
    np.testing.assert_allclose(r.dev_kirchhoff @ ONE4, 0.0, atol=1e-9 * s_norm.max())
    np.testing.assert_allclose(r.J, np.linalg.det(f), rtol=1e-14)
    # mixed stress: σ = s/J + p1
    pr = rng.uniform(-500, 500, n)
    np.testing.assert_allclose(mixed_cauchy(r, pr), r.dev_kirchhoff / r.J[:, None] + pr[:, None] * ONE4)


def test_rate_switch_equivalence():
    rng = np.random.default_rng(3)
    n = 100
    f = np.eye(2) + 0.02 * rng.standard_normal((n, 2, 2))
    st = MaterialState.initial(n)
    a = return_mapping(f, st, 500.0, 1e-7, AISI_4340, rate_dependent=False)
    b = return_mapping(f, st, 500.0, 1e-7, AISI_4340.rate_independent())
    c = return_mapping(f, st, 500.0, 1e-7, AISI_4340)
    np.testing.assert_allclose(a.kirchhoff, b.kirchhoff, rtol=1e-13, atol=1e-9)
    # with rate dependence the same steps (ė ~ 1e4..1e5/s) must be stronger: fewer plastic
    # points, no larger plastic strain
    assert c.plastic.sum() <= a.plastic.sum()
    assert np.all(c.state.eps_p <= a.state.eps_p + 1e-15)


def test_above_melt_uses_floor():
    mat = AISI_4340
    f = np.array([[[1.0, 0.01], [0.0, 1.0]]])
    r = return_mapping(f, MaterialState.initial(1), 2000.0, 1e-6, mat)
    assert r.plastic[0]
    s_norm = np.sqrt(np.sum(r.dev_kirchhoff**2 * np.array([1, 1, 2, 1]), axis=1))
    assert s_norm[0] == pytest.approx(SQ23 * mat.sigma_floor, rel=1e-10)


# ------------------------------------------------------------------------------------ tangent
def _prestrained(mat, n, T, rd, rng):
    """States with plastic history and finite strain (b̄ᵉ ≠ 1, J ≠ 1)."""
    st = MaterialState.initial(n)
    for _ in range(3):
        f = np.eye(2) + 0.05 * rng.standard_normal((n, 2, 2))
        st = return_mapping(f, st, T, 1e-5, mat, rate_dependent=rd).state
    return st


def _fd_tangent_error(mat, st, f, T, dt, rd, formulation, rng, eps=1e-6):
    """Max over points of |FD − (J c:sym h + hτ + τhᵀ)| / |·| (max-norm), see spatial_tangent."""
    n = len(st)
    p = rng.uniform(-1500.0, 1500.0, n) if formulation == "mixed" else None
    h = rng.standard_normal((n, 2, 2))
    r0 = return_mapping(f, st, T, dt, mat, rate_dependent=rd)

    def tau(ff):
        r = return_mapping(ff, st, T, dt, mat, rate_dependent=rd)
        np.testing.assert_array_equal(r.plastic, r0.plastic)   # FD must not cross the surface
        t = r.kirchhoff if p is None else r.dev_kirchhoff + (r.J * p)[:, None] * ONE4
        return sym2(t)

    dtau = (tau((np.eye(2) + eps * h) @ f) - tau((np.eye(2) - eps * h) @ f)) / (2 * eps)
    t0 = tau(f)
    d = 0.5 * (h + h.transpose(0, 2, 1))
    dv = np.stack([d[:, 0, 0], d[:, 1, 1], 2 * d[:, 0, 1]], axis=1)
    c = spatial_tangent(r0, mat, formulation, p)
    Jcd = np.einsum("n,nij,nj->ni", r0.J, c, dv)
    ref = sym2(np.c_[Jcd, np.zeros(n)]) + h @ t0 + t0 @ h.transpose(0, 2, 1)
    err = np.abs(dtau - ref).max(axis=(1, 2)) / np.abs(ref).max(axis=(1, 2))
    return err.max(), r0.plastic


TANGENT_CASES = {
    # name: (material, T, rate dependent, expect plastic)
    "elastic": (AISI_4340.replace(A=1e5), 293.0, True, False),
    "RI perfect": (AISI_4340.replace(B=0.0, C=0.0), 293.0, False, True),
    "RI hardening": (AISI_4340, 293.0, False, True),
    "RD hardening": (AISI_4340, 293.0, True, True),
    "RD hardening hot": (AISI_4340, 1000.0, True, True),
}


@pytest.mark.parametrize("formulation", ["irreducible", "mixed"])
@pytest.mark.parametrize("case", list(TANGENT_CASES))
def test_tangent_matches_finite_differences(case, formulation):
    mat, T, rd, plastic = TANGENT_CASES[case]
    rng = np.random.default_rng([list(TANGENT_CASES).index(case), formulation == "mixed"])
    n = 60
    st = _prestrained(mat, n, T, rd, rng)
    f = np.eye(2) + 0.04 * rng.standard_normal((n, 2, 2))   # finite strain step
    err, pl = _fd_tangent_error(mat, st, f, T, 1e-5, rd, formulation, rng)
    if plastic:
        f, st = f[pl], st.take(pl)   # keep only the plastic points: test their tangent alone
        assert pl.sum() > n // 3
        err, pl = _fd_tangent_error(mat, st, f, T, 1e-5, rd, formulation, rng)
        assert pl.all()
    else:
        assert not pl.any()
    # central differences with ε = 1e-6: truncation O(ε²) ≈ 1e-12 times the curvature, round-off
    # ≈ 1e-16 |τ|/ε; measured max ≈ 1e-8..1e-6 (the largest where εⁿ is strongly curved).
    assert err < 1e-5, f"{case}/{formulation}: FD tangent error {err:.2e}"


def test_tangent_symmetry():
    rng = np.random.default_rng(7)
    n = 50
    f = np.eye(2) + 0.04 * rng.standard_normal((n, 2, 2))
    # elastic: hyperelastic moduli are major symmetric
    mat = AISI_4340.replace(A=1e5)
    r = return_mapping(f, _prestrained(mat, n, 293.0, False, rng), 293.0, 1e-5, mat)
    c = spatial_tangent(r, mat)
    np.testing.assert_allclose(c, c.transpose(0, 2, 1), rtol=0, atol=1e-10 * np.abs(c).max())
    # rate-independent plastic: the exact (FD-verified) moduli are symmetric up to the
    # −2μ̄β4 n⊗dev(n²) term, whose size is O(‖s‖/μ̄) of the deviatoric moduli (~1 %)
    mat = AISI_4340.replace(C=0.0)
    st = _prestrained(mat, n, 293.0, False, rng)
    r = return_mapping(f, st, 293.0, 1e-5, mat, rate_dependent=False)
    assert r.plastic.sum() > 10
    c = spatial_tangent(r, mat)[r.plastic]
    skew = np.abs(c - c.transpose(0, 2, 1)).max(axis=(1, 2))
    assert np.all(skew <= 4.0 * r.norm_s_trial[r.plastic])
    assert np.all(skew <= 0.03 * mat.mu)


def test_elastic_left_cauchy_green_stays_unimodular():
    """det b̄ᵉ = 1 after every plastic step (Simo & Hughes 9.3.2): 300 steps of simple shear to
    γ = 3 with hardening and rate dependence (Box 9.1's closed form drifted to det ≈ 1.1 here)."""
    g = np.linspace(0.0, 3.0, 301)[1:]
    F = np.zeros((g.size, 2, 2))
    F[:, 0, 0] = F[:, 1, 1] = 1.0
    F[:, 0, 1] = g
    state = MaterialState.initial(1)
    F_prev = np.eye(2)
    for Fk in F:
        f = (Fk @ np.linalg.inv(F_prev))[None]
        rm = return_mapping(f, state, 293.0, 1e-6, AISI_4340)
        state, F_prev = rm.state, Fk
        b = state.be_bar[0]
        assert (b[0] * b[1] - b[2] ** 2) * b[3] == pytest.approx(1.0, abs=1e-12)
    assert state.eps_p[0] > 1.5


# ------------------------------------------------------------------- compiled kernels vs oracle
# The kernels evaluate the oracle's transcendentals with the same numpy ufuncs on the same
# arguments and its algebra in the same order: on this numpy build they agree bit for bit
# (measured: 0 difference in every field of return_mapping on 10k points). The tolerances below
# allow what another build may change: an ulp in a pow/log1p (SIMD versus scalar loop, the
# ``x**0.5 → sqrt`` fast path of ``ndarray.__pow__`` the oracle takes) and, in the return mapping,
# the Newton stop moving by one iteration.
LAW_VARIANTS = {
    "AISI 4340": AISI_4340,
    "n < 1, m < 1, high floor": AISI_4340.replace(n=0.5, m=0.8, sigma_floor=300.0),
    "n = 0, C = 0": AISI_4340.replace(n=0.0, C=0.0),
    "n > 1": AISI_4340.replace(n=1.5, m=2.0),
}


@pytest.mark.parametrize("name", list(LAW_VARIANTS))
def test_flow_stress_kernel_equals_oracle(name):
    mat = LAW_VARIANTS[name]
    rng = np.random.default_rng(list(LAW_VARIANTS).index(name))
    n = 4000
    eps = rng.uniform(0.0, 2.0, n)
    eps[:400] = np.r_[0.0, -1.0, 1e-300, 1e-14, EPS_P_TINY, 2e-12, rng.uniform(0.0, 1e-9, 394)]
    rate = rng.uniform(0.0, 1e6, n)
    rate[::7] = 0.0
    rate[1::11] = -5.0                                        # treated as 0
    T = rng.uniform(mat.T_room, mat.T_melt, n)
    T[::5] = mat.T_melt - rng.uniform(0.0, 20.0, T[::5].size)  # near melt: the floor is active
    T[1::13] = mat.T_room                                      # θ* = 0 exactly
    T[2::13] = 200.0                                           # below room: θ* clamped to 0
    T[3::13] = mat.T_melt                                      # θ* = 1 exactly
    T[4::13] = 2500.0                                          # above melt: θ* clamped to 1
    got = mat.flow_stress_derivatives(eps, rate, T)
    ref = oracle.flow_stress_derivatives(mat, eps, rate, T)
    assert 0.05 < np.mean(got[0] == mat.sigma_floor) < 0.6   # floor active and inactive
    for g, r in zip(got, ref):
        # three products of ≤ 1-ulp factors: ≤ ~5 ulp ≈ 1e-15; asked 1e-14, elementwise
        np.testing.assert_allclose(g, r, rtol=1e-14, atol=0.0)
    np.testing.assert_allclose(mat.homologous_temperature(T), oracle.homologous_temperature(mat, T),
                               rtol=1e-15, atol=0.0)
    assert np.all(np.isfinite(got[1]))                        # the slope at ε = 0 stays finite


def _return_mapping_pair(mat, rate_dependent, dt, n=3000, seed=0):
    f, state, T = oracle.random_points(n, seed)
    got = return_mapping(f, state, T, dt, mat, rate_dependent=rate_dependent)
    ref = oracle.return_mapping(f, state, T, dt, mat, rate_dependent=rate_dependent)
    return got, ref


@pytest.mark.parametrize("name", ["AISI 4340", "n < 1, m < 1, high floor"])
@pytest.mark.parametrize("rate_dependent, dt", [(True, 1e-9), (True, 1e-6), (False, 1e-6)])
def test_return_mapping_kernel_equals_oracle(name, rate_dependent, dt):
    mat = LAW_VARIANTS[name]
    got, ref = _return_mapping_pair(mat, rate_dependent, dt, seed=int(dt * 1e9))
    np.testing.assert_array_equal(got.plastic, ref.plastic)
    assert 0.2 < ref.plastic.mean() < 0.95
    assert np.any(got.plastic & (got.flow_stress == mat.sigma_floor))   # floor-active plastic points
    # The Newton stops at |R| ≤ 1e-12 ‖s_tr‖: one iteration more or less moves Δγ by
    # ≈ 1e-12 ‖s_tr‖/|R'| and the stresses by ~1e-12 of the largest entry; 1e-11 leaves ten.
    for field in ("kirchhoff", "dev_kirchhoff", "cauchy", "normal", "mu_bar", "norm_s_trial",
                  "delta_gamma", "eps_p_rate", "heat_source", "plastic_power", "flow_stress"):
        oracle.close(getattr(got, field), getattr(ref, field), 1e-11)
    for field in ("be_bar", "eps_p", "J"):
        oracle.close(getattr(got.state, field), getattr(ref.state, field), 1e-11)
    # slopes (elastic points: the static curve, up to 1e11 at ε = 0 with n < 1): elementwise
    np.testing.assert_allclose(got.dsigma_deps, ref.dsigma_deps, rtol=1e-11, atol=0.0)
    np.testing.assert_allclose(got.dsigma_drate, ref.dsigma_drate, rtol=1e-11, atol=0.0)
    assert got.dt == ref.dt == dt
    if not rate_dependent:
        assert not np.any(got.dsigma_drate)


@pytest.mark.parametrize("rate_dependent", [True, False])
@pytest.mark.parametrize("formulation", ["irreducible", "mixed"])
def test_tangent_kernel_equals_oracle(formulation, rate_dependent):
    mat = AISI_4340
    got, _ = _return_mapping_pair(mat, rate_dependent, 1e-7, n=2000, seed=4)
    assert 0.2 < got.plastic.mean() < 0.95
    p = np.random.default_rng(8).uniform(-1500.0, 1500.0, len(got.J)) if formulation == "mixed" else None
    c = spatial_tangent(got, mat, formulation, p)
    c_ref = oracle.spatial_tangent(got, mat, formulation, p)
    # each entry sums ≤ 6 terms bounded by the point's largest modulus, in another order than the
    # oracle's einsum: ≤ ~10 ulp of it (measured ≤ 6e-16); asked 1e-14 per point
    scale = np.abs(c_ref).max(axis=(1, 2))
    assert np.all(np.abs(c - c_ref).max(axis=(1, 2)) <= 1e-14 * scale)


def test_return_mapping_kernel_equals_oracle_on_10k_plastic_points():
    """The measurement asked by issue 10: max relative difference over every field, 10k points
    that all yield (a cutting-like step: ε̄ᵖ up to 1.5, T up to 1000 K, Δt = 1e-7 s)."""
    rng = np.random.default_rng(10)
    n = 10_000
    state = MaterialState.initial(n)
    state.eps_p[:] = rng.uniform(0.0, 1.5, n)
    T = rng.uniform(293.0, 1000.0, n)
    h = rng.standard_normal((n, 2, 2))
    h[:, 1, 1] = -h[:, 0, 0]                                   # symmetric, traceless: shearing
    h[:, 1, 0] = h[:, 0, 1]
    h /= np.linalg.norm(h, axis=(1, 2))[:, None, None]
    f = np.eye(2) + rng.uniform(0.01, 0.03, n)[:, None, None] * h   # 1.4-4x the yield strain
    got = return_mapping(f, state, T, 1e-7, AISI_4340)
    ref = oracle.return_mapping(f, state, T, 1e-7, AISI_4340)
    assert got.plastic.all()
    for field in ("kirchhoff", "cauchy", "delta_gamma", "heat_source", "dsigma_deps", "dsigma_drate"):
        oracle.close(getattr(got, field), getattr(ref, field), 1e-11)
    oracle.close(got.state.be_bar, ref.state.be_bar, 1e-11)



def test_det_scale_series_equals_power():
    """Issue 11: det(f)^(−2/3) by its binomial series near 1 (and pow elsewhere) equals numpy's
    pow to 2 ulp, on both sides of the series radius."""
    import numba
    from pfem_skfem.material.radial_return_kernel import DET_SERIES_RADIUS, det_scale

    scale = numba.njit(lambda d: np.array([det_scale(v) for v in d]))
    r = DET_SERIES_RADIUS
    d = 1.0 + np.concatenate([np.linspace(-r, r, 2001)[1:-1], [-2 * r, 2 * r, -0.3, 0.5, 3.0]])
    got, ref = scale(d), np.power(d, -2.0 / 3.0)
    assert np.max(np.abs(got - ref) / ref) <= 2 * np.finfo(float).eps


def test_rate_guess_changes_iterations_not_the_root():
    """Issue 11: the Δγ Newton started from the previous step's plastic rate reaches the root of
    the perfectly-plastic start to the tolerance, in fewer sweeps (a steady, rate-dependent flow)."""
    rng = np.random.default_rng(3)
    n, dt = 400, 4e-10
    mat = AISI_4340
    st = MaterialState.initial(n)
    st = MaterialState(st.be_bar, rng.uniform(0.0, 2.0, n), st.J)
    T = rng.uniform(293.0, 1200.0, n)
    g = rng.uniform(1e-6, 4e-5, n)                     # shear increments of a fast cut's step
    f = np.tile(np.eye(2), (n, 1, 1))
    f[:, 0, 1] = g
    # a large shear brings every point onto its yield surface, the first small step gives the
    # previous rates; then the same increment again from the updated state
    big = np.tile(np.eye(2), (n, 1, 1))
    big[:, 0, 1] = 0.02
    pre = return_mapping(big, st, T, dt, mat)
    first = return_mapping(f, pre.state, T, dt, mat)
    nxt = first.state
    a = return_mapping(f, nxt, T, dt, mat)
    b = return_mapping(f, nxt, T, dt, mat, rate_guess=first.eps_p_rate)
    assert a.plastic.sum() > 0.5 * n
    np.testing.assert_allclose(b.delta_gamma[a.plastic], a.delta_gamma[a.plastic], rtol=1e-9)
    np.testing.assert_allclose(b.kirchhoff, a.kirchhoff, rtol=0, atol=1e-9 * np.abs(a.kirchhoff).max())
    assert b.sweeps < a.sweeps
    with pytest.raises(ValueError, match="rate_guess"):
        return_mapping(f, nxt, T, dt, mat, rate_guess=np.zeros(3))


def test_hardening_powers_equal_numpy_pow():
    """Issue 11: εⁿ as ε_nⁿ times the binomial series of the increment, and εⁿ⁻¹ = εⁿ/ε, equal
    numpy's pow to 4 ulp: small increments (series), large ones, virgin points, ε below tiny."""
    from pfem_skfem.material import material_parameters
    from pfem_skfem.material import radial_return_kernel as rr
    from pfem_skfem.material.flow_stress_kernel import P_TINY

    prm = material_parameters(AISI_4340)
    n_exp = AISI_4340.n
    rng = np.random.default_rng(5)
    base = np.concatenate([rng.uniform(1e-3, 3.0, 300), np.zeros(50), [1e-14] * 5])
    rel = np.concatenate([10.0 ** rng.uniform(-12, -3.5, 200), 10.0 ** rng.uniform(-2.9, 0, 100),
                          np.zeros(55)])
    eps = np.where(base > 0, base * (1 + rel), 10.0 ** rng.uniform(-16, -1, base.size))
    m = eps.size
    act = np.arange(m, dtype=np.int64)
    W = np.zeros((rr.N_ROWS, m))
    W[rr.ARGP] = eps
    W[rr.ARGD] = np.maximum(eps, prm[P_TINY])
    hpow = np.power(base, n_exp)
    rr.hardening_powers(m, act, W, base, hpow, prm)
    ulp4 = 4 * np.finfo(float).eps
    np.testing.assert_allclose(W[rr.P], np.power(eps, n_exp), rtol=ulp4, atol=0)
    np.testing.assert_allclose(W[rr.D], np.power(W[rr.ARGD], n_exp - 1.0), rtol=ulp4, atol=0)


def test_anchored_power_equals_numpy_pow_without_drift():
    """Issue 11: θ*ᵐ and max(ēᵖ_n, 0)ⁿ of the workspace, updated where the argument changed as the
    binomial series about the last pow call, equal numpy's pow to 4 ulp after 3,000 small steps
    (no drift: each value is one series away from a pow), across re-anchoring jumps, at zero, and
    for an exponent beyond the series' range (pow)."""
    from pfem_skfem.material.workspace import _anchored_power

    rng = np.random.default_rng(11)
    n = 64
    ulp4 = 4 * np.finfo(float).eps
    for exponent in (AISI_4340.m, AISI_4340.n, 7.5):
        x = rng.uniform(0.05, 0.9, n)
        x[:4] = 0.0                                   # θ* = 0 (room temperature): never an anchor
        seen, anchor, out = np.full(n, np.nan), np.zeros((2, n)), np.empty(n)
        series_used = 0
        for k in range(3000):
            step = rng.normal(0.0, 2e-6, n) * x          # ~1e-6 relative, as an explicit step
            if k % 500 == 250:
                step[4:8] = 0.01 * x[4:8]               # a jump past the radius: re-anchored
            step[8:12] = 0.0                             # unchanged points are skipped
            x_new = np.clip(x + step, 0.0, 0.999)
            changed = (x_new != x) & (x_new > 0)
            x = x_new
            before = anchor[0].copy()
            _anchored_power(x, seen, anchor, exponent, out)
            series_used += np.count_nonzero((anchor[0] == before) & changed)
            np.testing.assert_allclose(out, np.power(x, exponent), rtol=ulp4, atol=0)
        if exponent <= 6.0:
            assert series_used > 0.9 * 3000 * (n - 8)      # the series path, not pow, was taken
        else:
            assert series_used == 0


def test_anchored_log_equals_numpy_log_without_drift():
    """Issue 11: ln J of the workspace as the log1p series about the last log call equals numpy's
    log to 2 ulp of |ln J| + 2⁻⁵² (J = 1 + δ itself carries 1 ulp of 1), over 3,000 steps of
    ~1e-6 relative, across re-anchoring jumps and J < 1, J > 1."""
    from pfem_skfem.material.workspace import _anchored_log

    rng = np.random.default_rng(12)
    n = 64
    J = np.concatenate([rng.uniform(0.7, 1.4, n - 8), 1.0 + 1e-9 * rng.standard_normal(8)])
    anchor, out = np.zeros((2, n)), np.empty(n)
    series = 0
    eps = np.finfo(float).eps
    for k in range(3000):
        step = rng.normal(0.0, 1e-6, n) * J
        if k % 400 == 200:
            step[:6] = 0.05 * J[:6]
        J = J + step
        before = anchor[0].copy()
        _anchored_log(J, anchor, out)
        series += np.count_nonzero(anchor[0] == before)
        ref = np.log(J)
        assert np.all(np.abs(out - ref) <= 2 * eps * np.abs(ref) + eps)
    assert series > 0.9 * 3000 * n
