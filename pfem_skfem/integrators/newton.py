"""Newton controls and the line search of the implicit mechanical step (paper Eqs. 61, 63–64).

Units: forces N, volumes mm² per mm of thickness, moduli MPa.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["NewtonOptions", "NotConverged", "line_search", "residual_ratio"]


@dataclass(frozen=True)
class NewtonOptions:
    """Newton controls of the mechanical step.

    tol
        TOL_u = TOL_p of Eqs. 63–64 (paper 1e-4): the residual test, and the correction test
        unless ``correction_tol`` is given.
    correction_tol
        Tolerance of the correction half of Eqs. 63–64 (‖Δū‖ ≤ tol ‖ū‖, ‖Δp‖ ≤ tol ‖p‖); None =
        ``tol``. The residual half keeps ``tol``: a looser correction test only stops the
        iteration once the residual is already converged, one Newton iteration earlier when the
        last correction is small but not yet below ``tol`` (quadratic convergence then makes the
        next correction negligible).
    max_iterations
        Newton iterations before the step is cut.
    max_cuts
        Step halvings before the run stops.
    line_search
        Use the backtracking line search on the scaled residual (:func:`line_search`, Eq. 61).
    predictor
        Start of the Newton iteration: ``"zero"`` (default) ū = 0, p = p_n (the paper's
        initialization); ``"previous"`` the last accepted increment (ū, Δp) on the same mesh,
        scaled to the step (zero on a fresh mesh, after a cut step or where it would invert an
        element). Measured on the 5,337-particle cut resumed from an explicit state
        (``benchmarks/bench_cut.py``'s checkpoint), 12 steps: "zero" 5.5 iterations per step, no
        cut; "previous" 9.4, the same forces — the trapezoidal rule's velocity alternates there
        and the previous increment is a poor guess. From a state the implicit scheme made itself
        (``cut10_checkpoint_implicit``, 30 steps with 6 remeshes) it is the other way round:
        "zero" 6.4, "previous" 5.5 iterations per step, so a cutting scene starts from the
        previous increment (scene key ``[implicit] predictor``); the integrator's default stays
        the paper's.
    reuse_factorization
        Modified Newton where Newton is already fast: after an iteration that reduced
        the scaled residual by 10× or more, the next one solves with the same factorization
        (no new tangent, no factorization, a few ms instead of ~50); it keeps doing so while each
        such iteration still reduces the residual 4×, otherwise the next iteration is full Newton.
        A reused direction that the line search cannot use is replaced by the full Newton step of
        the same iterate, and a step that fails with reused factorizations is retried in full
        Newton before it is cut. The convergence tests are unchanged, so is the converged state
        (to them).
    krylov
        Solve each Newton system by right-preconditioned GMRES (:func:`.krylov.gmres_right`) on
        the last factorization of this mesh (kept from one step to the next), to
        ‖b − A Δ‖ ≤ η ‖b‖ (``krylov_rtol``), and factorize the new Newton matrix only when GMRES
        does not get there in ``krylov_maxiter`` iterations, when it needed more than
        ``krylov_refresh`` (then at the next iteration), or when its direction fails the line
        search. The Newton matrix is assembled at every iteration (the iteration stays Newton's,
        to that accuracy); it replaces ``reuse_factorization``'s frozen directions. Off by default
        (a cutting scene turns it on: ``[implicit] krylov``). Measured side by side on the paper's
        mesh (5.3k particles, 20 steps from one state, ``python benchmarks/bench_newton_linear.py
        [--solver splu]``): with the defaults, 3.35 Newton iterations, 0.25 factorizations and 11.7
        GMRES iterations per step, 111.5 ms CPU with SuperLU and 77.1 ms with PARDISO, against
        full Newton's 3.30 iterations and factorizations, 247.1 and 140.8 ms, and modified
        Newton's 5.30 iterations and 3.20 factorizations, 263.5 and 157.9 ms; the tool forces
        agree to 1·10⁻⁵ (F_c) and 1·10⁻⁵ (F_f); ``validation/results/newton_iterations.md`` for
        the reduced cut.
    krylov_rtol
        The forcing term η of the inexact Newton iteration (Dembo, Eisenstat & Steihaug 1982):
        GMRES stops at ‖b − A Δ‖ ≤ η ‖b‖; None = ``correction_tolerance``. The cut's Newton
        iterations reduce ‖R‖ 50× and then 10–20× (``validation/results/newton_iterations.md``):
        an η well below those ratios leaves the iteration Newton's. In the same run (no refresh):
        η = 10⁻⁴, 10⁻², 10⁻¹, 0.3 take 3.30, 3.30, 4.45, 6.15 Newton and 23.7, 21.8, 18.2, 17.9
        GMRES iterations per step; 10⁻² is the loosest that costs no Newton iteration.
    krylov_maxiter
        GMRES iterations before the matrix is factorized instead. An iteration (a product with the
        matrix and a solve with the old factors) costs about 3.5 ms with SuperLU on the paper's
        mesh and a factorization about 60 ms: 10 iterations stay below a factorization.
    krylov_refresh
        With ``krylov``: factorize at the next iteration when GMRES needed more than this many
        iterations (the old factors are ageing); None: only when GMRES fails. In the same run
        (η = 10⁻²): None, 3, 4, 5, 6 take 0.05, 1.00, 0.70, 0.25, 0.10 factorizations and 21.8,
        7.3, 8.7, 11.7, 13.6 GMRES iterations per step; priced at 60 ms a factorization and 3.5 ms
        a GMRES iteration (SuperLU) that is 79, 86, 72, 56, 53 ms of linear algebra per step, at
        29 and 4 ms (PARDISO) 89, 58, 55, 54, 57 ms: 5 is near the cheapest for both solvers.
        The tool forces of all of them agree to 1·10⁻⁵.
    """

    tol: float = 1e-4
    correction_tol: float | None = None
    max_iterations: int = 15
    max_cuts: int = 6
    line_search: bool = True
    predictor: str = "zero"
    reuse_factorization: bool = True
    krylov: bool = False
    krylov_rtol: float | None = 1e-2
    krylov_maxiter: int = 10
    krylov_refresh: int | None = 5

    @property
    def correction_tolerance(self) -> float:
        """The tolerance of the correction test (``correction_tol``, or ``tol`` if None)."""
        return self.tol if self.correction_tol is None else self.correction_tol

    @property
    def forcing_term(self) -> float:
        """η of the GMRES solves (``krylov_rtol``, or ``correction_tolerance`` if None)."""
        return self.correction_tolerance if self.krylov_rtol is None else self.krylov_rtol

    def __post_init__(self):
        if not 0.0 < self.tol < 1.0:
            raise ValueError(f"NewtonOptions.tol must lie in (0, 1), got {self.tol}")
        if self.correction_tol is not None and not 0.0 < self.correction_tol < 1.0:
            raise ValueError(f"NewtonOptions.correction_tol must lie in (0, 1) or be None, got "
                             f"{self.correction_tol}")
        if self.max_iterations < 1:
            raise ValueError(f"NewtonOptions.max_iterations must be >= 1, got {self.max_iterations}")
        if self.predictor not in ("previous", "zero"):
            raise ValueError(f"NewtonOptions.predictor must be 'previous' or 'zero', got {self.predictor!r}")
        if self.krylov_rtol is not None and not 0.0 < self.krylov_rtol < 1.0:
            raise ValueError(f"NewtonOptions.krylov_rtol must lie in (0, 1) or be None, got {self.krylov_rtol}")
        if self.krylov_refresh is not None and self.krylov_refresh < 1:
            raise ValueError(f"NewtonOptions.krylov_refresh must be >= 1 or None, got {self.krylov_refresh}")
        if self.krylov_maxiter < 1:
            raise ValueError(f"NewtonOptions.krylov_maxiter must be >= 1, got {self.krylov_maxiter}")
        if self.max_cuts < 0:
            raise ValueError(f"NewtonOptions.max_cuts must be >= 0, got {self.max_cuts}")


class NotConverged(Exception):
    """A Newton step that failed (the implicit driver cuts the step); ``history`` its residuals."""

    def __init__(self, reason: str, history: list):
        super().__init__(reason)
        self.reason = reason
        self.history = history


def line_search(at: Callable, norms0: dict, delta: np.ndarray, x: np.ndarray, *, nu: int, E: float,
                volume: float, enabled: bool = True):
    """Backtracking line search on the scaled residual (Eq. 61); returns (γ, evaluation at γ).

    ``at(γ)`` evaluates the residual at ``x + γ Δ`` (raising :class:`NotConverged` if that inverts
    an element) and returns an object with a ``norms`` dict (``R_u``, ``scale_u`` and, mixed,
    ``R_p``, ``scale_p``); ``norms0`` are those of γ = 0, ``delta`` the update (first ``nu``
    displacement DOFs), ``E`` Young's modulus [MPa], ``volume`` the body's dV₀ [mm²].

    Merit φ(γ) = ½[(‖R_u‖/S_u)² + (‖R_p‖/S_p)²] with the force and volume scales S of the
    iterate γ = 0 (Eq. 64), so both blocks count alike. The full Newton step is taken when it
    decreases φ by the Armijo amount (φ(1) ≤ (1 − 2·10⁻⁴) φ(0)); otherwise γ is found by
    safeguarded quadratic backtracking (model φ(0) + φ'(0)γ + cγ², φ'(0) = −2φ(0) for a Newton
    direction, γ kept in [0.1, 0.5] of the previous trial). A trial that inverts an element is
    halved. This replaces the Matthies–Strang search on s(γ) = Δ·R(γ) of an earlier version:
    that one assumes a potential, and with the elastic/plastic and contact sets changing between
    iterations (the JC rate term makes the onset of yield very stiff) it accepted steps that
    multiplied ‖R‖ by 30 (tests/test_cutting.py runs into such states).
    """
    su = max(norms0["scale_u"], 1e-30)
    # volume scale of R_p: at least the volumetric strain that a force of size S_u would cause
    # over the body (R_p's own scale vanishes while the body is still undeformed)
    strain_u = su / (E * np.sqrt(volume))
    sp = max(norms0.get("scale_p", 0.0), max(strain_u, 1e3 * np.finfo(float).eps) * volume)

    def merit(norms):
        return 0.5 * ((norms["R_u"] / su) ** 2 + (norms.get("R_p", 0.0) / sp) ** 2)

    if not enabled:
        try:
            return 1.0, at(1.0)
        except NotConverged:
            raise NotConverged("full Newton step inverts an element", []) from None
    phi0 = merit(norms0)
    eps = np.finfo(float).eps
    floor_u = 1e3 * eps * E * np.abs(x).max() * np.sqrt(nu)
    floor_p = 1e3 * eps * volume
    if np.linalg.norm(delta[:nu]) <= 64 * eps * np.linalg.norm(x) or (
            norms0["R_u"] <= floor_u and norms0.get("R_p", 0.0) <= floor_p):
        return 1.0, at(1.0)  # residual at its round-off floor: nothing to search for
    gamma, best = 1.0, None
    for _ in range(8):
        try:
            evg = at(gamma)
        except NotConverged:
            gamma *= 0.5
            continue
        phi = merit(evg.norms)
        if phi <= (1.0 - 2e-4 * gamma) * phi0 or phi0 == 0.0:
            return gamma, evg
        if best is None or phi < best[1]:
            best = (gamma, phi, evg)
        c = (phi - phi0 + 2.0 * phi0 * gamma) / gamma**2
        g_new = phi0 / c if c > 0.0 else 0.5 * gamma
        gamma = float(np.clip(g_new, 0.1 * gamma, 0.5 * gamma))
    if best is not None and best[1] < phi0:
        return best[0], best[2]
    raise NotConverged("line search found no step that decreases the residual", [])


def residual_ratio(old: dict, new: dict) -> float:
    """How much an iteration reduced the residual: the larger of ‖R_u‖ and ‖R_p‖ ratios, each
    new/old (a block already at zero counts as converged)."""
    ratio = new["R_u"] / old["R_u"] if old["R_u"] > 0.0 else 0.0
    if "R_p" in old and old["R_p"] > 0.0:
        ratio = max(ratio, new["R_p"] / old["R_p"])
    return float(ratio)
