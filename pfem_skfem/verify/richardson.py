"""Richardson extrapolation and the grid convergence index (GCI) of a sequence of mesh levels.

The yardstick of every comparison with the paper is a converged reference with an error bar
(issue 15 item 1; since issue 29 part of the package, under :mod:`pfem_skfem.verify`, which
``pfem-skfem verify`` and ``validation/verification/`` use). Given one output (a force, a temperature, a thickness: any scalar, in any unit) computed
on three or more meshes of representative sizes h (any length unit: only ratios of h enter), this
module estimates the observed order of convergence p, the value extrapolated to h → 0 and the
discretization error of each level, following the procedure of

    Celik, Ghia, Roache, Freitas, Coleman, Raad (2008), "Procedure for estimation and reporting of
    uncertainty due to discretization in CFD applications", J. Fluids Eng. 130, 078001

(the GCI procedure, built on Roache's grid convergence index). Levels are numbered from the finest,
1, to the coarsest, n; :math:`r_{21} = h_2/h_1`, :math:`r_{32} = h_3/h_2`,
:math:`\\varepsilon_{21} = \\phi_2 - \\phi_1`, :math:`\\varepsilon_{32} = \\phi_3 - \\phi_2`,
:math:`s = \\operatorname{sign}(\\varepsilon_{32}/\\varepsilon_{21})`. The order solves (Celik's
Eqs. 3a-c)

.. math::

    p = \\frac{1}{\\ln r_{21}} \\left| \\ln\\left|\\frac{\\varepsilon_{32}}{\\varepsilon_{21}}\\right|
        + q(p) \\right|, \\qquad q(p) = \\ln \\frac{r_{21}^p - s}{r_{32}^p - s},

by fixed-point iteration (closed form when :math:`r_{21} = r_{32}`, where q = 0); the extrapolated
value is :math:`\\phi_{ext} = (r_{21}^p \\phi_1 - \\phi_2)/(r_{21}^p - 1)` (Eq. 4) and the fine-grid
index :math:`GCI_{fine}^{21} = F_s\\, e_a^{21}/(r_{21}^p - 1)` with
:math:`e_a^{21} = |(\\phi_1 - \\phi_2)/\\phi_1|` and the safety factor :math:`F_s = 1.25` for three
or more levels (Eq. 5).

The error of every level i is stated in the same form: :math:`GCI_i = F_s |\\phi_{ext} - \\phi_i| /
|\\phi_i|` (relative) and :math:`F_s |\\phi_{ext} - \\phi_i|` (absolute, in the unit of φ: the
error bar to print beside the value). For the finest level this *is* Celik's
:math:`GCI_{fine}^{21}`; for the second it is Roache's coarse-grid index of the finest pair, which
equals Celik's :math:`GCI_{fine}^{32}` when the levels are in the asymptotic range.

No extrapolation is claimed when the sequence does not converge monotonically:

* **oscillatory**: the consecutive differences change sign (anywhere in the given sequence: pass only
  the levels you trust);
* **divergent**: the finest three levels give no positive order. With :math:`\\phi = \\phi_0 + C
  h^p` the ratio :math:`\\varepsilon_{32}/\\varepsilon_{21} = r_{21}^p (r_{32}^p - 1)/(r_{21}^p - 1)`
  grows monotonically with p from :math:`\\ln r_{32}/\\ln r_{21}` at p → 0 (proved in
  :func:`_order`), so the sequence diverges when :math:`|\\varepsilon_{32}/\\varepsilon_{21}| \\le \\ln
  r_{32}/\\ln r_{21}` (≤ 1 for a constant ratio): the differences do not shrink as a power of h;
* **indeterminate**: one of the two finest differences is not larger than the ``noise`` given (by
  default: exactly zero), so their ratio, and p, mean nothing;
* **constant**: every difference is within the noise: the value is mesh-independent to the noise,
  which is then the error bar.

In these cases the error bar of each level is the spread of the sequence, max φ − min φ (the whole
band the levels span, since a level may sit at either end of it; Stern et al. 2001 quote half of it
as the uncertainty about the band's middle), and ``extrapolated`` and ``order`` are None.

With four or more levels :func:`least_squares` fits :math:`\\phi_0 + C h^p` to all of them (Eça &
Hoekstra 2014, J. Comput. Phys. 262: 104-130, their least-squares GCI with the fit's standard
deviation added to the error bar).

Usage::

    from pfem_skfem.verify import richardson
    res = richardson([0.002, 0.004, 0.008], [181.1, 181.9, 183.4])
    res.extrapolated, res.order, res.gci, res.error_bar, res.convergence
    print(res.describe())

    python validation/verification/richardson.py 0.002:181.1 0.004:181.9 0.008:183.4   # from a shell
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

__all__ = ["Richardson", "richardson", "least_squares", "observed_order", "SAFETY_FACTOR"]

#: Celik et al. (2008): F_s = 1.25 for three or more levels (3.0 for two)
SAFETY_FACTOR = 1.25

_EPS = np.finfo(float).eps


@dataclass(frozen=True)
class Richardson:
    """The result of :func:`richardson` or :func:`least_squares`.

    Arrays are per level, finest first (the order of ``h``); differences and ratios are per
    consecutive pair (finest pair first). Values are in the unit of the output given; relative
    quantities are fractions (0.01 = 1 %).

    Attributes
    ----------
    h : ndarray
        Representative mesh size of each level, ascending (finest first).
    values : ndarray
        The output on each level.
    ratios : ndarray
        Refinement ratios :math:`r_{i+1,i} = h_{i+1}/h_i` (> 1), length n − 1.
    differences : ndarray
        :math:`\\varepsilon_{i+1,i} = \\phi_{i+1} - \\phi_i` (coarser minus finer), length n − 1.
    convergence : str
        ``"monotone"``, ``"oscillatory"``, ``"divergent"``, ``"indeterminate"`` or ``"constant"``
        (module docstring); only ``"monotone"`` has an extrapolation.
    order : float or None
        Observed order of convergence p (None unless monotone).
    extrapolated : float or None
        The value extrapolated to h → 0 (None unless monotone).
    approx_rel_error : ndarray
        :math:`e_a^{i+1,i} = |(\\phi_i - \\phi_{i+1})/\\phi_i|` of each level against the next
        coarser one; NaN for the coarsest.
    extrapolated_rel_error : ndarray
        :math:`e_{ext,i} = |(\\phi_{ext} - \\phi_i)/\\phi_{ext}|`; NaN without an extrapolation.
    gci : ndarray
        Relative error estimate of each level: :math:`F_s |\\phi_{ext} - \\phi_i|/|\\phi_i|`, or the
        spread over :math:`|\\phi_i|` without an extrapolation.
    error_bar : ndarray
        The same in the unit of the output: :math:`F_s |\\phi_{ext} - \\phi_i|` (least squares: plus
        the fit's standard deviation and the level's residual), or the spread.
    spread : float
        max φ − min φ over the levels.
    safety_factor : float
        :math:`F_s`.
    method : str
        ``"celik"`` (the finest three levels) or ``"least_squares"`` (all levels).
    triplet_orders : tuple
        Observed order of each consecutive triple of levels, finest first (None where a triple
        does not converge monotonically): a sequence in the asymptotic range gives similar values.
    iterations : int
        Fixed-point iterations used for p (0: closed form or not computed).
    order_method : str
        How p was solved: ``"closed form"`` (constant ratio), ``"fixed point"`` (Celik's iteration),
        ``"brent"`` (the fallback where that iteration does not contract), ``"least squares"``, or
        ``""`` (no order).
    residual_std : float or None
        Least squares: standard deviation of the fit residuals (None for ``"celik"``).
    asymptotic_ratio : float or None
        :math:`GCI_{fine}^{32}/(r_{21}^p GCI_{fine}^{21})` of the finest three levels, with
        :math:`GCI_{fine}^{32} = F_s e_a^{32}/(r_{32}^p - 1)`: close to 1 in the asymptotic range
        (|φ1/φ2| for an exact power law); None without an extrapolation.
    message : str
        One sentence: what was found and, without an extrapolation, why none is claimed.
    """

    h: np.ndarray
    values: np.ndarray
    ratios: np.ndarray
    differences: np.ndarray
    convergence: str
    order: float | None
    extrapolated: float | None
    approx_rel_error: np.ndarray
    extrapolated_rel_error: np.ndarray
    gci: np.ndarray
    error_bar: np.ndarray
    spread: float
    safety_factor: float = SAFETY_FACTOR
    method: str = "celik"
    triplet_orders: tuple = field(default_factory=tuple)
    iterations: int = 0
    residual_std: float | None = None
    asymptotic_ratio: float | None = None
    order_method: str = ""
    message: str = ""

    @property
    def extrapolates(self) -> bool:
        """True when an extrapolated value and an order are claimed (monotone convergence)."""
        return self.extrapolated is not None

    def level(self, h: float, rtol: float = 1e-6) -> int:
        """Index of the level of mesh size ``h`` (relative tolerance ``rtol``)."""
        hits = np.flatnonzero(np.isclose(self.h, h, rtol=rtol, atol=0.0))
        if hits.size == 0:
            raise KeyError(f"no level with h = {h:g} (levels: {', '.join(f'{x:g}' for x in self.h)})")
        return int(hits[0])

    def to_dict(self) -> dict:
        """Plain JSON-able dict (arrays as lists, NaN as None)."""
        out = {}
        for k, v in asdict(self).items():
            if isinstance(v, np.ndarray):
                v = [None if not np.isfinite(x) else float(x) for x in v]
            elif isinstance(v, float) and not math.isfinite(v):
                v = None
            elif isinstance(v, tuple):
                v = list(v)
            out[k] = v
        return out

    def describe(self) -> str:
        """A few lines: the levels, the order, the extrapolation and each level's error bar."""
        lines = [f"{self.method}: {self.convergence}; {self.message}"]
        for i, (h, v) in enumerate(zip(self.h, self.values)):
            lines.append(f"  h = {h:<10.6g} value = {v:<12.6g} GCI = {100 * self.gci[i]:.3g} % "
                         f"(± {self.error_bar[i]:.4g})")
        if self.extrapolates:
            lines.append(f"  extrapolated = {self.extrapolated:.6g}, observed order p = {self.order:.4g}")
        return "\n".join(lines)


def _sign_changes(eps: np.ndarray) -> bool:
    nz = eps[eps != 0.0]
    return bool(np.any(np.sign(nz[1:]) != np.sign(nz[:-1])))


def _log_ratio(p: float, r21: float, r32: float) -> float:
    """ln(ε32/ε21) of an exact power law of order p > 0: p ln r21 + ln(r32^p − 1) − ln(r21^p − 1)."""
    a21, a32 = math.log(r21), math.log(r32)
    return p * a21 + math.log(math.expm1(p * a32)) - math.log(math.expm1(p * a21))


def _order(eps21: float, eps32: float, r21: float, r32: float, *,
           max_iter: int = 500) -> tuple[float | None, int, str]:
    """Observed order of the monotone triple (ε21, ε32 of one sign): ``(p, iterations, how)``, with
    ``how`` one of ``"closed form"`` (r21 = r32), ``"fixed point"`` (Celik's iteration) or
    ``"brent"`` (the fallback); ``(None, 0, "none")`` when no positive order exists (divergence).

    With :math:`\\phi = \\phi_0 + C h^p`, :math:`L(p) = \\ln(\\varepsilon_{32}/\\varepsilon_{21}) = p \\ln
    r_{21} + \\ln(r_{32}^p - 1) - \\ln(r_{21}^p - 1)`. Writing :math:`a = \\ln r` and
    :math:`g(a) = a/(1 - e^{-ap})`, :math:`L'(p) = \\ln r_{21} + g(\\ln r_{32}) - g(\\ln r_{21})`;
    g increases with a and :math:`g(a) - a = a/(e^{ap} - 1)` decreases with a, so
    :math:`L'(p) > \\min(\\ln r_{21}, \\ln r_{32}) > 0` in both cases r32 ≥ r21 and r32 < r21: L
    increases strictly from :math:`\\ln(\\ln r_{32}/\\ln r_{21})` (p → 0) to ∞, and the root is unique
    when it exists.

    Celik's fixed-point map (his Eq. 3a-c with s = 1) has the slope
    :math:`(g(\\ln r_{21}) - g(\\ln r_{32}))/\\ln r_{21}`, which tends to
    :math:`(1 - \\ln r_{32}/\\ln r_{21})/2` as p → 0: it contracts for ratios of similar size and
    diverges where one ratio is much larger than the other (e.g. r21 = 1.25, r32 = 3, slope ≈ −2.4
    at p = 1). The iteration stops when a step is below 4 ulp, or below 1e-12 and no longer shrinking
    (round-off stagnation); if it has not, within ``max_iter`` iterations, or its steps grow, or
    it left the domain, the root is bracketed and solved by Brent's method to round-off.
    """
    rho = eps32 / eps21
    a21, a32 = math.log(r21), math.log(r32)
    if not rho > a32 / a21:
        return None, 0, "none"
    log_rho = math.log(rho)
    if math.isclose(r21, r32, rel_tol=4 * _EPS, abs_tol=0.0):
        return log_rho / a21, 0, "closed form"      # q(p) = 0
    p = abs(log_rho) / a21
    step_prev = math.inf
    for k in range(1, max_iter + 1):
        try:
            q = math.log(math.expm1(p * a21) / math.expm1(p * a32))
        except (ValueError, OverflowError, ZeroDivisionError):
            break
        p_new = abs(log_rho + q) / a21
        step = abs(p_new - p)
        scale = max(p_new, 1.0)
        if step <= 4 * _EPS * scale or (step <= 1e-12 * scale and step >= step_prev):
            return p_new, k, "fixed point"
        if not math.isfinite(p_new) or p_new <= 0.0 or (k > 3 and step > step_prev > 1e-12 * scale):
            break                                   # left the domain, or not contracting
        p, step_prev = p_new, step
    from scipy.optimize import brentq

    lo, hi = 1e-8, 1.0
    while _log_ratio(hi, r21, r32) < log_rho:
        hi *= 2.0
        if hi > 1e4:
            return None, 0, "none"
    root = brentq(lambda x: _log_ratio(x, r21, r32) - log_rho, lo, hi, xtol=1e-300,
                  rtol=4 * _EPS, maxiter=500)
    return root, k, "brent"


def observed_order(h, values) -> float | None:
    """Observed order of convergence of the finest three levels of ``(h, values)`` (None unless the
    three converge monotonically). Shorthand for ``richardson(h, values).order``."""
    return richardson(h, values).order


def _prepare(h, values, minimum: int) -> tuple[np.ndarray, np.ndarray]:
    h = np.asarray(h, dtype=float)
    phi = np.asarray(values, dtype=float)
    if h.ndim != 1 or h.shape != phi.shape:
        raise ValueError(f"h and values must be 1-D of the same length (got {h.shape} and {phi.shape})")
    if h.size < minimum:
        raise ValueError(f"{h.size} level(s) given: at least {minimum} are needed")
    if not (np.all(np.isfinite(h)) and np.all(h > 0)):
        raise ValueError("every mesh size h must be a finite number > 0")
    if not np.all(np.isfinite(phi)):
        raise ValueError("every value must be finite")
    order = np.argsort(h, kind="stable")
    h, phi = h[order], phi[order]
    if np.any(np.diff(h) <= 0):
        raise ValueError("two levels have the same mesh size h")
    return h, phi


def _no_extrapolation(h, phi, ratios, eps, convergence, message, fs, method, triplets,
                      bar: float | None = None) -> Richardson:
    spread = float(phi.max() - phi.min())
    bar = spread if bar is None else bar
    with np.errstate(divide="ignore", invalid="ignore"):
        ea = np.append(np.abs(eps / phi[:-1]), np.nan)
        gci = np.full(phi.shape, bar) / np.abs(phi)
    return Richardson(h=h, values=phi, ratios=ratios, differences=eps, convergence=convergence,
                      order=None, extrapolated=None, approx_rel_error=ea,
                      extrapolated_rel_error=np.full(phi.shape, np.nan), gci=gci,
                      error_bar=np.full(phi.shape, bar), spread=spread, safety_factor=fs,
                      method=method, triplet_orders=triplets, message=message)


def _triplet_orders(ratios, eps) -> tuple:
    out = []
    for i in range(len(eps) - 1):
        e21, e32 = eps[i], eps[i + 1]
        if e21 == 0.0 or e32 == 0.0 or (e21 > 0) != (e32 > 0):
            out.append(None)
        else:
            out.append(_order(e21, e32, ratios[i], ratios[i + 1])[0])
    return tuple(out)


def _classify(h, phi, noise: float, fs: float, method: str):
    """Ratios, differences, triplet orders and, for a sequence that does not converge monotonically,
    the :class:`Richardson` that says so (else None)."""
    ratios = h[1:] / h[:-1]
    eps = phi[1:] - phi[:-1]
    triplets = _triplet_orders(ratios, eps)
    big = np.abs(eps) > noise
    if not big.any():
        return ratios, eps, triplets, _no_extrapolation(
            h, phi, ratios, eps, "constant",
            f"every difference between levels is within the noise {noise:g}: mesh-independent to it, "
            f"no order to observe", fs, method, triplets, bar=max(noise, float(phi.max() - phi.min())))
    if not (big[0] and big[1]):
        return ratios, eps, triplets, _no_extrapolation(
            h, phi, ratios, eps, "indeterminate",
            f"a difference of the finest three levels is within the noise {noise:g}: their ratio "
            f"gives no order; no extrapolation claimed, the spread is the error bar",
            fs, method, triplets)
    if _sign_changes(np.where(big, eps, 0.0)):
        return ratios, eps, triplets, _no_extrapolation(
            h, phi, ratios, eps, "oscillatory",
            "the differences between levels change sign (oscillatory convergence): no extrapolation "
            "claimed, the spread is the error bar", fs, method, triplets)
    return ratios, eps, triplets, None


def richardson(h, values, *, safety_factor: float = SAFETY_FACTOR, noise: float = 0.0) -> Richardson:
    """Richardson extrapolation and GCI of one output on three or more mesh levels (Celik et al. 2008).

    Parameters
    ----------
    h : array_like
        Representative mesh size of each level (any length unit; any order: the levels are sorted
        finest first). Ratios h_coarse/h_fine may differ from pair to pair.
    values : array_like
        The output on each level (any unit).
    safety_factor : float, optional
        :math:`F_s` of the GCI (1.25: Celik et al.'s value for three or more levels).
    noise : float, optional
        Scatter of the values not due to the mesh (same unit as ``values``; e.g. the run-to-run
        spread of a time-averaged output). Differences not larger than it count as zero
        (``"constant"`` or ``"indeterminate"``, module docstring). Default 0: exact values.

    Returns
    -------
    Richardson
        With an extrapolation only for monotone convergence; the order and the extrapolation come
        from the finest three levels, the flags from all levels given.

    Raises
    ------
    ValueError
        Fewer than three levels, a non-positive or repeated h, or a non-finite value.
    """
    h, phi = _prepare(h, values, 3)
    ratios, eps, triplets, bad = _classify(h, phi, float(noise), safety_factor, "celik")
    if bad is not None:
        return bad
    p, iterations, how = _order(eps[0], eps[1], ratios[0], ratios[1])
    if p is None:
        lim = math.log(ratios[1]) / math.log(ratios[0])
        return _no_extrapolation(
            h, phi, ratios, eps, "divergent",
            f"|eps32/eps21| = {abs(eps[1] / eps[0]):.4g} <= ln r32/ln r21 = {lim:.4g}: the differences "
            f"do not shrink as a positive power of h (divergence); no extrapolation claimed, the "
            f"spread is the error bar", safety_factor, "celik", triplets)
    rp = math.exp(p * math.log(ratios[0]))
    ext = phi[0] - eps[0] / (rp - 1.0)            # = (r^p phi1 - phi2) / (r^p - 1), Celik's Eq. 4
    return _result(h, phi, ratios, eps, p, ext, safety_factor, "celik", triplets, iterations,
                   f"monotone convergence, observed order {p:.4g} from the finest three levels "
                   f"({how})", order_method=how)


def _result(h, phi, ratios, eps, p, ext, fs, method, triplets, iterations, message,
            extra_bar=None, residual_std=None, order_method="") -> Richardson:
    dev = np.abs(ext - phi)
    bar = fs * dev if extra_bar is None else fs * dev + extra_bar
    with np.errstate(divide="ignore", invalid="ignore"):   # a zero value: its relative errors are inf
        r21p, r32p = ratios[0] ** p, ratios[1] ** p
        gci21 = fs * np.abs(eps[0] / phi[0]) / (r21p - 1.0)
        gci32 = fs * np.abs(eps[1] / phi[1]) / (r32p - 1.0)
        asym = float(gci32 / (r21p * gci21)) if 0 < gci21 < np.inf and gci32 < np.inf else None
        ea = np.append(np.abs(eps / phi[:-1]), np.nan)
        eext = dev / abs(ext) if ext != 0 else np.full(phi.shape, np.nan)
        gci = bar / np.abs(phi)
    return Richardson(h=h, values=phi, ratios=ratios, differences=eps, convergence="monotone",
                      order=float(p), extrapolated=float(ext), approx_rel_error=ea,
                      extrapolated_rel_error=eext, gci=gci, error_bar=bar,
                      spread=float(phi.max() - phi.min()), safety_factor=fs, method=method,
                      triplet_orders=triplets, iterations=iterations, residual_std=residual_std,
                      asymptotic_ratio=asym, order_method=order_method, message=message)


def least_squares(h, values, *, safety_factor: float = SAFETY_FACTOR, noise: float = 0.0,
                  p_min: float = 0.05, p_max: float = 10.0) -> Richardson:
    """Least-squares fit of :math:`\\phi_0 + C h^p` to four or more levels (Eça & Hoekstra 2014).

    The fit minimizes :math:`\\sum_i (\\phi_i - \\phi_0 - C h_i^p)^2`: for each p the best
    :math:`\\phi_0, C` are a linear least-squares problem, so p is found by a bounded scalar search
    of the residual on (0, ``p_max``] and then polished together with :math:`\\phi_0, C` by
    :func:`scipy.optimize.least_squares`. The error bar of level i is
    :math:`F_s |\\phi_0 - \\phi_i| + \\sigma + |\\phi_i - \\phi_{fit,i}|` with σ the standard deviation
    of the residuals (n − 3 degrees of freedom); the same flags as :func:`richardson` apply (over all
    levels), and a fit whose order reaches the bounds (``p_min`` or ``p_max``) claims no
    extrapolation: as p → 0, φ₀ + C h^p tends to a line in ln h with φ₀ and C of opposite infinite
    signs, a fit of any trend that is not a power law, whose φ₀ is not a limit.

    Parameters
    ----------
    h, values, safety_factor, noise
        As in :func:`richardson`; at least four levels.
    p_min, p_max : float, optional
        Smallest and largest order searched.

    Returns
    -------
    Richardson
        ``method = "least_squares"``, ``residual_std`` set.
    """
    from scipy.optimize import least_squares as _lsq
    from scipy.optimize import minimize_scalar

    h, phi = _prepare(h, values, 4)
    ratios, eps, triplets, bad = _classify(h, phi, float(noise), safety_factor, "least_squares")
    if bad is not None:
        return bad
    x = h / h[0]                                   # scaled sizes: x^p stays of order 1 to r^p_max

    def linear(p):
        a = np.column_stack([np.ones_like(x), x ** p])
        coef, *_ = np.linalg.lstsq(a, phi, rcond=None)
        return coef, float(np.sum((a @ coef - phi) ** 2))

    grid = np.linspace(p_min, p_max, 200)
    ss = [linear(p)[1] for p in grid]
    k = int(np.argmin(ss))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    p0 = minimize_scalar(lambda p: linear(p)[1], bounds=(lo, hi), method="bounded",
                         options={"xatol": 1e-10}).x
    (f0, c), _ = linear(p0)
    fit = _lsq(lambda z: z[0] + z[1] * x ** z[2] - phi, [f0, c, p0],
               bounds=([-np.inf, -np.inf, p_min], [np.inf, np.inf, p_max]),
               x_scale=[max(abs(f0), 1.0), max(abs(c), 1e-300), 1.0], xtol=1e-15, ftol=1e-15, gtol=1e-15)
    f0, c, p = (float(v) for v in fit.x)
    resid = f0 + c * x ** p - phi
    dof = h.size - 3
    sigma = float(math.sqrt(np.sum(resid ** 2) / dof))
    if p <= p_min * (1 + 1e-6) or p >= p_max * (1 - 1e-6):
        return _no_extrapolation(
            h, phi, ratios, eps, "divergent",
            f"the least-squares order reaches its bound (p = {p:.3g}, allowed ({p_min:g}, {p_max:g})): no "
            f"power law of h fits; no extrapolation claimed, the spread is the error bar",
            safety_factor, "least_squares", triplets)
    res = _result(h, phi, ratios, eps, p, f0, safety_factor, "least_squares", triplets, 0,
                  f"least-squares fit of all {h.size} levels, order {p:.4g}, residual std {sigma:.3g}",
                  extra_bar=sigma + np.abs(resid), residual_std=sigma, order_method="least squares")
    return res
