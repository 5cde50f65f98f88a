"""Starts of the spectral steady solver, and the depth of the surface's inner layer.

Two closed-form guesses on the collocation points, as in the finite-difference solver's
starts (:mod:`stzgran.solvers.steady.starts`), chosen by the same criterion (the linear
gain's distance from the threshold, :data:`THRESHOLD_START`):

* far from H_stop, the local solution: φ = (3/2) √(1 − y/H) (unit mean), ψ = ζ K_ℓ[φ]
  (the collocated kernel applied to it), b = (2/3)^{2/3} g(0) K(ζ);
* near H_stop, the kernel's principal eigenfunction φ0 = cos(k (y − H/2)) with
  ψ = ζ κ1 φ0 (exact for the kernel) and b from first-order perturbation theory,
  b = s (G κ1 − 1) ∫ φ0² dy / ∫ φ0^{8/3}/g dy (the integrand is smooth in each
  element's ξ: g ∝ (H − y)^{1/3} and y_ξ ∝ (H − y)^{5/6} near the surface).

If Newton fails from the guess, the threshold-matched finite-difference solution on a
coarse mesh is the start (:func:`difference_start`).
"""

from __future__ import annotations

import math

import numpy as np

from stzgran.discretisation.mesh import composite_mesh
from stzgran.model.stz import (
    bagnold_coefficient, gain_defect, kernel_principal_eigenvalue, linear_gain,
    shear_stress, stress_ratio,
)
from stzgran.model.steady import rate_coefficient
from stzgran.parameters import STZParameters
from stzgran.solvers.steady.amplitude import steady_amplitude
from stzgran.solvers.steady.local_model import base_layer_width

#: Below this fraction of the way from H_stop to the thick-layer limit, in linear gain
#: ((G κ1 − 1)/(G − 1)), the start is the threshold mode; above it, the local solution.
THRESHOLD_START = 0.5
#: Mesh intervals of the finite-difference fallback start. At 64 (error ~1e-3) Newton
#: still failed for 18°, 10⁴ H_stop (nine elements, near Φ); from 256, with the base
#: refinement as wide as the boundary layer, it converges in 9 steps (0.03 s).
DIFFERENCE_START_N = 256
#: Newton tolerance of the finite-difference fallback start.
DIFFERENCE_START_TOL = 1e-8


def _gain_fraction(theta_deg, H, params) -> float:
    gain = float(linear_gain(stress_ratio(theta_deg), params))
    if gain <= 1.0:
        return 0.0
    return gain_defect(theta_deg, H, params) / (gain - 1.0)


def _threshold_mode(theta_deg, H, params):
    """(k, κ1, mean of cos(k(y − H/2)) over [0, H]) of the principal eigenfunction."""
    kappa = kernel_principal_eigenvalue(H, params.ell)
    k = math.sqrt(1.0 / kappa - 1.0) / params.ell
    mean = 2.0 / (k * H) * math.sin(0.5 * k * H) if k * H > 1e-8 else 1.0
    return k, kappa, mean


def guess(theta_deg, H, params: STZParameters):
    """The closed-form start for this layer: a function of the collocation system
    returning (ψ, χ = dψ/dy, b) at its points (see the module docstring)."""
    zeta = float(stress_ratio(theta_deg))
    if _gain_fraction(theta_deg, H, params) > THRESHOLD_START:
        g0 = float(rate_coefficient(shear_stress(0.0, H, theta_deg), params))
        b = (2.0 / 3.0) ** (2.0 / 3.0) * g0 * float(bagnold_coefficient(zeta, params))

        def local(system):
            # ψ = ζ K[φ] for the local shape: the kernel's base and surface layers in
            # place from the start (one linear solve; Newton then needs ~3 steps, not 5).
            psi, chi = system.kernel(1.5 * np.sqrt(system.depth / H))
            return psi, chi, b
        return local

    k, kappa, mean = _threshold_mode(theta_deg, H, params)
    defect = gain_defect(theta_deg, H, params)

    def threshold(system):
        phi0 = np.cos(k * (system.y - 0.5 * H)) / mean
        free = system.free
        num = float(system.norm_weights @ phi0 ** 2)
        den = float(np.sum((system.norm_weights * np.maximum(phi0, 0.0) ** (8.0 / 3.0))[free]
                           / system.g[free]))
        b = system.sh * defect * num / den
        chi = -zeta * kappa * k * np.sin(k * (system.y - 0.5 * H)) / mean
        return zeta * kappa * phi0, chi, b
    return threshold


def guess_amplitude(theta_deg, H, params: STZParameters):
    """(b, ψ(H)) of the closed-form start, for the element layout before any system is
    built: only orders of magnitude (the layout's inner depth d* ∝ b³ enters as d*^{1/6}).
    (inf, 0) far from H_stop, where there is no inner layer."""
    zeta = float(stress_ratio(theta_deg))
    if _gain_fraction(theta_deg, H, params) > THRESHOLD_START:
        return math.inf, 0.0
    k, kappa, mean = _threshold_mode(theta_deg, H, params)
    psi_surface = zeta * kappa * math.cos(0.5 * k * H) / mean
    g0 = float(rate_coefficient(shear_stress(0.0, H, theta_deg), params))
    # The perturbation-theory b with φ0 ~ 1 and g ~ its base value: an order of magnitude.
    b = math.sinh(params.mu * zeta) * gain_defect(theta_deg, H, params) * g0
    return b, psi_surface


def difference_start(theta_deg, H, params: STZParameters):
    """The threshold-matched finite-difference solution on a coarse composite mesh, as a
    start function (ψ, b interpolated linearly in y), or None if that solve fails."""
    mesh = composite_mesh(H, DIFFERENCE_START_N, params.ell,
                          base_layer=base_layer_width(theta_deg, params))
    amp = steady_amplitude(theta_deg, H, params, mesh=mesh, tol=DIFFERENCE_START_TOL,
                           match_threshold=True)
    if not (amp.ok and amp.b > 0):
        return None

    def interpolated(system):
        psi = np.interp(system.y, amp.mesh.y, amp.psi)
        return psi, np.zeros_like(psi), amp.b     # χ: Newton's first step sets it
    return interpolated


def surface_depth(theta_deg, b, psi_surface, params: STZParameters) -> float:
    """Depth d* of the surface's inner layer: where E1's two terms are equal,
    b w²/g = c w³/(γψ) with w the linear-regime value (γψ s/c)^{1/3}, i.e. where
    g(σ(d*)) = b γψ/(c w). Near H_stop b → 0 and d* ∝ b³ lies far below every other
    scale; 0 when there is no such layer (ψ(H) ≤ 0 or b = inf)."""
    if not (math.isfinite(b) and b > 0 and psi_surface > 0):
        return 0.0
    zeta = float(stress_ratio(theta_deg))
    mz = params.mu * zeta
    s, c = math.sinh(mz), math.cosh(mz)
    gp = params.gamma * psi_surface
    w = (gp * s / c) ** (1.0 / 3.0)
    g_star = b * gp / (c * w)
    sigma = params.alpha * (g_star / params.E0) ** 3
    return sigma / math.sin(math.radians(theta_deg))
