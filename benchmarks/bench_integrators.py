"""Benchmark of one explicit step (``assembly="kernels"`` vs ``"forms"``) and of the implicit step.

Issue 3, item 5 ("hot path"): the explicit step of the paper's 1 m/s case runs ~2.2 million times,
target ≤ 0.5 ms on a ~5,700-node / ~11,000-triangle mesh. The problem: a 2 × 0.5 mm AISI 4340
block (``meshes.rectangle(..., diagonal="crossed")``, 105 × 26 cells = 5,592 nodes, 10,920
triangles), mixed u–p with PPP, thermal on, rate-dependent Johnson–Cook, compressed between sticking
platens (the top one moving down at 10 m/s after a smooth ramp), left edge a symmetry plane, material pre-strained to ēᵖ = 2e-3 (see :func:`build`). The kernels path is run from rest until about half of the elements yield in a step;
every timing starts from that state. Reported (median of repeats, after numba warm-up):

* ms per explicit step, kernels (the compiled passes) and forms (every operator through scikit-fem);
* the split of both paths: kinematics + return mapping, pressure solve, stress + internal force +
  acceleration, heat, rest (predictor, energy balance, state);
* the pressure solve (M_p + M_stab) p = F_vol by the once-per-mesh sparse LU against warm-started
  CG (scipy.sparse.linalg.cg, x0 = the previous pressure, rtol 1e-10) with Jacobi and ILU;
* the implicit scheme as it is (ImplicitIntegrator.advance): ms per step and per Newton iteration.

Run as::

    python benchmarks/bench_integrators.py [--repeats 30] [--implicit-steps 3] [--no-implicit]
"""

import argparse
import time

import numpy as np
import scipy.sparse.linalg as spla

from pfem_skfem.integrators import explicit, explicit_kernels as kernels, implicit
from pfem_skfem.fem import forms, kinematics
from pfem_skfem.pfem import clouds as meshes
from pfem_skfem.material import AISI_4340
from pfem_skfem.material import mixed_cauchy, return_mapping
from pfem_skfem.fem import Dirichlet, Problem, State
from pfem_skfem.material import SIGMA_NONE


def build(nx=105, ny=26, V=1.0e4, ramp=2e-8, prestrain=2e-3):
    """Mesh, problem and the initial state of the punch benchmark (V in mm/s)."""
    points, tri = meshes.rectangle(2.0, 0.5, nx, ny, diagonal="crossed")
    bottom = meshes.edge_nodes(points, "bottom")
    left = meshes.edge_nodes(points, "left")
    top = meshes.edge_nodes(points, "top")
    punch = top

    def v_punch(t):
        r = np.clip(t / ramp, 0.0, 1.0)
        return -V * r * r * (3.0 - 2.0 * r)

    bcs = (Dirichlet(bottom, 0, 0.0), Dirichlet(bottom, 1, 0.0), Dirichlet(left, 0, 0.0),
           Dirichlet(punch, 0, 0.0), Dirichlet(punch, 1, v_punch))
    prob = Problem(tri, AISI_4340, formulation="mixed", thermal=True, rate_dependent=True,
                   dirichlet=bcs)
    s0 = State.initial(points, tri.shape[0], 293.0)
    # stress-free but pre-strained (ēᵖ = 2e-3), so the timing measures hardened material rather than
    # the first-yield iterations of virgin points
    s0.material.eps_p[:] = prestrain
    return points, tri, prob, s0


def load_until_plastic(prob, s0, dt, fraction=0.5, max_steps=20000):
    """Fast-path steps from rest until ``fraction`` of the elements yield in one step."""
    stepper = explicit.ExplicitIntegrator(prob, s0, dt)
    s = s0
    for _ in range(max_steps):
        s = stepper.step(s)
        if np.mean(s.eps_p_rate > 0.0) >= fraction:
            break
    return s


def median_ms(times):
    return 1e3 * float(np.median(times))


def min_ms(times):
    return 1e3 * float(np.min(times))


def time_steps(prob, s, dt, n, **kw):
    """Per-step wall times of n consecutive steps from s (a new integrator, as after a remesh)."""
    stepper = explicit.ExplicitIntegrator(prob, s, dt, **kw)
    stepper.step(s)                       # warm-up (numba compiled code is cached on disk)
    out = []
    cur = s
    for _ in range(n):
        t0 = time.perf_counter()
        cur = stepper.step(cur)
        out.append(time.perf_counter() - t0)
    return out, stepper, cur


def repeat_ms(fn, n):
    fn()
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return median_ms(out)


def split_kernels(prob, s, dt, n):
    """Per-pass times of the kernels step on the state s (the passes of ExplicitIntegrator._step_kernels)."""
    st = explicit.ExplicitIntegrator(prob, s, dt)
    st.step(s)
    x_new = np.empty_like(s.x)
    kernels.explicit_predictor(s.x, s.v, s.a, dt, st._dir_dofs,
                               np.asarray(prob.dirichlet_velocity(s.t + 0.5 * dt)), x_new, st._v_half)
    ne, nn = prob.nelem, st.nnodes
    be, eps = np.empty((ne, 4)), np.empty(ne)
    sigma, rate, heat, power = np.empty((ne, 4)), np.empty(ne), np.empty(ne), np.empty(ne)
    ms, rm, mat = s.material, st._rm, prob.material

    def element():
        kernels.explicit_kinematics_pass(s.x, x_new, prob.triangles, s.T, ms.eps_p, ms.J, rm.prm,
                                         st._grads, st._areas, rm.f4, rm.det, rm.J,
                                         rm.theta, rm.eps0, np.empty((0, 3, 2)))
        rm.run(ms.be_bar, ms.eps_p, dt, SIGMA_NONE, st._no_p, st.dV0, be, eps, st._s_dev, sigma, rate,
               heat, st._vol_share, power)
        kernels.scatter_thirds(st._vol_share, prob.triangles, st._f_vol)

    element()
    p_new = st.pressure.lu.solve(st._f_vol)
    f_int, a_new, v_new = np.empty((nn, 2)), np.empty((nn, 2)), np.empty((nn, 2))
    vd = np.asarray(prob.dirichlet_velocity(s.t + dt), dtype=float)

    def node():
        kernels.explicit_node_pass(st._grads, st._areas, prob.triangles, st._s_dev, rm.J, p_new, True,
                                   st.mass, st._body_force, st._v_half, st._dir_dofs, vd, dt, sigma,
                                   f_int, a_new, v_new)

    T_new = np.empty(nn)

    def heat_pass():
        kernels.explicit_heat_update(st._grads, st._areas, prob.triangles, heat,
                                     prob.material.conductivity, s.T, dt, st.heat.capacity,
                                     st._heat_fixed, st._heat_fixed_values, st._heat_load,
                                     st._heat_cond, T_new)

    return {"kinematics + return mapping": repeat_ms(element, n),
            "pressure solve (LU)": repeat_ms(lambda: st.pressure.lu.solve(st._f_vol), n),
            "stress + internal force + a, v": repeat_ms(node, n),
            "heat": repeat_ms(heat_pass, n)}


def split_forms(prob, s, dt, n):
    """Per-operator times of the forms step on the state s (the calls of _step_forms)."""
    st = explicit.ExplicitIntegrator(prob, s, dt, assembly="forms")
    t = prob.triangles
    x_new = s.x + dt * s.v + 0.5 * dt * dt * s.a

    def kin_rm():
        f = kinematics.relative_deformation_gradient(kinematics.element_gradients(s.x, t)[0], x_new, t)
        F = kinematics.relative_deformation_gradient(st._grads_X, x_new, t)
        return F, return_mapping(f, s.material, s.T[t].mean(axis=1), dt, prob.material,
                                 rate_dependent=prob.rate_dependent)

    F, rm = kin_rm()
    p_new = st.pressure.lu.solve(forms.volumetric_force(st.bases, rm.state.J, F))

    def force():
        sigma = mixed_cauchy(rm, p_new[t].mean(axis=1))
        f_int = forms.internal_force(st.bases, sigma, F).reshape(-1, 2)
        return (st.mass[:, None] * prob.body_force[None, :] - f_int) / st.mass[:, None]

    return {"kinematics + return mapping": repeat_ms(kin_rm, n),
            "pressure solve (LU)": repeat_ms(
                lambda: st.pressure.lu.solve(forms.volumetric_force(st.bases, rm.state.J, F)), n),
            "stress + internal force + a, v": repeat_ms(force, n),
            "heat": repeat_ms(lambda: st.heat.step_forms(s.T, F, rm.heat_source, dt), n)}


def pressure_solvers(prob, s, dt, nsteps):
    """LU vs warm-started CG over a sequence of right-hand sides of consecutive steps."""
    st = explicit.ExplicitIntegrator(prob, s, dt)
    rhs, cur = [], s
    for _ in range(nsteps + 1):
        cur = st.step(cur)
        rhs.append(st._f_vol.copy())
    A = st.pressure.matrix.tocsr()
    lu = st.pressure.lu
    exact = [lu.solve(b) for b in rhs]
    jacobi = spla.LinearOperator(A.shape, matvec=lambda r, d=1.0 / A.diagonal(): d * r)
    ilu = spla.spilu(A.tocsc(), drop_tol=1e-4, fill_factor=5)
    ilu_op = spla.LinearOperator(A.shape, matvec=ilu.solve)
    rows = {}
    rows["LU as built (splu, COLAMD)"] = (
        repeat_ms(lambda: [lu.solve(b) for b in rhs[1:]], 5) / nsteps, 0.0, 0.0)
    t0 = time.perf_counter()
    lu_mmd = spla.splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A")
    factor_ms = 1e3 * (time.perf_counter() - t0)
    err = max(np.max(np.abs(lu_mmd.solve(b) - x)) / np.max(np.abs(x)) for b, x in zip(rhs, exact))
    rows[f"LU, MMD_AT_PLUS_A ({factor_ms:.0f} ms factor.)"] = (
        repeat_ms(lambda: [lu_mmd.solve(b) for b in rhs[1:]], 5) / nsteps, 0.0, err)
    for name, M in (("CG warm start, Jacobi", jacobi), ("CG warm start, ILU", ilu_op)):
        iters = []

        def run():
            iters.clear()
            err = 0.0
            for k in range(1, len(rhs)):
                count = [0]
                x, info = spla.cg(A, rhs[k], x0=exact[k - 1], rtol=1e-10, atol=0.0, M=M,
                                  callback=lambda xk: count.__setitem__(0, count[0] + 1))
                if info != 0:
                    raise RuntimeError(f"{name}: cg info {info}")
                iters.append(count[0])
                err = max(err, np.max(np.abs(x - exact[k])) / np.max(np.abs(exact[k])))
            return err

        err = run()
        rows[name] = (repeat_ms(run, 5) / nsteps, float(np.mean(iters)), err)
    return rows


def implicit_timing(prob, s, h, nsteps):
    """ImplicitIntegrator.advance as it is: ms per step and per Newton iteration."""
    t0 = time.perf_counter()
    stepper = implicit.ImplicitIntegrator(prob, s)
    setup = time.perf_counter() - t0
    per_step, iters = [], []
    cur = s
    for _ in range(nsteps):
        t0 = time.perf_counter()
        out = stepper.advance(cur, h)
        per_step.append(time.perf_counter() - t0)
        iters.append(sum(o.newton_iterations for o in out))
        cur = out[-1]
    return 1e3 * setup, per_step, iters


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--implicit-steps", type=int, default=3)
    ap.add_argument("--implicit-dt", type=float, default=4e-7,
                    help="implicit step (s); default 1/2500 mm at 1 m/s (paper Table 3)")
    ap.add_argument("--no-implicit", action="store_true")
    args = ap.parse_args(argv)

    points, tri, prob, s0 = build()
    dt = explicit.stable_time_step(prob, points).used
    t0 = time.perf_counter()
    s = load_until_plastic(prob, s0, dt)
    load_s = time.perf_counter() - t0
    plastic = float(np.mean(s.eps_p_rate > 0.0))
    print(f"mesh: {points.shape[0]} nodes, {tri.shape[0]} triangles; dt = {dt:.3e} s; "
          f"loaded in {s.step} kernels steps ({load_s:.1f} s): {plastic:.0%} of elements plastic, "
          f"max eps_p = {s.material.eps_p.max():.3g}, max T = {s.T.max():.1f} K")

    n = args.repeats
    rows = []
    for label, kw in (("kernels", dict()), ("forms", dict(assembly="forms"))):
        times, stepper, _ = time_steps(prob, s, dt, n if not kw else max(5, n // 3), **kw)
        rows.append((label, median_ms(times), min_ms(times)))
        if label == "kernels":
            print(f"last kernels step: {stepper._rm.n_plastic} plastic points, "
                  f"{stepper._rm.sweeps} Newton sweeps (iterations of the slowest point)")
    print("\nexplicit step (ms per step: median, min; the 2 cores are shared, min = least disturbed)")
    for label, ms, ms_min in rows:
        print(f"  {label:34s} {ms:8.3f} {ms_min:8.3f}")

    splits = {"kernels": split_kernels(prob, s, dt, n),
              "forms": split_forms(prob, s, dt, max(5, n // 3))}
    totals = {"kernels": rows[0][1], "forms": rows[1][1]}
    names = list(splits["forms"])
    print("\nsplit (median ms)                   " + "".join(f"{k:>15s}" for k in splits))
    for name in names:
        print(f"  {name:34s}" + "".join(f"{splits[k][name]:15.3f}" for k in splits))
    print(f"  {'rest (predictor, energy, state)':34s}"
          + "".join(f"{totals[k] - sum(splits[k].values()):15.3f}" for k in splits))
    print(f"  {'total step':34s}" + "".join(f"{totals[k]:15.3f}" for k in splits))

    print("\npressure solve over 20 consecutive steps (ms per solve, CG iterations, max rel. diff to LU)")
    for name, (ms, it, err) in pressure_solvers(prob, s, dt, 20).items():
        print(f"  {name:36s} {ms:8.3f} ms  {it:6.1f} it  {err:9.2e}")

    if not args.no_implicit:
        setup, per_step, iters = implicit_timing(prob, s, args.implicit_dt, args.implicit_steps)
        ms = median_ms(per_step)
        per_it = 1e3 * sum(per_step) / max(sum(iters), 1)
        print(f"\nimplicit (ImplicitIntegrator as it is, h = {args.implicit_dt:.1e} s): setup "
              f"{setup:.0f} ms; {ms:.0f} ms per step (median of {len(per_step)}), "
              f"{np.mean(iters):.1f} Newton iterations per step, {per_it:.0f} ms per iteration")


if __name__ == "__main__":
    main()
