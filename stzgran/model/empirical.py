"""Closed-form H_stop(θ) of the models ``stzgran fit`` compares the STZ theory with.

Both are functions of θ (degrees) with their own parameters; lengths are in the unit of
the data (bead diameters d for the bundled tables). Where a model predicts that no layer
flows (θ at or below its yield angle) H_stop is ``inf``, like :func:`stzgran.model.stz.hstop_exact`.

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
``tests/analysis/test_fit.py`` checks both factors against finite-difference eigenvalues of the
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

from stzgran.model.stz import stress_ratio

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
              "linear stability of g = 0 with g(0) = 0, g'(H) = 0 (derived in stzgran.model.empirical)")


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
