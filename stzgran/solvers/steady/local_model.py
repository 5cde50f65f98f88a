"""Where the local closed form may stand in for the nonlocal profile (``--model auto``).

The certificate is pointwise over every field ``stzgran profile`` reports, the base and
surface layers included, so it is far stricter than the depth-averaged deviation of
:func:`stzgran.solvers.steady.local_deviation_estimate`.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from stzgran.solvers.steady import SteadyProfile, steady_profile
from stzgran.parameters import STZParameters


#: Mesh intervals of the calibration solve of the pointwise local deviation.
_POINTWISE_CALIBRATION_N = 1000


def pointwise_local_deviation(profile: SteadyProfile, params: STZParameters) -> float:
    """Largest pointwise deviation of the local closed form from a nonlocal profile.

    max over X ∈ {Δ, T, u} of max_y |X − X_local| / max_y |X|, and over the reported
    scalars u(H), T(0), Δ(0) of their relative deviations: the base boundary layer
    (Δ up, T down over ~ℓ_bl) and the surface layer (Δ → 0 over ~ℓ) are included. These
    layers keep their width and amplitude as H grows, so this does not decay like the
    depth-averaged deviation :func:`stzgran.solvers.steady.local_deviation`.
    """
    from stzgran.model.stz import local_profile

    loc = local_profile(profile.theta_deg, profile.H, profile.y, params)
    if not loc.flows:
        return math.inf
    worst = 0.0
    for name in ("Delta", "T", "u"):
        mine, theirs = getattr(profile, name), getattr(loc, name)
        worst = max(worst, float(np.max(np.abs(mine - theirs))) / float(np.max(np.abs(mine))))
    for mine, theirs in ((profile.u[-1], loc.u[-1]), (profile.T[0], loc.T[0]),
                         (profile.Delta[0], loc.Delta[0])):
        worst = max(worst, abs(theirs / mine - 1.0))
    return worst


def local_model_deviation_estimate(theta_deg, H, params: STZParameters) -> float:
    """Estimated pointwise deviation of the local closed form at height H (see above).

    Measured on a nonlocal solve at the calibration height H_ref of
    :func:`stzgran.solvers.steady.local_deviation_estimate` (cached per angle). The base
    and surface layers make the pointwise deviation tend to a constant for H ≫ ℓ, ℓ_bl, and
    it is larger for thinner layers, so the estimate is that constant for H ≥ H_ref and
    inf below (the local model is then never certified).
    """
    from stzgran.solvers.steady import _calibration_height

    H_ref = _calibration_height(theta_deg, params)
    if not (math.isfinite(H_ref) and H >= H_ref):
        return math.inf
    return _pointwise_constant(float(theta_deg), params)


@functools.lru_cache(maxsize=64)
def _pointwise_constant(theta_deg, params: STZParameters) -> float:
    from stzgran.solvers.steady import _calibration_height

    prof = steady_profile(theta_deg, _calibration_height(theta_deg, params), params,
                          _POINTWISE_CALIBRATION_N, model="nonlocal")
    return pointwise_local_deviation(prof, params) if prof.flows else math.inf
