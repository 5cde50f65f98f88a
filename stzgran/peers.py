"""Closed-form H_stop(θ) of the models ``stzgran fit`` compares the STZ theory with.

Both are functions of θ (degrees) with their own parameters; lengths are in the unit of
the data (bead diameters d for the bundled tables). Where a model predicts that no layer
flows (θ at or below its yield angle) H_stop is ``inf``, like :func:`stzgran.physics.hstop_exact`.

The empirical law
-----------------
Pouliquen and co-workers fit their measured H_stop(θ) on glass beads with

    H_stop(θ) = L · (tan θ2 − tan θ) / (tan θ − tan θ1),        θ1 < θ < θ2,

(Forterre & Pouliquen, J. Fluid Mech. 486, 2003; Pouliquen & Forterre, J. Fluid Mech.
453, 2002, eq. 3.8). It diverges like 1/(θ − θ1) at θ1 and vanishes at θ2 (beyond θ2
every layer flows: H_stop = 0). The bundled tables were *sampled from this law*
(``stzgran/data/README.md``), so it fits them to their rounding.

The nonlocal granular fluidity (NGF) model
------------------------------------------
Kamrin & Henann (Soft Matter 11, 179, 2015, "Nonlocal modeling of granular flows down
inclines") obtain H_stop from the *dynamical* form of the NGF model, in which the
fluidity g = γ̇/μ obeys (Henann & Kamrin's notation; μ = |τ|/P, grain size d)

    t0 ∂g/∂t = A² d² ∇²g − (μs − μ) g − b μ √(ρs d² / P) g².

Its steady homogeneous solutions are g = 0 (jammed) and, for μ > μs, the local fluidity
g_loc = √(P/(ρs d²)) (μ − μs)/(b μ). On an incline μ = tan θ is uniform through the
depth. Linearising about the jammed state g = 0 removes the g² term, and with it P, b
and ρs:

    t0 ∂g/∂t = A² d² ∂²g/∂y² + (tan θ − μs) g,   g(0) = 0 (rough base),  ∂g/∂y(H) = 0
    (free surface).

Its modes are sin(k y) with cos(kH) = 0; the least stable one, k = π/(2H), grows at the
rate (tan θ − μs − A² d² k²)/t0. The layer flows (the jammed state is unstable; the g²
term is stabilising, so the bifurcation is supercritical as in the STZ theory) iff
that rate is positive, i.e.

    H_stop(θ) = (π/2) · A d / √(tan θ − μs),                       tan θ > μs,

and H_stop = ∞ for tan θ ≤ μs. This closed form holds for the boundary conditions
stated, zero fluidity at the rough base and zero flux at the free surface; a third-party
dynamic NGF solver reproduces it to 7e-6. With g = 0 at both walls instead, the least
stable mode would be sin(πy/H) and the factor π instead of π/2.
``tests/test_fit.py`` checks both factors against finite-difference eigenvalues of the
linear operator with either pair of boundary conditions.
Like the STZ closed form, it diverges like (θ − θs)^(-1/2), not like the empirical
law's (θ − θ1)^(-1).

Here the product ``A_d`` = A·d is one length parameter in the unit of the data (it is A
itself when H_stop is in bead diameters), and μs = tan θs. Besides the fit, ``stzgran fit``
shows the NGF at its published glass-bead calibration (:data:`NGF_GLASS_BEADS`), a
prediction with nothing fitted.

Pouliquen's 1999 exponential law
--------------------------------
Pouliquen (Phys. Fluids 11, 542, 1999) fitted the angle at which a layer of thickness H
stops by tan θ_stop(H) = tan θ1 + (tan θ2 − tan θ1) exp(−H/(A d)); solved for H,

    H_stop(θ) = A d · ln((tan θ2 − tan θ1)/(tan θ − tan θ1)),        θ1 < θ < θ2.

It diverges only logarithmically at θ1.
"""

from __future__ import annotations

import math

import numpy as np

from stzgran.parameters import STZParameters
from stzgran.physics import local_profile, stress_ratio

#: The law the default bundled table was sampled from (Forterre & Pouliquen 2003,
#: glass beads, d = 0.5 mm): L = 0.825 mm = 1.65 d, θ1 = 20.9°, θ2 = 32.76°.
FORTERRE_POULIQUEN_2003 = {"L": 0.825 / 0.5, "theta1_deg": 20.9, "theta2_deg": 32.76}
#: The law of the other bundled table (Pouliquen & Forterre 2002, eq. 3.8):
#: L = 0.65 mm = 1.3 d, θ1 = 21.0°, θ2 = 30.7°.
POULIQUEN_FORTERRE_2002 = {"L": 0.65 / 0.5, "theta1_deg": 21.0, "theta2_deg": 30.7}

#: The NGF's glass-bead calibration (Henann & Kamrin, PNAS 110, 6730, 2013, as used by
#: the Kamrin group's MPM code): nonlocal amplitude A and static friction μs.
NGF_GLASS_BEADS = {"A": 0.48, "mu_s": 0.3819}
NGF_GLASS_BEADS_SOURCE = "Henann & Kamrin, PNAS 110, 6730 (2013), glass beads"
EXPONENTIAL_FORMULA = "H_stop = A d ln((tan θ2 − tan θ1)/(tan θ − tan θ1))"
EXPONENTIAL_SOURCE = ("Pouliquen, Phys. Fluids 11, 542 (1999): tan θ_stop = tan θ1 + "
                      "(tan θ2 − tan θ1) exp(−H/(A d))")
EMPIRICAL_FORMULA = "H_stop = L (tan θ2 − tan θ) / (tan θ − tan θ1)"
EMPIRICAL_SOURCE = ("Pouliquen & Forterre, J. Fluid Mech. 453 (2002) eq. 3.8; "
                    "Forterre & Pouliquen, J. Fluid Mech. 486 (2003)")
NGF_FORMULA = "H_stop = (π/2) A d / √(tan θ − μs)"
NGF_SOURCE = ("Kamrin & Henann, Soft Matter 11, 179 (2015): nonlocal granular fluidity; "
              "linear stability of g = 0 with g(0) = 0, g'(H) = 0 (derived in stzgran.peers)")


def empirical_hstop(theta_deg, L, theta1_deg, theta2_deg):
    """H_stop of the empirical law L (tan θ2 − tan θ)/(tan θ − tan θ1).

    Parameters
    ----------
    theta_deg : float or array_like, shape (n,)
        Inclinations (degrees) in (0°, 90°).
    L : float
        Length scale (unit of the result), > 0.
    theta1_deg, theta2_deg : float
        Angles (degrees) where H_stop diverges and where it vanishes, θ1 < θ2.

    Returns
    -------
    float or ndarray
        ``inf`` for θ ≤ θ1 (no layer flows), 0 for θ ≥ θ2 (every layer flows).
    """
    t = stress_ratio(theta_deg)
    t1, t2 = math.tan(math.radians(theta1_deg)), math.tan(math.radians(theta2_deg))
    with np.errstate(divide="ignore", invalid="ignore"):
        h = L * (t2 - t) / (t - t1)
    h = np.where(t <= t1, np.inf, np.where(t >= t2, 0.0, h))
    return float(h) if np.ndim(h) == 0 else h


def ngf_hstop(theta_deg, A_d, mu_s):
    """H_stop of the NGF model, (π/2) A d / √(tan θ − μs).

    Parameters
    ----------
    theta_deg : float or array_like, shape (n,)
        Inclinations (degrees) in (0°, 90°).
    A_d : float
        Nonlocal amplitude times grain size, A·d (unit of the result), > 0.
    mu_s : float
        Static friction coefficient μs = tan θs, > 0.

    Returns
    -------
    float or ndarray
        ``inf`` for tan θ ≤ μs (no layer flows).
    """
    t = stress_ratio(theta_deg)
    excess = t - mu_s
    with np.errstate(divide="ignore", invalid="ignore"):
        h = 0.5 * math.pi * A_d / np.sqrt(np.where(excess > 0, excess, np.nan))
    h = np.where(excess > 0, h, np.inf)
    return float(h) if np.ndim(h) == 0 else h


def exponential_hstop(theta_deg, A_d, theta1_deg, theta2_deg):
    """H_stop of Pouliquen's 1999 law, A d ln((tan θ2 − tan θ1)/(tan θ − tan θ1)).

    Parameters
    ----------
    theta_deg : float or array_like, shape (n,)
        Inclinations (degrees) in (0°, 90°).
    A_d : float
        Decay length A·d (unit of the result), > 0.
    theta1_deg, theta2_deg : float
        Angles (degrees) where H_stop diverges and where it vanishes, θ1 < θ2.

    Returns
    -------
    float or ndarray
        ``inf`` for θ ≤ θ1, 0 for θ ≥ θ2.
    """
    t = stress_ratio(theta_deg)
    t1, t2 = math.tan(math.radians(theta1_deg)), math.tan(math.radians(theta2_deg))
    with np.errstate(divide="ignore", invalid="ignore"):
        h = A_d * np.log((t2 - t1) / (t - t1))
    h = np.where(t <= t1, np.inf, np.where(t >= t2, 0.0, h))
    return float(h) if np.ndim(h) == 0 else h
# ------------------------------------------------------- the steady profile's peer
# A competent user's alternative to ``stzgran profile`` (benchmarks/profile_peer.py and
# the profile study of ``stzgran bench``): scipy ``solve_bvp`` on the kernel's ODE form
#     ω − ℓ² ω'' = ζ ε̇(ω),  ω'(0) = ω(0)/ℓ,  ω'(H) = −ω(H)/ℓ,  u' = 2 ε̇,  u(0) = 0,
# ε̇(ω) the positive root of ε̇^{2/3} = g(y)(s − c ε̇/(γω)), g = E0 (σ/α)^{1/3}; state
# [ω, ω', u], analytic Jacobian, the local closed form as start, in y = H(1 − t²)
# (t = 0 at the surface), which makes the √(H − y) surface behaviour smooth in t.

#: Nodes of the peer's initial mesh in t.
PEER_START_NODES = 41
#: solve_bvp's node cap (its default, 1000, is what fails first in the y formulation).
PEER_MAX_NODES = 100_000
#: Newton iterations of the per-point cubic (monotone from the upper bound; converges in < 10).
_CUBIC_ITER = 40


def _rate(omega, g, s, c, gamma):
    """ε̇(ω) and dε̇/dω from w² + (g c/(γω)) w³ = g s, w = ε̇^{1/3}; arrays of one shape."""
    omega = np.maximum(omega, 1e-300)
    q = g * c / (gamma * omega)
    rhs = g * s
    w = np.minimum(np.sqrt(rhs), np.cbrt(rhs / np.maximum(q, 1e-300)))
    for _ in range(_CUBIC_ITER):
        f = w * w + q * w ** 3 - rhs
        dfw = 2.0 * w + 3.0 * q * w * w
        step = np.where(dfw > 0, f / np.where(dfw > 0, dfw, 1.0), 0.0)
        w = w - step
        if np.max(np.abs(step)) <= 1e-16 * max(1.0, float(np.max(w))):
            break
    dfw = 2.0 * w + 3.0 * q * w * w
    dw = np.where(dfw > 0, (q / omega) * w ** 3 / np.where(dfw > 0, dfw, 1.0), 0.0)
    return w ** 3, 3.0 * w * w * dw


def peer_profile(theta_deg, H, params: STZParameters, tol, nodes=PEER_START_NODES, scale=1.0,
                 start=None):
    """Solve the steady profile with scipy's solve_bvp in t, y = H(1 − t²).

    ``scale`` divides ω and u (solve_bvp's tolerance is relative to 1 + |f|, so tiny
    amplitudes near H_stop need it); ``start`` = (y, ω, u) arrays replaces the local start.

    Returns
    -------
    dict
        ``u_surface``, ``T_base``, ``Delta_base``, ``nodes`` (final mesh size),
        ``status`` (solve_bvp's), ``message``.
    """
    zeta = float(stress_ratio(theta_deg))
    sin_t = math.sin(math.radians(theta_deg))
    mz = params.mu * zeta
    s, c, gamma, ell = math.sinh(mz), math.cosh(mz), params.gamma, params.ell

    def g_of(t):
        return params.E0 * np.cbrt(H * t * t * sin_t / params.alpha)

    def fun(t, Y):
        rate, _ = _rate(scale * Y[0], g_of(t), s, c, gamma)
        rate = rate / scale
        dy = -2.0 * H * t
        return np.vstack((dy * Y[1], dy * (Y[0] - zeta * rate) / ell ** 2, dy * 2.0 * rate))

    def jac(t, Y):
        _, drate = _rate(scale * Y[0], g_of(t), s, c, gamma)
        dy = -2.0 * H * t
        J = np.zeros((3, 3, t.size))
        J[0, 1] = dy
        J[1, 0] = dy * (1.0 - zeta * drate) / ell ** 2
        J[2, 0] = dy * 2.0 * drate
        return J

    def bc(ya, yb):  # ya at t = 0 (surface), yb at t = 1 (base)
        return np.array([ya[1] + ya[0] / ell, yb[1] - yb[0] / ell, yb[2]])

    def bc_jac(ya, yb):
        Ja = np.array([[1.0 / ell, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
        Jb = np.array([[0.0, 0.0, 0.0], [-1.0 / ell, 1.0, 0.0], [0.0, 0.0, 1.0]])
        return Ja, Jb

    t = np.linspace(0.0, 1.0, nodes)
    y = H * (1.0 - t * t)
    if start is None:
        loc = local_profile(theta_deg, H, y, params)
        omega, u = loc.omega, loc.u
        domega_dy = -0.5 * omega / np.maximum(H - y, 1e-300)  # ω_loc ∝ √(H − y)
        domega_dy[0] = domega_dy[1]
    else:
        ys, omega_s, u_s = start
        omega, u = np.interp(y, ys, omega_s), np.interp(y, ys, u_s)
        domega_dy = np.interp(y, ys, np.gradient(omega_s, ys))
    Y0 = np.vstack((omega, domega_dy, u)) / scale
    from scipy.integrate import solve_bvp

    sol = solve_bvp(fun, bc, t, Y0, fun_jac=jac, bc_jac=bc_jac, tol=tol,
                    max_nodes=PEER_MAX_NODES, bc_tol=tol)
    omega0 = scale * float(sol.y[0, -1])
    rate0, _ = _rate(np.array([omega0]), g_of(np.array([1.0])), s, c, gamma)
    rate0 = float(rate0[0])
    return {"u_surface": scale * float(sol.y[2, 0]),
            "T_base": (H * sin_t * rate0 / params.alpha) ** (2.0 / 3.0),
            "Delta_base": rate0 / (gamma * omega0), "nodes": int(sol.x.size),
            "status": int(sol.status), "message": sol.message}
