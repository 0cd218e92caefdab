"""The finite-strain J2 thermo-viscoplastic return mapping at integration points.

Simo's multiplicative model (Simo & Hughes, *Computational Inelasticity*, Box 9.1; paper App. A)
in plane strain, with the Johnson–Cook flow stress of :class:`pfem_skfem.material.JohnsonCook`.
:func:`return_mapping` checks its inputs and runs the compiled radial return
(:mod:`.radial_return_kernel` through :class:`.workspace.ReturnMappingWorkspace`), the one
implementation the explicit and the implicit scheme share. Array conventions follow
docs/ARCHITECTURE.md:

* symmetric tensors (b̄ᵉ, stresses) are ``(n, 4)`` arrays ``[xx, yy, xy, zz]``;
* in-plane gradients are ``(n, 2, 2)`` arrays with ``f[:, i, j] = ∂x_i/∂X_j`` and f_zz = 1.

The plane-strain algebra is done with the full 3D deviatoric tensors: the zz components of b̄ᵉ and
of s matter.

Units: MPa, K, s.

>>> import numpy as np
>>> from pfem_skfem.material import AISI_4340, MaterialState, return_mapping
>>> f = np.array([[[1.0, 0.02], [0.0, 1.0]]])          # simple shear far beyond yield
>>> r = return_mapping(f, MaterialState.initial(1), 293.0, 1e-6, AISI_4340)
>>> s = r.dev_kirchhoff[0]
>>> bool(r.plastic[0]), bool(np.isclose(np.sqrt(s @ (s * [1, 1, 2, 1])),
...                                     np.sqrt(2 / 3) * r.flow_stress[0], rtol=1e-10))
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np

from .state import MaterialState
from .workspace import SIGMA_IRREDUCIBLE, ReturnMappingWorkspace, trial_inputs_from_f

if TYPE_CHECKING:
    from .johnson_cook import JohnsonCook

__all__ = ["ReturnMapping", "return_mapping", "mixed_cauchy"]


@dataclass
class ReturnMapping:
    """Result of :func:`return_mapping` at n points (stresses [MPa], (n, 4) [xx, yy, xy, zz]).

    Attributes
    ----------
    kirchhoff : τ = κ ln J 1 + s.
    dev_kirchhoff : s, deviatoric Kirchhoff stress.
    cauchy : σ = τ / J (irreducible formulation).
    state : the updated :class:`MaterialState`.
    eps_p_rate : ė^p = √(2/3) Δγ / Δt [1/s].
    heat_source : r = η_p σ_JC ė^p / J [MPa/s] (per unit current volume, Eq. 4).
    plastic_power : σ_JC ė^p / J [MPa/s], the plastic dissipation per unit current volume
        (stored apart from the heat so that η_p = 0 does not erase it).
    flow_stress : σ_JC(ēᵖ_{n+1}, ė^p, θ) [MPa] (the static value at elastic points).
    plastic : bool mask of points that yielded.
    delta_gamma : Δγ [-] (0 at elastic points).
    normal : n = s_tr / ‖s_tr‖ (0 where s_tr = 0).
    mu_bar : μ̄ = μ tr(b̄ᵉ_tr)/3 [MPa].
    norm_s_trial : ‖s_tr‖ [MPa].
    dsigma_deps, dsigma_drate : ∂σ_JC/∂ε [MPa], ∂σ_JC/∂ė [MPa·s] at the converged point
        (``dsigma_drate`` is 0 when the update was rate independent).
    dt : time step [s].
    sweeps : Newton sweeps over the plastic points (the iterations of the slowest point).
    """

    kirchhoff: np.ndarray
    dev_kirchhoff: np.ndarray
    cauchy: np.ndarray
    state: MaterialState
    eps_p_rate: np.ndarray
    heat_source: np.ndarray
    flow_stress: np.ndarray
    plastic: np.ndarray
    delta_gamma: np.ndarray
    normal: np.ndarray
    mu_bar: np.ndarray
    norm_s_trial: np.ndarray
    dsigma_deps: np.ndarray
    dsigma_drate: np.ndarray
    dt: float
    plastic_power: np.ndarray | None = None
    sweeps: int = 0

    @property
    def J(self) -> np.ndarray:
        """Total volume ratio J_{n+1} [-]."""
        return self.state.J


# ------------------------------------------------------------------------------ return mapping
def return_mapping(f, state: MaterialState, T, dt: float, material: "JohnsonCook", *,
                   rate_dependent: bool = True, tol: float = 1e-12,
                   max_iter: int = 100, rate_guess=None,
                   workspace: ReturnMappingWorkspace | None = None) -> ReturnMapping:
    """J2 finite-strain return mapping, Simo & Hughes Box 9.1 (docs/physics.md §4 steps 1–7).

    Parameters
    ----------
    f : array_like, shape (n, 2, 2)
        Relative in-plane deformation gradient f = ∂x_{n+1}/∂x_n of the step (f_zz = 1).
    state : MaterialState
        State at t_n (n points). Not modified.
    T : float or array_like, shape (n,)
        Temperature θ [K] (held fixed during the mechanical step: isothermal split).
    dt : float
        Time step Δt [s], > 0 (enters the plastic strain rate √(2/3)Δγ/Δt).
    material : JohnsonCook
    rate_dependent : bool, optional
        If False the flow stress is evaluated at zero plastic rate (rate factor 1), i.e. the
        scene switch "rate dependence off"; ``eps_p_rate`` and the heat source are still reported.
    tol : float, optional
        Relative tolerance |R| ≤ tol ‖s_tr‖ of the scalar consistency equation.
    max_iter : int, optional
        Iteration cap of the safeguarded Newton (bisection alone needs ~60).
    rate_guess : array_like, shape (n,), optional
        Plastic rate ė^p [1/s] per point to start the Newton iteration on Δγ from (e.g. the
        previous step's); where it is not positive, or if None, the perfectly-plastic estimate.
        It changes the number of iterations, not the root (to ``tol``).
    workspace : ReturnMappingWorkspace, optional
        Work arrays of n points for the same material and options, kept by the caller across
        calls (the implicit scheme keeps one per mesh): no allocation, and the start-of-step
        powers θ*ᵐ and max(ēᵖ_n, 0)ⁿ, unchanged over the Newton iterations of a step, are not
        evaluated again (:func:`.workspace._anchored_power`; the values agree with a fresh
        workspace's to a few ulp). The result holds copies, not views, of its arrays.

    Returns
    -------
    ReturnMapping

    Notes
    -----
    1. J_{n+1} = det(f) J_n; f̄ = det(f)^(−1/3) f; b̄ᵉ_tr = f̄ b̄ᵉ_n f̄ᵀ.
    2. s_tr = μ dev b̄ᵉ_tr; μ̄ = μ tr(b̄ᵉ_tr)/3.
    3. Elastic if ‖s_tr‖ ≤ √(2/3) σ_JC(ēᵖ_n, 0, θ) (static flow stress, rate factor 1 by Eq. 80).
    4. Otherwise solve ‖s_tr‖ − 2μ̄Δγ − √(2/3)σ_JC(ēᵖ_n + √(2/3)Δγ, √(2/3)Δγ/Δt, θ) = 0.
    5. s = s_tr − 2μ̄Δγ n; ēᵖ_{n+1} = ēᵖ_n + √(2/3)Δγ; b̄ᵉ_{n+1} = s/μ + I 1 with det b̄ᵉ_{n+1} = 1
       (Simo & Hughes Sect. 9.3.2; Box 9.1 takes I = tr b̄ᵉ_tr/3); elastic points keep b̄ᵉ_tr.
    6. τ = κ ln J 1 + s (from U = κ/2 ln²J); σ = τ/J.
    7. ė^p = √(2/3)Δγ/Δt; r = η_p σ_JC ė^p / J.
    """
    f = np.ascontiguousarray(f, dtype=float)
    n = len(state)
    if f.shape != (n, 2, 2):
        raise ValueError(f"f must have shape (n, 2, 2) = ({n}, 2, 2) to match state, got {f.shape}")
    if not (np.ndim(dt) == 0 and np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite scalar > 0 [s], got {dt!r}")
    T = np.ascontiguousarray(np.broadcast_to(np.asarray(T, dtype=float), (n,)))
    kept = workspace is not None
    if kept:
        if not (workspace.n == n and workspace.material is material
                and workspace.rate_dependent == bool(rate_dependent) and workspace.tol == float(tol)
                and workspace.max_iter == int(max_iter)):
            raise ValueError(f"workspace: built for {workspace.n} points and other options than this "
                             f"call's {n} points (material, rate_dependent, tol, max_iter)")
        ws = workspace
    else:
        ws = ReturnMappingWorkspace(n, material, rate_dependent=rate_dependent, tol=tol, max_iter=max_iter)
    eps_n = np.ascontiguousarray(state.eps_p)
    if trial_inputs_from_f(f, eps_n, np.ascontiguousarray(state.J), T, ws.prm, ws.det, ws.J,
                           ws.theta, ws.eps0):
        if not np.all(np.isfinite(ws.det) & (ws.det > 0.0)):
            bad = np.flatnonzero(~(ws.det > 0.0))
            raise ValueError(f"f: det(f) must be > 0 (inverted or degenerate element) at points "
                             f"{bad[:10].tolist()}{'...' if bad.size > 10 else ''}")
        raise ValueError("T must be finite and > 0 [K]")
    ws.f4[:] = f.reshape(n, 4)
    be, s, sigma, normal, tau = (np.empty((n, 4)) for _ in range(5))
    eps, rate, heat = np.empty(n), np.empty(n), np.empty(n)
    failed = ws.run(np.ascontiguousarray(state.be_bar), eps_n, float(dt), SIGMA_IRREDUCIBLE,
                    np.zeros(n), np.zeros(n), be, eps, s, sigma, rate, heat, np.empty(n),
                    rate_guess=None if rate_guess is None else _guess_array(rate_guess, n))
    if failed:
        raise RuntimeError(f"return_mapping: Δγ Newton did not converge for {failed} points "
                           f"in {max_iter} iterations")
    ws.complete(s, normal, tau)
    out = (lambda a: a.copy()) if kept else (lambda a: a)   # a kept workspace is overwritten next call
    return ReturnMapping(
        kirchhoff=tau, dev_kirchhoff=s, cauchy=sigma, state=MaterialState(be, eps, out(ws.J)),
        eps_p_rate=rate, heat_source=heat, flow_stress=out(ws.flow_stress), plastic=out(ws.plastic),
        delta_gamma=np.where(ws.plastic, ws.delta_gamma, 0.0) if kept else ws.delta_gamma, normal=normal, mu_bar=out(ws.mu_bar),
        norm_s_trial=out(ws.norm_tr), dsigma_deps=out(ws.dsigma_deps),
        dsigma_drate=out(ws.dsigma_drate), dt=float(dt), plastic_power=out(ws.plastic_power),
        sweeps=ws.sweeps)


def mixed_cauchy(result: ReturnMapping, p) -> np.ndarray:
    """Mixed-formulation Cauchy stress σ = s/J + p 1 (docs/physics.md §4 step 6) [MPa], (n, 4).

    Parameters
    ----------
    result : ReturnMapping
    p : float or array_like, shape (n,)
        Pressure interpolated at the points [MPa], positive in tension.
    """
    p = np.ascontiguousarray(np.broadcast_to(np.asarray(p, dtype=float), result.J.shape))
    out = np.empty_like(result.dev_kirchhoff)
    mixed_cauchy_into(np.ascontiguousarray(result.dev_kirchhoff), np.ascontiguousarray(result.J), p, out)
    return out


@numba.njit(cache=True)
def mixed_cauchy_row(s_dev, J, p, sigma, k):
    """σ_k = s_k/J + p 1 for point k of (n, 4) arrays [xx, yy, xy, zz]: the one place the mixed
    stress law is written (:func:`mixed_cauchy`, and the explicit passes through
    :func:`pfem_skfem.integrators.explicit_kernels.mixed_cauchy_stress`)."""
    sigma[k, 0] = s_dev[k, 0] / J + p
    sigma[k, 1] = s_dev[k, 1] / J + p
    sigma[k, 2] = s_dev[k, 2] / J
    sigma[k, 3] = s_dev[k, 3] / J + p


@numba.njit(cache=True)
def mixed_cauchy_into(s_dev, J, p, sigma):
    """σ = s/J + p 1 at every point into ``sigma`` (n, 4); ``J``, ``p`` (n,) [MPa]."""
    for k in range(J.shape[0]):
        mixed_cauchy_row(s_dev, J[k], p[k], sigma, k)


def _guess_array(rate_guess, n: int) -> np.ndarray:
    """``rate_guess`` as a contiguous float array of the n points (refused if it is not one)."""
    g = np.ascontiguousarray(rate_guess, dtype=float)
    if g.shape != (n,):
        raise ValueError(f"rate_guess must have shape ({n},), got {g.shape}")
    return g
