"""Preallocated work arrays of the compiled return mapping, and the order of its passes.

:class:`ReturnMappingWorkspace` is built once per mesh by the explicit scheme and once per call by
:func:`pfem_skfem.material.return_mapping`. :meth:`~ReturnMappingWorkspace.run` alternates the
compiled passes of :mod:`.radial_return_kernel` with numpy ufunc calls for the ``pow``/``log`` that
must be evaluated over the (compacted) active points (why: :mod:`.flow_stress_kernel`). Two kinds
are avoided, because numpy has a SIMD ``pow`` only on some CPUs (AVX-512: 1–2 ns a
point; elsewhere libm's, 20–70 ns): det(f)^(−2/3) and the hardening powers of the Newton sweeps,
which change by ~1e-5 relative in a step, are binomial series about their start-of-step values
(:func:`.radial_return_kernel.det_scale`, :func:`.radial_return_kernel.hardening_powers`), and
the Newton on Δγ starts from the previous step's plastic rate where the caller gives it. The
start-of-step powers θ*ᵐ and max(ēᵖ_n, 0)ⁿ are evaluated only where their argument changed, and
there as the binomial series about the last point where ``pow`` was called (:func:`_anchored_power`).

Units: MPa, K, s. Symmetric tensors ``(n, 4)`` [xx, yy, xy, zz].
"""

from __future__ import annotations

import numba
import numpy as np

from . import radial_return_kernel as rr
from .flow_stress_kernel import material_parameters
from .radial_return_kernel import SIGMA_IRREDUCIBLE, SIGMA_MIXED, SIGMA_NONE, trial_inputs_from_f

__all__ = ["ReturnMappingWorkspace", "trial_inputs_from_f", "material_parameters",
           "SIGMA_IRREDUCIBLE", "SIGMA_MIXED", "SIGMA_NONE"]


class ReturnMappingWorkspace:
    """Preallocated work arrays of the return mapping of ``n`` points (build once per mesh).

    A caller fills the stage-A inputs — :attr:`f4` (n, 4) = [f11, f12, f21, f22], :attr:`det`,
    :attr:`J` (= J_{n+1}), :attr:`theta` (clamped θ*), :attr:`eps0` (max(ēᵖ_n, 0)) — with
    :func:`trial_inputs_from_f` or a fused kinematics kernel, then calls :meth:`run`.

    Parameters
    ----------
    n : int
        Number of points.
    material : JohnsonCook
    rate_dependent : bool, optional
        If False the flow stress is evaluated at zero plastic rate (rate factor 1).
    tol : float, optional
        Relative tolerance |R| ≤ tol ‖s_tr‖ of the consistency equation.
    max_iter : int, optional
        Cap on the Newton sweeps; :meth:`run` returns the number of points left unconverged.

    Attributes
    ----------
    plastic, delta_gamma, plastic_power : numpy.ndarray
        Yield mask, Δγ [-] (written at the plastic points only; elsewhere 0 or left from an
        earlier run) and σ_JC ė^p / J [MPa/s] of the last run.
    flow_stress, dsigma_deps, dsigma_drate : numpy.ndarray
        σ_JC [MPa] of the last run (the static value at elastic points) and, at plastic points, its
        slopes ∂σ/∂ε [MPa] and ∂σ/∂ė [MPa·s] at the converged point (elastic points: see
        :meth:`complete`).
    s_trial, norm_tr, mu_bar, therm : numpy.ndarray
        s_tr (n, 4), ‖s_tr‖, μ̄ = μ tr(b̄ᵉ_tr)/3 [MPa] and the thermal factor 1 − θ*ᵐ.
    logJ : numpy.ndarray
        ln J_{n+1}.
    sweeps, n_plastic : int
        Newton sweeps and plastic points of the last run.
    """

    def __init__(self, n: int, material, *, rate_dependent: bool = True, tol: float = 1e-12,
                 max_iter: int = 100):
        self.n = n
        self.material = material
        self.prm = material_parameters(material)
        self.rate_dependent = bool(rate_dependent)
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self.f4 = np.empty((n, 4))
        self.det, self.J, self.theta, self.eps0 = (np.empty(n) for _ in range(4))
        self._thpow, self._hpow, self._slope_arg, self.logJ = (np.empty(n) for _ in range(4))
        self._btr, self.s_trial = np.empty((n, 4)), np.empty((n, 4))
        self.norm_tr, self.mu_bar, self.therm = np.empty(n), np.empty(n), np.empty(n)
        self.plastic = np.zeros(n, dtype=np.bool_)
        self._act = np.empty(n, dtype=np.int64)
        self._W = np.zeros((rr.N_ROWS, n))
        self.delta_gamma = np.zeros(n)
        self.flow_stress, self.dsigma_deps, self.dsigma_drate = np.zeros(n), np.zeros(n), np.zeros(n)
        self.plastic_power = np.zeros(n)   #: σ_JC ė^p / J of the last run [MPa/s]
        self.sweeps = 0                #: Newton sweeps of the last run
        self.n_plastic = 0             #: plastic points of the last run
        # θ*ᵐ and max(ēᵖ_n, 0)ⁿ are recomputed only where their argument changed since the last
        # run: an explicit step changes θ* where heat flows and ēᵖ at the plastic
        # points only, each by ~1e-6 relative, and pow is the costliest part of the return mapping
        # on a large mesh: there the value is the binomial series about the anchor, the argument
        # of the last pow call of the point (:func:`_anchored_power`)
        self._theta_seen, self._eps0_seen = np.full(n, np.nan), np.full(n, np.nan)
        self._theta_anchor, self._eps0_anchor = np.zeros((2, n)), np.zeros((2, n))
        self._J_anchor = np.zeros((2, n))    # (J_a, ln J_a) of :func:`_anchored_log`

    def run(self, be_n, eps_n, dt: float, sigma_mode: int, p_bar, dV0, be_out, eps_out, s_out,
            sigma_out, rate_out, heat_out, vol_share, power_out=None, rate_guess=None) -> int:
        """The return mapping into the outputs (J_{n+1} is :attr:`J`); returns the unconverged count.

        Parameters
        ----------
        be_n : (n, 4) b̄ᵉ_n; eps_n : (n,) ēᵖ_n; dt : Δt [s].
        sigma_mode : SIGMA_IRREDUCIBLE (σ = τ/J), SIGMA_MIXED (σ = s/J + p̄ 1, p̄ = ``p_bar``) or
            SIGMA_NONE (``vol_share`` = dV₀ ln J / (3J) instead, ``dV0`` the reference volumes).
        be_out, eps_out, s_out, sigma_out, rate_out, heat_out, vol_share : outputs, b̄ᵉ_{n+1},
            ēᵖ_{n+1}, s, σ [MPa], ė^p [1/s], heat η_p σ_JC ė^p / J [MPa/s], F_vol shares.
        power_out : (n,), optional
            Receives σ_JC ė^p / J [MPa/s] (default: :attr:`plastic_power`).
        rate_guess : (n,), optional
            A plastic rate ė^p [1/s] per point to start the Newton iteration from (the previous
            step's; :func:`.radial_return_kernel.newton_start`). It changes the iterations, not
            the root (to the tolerance ``tol``).
        """
        if power_out is None:
            power_out = self.plastic_power
        mat, W, act, prm = self.material, self._W, self._act, self.prm
        rd = self.rate_dependent
        _anchored_power(self.theta, self._theta_seen, self._theta_anchor, mat.m, self._thpow)
        _anchored_power(self.eps0, self._eps0_seen, self._eps0_anchor, mat.n, self._hpow)
        m = rr.trial(self.f4, be_n, eps_n, self.det, self.theta, self._thpow, self._hpow, prm,
                     self._btr, self.s_trial, self.norm_tr, self.mu_bar, self.therm, self._slope_arg,
                     self.flow_stress, be_out, eps_out, rate_out, heat_out, self.plastic, act, W)
        self.n_plastic = m
        self.sweeps = 0
        if m:
            np.power(W[rr.ARGD, :m], mat.n - 1.0, out=W[rr.D, :m])
            guess = _NO_GUESS if rate_guess is None else rate_guess
            rr.newton_start(m, act, W, self._hpow, self.mu_bar, self.therm, eps_n, dt, rd, prm, guess)
            for _ in range(self.max_iter):
                self.sweeps += 1
                rr.hardening_powers(m, act, W, self.eps0, self._hpow, prm)
                if rd:
                    np.log1p(W[rr.ARGL, :m], out=W[rr.L, :m])
                else:
                    W[rr.L, :m] = 0.0
                m = rr.newton_sweep(m, act, W, self.norm_tr, self.mu_bar, self.therm, eps_n, dt, rd,
                                    self.tol, prm, self.delta_gamma, self.flow_stress,
                                    self.dsigma_deps, self.dsigma_drate)
                if m == 0:
                    break
        _anchored_log(self.J, self._J_anchor, self.logJ)
        rr.finish(self.plastic, self._btr, self.s_trial, self.norm_tr, self.mu_bar, eps_n, self.J,
                  self.logJ, self.delta_gamma, self.flow_stress, dt, prm, sigma_mode, p_bar, dV0,
                  be_out, eps_out, s_out, sigma_out, rate_out, heat_out, vol_share, power_out)
        return m

    def complete(self, s, normal_out, tau_out) -> None:
        """After :meth:`run`: the normal n = s_tr/‖s_tr‖ and τ = s + κ ln J 1 (n, 4) at every point,
        and :attr:`dsigma_deps` / :attr:`dsigma_drate` at the elastic points (slopes of the
        static curve σ_JC(ēᵖ_n, 0, θ)), as :func:`pfem_skfem.material.return_mapping` reports."""
        slope_pow = np.power(self._slope_arg, self.material.n - 1.0)
        rr.report(self.plastic, self.s_trial, self.norm_tr, s, self.logJ, self._hpow, slope_pow,
                  self.therm, self.rate_dependent, self.prm, normal_out, tau_out, self.dsigma_deps,
                  self.dsigma_drate)


_NO_GUESS = np.empty(0)


@numba.njit(cache=True, error_model="numpy")
def _anchored_power(x, seen, anchor, exponent, out):
    """out_i = x_iᵃ (a = ``exponent``) where x_i differs from ``seen_i`` (NaN: never seen);
    ``seen`` ← x there.

    ``anchor`` (2, n) holds per point the argument x_a of its last ``pow`` call and x_aᵃ. Within
    2⁻¹⁰ of x_a, xᵃ = x_aᵃ (1 + (x − x_a)/x_a)ᵃ by :func:`.radial_return_kernel.binomial_series`
    (no pow; a few ulp from it, and no drift over many steps, since every value is one series
    away from a pow); elsewhere pow, and x becomes the anchor. x_a = 0 (θ* = 0, virgin ēᵖ) is
    never an anchor."""
    for i in range(x.shape[0]):
        xi = x[i]
        if xi == seen[i]:
            continue
        seen[i] = xi
        xa = anchor[0, i]
        if xa > 0.0 and abs(xi - xa) < rr.DET_SERIES_RADIUS * xa and exponent <= rr.SERIES_MAX_EXPONENT:
            out[i] = anchor[1, i] * rr.binomial_series((xi - xa) / xa, exponent)
        else:
            v = xi ** exponent
            out[i] = v
            anchor[0, i] = xi
            anchor[1, i] = v


@numba.njit(cache=True, error_model="numpy")
def _anchored_log(J, anchor, out):
    """out = ln J (J > 0) as ln J_a + log1p((J − J_a)/J_a), the series summed to r⁶, within
    2⁻¹⁰ of the anchor J_a (``anchor`` (2, n): J_a, ln J_a; the argument of the point's last
    ``log`` call), else ``log`` and J becomes the anchor (an explicit step changes J by
    ~1e-6 relative, and the series is half the cost of libm's log). Equal to numpy's log to
    ~1e-16 absolute, no drift over steps (each value is one series away from a log)."""
    for i in range(J.shape[0]):
        Ji = J[i]
        Ja = anchor[0, i]
        if Ja > 0.0 and abs(Ji - Ja) < rr.DET_SERIES_RADIUS * Ja:
            # log(1 + r) = Σ_{k≤6} (−1)^(k+1) rᵏ/k: the first omitted term is below 2⁻⁷⁰/7
            r = (Ji - Ja) / Ja
            out[i] = anchor[1, i] + r * (1.0 + r * (-0.5 + r * (1.0 / 3.0 + r * (-0.25 + r * (0.2 + r * (-1.0 / 6.0))))))
        else:
            v = np.log(Ji)
            out[i] = v
            anchor[0, i] = Ji
            anchor[1, i] = v
