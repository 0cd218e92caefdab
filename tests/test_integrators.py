"""Time integrators against closed forms and invariants (issue 3).

Every problem is small (≤ a few hundred elements) so the whole file runs in well under a minute.
"""

import numpy as np
import pytest
from scipy.special import erfc

from pfem_skfem.integrators import explicit, implicit
from pfem_skfem.pfem import clouds as meshes
from pfem_skfem.material import AISI_4340
from pfem_skfem.material import MaterialState, return_mapping
from pfem_skfem.fem import Dirichlet, Problem, State, ThermalDirichlet
from pfem_skfem.integrators import NumericalFailure
from pfem_skfem.integrators import ExplicitHeat, ImplicitHeat

# an elastic steel: yield stress far above anything these tests reach
ELASTIC = AISI_4340.replace(A=1e9, B=0.0, C=0.0)


def _oscillator(formulation="irreducible"):
    """One triangle, nodes 0 and 1 fixed, node 2 free along y only: a single-DOF oscillator."""
    points = np.array([[0.0, 0.0], [1.0, 0.0], [0.3, 1.0]])
    tri = np.array([[0, 1, 2]])
    fixed = Dirichlet(nodes=[0, 0, 1, 1, 2], components=[0, 1, 0, 1, 0])
    prob = Problem(tri, ELASTIC, formulation=formulation, thermal=False, rate_dependent=False,
                   dirichlet=(fixed,))
    return points, prob


def _period(times, y):
    """Mean period from the upward zero crossings of y(t) (linear interpolation)."""
    s = np.sign(y)
    idx = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    tc = times[idx] - y[idx] * (times[idx + 1] - times[idx]) / (y[idx + 1] - y[idx])
    return np.mean(np.diff(tc))


def _single_dof_frequency(points, lam, mu, rho, consistent):
    """ω of the free DOF (node 2, y): K_yy/m with lumped ρA/3 or consistent ρA/6 mass."""
    from pfem_skfem.fem import element_gradients
    g, a = element_gradients(points, np.array([[0, 1, 2]]))
    gx, gy = g[0, 2]
    k = a[0] * ((lam + 2 * mu) * gy * gy + mu * gx * gx)
    m = rho * a[0] * (1 / 6 if consistent else 1 / 3)
    return np.sqrt(k / m)


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_oscillator_period_error(scheme):
    """Central difference: T_h/T = ωh/(2 asin(ωh/2)); trapezoidal: ωh/(2 atan(ωh/2)), at ωh = 0.1."""
    points, prob = _oscillator()
    omega = _single_dof_frequency(points, ELASTIC.lame_lambda, ELASTIC.mu, ELASTIC.density,
                                  consistent=(scheme == "implicit"))
    h = 0.1 / omega
    s0 = State.initial(points, 1, 293.0)
    # tiny amplitude: the geometric nonlinearity shifts ω by ~strain ≈ 1e-7
    s0.v[2, 1] = 1e-7 * omega
    nsteps = int(round(40 * 2 * np.pi / 0.1))
    if scheme == "explicit":
        states = explicit.evolve(prob, s0, h, nsteps)
        expected = 0.1 / (2 * np.arcsin(0.05))
    else:
        states = implicit.evolve(prob, s0, h, nsteps, options=implicit.NewtonOptions(tol=1e-10))
        expected = 0.1 / (2 * np.arctan(0.05))
    times, y = [0.0], [0.0]
    for s in states:
        times.append(s.t)
        y.append(s.x[2, 1] - points[2, 1])
    ratio = _period(np.array(times), np.array(y)) / (2 * np.pi / omega)
    # The measured period error T_h/T − 1 is the scheme's closed-form one (−4.2e-4 central
    # difference, +8.3e-4 trapezoidal) to 5 %: the zero-crossing interpolation error is
    # O((ωh)²/8) per crossing averaged over 40 periods (≈ 2e-5). A wrong mass (consistent vs
    # lumped: ω off by √2) or the other scheme's formula (opposite sign) misses by far more.
    assert ratio - 1.0 == pytest.approx(expected - 1.0, rel=0.05)


def _strip(nx=40, ny=2, length=10.0, height=0.5):
    points, tri = meshes.rectangle(length, height, nx, ny, diagonal="crossed")
    return points, tri


def _wave_problem(tri, points, formulation, v0):
    left = meshes.edge_nodes(points, "left")
    top = meshes.edge_nodes(points, "top")
    bottom = meshes.edge_nodes(points, "bottom")
    rollers = np.unique(np.concatenate([top, bottom]))
    bcs = (Dirichlet(left, 0, velocity=v0), Dirichlet(rollers, 1, velocity=0.0))
    return Problem(tri, ELASTIC, formulation=formulation, thermal=False, rate_dependent=False,
                   dirichlet=bcs)


@pytest.mark.parametrize("formulation", ["irreducible", "mixed"])
def test_elastic_wave_front_speed(formulation):
    """Uniaxial-strain strip: the velocity front travels at c_d = √((κ + 4μ/3)/ρ)."""
    points, tri = _strip()
    v0 = 100.0  # mm/s: strain v0/c_d ≈ 2e-5, linear
    prob = _wave_problem(tri, points, formulation, v0)
    m = ELASTIC
    c_d = np.sqrt((m.kappa + 4 * m.mu / 3) / m.density)
    t_end = 6.0 / c_d  # front at x = 6 mm of 10
    dx = 10.0 / 40
    probe = np.flatnonzero((np.abs(points[:, 1]) < 1e-12))
    probe = probe[np.argsort(points[probe, 0])]
    s0 = State.initial(points, tri.shape[0], 293.0)
    fronts = {}
    for scheme in ("explicit", "implicit"):
        if scheme == "explicit":
            h = explicit.stable_time_step(prob, points).used
            n = int(np.ceil(t_end / h))
            *_, s = explicit.evolve(prob, s0, t_end / n, n)
        else:
            n = 200
            *_, s = implicit.evolve(prob, s0, t_end / n, n)
        vx = s.v[probe, 0]
        # front = where the velocity first drops below half the imposed one
        x_front = points[probe, 0][np.argmax(vx < 0.5 * v0)]
        fronts[scheme] = x_front
        assert x_front == pytest.approx(c_d * t_end, abs=3 * dx), scheme
    assert abs(fronts["explicit"] - fronts["implicit"]) <= 2 * dx


def test_trapezoidal_conserves_energy():
    """Elastic free vibration: KE + strain energy constant to 1e-6 relative over 1000 steps.

    The trapezoidal rule conserves energy exactly for linear systems; the neo-Hookean nonlinearity
    makes the drift O(strain²) per period (measured 5.7e-8 at strain 2e-5, 1.4e-6 at 1e-4). The
    strain energy is evaluated from the total deformation (energy.hyperelastic_energy): from the
    b̄ᵉ state it would carry ~1e-13 of accumulated round-off, 1e-4 of the energy at this strain.
    """
    points, tri = meshes.rectangle(1.0, 1.0, 4, 4, diagonal="crossed")
    bottom = meshes.edge_nodes(points, "bottom")
    prob = Problem(tri, ELASTIC, formulation="irreducible", thermal=False, rate_dependent=False,
                   dirichlet=(Dirichlet(np.repeat(bottom, 2), np.tile([0, 1], bottom.size)),))
    s0 = State.initial(points, tri.shape[0], 293.0)
    s0.v[:, 0] = 100.0 * points[:, 1] ** 2  # bending-like initial velocity, fixed base at rest
    s0.v[bottom] = 0.0
    stepper = implicit.ImplicitIntegrator(prob, s0, options=implicit.NewtonOptions(tol=1e-11))
    from pfem_skfem.integrators import hyperelastic_energy, kinetic_energy_consistent
    e0 = kinetic_energy_consistent(stepper.M, s0.v)
    h = 2e-7  # ≈ 3 periods of the fundamental mode in 1000 steps; high modes have ωh ≫ 1
    s = s0
    drift = 0.0
    for _ in range(1000):
        (s,) = stepper.advance(s, h)
        e = kinetic_energy_consistent(stepper.M, s.v) + hyperelastic_energy(prob, points, s.x)
        drift = max(drift, abs(e - e0) / e0)
    assert drift < 1e-6


def _shearing_block():
    """Elastic unit block on a fixed base, started with a shear velocity 100·y mm/s: the problem,
    its start state and its stable-step estimate (cfl 0.8)."""
    points, tri = meshes.rectangle(1.0, 1.0, 6, 6, diagonal="crossed")
    bottom = meshes.edge_nodes(points, "bottom")
    prob = Problem(tri, ELASTIC, formulation="irreducible", thermal=False, rate_dependent=False,
                   dirichlet=(Dirichlet(np.repeat(bottom, 2), np.tile([0, 1], bottom.size)),))
    s0 = State.initial(points, tri.shape[0], 293.0)
    s0.v[:, 0] = 100.0 * points[:, 1]
    s0.v[bottom] = 0.0
    est = explicit.stable_time_step(prob, points, cfl=0.8)
    return prob, s0, est


def test_explicit_instability_is_detected():
    """A step 1.5× the stable step in use (1.2× the global limit 2/ω_max) stops with a
    NumericalFailure; 0.95× the limit runs with the energy balanced to 1 %.

    The element bound (Irons) is below the global limit on every mesh (here ×0.5), so "1.5× the
    element-based step" can be a stable step; the global Lanczos estimate is the actual limit.
    """
    prob, s0, est = _shearing_block()
    assert est.element < est.global_ and est.used == pytest.approx(est.global_)
    with pytest.raises(NumericalFailure, match="energy|non-finite|inverted"):
        for s in explicit.evolve(prob, s0, 1.5 * est.used, 5000):
            pass
    h_crit = est.global_ / 0.8
    for s in explicit.evolve(prob, s0, 0.95 * h_crit, 3000, energy_tolerance=1e-2):
        pass
    assert np.all(np.isfinite(s.x))


def _imbalance_until_failure(stepper, s0, nmax=500):
    """Step until the integrator raises; return (failure, [(|ΔKE + W_int − W_ext|, energy scale) of
    every state reached]) with the balance the integrator's check reads (no contact here)."""
    s, hist = s0, []
    try:
        for _ in range(nmax):
            s = stepper.step(s)
            ke, b = stepper.kinetic_energy(s.v), stepper.balance
            imbalance = abs(ke - b.ke0 + b.w_int - b.w_ext - b.w_contact)
            hist.append((imbalance, max(ke, abs(b.w_int), abs(b.w_ext), b.ke0)))
    except NumericalFailure as err:
        return err, np.array(hist)
    raise AssertionError(f"no failure in {nmax} steps")


def test_explicit_energy_scale_floor_still_catches_an_instability():
    """The cutting driver judges each mesh's energy balance against the tool's work of the whole
    run (``energy_scale_floor``), as Belytschko's check does. At h = 1.005× the stability limit
    2/ω_max the highest mode grows per step by the central-difference amplification
    |λ|² = ((|2 − (ωh)²| + √((2 − (ωh)²)² − 4))/2)² ≈ 1.49, so the imbalance reaches the
    floored threshold tol·F a predictable number of steps, log(tol·F / I₀)/log |λ|², after the
    unfloored one (I₀ its imbalance at the catch). A negative floor is refused."""
    prob, s0, est = _shearing_block()
    tol = 0.05
    ke0 = explicit.ExplicitIntegrator(prob, s0, est.used).kinetic_energy(s0.v)
    floor = 1000.0 * ke0
    wh = 2.0 * 1.005                         # ω_max h, with 2/ω_max = est.global_ / cfl
    h = 1.005 * est.global_ / 0.8
    runs = {}
    for F in (0.0, floor):
        err, hist = _imbalance_until_failure(
            explicit.ExplicitIntegrator(prob, s0, h, energy_tolerance=tol, energy_scale_floor=F), s0)
        assert err.kind == "energy"
        imbalance, scale = hist[:, 0], np.maximum(hist[:, 1], F)
        # caught at the first violation after the judged-from step 11, not before, not later
        assert imbalance[-1] > tol * scale[-1] and imbalance[-2] <= tol * scale[-2]
        runs[F] = (len(hist), imbalance)
    (n0, imb0), (n_floor, imb_floor) = runs[0.0], runs[floor]
    assert imb_floor[-1] > tol * floor       # judged against the floor, not the mesh's own energy
    growth = imb0[-1] / imb0[-2]
    c = abs(2.0 - wh**2)
    assert growth == pytest.approx(((c + np.sqrt(c * c - 4.0)) / 2.0) ** 2, rel=0.05)
    predicted = np.log(tol * floor / imb0[-1]) / np.log(growth)
    assert abs((n_floor - n0) - predicted) <= 2.0
    with pytest.raises(ValueError, match="energy_scale_floor"):
        explicit.ExplicitIntegrator(prob, s0, est.used, energy_scale_floor=-1.0)


def _rod_heat(formulation_thermal, nx=100, length=1.0):
    points, tri = meshes.rectangle(length, length / nx * 2, nx, 2, diagonal="alternate")
    mat = AISI_4340
    left = meshes.edge_nodes(points, "left")
    return points, tri, mat, left


def _forward_euler(prob, s0, points, tri, t_end):
    """Forward-Euler heat (ExplicitHeat) at 0.9 of its stable step up to ``t_end``, no source."""
    from pfem_skfem.fem import element_gradients
    grads, areas = element_gradients(points, tri)
    heat = ExplicitHeat(prob, s0, prob.reference_volumes(s0))
    n = int(np.ceil(t_end / (0.9 * heat.stable_step)))
    T, zeros = s0.T.copy(), np.zeros(tri.shape[0])
    for _ in range(n):
        T = heat.step(T, grads, areas, zeros, t_end / n)
    return T


def _backward_euler(prob, s0, points, tri, t_end, nsteps):
    """Backward-Euler heat (ImplicitHeat, Newton to 1e-10) in ``nsteps`` steps, no source."""
    heat = ImplicitHeat(prob, s0, prob.reference_volumes(s0), tol=1e-10)
    T, zeros = s0.T.copy(), np.zeros(tri.shape[0])
    for _ in range(nsteps):
        T, _ = heat.solve(T, points, t_end / nsteps, lambda Te: (zeros, zeros))
    return T


def test_heat_semi_infinite_step_both_schemes():
    """Surface held at θ₁ from θ₀: (θ − θ₀)/(θ₁ − θ₀) = erfc(x / (2√(αt)))."""
    points, tri, mat, left = _rod_heat("x", nx=100, length=1.0)
    T0, T1 = 293.0, 393.0
    prob = Problem(tri, mat, thermal=True, thermal_dirichlet=(ThermalDirichlet(left, T1),))
    s0 = State.initial(points, tri.shape[0], T0)
    s0.T[left] = T1
    alpha = mat.diffusivity
    t_end = 0.2 ** 2 / (4 * alpha)  # diffusion length 2√(αt) = 0.2 mm of the 1 mm rod
    xs = points[:, 0]
    probe = (xs > 0.02) & (xs < 0.5)
    exact = erfc(xs[probe] / (2 * np.sqrt(alpha * t_end)))
    T = _forward_euler(prob, s0, points, tri, t_end)
    err_fe = np.max(np.abs((T[probe] - T0) / (T1 - T0) - exact))
    T = _backward_euler(prob, s0, points, tri, t_end, 100)
    err_be = np.max(np.abs((T[probe] - T0) / (T1 - T0) - exact))
    # h = 0.01 mm against a 0.2 mm diffusion length: a few % near the surface at most
    assert err_fe < 0.02
    assert err_be < 0.02


def test_heat_sine_mode_decay_both_schemes():
    """Slab with fixed ends: θ − θ₀ = A sin(πx/L) exp(−απ²t/L²)."""
    points, tri, mat, left = _rod_heat("x", nx=60, length=1.0)
    right = meshes.edge_nodes(points, "right")
    T0, A = 293.0, 50.0
    ends = np.concatenate([left, right])
    prob = Problem(tri, mat, thermal=True, thermal_dirichlet=(ThermalDirichlet(ends, T0),))
    s0 = State.initial(points, tri.shape[0], T0)
    s0.T += A * np.sin(np.pi * points[:, 0])
    t_end = 0.5 / (mat.diffusivity * np.pi ** 2)  # amplitude decays to e^{-1/2}
    exact = T0 + A * np.sin(np.pi * points[:, 0]) * np.exp(-0.5)
    T = _forward_euler(prob, s0, points, tri, t_end)
    # spatial error of the lumped P1 mode: (π h)²/12 ≈ 2.3e-4 relative in the decay rate
    assert np.max(np.abs(T - exact)) / A < 2e-3
    T = _backward_euler(prob, s0, points, tri, t_end, 200)
    # backward Euler: decay factor (1 + λh)^(-n) vs e^{-λt}, λt = 1/2 → relative error ≈ λt·λh/2
    assert np.max(np.abs(T - exact)) / A < 3e-3


def _sheared_block(nx=2):
    """Unit block whose boundary nodes follow a homogeneous plane-strain compression."""
    points, tri = meshes.rectangle(1.0, 1.0, nx, nx, diagonal="crossed")
    return points, tri


def _homogeneous_bcs(points, rate):
    """Boundary velocities of the isochoric flow v = rate·(x, −y) (plane-strain compression)."""
    lo = np.flatnonzero(np.any(np.isclose(points, 0.0) | np.isclose(points, 1.0), axis=1))
    vx = Dirichlet(lo, 0, velocity=rate * points[lo, 0])
    vy = Dirichlet(lo, 1, velocity=-rate * points[lo, 1])
    return vx, vy


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_adiabatic_heating_follows_material_point_ode(scheme):
    """No conduction: ρc_p θ̇ = η_p σ_JC ė^p, integrated at one material point, vs the FE block."""
    rate = 2000.0  # 1/s
    mat = AISI_4340.replace(conductivity=0.0)
    points, tri = _sheared_block()
    # Dirichlet velocities must follow the moving boundary: prescribe them per step is overkill,
    # the flow v = rate·(x, −y) in *current* coordinates is linear, so use its Lagrangian form
    # for the small strain reached here (ε = 0.1, the boundary speed changes by < 10 %).
    prob = Problem(tri, mat, formulation="mixed", thermal=True, rate_dependent=True,
                   dirichlet=_homogeneous_bcs(points, rate))
    s0 = State.initial(points, tri.shape[0], 293.0)
    s0.v[:, 0] = rate * points[:, 0]
    s0.v[:, 1] = -rate * points[:, 1]
    t_end = 0.05 / rate
    if scheme == "explicit":
        h = explicit.stable_time_step(prob, points).used
        n = int(np.ceil(t_end / h))
        *_, s = explicit.evolve(prob, s0, t_end / n, n)
    else:
        n = 100
        *_, s = implicit.evolve(prob, s0, t_end / n, n)
    # reference: the same deformation history of the central element's F at one point
    Fe = np.linalg.inv(np.array([[1.0, 0.0], [0.0, 1.0]]))
    ms = MaterialState.initial(1)
    T = 293.0
    n_ref = 2000
    x_prev = points.copy()
    # homogeneous motion with the boundary velocities integrated in Lagrangian form: x = X + t v(X)
    for k in range(1, n_ref + 1):
        tk = t_end * k / n_ref
        lam_x = 1 + rate * tk
        lam_y = 1 - rate * tk
        lam_x0 = 1 + rate * t_end * (k - 1) / n_ref
        lam_y0 = 1 - rate * t_end * (k - 1) / n_ref
        f = np.diag([lam_x / lam_x0, lam_y / lam_y0])[None]
        rm = return_mapping(f, ms, np.array([T]), t_end / n_ref, mat)
        T += t_end / n_ref * rm.heat_source[0] * rm.state.J[0] / mat.rho_cp
        ms = rm.state
    T_fe = s.T.mean()
    assert T - 293.0 > 5.0  # it did heat up
    assert T_fe - 293.0 == pytest.approx(T - 293.0, rel=0.03)
    assert s.material.eps_p.mean() == pytest.approx(ms.eps_p[0], rel=0.03)


def _compression(nx=6):
    points, tri = meshes.rectangle(1.0, 1.0, nx, nx, diagonal="crossed")
    bottom = meshes.edge_nodes(points, "bottom")
    top = meshes.edge_nodes(points, "top")
    left = meshes.edge_nodes(points, "left")
    V = 1000.0  # mm/s = 1 m/s, nominal strain rate 1000/s
    ramp = 2e-6  # s: smooth start, ≫ the wave transit time 1.7e-7 s

    def v_top(t):
        return -V * np.clip(t / ramp, 0.0, 1.0) ** 2 * (3 - 2 * np.clip(t / ramp, 0.0, 1.0))

    bcs = (Dirichlet(bottom, 1, 0.0), Dirichlet(left, 0, 0.0), Dirichlet(top, 1, v_top))
    prob = Problem(tri, AISI_4340, formulation="mixed", thermal=False, rate_dependent=True,
                   dirichlet=bcs)
    return points, tri, prob, top


def test_explicit_and_implicit_reaction_forces_agree():
    """Plane-strain block compressed at 1 m/s: top reaction force within 2 % between schemes."""
    points, tri, prob, top = _compression()
    s0 = State.initial(points, tri.shape[0], 293.0)
    t_end = 3e-5  # 3 % nominal strain, well past yield
    probes = np.array([1.0, 2.0, 3.0]) * 1e-5
    from pfem_skfem.integrators import reaction
    forces = {}
    h = explicit.stable_time_step(prob, points).used
    n = int(np.ceil(t_end / h))
    rec = []
    for s in explicit.evolve(prob, s0, t_end / n, n):
        rec.append((s.t, reaction(prob, s)[top, 1].sum()))
    rec = np.array(rec)
    forces["explicit"] = np.interp(probes, rec[:, 0], rec[:, 1])
    rec = []
    iters = []
    # full Newton (no reused factorization): its iteration count is the quality checked below
    for s in implicit.evolve(prob, s0, t_end / 150, 150,
                             options=implicit.NewtonOptions(reuse_factorization=False)):
        rec.append((s.t, reaction(prob, s)[top, 1].sum()))
        iters.append(s.newton_iterations)
    rec = np.array(rec)
    forces["implicit"] = np.interp(probes, rec[:, 0], rec[:, 1])
    # the block has yielded: |F| ≈ 2/√3·σ_y·width ≈ 915 N (σ_y ≈ 792 MPa)
    assert np.all(np.abs(forces["implicit"]) > 800.0)
    np.testing.assert_allclose(forces["explicit"], forces["implicit"], rtol=0.02)
    assert np.mean(iters) < 6


def test_lagged_pressure_is_unstable():
    """The paper's ordering P_u(u_{n+1}, p_n) grows without bound even at half the stable step,
    while the default ordering (pressure of u_{n+1}) stays bounded by the imposed velocity."""
    points, tri = _strip()
    prob = _wave_problem(tri, points, "mixed", 100.0)
    s0 = State.initial(points, tri.shape[0], 293.0)
    h = 0.5 * explicit.stable_time_step(prob, points).used
    with pytest.raises(NumericalFailure):
        for s in explicit.evolve(prob, s0, h, 1500, lagged_pressure=True):
            pass
    vmax = 0.0
    for s in explicit.evolve(prob, s0, h, 1500, energy_tolerance=0.01):
        vmax = max(vmax, np.abs(s.v).max())
    # reflections at the far end at most double the imposed 100 mm/s; the dispersive P1 front
    # overshoots by a few tens of %
    assert vmax < 300.0


def test_forward_euler_heat_subcycles_above_its_stable_step():
    """A mechanical step 10× the thermal limit is sub-cycled: identical to ⌈10/0.9⌉ = 12 manual
    sub-steps, and still on the sine-mode decay (no instability)."""
    points, tri, mat, left = _rod_heat("x", nx=60, length=1.0)
    right = meshes.edge_nodes(points, "right")
    ends = np.concatenate([left, right])
    prob = Problem(tri, mat, thermal=True, thermal_dirichlet=(ThermalDirichlet(ends, 293.0),))
    s0 = State.initial(points, tri.shape[0], 293.0)
    s0.T += 50.0 * np.sin(np.pi * points[:, 0])
    heat = ExplicitHeat(prob, s0, prob.reference_volumes(s0))
    from pfem_skfem.fem import element_gradients
    grads, areas = element_gradients(points, tri)
    zeros = np.zeros(tri.shape[0])
    big = 10.0 * heat.stable_step
    T_sub = heat.step(s0.T, grads, areas, zeros, big)
    T_man = s0.T.copy()
    for _ in range(12):
        T_man = heat.step(T_man, grads, areas, zeros, big / 12)
    np.testing.assert_array_equal(T_sub, T_man)
    decay = np.exp(-mat.diffusivity * np.pi ** 2 * big)
    np.testing.assert_allclose(T_sub - 293.0, 50.0 * np.sin(np.pi * points[:, 0]) * decay, atol=0.05)


def _distorted_compression(nx=4):
    """Mixed, thermal, rate-dependent compression of a distorted unit block at 10 m/s (smooth start),
    with a body force: plastic within a few steps, so every operator of both schemes is exercised."""
    points, tri = meshes.rectangle(1.0, 1.0, nx, nx, diagonal="crossed")
    points = meshes.distort(points, 0.05, seed=1)
    bottom, top, left = (meshes.edge_nodes(points, side) for side in ("bottom", "top", "left"))
    V, ramp = 1.0e4, 2e-7

    def v_top(t):
        r = np.clip(t / ramp, 0.0, 1.0)
        return -V * r ** 2 * (3 - 2 * r)

    bcs = (Dirichlet(bottom, 1, 0.0), Dirichlet(left, 0, 0.0), Dirichlet(top, 1, v_top))
    # ρ·b ≈ 25 N/mm³: ≈ 2 % of the internal force of a 1 mm block at 1 GPa, far above round-off
    prob = Problem(tri, AISI_4340, formulation="mixed", thermal=True, rate_dependent=True,
                   dirichlet=bcs, thermal_dirichlet=(ThermalDirichlet(bottom, 293.0),),
                   body_force=np.array([3e9, -1e9]))
    return points, tri, prob


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_kernels_equal_forms_over_steps(scheme):
    """``assembly="kernels"`` and ``assembly="forms"`` (every operator — lumped and consistent mass,
    internal force, F_vol, Newton matrix, heat capacity, conduction, source — through the
    scikit-fem forms; the same return mapping) give the same states.

    Per step the two differ by the summation order of each operator (≈1e-15 relative); the
    rate-dependent plastic flow amplifies that over the steps: after 200 explicit steps the
    measured relative difference is ≤ 1e-11 on every field (1e-10 on the acceleration, a
    difference of nearly equal forces, compared on the force scale), after 6 implicit steps
    ≤ 1e-13. The tolerances below (1e-9, 1e-11) keep two digits of margin; a wrong term (the
    body force alone is a 2 % effect) misses by many orders."""
    points, tri, prob = _distorted_compression()
    s0 = State.initial(points, tri.shape[0], 293.0)
    runs, steppers = {}, {}
    for asm in ("kernels", "forms"):
        if scheme == "explicit":
            st = explicit.ExplicitIntegrator(prob, s0, explicit.stable_time_step(prob, points).used,
                                             assembly=asm)
            s = s0
            for _ in range(200):
                s = st.step(s)
            runs[asm] = [s]
        else:
            st = implicit.ImplicitIntegrator(prob, s0, assembly=asm)
            runs[asm] = [s0]
            for _ in range(6):
                runs[asm] += st.advance(runs[asm][-1], 2e-6)
        steppers[asm] = st
    a, b = runs["kernels"][-1], runs["forms"][-1]
    assert b.material.eps_p.min() > 1e-3 and b.T.max() > 296.0     # plastic everywhere, heating
    rtol = 1e-9 if scheme == "explicit" else 1e-11
    for name in ("x", "u", "v", "p", "T", "stress", "heat_source"):
        A, B = getattr(a, name), getattr(b, name)
        assert np.max(np.abs(A - B)) <= rtol * np.max(np.abs(B)), name
    for name in ("be_bar", "eps_p", "J"):
        A, B = getattr(a.material, name), getattr(b.material, name)
        assert np.max(np.abs(A - B)) <= rtol * np.max(np.abs(B)), name
    assert np.max(np.abs(a.a - b.a)) <= 10 * rtol * np.max(np.abs(b.a))
    np.testing.assert_allclose(steppers["kernels"].mass if scheme == "explicit" else
                               steppers["kernels"].mass_node,
                               steppers["forms"].mass if scheme == "explicit" else
                               steppers["forms"].mass_node, rtol=1e-13)
    if scheme == "implicit":
        assert [s.newton_iterations for s in runs["kernels"][1:]] == \
            [s.newton_iterations for s in runs["forms"][1:]]
    else:
        assert steppers["kernels"].w_int == pytest.approx(steppers["forms"].w_int, rel=1e-9)
    with pytest.raises(ValueError, match="assembly"):
        explicit.ExplicitIntegrator(prob, s0, 1e-9, assembly="numba")


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_adiabatic_heat_keeps_the_plastic_heat_where_it_is_made(scheme):
    """[physics] conduction = false (k = 0): a uniform source r heats every node by r·h/(ρc), a
    hot spot stays as it is, and the forward-Euler step is never sub-cycled (its limit is ∞)."""
    from pfem_skfem.cutting import load_scene
    from pfem_skfem.cutting.scene.loader import demo_scene_path

    scene = load_scene(demo_scene_path()).replace(physics={"conduction": False})
    mat = scene.material()
    assert mat.conductivity == 0.0 and mat.rho_cp == AISI_4340.rho_cp
    points, tri = meshes.rectangle(1.0, 0.5, 6, 3, diagonal="crossed")
    prob = Problem(tri, mat, thermal=True)
    s0 = State.initial(points, tri.shape[0], 293.0)
    s0.T[7] += 100.0                         # a hot spot: with conduction it would spread
    r = np.full(tri.shape[0], 5e6)           # MPa/s
    h = 1e-6
    if scheme == "explicit":
        from pfem_skfem.fem import element_gradients

        heat = ExplicitHeat(prob, s0, prob.reference_volumes(s0))
        assert heat.stable_step == np.inf
        grads, areas = element_gradients(points, tri)
        T = heat.step(s0.T, grads, areas, r, h)
    else:
        heat = ImplicitHeat(prob, s0, prob.reference_volumes(s0), tol=1e-12)
        T, _ = heat.solve(s0.T, points, h, lambda Te: (r, np.zeros_like(r)))
    np.testing.assert_allclose(T - s0.T, r[0] * h / mat.rho_cp, rtol=1e-10)


def test_equal_substeps_covers_the_interval_in_the_fewest_steps_of_at_most_the_step():
    """The split of a driver's interval: k steps for up to k·step (1 + 1e-9), so the driver's
    round-off (and its factor 1 + 1e-12 on the last interval) never adds a sliver step."""
    from pfem_skfem.integrators import equal_substeps
    dt = 4e-7
    assert equal_substeps(dt, dt) == (1, dt)
    assert equal_substeps(0.3 * dt, dt) == (1, 0.3 * dt)
    assert equal_substeps(2 * dt * (1 + 1e-12), dt)[0] == 2
    n, h = equal_substeps(1.5 * dt, dt)
    assert n == 2 and h == pytest.approx(0.75 * dt, rel=1e-15)
    n, h = equal_substeps(3.00001 * dt, dt)
    assert n == 4 and n * h == pytest.approx(3.00001 * dt, rel=1e-15) and h <= dt
