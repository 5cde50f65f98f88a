"""Where the local closed form may stand in for the nonlocal profile: measure and calibrate.

Two deviations of the local (H ≫ ℓ) closed form from the nonlocal profile:

- :func:`local_deviation`, the relative L1 distance over the depth, behaves as C(θ) ℓ/H;
  :func:`local_deviation_estimate` calibrates C(θ) on one nonlocal solve per angle (what
  ``model="auto"`` of :func:`~stzgran.solvers.steady.profile.steady_profile` decides by);
- :func:`pointwise_local_deviation`, pointwise over every field ``stzgran profile``
  reports, the base and surface layers included, so far stricter; it tends to a constant,
  :func:`local_model_deviation_estimate` (the certificate of ``--model auto``).

The calibrations solve nonlocal profiles, so they import the profile solver when called
(:mod:`stzgran.solvers.steady.profile` imports this module).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from stzgran.discretisation.mesh import BASE_LAYER_ELLS, trapezoid_weights
from stzgran.model.stz import (
    bagnold_coefficient, check_angle, hstop_exact, local_profile, stress_ratio,
)
from stzgran.parameters import STZParameters
from stzgran.solvers.steady.inputs import _check_height
from stzgran.solvers.steady.results import SteadyProfile

#: Fields compared by :func:`local_deviation` (those of the paper's Fig. 1).
_DEVIATION_FIELDS = ("Delta", "T", "u")
#: Calibration height for C(θ): at least this many ℓ, …
_CALIBRATION_ELLS = 200.0
#: … this many boundary-layer lengths ℓ_bl, …
_CALIBRATION_LAYERS = 25.0
#: … and this many H_stop (D·H/ℓ is within 2 % of its limit there in the measurements).
_CALIBRATION_HSTOPS = 10.0
#: Mesh intervals of the calibration solve (C(θ) to ~1e-4 relative on the composite mesh).
_CALIBRATION_N = 1000
#: Safety factor on the asymptotic estimate C ℓ/H (see local_deviation_estimate).
_DEVIATION_SAFETY = 1.25
#: Mesh intervals of the calibration solve of the pointwise local deviation.
_POINTWISE_CALIBRATION_N = 1000


def local_deviation(profile: SteadyProfile, params: STZParameters) -> float:
    """Measured deviation of the local closed form from a profile (e.g. a nonlocal one).

    D = max over X ∈ {Δ, T, u} of ∫|X − X_local| dy / ∫|X_local| dy (trapezoid rule on
    the profile's nodes): the relative L1 distance over the depth of the three fields of
    the paper's Fig. 1. For H ≫ ℓ it is C(θ) ℓ/H (see :func:`local_deviation_estimate`).
    0 when both are jammed.
    """
    if not profile.flows:
        return 0.0
    loc = local_profile(profile.theta_deg, profile.H, profile.y, params)
    if not loc.flows:
        return math.inf
    weights = trapezoid_weights(profile.y)
    worst = 0.0
    for name in _DEVIATION_FIELDS:
        mine, theirs = getattr(profile, name), getattr(loc, name)
        worst = max(worst, float(weights @ np.abs(mine - theirs)) / float(weights @ np.abs(theirs)))
    return worst


def boundary_layer_length(theta_deg, params: STZParameters) -> float:
    """Relaxation length ℓ_bl = ℓ/√(1 − r) of the nonlocal fields towards the local ones.

    Linearising the uniform-stress steady equation K f^{2/3} = s − c f/(γζ K_ℓ[f]) about
    f = 1 gives η = r K_ℓ[η] with r = (c/γζ) / (2K/3 + c/γζ) < 1, whose solutions decay as
    exp(−√(1 − r) y/ℓ). r → 1 (ℓ_bl → ∞) at the Coulomb angle, where K → 0. Returns inf
    for θ ≤ Φ.
    """
    zeta = float(stress_ratio(theta_deg))
    bagnold = float(bagnold_coefficient(zeta, params))
    if bagnold <= 0:
        return math.inf
    weak = math.cosh(params.mu * zeta) / (params.gamma * zeta)
    r = weak / (2.0 * bagnold / 3.0 + weak)
    return params.ell / math.sqrt(1.0 - r)


def _calibration_height(theta_deg, params: STZParameters) -> float:
    """H_ref for measuring C(θ): deep in the ℓ/H regime (see the _CALIBRATION_* constants)."""
    return max(_CALIBRATION_ELLS * params.ell,
               _CALIBRATION_LAYERS * boundary_layer_length(theta_deg, params),
               _CALIBRATION_HSTOPS * float(hstop_exact(theta_deg, params)))


@functools.lru_cache(maxsize=64)
def _deviation_constant(theta_deg, params: STZParameters) -> float:
    """C(θ) = D(H_ref) H_ref/ℓ, measured on one nonlocal solve at H_ref; inf on failure."""
    from stzgran.solvers.steady.profile import steady_profile  # it imports this module

    H_ref = _calibration_height(theta_deg, params)
    if not math.isfinite(H_ref):
        return math.inf
    prof = steady_profile(theta_deg, H_ref, params, _CALIBRATION_N, model="nonlocal")
    if not prof.flows:
        return math.inf
    return local_deviation(prof, params) * H_ref / params.ell


def local_deviation_estimate(theta_deg, H, params: STZParameters) -> float:
    """Estimated deviation D(H) of the local closed form from the nonlocal profile.

    The nonlocal fields differ from the local ones in layers of width ~ℓ_bl at the base
    (Δ up, ε̇ and T down: the kernel sees no material below y = 0) and ~ℓ at the surface
    (Δ → 0), so the relative L1 deviation :func:`local_deviation` behaves as C(θ) ℓ/H for
    H ≫ ℓ, ℓ_bl (measured slopes −1.00 ± 0.01 over H/ℓ = 100 … 3200 at 18°, 24°, 60°).
    C(θ) is measured once per angle and parameter set from a nonlocal solve at
    H_ref = max(200ℓ, 25ℓ_bl, 10 H_stop) (cached); the estimate is
    ``_DEVIATION_SAFETY · C ℓ/H``, the safety factor covering the slow drift of
    D·H/ℓ with H (≤ 2 % beyond H_ref at 18°). 0 for θ ≤ Φ (both models jam);
    inf if the calibration fails (then "auto" uses the nonlocal solver).

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees).
    H : float
        Layer height.
    params : STZParameters

    Returns
    -------
    float
        Estimated D, dimensionless.
    """
    check_angle(theta_deg)
    H = _check_height(H)
    if not math.isfinite(boundary_layer_length(theta_deg, params)):
        return 0.0
    return _DEVIATION_SAFETY * _deviation_constant(float(theta_deg), params) * params.ell / H


def pointwise_local_deviation(profile: SteadyProfile, params: STZParameters) -> float:
    """Largest pointwise deviation of the local closed form from a nonlocal profile.

    max over X ∈ {Δ, T, u} of max_y |X − X_local| / max_y |X|, and over the reported
    scalars u(H), T(0), Δ(0) of their relative deviations: the base boundary layer
    (Δ up, T down over ~ℓ_bl) and the surface layer (Δ → 0 over ~ℓ) are included. These
    layers keep their width and amplitude as H grows, so this does not decay like the
    depth-averaged deviation :func:`local_deviation`.
    """
    loc = local_profile(profile.theta_deg, profile.H, profile.y, params)
    if not loc.flows:
        return math.inf
    worst = 0.0
    for name in _DEVIATION_FIELDS:
        mine, theirs = getattr(profile, name), getattr(loc, name)
        worst = max(worst, float(np.max(np.abs(mine - theirs))) / float(np.max(np.abs(mine))))
    for mine, theirs in ((profile.u[-1], loc.u[-1]), (profile.T[0], loc.T[0]),
                         (profile.Delta[0], loc.Delta[0])):
        worst = max(worst, abs(theirs / mine - 1.0))
    return worst


def local_model_deviation_estimate(theta_deg, H, params: STZParameters) -> float:
    """Estimated pointwise deviation of the local closed form at height H (see above).

    Measured on a nonlocal solve at the calibration height H_ref of
    :func:`local_deviation_estimate` (cached per angle). The base
    and surface layers make the pointwise deviation tend to a constant for H ≫ ℓ, ℓ_bl, and
    it is larger for thinner layers, so the estimate is that constant for H ≥ H_ref and
    inf below (the local model is then never certified).
    """
    H_ref = _calibration_height(theta_deg, params)
    if not (math.isfinite(H_ref) and H >= H_ref):
        return math.inf
    return _pointwise_constant(float(theta_deg), params)


@functools.lru_cache(maxsize=64)
def _pointwise_constant(theta_deg, params: STZParameters) -> float:
    from stzgran.solvers.steady.profile import steady_profile  # it imports this module

    prof = steady_profile(theta_deg, _calibration_height(theta_deg, params), params,
                          _POINTWISE_CALIBRATION_N, model="nonlocal")
    return pointwise_local_deviation(prof, params) if prof.flows else math.inf


#: Width of the composite mesh's base refinement in boundary-layer lengths ℓ_bl (see
#: :func:`base_layer_width`).
BASE_LAYER_BLS = 2.0


def decay_length(theta_deg, params: STZParameters) -> float:
    """λ = max(ℓ, ℓ_bl): the length over which the nonlocal fields relax towards the local
    ones at the base (and, mirrored, below the surface); ℓ where ℓ_bl is infinite
    (θ ≤ Φ)."""
    lbl = boundary_layer_length(theta_deg, params)
    return max(params.ell, lbl if math.isfinite(lbl) else params.ell)


def base_layer_width(theta_deg, params: STZParameters) -> float:
    """Width λ of the composite mesh's base refinement: the kernel's 2ℓ, or ℓ_bl if wider.

    Near the Coulomb angle the fields relax to the local solution over ℓ_bl ≫ ℓ
    (:func:`stzgran.solvers.steady.boundary_layer_length`; 7.9 at 18° with the paper's
    parameters), which a refinement of width 2ℓ leaves to the bulk spacing ~2H/N (measured
    at 18°, H = 1.8e5: u(H) off by 8e-8 while successive extrapolations agreed to 5e-9).
    """
    lbl = boundary_layer_length(theta_deg, params)
    return max(BASE_LAYER_ELLS * params.ell, BASE_LAYER_BLS * lbl if math.isfinite(lbl) else 0.0)
