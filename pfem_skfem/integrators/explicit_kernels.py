"""Fused compiled passes of one explicit step (:class:`pfem_skfem.integrators.explicit.ExplicitIntegrator`,
``assembly="kernels"``).

One step is: predictor, element pass (gradients, f, then the return mapping of
:mod:`pfem_skfem.material.radial_return_kernel`, pressure load share), the pressure solve (scipy), node pass
(stress, internal force, acceleration, velocity), heat and energy. Each pass writes into arrays the
integrator allocates once per mesh. The operators inside them are not copies: the gradients, the
internal force, the scalar loads and the conduction product are the element loops of
:mod:`pfem_skfem.fem.kinematics` (``gradients_into``, ``internal_force_into``, ``scalar_load_into``,
``conduction_into``), each proven equal to its scikit-fem form in ``tests/test_kinematics.py``.
Scatters to nodes are serial loops in element order (race-free and reproducible).
"""

from __future__ import annotations

import numba
import numpy as np

from ..fem import conduction_into, gradients_into, internal_force_into, scalar_load_into
from ..material import homologous, jc_arguments
from ..material.return_mapping import mixed_cauchy_row

__all__ = [
    "explicit_predictor", "explicit_kinematics_pass", "scatter_thirds", "explicit_node_pass",
    "explicit_heat_update", "explicit_energy_pass", "explicit_contact_apply",
]


@numba.njit(cache=True)
def explicit_predictor(x_n, v, a, h, dir_dofs, v_dir, x_out, v_half_out):
    """x_{n+1} = x_n + h v_n + h²/2 a_n (Eq. 70), prescribed DOFs x_n + h v_D; v_n + h/2 a_n."""
    xf, xnf, vf, af, vhf = x_out.reshape(-1), x_n.reshape(-1), v.reshape(-1), a.reshape(-1), \
        v_half_out.reshape(-1)
    hh = 0.5 * h * h
    hv = 0.5 * h
    for i in range(xf.shape[0]):
        xf[i] = xnf[i] + h * vf[i] + hh * af[i]
        vhf[i] = vf[i] + hv * af[i]
    for k in range(dir_dofs.shape[0]):
        d = dir_dofs[k]
        xf[d] = xnf[d] + h * v_dir[k]


@numba.njit(cache=True, error_model="numpy", inline="always")
def _gradients_n(e, x_n, t):
    """The six shape-function gradients of element e on x_n (the formula of ``gradients_into``)."""
    a, b, c = t[e, 0], t[e, 1], t[e, 2]
    x0, y0, x1, y1, x2, y2 = x_n[a, 0], x_n[a, 1], x_n[b, 0], x_n[b, 1], x_n[c, 0], x_n[c, 1]
    inv = 1.0 / ((x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0))
    return ((y1 - y2) * inv, (x2 - x1) * inv, (y2 - y0) * inv, (x0 - x2) * inv,
            (y0 - y1) * inv, (x1 - x0) * inv)


@numba.njit(cache=True, error_model="numpy")
def _kinematics_element(e, g00, g01, g10, g11, g20, g21, x_new, t, T_nodal, eps_n, J_n, prm, grads,
                        areas, f4, det, J_out, theta, eps0):
    a, b, c = t[e, 0], t[e, 1], t[e, 2]
    # gradients on x_{n+1} (kept for the force and heat passes); g are those on x_n (for f)
    area = gradients_into(x_new[a, 0], x_new[a, 1], x_new[b, 0], x_new[b, 1], x_new[c, 0],
                          x_new[c, 1], grads[e])
    areas[e] = area
    # f_ij = Σ_a x_{n+1, a i} ∂N_a/∂x_{n, j} (relative_deformation_gradient)
    f11 = x_new[a, 0] * g00 + x_new[b, 0] * g10 + x_new[c, 0] * g20
    f12 = x_new[a, 0] * g01 + x_new[b, 0] * g11 + x_new[c, 0] * g21
    f21 = x_new[a, 1] * g00 + x_new[b, 1] * g10 + x_new[c, 1] * g20
    f22 = x_new[a, 1] * g01 + x_new[b, 1] * g11 + x_new[c, 1] * g21
    f4[e, 0], f4[e, 1], f4[e, 2], f4[e, 3] = f11, f12, f21, f22
    d = f11 * f22 - f12 * f21
    det[e] = d
    J_out[e] = J_n[e] * d
    # centroid temperature θ_n (mean of the vertices), then the law's own θ* clamp and ε argument
    T = (T_nodal[a] + T_nodal[b] + T_nodal[c]) / 3.0
    theta[e] = homologous(T, prm)
    eps0[e] = jc_arguments(eps_n[e], 0.0, prm)[0]
    status = 0
    if not (T > 0.0 and T < np.inf):
        status = 2
    if not area > 0.0:
        status = 1
    return status


@numba.njit(cache=True)
def explicit_kinematics_pass(x_n, x_new, t, T_nodal, eps_n, J_n, prm, grads, areas, f4,
                             det, J_out, theta, eps0, grads_n):
    """Element pass of the explicit step before the return mapping: gradients and signed areas on
    x_{n+1}, f = ∂x_{n+1}/∂x_n as [f11, f12, f21, f22], det f, J_{n+1} = det f J_n, the clamped
    homologous centroid temperature θ* and max(ēᵖ_n, 0) (the inputs of
    :class:`pfem_skfem.material.ReturnMappingWorkspace`, whose packed parameters ``prm`` it takes).
    ``grads_n`` (nelem, 3, 2): the gradients on x_n if the caller kept them from the last step
    (one inverse per element instead of two), or an empty (0, 3, 2) array.
    Returns (inverted elements, elements with a non-finite or non-positive temperature)."""
    inverted = 0
    bad_T = 0
    given = grads_n.shape[0] > 0
    for e in range(t.shape[0]):
        if given:
            g00, g01 = grads_n[e, 0, 0], grads_n[e, 0, 1]
            g10, g11 = grads_n[e, 1, 0], grads_n[e, 1, 1]
            g20, g21 = grads_n[e, 2, 0], grads_n[e, 2, 1]
        else:
            g00, g01, g10, g11, g20, g21 = _gradients_n(e, x_n, t)
        st = _kinematics_element(e, g00, g01, g10, g11, g20, g21, x_new, t, T_nodal, eps_n, J_n,
                                 prm, grads, areas, f4, det, J_out, theta, eps0)
        inverted += st == 1
        bad_T += st == 2
    return inverted, bad_T


@numba.njit(cache=True)
def scatter_thirds(share, t, out):
    """out_a = Σ_e∋a share_e (each vertex of element e takes ``share[e]``), in element order."""
    out[:] = 0.0
    for e in range(t.shape[0]):
        s = share[e]
        for a in range(3):
            out[t[e, a]] += s


@numba.njit(cache=True, inline="always")
def mixed_cauchy_stress(t, s_dev, J, p_nodal, sigma):
    """The Cauchy stress of the mixed and nodal-pressure elements, σ = s/J + p̄ 1 with p̄ the
    centroid value of the nodal pressure (MPa), into ``sigma`` (nelem, 4), by the law's one
    statement (:func:`pfem_skfem.material.return_mapping.mixed_cauchy_row`; the single-step and the
    subcycled explicit passes use this)."""
    for e in range(t.shape[0]):
        pe = (p_nodal[t[e, 0]] + p_nodal[t[e, 1]] + p_nodal[t[e, 2]]) / 3.0
        mixed_cauchy_row(s_dev, J[e], pe, sigma, e)


@numba.njit(cache=True)
def explicit_node_pass(grads, areas, t, s_dev, J, p_nodal, mixed, mass, body_force, v_half, dir_dofs,
                       v_dir, h, sigma, f_int, a_out, v_out):
    """Mixed Cauchy stress σ = s/J + p̄ 1 (p̄ the centroid value of the nodal pressure; irreducible:
    ``sigma`` already holds τ/J), internal force P_u (:func:`~pfem_skfem.fem.kinematics.internal_force_into`),
    acceleration a = M_L⁻¹ (f_ext − P_u) (Eq. 72, zero on prescribed DOFs; f_ext = M_L b with
    ``body_force`` b per node (nnodes, 2), the weight per unit of the lumped mass) and
    v = v_half + h/2 a (Eq. 73, prescribed DOFs ``v_dir``)."""
    if mixed:
        mixed_cauchy_stress(t, s_dev, J, p_nodal, sigma)
    internal_force_into(grads, areas, t, sigma, f_int)
    hv = 0.5 * h
    for i in range(mass.shape[0]):
        m = mass[i]
        for k in range(2):
            a_out[i, k] = (m * body_force[i, k] - f_int[i, k]) / m
    af, vf, vhf = a_out.reshape(-1), v_out.reshape(-1), v_half.reshape(-1)
    for k in range(dir_dofs.shape[0]):
        af[dir_dofs[k]] = 0.0
    for i in range(vf.shape[0]):
        vf[i] = vhf[i] + hv * af[i]
    for k in range(dir_dofs.shape[0]):
        vf[dir_dofs[k]] = v_dir[k]


@numba.njit(cache=True)
def explicit_heat_update(grads, areas, t, heat_source, conductivity, T, dt, capacity, fixed,
                         fixed_values, load, cond, T_out):
    """Forward Euler θ_{n+1} = θ_n + h M_L⁻¹ (∫ N r dv − K_θ θ_n) (Eq. 75), in the order of
    :meth:`pfem_skfem.integrators.thermal.ExplicitHeat.step` (the load, then the conduction product,
    with the same element loops)."""
    scalar_load_into(areas, t, heat_source, load)
    conduction_into(grads, areas, t, conductivity, T, cond)
    for i in range(T.shape[0]):
        T_out[i] = T[i] + dt * (load[i] - cond[i]) / capacity[i]
    for k in range(fixed.shape[0]):
        T_out[fixed[k]] = fixed_values[k]


@numba.njit(cache=True)
def explicit_energy_pass(x_new, x_n, u_n, f_int, f_int_prev, f_ext, f_ext_prev, dir_dofs, mass_free,
                         v, p, u_out):
    """u_{n+1} = u_n + (x_{n+1} − x_n); f_ext ← f_ext with the support reactions (f_int at the
    prescribed DOFs); work increments ½Δu·(f_int,n + f_int,n+1), ½Δu·(f_ext,n + f_ext,n+1), the
    kinetic energy of the free DOFs and whether x, v, p are finite.
    Returns (ΔW_int, ΔW_ext, KE, finite)."""
    xf, xnf, uf, uo = x_new.reshape(-1), x_n.reshape(-1), u_n.reshape(-1), u_out.reshape(-1)
    fi, fip, fe, fep, vf = f_int.reshape(-1), f_int_prev.reshape(-1), f_ext.reshape(-1), \
        f_ext_prev.reshape(-1), v.reshape(-1)
    for k in range(dir_dofs.shape[0]):
        fe[dir_dofs[k]] = fi[dir_dofs[k]]
    w_int = 0.0
    w_ext = 0.0
    ke = 0.0
    finite = True
    for i in range(xf.shape[0]):
        du = xf[i] - xnf[i]
        uo[i] = uf[i] + du
        w_int += du * (fip[i] + fi[i])
        w_ext += du * (fep[i] + fe[i])
        ke += mass_free[i] * vf[i] * vf[i]
        if not (np.isfinite(xf[i]) and np.isfinite(vf[i])):
            finite = False
    for i in range(p.shape[0]):
        if not np.isfinite(p[i]):
            finite = False
    return 0.5 * w_int, 0.5 * w_ext, 0.5 * ke, finite


@numba.njit(cache=True)
def explicit_contact_apply(a_corr, dir_dofs, mass, mass_free, v_n, h, x_new, v_half, force_out):
    """Apply the contact correction a_corr (zeroed on the prescribed DOFs, in place) to the
    prediction: x_{n+1} += h² a_corr, v_{n+½} += h a_corr (in place), the contact force m a_corr
    into ``force_out``; return the kinetic energy ½ Σ m_free (v_n + h/2 a_corr)² of the state n
    (the energy balance's, :meth:`ExplicitIntegrator._contact`)."""
    af = a_corr.reshape(-1)
    for k in range(dir_dofs.shape[0]):
        af[dir_dofs[k]] = 0.0
    hh = h * h
    hv = 0.5 * h
    ke = 0.0
    for i in range(mass.shape[0]):
        m = mass[i]
        for k in range(2):
            a = a_corr[i, k]
            force_out[i, k] = m * a
            x_new[i, k] = x_new[i, k] + hh * a
            v_half[i, k] = v_half[i, k] + h * a
            w = v_n[i, k] + hv * a
            ke += mass_free[2 * i + k] * w * w
    return 0.5 * ke
