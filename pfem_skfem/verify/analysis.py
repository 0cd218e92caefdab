"""The error bar of one output from its values on a sequence of mesh levels, and what to stop on.

:func:`analyse` turns the values of one output (a force in N/mm, a temperature in K, a thickness in
mm) on meshes of sizes h (h_min, mm) into the value of the finest level, its extrapolation to
h → 0, its observed order and its error bar, choosing the procedure by how the sequence converges:

* **monotone** (three or more levels): Richardson extrapolation and the grid convergence index of
  the finest three levels (Celik et al. 2008, :func:`~.richardson.richardson`). The safety factor
  is Celik's 1.25 only when the observed order p is *near* the formal order p_f,
  :math:`|p - p_f| \\le 0.1\\, p_f` (:data:`NEAR_ORDER`): the rule of Roache (1998) as Oberkampf &
  Roy (2010, *Verification and Validation in Scientific Computing*, §8.6) state it. Why 10 %: the
  95 % coverage of F_s = 1.25 was established on sequences in the asymptotic range, and the
  observed order is the only evidence of it a sequence gives; an order away from p_f says the
  leading term of the error is not yet C h^p_f, so the three-level estimate of its size has no
  known coverage. Otherwise F_s = 3 (Roache's factor for an estimate without that evidence) with
  the order limited to :math:`\\min(\\max(p, 0.5), p_f)` in the bar: an order above p_f would
  shrink the bar on the strength of a convergence faster than the discretization can give, one
  below 0.5 would blow it up to no purpose. The extrapolated value stays Celik's (observed p).
* **oscillatory** with four or more levels: the least-squares fit of Eça & Hoekstra (2014, J.
  Comput. Phys. 262, 104–130) with its scatter term, at the formal order (an oscillating sequence
  has no observed order to trust): :math:`\\phi_i \\approx \\phi_0 + C h_i^{p_f}`, σ the standard
  deviation of its residuals (n − 2 degrees of freedom), :math:`\\Delta_\\phi = (\\max\\phi -
  \\min\\phi)/(n - 1)` the data range; the bar of level i is :math:`1.25\\,|\\phi_0 - \\phi_i| +
  \\sigma + |\\phi_i - \\phi_{fit,i}|` when σ < Δ_φ (the fit explains the data better than their
  scatter), else :math:`3\\,(\\sigma/\\Delta_\\phi)\\,(|\\phi_0 - \\phi_i| + \\sigma + |\\phi_i -
  \\phi_{fit,i}|)`.
* **two levels**: Roache's two-level GCI, at the formal order with F_s = 3 (no order to observe);
* **oscillatory** on three levels, **divergent**, **indeterminate** (a difference within the
  noise), **constant**: no extrapolation; the bar is the spread of the levels (as
  :func:`~.richardson.richardson` says).

The **formal order** p_f is 1 for every output (:data:`OUTPUTS`): the P1 element's stresses,
strain rates and plastic power are constant per element, first order in h; the forces integrate
that stress over the tool, the maximum temperature is heated by that plastic power, and the chip
thickness is read from particle positions a remeshing places to within fractions of h_min. (The
committed mesh studies observe 0.7–1.7 for F_c and the maximum temperature on the paper's cut,
``validation/results/converged_reference.md``: around 1, not 2.)

The **step check** of the implicit scheme (one run with twice the steps per mm on the finest
level) adds its difference :math:`|\\phi(2n) - \\phi(n)|` to every level's bar: all levels run at
the same steps per mm, so the time-step error is the same part of each. Adding the whole
difference is conservative (the trapezoidal rule, second order, would leave a third of it).

Relative values are in percent of the level's own value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .richardson import SAFETY_FACTOR, richardson

__all__ = ["analyse", "Output", "OUTPUTS", "OutputResult", "NEAR_ORDER", "SAFETY_FACTOR_FAR",
           "all_below", "recommend", "output_value"]

#: the observed order p is near the formal one p_f when |p − p_f| <= NEAR_ORDER · p_f
NEAR_ORDER = 0.1
#: Roache's safety factor of an error estimate whose order is not the formal one
SAFETY_FACTOR_FAR = 3.0
#: the orders the bar of a sequence far from its formal order may use (module docstring)
ORDER_FLOOR = 0.5


@dataclass(frozen=True)
class Output:
    """One output a verification can judge.

    Attributes
    ----------
    key : str
        Its name in ``verify.json`` (unit in the name).
    label, unit : str
        For the pages.
    formal_order : float
        p_f of its discretization error (module docstring).
    """

    key: str
    label: str
    unit: str
    formal_order: float = 1.0


#: the outputs by their command-line name (``--outputs Fc,Ff,Tmax,chip``)
OUTPUTS = {
    "Fc": Output("Fc_N_per_mm", "F_c", "N/mm"),
    "Ff": Output("Ff_N_per_mm", "F_f", "N/mm"),
    "Tmax": Output("Tmax_K", "max temperature", "K"),
    "chip": Output("chip_thickness_mm", "chip thickness", "mm"),
}


def output_value(summary: dict, key: str) -> float | None:
    """The value of output ``key`` (an :class:`Output` key) in a run's ``summary.json``: the
    steady forces (N/mm), the running maximum of the temperature (K), the chip thickness (mm);
    None where the run has none (a chip not yet formed, a cut shorter than its window)."""
    if key in ("Fc_N_per_mm", "Ff_N_per_mm"):
        v = (summary.get("steady") or {}).get(key)
    elif key == "Tmax_K":
        v = summary.get("max_temperature_K")
    elif key == "chip_thickness_mm":
        v = (summary.get("chip") or {}).get("thickness_mm")
    else:
        raise KeyError(key)
    return float(v) if v is not None and math.isfinite(float(v)) else None


@dataclass(frozen=True)
class OutputResult:
    """The verdict on one output over the levels with a value (finest first).

    Attributes
    ----------
    key : str
        The output (:data:`OUTPUTS`).
    h : tuple of float
        h_min of the levels used (mm), finest first.
    values : tuple of float
        The output on them.
    value : float or None
        The finest level's value.
    extrapolated, order : float or None
        Celik's extrapolation to h → 0 and the observed order (monotone only); for the
        least-squares fit its φ₀ and the formal order it was fitted with.
    convergence : str
        ``monotone``, ``oscillatory``, ``divergent``, ``indeterminate``, ``constant``,
        ``two levels``, or ``pending`` (fewer than two levels with a value).
    method : str
        ``gci`` (Celik), ``least_squares`` (Eça & Hoekstra with scatter), ``spread``, or ``""``.
    safety_factor : float or None
        F_s of the bar.
    bars : tuple of float
        The error bar of each level (unit of the output), the step difference included.
    step_difference : float
        |φ(2n) − φ(n)| of the step check (0 without one).
    message : str
        One sentence: how the bar was made.
    """

    key: str
    h: tuple = ()
    values: tuple = ()
    value: float | None = None
    extrapolated: float | None = None
    order: float | None = None
    convergence: str = "pending"
    method: str = ""
    safety_factor: float | None = None
    bars: tuple = ()
    step_difference: float = 0.0
    message: str = ""
    formal_order: float = 1.0
    noise: float = 0.0
    residual_std: float | None = None

    @property
    def error_bar(self) -> float | None:
        """The finest level's bar (unit of the output), None while pending."""
        return self.bars[0] if self.bars else None

    @property
    def error_bar_pct(self) -> float | None:
        """The finest level's bar in percent of its value."""
        return self.level_error_pct(0)

    def level_error_pct(self, i: int) -> float | None:
        """The bar of level ``i`` (finest first) in percent of its value; None while pending."""
        if not self.bars:
            return None
        v = abs(self.values[i])
        return math.inf if v == 0.0 else 100.0 * self.bars[i] / v

    def bar_at(self, h_min: float) -> float | None:
        """The error bar in percent of the level of size ``h_min`` (mm); None if not judged."""
        for i, h in enumerate(self.h):
            if math.isclose(h, h_min, rel_tol=1e-9):
                return self.level_error_pct(i)
        return None

    def to_dict(self) -> dict:
        """JSON-able: ``value``, ``extrapolated``, ``error_bar``, ``error_bar_pct``, ``order``,
        ``convergence`` and how they were made."""
        return {"value": self.value, "extrapolated": self.extrapolated,
                "error_bar": self.error_bar, "error_bar_pct": self.error_bar_pct,
                "order": self.order, "formal_order": self.formal_order,
                "convergence": self.convergence, "method": self.method,
                "safety_factor": self.safety_factor, "step_difference": self.step_difference,
                "noise": self.noise, "residual_std": self.residual_std, "message": self.message,
                "levels": [{"h_min_mm": h, "value": v, "error_bar": b,
                            "error_bar_pct": self.level_error_pct(i)}
                           for i, (h, v, b) in enumerate(zip(self.h, self.values, self.bars
                                                             or (None,) * len(self.h)))]}


def _scatter_fit(h: np.ndarray, phi: np.ndarray, p: float) -> tuple[float, np.ndarray, float, float]:
    """Eça & Hoekstra's fit φ₀ + C h^p at fixed p: (φ₀, the bars, F_s, σ) (module docstring)."""
    x = h / h[0]                        # scaled sizes: x^p of order 1
    a = np.column_stack([np.ones_like(x), x ** p])
    (f0, c), *_ = np.linalg.lstsq(a, phi, rcond=None)
    resid = phi - (f0 + c * x ** p)
    n = phi.size
    sigma = float(math.sqrt(np.sum(resid ** 2) / (n - 2)))
    delta = float(phi.max() - phi.min()) / (n - 1)
    dev = np.abs(f0 - phi) + sigma + np.abs(resid)
    if sigma < delta:
        return float(f0), SAFETY_FACTOR * np.abs(f0 - phi) + sigma + np.abs(resid), SAFETY_FACTOR, sigma
    return float(f0), SAFETY_FACTOR_FAR * (sigma / delta) * dev, SAFETY_FACTOR_FAR, sigma


def analyse(key: str, h, values, *, formal_order: float = 1.0, noise: float = 0.0,
            step_difference: float = 0.0) -> OutputResult:
    """The verdict on one output (module docstring).

    Parameters
    ----------
    key : str
        The output's name (:data:`OUTPUTS` key, e.g. ``"Fc_N_per_mm"``).
    h : array_like
        h_min of each level (mm), any order.
    values : array_like
        The output on each level (None where a level has none: left out).
    formal_order : float, optional
        p_f (1 for every output here).
    noise : float, optional
        Scatter of the values not due to the mesh (unit of the output): differences within it
        count as zero (:func:`~.richardson.richardson`).
    step_difference : float, optional
        |φ(2n) − φ(n)| of the step check, added to every bar.

    Returns
    -------
    OutputResult
    """
    pairs = sorted((float(a), float(b)) for a, b in zip(h, values) if b is not None)
    hs = np.array([a for a, _ in pairs])
    phi = np.array([b for _, b in pairs])
    base = dict(key=key, h=tuple(map(float, hs)), values=tuple(map(float, phi)), formal_order=formal_order,
                noise=float(noise), step_difference=float(step_difference))
    if phi.size < 2:
        return OutputResult(**base, value=float(phi[0]) if phi.size else None,
                            message=f"{phi.size} level(s) with a value: 2 are needed")
    if phi.size == 2:
        # Roache's two-level GCI: no order can be observed, so the formal one with F_s = 3
        r = hs[1] / hs[0]
        ext = phi[0] - (phi[1] - phi[0]) / (r ** formal_order - 1.0)
        bars = SAFETY_FACTOR_FAR * np.abs(ext - phi)
        return OutputResult(**base, value=float(phi[0]), extrapolated=float(ext),
                            order=formal_order, convergence="two levels", method="gci",
                            safety_factor=SAFETY_FACTOR_FAR,
                            bars=tuple(float(b) + step_difference for b in bars),
                            message=f"two levels: Roache's GCI at the formal order "
                                    f"{formal_order:g} with F_s = {SAFETY_FACTOR_FAR:g}")
    res = richardson(hs, phi, noise=noise)
    if res.convergence == "monotone":
        p = res.order
        if abs(p - formal_order) <= NEAR_ORDER * formal_order:
            fs, bars = SAFETY_FACTOR, res.error_bar
            how = (f"GCI of the finest three levels, observed order {p:.3g} near the formal "
                   f"{formal_order:g}: F_s = {fs:g}")
        else:
            fs = SAFETY_FACTOR_FAR
            p_bar = min(max(p, ORDER_FLOOR), formal_order)
            ext_bar = phi[0] - res.differences[0] / (res.ratios[0] ** p_bar - 1.0)
            bars = fs * np.abs(ext_bar - phi)
            how = (f"GCI of the finest three levels, observed order {p:.3g} not within "
                   f"{100 * NEAR_ORDER:g} % of the formal {formal_order:g}: F_s = {fs:g} with order "
                   f"{p_bar:.3g} in the bar")
        return OutputResult(**base, value=float(phi[0]), extrapolated=res.extrapolated, order=float(p),
                            convergence="monotone", method="gci", safety_factor=fs,
                            bars=tuple(float(b) + step_difference for b in bars), message=how)
    if res.convergence == "oscillatory" and phi.size >= 4:
        f0, bars, fs, sigma = _scatter_fit(hs, phi, formal_order)
        return OutputResult(**base, value=float(phi[0]), extrapolated=f0, order=formal_order,
                            convergence="oscillatory", method="least_squares", safety_factor=fs,
                            bars=tuple(float(b) + step_difference for b in bars),
                            residual_std=sigma,
                            message=f"oscillatory: least-squares fit of all {phi.size} levels at "
                                    f"the formal order {formal_order:g} with its scatter "
                                    f"(σ = {sigma:.3g}), F_s = {fs:g}")
    return OutputResult(**base, value=float(phi[0]), convergence=res.convergence, method="spread",
                        bars=tuple(float(b) + step_difference for b in res.error_bar),
                        message=res.message)


def all_below(results: dict, tolerance_pct: float) -> bool:
    """True when every output of ``results`` (key → :class:`OutputResult`) has a finest-level
    bar below ``tolerance_pct`` (%): the stopping rule of a verification."""
    return bool(results) and all(r.error_bar_pct is not None and r.error_bar_pct < tolerance_pct
                                 for r in results.values())


def recommend(levels: list[dict], results: dict, tolerance_pct: float) -> dict:
    """The cheapest level whose estimated error is below the tolerance for every output.

    Parameters
    ----------
    levels : list of dict
        The done levels, each with ``h_min_mm`` and ``cpu_s_per_mm`` (CPU s per mm of travel).
    results : dict
        Output key → :class:`OutputResult`.
    tolerance_pct : float
        The tolerance (%).

    Returns
    -------
    dict
        ``h_min_mm``, ``cpu_s_per_mm``, ``estimated_error_pct`` (the largest over the outputs)
        and ``reason``; the first three None when no level meets the tolerance (``reason`` says
        which output fails on the finest level, and by how much).
    """
    best = None
    for lv in levels:
        errs = [r.bar_at(lv["h_min_mm"]) for r in results.values()]
        if not errs or any(e is None or not e < tolerance_pct for e in errs):
            continue
        cost = lv.get("cpu_s_per_mm")
        key = math.inf if cost is None else cost
        if best is None or key < best[0]:
            best = (key, lv, max(errs))
    if best is not None:
        _, lv, err = best
        return {"h_min_mm": lv["h_min_mm"], "cpu_s_per_mm": lv.get("cpu_s_per_mm"),
                "estimated_error_pct": err,
                "reason": f"the cheapest level whose every output's error bar is below "
                          f"{tolerance_pct:g} %"}
    worst = []
    for key, r in results.items():
        pct = r.error_bar_pct
        if pct is None:
            worst.append(f"{key} has no error bar ({r.message})")
        elif not pct < tolerance_pct:
            worst.append(f"{key} ±{pct:.3g} % on the finest level ({r.convergence})")
    return {"h_min_mm": None, "cpu_s_per_mm": None, "estimated_error_pct": None,
            "reason": f"no level meets {tolerance_pct:g} %: " + "; ".join(worst)}
