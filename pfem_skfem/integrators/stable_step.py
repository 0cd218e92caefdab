"""Stable time steps: the central-difference step of the explicit scheme and the forward-Euler
step of its heat equation.

Stability: Eq. 69 (h = C l /√(E/ρ), l the minimum particle distance) ignores that the dilatational
wave speed √((κ + 4μ/3)/ρ) is ≈ 1.16·√(E/ρ) for ν = 0.3. :func:`stable_time_step` reports it, the
element-based bound h = C·2/max_e ω_e (Irons: the largest element eigenfrequency with lumped mass
bounds the global one from above) and the global bound C·2/ω_max of the assembled mesh, and the
explicit scheme uses the smaller of Eq. 69 and the global one unless asked for another rule.

The element matrices are the compiled ones of :mod:`pfem_skfem.fem.element_matrices` (the elastic
stiffness is the material stiffness with the isotropic moduli), the lumped masses the row-sum
lumping ρ·A/3 per vertex of :func:`pfem_skfem.fem.lumped_mass`. A mass-scaled run (factor f on
the inertial mass, ``[explicit] mass_scaling``) passes f: every estimate then sees the density
f·ρ, Eq. 69's wave speed √(E/(fρ)) and the eigenvalue bounds the scaled lumped mass, so each
grows by √f exactly (the heat step of :func:`thermal_stable_step` does not: ρc is not scaled).

Units: s, mm, t/mm³, MPa.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..fem import (Problem, elastic_moduli, element_conductivity, element_gradients,
                   element_stiffness)
from ..fem.kinematics import nodal_scalar_load

__all__ = ["StableStep", "stable_time_step", "element_max_frequency", "global_max_frequency",
           "thermal_stable_step"]


@dataclass(frozen=True)
class StableStep:
    """Stable time-step estimates (s).

    ``paper``: Eq. 69, C·l/√(E/ρ) with l the minimum particle (edge) distance.
    ``element``: C·2/max_e ω_e, the element eigenvalue bound with lumped mass (P1 plane strain,
    elastic moduli, so the dilatational wave speed): safe by Irons' theorem, but ~3× below the true
    limit on PFEM meshes, whose slivers have ω_e far above any global mode.
    ``global``: C·2/ω_max with ω_max the largest eigenfrequency of the assembled elastic stiffness
    and lumped mass of the whole mesh (Lanczos, a few ms per remesh): the actual stability limit of
    the elastic central-difference scheme, times C.
    ``used``: the one the integrator takes (see :func:`stable_time_step`).
    """

    paper: float
    element: float
    global_: float
    used: float
    min_distance: float
    rule: str


def _element_matrices(x: np.ndarray, t: np.ndarray, lam: float, mu: float, rho):
    """Elastic P1 element stiffness (ne, 6, 6) [N/mm] and the lumped nodal mass ρA/3 (ne,) [t];
    ``rho`` a number or one density per element (t/mm³)."""
    grads, areas = element_gradients(x, t)
    areas = np.abs(areas)
    K = element_stiffness(grads, areas, elastic_moduli(lam, mu, t.shape[0]))
    return K, rho * areas / 3.0


def element_max_frequency(x: np.ndarray, t: np.ndarray, lam: float, mu: float, rho) -> np.ndarray:
    """Largest eigenfrequency ω (rad/s) of every P1 element with row-sum lumped mass ρA/3 per node
    (``rho`` a number or (nelem,), t/mm³)."""
    K, m = _element_matrices(x, t, lam, mu, rho)
    eig_max = np.linalg.eigvalsh(K / m[:, None, None])[:, -1]
    return np.sqrt(np.maximum(eig_max, 0.0))


def global_max_frequency(x: np.ndarray, t: np.ndarray, lam: float, mu: float, rho) -> float:
    """Largest eigenfrequency ω (rad/s) of the assembled elastic K with lumped mass (free body:
    supports only lower it, so this bounds the supported mesh from above); ``rho`` a number or
    one density per element (t/mm³)."""
    K_e, _ = _element_matrices(x, t, lam, mu, rho)
    n = x.shape[0]
    dofs = np.stack([2 * t, 2 * t + 1], axis=2).reshape(-1, 6)
    rows = np.repeat(dofs, 6, axis=1).ravel()
    cols = np.tile(dofs, (1, 6)).ravel()
    K = sp.csr_matrix((K_e.ravel(), (rows, cols)), shape=(2 * n, 2 * n))
    rho_e = np.ascontiguousarray(np.broadcast_to(np.asarray(rho, dtype=float), (t.shape[0],)))
    m = nodal_scalar_load(np.abs(element_gradients(x, t)[1]), t, rho_e, n)
    d = 1.0 / np.sqrt(np.repeat(m, 2))
    A = sp.diags(d) @ K @ sp.diags(d)
    # a fixed start vector: without one ARPACK seeds itself from OS entropy, and the step (hence
    # the whole explicit run) would differ in the last digits from one run to the next
    v0 = np.random.default_rng(0).standard_normal(A.shape[0])
    lam_max = spla.eigsh(A, k=1, which="LA", tol=1e-6, v0=v0, return_eigenvectors=False)[0]
    return float(np.sqrt(max(lam_max, 0.0)))


def stable_time_step(problem: Problem, x: np.ndarray, cfl: float = 0.8, rule: str = "min",
                     mass_scaling: float = 1.0) -> StableStep:
    """Stable central-difference step on the mesh at positions ``x``.

    Parameters
    ----------
    cfl
        Safety factor C of Eq. 69, 0 < C ≤ 1 (paper: 0.8).
    rule
        ``"min"`` (default): the smaller of the paper's Eq. 69 and the global estimate, so never
        above the true limit; ``"paper"``: Eq. 69 only (can be unstable: it ignores that the
        dilatational wave is ≈1.16× faster than √(E/ρ) at ν = 0.3); ``"global"``; ``"element"``
        (the conservative element bound).
    mass_scaling
        Factor f ≥ 1 on the inertial mass (the explicit integrator's ``mass_scaling``): the
        density of every estimate is f·ρ (t/mm³), so each step is √f times the unscaled one. One
        factor per element (nelem,) for variable mass scaling (:mod:`.mass_scaling`): Eq. 69 is
        then taken element by element, C·l_e/√(E/(f_e ρ)) with l_e the element's shortest edge,
        and the eigenvalue bounds see each element's density.
    """
    if not 0.0 < cfl <= 1.0:
        raise ValueError(f"cfl must lie in (0, 1], got {cfl}")
    if rule not in ("min", "paper", "element", "global"):
        raise ValueError(f"rule must be 'min', 'paper', 'global' or 'element', got {rule!r}")
    f = np.asarray(mass_scaling, dtype=float)
    t = problem.triangles
    if f.ndim not in (0, 1) or (f.ndim == 1 and f.shape != (t.shape[0],)) or not np.all(f >= 1.0):
        raise ValueError(f"mass_scaling must be >= 1 (a number or one per element), got "
                         f"{mass_scaling if f.ndim == 0 else 'an array of min ' + str(f.min())}")
    mat = problem.material
    rho = mat.density * (float(f) if f.ndim == 0 else f)
    edges = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    lengths = np.linalg.norm(x[edges[:, 0]] - x[edges[:, 1]], axis=1)
    l_min = float(np.min(lengths))
    if f.ndim == 0:
        h_paper = cfl * l_min / np.sqrt(mat.E / rho)
    else:                                   # Eq. 69 element by element, each at its own density
        l_e = lengths.reshape(3, -1).min(axis=0)
        h_paper = float(cfl * np.min(l_e * np.sqrt(rho / mat.E)))
    omega = element_max_frequency(x, t, mat.lame_lambda, mat.mu, rho)
    h_elem = cfl * 2.0 / float(omega.max())
    h_glob = cfl * 2.0 / global_max_frequency(x, t, mat.lame_lambda, mat.mu, rho)
    used = {"min": min(h_paper, h_glob), "paper": h_paper, "element": h_elem, "global": h_glob}[rule]
    return StableStep(paper=h_paper, element=h_elem, global_=h_glob, used=used, min_distance=l_min,
                      rule=rule)


def thermal_stable_step(problem: Problem, x: np.ndarray, dV0: np.ndarray) -> float:
    """Forward-Euler stable step 2/max_e λ_e(C_e⁻¹ K_e) (s), element bound with lumped capacity
    ρ₀c_p dV₀/3 per vertex."""
    grads, areas = element_gradients(x, problem.triangles)
    Ke = element_conductivity(grads, areas, problem.material.conductivity)
    ce = problem.material.rho_cp * dV0 / 3.0
    lam = np.linalg.eigvalsh(Ke / ce[:, None, None])[:, -1]
    return 2.0 / float(lam.max()) if lam.max() > 0 else np.inf
