r"""Convergence rates of the mixed u–p element (P1/P1 + PPP) on a manufactured solution.

The element of the cut, assembled from the package's scikit-fem forms (``pfem_skfem/fem/forms.py``:
:func:`~pfem_skfem.fem.forms.material_stiffness` with the deviatoric moduli,
:func:`~pfem_skfem.fem.forms.up_coupling`, :func:`~pfem_skfem.fem.forms.pu_coupling`,
:func:`~pfem_skfem.fem.forms.pressure_mass` and the Dohrmann–Bochev polynomial pressure projection
:func:`~pfem_skfem.fem.forms.stabilization_matrix`), for small-strain plane-strain linear elasticity
(F = I, J = 1) on the unit square:

.. math::

    \int 2G\,\mathrm{dev}\,\varepsilon(u) : \varepsilon(v) + p\,\mathrm{div}\,v = \int b \cdot v, \qquad
    \int q\,\mathrm{div}\,u - \frac{1}{\kappa}\int q\,p - \frac{1}{G}\int (q - \tilde q)(p - \tilde p) = 0,

with ``~`` the element mean. The manufactured solution is a divergence-free field plus a gradient
scaled so that the pressure stays of the order of the shear stress at any ν,

.. math::

    u = \mathrm{curl}\,\frac{\sin\pi x \sin\pi y}{\pi} + \beta\,\nabla(\sin\pi x \sin\pi y),
    \quad \beta = \frac{G}{\pi\kappa}, \qquad p = \kappa\,\mathrm{div}\,u = -2\pi G \sin\pi x \sin\pi y,

the body force ``b = −G Δu − (G + λ) ∇ div u = 2π²G u + 2π²β(G + λ) ∇φ`` (both parts of u are
eigenfunctions of the Laplacian) and the Dirichlet data ``u`` on the whole boundary. E = 1, units
irrelevant. On each mesh the L² errors of u and p and the H¹ seminorm error of u are integrated
with a 4th-order rule, and, as in scikit-fem's ``tests/test_convergence.py``, the rate is the slope
of ``np.polyfit(np.log(h), np.log(err), 1)`` (h = longest edge), asserted within ±0.1.

Theory (Dohrmann & Bochev 2004; Bochev, Dohrmann & Gunzburger 2006): ‖u − u_h‖₁ = O(h),
‖u − u_h‖₀ = O(h²) and ‖p − p_h‖₀ = O(h), uniformly in κ (no locking). Measured slopes (this file):

================================  ==========  ==========  ==========
case (levels)                     u, L²       u, H¹       p, L²
================================  ==========  ==========  ==========
ν = 0.3, structured (2–5)         1.99        1.00        1.70
ν = 0.4999, structured (2–5)      1.98        1.00        1.59
ν = 0.4999, perturbed (3–6)       2.03        1.02        1.08
================================  ==========  ==========  ==========

The displacement rates are the theory's at both ν, which is what the mixed element is for (P1
alone locks at ν = 0.4999: ``validation/analytic/cook_membrane.py``). The pressure is
superconvergent on the structured meshes (``MeshTri.init_symmetric`` refined: local rates 1.78,
1.71, 1.63 at ν = 0.3 and 1.63, 1.59, 1.56 at ν = 0.4999, falling towards 1.5; the union-jack
``MeshTri()`` and ``init_sqsymmetric`` families give 1.6–1.65 as well), a property of the mesh's
symmetry that no estimate predicts, so there only the theory's lower bound (slope ≥ 1 − 0.1) is
asserted. On the same meshes with every interior node moved at random by up to 0.15 h (a seeded
perturbation per level) the structure is gone and the pressure converges at the theory's rate, 1
± 0.1 (local rates 1.17, 0.98, 1.13; 1.07 over the same levels at ν = 0.3, not run here to keep the
file under 20 s).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from scipy import sparse
from scipy.sparse.linalg import spsolve
from skfem import Basis, Functional, LinearForm, MeshTri, asm

from pfem_skfem.fem import forms

PI = np.pi
E = 1.0
INTORDER = 4   # quadrature of the load and of the errors (the solution is smooth)
PERTURBATION = 0.15   # interior nodes of a "perturbed" mesh move by up to this fraction of h


# --------------------------------------------------------------------------- manufactured solution
class Manufactured:
    """The exact u, ∇u, p and body force b of the module docstring for Poisson's ratio ``nu``."""

    def __init__(self, nu: float):
        self.G = E / (2.0 * (1.0 + nu))
        self.lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
        self.kappa = self.lam + 2.0 * self.G / 3.0
        self.beta = self.G / (PI * self.kappa)

    def grad_phi(self, x, y):
        return PI * np.array([np.cos(PI * x) * np.sin(PI * y), np.sin(PI * x) * np.cos(PI * y)])

    def u(self, x, y):
        curl = np.array([np.sin(PI * x) * np.cos(PI * y), -np.cos(PI * x) * np.sin(PI * y)])
        return curl + self.beta * self.grad_phi(x, y)

    def grad_u(self, x, y):
        """(2, 2, ...): ∂u_i/∂x_j."""
        ss, cc = np.sin(PI * x) * np.sin(PI * y), np.cos(PI * x) * np.cos(PI * y)
        curl = PI * np.array([[cc, -ss], [ss, -cc]])
        hessian = PI ** 2 * np.array([[-ss, cc], [cc, -ss]])
        return curl + self.beta * hessian

    def p(self, x, y):
        return -2.0 * PI ** 2 * self.kappa * self.beta * np.sin(PI * x) * np.sin(PI * y)

    def body_force(self, x, y):
        return 2.0 * PI ** 2 * (self.G * self.u(x, y) + (self.G + self.lam) * self.beta * self.grad_phi(x, y))


# ---------------------------------------------------------------------------------------- meshes
def unit_square(level: int, family: str) -> MeshTri:
    """``MeshTri.init_symmetric()`` refined ``level`` times; ``"perturbed"``: its interior nodes
    moved at random (seed = level) by up to :data:`PERTURBATION` h."""
    mesh = MeshTri.init_symmetric().refined(level)
    if family == "perturbed":
        p = mesh.p.copy()
        inner = np.setdiff1d(np.arange(p.shape[1]), mesh.boundary_nodes())
        rng = np.random.default_rng(level)
        p[:, inner] += PERTURBATION * mesh.param() * rng.uniform(-1.0, 1.0, (2, inner.size))
        mesh = MeshTri(p, mesh.t)
    return mesh


# ---------------------------------------------------------------------------------- solve, errors
def solve(mesh: MeshTri, exact: Manufactured):
    """Nodal displacement DOFs (skfem vector order) and nodal pressures of the mixed element."""
    bases = forms.build_bases(mesh)
    G, ne, nn = exact.G, mesh.t.shape[1], mesh.p.shape[1]
    deviatoric = np.array([[4 * G / 3, -2 * G / 3, 0], [-2 * G / 3, 4 * G / 3, 0], [0, 0, G]])
    K = forms.material_stiffness(bases, np.broadcast_to(deviatoric, (ne, 3, 3)))
    Mpp = forms.pressure_mass(bases, exact.kappa, J=1.0) + forms.stabilization_matrix(bases, G, J=1.0)
    A = sparse.bmat([[K, forms.up_coupling(bases)], [forms.pu_coupling(bases, J=1.0), -Mpp]], format="csr")

    @LinearForm
    def load(v, w):
        b = exact.body_force(*w.x)
        return b[0] * v[0] + b[1] * v[1]

    rhs = np.concatenate([asm(load, Basis(mesh, bases.u.elem, intorder=INTORDER)), np.zeros(nn)])
    boundary = mesh.boundary_nodes()
    fixed = bases.u.nodal_dofs[:, boundary].ravel()
    x = np.zeros(A.shape[0])
    x[fixed] = exact.u(*mesh.p[:, boundary]).ravel()
    free = np.setdiff1d(np.arange(A.shape[0]), fixed)
    x[free] = spsolve(A[free][:, free].tocsc(), rhs[free] - A[free][:, fixed] @ x[fixed])
    return x[:K.shape[0]], x[K.shape[0]:]


@functools.cache
def errors(nu: float, family: str, levels: tuple[int, ...]) -> dict[str, np.ndarray]:
    """h and the errors ‖u − u_h‖₀, |u − u_h|₁, ‖p − p_h‖₀ on each level."""
    exact = Manufactured(nu)

    @Functional
    def u_l2(w):
        e = w.uh - exact.u(*w.x)
        return e[0] ** 2 + e[1] ** 2

    @Functional
    def u_h1(w):
        return ((w.uh.grad - exact.grad_u(*w.x)) ** 2).sum(axis=(0, 1))

    @Functional
    def p_l2(w):
        return (w.ph - exact.p(*w.x)) ** 2

    out = {k: [] for k in ("h", "u_l2", "u_h1", "p_l2")}
    for level in levels:
        mesh = unit_square(level, family)
        uh, ph = solve(mesh, exact)
        bu = Basis(mesh, forms.build_bases(mesh).u.elem, intorder=INTORDER)
        bp = Basis(mesh, forms.build_bases(mesh).s.elem, intorder=INTORDER)
        out["h"].append(mesh.param())
        out["u_l2"].append(np.sqrt(u_l2.assemble(bu, uh=bu.interpolate(uh))))
        out["u_h1"].append(np.sqrt(u_h1.assemble(bu, uh=bu.interpolate(uh))))
        out["p_l2"].append(np.sqrt(p_l2.assemble(bp, ph=bp.interpolate(ph))))
    return {k: np.array(v) for k, v in out.items()}


def rate(h: np.ndarray, err: np.ndarray) -> float:
    """Slope of log(err) against log(h), scikit-fem's convergence test."""
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


# ------------------------------------------------------------------------------------ the cases
class TestStructuredCompressible:
    """ν = 0.3 on ``MeshTri.init_symmetric()`` refined 2–5 times (h = 1/4 … 1/32)."""

    nu, family, levels = 0.3, "symmetric", (2, 3, 4, 5)
    #: the theory's rates (``None``: the pressure's 1 is only a lower bound on these meshes)
    rate_u_l2, rate_u_h1, rate_p_l2 = 2.0, 1.0, None

    def _rate(self, quantity):
        e = errors(self.nu, self.family, self.levels)
        return rate(e["h"], e[quantity])

    def test_displacement_l2(self):
        assert self._rate("u_l2") == pytest.approx(self.rate_u_l2, abs=0.1)

    def test_displacement_h1_seminorm(self):
        assert self._rate("u_h1") == pytest.approx(self.rate_u_h1, abs=0.1)

    def test_pressure_l2(self):
        if self.rate_p_l2 is None:
            assert self._rate("p_l2") >= 1.0 - 0.1   # superconvergent here (1.6-1.7): the bound only
        else:
            assert self._rate("p_l2") == pytest.approx(self.rate_p_l2, abs=0.1)


class TestStructuredNearlyIncompressible(TestStructuredCompressible):
    """ν = 0.4999 (κ/G ≈ 1.7e4) on the same meshes: no locking, the same displacement rates."""

    nu = 0.4999


class TestPerturbedNearlyIncompressible(TestStructuredCompressible):
    """ν = 0.4999 on the structured meshes with their interior nodes perturbed, refined 3–6 times:
    the pressure at the theory's rate 1."""

    nu, family, levels = 0.4999, "perturbed", (3, 4, 5, 6)
    rate_p_l2 = 1.0
