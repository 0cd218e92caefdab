"""The Johnson–Cook flow stress, written once as compiled scalar law (paper Eqs. 77, 78, 80).

:func:`jc_flow_stress` is *the* implementation of σ_JC and its partial derivatives: every caller —
:meth:`pfem_skfem.material.JohnsonCook.flow_stress_derivatives` (through
:func:`flow_stress_derivatives` below) and each pass of the radial return
(:mod:`.radial_return_kernel`) — inlines it (``inline="always"``).

Why the transcendentals are *arguments*: numba calls libm ``pow``/``log1p`` one point at a time
(≈12 ns each, latency-bound), numpy evaluates them over a whole array with SIMD (≈1–2.4 ns per
point). So a caller computes the arguments in a compiled pass, evaluates ``εⁿ``, ``max(ε, tiny)ⁿ⁻¹``,
``log1p(ė/ė₀)``, ``θ*ᵐ`` and ``θ*ᵐ⁻¹`` as numpy ufunc calls over (compacted) arrays, and hands them
to the law; the algebra — hardening, rate and thermal factors, the floor, the slopes — lives here
only.

Caching caveat (numba issue #1833): a ``cache=True`` kernel in another module that inlines these
functions keeps its cached machine code when only this file changes, so after editing the law
delete ``pfem_skfem/material/__pycache__``. tests/test_material.py notices a stale cache: the
return mapping's σ_JC must equal :meth:`~pfem_skfem.material.JohnsonCook.flow_stress` to the bit.

Units: MPa, K, s.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["EPS_P_TINY", "material_parameters", "jc_arguments", "jc_flow_stress", "jc_thermal_factor",
           "homologous", "flow_stress_derivatives", "homologous_temperature", "plastic_heat", "plastic_power"]

#: Smallest equivalent plastic strain at which the hardening slope ``n B ε^(n-1)`` is evaluated.
#: For ``n < 1`` the slope is infinite at ``ε = 0``; evaluating it at ``max(ε, EPS_P_TINY)`` keeps
#: the Newton derivative of the return mapping finite (it is only used as a derivative: the
#: flow stress itself is always evaluated at the true ``ε``).
EPS_P_TINY = 1e-12

# layout of the packed parameter vector (material_parameters)
P_A, P_B, P_N, P_C, P_E0, P_TM, P_TR, P_M, P_ETA, P_FLOOR, P_MU, P_KAPPA, P_TINY = range(13)


def material_parameters(material) -> np.ndarray:
    """Pack the constants of a :class:`~pfem_skfem.material.JohnsonCook` into one float64 vector
    (the layout ``P_A … P_TINY`` of this module) for the compiled kernels."""
    m = material
    return np.array([m.A, m.B, m.n, m.C, m.eps_rate0, m.T_melt, m.T_room, m.m, m.eta_p,
                     m.sigma_floor, m.mu, m.kappa, EPS_P_TINY], dtype=np.float64)


# ----------------------------------------------------------------------------- the scalar law
@numba.njit(inline="always")
def jc_arguments(eps_p, eps_rate, prm):
    """ε = max(ēᵖ, 0), the slope argument max(ε, EPS_P_TINY), ė = max(ė^p, 0) and ė/ė₀: what
    the transcendentals εⁿ, max(ε, tiny)ⁿ⁻¹ and log1p(ė/ė₀) of :func:`jc_flow_stress` act on."""
    eps = max(eps_p, 0.0)
    rate = max(eps_rate, 0.0)
    return eps, max(eps, prm[P_TINY]), rate, rate / prm[P_E0]


@numba.njit(inline="always")
def homologous(T, prm):
    """θ* = (T − T_room)/(T_melt − T_room) clamped to [0, 1] (Eq. 78) [-]."""
    return min(max((T - prm[P_TR]) / (prm[P_TM] - prm[P_TR]), 0.0), 1.0)


@numba.njit(inline="always")
def jc_thermal_factor(theta_pow_m, theta_pow_m1, theta, prm):
    """Thermal factor 1 − θ*ᵐ and its T-derivative −m θ*ᵐ⁻¹/(T_melt − T_room) [1/K].

    The derivative is 0 where θ* is clamped (θ* = 0 or 1); there ``theta_pow_m1`` is not read (for
    m < 1 it would be infinite at θ* = 0)."""
    therm = 1.0 - theta_pow_m
    if theta > 0.0 and theta < 1.0:
        return therm, -prm[P_M] * theta_pow_m1 / (prm[P_TM] - prm[P_TR])
    return therm, 0.0


@numba.njit(inline="always")
def jc_flow_stress(eps_pow_n, slope_pow, log_rate, rate, therm, dtherm, prm):
    """Johnson–Cook flow stress and its partial derivatives at one point.

    Parameters
    ----------
    eps_pow_n : float
        εⁿ with ε = max(ēᵖ, 0) [-].
    slope_pow : float
        max(ε, EPS_P_TINY)ⁿ⁻¹ [-] (the hardening slope stays finite at ε = 0 for n < 1).
    log_rate : float
        log1p(ė/ė₀) = ln((ė + ė₀)/ė₀) with ė = max(ė^p, 0) (Eq. 80; exactly 0 at ė = 0).
    rate : float
        ė [1/s].
    therm, dtherm : float
        1 − θ*ᵐ and its T-derivative (:func:`jc_thermal_factor`).
    prm : numpy.ndarray
        :func:`material_parameters`.

    Returns
    -------
    sigma, dsigma_deps, dsigma_drate, dsigma_dT : float
        ``max((A + B εⁿ)(1 + C log1p(ė/ė₀))(1 − θ*ᵐ), sigma_floor)`` [MPa] and its slopes [MPa],
        [MPa·s], [MPa/K]; all three slopes are 0 where the floor is active.
    """
    hard = prm[P_A] + prm[P_B] * eps_pow_n
    dhard = 0.0 if prm[P_N] == 0.0 else prm[P_N] * prm[P_B] * slope_pow
    rate_factor = 1.0 + prm[P_C] * log_rate
    drate_factor = prm[P_C] / (prm[P_E0] + rate)
    raw = hard * rate_factor * therm
    if raw < prm[P_FLOOR]:
        return prm[P_FLOOR], 0.0, 0.0, 0.0
    return raw, dhard * rate_factor * therm, hard * drate_factor * therm, hard * rate_factor * dtherm


# ------------------------------------------------------------------------------ array passes
@numba.njit(cache=True, error_model="numpy")
def _arguments(eps_p, eps_rate, T, prm, eps, slope_arg, rate, rate_arg, theta, theta_inner):
    """Arguments of the transcendentals at every point (θ*ᵐ⁻¹ is taken at 0.5 where clamped)."""
    for k in range(eps_p.shape[0]):
        eps[k], slope_arg[k], rate[k], rate_arg[k] = jc_arguments(eps_p[k], eps_rate[k], prm)
        th = homologous(T[k], prm)
        theta[k] = th
        theta_inner[k] = th if (th > 0.0 and th < 1.0) else 0.5


@numba.njit(cache=True, error_model="numpy")
def _values(eps_pow, slope_pow, log_rate, rate, theta_pow, theta_pow1, theta, prm, sig, d_eps,
            d_rate, d_T):
    for k in range(sig.shape[0]):
        therm, dtherm = jc_thermal_factor(theta_pow[k], theta_pow1[k], theta[k], prm)
        sig[k], d_eps[k], d_rate[k], d_T[k] = jc_flow_stress(eps_pow[k], slope_pow[k], log_rate[k],
                                                             rate[k], therm, dtherm, prm)


@numba.njit(cache=True)
def _homologous_all(T, prm, out):
    for k in range(T.shape[0]):
        out[k] = homologous(T[k], prm)


def _flat(*arrays):
    """Broadcast array_likes together; contiguous float64 1-D copies and the common shape."""
    b = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in arrays))
    return [np.ascontiguousarray(x).reshape(-1) for x in b], b[0].shape


def flow_stress_derivatives(prm: np.ndarray, eps_p, eps_rate, T):
    """σ_JC, ∂σ/∂ε, ∂σ/∂ė, ∂σ/∂T (broadcast shape) of the material packed in ``prm``.

    See :meth:`pfem_skfem.material.JohnsonCook.flow_stress_derivatives` for the conventions."""
    (eps_p, eps_rate, T), shape = _flat(eps_p, eps_rate, T)
    eps, slope_arg, rate, rate_arg, theta, theta_inner = (np.empty_like(T) for _ in range(6))
    _arguments(eps_p, eps_rate, T, prm, eps, slope_arg, rate, rate_arg, theta, theta_inner)
    n, m = prm[P_N], prm[P_M]
    out = [np.empty_like(T) for _ in range(4)]
    _values(np.power(eps, n), np.power(slope_arg, n - 1.0), np.log1p(rate_arg), rate,
            np.power(theta, m), np.power(theta_inner, m - 1.0), theta, prm, *out)
    return tuple(o.reshape(shape) for o in out)


def homologous_temperature(prm: np.ndarray, T) -> np.ndarray:
    """Clamped θ* (Eq. 78) of the material packed in ``prm``, shape of ``T``."""
    (T,), shape = _flat(T)
    out = np.empty_like(T)
    _homologous_all(T, prm, out)
    return out.reshape(shape)


@numba.njit(cache=True, inline="always")
def plastic_power(sigma_flow, eps_p_rate, J):
    """Plastic power per unit current volume, σ_JC ė^p / J (MPa/s; docs/physics.md §4 step 7).

    Scalars inside a compiled pass, or arrays from Python (numba compiles the array expression)."""
    return sigma_flow * eps_p_rate / J


@numba.njit(cache=True, inline="always")
def plastic_heat(eta_p, sigma_flow, eps_p_rate, J):
    """The plastic heat source r = η_p σ_JC ė^p / J (MPa/s = mW/mm³; paper Eq. 4).

    The one implementation: the radial return's heat (:mod:`.radial_return_kernel`) and the
    implicit heat step's source and its temperature slope (σ → ∂σ_JC/∂θ: r is linear in σ_JC)
    call it. Scalars inside a compiled pass, or arrays from Python."""
    return eta_p * sigma_flow * eps_p_rate / J
