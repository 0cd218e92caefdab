"""The compiled element loops of the per-step operators equal the scikit-fem forms (their definition).

Every comparison is on a distorted unstructured-looking mesh, deformed by a non-affine map, with
random per-element data, to round-off: rtol 1e-12 of the largest entry. A nodal entry is a sum of
at most 8 element contributions of a few flops each, so kernel and form differ by a few tens of ε
(≈1e-14) in the order of summation; 1e-12 leaves two digits of margin and still fails on any
wrong factor, sign, area or gradient (those are O(1) errors).
"""

import numpy as np
import pytest
from skfem import MeshTri

from pfem_skfem.fem import forms, kinematics
from pfem_skfem.fem import volumetric_load

RTOL = 1e-12


@pytest.fixture(scope="module")
def distorted(distorted_deformation):
    # the distorted mesh of conftest and a non-affine, finite deformation of the reference
    X, x, t = distorted_deformation
    rng = np.random.default_rng(7)
    return X, x, t, rng


def _close(a, b):
    scale = np.max(np.abs(b))
    assert np.max(np.abs(a - b)) <= RTOL * scale


def _mesh(x, t):
    return MeshTri(x.T.copy(), t.T.copy(), sort_t=False)


def test_gradients_and_areas(distorted):
    X, x, t, _ = distorted
    grads, areas = kinematics.element_gradients(x, t)
    # P1 gradients sum to zero and reproduce ∇x = I
    np.testing.assert_allclose(grads.sum(axis=1), 0.0, atol=1e-12)
    ident = np.einsum("eai,eaj->eij", x[t], grads)
    np.testing.assert_allclose(ident, np.broadcast_to(np.eye(2), ident.shape), atol=1e-12)
    mesh = _mesh(x, t)
    from skfem import Basis, ElementTriP0
    b0 = Basis(mesh, ElementTriP0())
    _close(areas, b0.dx.sum(axis=1))
    assert np.all(areas > 0)


def test_relative_deformation_gradient_is_exact_for_affine_maps(distorted):
    X, _, t, rng = distorted
    A = np.array([[1.2, 0.3], [-0.1, 0.9]])
    c = np.array([0.4, -0.2])
    x = X @ A.T + c
    grads, _ = kinematics.element_gradients(X, t)
    f = kinematics.relative_deformation_gradient(grads, x, t)
    np.testing.assert_allclose(f, np.broadcast_to(A, f.shape), atol=1e-13)


def test_internal_force_equals_form(distorted):
    X, x, t, rng = distorted
    sigma = rng.normal(scale=300.0, size=(t.shape[0], 4))
    grads, areas = kinematics.element_gradients(x, t)
    fast = kinematics.internal_force(grads, areas, t, sigma, x.shape[0]).reshape(-1)
    # the form on the reference mesh with F, which is also the form on the deformed mesh
    bases = forms.build_bases(_mesh(X, t))
    F = kinematics.relative_deformation_gradient(kinematics.element_gradients(X, t)[0], x, t)
    _close(fast, forms.internal_force(bases, sigma, F=F))
    _close(fast, forms.internal_force(forms.build_bases(_mesh(x, t)), sigma))


def test_volumetric_load_equals_form(distorted):
    X, x, t, rng = distorted
    J = rng.uniform(0.95, 1.05, size=t.shape[0])
    _, areas = kinematics.element_gradients(x, t)
    dV0 = areas / J
    fast = volumetric_load(dV0, t, J, x.shape[0])
    _close(fast, forms.volumetric_force(forms.build_bases(_mesh(x, t)), J))


def test_heat_source_and_capacity_equal_forms(distorted):
    X, x, t, rng = distorted
    r = rng.uniform(0.0, 1e6, size=t.shape[0])
    _, areas = kinematics.element_gradients(x, t)
    bases = forms.build_bases(_mesh(x, t))
    _close(kinematics.nodal_scalar_load(areas, t, r, x.shape[0]), forms.heat_source(bases, r))
    _close(kinematics.nodal_scalar_load(areas, t, np.full(t.shape[0], 4.02), x.shape[0]),
           forms.lumped_heat_capacity(bases, 4.02))


def test_lumped_mass_equals_form(distorted):
    """The Lagrangian lumped mass ρ dV₀/3 of both integrators equals the row-sum of the consistent
    mass form, on the current mesh and on the reference mesh with F (a J history per element)."""
    X, x, t, rng = distorted
    J = rng.uniform(0.9, 1.1, size=t.shape[0])
    _, areas = kinematics.element_gradients(x, t)
    fast = kinematics.lumped_mass(areas / J, t, 7.85e-9, x.shape[0])
    _close(fast, forms.lumped_mass(forms.build_bases(_mesh(x, t)), 7.85e-9 / J)[1])
    F = kinematics.relative_deformation_gradient(kinematics.element_gradients(X, t)[0], x, t)
    _close(fast, forms.lumped_mass(forms.build_bases(_mesh(X, t)), 7.85e-9 / J, F)[1])
    _close(kinematics.lumped_mass(areas / J, t, 4.02, x.shape[0]),
           forms.lumped_heat_capacity(forms.build_bases(_mesh(X, t)), 4.02 / J, F))


def test_internal_force_loop_is_shared(distorted):
    """internal_force_into (used by the fused explicit node pass) writes what internal_force returns,
    whatever the output array held before."""
    X, x, t, rng = distorted
    sigma = rng.normal(scale=300.0, size=(t.shape[0], 4))
    grads, areas = kinematics.element_gradients(x, t)
    out = rng.normal(size=(x.shape[0], 2))
    kinematics.internal_force_into(grads, areas, t, sigma, out)
    np.testing.assert_array_equal(out, kinematics.internal_force(grads, areas, t, sigma, x.shape[0]))


def test_conduction_product_equals_form(distorted):
    X, x, t, rng = distorted
    T = rng.uniform(293.0, 900.0, size=x.shape[0])
    grads, areas = kinematics.element_gradients(x, t)
    fast = kinematics.conduction_product(grads, areas, t, 50.0, T)
    _close(fast, forms.conductivity(forms.build_bases(_mesh(x, t)), 50.0) @ T)


def test_volume_ratio_from_pressure_inverts_the_constitutive_pressure():
    from pfem_skfem.fem import volume_ratio_from_pressure
    kappa = 167083.0
    p = np.array([-3000.0, -10.0, 0.0, 5.0, 2500.0])
    J = volume_ratio_from_pressure(p, kappa)
    np.testing.assert_allclose(kappa * np.log(J) / J, p, rtol=1e-12, atol=1e-9)
    with pytest.raises(ValueError, match="beyond"):
        volume_ratio_from_pressure(np.array([kappa]), kappa)


def test_compose_equals_einsum_bit_for_bit():
    """kinematics.compose (f = F F_n⁻¹ of the implicit residual, written out per entry) is the
    einsum it replaced, to the bit (the same two products and one sum per entry)."""
    rng = np.random.default_rng(8)
    A, B = rng.normal(size=(2, 5000, 2, 2))
    assert np.array_equal(kinematics.compose(A, B), np.einsum("eij,ejk->eik", A, B))


def test_inverse_2x2_equals_lapack_inverse(distorted):
    # the relative deformation gradients of the distorted mesh (det F > 0, condition numbers up to
    # a few): the adjugate formula and LAPACK's LU differ by a few ε of the entries; F F⁻¹ = I
    X, x, t, _ = distorted
    grads_X, _ = kinematics.element_gradients(X, t)
    F = kinematics.relative_deformation_gradient(grads_X, x, t)
    Finv = kinematics.inverse_2x2(F)
    ref = np.linalg.inv(F)
    assert np.max(np.abs(Finv - ref)) <= 1e-13 * np.max(np.abs(ref))
    assert np.max(np.abs(kinematics.compose(F, Finv) - np.eye(2))) <= 1e-13
    # a rotation by 90° and a stretch: the closed form, exactly
    R = np.array([[[0.0, -2.0], [0.5, 0.0]]])
    assert np.array_equal(kinematics.inverse_2x2(R), np.array([[[0.0, 2.0], [-0.5, 0.0]]]))


def test_step_deformation_gradients_equal_the_separate_passes_bit_for_bit(distorted):
    X, x, t, rng = distorted
    grads_X, _ = kinematics.element_gradients(X, t)
    F_n_inv = np.linalg.inv(np.eye(2) + 0.1 * rng.normal(size=(t.shape[0], 2, 2)))
    F, f, bad = kinematics.step_deformation_gradients(grads_X, x, t, F_n_inv)
    F_ref = kinematics.relative_deformation_gradient(grads_X, x, t)
    assert np.array_equal(F, F_ref)
    assert np.array_equal(f, kinematics.compose(F_ref, F_n_inv))
    assert bad == 0
    # an element turned inside out (its vertex a moved across the opposite edge, to the fourth
    # vertex of the parallelogram: det F < 0) is counted, and only it
    a, b, c = t[0]
    xx = x.copy()
    xx[a] = x[b] + x[c] - x[a]
    F_bad = kinematics.relative_deformation_gradient(grads_X, xx, t)
    n_bad = int(np.sum(~(F_bad[:, 0, 0] * F_bad[:, 1, 1] - F_bad[:, 0, 1] * F_bad[:, 1, 0] > 0)))
    assert n_bad >= 1
    assert kinematics.step_deformation_gradients(grads_X, xx, t, F_n_inv)[2] == n_bad
