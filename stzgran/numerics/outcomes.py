"""Fit the STZ threshold to flow/arrest outcomes by a probit likelihood.

An experiment (or a DEM run) records at (θ_i, H_i) whether the layer *flows* or *stops*.
The model: a layer flows when ln H exceeds ln H_stop(θ) up to a Gaussian scatter s in
ln H (the spread of preparations, of the plane's roughness, of the reading), so

    P(flows | θ, H) = Φ_N(z),    z = (ln H − ln H_stop(θ)) / s,

Φ_N the standard normal CDF (a probit), and the negative log-likelihood is

    NLL = − Σ_flows ln Φ_N(z_i) − Σ_stops ln Φ_N(−z_i).

H_stop(θ) is the exact STZ closed form written with the identifiable parameters
(Φ, ℓ, μ): the gain γ tanθ tanh(μ tanθ) equals tanθ tanh(μ tanθ)/(tanΦ tanh(μ tanΦ)),
which tends to (tanθ/tanΦ)² as μ → 0 and to tanθ/tanΦ as μ → ∞, both finite models.

How it is fitted
----------------
At fixed μ, (Φ, ln ℓ, ln s) minimise the NLL (SLSQP with the analytic gradient; Φ kept below the smallest angle
at which a layer flowed, since a flow at θ ≤ Φ has probability 0). μ is then profiled:
the conditional minimum NLL(μ) on a log grid plus both limits, refined by a bounded
scalar search in ln μ around the best interior grid point. The 95 % profile-likelihood
interval of μ is {μ : 2 (NLL(μ) − NLL_min) ≤ χ²₁(0.95)}, read off the grid by linear
interpolation in ln μ, and one-sided (0 or ∞) when a limit lies inside it. Standard errors
of Φ, ℓ and s come from the inverse of the NLL's Hessian (central differences) in
(Φ, ln ℓ, ln s[, ln μ]); ln μ enters when the best μ is interior, so that the errors of
Φ and ℓ include μ's uncertainty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize, minimize_scalar
from scipy.special import log_ndtr

from stzgran.errors import InputError

#: Fewest outcomes accepted: three parameters and a scatter need at least that many.
MIN_OUTCOMES = 4
#: 95 % point of χ² with one degree of freedom: the likelihood-ratio interval of μ.
CHI2_1_95 = 3.841458820694124
#: z of the two-sided 95 % normal interval: the pointwise band of ln H_stop.
Z_95 = 1.959963984540054
#: μ grid of the profile likelihood: log-spaced over six decades around the paper's 0.98,
#: four per decade; beyond it the limits μ → 0 and μ → ∞ are evaluated as models.
MU_GRID = 10.0 ** np.linspace(-3.0, 3.0, 25)
#: Bounds of the scatter s in ln H: 1e-4 (outcomes a curve separates without overlap
#: drive s to it; then reported ``separable``) to 10 (no information at all).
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
#: Relative step of the Hessian's central differences (on parameters of order 1–10).
HESSIAN_STEP = 1e-4
#: Optimiser of the conditional fits and its tolerances. SLSQP, because L-BFGS-B spends
#: milliseconds per iteration in multithreaded BLAS calls on a loaded machine (measured
#: 12 s against 0.8 s for the same profile) and stops on line-search failures at tight
#: tolerances. ftol 1e-13 on an NLL of O(n) is far below its statistical resolution, O(1).
METHOD = "SLSQP"
OPTIONS = {"ftol": 1e-13, "maxiter": 2000}


def log_hstop(theta_deg, phi_deg: float, ell: float, mu: float):
    """ln H_stop(θ) of the STZ closed form in the identifiable parameters.

    Parameters
    ----------
    theta_deg : array_like, shape (n,)
        Angles (degrees).
    phi_deg : float
        Coulomb angle Φ (degrees).
    ell : float
        STZ size ℓ (unit of H).
    mu : float
        μ ≥ 0; ``0`` and ``inf`` give the two limit models.

    Returns
    -------
    ndarray, shape (n,)
        ln H_stop; ``inf`` at θ ≤ Φ (jammed at every height).
    """
    t = np.tan(np.radians(np.asarray(theta_deg, dtype=float)))
    tp = math.tan(math.radians(phi_deg))
    if mu == 0.0:
        gain = (t / tp) ** 2
    elif math.isinf(mu):
        gain = t / tp
    else:
        gain = t * np.tanh(mu * t) / (tp * math.tanh(mu * tp))
    with np.errstate(invalid="ignore", divide="ignore"):
        q = np.sqrt(np.where(gain > 1.0, gain - 1.0, np.nan))
        out = np.log(2.0 * ell * np.arctan(1.0 / q) / q)
    return np.where(gain > 1.0, out, np.inf)


def mu_label(mu: float) -> str:
    return "mu->0" if mu == 0.0 else "mu->inf" if math.isinf(mu) else None


@dataclass
class OutcomesFit:
    """Result of :func:`fit_outcomes`.

    Attributes
    ----------
    phi_deg, ell, mu, scatter : float
        Best Coulomb angle Φ (degrees), ℓ, μ (0 or inf for a limit) and scatter s.
    stderr : dict
        Standard errors of ``phi_deg``, ``ell``, ``scatter`` (and ``mu`` when interior);
        ``nan`` where the Hessian is not positive definite.
    covariance : ndarray, shape (p, p)
        Covariance of (Φ, ln ℓ[, ln μ]) used for the band (s excluded).
    mu_interval : tuple of float
        95 % profile-likelihood interval of μ (may be (0, x) or (x, inf)).
    profile : list of dict
        ``mu`` and ``nll`` of the profile (grid, limits, refinement).
    nll : float
        Minimum negative log-likelihood.
    predicted_flow, correct : ndarray of bool, shape (n,)
        H > H_stop(θ) at the best fit, and whether that matches the outcome.
    separable : bool
        The scatter ended at its lower bound: the curve separates the outcomes without
        overlap and its position within the gap is not determined by them.
    success : bool
        Every conditional fit of the profile converged.
    message : str
    """

    phi_deg: float
    ell: float
    mu: float
    scatter: float
    stderr: dict
    covariance: np.ndarray
    cov_names: tuple
    mu_interval: tuple
    profile: list
    nll: float
    predicted_flow: np.ndarray
    correct: np.ndarray
    separable: bool
    success: bool
    message: str
    theta_deg: np.ndarray = field(repr=False, default=None)

    @property
    def limit(self):
        return mu_label(self.mu)

    def log_hstop(self, theta_deg):
        return log_hstop(theta_deg, self.phi_deg, self.ell, self.mu)

    def log_band(self, theta_deg):
        """95 % pointwise band of ln H_stop(θ) (delta method): (lo, hi), shape (m,)."""
        theta = np.asarray(theta_deg, dtype=float)
        base = self.log_hstop(theta)
        x0 = self._x()
        grads = []
        for k in range(x0.size):
            h = HESSIAN_STEP * max(1.0, abs(x0[k]))
            xp, xm = x0.copy(), x0.copy()
            xp[k] += h
            xm[k] -= h
            grads.append((self._log_h_at(theta, xp) - self._log_h_at(theta, xm)) / (2 * h))
        g = np.column_stack(grads)
        with np.errstate(invalid="ignore"):
            var = np.einsum("ij,jk,ik->i", g, self.covariance, g)
            half = Z_95 * np.sqrt(np.where(var >= 0, var, np.nan))
        return base - half, base + half

    def _x(self):
        x = [self.phi_deg, math.log(self.ell)]
        if "mu" in self.cov_names:
            x.append(math.log(self.mu))
        return np.array(x)

    def _log_h_at(self, theta, x):
        mu = math.exp(x[2]) if "mu" in self.cov_names else self.mu
        return log_hstop(theta, x[0], math.exp(x[1]), mu)


def check_outcomes(theta_deg, H, flows, where: str) -> None:
    """Refuse outcomes that bound nothing or that no threshold can order.

    Raises
    ------
    InputError
        Fewer than :data:`MIN_OUTCOMES`; one kind only; or an angle at which every
        stopped layer is thicker than every flowing one (a threshold makes thick layers
        flow: the reverse ordering is inconsistent with any H_stop(θ)).
    """
    n = len(flows)
    if n < MIN_OUTCOMES:
        raise InputError(f"{where} has {n} outcomes; at least {MIN_OUTCOMES} are needed to "
                         "bound a threshold")
    if flows.all() or not flows.any():
        kind = "flows" if flows.all() else "stops"
        raise InputError(f"{where}: every outcome is '{kind}'; outcomes of one kind bound "
                         "nothing, give both flows and stops")
    theta = np.asarray(theta_deg, dtype=float)
    H = np.asarray(H, dtype=float)
    for th in np.unique(theta):
        sel = theta == th
        f, s = H[sel & flows], H[sel & ~flows]
        if f.size and s.size and s.min() > f.max():
            raise InputError(
                f"{where}: inconsistent outcomes at θ = {th:g}°: every stopped layer "
                f"(H ≥ {s.min():g}) is thicker than every flowing one (H ≤ {f.max():g}); "
                "no threshold H_stop(θ) orders them so (check the outcome column)")


def _dlog_hstop_dphi(theta, phi, mu):
    """∂ ln H_stop/∂Φ (per degree), shape (n,); 0 where jammed (θ ≤ Φ)."""
    t = np.tan(np.radians(theta))
    tp = math.tan(math.radians(phi))
    sec2 = 1.0 + tp * tp
    if mu == 0.0:
        gain, dlog_d = (t / tp) ** 2, 2.0 * sec2 / tp
    elif math.isinf(mu):
        gain, dlog_d = t / tp, sec2 / tp
    else:
        th = math.tanh(mu * tp)
        gain = t * np.tanh(mu * t) / (tp * th)
        dlog_d = sec2 * (th + mu * tp * (1.0 - th * th)) / (tp * th)
    flowing = gain > 1.0
    with np.errstate(invalid="ignore", divide="ignore"):
        q = np.sqrt(np.where(flowing, gain - 1.0, np.nan))
        # ln H = ln 2ℓ + ln arctan(1/q) − ln q with q² = A − 1, and ∂A/∂Φ = −A D'/D.
        dlnh_dq = -1.0 / ((1.0 + q * q) * np.arctan(1.0 / q)) - 1.0 / q
        out = dlnh_dq / (2.0 * q) * (-gain * dlog_d) * (math.pi / 180.0)
    return np.where(flowing, out, 0.0)


def _nll(theta, log_H, flows, phi, ell, mu, s):
    z = (log_H - log_hstop(theta, phi, ell, mu)) / s
    return -float(np.sum(log_ndtr(np.where(flows, z, -z))))


def _nll_and_grad(x, theta, log_H, flows, mu):
    """NLL and its gradient in (Φ, ln ℓ, ln s) at fixed μ."""
    phi, ell, s = x[0], math.exp(x[1]), math.exp(x[2])
    with np.errstate(invalid="ignore"):
        z = (log_H - log_hstop(theta, phi, ell, mu)) / s
    sign = np.where(flows, 1.0, -1.0)
    wz = sign * z
    value = -float(np.sum(log_ndtr(wz)))
    # d(−ln Φ_N(w z))/dz = −w φ_N(wz)/Φ_N(wz) = −w exp(ln φ_N − ln Φ_N): stable for wz ≪ 0.
    with np.errstate(invalid="ignore", over="ignore"):
        mills = np.exp(-0.5 * wz * wz - 0.5 * math.log(2 * math.pi) - log_ndtr(wz))
        dz = np.where(np.isfinite(z), -sign * mills, 0.0)
    dz_dphi = -_dlog_hstop_dphi(theta, phi, mu) / s
    grad = np.array([float(dz @ dz_dphi), float(np.sum(dz) * (-1.0 / s)),
                     float(dz @ np.where(np.isfinite(z), -z, 0.0))])
    return value, grad


def _fit_at_mu(theta, log_H, flows, mu, phi_hi, starts):
    """Minimise the NLL over (Φ, ln ℓ, ln s) at fixed μ; best of ``starts``."""
    bounds = [(PHI_MIN_DEG, phi_hi), tuple(map(math.log, ELL_BOUNDS)),
              tuple(map(math.log, SCATTER_BOUNDS))]
    best = None
    for x0 in starts:
        x0 = np.array([min(max(v, lo), hi) for v, (lo, hi) in zip(x0, bounds)])
        sol = minimize(_nll_and_grad, x0, args=(theta, log_H, flows, mu), jac=True,
                       method=METHOD, bounds=bounds, options=OPTIONS)
        if best is None or sol.fun < best.fun:
            best = sol
    return best


def _default_starts(theta, log_H, flows, mu, phi_hi):
    starts = []
    for off in START_PHI_OFFSETS_DEG:
        phi = max(phi_hi - off, PHI_MIN_DEG)
        shape = log_hstop(theta, phi, 1.0, mu)
        ok = np.isfinite(shape)
        if not ok.any():
            continue
        starts.append((phi, float(np.median(log_H[ok] - shape[ok])), math.log(START_SCATTER)))
    return starts


def _hessian(f, x):
    p = x.size
    hmat = np.empty((p, p))
    steps = HESSIAN_STEP * np.maximum(1.0, np.abs(x))
    for i in range(p):
        for j in range(i, p):
            def at(di, dj):
                y = x.copy()
                y[i] += di * steps[i]
                y[j] += dj * steps[j]
                return f(y)
            val = (at(1, 1) - at(1, -1) - at(-1, 1) + at(-1, -1)) / (4 * steps[i] * steps[j])
            hmat[i, j] = hmat[j, i] = val
    return hmat


def _crossing(mus, excess, side):
    """Where 2ΔNLL crosses χ²₁(0.95) on one side of the minimum (linear in ln μ)."""
    idx = int(np.argmin(excess))
    rng = range(idx, 0, -1) if side == "lo" else range(idx, len(mus) - 1)
    for k in rng:
        a, b = (k, k - 1) if side == "lo" else (k, k + 1)
        if excess[b] > CHI2_1_95:
            ma, mb = mus[a], mus[b]
            if ma == 0.0 or mb == 0.0 or math.isinf(ma) or math.isinf(mb):
                return mb if excess[a] > CHI2_1_95 else ma
            w = (CHI2_1_95 - excess[a]) / (excess[b] - excess[a])
            return float(math.exp(math.log(ma) + w * (math.log(mb) - math.log(ma))))
    return mus[0] if side == "lo" else mus[-1]


def fit_outcomes(theta_deg, H, flows) -> OutcomesFit:
    """Fit (Φ, ℓ, μ) and the scatter s to flow/arrest outcomes (module docstring).

    Parameters
    ----------
    theta_deg, H : array_like, shape (n,)
        Angles (degrees) and layer heights (positive; their unit becomes ℓ's).
    flows : array_like of bool, shape (n,)
        True where the layer flowed, False where it stopped. Checked by
        :func:`check_outcomes` first.

    Returns
    -------
    OutcomesFit
    """
    theta = np.asarray(theta_deg, dtype=float)
    log_H = np.log(np.asarray(H, dtype=float))
    flows = np.asarray(flows, dtype=bool)
    phi_hi = float(theta[flows].min()) - PHI_GAP_DEG
    profile, fits, previous = [], {}, None
    candidates = [0.0, *MU_GRID.tolist(), math.inf]
    for mu in candidates:
        starts = _default_starts(theta, log_H, flows, mu, phi_hi)
        if previous is not None:
            starts.append(previous)
        sol = _fit_at_mu(theta, log_H, flows, mu, phi_hi, starts)
        fits[mu] = sol
        previous = tuple(sol.x)
        profile.append({"mu": mu, "nll": float(sol.fun)})
    nll = np.array([p["nll"] for p in profile])
    k = int(np.argmin(nll))
    best_mu = candidates[k]
    if 0 < k < len(candidates) - 1 and not math.isinf(best_mu) and best_mu != 0.0:
        lo_mu, hi_mu = candidates[k - 1], candidates[k + 1]
        lo_l = math.log(lo_mu) if lo_mu > 0 else math.log(MU_GRID[0]) - 1.0
        hi_l = math.log(hi_mu) if math.isfinite(hi_mu) else math.log(MU_GRID[-1]) + 1.0

        def g(lm):
            return _fit_at_mu(theta, log_H, flows, math.exp(lm), phi_hi,
                              [tuple(fits[best_mu].x)]).fun

        ref = minimize_scalar(g, bounds=(lo_l, hi_l), method="bounded",
                              options={"xatol": 1e-6})
        if ref.fun < nll[k]:
            best_mu = float(math.exp(ref.x))
            fits[best_mu] = _fit_at_mu(theta, log_H, flows, best_mu, phi_hi,
                                       [tuple(fits[candidates[k]].x)])
            profile.append({"mu": best_mu, "nll": float(fits[best_mu].fun)})
    best = fits[best_mu]
    nll_min = float(best.fun)
    ordered = sorted(profile, key=lambda p: p["mu"])
    mus = [p["mu"] for p in ordered]
    excess = 2.0 * (np.array([p["nll"] for p in ordered]) - nll_min)
    interval = (_crossing(mus, excess, "lo"), _crossing(mus, excess, "hi"))
    phi, ln_ell, ln_s = best.x
    interior = mu_label(best_mu) is None

    def f_full(x):
        mu = math.exp(x[3]) if interior else best_mu
        return _nll(theta, log_H, flows, x[0], math.exp(x[1]), mu, math.exp(x[2]))

    x_full = np.array([phi, ln_ell, ln_s] + ([math.log(best_mu)] if interior else []))
    with np.errstate(all="ignore"):
        hess = _hessian(f_full, x_full)
        try:
            cov_full = np.linalg.inv(hess)
            if np.any(np.diag(cov_full) <= 0):
                raise np.linalg.LinAlgError
        except np.linalg.LinAlgError:
            cov_full = np.full_like(hess, np.nan)
    sd = np.sqrt(np.abs(np.diag(cov_full)))
    stderr = {"phi_deg": float(sd[0]), "ell": float(math.exp(ln_ell) * sd[1]),
              "scatter": float(math.exp(ln_s) * sd[2])}
    keep = [0, 1] + ([3] if interior else [])
    if interior:
        stderr["mu"] = float(best_mu * sd[3])
    cov = cov_full[np.ix_(keep, keep)]
    ell, s = math.exp(ln_ell), math.exp(ln_s)
    predicted = log_H > log_hstop(theta, phi, ell, best_mu)
    separable = ln_s <= math.log(SCATTER_BOUNDS[0]) + 1e-6
    success = all(sol.success for sol in fits.values())
    message = ("converged" if success else
               "; ".join(sorted({str(sol.message) for sol in fits.values() if not sol.success})))
    return OutcomesFit(float(phi), ell, best_mu, s, stderr, cov,
                       ("phi", "ell") + (("mu",) if interior else ()), interval, ordered,
                       nll_min, predicted, predicted == flows, bool(separable), success,
                       message, theta)
