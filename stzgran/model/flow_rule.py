"""Pouliquen's flow rule ū/√(gH) = β H/H_stop(θ), and the β the STZ model gives in the
thick-layer limit.

Pouliquen (Phys. Fluids 11, 542 (1999)) found that the depth-averaged velocity ū of steady
flows on an inclined plane collapses, for all angles and heights, on ū/√(gH) = β
H/H_stop(θ). In the STZ model's thick-layer (local) limit the flow rule holds with a β
that depends on θ, in closed form (:func:`thick_limit_beta`).

Units: ρg = 1 with ρ = 1, so g = 1; lengths in the unit of ℓ; angles in degrees.
"""

from __future__ import annotations

import math

from stzgran.model.stz import bagnold_coefficient, hstop_exact, stress_ratio
from stzgran.parameters import STZParameters

#: Pouliquen's β for glass beads (Phys. Fluids 11, 542 (1999)).
POULIQUEN_BETA = 0.136


def thick_limit_beta(theta_deg, params: STZParameters) -> float:
    """β the flow rule would have at θ in the thick-layer limit (local closed form).

    ū = (3/5) u(H) = (4/5)(E0 K)^{3/2} √(sin θ/α) H^{3/2} (g = 1), so
    ū/√(gH) = β(θ) H/H_stop(θ) with β(θ) = (4/5)(E0 K)^{3/2} √(sin θ/α) H_stop(θ).

    Parameters
    ----------
    theta_deg : float
        Angle of the plane (degrees), above the Coulomb angle.
    params : STZParameters

    Returns
    -------
    float
        β(θ), dimensionless.
    """
    K = float(bagnold_coefficient(stress_ratio(theta_deg), params))
    return float(0.8 * (params.E0 * K) ** 1.5 * math.sqrt(math.sin(math.radians(theta_deg))
                                                         / params.alpha)
                 * hstop_exact(theta_deg, params))
