"""Time integration of the uniform shear cell (scene 1), independent of its closed form.

In a uniform cell at shear stress σ and pressure P = σ/ζ the model reduces to three ODEs
(ω = ω0 = |σ ε̇|/P = ζ |ε̇|, Λ kept as a variable)::

    ε̇      = E0 √T (Λ sinh(μζ) − Δ cosh(μζ))
    dΔ/dt   = (ε̇ − γ ω Δ) / ε0
    dΛ/dt   = γ ω (1 − Λ) / ε0
    dT/dt   = σ ε̇ − α T^{3/2}

Integrating them from a generic initial state and looking at where they end up tests the
paper's shear-cell statements (the Coulomb criterion, Bagnold's scaling) without using the
closed-form steady state at all.

Two choices are needed at T = 0 and when the cell shears backwards (ε̇ < 0, which happens
when Δ overshoots Λ tanh(μζ)):

- the creation rate is ω = |σ ε̇|/P, never negative (a negative rate would *create* order
  by destroying zones, which the model does not describe);
- T is clipped at 0 inside √T and T^{3/2}: the integrator may step a hair below zero, and
  the clipped right-hand side keeps it from going further.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from stzgran import regression
from stzgran.errors import InputError, SolverError
from stzgran.parameters import STZParameters
from stzgran.model.stz import strain_rate, stress_ratio
from stzgran.status import Status

#: Relative tolerance of the integrator. The steady values it produces are then accurate
#: to about this, which is far below every tolerance the paper study applies (≥ 1e-6).
DEFAULT_RTOL = 1e-10
#: Absolute tolerance on (Δ, Λ, T). T decays to ~1e-8 by the end of an arrest run (it
#: falls as t^-2); 1e-16 keeps it resolved.
DEFAULT_ATOL = 1e-16
#: Generic initial state (Δ, Λ, T/σ): unbiased, half the steady STZ density, and a
#: temperature of the order of the flowing one. Nothing about it is tuned to the answer.
GENERIC_INITIAL_STATE = (0.0, 0.5, 1.0)
#: The scipy integrator (switches between stiff and non-stiff steps on its own: the cell
#: is stiff while it relaxes and not once it has settled).
INTEGRATOR = "LSODA"


@dataclass(frozen=True)
class ShearCellRun:
    """A trajectory of the uniform shear cell, arrays of shape (n,).

    Attributes
    ----------
    theta_deg, sigma : float
        Stress ratio as an angle (ζ = tan θ, degrees) and shear stress σ (ρg = 1 units).
    t : ndarray
        Output times (units of ε0 for the fabric, 1/√σ for the rest; see the module doc).
    Delta, Lambda, T, strain_rate : ndarray
        State and ε̇ at those times.
    status : int
        solve_ivp status (0 = reached t_end).
    message : str
        solve_ivp message.
    nfev : int
        Right-hand-side evaluations.
    integrator, rtol, atol : str, float, float
        The scipy integrator and the tolerances this run used (for a sidecar).
    """

    theta_deg: float
    sigma: float
    t: np.ndarray
    Delta: np.ndarray
    Lambda: np.ndarray
    T: np.ndarray
    strain_rate: np.ndarray
    status: int
    message: str
    nfev: int
    integrator: str = INTEGRATOR
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL

    @property
    def ok(self) -> bool:
        """Whether the integrator reached t_end (solve_ivp status 0)."""
        return self.status == 0

    def final(self) -> dict:
        """The last state as a dict of floats."""
        return {"Delta": float(self.Delta[-1]), "Lambda": float(self.Lambda[-1]),
                "T": float(self.T[-1]), "strain_rate": float(self.strain_rate[-1])}


def _rhs(zeta: float, sigma: float, params: STZParameters):
    gamma, eps0, alpha = params.gamma, params.eps0, params.alpha

    def f(t, y):
        Delta, Lambda, T = y
        rate = float(strain_rate(T, Delta, Lambda, zeta, params))
        omega = zeta * abs(rate)
        return [(rate - gamma * omega * Delta) / eps0,
                gamma * omega * (1.0 - Lambda) / eps0,
                sigma * rate - alpha * max(T, 0.0) ** 1.5]

    return f


def integrate_shear_cell(theta_deg: float, sigma: float, params: STZParameters, t_end: float,
                         *, n_out: int = 200, initial=GENERIC_INITIAL_STATE,
                         rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL) -> ShearCellRun:
    """Integrate the uniform shear cell from a generic state to ``t_end``.

    Parameters
    ----------
    theta_deg : float
        Stress ratio ζ = σ/P expressed as an angle, ζ = tan θ (degrees).
    sigma : float
        Shear stress σ > 0 (ρg = 1 units).
    params : STZParameters
    t_end : float
        Final time (> 1).
    n_out : int
        Number of output times, log-spaced from 1 to ``t_end`` (plus t = 0).
    initial : tuple of float
        (Δ, Λ, T/σ) at t = 0.
    rtol, atol : float
        Integrator tolerances (LSODA).

    Returns
    -------
    ShearCellRun

    Raises
    ------
    SolverError
        If the integrator stops before ``t_end``.
    """
    if not (math.isfinite(sigma) and sigma > 0):
        raise InputError(f"shear stress σ must be finite and positive, got {sigma!r}")
    if not (math.isfinite(t_end) and t_end > 1.0):
        raise InputError(f"t_end must be finite and > 1, got {t_end!r}")
    zeta = float(stress_ratio(theta_deg))
    Delta0, Lambda0, T0_per_sigma = initial
    t_eval = np.concatenate([[0.0], np.geomspace(1.0, t_end, n_out)])
    # LSODA reports its trouble as a Python warning before it stops; it belongs in the
    # one-line failure below, not on the user's terminal as a raw warning.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sol = solve_ivp(_rhs(zeta, sigma, params), (0.0, t_end),
                        [Delta0, Lambda0, T0_per_sigma * sigma], method=INTEGRATOR,
                        t_eval=t_eval, rtol=rtol, atol=atol)
    if sol.status != 0:
        said = "".join(f" ({w.message})" for w in caught[:1])
        raise SolverError(f"shear-cell integration at θ = {theta_deg:g}°, σ = {sigma:g} "
                          f"stopped at t = {sol.t[-1]:.3g}: {sol.message}{said}",
                          status=Status.INTEGRATION_FAILED)
    Delta, Lambda, T = sol.y
    rate = strain_rate(T, Delta, Lambda, zeta, params)
    return ShearCellRun(float(theta_deg), float(sigma), sol.t, Delta, Lambda, T, rate,
                        int(sol.status), str(sol.message), int(sol.nfev), INTEGRATOR,
                        float(rtol), float(atol))


def late_slope(t: np.ndarray, values: np.ndarray, t_from: float) -> float:
    """Least-squares slope of log|values| against log t for t ≥ ``t_from``.

    Used to tell an algebraic decay (slope ≈ −2 for T after arrest) from a plateau
    (slope ≈ 0 when the cell flows). Only the late-time selection is this function's;
    the slope is :func:`stzgran.regression.loglog_slope`.
    """
    late = np.asarray(t) >= t_from
    return regression.loglog_slope(np.asarray(t)[late], np.asarray(values)[late],
                                   magnitude=True)
