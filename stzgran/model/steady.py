"""The steady state's local relations, shared by the steady solvers.

With Λ = 1 and dT/dt = 0 the heat balance σ ε̇ = α T^{3/2} fixes the temperature
(:func:`steady_temperature`); eliminating T from ε̇ = E0 √T (s − Δ c) leaves the local rate
equation ε̇^{2/3} = g (s − c Δ) with g = E0 (σ/α)^{1/3} (:func:`rate_coefficient`), which
the finite-difference, Picard and spectral solvers all write in their own unknowns.
"""

from __future__ import annotations

import numpy as np

from stzgran.parameters import STZParameters


def rate_coefficient(sigma, params: STZParameters):
    """g = E0 (σ/α)^{1/3} (σ clipped at 0), shape of sigma."""
    return params.E0 * np.cbrt(np.maximum(sigma, 0.0) / params.alpha)


def steady_temperature(sigma, rate, params: STZParameters):
    """T = (σ ε̇/α)^{2/3}, the steady heat balance; arrays of one shape."""
    return np.cbrt(sigma * rate / params.alpha) ** 2
