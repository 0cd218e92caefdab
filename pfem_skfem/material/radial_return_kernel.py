"""The finite-strain J2 radial return, written once as compiled passes (Simo & Hughes Box 9.1).

docs/physics.md §4 steps 1–7 with the Johnson–Cook law of :func:`.flow_stress_kernel.jc_flow_stress`.
The passes run in the order :class:`.workspace.ReturnMappingWorkspace` calls them; between them
numpy evaluates the transcendentals over the (compacted) active points (why: see
:mod:`.flow_stress_kernel`).

1. :func:`trial_inputs_from_f`: det f, J_{n+1} = det f J_n, clamped θ*, max(ēᵖ_n, 0).
2. :func:`trial`: f̄ = det(f)^(−1/3) f, b̄ᵉ_tr = f̄ b̄ᵉ_n f̄ᵀ, s_tr = μ dev b̄ᵉ_tr, μ̄ = μ tr(b̄ᵉ_tr)/3,
   the static trial check ‖s_tr‖ > √(2/3) σ_JC(ēᵖ_n, 0, θ); elastic points are finished.
3. :func:`newton_start` and :func:`newton_sweep`: the safeguarded Newton on the consistency
   condition R(Δγ) = ‖s_tr‖ − 2μ̄Δγ − √(2/3) σ_JC(ēᵖ_n + √(2/3)Δγ, √(2/3)Δγ/Δt, θ) = 0,
   R'(Δγ) = −2μ̄ − (2/3)(∂σ/∂ε + ∂σ/∂ė / Δt). R is strictly decreasing, R(0) > 0 at plastic points
   and R(‖s_tr‖/2μ̄) < 0, so the root is bracketed by [0, ‖s_tr‖/2μ̄]. Start from the
   perfectly-plastic estimate min(R(0)/2μ̄, hi) (an upper bound of the root, away from the
   infinite slope of εⁿ at ε = 0). A Newton step that leaves the current bracket is replaced by
   the Newton step from lo (R is usually convex, so that step lands in (lo, root]: this rescues
   the steep rate term at small Δt), and if that too leaves the bracket, by bisection. An
   iteration that did not halve |R| is followed by a bisection step (geometric when the bracket
   spans more than a factor 4): at a virgin point that barely yields the root lies where the
   slope of εⁿ is nearly infinite and Newton alone only creeps towards it. Converged when
   |R| ≤ tol ‖s_tr‖ or the bracket has collapsed to round-off. One sweep is one Newton iteration
   of every active point; converged points leave the active set.
4. :func:`finish`: s = s_tr − 2μ̄Δγ n, ēᵖ_{n+1} = ēᵖ_n + √(2/3)Δγ, unimodular b̄ᵉ_{n+1}
   (:func:`unimodular_shift`), ė^p = √(2/3)Δγ/Δt, plastic power σ_JC ė^p / J and heat
   η_p σ_JC ė^p / J, and the Cauchy stress τ/J (τ = s + κ ln J 1), s/J + p̄ 1, or the F_vol shares.
5. :func:`report` (only for :func:`pfem_skfem.material.return_mapping`): the normal n, τ and the
   slopes of the static curve at the elastic points.

Units: MPa, K, s. Symmetric tensors ``(n, 4)`` [xx, yy, xy, zz]; gradients ``(n, 2, 2)``.
"""

from __future__ import annotations

import numba
import numpy as np

from .flow_stress_kernel import (P_ETA, P_KAPPA, P_MU, P_N, P_TINY, homologous, jc_arguments, jc_flow_stress,
                                 plastic_heat, plastic_power,
                                 jc_thermal_factor)

SQRT23 = np.sqrt(2.0 / 3.0)

#: what :func:`finish` writes as Cauchy stress: τ/J, s/J + p̄ 1, or nothing (the explicit step
#: forms s/J + p̄ 1 after the pressure solve and wants the F_vol shares dV₀ ln J / (3J) instead)
SIGMA_IRREDUCIBLE, SIGMA_MIXED, SIGMA_NONE = 0, 1, 2

# rows of the Newton work array W (compacted over the active points)
X, LO, HI, RLO, DRLO, ARGP, ARGD, ARGL, P, D, L, RPREV = range(12)
N_ROWS = 12


# ------------------------------------------------------------------------ scalar pieces
@numba.njit(inline="always")
def unimodular_shift(a0, a1, a2, a3, I):
    """I such that det(a + I·1) = 1 (Simo & Hughes Sect. 9.3.2), a = s/μ, from the start Ī.

    Box 9.1's closed form b̄ᵉ = s/μ + Ī·1 (Ī = tr b̄ᵉ_tr / 3) is not unimodular: the determinant
    drifts with every plastic step (to det b̄ᵉ ≈ 2 after a plastic strain of 3 in a cutting run),
    inflating tr b̄ᵉ and hence μ̄ and the stored energy. The spherical part is instead the root of
    the plane-strain cubic [(a_xx+I)(a_yy+I) − a_xy²](a_zz+I) = 1, found by four Newton steps from
    Ī (quadratic convergence from a start within ~1e-2 reaches round-off). s is unchanged."""
    for _ in range(4):
        p = a0 + I
        q = a1 + I
        r = a3 + I
        m = p * q - a2 * a2
        I = I - (m * r - 1.0) / ((p + q) * r + m)
    return I


@numba.njit(inline="always")
def kirchhoff(s0, s1, s2, s3, kappa_logJ):
    """τ = s + κ ln J 1 (from U = κ/2 ln²J), [xx, yy, xy, zz]."""
    return s0 + kappa_logJ, s1 + kappa_logJ, s2, s3 + kappa_logJ


@numba.njit(inline="always")
def _plastic_rate(x, dt, rate_dependent):
    """The rate the flow stress sees at Δγ = x: √(2/3)x/Δt, or 0 rate independent."""
    return SQRT23 * x / dt if rate_dependent else 0.0


#: |det f − 1| below which det(f)^(−2/3) is summed as its binomial series: an explicit
#: step changes det f by ~1e-4, and libm's pow costs 20–70 ns a call where numpy has no SIMD pow
DET_SERIES_RADIUS = 2.0 ** -10


@numba.njit(inline="always")
def det_scale(d):
    """det(f)^(−2/3), the volumetric scaling of b̄ᵉ_tr = det(f)^(−2/3) f b̄ᵉ_n fᵀ.

    For |x| = |d − 1| < 2⁻¹⁰ the binomial series Σ_k C(−2/3, k) xᵏ to k = 6 (Horner; the first
    omitted term is below 4e-22 relative), else ``d ** (−2/3)``; both agree
    with ``numpy.power`` to an ulp (tests/test_material.py)."""
    x = d - 1.0
    if abs(x) < DET_SERIES_RADIUS:
        # C(a, k) = C(a, k−1) (a − k + 1)/k with a = −2/3
        return 1.0 + x * (-2.0 / 3.0 + x * (5.0 / 9.0 + x * (-40.0 / 81.0 + x * (110.0 / 243.0
               + x * (-308.0 / 729.0 + x * (2618.0 / 6561.0))))))
    return d ** (-2.0 / 3.0)


#: the largest exponent :func:`binomial_series` is used for (a larger one takes pow)
SERIES_MAX_EXPONENT = 6.0


@numba.njit(inline="always")
def binomial_series(x, a):
    """(1 + x)ᵃ for |x| < 2⁻¹⁰ and −1 ≤ a ≤ 6 (the Johnson–Cook exponents n, m): Σ_{k≤5} C(a, k) xᵏ
    (|C(a, 6)| ≤ 1 there, so the first omitted term is below 2⁻⁶⁰ ≈ 9e-19 relative, far under an
    ulp)."""
    c1 = a
    c2 = c1 * (a - 1.0) / 2.0
    c3 = c2 * (a - 2.0) / 3.0
    c4 = c3 * (a - 3.0) / 4.0
    c5 = c4 * (a - 4.0) / 5.0
    return 1.0 + x * (c1 + x * (c2 + x * (c3 + x * (c4 + x * c5))))


# ------------------------------------------------------------------------------ passes
@numba.njit(cache=True)
def trial_inputs_from_f(f, eps_n, J_n, T, prm, det, J_out, theta, eps0):
    """Stage A for a given f (n, 2, 2): det f, J_{n+1} = det f J_n, clamped θ*, max(ēᵖ_n, 0).
    Returns the number of points with det f ≤ 0 or a bad temperature (the caller raises)."""
    bad = 0
    for k in range(f.shape[0]):
        d = f[k, 0, 0] * f[k, 1, 1] - f[k, 0, 1] * f[k, 1, 0]
        det[k] = d
        J_out[k] = J_n[k] * d
        theta[k] = homologous(T[k], prm)
        eps0[k] = jc_arguments(eps_n[k], 0.0, prm)[0]
        if not (d > 0.0 and T[k] > 0.0 and T[k] < np.inf):
            bad += 1
    return bad


@numba.njit(cache=True, error_model="numpy")
def trial(f4, be_n, eps_n, det, theta, thpow, hpow, prm, btr, s_trial, norm_tr, mu_bar, therm,
          slope_arg, flow_stress, be_out, eps_out, rate_out, heat_out, plastic, act, W):
    """Trial state and static check at every point; elastic points are finished, plastic ones
    listed in ``act`` (R(0) in W[RLO], the bracket in W[HI], max(ēᵖ_n, tiny) in W[ARGD]).
    ``det`` = det f (scaled by :func:`det_scale`), ``thpow`` = θ*ᵐ, ``hpow`` = max(ēᵖ_n, 0)ⁿ.
    Returns the number of plastic points."""
    mu = prm[P_MU]
    m = 0
    for k in range(f4.shape[0]):
        f11, f12, f21, f22 = f4[k, 0], f4[k, 1], f4[k, 2], f4[k, 3]
        bxx, byy, bxy, bzz = be_n[k, 0], be_n[k, 1], be_n[k, 2], be_n[k, 3]
        sc = det_scale(det[k])
        b0 = (f11 * (f11 * bxx + f12 * bxy) + f12 * (f11 * bxy + f12 * byy)) * sc
        b1 = (f21 * (f21 * bxx + f22 * bxy) + f22 * (f21 * bxy + f22 * byy)) * sc
        b2 = (f11 * (f21 * bxx + f22 * bxy) + f12 * (f21 * bxy + f22 * byy)) * sc
        b3 = bzz * sc
        btr[k, 0], btr[k, 1], btr[k, 2], btr[k, 3] = b0, b1, b2, b3
        I_bar = (b0 + b1 + b3) / 3.0
        mb = mu * I_bar
        s0 = mu * (b0 - I_bar)
        s1 = mu * (b1 - I_bar)
        s2 = mu * b2
        s3 = mu * (b3 - I_bar)
        s_trial[k, 0], s_trial[k, 1], s_trial[k, 2], s_trial[k, 3] = s0, s1, s2, s3
        nt = np.sqrt(s0 * s0 + s1 * s1 + 2.0 * (s2 * s2) + s3 * s3)
        norm_tr[k] = nt
        mu_bar[k] = mb
        th = jc_thermal_factor(thpow[k], 0.0, theta[k], prm)[0]   # its T-slope is not needed
        therm[k] = th
        slope = jc_arguments(eps_n[k], 0.0, prm)[1]
        slope_arg[k] = slope
        sig0 = jc_flow_stress(hpow[k], 1.0, 0.0, 0.0, th, 0.0, prm)[0]       # static: ė = 0
        flow_stress[k] = sig0
        if nt > SQRT23 * sig0:
            plastic[k] = True
            act[m] = k
            W[RLO, m] = nt - SQRT23 * sig0
            W[HI, m] = nt / (2.0 * mb)
            W[ARGD, m] = slope
            m += 1
        else:
            plastic[k] = False
            be_out[k, 0], be_out[k, 1], be_out[k, 2], be_out[k, 3] = b0, b1, b2, b3
            eps_out[k] = eps_n[k]
            rate_out[k] = 0.0
            heat_out[k] = 0.0
    return m


@numba.njit(cache=True, error_model="numpy")
def _arguments(m, act, W, eps_n, dt, rate_dependent, prm):
    """Arguments of the transcendentals at the current iterates W[X]."""
    for j in range(m):
        x = W[X, j]
        W[ARGP, j], W[ARGD, j], _, W[ARGL, j] = jc_arguments(
            eps_n[act[j]] + SQRT23 * x, _plastic_rate(x, dt, rate_dependent), prm)


@numba.njit(cache=True, error_model="numpy")
def hardening_powers(m, act, W, eps0, hpow, prm):
    """W[P] = εⁿ and W[D] = max(ε, tiny)ⁿ⁻¹ at the current iterates (ε = W[ARGP]).

    A step adds little plastic strain to a point that has some (ε = ε_n (1 + x), x ~ 1e-5 in a
    cut), so εⁿ = ε_nⁿ (1 + x)ⁿ with ε_nⁿ = ``hpow`` (computed once per step) and the
    :func:`binomial_series` when x < 2⁻¹⁰, and εⁿ⁻¹ = εⁿ/ε: no pow where libm's costs 20–70 ns.
    Elsewhere (a virgin point, a large increment, ε below tiny) ``ε ** n`` as before;
    both agree with numpy's pow to a few ulp (tests/test_material.py)."""
    n = prm[P_N]
    tiny = prm[P_TINY]
    for j in range(m):
        k = act[j]
        eps = W[ARGP, j]
        base = eps0[k]
        if base > 0.0 and eps >= base and eps - base < DET_SERIES_RADIUS * base and n <= SERIES_MAX_EXPONENT:
            pw = hpow[k] * binomial_series((eps - base) / base, n)
        else:
            pw = eps ** n
        W[P, j] = pw
        if eps >= tiny and eps > 0.0 and pw > 0.0:
            W[D, j] = pw / eps
        else:
            W[D, j] = W[ARGD, j] ** (n - 1.0)


@numba.njit(cache=True, error_model="numpy")
def newton_start(m, act, W, hpow, mu_bar, therm, eps_n, dt, rate_dependent, prm, rate_guess):
    """R'(0) from W[D] = max(ēᵖ_n, tiny)ⁿ⁻¹, the start x, first arguments.

    The start is x = √(3/2) ė_guess Δt where ``rate_guess`` (n,) gives a positive plastic rate at
    the point (the previous step's ė^p: the plastic flow of a steady cut changes little from step
    to step, so Newton starts next to the root), clipped to the bracket (0, hi]; elsewhere, or
    with an empty ``rate_guess``, the perfectly-plastic estimate min(R(0)/2μ̄, hi). The bracket
    and the safeguards of :func:`newton_sweep` are the same for either start, so is the root."""
    guessed = rate_guess.shape[0] > 0
    for j in range(m):
        k = act[j]
        _, d_eps, d_rate, _ = jc_flow_stress(hpow[k], W[D, j], 0.0, 0.0, therm[k], 0.0, prm)
        if not rate_dependent:
            d_rate = 0.0
        W[LO, j] = 0.0
        W[RPREV, j] = np.inf
        W[DRLO, j] = -2.0 * mu_bar[k] - (2.0 / 3.0) * (d_eps + d_rate / dt)
        x = W[RLO, j] / (2.0 * mu_bar[k])
        if guessed:
            g = rate_guess[k] * dt / SQRT23
            if g > 0.0:
                x = g
        W[X, j] = min(x, W[HI, j])
    _arguments(m, act, W, eps_n, dt, rate_dependent, prm)


@numba.njit(cache=True, error_model="numpy")
def newton_sweep(m, act, W, norm_tr, mu_bar, therm, eps_n, dt, rate_dependent, tol, prm, dg_out,
                 sig_out, d_eps_out, d_rate_out):
    """One safeguarded Newton iteration of every active point, from W[P] = εⁿ,
    W[D] = max(ε, tiny)ⁿ⁻¹, W[L] = log1p(ė/ė₀). Converged points leave the active set (Δγ, σ_JC
    and its slopes written to the outputs); returns the number still active, whose next arguments
    are written."""
    w = 0
    for j in range(m):
        k = act[j]
        x = W[X, j]
        nt, mb = norm_tr[k], mu_bar[k]
        sig, d_eps, d_rate, _ = jc_flow_stress(W[P, j], W[D, j], W[L, j],
                                               _plastic_rate(x, dt, rate_dependent), therm[k], 0.0,
                                               prm)
        if not rate_dependent:
            d_rate = 0.0
        R = nt - 2.0 * mb * x - SQRT23 * sig
        dR = -2.0 * mb - (2.0 / 3.0) * (d_eps + d_rate / dt)
        lo, hi = W[LO, j], W[HI, j]
        if abs(R) <= tol * nt or hi - lo <= 4e-16 * hi:
            dg_out[k] = x
            sig_out[k] = sig
            d_eps_out[k] = d_eps
            d_rate_out[k] = d_rate
            continue
        R_lo, dR_lo = W[RLO, j], W[DRLO, j]
        slow = abs(R) > 0.5 * W[RPREV, j]
        if R > 0.0:
            lo, R_lo, dR_lo = x, R, dR
        if R < 0.0:
            hi = x
        step = x - R / dR
        if not (step > lo and step < hi):               # also catches NaN
            step = lo - R_lo / dR_lo
            if not (step > lo and step < hi):
                slow = True
        if slow:
            step = np.sqrt(lo * hi) if (lo > 0.0 and hi > 4.0 * lo) else 0.5 * (lo + hi)
        act[w] = k
        W[X, w], W[LO, w], W[HI, w], W[RLO, w], W[DRLO, w] = step, lo, hi, R_lo, dR_lo
        W[RPREV, w] = abs(R)
        w += 1
    _arguments(w, act, W, eps_n, dt, rate_dependent, prm)
    return w


@numba.njit(cache=True, error_model="numpy")
def finish(plastic, btr, s_trial, norm_tr, mu_bar, eps_n, J, logJ, dg, sig_jc, dt, prm, sigma_mode,
           p_bar, dV0, be_out, eps_out, s_out, sigma_out, rate_out, heat_out, vol_share, power_out):
    """Radial return, b̄ᵉ, ēᵖ, rate, plastic power σ_JC ė^p / J and heat η_p times it at plastic
    points; then s and the Cauchy stress (or the F_vol shares) at every point."""
    mu = prm[P_MU]
    kappa = prm[P_KAPPA]
    for k in range(plastic.shape[0]):
        Jk = J[k]
        s0, s1, s2, s3 = s_trial[k, 0], s_trial[k, 1], s_trial[k, 2], s_trial[k, 3]
        if plastic[k]:
            d = dg[k]
            nt = norm_tr[k]
            ret = 2.0 * mu_bar[k] * d
            s0 = s0 - ret * (s0 / nt)
            s1 = s1 - ret * (s1 / nt)
            s2 = s2 - ret * (s2 / nt)
            s3 = s3 - ret * (s3 / nt)
            a0, a1, a2, a3 = s0 / mu, s1 / mu, s2 / mu, s3 / mu
            I = unimodular_shift(a0, a1, a2, a3, (btr[k, 0] + btr[k, 1] + btr[k, 3]) / 3.0)
            be_out[k, 0], be_out[k, 1], be_out[k, 2], be_out[k, 3] = a0 + I, a1 + I, a2, a3 + I
            eps_out[k] = eps_n[k] + SQRT23 * d
            rate = SQRT23 * d / dt
            rate_out[k] = rate
            heat_out[k] = plastic_heat(prm[P_ETA], sig_jc[k], rate, Jk)
            power_out[k] = plastic_power(sig_jc[k], rate, Jk)
        else:
            power_out[k] = 0.0
        s_out[k, 0], s_out[k, 1], s_out[k, 2], s_out[k, 3] = s0, s1, s2, s3
        if sigma_mode == SIGMA_IRREDUCIBLE:
            t0, t1, t2, t3 = kirchhoff(s0, s1, s2, s3, kappa * logJ[k])
            sigma_out[k, 0], sigma_out[k, 1] = t0 / Jk, t1 / Jk
            sigma_out[k, 2], sigma_out[k, 3] = t2 / Jk, t3 / Jk
        elif sigma_mode == SIGMA_MIXED:
            pk = p_bar[k]
            sigma_out[k, 0] = s0 / Jk + pk
            sigma_out[k, 1] = s1 / Jk + pk
            sigma_out[k, 2] = s2 / Jk
            sigma_out[k, 3] = s3 / Jk + pk
        else:
            # share of F_vol = ∫ N (ln J / J) dV₀ per vertex (pressure.volumetric_load)
            vol_share[k] = dV0[k] * (logJ[k] / Jk) / 3.0


@numba.njit(cache=True, error_model="numpy")
def report(plastic, s_trial, norm_tr, s, logJ, hpow, slope_pow, therm, rate_dependent, prm,
           normal_out, tau_out, d_eps_out, d_rate_out):
    """n = s_tr/‖s_tr‖ (0 where s_tr = 0) and τ at every point; at elastic points the slopes of
    the static curve σ_JC(ēᵖ_n, 0, θ) (``slope_pow`` = max(ēᵖ_n, tiny)ⁿ⁻¹; the rate slope 0 when
    rate independent)."""
    kappa = prm[P_KAPPA]
    for k in range(plastic.shape[0]):
        nt = norm_tr[k]
        for i in range(4):
            normal_out[k, i] = s_trial[k, i] / nt if nt > 0.0 else 0.0
        tau_out[k, 0], tau_out[k, 1], tau_out[k, 2], tau_out[k, 3] = kirchhoff(
            s[k, 0], s[k, 1], s[k, 2], s[k, 3], kappa * logJ[k])
        if not plastic[k]:
            _, d_eps, d_rate, _ = jc_flow_stress(hpow[k], slope_pow[k], 0.0, 0.0, therm[k], 0.0, prm)
            d_eps_out[k] = d_eps
            d_rate_out[k] = d_rate if rate_dependent else 0.0
