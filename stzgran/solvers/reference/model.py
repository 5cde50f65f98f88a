"""The steady problem as both reference routes solve it (see :mod:`stzgran.solvers.reference`).

Formulation
-----------
With ζ = tan θ, τ = tanh(μζ), c = cosh(μζ), g = E0 (σ/α)^{1/3}, σ = (H − y) sin θ and
A = γζτ (:func:`stzgran.model.stz.linear_gain`), write ε̇ = a φ, ω = a ψ, ψ = ζ K[φ],
b = a^{2/3}, K the kernel (1/2ℓ) e^{−|y−y'|/ℓ} on [0, H]. The per-depth equation
ε̇^{2/3} = g (s − c ε̇/(γω)) becomes, for Δ = φ/(γψ) = m³,

    m³ + β m² = τ,   β = b (γψ)^{2/3} / (g c),                              (1)

one positive root. With δ = τ − Δ = β m², φ = γψΔ = A K[φ] − γψδ. Let e1 be the
kernel's exact principal eigenfunction on [0, H] (K e1 = κ1 e1, e1 = cos(k(y − H/2)),
tan(kH/2) = 1/(kℓ)) and split φ = e1 + χ with ∫ e1 χ dy = 0. Then

    χ − A K[χ] − (A κ1 − 1) e1 + γ ψ δ(ψ, b) = 0,   ψ = ζ (κ1 e1 + K[χ]).    (2)

K is never applied to e1 numerically, and the defect A κ1(H) − 1, which is O(H/H_stop − 1)
near the threshold, is evaluated in 40-digit arithmetic: the discretisation and rounding
errors are then relative to χ, and b keeps its relative accuracy as H → H_stop (b → 0
linearly). Because K is symmetric and K e1 = κ1 e1, errors of size ε in the stored values
of e1 change b only by O(ε b).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stzgran.errors import InputError
from stzgran.parameters import STZParameters
from stzgran.model.stz import check_angle, hstop_exact, linear_gain, stress_ratio

@dataclass(frozen=True)
class _Problem:
    theta_deg: float
    H: float
    zeta: float
    sin_t: float
    A: float
    tau: float
    cosh: float
    gamma: float
    ell: float
    E0: float
    alpha: float
    hstop: float
    k: float
    kappa1: float
    defect: float


def _mpmath():
    """mpmath, which the reference needs for its 40-digit evaluations (no silent fallback:
    double precision would cost digits near H_stop without the estimate knowing)."""
    try:
        import mpmath
    except ImportError as exc:  # pragma: no cover - mpmath ships with the test extra
        raise ImportError("stzgran.solvers.reference needs mpmath: pip install 'stzgran[test]'") from exc
    return mpmath


def _defect(A, H, ell):
    """A κ1(H) − 1 to full double precision (40-digit evaluation of the eigenvalue), and
    x = kH/2, the root in (0, π/2) of x tan x = H/(2ℓ)."""
    from scipy.optimize import brentq
    mpmath = _mpmath()
    beta = H / (2.0 * ell)
    x = brentq(lambda x: x * math.sin(x) - beta * math.cos(x), 0.0, math.pi / 2,
               xtol=1e-16, rtol=1e-15)
    with mpmath.workdps(40):
        # Newton polish of x sin x = β cos x from the double root (quadratic: 2 steps).
        beta = mpmath.mpf(H) / (2 * mpmath.mpf(ell))
        x = mpmath.mpf(x)
        for _ in range(3):
            s, c = mpmath.sin(x), mpmath.cos(x)
            x -= (x * s - beta * c) / (s + x * c + beta * s)
        z = 2 * x * mpmath.mpf(ell) / mpmath.mpf(H)
        return float(mpmath.mpf(A) / (1 + z * z) - 1), float(x)


def _problem(theta_deg, H, params: STZParameters) -> _Problem:
    check_angle(theta_deg)
    if not (isinstance(H, (int, float)) and math.isfinite(H) and H > 0):
        raise InputError(f"layer height H must be finite and positive, got {H!r}")
    zeta = float(stress_ratio(theta_deg))
    A = float(linear_gain(zeta, params))
    hstop = float(hstop_exact(theta_deg, params))
    if not H > hstop:
        raise InputError(f"H = {H:g} ≤ H_stop(θ = {theta_deg:g}°) = {hstop:.6g}: the layer "
                         "is jammed and has no flowing profile; give H > H_stop")
    defect, x = _defect(A, float(H), params.ell)
    k = 2.0 * x / H
    mz = params.mu * zeta
    return _Problem(float(theta_deg), float(H), zeta, math.sin(math.radians(theta_deg)), A,
                    math.tanh(mz), math.cosh(mz), params.gamma, params.ell, params.E0,
                    params.alpha, hstop, k, 1.0 / (1.0 + (k * params.ell) ** 2), defect)


def _cubic_root(beta, tau):
    """Positive root m of m³ + β m² = τ (β of any sign), by Newton from an upper bound."""
    beta = np.asarray(beta, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        up_pos = np.minimum(np.cbrt(tau), np.where(beta > 0, np.sqrt(tau / beta), np.inf))
    m = np.where(beta >= 0, up_pos, -beta + np.cbrt(tau))
    # Monotone from above and quadratic near the root: once every step is below 1e-9
    # relative, one more step reaches rounding (1e-18 would be below it).
    for _ in range(200):
        step = (m * m * (m + beta) - tau) / (m * (3.0 * m + 2.0 * beta))
        m = m - step
        if np.all(np.abs(step) <= 1e-9 * m):
            m = m - (m * m * (m + beta) - tau) / (m * (3.0 * m + 2.0 * beta))
            break
    return m


def _local_relations(prob: _Problem, psi, b, g):
    """Δ, δ = τ − Δ and the derivatives of G = γψδ for nodes with rate coefficient g > 0."""
    gp = prob.gamma * psi
    beta1 = np.cbrt(gp) ** 2 / (g * prob.cosh)
    beta = b * beta1
    m = _cubic_root(beta, prob.tau)
    delta = beta * m * m
    dd = 3.0 * m ** 3 / (3.0 * m + 2.0 * beta)  # ∂δ/∂β
    dG_dpsi = prob.gamma * (delta + (2.0 / 3.0) * beta * dd)
    dG_db = gp * dd * beta1
    return m ** 3, delta, dG_dpsi, dG_db


def _rate_coefficient(prob: _Problem, z):
    """g = E0 (σ/α)^{1/3} at depth z = H − y (σ = z sin θ)."""
    return prob.E0 * np.cbrt(np.asarray(z) * prob.sin_t / prob.alpha)

def _eigenfunction(prob: _Problem, pts):
    """The kernel's principal eigenfunction cos(k (y − H/2)) (unit value at mid-height)."""
    return np.cos(prob.k * np.where(pts.y <= 0.5 * prob.H, pts.y - 0.5 * prob.H,
                                    0.5 * prob.H - pts.z))
