"""Johnson–Cook thermo-viscoplastic material (paper Sect. 5, Eqs. 77–80; docs/physics.md §4).

This module holds the material *parameters*; its flow-stress methods call the compiled law of
:mod:`.flow_stress_kernel`. The finite-strain J2 return mapping (Simo & Hughes Box 9.1), its
consistent spatial tangent (Box 9.2 / paper App. B), the per-point state and a material-point
driver are the other modules of :mod:`pfem_skfem.material`, whose ``__init__`` re-exports them::

    from pfem_skfem.material import AISI_4340, MaterialState, return_mapping, spatial_tangent

Units (docs/physics.md §2): mm, s, N, MPa, K, t/mm³.

>>> from pfem_skfem.material.johnson_cook import AISI_4340
>>> round(AISI_4340.flow_stress(0.0, 0.0, AISI_4340.T_room).item(), 6)
792.0
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from . import flow_stress_kernel as law
from .flow_stress_kernel import EPS_P_TINY, material_parameters


def _check(name: str, value: float, ok: bool, allowed: str) -> None:
    if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)):
        raise ValueError(f"JohnsonCook.{name} = {value!r} must be a finite real number ({allowed})")
    if not ok:
        raise ValueError(f"JohnsonCook.{name} = {value!r} is out of range: {allowed}")


@dataclass(frozen=True)
class JohnsonCook:
    """Thermo-elastic constants and Johnson–Cook flow-stress parameters of a workpiece.

    Flow stress (paper Eq. 77 with the regularized rate of Eq. 80, docs/physics.md §4)::

        σ_JC = (A + B εⁿ) (1 + C ln((ė + ė₀)/ė₀)) (1 − θ*ᵐ),   θ* = (T − T_room)/(T_melt − T_room)

    with θ* **clamped to [0, 1]**: below room temperature there is no thermal softening (and no
    extra hardening), at or above the melt temperature the JC strength is zero. The flow stress is
    then bounded below by ``sigma_floor`` (a small strength so that molten or fully softened
    points still have a defined, positive yield surface and the implicit stiffness stays regular).

    Parameters
    ----------
    E : float
        Young's modulus [MPa], > 0.
    nu : float
        Poisson's ratio [-], in (-1, 0.5).
    density : float
        Mass density [t/mm³], > 0 (7900 kg/m³ = 7.9e-9 t/mm³).
    conductivity : float
        Thermal conductivity k [N/(s·K)] (= W/(m·K) numerically), >= 0.
    rho_cp : float
        Volumetric heat capacity ρ c_p [N/(mm²·K)], > 0 (the paper's Table 2 gives ρ c_p directly).
    A, B : float
        Initial yield stress and hardening modulus [MPa], >= 0.
    n : float
        Hardening exponent [-], >= 0.
    C : float
        Strain-rate sensitivity [-], >= 0 (0 switches rate dependence off).
    m : float
        Thermal-softening exponent [-], > 0.
    eps_rate0 : float
        Reference plastic strain rate ė₀ [1/s], > 0.
    T_melt, T_room : float
        Melt and room (reference) temperatures [K], 0 < T_room < T_melt.
    eta_p : float
        Taylor–Quinney fraction of plastic power converted into heat [-], in [0, 1] (Eq. 4).
    sigma_floor : float
        Lower bound of the flow stress [MPa], >= 0. Default 1 MPa (≈0.1 % of A for AISI 4340).

    Raises
    ------
    ValueError
        If a parameter is outside its range above (the message names it and the range).

    See Also
    --------
    AISI_4340 : the paper's steel (Tables 1–2).

    Examples
    --------
    >>> from pfem_skfem.material.johnson_cook import AISI_4340
    >>> round(AISI_4340.mu, 1), round(AISI_4340.kappa, 1)
    (77115.4, 167083.3)
    >>> AISI_4340.rate_independent().C
    0.0
    """

    E: float
    nu: float
    density: float
    conductivity: float
    rho_cp: float
    A: float
    B: float
    n: float
    C: float
    m: float
    eps_rate0: float
    T_melt: float
    T_room: float
    eta_p: float = 0.9
    sigma_floor: float = 1.0

    def __post_init__(self):
        _check("E", self.E, self.E > 0, "E > 0 [MPa]")
        _check("nu", self.nu, -1.0 < self.nu < 0.5, "-1 < nu < 0.5")
        _check("density", self.density, self.density > 0, "density > 0 [t/mm^3]")
        _check("conductivity", self.conductivity, self.conductivity >= 0,
               "conductivity >= 0 [N/(s K)]")
        _check("rho_cp", self.rho_cp, self.rho_cp > 0, "rho_cp > 0 [N/(mm^2 K)]")
        _check("A", self.A, self.A >= 0, "A >= 0 [MPa]")
        _check("B", self.B, self.B >= 0, "B >= 0 [MPa]")
        _check("n", self.n, self.n >= 0, "n >= 0")
        _check("C", self.C, self.C >= 0, "C >= 0")
        _check("m", self.m, self.m > 0, "m > 0")
        _check("eps_rate0", self.eps_rate0, self.eps_rate0 > 0, "eps_rate0 > 0 [1/s]")
        _check("T_room", self.T_room, self.T_room > 0, "T_room > 0 [K]")
        _check("T_melt", self.T_melt, self.T_melt > self.T_room, "T_melt > T_room [K]")
        _check("eta_p", self.eta_p, 0.0 <= self.eta_p <= 1.0, "0 <= eta_p <= 1")
        _check("sigma_floor", self.sigma_floor, self.sigma_floor >= 0, "sigma_floor >= 0 [MPa]")

    # ------------------------------------------------------------------ elastic/thermal constants
    @property
    def mu(self) -> float:
        """Shear modulus μ = E / (2(1+ν)) [MPa]."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def kappa(self) -> float:
        """Bulk modulus κ = E / (3(1−2ν)) [MPa]."""
        return self.E / (3.0 * (1.0 - 2.0 * self.nu))

    @property
    def lame_lambda(self) -> float:
        """First Lamé constant λ = κ − 2μ/3 = Eν/((1+ν)(1−2ν)) [MPa]."""
        return self.kappa - 2.0 * self.mu / 3.0

    @property
    def specific_heat(self) -> float:
        """Specific heat c_p = ρc_p / ρ [mm²/(s²·K)] (= 1e-6 J/(kg·K))."""
        return self.rho_cp / self.density

    @property
    def diffusivity(self) -> float:
        """Thermal diffusivity k / (ρ c_p) [mm²/s]."""
        return self.conductivity / self.rho_cp

    def replace(self, **changes) -> "JohnsonCook":
        """A copy with some parameters changed, validated again.

        Parameters
        ----------
        **changes
            New values of any of the class's parameters, in its units (MPa, t/mm³, K, …), e.g.
            ``mat.replace(C=0.0)`` or ``AISI_4340.replace(A=1e9, B=0.0, C=0.0)`` (never yields).

        Returns
        -------
        JohnsonCook
            The new material; this one is unchanged (instances are immutable).

        Raises
        ------
        TypeError
            For a name that is not a parameter.
        ValueError
            For a value outside its range.
        """
        return dataclasses.replace(self, **changes)

    def rate_independent(self) -> "JohnsonCook":
        """The same material with rate dependence switched off (C = 0, rate factor ≡ 1)."""
        return self.replace(C=0.0)

    # ------------------------------------------------------------------ Johnson–Cook law
    def homologous_temperature(self, T) -> np.ndarray:
        """θ* = (T − T_room)/(T_melt − T_room) clamped to [0, 1] (Eq. 78) [-]."""
        return law.homologous_temperature(material_parameters(self), T)

    def flow_stress(self, eps_p, eps_rate, T) -> np.ndarray:
        """Johnson–Cook flow stress σ_JC(ε, ė, T) [MPa] (Eqs. 77, 78, 80).

        Parameters
        ----------
        eps_p : array_like
            Equivalent plastic strain ε [-] (negative values are treated as 0).
        eps_rate : array_like
            Equivalent plastic strain rate ė [1/s] (negative values are treated as 0). At ė = 0
            the regularized rate factor ``1 + C ln((ė+ė₀)/ė₀)`` is exactly 1.
        T : array_like
            Temperature [K].

        Returns
        -------
        numpy.ndarray
            ``max((A + B εⁿ)(1 + C ln(1 + ė/ė₀))(1 − θ*ᵐ), sigma_floor)``, broadcast shape.
        """
        return self.flow_stress_derivatives(eps_p, eps_rate, T)[0]

    def flow_stress_derivatives(self, eps_p, eps_rate, T):
        """Johnson–Cook flow stress and its partial derivatives.

        Parameters
        ----------
        eps_p, eps_rate, T : array_like
            As in :meth:`flow_stress` (broadcast together).

        Returns
        -------
        sigma, dsigma_deps, dsigma_drate, dsigma_dT : numpy.ndarray
            σ_JC [MPa], ∂σ/∂ε [MPa], ∂σ/∂ė [MPa·s], ∂σ/∂T [MPa/K].

        Notes
        -----
        The law is the compiled :func:`pfem_skfem.material.flow_stress_kernel.jc_flow_stress`,
        the one the return mapping inlines.

        * For ``0 < n < 1`` the hardening slope ``n B εⁿ⁻¹`` is infinite at ε = 0; it is evaluated
          at ``max(ε, EPS_P_TINY)`` so that the return-mapping Newton stays finite.
        * In the clamped temperature ranges (θ* = 0 at or below room, θ* = 1 at or above melt)
          ∂σ/∂T = 0; where the floor ``sigma_floor`` is active all three derivatives are 0.
        * The rate factor uses ``log1p(ė/ė₀)`` = ln((ė+ė₀)/ė₀) (Eq. 80): accurate for small ė and
          exactly 0 at ė = 0.
        """
        return law.flow_stress_derivatives(material_parameters(self), eps_p, eps_rate, T)


#: AISI 4340 steel, paper Tables 1–2 in docs/physics.md §2 units (E = 200.5 GPa, ν = 0.3,
#: ρ = 7900 kg/m³, k = 50 W/(m·K), ρc_p = 4.02 N/(mm²·K); JC: A = 792 MPa, B = 510 MPa,
#: n = 0.26, C = 0.014, m = 1.03, ė₀ = 1/s, T_melt = 1648 K, T_room = 293 K).
AISI_4340 = JohnsonCook(
    E=200.5e3,
    nu=0.3,
    density=7.9e-9,
    conductivity=50.0,
    rho_cp=4.02,
    A=792.0,
    B=510.0,
    n=0.26,
    C=0.014,
    m=1.03,
    eps_rate0=1.0,
    T_melt=1648.0,
    T_room=293.0,
)

__all__ = ["EPS_P_TINY", "JohnsonCook", "AISI_4340"]
