"""Fit the velocity scale E0^{3/2}/√α of the STZ model to surface velocities.

H_stop(θ) fixes (γ, μ, ℓ) only. The steady fields then scale exactly with E0 and α: from
ε̇ = E0 √T (s − Δc) and α T^{3/2} = σ ε̇, T = (σ ε̇/α)^{2/3} and ε̇^{2/3} ∝ E0 α^{-1/3},
so ε̇ — and every velocity u(y) = ∫ 2ε̇ — is E0^{3/2}/√α times its value at E0 = α = 1.
One number c = E0^{3/2}/√α therefore carries every velocity: u(θ, H) = c · u₁(θ, H), with
u₁ the surface velocity of the error-controlled steady solver
(:func:`stzgran.solvers.steady.adaptive.controlled_profile`, nonlocal, relative tolerance
:data:`MODEL_RTOL`) at unit scale.

c is fitted on the same misfit as H_stop, the logarithm: r_i = ln(c u₁,i / u_i), whose
least-squares solution is closed-form, ln c = mean(ln u_i − ln u₁,i), with standard error
s/√n, s² = Σ r²/(n − 1) (the formal error; it assumes the model's shape is right), combined
in quadrature with the largest estimated relative error of the model's u₁.

The flow rule ū/√(gH) = β H/H_stop(θ) (Pouliquen 1999) then follows: ū = c ū₁ is the
model's depth-averaged velocity at the data's (θ, H), and β is its least-squares slope
through the origin against H/H_stop (g = 1 at ρg = 1, ρ = 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stzgran.errors import InputError, SolverError
from stzgran.status import Status
from stzgran.discretisation.mesh import trapezoid_weights
from stzgran.regression import proportional_fit
from stzgran.solvers.steady.adaptive import controlled_profile
from stzgran.parameters import STZParameters

#: Relative tolerance of the model's surface velocities u₁: far below any measured scatter,
#: so the fitted scale's error is the data's (the estimate, when not met, enters stderr).
MODEL_RTOL = 1e-8
#: Coarsest mesh level of those solves (the levels double from it until MODEL_RTOL is met).
MODEL_N_START = 256
from stzgran.model.stz import hstop_exact

#: The method, for the sidecar.
VELOCITY_METHOD = ("ln c = mean(ln u_data − ln u₁), u₁ the surface velocity of the "
                   "error-controlled nonlocal steady solver at E0 = α = 1")


@dataclass(frozen=True)
class VelocityFit:
    """Result of :func:`fit_velocity_scale`.

    Attributes
    ----------
    scale, stderr : float
        c = E0^{3/2}/√α and its formal standard error (``nan`` for one point).
    theta_deg, H, u : ndarray, shape (n,)
        The table.
    hstop : ndarray, shape (n,)
        The model's H_stop at each angle.
    u_unit, ubar_unit : ndarray, shape (n,)
        Model surface and depth-averaged velocities at unit scale.
    residuals : ndarray, shape (n,)
        ln(c u₁/u).
    rms : float
        RMS of the residuals.
    beta, beta_stderr, beta_scatter : float
        Flow-rule slope β of c ū₁/√H against H/H_stop, its standard error (the slope's
        regression error and the scale's, in quadrature) and the RMS relative deviation
        of the model's flows from β H/H_stop (nan with fewer than two points).
    params : STZParameters
        (γ, μ, ℓ) used, with E0 = α = 1.
    N : int
        Coarsest mesh level of the error-controlled steady solver.
    """

    scale: float
    stderr: float
    theta_deg: np.ndarray
    H: np.ndarray
    u: np.ndarray
    hstop: np.ndarray
    u_unit: np.ndarray
    ubar_unit: np.ndarray
    residuals: np.ndarray
    rms: float
    beta: float
    beta_stderr: float
    beta_scatter: float
    params: STZParameters
    N: int

    def to_dict(self) -> dict:
        return {
            "velocity_scale": {"value": self.scale, "stderr": self.stderr,
                               "definition": "E0^(3/2)/sqrt(alpha)"},
            "flow_rule_beta": {"value": self.beta, "stderr": self.beta_stderr,
                               "relative_scatter": self.beta_scatter,
                               "definition": "ubar/sqrt(g H) = beta H/H_stop(theta), least "
                                             "squares through 0 over the model's flows at "
                                             "the data's (theta, H), g = 1"},
            "rms_log_residual": self.rms, "n_points": int(self.u.size),
            "parameters_used": {"gamma": self.params.gamma, "mu": self.params.mu,
                                "ell": self.params.ell},
            "method": VELOCITY_METHOD, "N_start": self.N, "model_rtol": MODEL_RTOL,
        }


def check_velocity_rows(theta_deg, H, hstop, where: str) -> None:
    """Refuse layers that cannot flow in the model: H ≤ H_stop(θ)."""
    bad = np.flatnonzero(~(np.asarray(H) > np.asarray(hstop)))
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"{where}, row {i + 2}: H = {H[i]:g} ≤ H_stop(θ = {theta_deg[i]:g}°) = "
            f"{hstop[i]:.4g} of the model, where no steady flow exists ({bad.size} such "
            "rows); drop them or check the parameters")


def fit_velocity_scale(theta_deg, H, u_surface, params: STZParameters, *,
                       N: int = MODEL_N_START,
                       where: str = "velocity table") -> VelocityFit:
    """Fit c = E0^{3/2}/√α to surface velocities at the given (γ, μ, ℓ).

    Parameters
    ----------
    theta_deg, H, u_surface : array_like, shape (n,)
        Angles (degrees), layer heights (unit of ℓ) and surface velocities (model units,
        ρg = 1), u > 0.
    params : STZParameters
        γ, μ, ℓ of the model (E0, α are replaced by 1).
    N : int
        Coarsest mesh level of the error-controlled steady solver.
    where : str
        Names the table in error messages.

    Raises
    ------
    InputError
        A layer at or below the model's H_stop.
    SolverError
        The steady solver failed at some row.
    """
    theta = np.asarray(theta_deg, dtype=float)
    H = np.asarray(H, dtype=float)
    u = np.asarray(u_surface, dtype=float)
    unit = params.with_(E0=1.0, alpha=1.0)
    hstop = np.asarray(hstop_exact(theta, unit), dtype=float)
    check_velocity_rows(theta, H, hstop, where)
    u1, ubar1 = np.empty_like(u), np.empty_like(u)
    model_error = 0.0
    for i, (th, h) in enumerate(zip(theta, H)):
        ctl = controlled_profile(float(th), float(h), unit, MODEL_RTOL, N_start=int(N))
        prof = ctl.profile
        if prof.status not in (Status.CONVERGED, Status.TOLERANCE_NOT_MET):
            raise SolverError(f"{where}, row {i + 2} (θ = {th:g}°, H = {h:g}): steady solver "
                              f"{prof.status}: {prof.message}", status=prof.status,
                              iterations=prof.iterations, residual=prof.residual)
        model_error = max(model_error, float(ctl.estimate["u_surface"]))
        u1[i] = prof.u[-1]
        ubar1[i] = float(np.sum(trapezoid_weights(prof.y) * prof.u) / prof.H)
    d = np.log(u) - np.log(u1)
    log_c = float(np.mean(d))
    n = d.size
    resid = log_c - d
    s = math.sqrt(float(resid @ resid) / (n - 1)) if n > 1 else math.nan
    scale = math.exp(log_c)
    stderr = scale * math.hypot(s / math.sqrt(n) if n > 1 else 0.0, model_error)
    if n >= 2:
        fr = proportional_fit(H / hstop, scale * ubar1 / np.sqrt(H))
        beta_se = fr.beta * math.hypot(fr.beta_se / fr.beta, stderr / scale)
        beta, beta_scatter = fr.beta, fr.relative_scatter
    else:
        beta = float(scale * ubar1[0] / math.sqrt(H[0]) / (H[0] / hstop[0]))
        beta_se, beta_scatter = math.nan, math.nan
    return VelocityFit(scale, stderr, theta, H, u, hstop, u1, ubar1, resid,
                       float(np.sqrt(np.mean(resid * resid))), beta, beta_se, beta_scatter,
                       unit, N)
