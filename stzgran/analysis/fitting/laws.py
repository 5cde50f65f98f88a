"""Fits of the comparison laws on ln H_stop: Pouliquen's rational and exponential
two-angle laws and the NGF closed form (the formulas are in :mod:`stzgran.model.empirical`).
"""

from __future__ import annotations

import math

import numpy as np

from stzgran.errors import InputError
from stzgran.analysis.fitting.lsq import fit_model, projected_scale
from stzgran.analysis.fitting.models import _empirical_model, _exponential_model, _ngf_model
from stzgran.analysis.fitting.result import FitResult

#: Upper bound on θ2 of the empirical law (degrees), see :func:`fit_empirical_law`.
THETA2_MAX_DEG = 89.0


def _theta_bounds(theta):
    tmin, tmax = float(theta.min()), float(theta.max())
    # θ2 → 90° is a degenerate limit of both laws (tan θ2 → ∞; for the rational law with
    # L tan θ2 finite it becomes C/(tan θ − tan θ1)); stopping at THETA2_MAX keeps the fit
    # finite and reported ``at_bound`` when the data want that limit.
    theta2_max = THETA2_MAX_DEG if tmax < THETA2_MAX_DEG else 0.5 * (tmax + 90.0)
    return tmin, tmax, theta2_max


def _fit_two_angle_law(name, make_model, scale, theta_deg, hstop, weights) -> FitResult:
    """Fit (scale, θ1, θ2) of a law diverging at θ1 < every angle and vanishing at θ2 >
    every angle, on ln H_stop, from a 2 × 2 grid of starts in (θ1, θ2) with the scale at
    its optimum."""
    theta = np.asarray(theta_deg, dtype=float)
    hstop = np.asarray(hstop, dtype=float)
    if theta.size < 3:
        raise InputError(f"{theta.size} data points for the {name}'s 3 parameters")
    tmin, tmax, theta2_max = _theta_bounds(theta)
    model = make_model(theta)
    bounds = {scale: (0.0, np.inf), "theta1_deg": (0.0, tmin),
              "theta2_deg": (tmax, theta2_max)}
    log_data = np.log(hstop)
    starts = []
    for d1 in (0.5, 3.0):
        for d2 in (2.0, 10.0):
            v = {scale: 1.0, "theta1_deg": max(tmin - d1, 0.5 * tmin),
                 "theta2_deg": min(tmax + d2, 0.5 * (tmax + theta2_max))}
            starts.append(projected_scale(model, v, scale, log_data))
    return fit_model(model, theta, hstop, starts, {}, bounds, weights)


def fit_empirical_law(theta_deg, hstop, weights=None) -> FitResult:
    """Fit L, θ1, θ2 of the empirical law on ln H_stop (θ1 < every angle < θ2);
    ``weights`` (shape (n,)) are 1/σ of ln H_stop."""
    return _fit_two_angle_law("empirical law", _empirical_model, "L", theta_deg, hstop,
                              weights)


def fit_exponential_law(theta_deg, hstop, weights=None) -> FitResult:
    """Fit A·d, θ1, θ2 of Pouliquen's 1999 law on ln H_stop (θ1 < every angle < θ2)."""
    return _fit_two_angle_law("exponential law", _exponential_model, "A_d", theta_deg,
                              hstop, weights)


def fit_ngf(theta_deg, hstop, weights=None) -> FitResult:
    """Fit A·d and μs of the NGF closed form on ln H_stop (μs < tan of every angle)."""
    theta = np.asarray(theta_deg, dtype=float)
    hstop = np.asarray(hstop, dtype=float)
    if theta.size < 2:
        raise InputError(f"{theta.size} data points for the NGF model's 2 parameters")
    tan_min = math.tan(math.radians(float(theta.min())))
    model = _ngf_model(theta)
    bounds = {"A_d": (0.0, np.inf), "mu_s": (0.0, tan_min)}
    log_data = np.log(hstop)
    starts = [projected_scale(model, {"A_d": 1.0, "mu_s": f * tan_min}, "A_d", log_data)
              for f in (0.5, 0.9, 0.99)]
    return fit_model(model, theta, hstop, starts, {}, bounds, weights)
