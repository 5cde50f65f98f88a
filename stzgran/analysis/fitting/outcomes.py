"""Fit the STZ threshold to flow/arrest outcomes by a probit likelihood.

An experiment (or a DEM run) records at (θ_i, H_i) whether the layer *flows* or *stops*.
The model: a layer flows when ln H exceeds ln H_stop(θ) up to a Gaussian scatter s in
ln H (the spread of preparations, of the plane's roughness, of the reading), so

    P(flows | θ, H) = Φ_N(z),    z = (ln H − ln H_stop(θ)) / s,

Φ_N the standard normal CDF (a probit), and the negative log-likelihood is

    NLL = − Σ_flows ln Φ_N(z_i) − Σ_stops ln Φ_N(−z_i).

H_stop(θ) is the exact STZ closed form in the identifiable parameters (Φ, ℓ, μ) of
:mod:`stzgran.analysis.fitting.identifiable` (μ → 0 and μ → ∞ are limit models there).

How it is fitted
----------------
At fixed m = μτ/(1 + μτ) (τ = tan of the smallest angle at which a layer flowed), the
coordinates (Φ, ln ℓ, ln s) minimise the NLL (SLSQP with the analytic gradient; Φ kept
below that smallest flowing angle, since a flow at θ ≤ Φ has probability 0). μ is then
profiled by :func:`stzgran.analysis.fitting.identifiable.profile_mu` on the cost −2 ln L, whose
95 % interval is {μ : cost(μ) ≤ min + χ²₁(0.95)}, one-sided (0 or ∞) when a limit lies
inside it. Standard errors of Φ, ℓ and s come from the inverse of the NLL's Hessian
(central differences of the analytic gradient) in (Φ, ln ℓ, ln s[, m]); m enters when the
best μ is not a limit, so that the errors of Φ and ℓ include μ's uncertainty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from scipy.special import log_ndtr

from stzgran.errors import InputError
from stzgran.analysis.fitting.identifiable import (IdentifiableReport, log_hstop_model, m_to_mu,
                                           mu_to_m, profile_mu)

#: Fewest outcomes accepted: three parameters and a scatter need at least that many.
MIN_OUTCOMES = 4
#: 95 % point of χ² with one degree of freedom: the likelihood-ratio interval of μ.
CHI2_1_95 = 3.841458820694124
#: z of the two-sided 95 % normal interval: the pointwise band of ln H_stop.
Z_95 = 1.959963984540054
#: Bounds of the scatter s in ln H: 1e-4 (outcomes a curve separates without overlap
#: drive s towards 0; then reported ``separable``) to 10 (no information at all).
SCATTER_BOUNDS = (1e-4, 10.0)
#: Bounds of ℓ (in the unit of H): wide, as in the threshold fit.
ELL_BOUNDS = (1e-3, 1e3)
#: Smallest Φ tried (degrees) and the gap kept below the smallest flowing angle (a flow
#: at θ = Φ would have probability 0, an infinite NLL).
PHI_MIN_DEG, PHI_GAP_DEG = 0.5, 1e-6
#: Offsets below the smallest flowing angle (degrees) of the starts at each μ.
START_PHI_OFFSETS_DEG = (0.3, 2.0, 6.0)
#: Start of the scatter s.
START_SCATTER = 0.2
#: Step of the Hessian's central differences of the gradient (coordinates of order 1).
HESSIAN_STEP = 1e-5
#: Optimiser of the conditional fits and its tolerances. SLSQP, because L-BFGS-B spends
#: milliseconds per iteration in multithreaded BLAS calls on a loaded machine (measured
#: 12 s against 0.8 s for the same profile) and stops on line-search failures at tight
#: tolerances. ftol 1e-13 on an NLL of O(n) is far below its statistical resolution, O(1).
METHOD = "SLSQP"
OPTIONS = {"ftol": 1e-13, "maxiter": 2000}
#: How it is done, for the sidecar.
OUTCOMES_METHOD = ("probit likelihood P(flows) = Phi_N((ln H - ln H_stop(theta))/s), "
                   "SLSQP in (Phi, ln ell, ln s) at fixed mu, mu profiled")


@dataclass(frozen=True)
class OutcomesFit:
    """Result of :func:`fit_outcomes`.

    Attributes
    ----------
    report : IdentifiableReport
        Φ and ℓ with standard errors, μ with its 95 % profile-likelihood interval.
    phi_deg, ell, mu, scatter, scatter_stderr : float
        Best Coulomb angle Φ (degrees), ℓ, μ (0 or inf at a limit) and scatter s.
    tan_ref : float
        τ of the coordinate m.
    covariance : ndarray, shape (p, p)
        Covariance of ``cov_coords`` (Φ in radians, ln ℓ[, m]) for the band; s excluded.
    cov_coords : tuple of str
    nll : float
        Minimum negative log-likelihood.
    predicted_flow, correct : ndarray of bool, shape (n,)
        H > H_stop(θ) at the best fit, and whether that matches the outcome.
    separable : bool
        The fitted curve classifies every outcome right: the likelihood then grows as
        s → 0, so s is not determined (it ends near its lower bound or wherever the
        likelihood stops changing), nor is the curve's place within the gap.
    ok : bool
        The final conditional fit converged.
    message : str
    """

    report: IdentifiableReport
    phi_deg: float
    ell: float
    mu: float
    scatter: float
    scatter_stderr: float
    tan_ref: float
    covariance: np.ndarray
    cov_coords: tuple
    nll: float
    predicted_flow: np.ndarray
    correct: np.ndarray
    separable: bool
    ok: bool
    message: str

    def log_hstop(self, theta_deg):
        """ln H_stop at ``theta_deg`` (degrees), shape (m,); inf at θ ≤ Φ."""
        return log_hstop_model(np.radians(theta_deg), math.radians(self.phi_deg), self.ell,
                               self.mu)

    def log_band(self, theta_deg):
        """95 % pointwise band of ln H_stop(θ) by the delta method: (lo, hi), shape (m,)."""
        _, jac = log_hstop_model(np.radians(theta_deg), math.radians(self.phi_deg),
                                 self.ell, self.mu, jacobian=True, tan_ref=self.tan_ref)
        g = jac[:, [("phi", "ln_ell", "m").index(c) for c in self.cov_coords]]
        base = self.log_hstop(theta_deg)
        with np.errstate(invalid="ignore"):
            var = np.einsum("ij,jk,ik->i", g, self.covariance, g)
            half = Z_95 * np.sqrt(np.where(var >= 0, var, np.nan))
        return base - half, base + half


def check_outcomes(theta_deg, H, flows, where: str) -> None:
    """Refuse outcomes that bound nothing or that no threshold can order.

    Raises
    ------
    InputError
        Fewer than :data:`MIN_OUTCOMES`; one kind only; or outcomes whose every angle
        holding both kinds has every stopped layer thicker than every flowing one (a
        threshold makes thick layers flow: that order contradicts any H_stop(θ)). One
        such angle among angles in the threshold's order is scatter, and is fitted.
    """
    flows = np.asarray(flows, dtype=bool)
    n = flows.size
    if n < MIN_OUTCOMES:
        raise InputError(f"{where} has {n} outcomes; at least {MIN_OUTCOMES} are needed to "
                         "bound a threshold")
    if flows.all() or not flows.any():
        kind = "flows" if flows.all() else "stops"
        raise InputError(f"{where}: every outcome is '{kind}'; outcomes of one kind bound "
                         "nothing, give both flows and stops")
    reversed_at, ordered = reversed_angles(theta_deg, H, flows)
    if reversed_at and not ordered:
        th = reversed_at[0]
        raise InputError(
            f"{where}: inconsistent outcomes: at every angle with both kinds "
            f"({', '.join(f'{t:g}°' for t in reversed_at)}) every stopped layer is thicker "
            f"than every flowing one (first at θ = {th:g}°); no threshold H_stop(θ) orders "
            "them so (check the outcome column)")


def reversed_angles(theta_deg, H, flows):
    """Angles holding both kinds where every stop is thicker than every flow, and those
    where some flow is thicker than some stop (the threshold's order): two lists."""
    theta = np.asarray(theta_deg, dtype=float)
    H = np.asarray(H, dtype=float)
    flows = np.asarray(flows, dtype=bool)
    rev, ordered = [], []
    for th in np.unique(theta):
        sel = theta == th
        f, s = H[sel & flows], H[sel & ~flows]
        if f.size and s.size:
            (rev if s.min() > f.max() else ordered).append(float(th))
    return rev, ordered


class _Likelihood:
    """NLL and gradient in x = (Φ rad, ln ℓ, ln s[, m]); m fixed unless in x."""

    def __init__(self, theta_deg, H, flows, tau):
        self.theta = np.radians(np.asarray(theta_deg, dtype=float))
        self.log_H = np.log(np.asarray(H, dtype=float))
        self.sign = np.where(np.asarray(flows, dtype=bool), 1.0, -1.0)
        self.tau = tau

    def __call__(self, x, m=None):
        phi, ell, s = x[0], math.exp(x[1]), math.exp(x[2])
        m = x[3] if m is None else m
        log_h, jac = log_hstop_model(self.theta, phi, ell, m_to_mu(m, self.tau),
                                     jacobian=True, tan_ref=self.tau)
        finite = np.isfinite(log_h)
        with np.errstate(invalid="ignore"):
            z = np.where(finite, (self.log_H - log_h) / s, -np.inf)
        wz = self.sign * z
        value = -float(np.sum(log_ndtr(wz)))
        # d(−ln Φ_N(wz))/dz = −w φ_N(wz)/Φ_N(wz), as exp(ln φ_N − ln Φ_N): stable for wz ≪ 0.
        with np.errstate(invalid="ignore", over="ignore"):
            mills = np.exp(-0.5 * wz * wz - 0.5 * math.log(2 * math.pi) - log_ndtr(wz))
        dz = np.where(finite, -self.sign * mills, 0.0)
        jz = np.where(finite[:, None], -jac / s, 0.0)  # ∂z/∂(Φ, ln ℓ, m)
        grad = [float(dz @ jz[:, 0]), float(dz @ jz[:, 1]),
                float(dz @ np.where(finite, -z, 0.0))]
        if len(x) > 3:
            grad.append(float(dz @ jz[:, 2]))
        return value, np.array(grad)


def _minimise(lik, x0, bounds, m=None):
    x0 = np.array([min(max(v, lo), hi) for v, (lo, hi) in zip(x0, bounds)])
    return minimize(lik, x0, args=(m,), jac=True, method=METHOD, bounds=bounds,
                    options=OPTIONS)


def _hessian(lik, x):
    """Central differences of the analytic gradient, symmetrised."""
    p = x.size
    hmat = np.empty((p, p))
    for k in range(p):
        h = HESSIAN_STEP * max(1.0, abs(x[k]))
        xp, xm = x.copy(), x.copy()
        xp[k] += h
        xm[k] -= h
        hmat[:, k] = (lik(xp)[1] - lik(xm)[1]) / (2 * h)
    return 0.5 * (hmat + hmat.T)


def fit_outcomes(theta_deg, H, flows, mu_fixed: float | None = None) -> OutcomesFit:
    """Fit (Φ, ℓ, μ) and the scatter s to flow/arrest outcomes (module docstring).

    Parameters
    ----------
    theta_deg, H : array_like, shape (n,)
        Angles (degrees) and layer heights (positive; their unit becomes ℓ's).
    flows : array_like of bool, shape (n,)
        True where the layer flowed, False where it stopped. Check them with
        :func:`check_outcomes` first.
    mu_fixed : float, optional
        Hold μ at this value (0 and inf for the limits) instead of profiling it.

    Returns
    -------
    OutcomesFit
    """
    theta = np.asarray(theta_deg, dtype=float)
    flows = np.asarray(flows, dtype=bool)
    theta_min = float(theta[flows].min())
    tau = math.tan(math.radians(theta_min))
    lik = _Likelihood(theta, H, flows, tau)
    phi_hi = math.radians(theta_min - PHI_GAP_DEG)
    bounds = [(math.radians(PHI_MIN_DEG), phi_hi), tuple(map(math.log, ELL_BOUNDS)),
              tuple(map(math.log, SCATTER_BOUNDS))]
    memo, warm = {}, {"x": None}

    def inner_fit(m):
        m = float(m)
        if m not in memo:
            mu = m_to_mu(m, tau)
            # The warm start (the neighbouring m's optimum) and one fresh start; the full
            # set of fresh starts only for the first m.
            starts = [] if warm["x"] is None else [warm["x"]]
            offsets = START_PHI_OFFSETS_DEG if warm["x"] is None else START_PHI_OFFSETS_DEG[1:2]
            for off in offsets:
                phi = math.radians(max(theta_min - off, PHI_MIN_DEG))
                shape = log_hstop_model(lik.theta, phi, 1.0, mu)
                ok = np.isfinite(shape)
                starts.append((phi, float(np.median(lik.log_H[ok] - shape[ok])),
                               math.log(START_SCATTER)))
            sols = [_minimise(lik, x0, bounds, m) for x0 in starts]
            memo[m] = min(sols, key=lambda s: s.fun)
            warm["x"] = tuple(memo[m].x)
        return memo[m]

    def refine(m0):
        sol0 = inner_fit(m0)
        sol = _minimise(lik, (*sol0.x, m0), bounds + [(0.0, 1.0)])
        if not sol.success:
            return m0, math.inf
        warm["x"] = tuple(sol.x[:3])
        return float(sol.x[3]), 2.0 * float(sol.fun)

    if mu_fixed is None:
        prof = profile_mu(lambda m: 2.0 * inner_fit(m).fun, CHI2_1_95, (0.0, 1.0), refine)
        m, limit, interval_m = prof.m_best, prof.limit, prof.interval_m
    else:
        m = mu_to_m(mu_fixed, tau)
        limit = "mu->0" if mu_fixed == 0 else "mu->inf" if math.isinf(mu_fixed) else None
        interval_m = (m, m)
    best = inner_fit(m)
    mu = m_to_mu(m, tau)
    x = np.array(best.x)
    interior = limit is None and mu_fixed is None
    if interior:
        x = np.append(x, m)
    with np.errstate(all="ignore"):
        hess = _hessian(lambda y: lik(y, None if interior else m), x)
        try:
            cov = np.linalg.inv(hess)
            if np.any(np.diag(cov) <= 0) or not np.all(np.isfinite(cov)):
                raise np.linalg.LinAlgError
        except np.linalg.LinAlgError:
            cov = np.full_like(hess, np.nan)
    sd = np.sqrt(np.diag(cov))
    phi, ell, s = x[0], math.exp(x[1]), math.exp(x[2])
    report = IdentifiableReport(
        coulomb_angle_deg=math.degrees(phi), coulomb_angle_stderr_deg=math.degrees(sd[0]),
        ell=ell, ell_stderr=ell * float(sd[1]), mu=None if limit else mu,
        mu_interval=(m_to_mu(interval_m[0], tau), m_to_mu(interval_m[1], tau)),
        limit=limit, level=0.95, fixed={} if mu_fixed is None else {"mu": mu_fixed})
    keep = [0, 1] + ([3] if interior else [])
    cov_coords = ("phi", "ln_ell") + (("m",) if interior else ())
    predicted = lik.log_H > log_hstop_model(lik.theta, phi, ell, mu)
    # A curve that classifies every outcome right makes the likelihood tend to 1 as
    # s → 0: the maximum is then at s = 0 and the curve's place in the gap is free.
    separable = bool(np.all(predicted == flows))
    return OutcomesFit(report, math.degrees(phi), ell, mu, s, s * float(sd[2]), tau,
                       cov[np.ix_(keep, keep)], cov_coords, float(best.fun), predicted,
                       predicted == flows, bool(separable), bool(best.success),
                       str(best.message))

