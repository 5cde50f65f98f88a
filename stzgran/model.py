"""The model's exact formulas and closed-form states, and the H_stop laws it is compared with."""

import functools
import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from stzgran.parameters import STZParameters
from stzgran.status import InputError

#: Largest μ tan θ any solver accepts: the solvers' products of cosh(μζ)^{3/2} overflow above.
MAX_MU_ZETA = 200.0


def check_angle(theta_deg):
    """Angles in degrees as a float array; an InputError unless each is finite in (0°, 90°)."""
    if type(theta_deg) in (float, np.float64) and 0.0 < theta_deg < 90.0:
        return np.float64(theta_deg)  # the common scalar case, without array checks
    kind = np.asarray(theta_deg).dtype.kind
    if kind not in "iuf":  # a bool, a string or an object is no angle
        raise InputError(f"an angle must be a number (a float, degrees) or an array of "
                         f"numbers, got {type(theta_deg).__name__} {theta_deg!r:.40}")
    theta = np.asarray(theta_deg, dtype=float)
    bad = ~np.isfinite(theta) | (theta <= 0.0) | (theta >= 90.0)
    if np.any(bad):
        first = theta.reshape(-1)[np.argmax(bad.reshape(-1))]
        raise InputError(f"angle {first:g}° is outside (0°, 90°); give the inclination in degrees")
    return theta


def check_rates(theta_deg, params: STZParameters) -> float:
    """The largest μ tan θ among the angles (degrees); an InputError above :data:`MAX_MU_ZETA`."""
    worst = float(np.atleast_1d(check_angle(theta_deg)).max())
    mz = params.mu * math.tan(math.radians(worst))
    if not mz <= MAX_MU_ZETA:
        steepest = math.degrees(math.atan(MAX_MU_ZETA / params.mu))
        raise InputError(f"μ tan θ = {mz:.4g} (μ = {params.mu:g}, θ = {worst:.10g}°) is too "
                         f"large: above {MAX_MU_ZETA:g} the rates overflow; use θ ≤ "
                         f"{steepest:.6g}° or μ ≤ {MAX_MU_ZETA / mz * params.mu:.4g}")
    return mz


def stress_ratio(theta_deg):
    """Stress ratio ζ = σ/P = tan θ on a plane inclined at θ (degrees)."""
    return np.tan(np.radians(check_angle(theta_deg)))


def shear_stress(y, H, theta_deg):
    """Shear stress σ(y) = (H − y) sin θ (ρg = 1) in a layer of height H."""
    return (H - np.asarray(y, dtype=float)) * np.sin(np.radians(theta_deg))


def linear_gain(zeta, params: STZParameters):
    """Gain A(ζ) = γ ζ tanh(μζ): a uniform system flows iff A > 1, a layer iff A κ1(H) > 1."""
    zeta = np.asarray(zeta, dtype=float)
    return params.gamma * zeta * np.tanh(params.mu * zeta)


def bagnold_coefficient(zeta, params: STZParameters):
    """K(ζ) = sinh(μζ) − cosh(μζ)/(γζ), positive iff ζ > tan Φ (−inf at ζ = 0)."""
    zeta = np.asarray(zeta, dtype=float)
    mz = params.mu * zeta
    # The tanh form keeps its sign where cosh overflows (μζ ≳ 710), not inf − inf.
    with np.errstate(over="ignore", divide="ignore"):
        return np.cosh(mz) * (np.tanh(mz) - 1.0 / (params.gamma * zeta))


def strain_rate(T, Delta, Lambda, zeta, params: STZParameters):
    """ε̇ = E0 √T (Λ sinh(μζ) − Δ cosh(μζ)), T clipped at 0 (tanh form, as K(ζ))."""
    mz = params.mu * np.asarray(zeta, dtype=float)
    return params.E0 * np.sqrt(np.maximum(T, 0.0)) * np.cosh(mz) * (Lambda * np.tanh(mz) - Delta)


def coulomb_angle(params: STZParameters) -> float:
    """Coulomb yield angle Φ in degrees: the root of tanh(μ tan Φ) = 1/(γ tan Φ)."""
    from scipy.optimize import brentq

    def gain_minus_one(t):  # increases strictly from −1 at t = 0: double hi until it brackets
        return params.gamma * t * math.tanh(params.mu * t) - 1.0

    hi = 1.0
    while gain_minus_one(hi) <= 0.0:
        hi *= 2.0
    t = brentq(gain_minus_one, 0.0, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
    return math.degrees(math.atan(t))


@functools.lru_cache(maxsize=1024)
def kernel_principal_eigenvalue(H: float, ell: float) -> float:
    """κ1 = 1/(1 + k²ℓ²) of the kernel K_ℓ on [0, H], x = kH/2 ∈ (0, π/2) with x tan x = H/(2ℓ)."""
    from scipy.optimize import brentq

    beta = float(H) / (2.0 * float(ell))
    x = brentq(lambda x: x * math.sin(x) - beta * math.cos(x), 0.0, math.pi / 2.0,
               xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
    return 1.0 / (1.0 + (x / beta) ** 2)


def gain_defect(theta_deg, H, params: STZParameters) -> float:
    """A κ1(H) − 1: positive iff a layer of height H flows at θ, zero at H_stop."""
    gain = float(linear_gain(stress_ratio(theta_deg), params))
    return gain * kernel_principal_eigenvalue(H, params.ell) - 1.0


def hstop_exact(theta_deg, params: STZParameters):
    """H_stop(θ) = (2ℓ/q) arctan(1/q), q = √(A(tan θ) − 1), θ in degrees (float or shape (n,)),
    in the unit of ℓ, ``inf`` at θ ≤ Φ."""
    excess = linear_gain(stress_ratio(theta_deg), params) - 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.sqrt(np.where(excess > 0, excess, np.nan))
        h = 2.0 * params.ell * np.arctan(1.0 / q) / q
    return _scalar_or_array(np.where(excess > 0, h, np.inf))


def _scalar_or_array(h):
    return float(h) if np.ndim(h) == 0 else h


#: Uniform shear cell at θ (degrees), Φ in degrees; if it ``flows``, Δ = 1/(γζ), T/σ = E0 K/α,
#: ε̇/√σ = (E0 K)^{3/2}/√α, else NaN, 0, 0.
ShearCellState = namedtuple("ShearCellState", (
    "theta_deg", "zeta", "coulomb_angle_deg", "flows", "Delta", "temperature_per_stress",
    "strain_rate_per_sqrt_stress"))


def shear_cell(theta_deg: float, params: STZParameters) -> ShearCellState:
    """Closed-form steady state of the uniform shear cell (scene 1) at ζ = tan θ."""
    zeta = float(stress_ratio(theta_deg))
    check_rates(theta_deg, params)
    phi = coulomb_angle(params)
    K = float(bagnold_coefficient(zeta, params))
    if not float(linear_gain(zeta, params)) > 1.0:
        return ShearCellState(float(theta_deg), zeta, phi, False, math.nan, 0.0, 0.0)
    # (E0 K)^{3/2} overflows before K does; the log form tells without raising.
    log_rate = 1.5 * math.log(params.E0 * K) - 0.5 * math.log(params.alpha) if K > 0 else 0.0
    if not math.isfinite(K) or log_rate > math.log(np.finfo(float).max):
        raise InputError(f"the strain rate (E0 K)^(3/2)/√α overflows at θ = {theta_deg:g}° (E0 "
                         f"= {params.E0:g}, α = {params.alpha:g}); use a smaller E0 or larger α")
    return ShearCellState(float(theta_deg), zeta, phi, True, 1.0 / (params.gamma * zeta),
                          params.E0 * K / params.alpha, math.exp(log_rate))


@dataclass(frozen=True)
class DepthProfile:
    """A layer's fields through its depth: θ (degrees), H (ℓ's unit), nodes 0 ≤ y ≤ H and there
    Δ (NaN where jammed), T, ε̇ (du/dy = 2 ε̇), ω, u (u(0) = 0), shape (n,)."""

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
    """Closed-form thick-layer profile (:func:`local_profile`), zero (Δ NaN) unless ``flows``."""

    flows: bool


def local_profile(theta_deg: float, H: float, y, params: STZParameters) -> LocalProfile:
    """Closed-form local (H ≫ ℓ) steady solution at θ (degrees), H and nodes y, shape (n,)."""
    y = np.asarray(y, dtype=float)
    zeta = float(stress_ratio(theta_deg))
    K = max(float(bagnold_coefficient(zeta, params)), 0.0)  # K ≤ 0: jammed, all zero
    amp = (params.E0 * K) ** 1.5
    sigma = shear_stress(y, H, theta_deg)
    rate = amp * np.sqrt(sigma / params.alpha)
    sin_t = math.sin(math.radians(theta_deg))
    u = (4.0 / 3.0) * amp * math.sqrt(sin_t / params.alpha) * (H ** 1.5 - (H - y) ** 1.5)
    Delta = 1.0 / (params.gamma * zeta) if K > 0.0 else math.nan
    return LocalProfile(float(theta_deg), float(H), y, np.full_like(y, Delta),
                        sigma * params.E0 * K / params.alpha, rate, zeta * rate, u, K > 0.0)


def rate_coefficient(sigma, params: STZParameters):
    """g = E0 (σ/α)^{1/3}, σ clipped at 0: the steady rate equation is ε̇^{2/3} = g (s − c Δ)."""
    return params.E0 * np.cbrt(np.maximum(sigma, 0.0) / params.alpha)


def steady_temperature(sigma, rate, params: STZParameters):
    """T = (σ ε̇/α)^{2/3}, the steady heat balance σ ε̇ = α T^{3/2}; arrays of one shape."""
    return np.cbrt(sigma * rate / params.alpha) ** 2


#: Pouliquen's β for glass beads in ū/√(gH) = β H/H_stop(θ) (Phys. Fluids 11, 542 (1999)).
POULIQUEN_BETA = 0.136


def thick_limit_beta(theta_deg, params: STZParameters) -> float:
    """Pouliquen's β(θ) = (4/5)(E0 K)^{3/2} √(sin θ/α) H_stop(θ) of the thick limit; θ > Φ."""
    K = float(bagnold_coefficient(stress_ratio(theta_deg), params))
    sin_t = math.sin(math.radians(theta_deg))
    return float(0.8 * (params.E0 * K) ** 1.5 * math.sqrt(sin_t / params.alpha)
                 * hstop_exact(theta_deg, params))


# -- The H_stop laws ``stzgran fit`` compares the STZ theory with (lengths in the data's unit).
EMPIRICAL_FORMULA = "H_stop = L (tan θ2 − tan θ) / (tan θ − tan θ1)"
EMPIRICAL_SOURCE = ("Pouliquen & Forterre, J. Fluid Mech. 453 (2002) eq. 3.8; "
                    "Forterre & Pouliquen, J. Fluid Mech. 486 (2003)")
EXPONENTIAL_FORMULA = "H_stop = A d ln((tan θ2 − tan θ1)/(tan θ − tan θ1))"
EXPONENTIAL_SOURCE = ("Pouliquen, Phys. Fluids 11, 542 (1999): tan θ_stop = tan θ1 + "
                      "(tan θ2 − tan θ1) exp(−H/(A d))")
NGF_FORMULA = "H_stop = (π/2) A d / √(tan θ − μs)"
NGF_SOURCE = ("Kamrin & Henann, Soft Matter 11, 179 (2015): nonlocal granular fluidity; "
              "linear stability of g = 0 with g(0) = 0, g'(H) = 0 (derived in docs/model.md)")
#: The NGF's glass-bead calibration (nonlocal amplitude A, static friction μs): nothing fitted.
NGF_GLASS_BEADS = {"A": 0.48, "mu_s": 0.3819}
NGF_GLASS_BEADS_SOURCE = "Henann & Kamrin, PNAS 110, 6730 (2013), glass beads"


def _between_yield_angles(theta_deg, theta1_deg, theta2_deg, law):
    """``law(tan θ, tan θ1, tan θ2)`` for θ1 < θ < θ2, inf for θ ≤ θ1, 0 for θ ≥ θ2."""
    t = stress_ratio(theta_deg)
    t1, t2 = math.tan(math.radians(theta1_deg)), math.tan(math.radians(theta2_deg))
    with np.errstate(divide="ignore", invalid="ignore"):
        h = law(t, t1, t2)
    return _scalar_or_array(np.where(t <= t1, np.inf, np.where(t >= t2, 0.0, h)))


def empirical_hstop(theta_deg, L, theta1_deg, theta2_deg):
    """H_stop = L (tan θ2 − tan θ)/(tan θ − tan θ1), θ in degrees; inf at θ ≤ θ1, 0 at θ ≥ θ2."""
    return _between_yield_angles(theta_deg, theta1_deg, theta2_deg,
                                 lambda t, t1, t2: L * (t2 - t) / (t - t1))


def exponential_hstop(theta_deg, A_d, theta1_deg, theta2_deg):
    """Pouliquen's 1999 H_stop = A d ln((tan θ2 − tan θ1)/(tan θ − tan θ1)), else as above."""
    return _between_yield_angles(theta_deg, theta1_deg, theta2_deg,
                                 lambda t, t1, t2: A_d * np.log((t2 - t1) / (t - t1)))


def ngf_hstop(theta_deg, A_d, mu_s):
    """NGF's H_stop = (π/2) A d / √(tan θ − μs), θ in degrees; ``inf`` for tan θ ≤ μs."""
    excess = stress_ratio(theta_deg) - mu_s
    with np.errstate(divide="ignore", invalid="ignore"):
        h = 0.5 * math.pi * A_d / np.sqrt(np.where(excess > 0, excess, np.nan))
    return _scalar_or_array(np.where(excess > 0, h, np.inf))
