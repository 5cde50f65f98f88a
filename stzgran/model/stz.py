"""Physics of Lemaître's STZ model: rates, stresses and closed-form solutions.

Everything here is exact (closed form, or one scalar root to machine precision); the
numerical solvers in :mod:`stzgran.solvers` and :mod:`stzgran.thresholds` are checked against it.

Conventions (docs/conventions.md): ρg = 1; x down the slope, y up from the rough base, free
surface at y = H; angles in degrees at the interface; u(0) = 0 and du/dy = 2 ε̇.

Equations (paper's notation; ζ = σ/P, s = sinh(μζ), c = cosh(μζ))::

    ε̇      = E0 √T (Λ s − Δ c)
    dΔ/dt   = (ε̇ − γ ω Δ) / ε0
    dΛ/dt   = γ ω (1 − Λ) / ε0
    dT/dt   = σ ε̇ − α T^{3/2}
    ω(y)    = (1/2ℓ) ∫ ω0(y') exp(−|y − y'|/ℓ) dy',   ω0 = σ ε̇ / P

The exact jamming threshold
---------------------------
At zero amplitude the steady problem linearises to ε̇ = A(θ) K_ℓ[ε̇] with the gain
A(θ) = γ ζ tanh(μζ), ζ = tan θ, and K_ℓ the exponential kernel truncated to [0, H]
(see :func:`kernel_principal_eigenvalue`). A layer flows iff A(θ) κ1(H) > 1, κ1 being the
kernel's principal eigenvalue. The kernel is the Green's function of 1 − ℓ² d²/dy² with
Robin conditions w' = w/ℓ at y = 0 and w' = −w/ℓ at y = H, so its eigenfunctions are
cos(k (y − H/2)) with κ = 1 / (1 + k²ℓ²) and tan(kH/2) = 1/(kℓ). Setting A κ1 = 1 gives
kℓ = q ≡ √(A − 1) and

    H_stop(θ) = (2ℓ / q) · arctan(1/q),    q = √(γ tanθ tanh(μ tanθ) − 1),

for θ > Φ (A > 1), and H_stop = ∞ for θ ≤ Φ. H_stop/ℓ depends only on γ, μ and θ.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from stzgran.errors import InputError
from stzgran.model.brent import brentq
from stzgran.parameters import STZParameters

#: Absolute tolerance on tan Φ for the Coulomb-angle root (tan Φ is O(0.1–1)).
_COULOMB_XTOL = 1e-15
#: Relative tolerance on tan Φ (a few ulps).
_COULOMB_RTOL = 4 * np.finfo(float).eps
#: log of the largest double: results above it overflow.
_LOG_FLOAT_MAX = math.log(np.finfo(float).max)
#: Largest μ tan θ any solver accepts (the one home of this limit). The rates grow as
#: cosh(μζ) and the strain rate as cosh(μζ)^{3/2}: cosh itself is finite up to μζ ≈ 710,
#: but the products the solvers form overflow well before. Measured by ``stzgran bench``
#: (θ = 60°, H = 2 H_stop): the time integrator overflows in its kernel residual at
#: μζ = 250, 300, 340 and crashes in the BDF factorisation at 346 (at 129 and 200 it stops
#: with a reported step-size failure); the steady solver's ε̇ ~ cosh(μζ)^{3/2} stays
#: below ~1e195, and its squares in diagnostics finite, up to 300. One limit for all
#: commands, the strictest: 200.
MAX_MU_ZETA = 200.0


def check_rates(theta_deg, params: STZParameters) -> float:
    """μ tan θ if the model's rates stay inside double precision there, else an InputError
    that states the usable range (see :data:`MAX_MU_ZETA`).

    Parameters
    ----------
    theta_deg : float or array_like
        Inclination(s) in degrees, each in (0°, 90°).
    params : STZParameters

    Returns
    -------
    float
        The largest μ tan θ among the angles.
    """
    theta = np.atleast_1d(check_angle(theta_deg))
    worst = float(theta.max())
    mz = params.mu * math.tan(math.radians(worst))
    if not mz <= MAX_MU_ZETA:
        steepest = math.degrees(math.atan(MAX_MU_ZETA / params.mu))
        raise InputError(
            f"μ tan θ = {mz:.4g} (μ = {params.mu:g}, θ = {worst:.10g}°) is too large: above "
            f"{MAX_MU_ZETA:g} the rates ∝ cosh(μ tan θ)^(3/2) overflow double "
            f"precision; use θ ≤ {steepest:.6g}° with this μ, or μ ≤ "
            f"{MAX_MU_ZETA / math.tan(math.radians(worst)):.4g} at this angle")
    return mz


def check_angle(theta_deg):
    """Validate inclination angles in degrees and return them as a float array.

    Raises
    ------
    InputError
        If any angle is not a finite number strictly between 0° and 90°.
    """
    if type(theta_deg) in (float, np.float64) and 0.0 < theta_deg < 90.0:
        return np.float64(theta_deg)      # the common scalar case, without array checks
    theta = np.asarray(theta_deg, dtype=float)
    bad = ~np.isfinite(theta) | (theta <= 0.0) | (theta >= 90.0)
    if np.any(bad):
        first = theta.reshape(-1)[np.argmax(bad.reshape(-1))]
        raise InputError(
            f"angle {first:g}° is outside (0°, 90°); give the inclination in degrees, "
            "strictly between 0 and 90"
        )
    return theta


def stress_ratio(theta_deg):
    """Stress ratio ζ = σ/P = tan θ on a plane inclined at θ (degrees)."""
    return np.tan(np.radians(check_angle(theta_deg)))


def pressure(y, H, theta_deg):
    """Pressure P(y) = (H − y) cos θ (ρg = 1) in a layer of height H."""
    return (H - np.asarray(y, dtype=float)) * np.cos(np.radians(theta_deg))


def shear_stress(y, H, theta_deg):
    """Shear stress σ(y) = (H − y) sin θ (ρg = 1) in a layer of height H."""
    return (H - np.asarray(y, dtype=float)) * np.sin(np.radians(theta_deg))


def linear_gain(zeta, params: STZParameters):
    """Gain A(ζ) = γ ζ tanh(μζ) of the zero-amplitude steady map.

    A uniform system flows iff A > 1 (the Coulomb criterion); a layer of height H flows
    iff A κ1(H) > 1, κ1 the kernel's principal eigenvalue.
    """
    zeta = np.asarray(zeta, dtype=float)
    return params.gamma * zeta * np.tanh(params.mu * zeta)


def bagnold_coefficient(zeta, params: STZParameters):
    """K(ζ) = sinh(μζ) − cosh(μζ)/(γζ); positive iff ζ > tan Φ.

    Evaluated as cosh(μζ) (tanh(μζ) − 1/(γζ)), which keeps its sign (and does not turn
    into inf − inf) when cosh overflows at μζ ≳ 710; at ζ = 0 (an angle so small that
    tan θ underflows) it is −inf: jammed.
    """
    zeta = np.asarray(zeta, dtype=float)
    mz = params.mu * zeta
    with np.errstate(over="ignore", divide="ignore"):
        return np.cosh(mz) * (np.tanh(mz) - 1.0 / (params.gamma * zeta))


def coulomb_angle(params: STZParameters) -> float:
    """Coulomb yield angle Φ in degrees: the root of tanh(μ tan Φ) = 1/(γ tan Φ).

    The root is found for t = tan Φ on γ t tanh(μt) − 1 = 0, which increases strictly
    from −1 at t = 0 to +∞, so it has exactly one positive root. The bracket
    [0, t_hi] uses γ t tanh(μ t) ≥ γ t min(μt, tanh 1) for t ≤ 1/μ.
    """

    def gain_minus_one(t):
        return params.gamma * t * math.tanh(params.mu * t) - 1.0

    hi = 1.0
    while gain_minus_one(hi) <= 0.0:
        hi *= 2.0
    t = brentq(gain_minus_one, 0.0, hi, xtol=_COULOMB_XTOL, rtol=_COULOMB_RTOL, maxiter=200)
    return math.degrees(math.atan(t))


@dataclass(frozen=True)
class ShearCellState:
    """Steady state of a uniform shear cell at stress ratio ζ = tan θ.

    Attributes
    ----------
    theta_deg, zeta : float
        Angle (degrees) and stress ratio ζ = tan θ.
    coulomb_angle_deg : float
        Φ (degrees).
    flows : bool
        Whether the flowing branch exists and is stable (ζ > tan Φ).
    Delta : float
        Δ = 1/(γζ) on the flowing branch; NaN when jammed (any Δ is then a solution).
    temperature_per_stress : float
        T/σ = E0 K(ζ)/α (Bagnold: T ∝ σ); 0 when jammed.
    strain_rate_per_sqrt_stress : float
        ε̇/√σ = (E0 K)^{3/2}/√α (Bagnold: ε̇ ∝ √σ); 0 when jammed.
    """

    theta_deg: float
    zeta: float
    coulomb_angle_deg: float
    flows: bool
    Delta: float
    temperature_per_stress: float
    strain_rate_per_sqrt_stress: float


def shear_cell(theta_deg: float, params: STZParameters) -> ShearCellState:
    """Closed-form steady state of the uniform shear cell (scene 1) at ζ = tan θ."""
    zeta = float(stress_ratio(theta_deg))
    check_rates(theta_deg, params)
    phi = coulomb_angle(params)
    K = float(bagnold_coefficient(zeta, params))
    flows = bool(float(linear_gain(zeta, params)) > 1.0)
    if not flows:
        return ShearCellState(float(theta_deg), zeta, phi, False, math.nan, 0.0, 0.0)
    # (E0 K)^{3/2} overflows before K does; the log form tells without raising.
    log_rate = 1.5 * math.log(params.E0 * K) - 0.5 * math.log(params.alpha) if K > 0 else 0.0
    if not math.isfinite(K) or log_rate > _LOG_FLOAT_MAX:
        raise InputError(
            f"the strain rate (E0 K)^(3/2)/√α overflows double precision at θ = "
            f"{theta_deg:g}° (E0 = {params.E0:g}, α = {params.alpha:g}); use a smaller E0 "
            "or a larger α"
        )
    return ShearCellState(
        float(theta_deg), zeta, phi, True, 1.0 / (params.gamma * zeta),
        params.E0 * K / params.alpha, math.exp(log_rate),
    )


@dataclass(frozen=True)
class DepthProfile:
    """The fields of a layer through its depth: the base of every profile result (the
    closed form's, the steady solver's, the API's). Arrays have shape (n,), on the nodes.

    Attributes
    ----------
    theta_deg, H : float
        Angle (degrees) and layer height (length unit of ℓ).
    y : ndarray
        Heights above the rough base, 0 ≤ y ≤ H.
    Delta : ndarray
        STZ bias Δ (NaN where the layer is jammed: any Δ is then steady).
    T : ndarray
        Granular temperature.
    strain_rate : ndarray
        ε̇ (du/dy = 2 ε̇).
    omega : ndarray
        Nonlocal STZ creation rate ω.
    u : ndarray
        Velocity down the slope, u(0) = 0.
    """

    theta_deg: float
    H: float
    y: np.ndarray
    Delta: np.ndarray
    T: np.ndarray
    strain_rate: np.ndarray
    omega: np.ndarray
    u: np.ndarray


@dataclass(frozen=True)
class LocalProfile(DepthProfile):
    """Closed-form steady profile of a thick layer (scene 2, ω = ω0), all arrays shape (n,).

    Attributes
    ----------
    theta_deg, H : float
        Angle (degrees) and layer height.
    y : ndarray
        Heights above the base, 0 ≤ y ≤ H.
    Delta, T, strain_rate, omega, u : ndarray
        Δ = 1/(γζ), T = σ E0 K/α, ε̇ = (E0 K)^{3/2} √(σ/α), ω = ζ ε̇ and
        u = (4/3)(E0 K)^{3/2} √(sinθ/α) (H^{3/2} − (H − y)^{3/2}); all zero
        (Δ undefined, NaN) when θ ≤ Φ.
    flows : bool
        θ > Φ.
    """

    flows: bool


def local_profile(theta_deg: float, H: float, y, params: STZParameters) -> LocalProfile:
    """Closed-form local (H ≫ ℓ) steady solution on the inclined plane (scene 2).

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees).
    H : float
        Layer height (> 0), unit of length of ℓ.
    y : array_like, shape (n,)
        Heights 0 ≤ y ≤ H where the profile is wanted.
    params : STZParameters
    """
    if not (math.isfinite(H) and H > 0):
        raise InputError(f"layer height H must be finite and positive, got {H!r}")
    y = np.asarray(y, dtype=float)
    if np.any((y < 0) | (y > H)):
        raise InputError("heights y must lie in [0, H]")
    zeta = float(stress_ratio(theta_deg))
    sin_t = math.sin(math.radians(theta_deg))
    sigma = shear_stress(y, H, theta_deg)
    K = float(bagnold_coefficient(zeta, params))
    flows = K > 0.0
    if not flows:
        zero = np.zeros_like(y)
        return LocalProfile(float(theta_deg), float(H), y, np.full_like(y, np.nan),
                            zero, zero, zero, zero.copy(), False)
    amp = (params.E0 * K) ** 1.5
    T = sigma * params.E0 * K / params.alpha
    rate = amp * np.sqrt(sigma / params.alpha)
    u = (4.0 / 3.0) * amp * math.sqrt(sin_t / params.alpha) * (H ** 1.5 - (H - y) ** 1.5)
    Delta = np.full_like(y, 1.0 / (params.gamma * zeta))
    return LocalProfile(float(theta_deg), float(H), y, Delta, T, rate, zeta * rate, u, True)


def kernel_principal_eigenvalue(H, ell):
    """Principal eigenvalue κ1 of the exponential kernel truncated to [0, H] (cached: the
    solvers ask for it several times per height).

    K_ℓ[f](y) = (1/2ℓ) ∫_0^H f(y') exp(−|y − y'|/ℓ) dy'. Its eigenfunctions are
    cos(k (y − H/2)) with κ = 1/(1 + k²ℓ²); the principal one has x = kH/2 the root in
    (0, π/2) of x tan x = H/(2ℓ). κ1 increases from 0 (H → 0) to 1 (H → ∞).

    Parameters
    ----------
    H : float
        Layer height (> 0).
    ell : float
        Kernel range ℓ (> 0).

    Returns
    -------
    float
    """
    return _kernel_principal_eigenvalue(float(H), float(ell))


@functools.lru_cache(maxsize=1024)
def _kernel_principal_eigenvalue(H: float, ell: float) -> float:
    beta = H / (2.0 * ell)

    def f(x):
        return x * math.sin(x) - beta * math.cos(x)

    x = brentq(f, 0.0, math.pi / 2.0, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
    k_ell = 2.0 * x * ell / H
    return 1.0 / (1.0 + k_ell * k_ell)


def gain_defect(theta_deg, H, params: STZParameters) -> float:
    """A κ1(H) − 1: positive iff a layer of height H flows at θ (zero at H_stop).

    Near H_stop it sets the flowing amplitude (b ∝ A κ1 − 1) and how much the shared
    rounding errors of the steady solvers are amplified (by 1/(A κ1 − 1)).
    """
    return float(linear_gain(stress_ratio(theta_deg), params)) \
        * kernel_principal_eigenvalue(H, params.ell) - 1.0


def hstop_exact(theta_deg, params: STZParameters):
    """Exact jamming height H_stop(θ) = (2ℓ/q) arctan(1/q), q = √(γ tanθ tanh(μ tanθ) − 1).

    Parameters
    ----------
    theta_deg : float or array_like
        Inclination(s) in degrees, in (0°, 90°).
    params : STZParameters

    Returns
    -------
    float or ndarray
        H_stop in the length unit of ℓ; ``inf`` where θ ≤ Φ: below the Coulomb angle A ≤ 1, so A κ1(H) < 1 and the
        layer jams at every height.
    """
    zeta = stress_ratio(theta_deg)
    excess = linear_gain(zeta, params) - 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.sqrt(np.where(excess > 0, excess, np.nan))
        h = 2.0 * params.ell * np.arctan(1.0 / q) / q
    h = np.where(excess > 0, h, np.inf)
    return float(h) if np.ndim(h) == 0 else h


def strain_rate(T, Delta, Lambda, zeta, params: STZParameters):
    """ε̇ = E0 √T (Λ sinh(μζ) − Δ cosh(μζ)); T is clipped at 0 (√T needs T ≥ 0).

    Evaluated as E0 √T cosh(μζ) (Λ tanh(μζ) − Δ) for the same reason as
    :func:`bagnold_coefficient`.
    """
    mz = params.mu * np.asarray(zeta, dtype=float)
    return params.E0 * np.sqrt(np.maximum(T, 0.0)) * np.cosh(mz) * (Lambda * np.tanh(mz) - Delta)


def steady_residuals(Delta, T, rate, omega, sigma, zeta, params: STZParameters):
    """Residuals of the three steady equations with Λ = 1, arrays of one shape.

    Returns
    -------
    tuple of ndarray
        (ε̇ − E0 √T (s − Δ c),  ε̇ − γ ω Δ,  σ ε̇ − α T^{3/2}).
    """
    r_rate = rate - strain_rate(T, Delta, 1.0, zeta, params)
    r_bias = rate - params.gamma * omega * Delta
    r_temp = sigma * rate - params.alpha * np.maximum(T, 0.0) ** 1.5
    return r_rate, r_bias, r_temp
