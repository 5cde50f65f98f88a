"""The fit of the STZ threshold H_stop(θ) in (Φ, ℓ, μ): :func:`fit_identifiable` (a table),
:func:`fit_outcomes`, :func:`fit_velocity_scale`, :func:`compare_models` (docs/fit.md)."""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, field
from functools import partial

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq, least_squares, minimize, minimize_scalar
from scipy.special import chdtri, fdtri, gammaincc, log_ndtr, ndtr, ndtri, stdtrit

from stzgran import model
from stzgran.parameters import USABLE_RANGE, STZParameters, check_number, check_positive
from stzgran.regression import proportional_fit
from stzgran.solvers.mesh import trapezoid_weights
from stzgran.solvers.steady import controlled_profile
from stzgran.status import InputError, Outcome, SolverError, Status

#: Confidence level of every interval and band of the fits.
LEVEL = 0.95
#: Significance of the misfit test (runs test, χ², the rational law's RSS ratio).
MISFIT_P = 0.01
CHI2_1_95 = float(chdtri(1, 1.0 - LEVEL))
Z_975 = float(ndtri(0.5 + 0.5 * LEVEL))
#: Names --fix, --start and --bounds accept: Φ in degrees, ℓ, μ (0 and inf allowed).
NAMES = ("phi", "ell", "mu")
#: Coordinates of the fit, in Jacobian column order: Φ (radians), ln ℓ, m.
COORDINATES = ("phi", "ln_ell", "m")
#: least_squares tolerances and evaluation budget.
TOL = 1e-12
MAX_NFEV = 500
LIMIT_NAMES = {"mu->0": "μ → 0", "mu->inf": "μ → ∞"}
LIMIT_LAWS = {"mu->0": "A = (tan θ/tan Φ)²", "mu->inf": "A = tan θ/tan Φ"}
PROFILE_POINTS = 21
#: Outward steps of a profile-likelihood interval end before it is called unbounded.
PROFILE_STEPS = 30
INTERVAL_M_TOL = 1e-5
#: Usable range of ℓ (data units) for --fix, --start and finite bounds.
ELL_RANGE = (1e-30, 1e30)
BAND_METHOD = ("delta method on ln H_stop: ln H ± t(0.975, n−p) √(g C gᵀ), C the covariance of "
               "the free coordinates (no m at a μ limit); known σ: t → normal 1.96, C = (JᵀWJ)⁻¹")


def _status_of(sol) -> Status:
    return (Status.CONVERGED if sol.status > 0 else
            Status.MAX_EVALUATIONS if sol.status == 0 else Status.NOT_CONVERGED)


def _lsq(fun, jac, x0, lo, hi):  # least_squares ('trf') from x0 moved inside [lo, hi]
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    pad = 1e-9 * np.maximum(span, 1e-300)
    x0 = np.minimum(np.maximum(np.asarray(x0, dtype=float), lo + pad), hi - pad)

    def finite(x):
        r = fun(x)
        # A step past a yield angle gives inf residuals, which 'trf' rejects.
        return r if np.all(np.isfinite(r)) else np.full(r.shape, np.inf)

    return least_squares(finite, x0, jac=jac, bounds=(lo, hi), method="trf",
                         x_scale="jac", ftol=TOL, xtol=TOL, gtol=TOL, max_nfev=MAX_NFEV)


def _inverse_gram(j):  # (JᵀJ)⁻¹ by SVD; NaN where J is rank-deficient
    if j.shape[1] == 0:
        return np.zeros((0, 0))
    _, s, vt = np.linalg.svd(j, full_matrices=False)
    if s[-1] <= s[0] * 1e-14:
        return np.full((j.shape[1],) * 2, math.nan)
    return (vt.T / s ** 2) @ vt


def _correlation(cov):
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.sqrt(np.diag(cov))
        return cov / np.outer(d, d)


def fmt(x, digits=4) -> str:
    """``x`` to ``digits`` significant digits, ±∞ spelt out."""
    return "∞" if x == math.inf else "-∞" if x == -math.inf else f"{x:.{digits}g}"


def _km1(x):  # 2x/sinh(2x) − 1 for x ≥ 0, without cancellation
    x = np.asarray(x, dtype=float)
    small = x < 0.05
    x2 = np.where(small, x, 0.0) ** 2
    xl = np.where(small, 1.0, x)
    with np.errstate(over="ignore", invalid="ignore"):
        # 2x/sinh(2x) = 4x e^{−2x}/(1 − e^{−4x}): no overflow for large x.
        direct = 4.0 * xl * np.exp(-2.0 * xl) / -np.expm1(-4.0 * xl) - 1.0
    series = x2 * (-2.0 / 3.0 + x2 * (14.0 / 45.0 - x2 * 62.0 / 945.0))
    return np.where(small, series, np.where(np.isinf(xl), -1.0, direct))


def mu_to_m(mu, tan_ref):
    """m = μτ/(1 + μτ); μ = inf gives 1."""
    return 1.0 if math.isinf(mu) else float(mu) * tan_ref / (1.0 + float(mu) * tan_ref)


def m_to_mu(m, tan_ref):
    """μ = m/((1 − m) τ); m = 1 gives inf."""
    return math.inf if m >= 1.0 else float(m) / ((1.0 - float(m)) * tan_ref)


def log_hstop_model(theta_rad, coulomb_angle_rad, ell, mu, *, jacobian=False, tan_ref=1.0):
    """ln H_stop(θ; Φ, ℓ, μ) of the STZ closed form, optionally with its Jacobian.

    Parameters
    ----------
    theta_rad : array_like, shape (n,) — inclinations (radians)
    coulomb_angle_rad, ell, mu : float — Φ (radians), ℓ > 0, μ ≥ 0 (0, ``inf``: limits)
    jacobian : bool — also return ∂ ln H/∂(Φ, ln ℓ, m), shape (n, 3)
    tan_ref : float — τ of the coordinate m = μτ/(1 + μτ)

    Returns
    -------
    ndarray, shape (n,) — ln H_stop, ``inf`` where θ ≤ Φ (Jacobian row NaN there)
    """
    theta = np.atleast_1d(np.asarray(theta_rad, dtype=float))
    t = np.tan(theta)
    tp = math.tan(coulomb_angle_rad)
    mu = float(mu)
    ln_r = np.log(t / tp)
    if mu == 0.0:
        ln_gain = 2.0 * ln_r
    elif math.isinf(mu):
        ln_gain = ln_r
    else:
        ln_gain = ln_r + np.log(np.tanh(mu * t)) - math.log(math.tanh(mu * tp))
    excess = np.expm1(ln_gain)  # A − 1, accurate close to Φ
    flows = excess > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.sqrt(np.where(flows, excess, np.nan))
        log_h = math.log(2.0) + math.log(ell) + np.log(np.arctan(1.0 / q)) - np.log(q)
    log_h = np.where(flows, log_h, np.inf)
    if not jacobian:
        return log_h
    with np.errstate(divide="ignore", invalid="ignore"):
        dlnh_dq = -1.0 / ((1.0 + q * q) * np.arctan(1.0 / q)) - 1.0 / q
        dlnh_dlna = dlnh_dq * (1.0 + q * q) / (2.0 * q)
    u = mu * tp
    k_u = 1.0 + float(_km1(u))
    dlna_dphi = -2.0 / math.sin(2.0 * coulomb_angle_rad) * (1.0 + k_u)
    if mu == 0.0 or math.isinf(mu):
        dlna_dm = np.zeros_like(t)
    else:
        # (1 + μτ)²/(τμ) written so that it cannot overflow for huge μ.
        factor = (1.0 / mu + tan_ref) * (1.0 + mu * tan_ref) / tan_ref
        with np.errstate(over="ignore", invalid="ignore"):
            dlna_dm = (_km1(mu * t) - _km1(u)) * factor
        # 0·inf at huge μ, where A no longer depends on m.
        dlna_dm = np.where(np.isnan(dlna_dm), 0.0, dlna_dm)
    jac = np.column_stack([dlnh_dlna * dlna_dphi, np.ones_like(t), dlnh_dlna * dlna_dm])
    jac[~flows] = np.nan
    return log_h, jac


#: Profile of a cost over m: its best point, interval, scan (or None) and limit (or None).
MuProfile = namedtuple("MuProfile", "m_best interval_m grid_m grid_cost limit")


class _Profile:
    # Profile likelihood of m for both fits: solve(m, warm) → (cost, result, warm) at m,
    # joint(m, result) → (m, cost, warm) with m free; cost inf: no fit.

    def __init__(self, solve, joint, warm=None):
        self.solve, self.joint, self.warm, self.cache = solve, joint, warm, {}

    def at(self, m):
        m = float(m)
        if m not in self.cache:
            cost, result, warm = self.solve(m, self.warm)
            self.warm = self.warm if warm is None else warm
            self.cache[m] = (cost, result)
        return self.cache[m]

    def cost(self, m):
        return self.at(m)[0]

    def run(self, mu_fixed, tau, delta, m_bounds=(0.0, 1.0), tie=0.0) -> MuProfile:
        # μ held, or m profiled: interval {cost ≤ min + delta (or delta(min))}; a limit
        # within tie of the optimum wins.
        if mu_fixed is not None:
            m = mu_to_m(mu_fixed, tau)
            limit = "mu->0" if mu_fixed == 0 else "mu->inf" if math.isinf(mu_fixed) else None
            return MuProfile(m, (m, m), None, None, limit)
        lo, hi = m_bounds
        grid = np.linspace(lo, hi, PROFILE_POINTS)
        costs = np.array([self.cost(m) for m in grid])
        k = int(np.argmin(costs))
        m_best, c_best = float(grid[k]), float(costs[k])
        a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        sol = minimize_scalar(self.cost, bounds=(a, b), method="bounded",
                              options={"xatol": INTERVAL_M_TOL})
        if sol.fun < c_best:
            m_best, c_best = float(sol.x), float(sol.fun)
        result = self.at(m_best)[1]
        if result is not None:  # the joint fit with m free, from the scan's best
            m_r, c_r, warm = self.joint(m_best, result)
            self.warm = self.warm if warm is None else warm
            if c_r <= c_best:
                m_best, c_best = float(m_r), float(c_r)
        limit = None
        ends = [(float(self.cost(e)), e) for e in (lo, hi) if e in (0.0, 1.0)]
        if ends:
            c_end, m_end = min(ends)
            if c_end <= c_best + tie:
                m_best, c_best = m_end, min(c_best, c_end)
        if m_best <= 1e-6 and lo == 0.0:
            limit, m_best = "mu->0", 0.0
        elif m_best >= 1.0 - 1e-6 and hi == 1.0:
            limit, m_best = "mu->inf", 1.0
        # The profile's own value at the optimum, so that the ends bracket a sign change.
        c_best = min(c_best, float(self.cost(m_best)))
        if callable(delta):
            delta = delta(c_best)
        level = c_best + max(delta, tie)

        def end(direction):
            inside = m_best
            for m in (grid[grid > m_best] if direction > 0 else grid[grid < m_best][::-1]):
                if self.cost(float(m)) > level:
                    return _crossing(lambda x: self.cost(x) - level, inside, float(m),
                                     INTERVAL_M_TOL)
                inside = float(m)
            return hi if direction > 0 else lo

        # An interval that collapses to a point must still hold its optimum.
        interval = ((min(end(-1), m_best), max(end(+1), m_best)) if math.isfinite(delta)
                    else (lo, hi))
        return MuProfile(m_best, interval, grid, costs, limit)


def _crossing(f, inside, outside, xtol):  # root of f (≤ 0 inside, > 0 or inf outside)
    if f(inside) > 0:  # the warm start found no better inside: the end is here
        return inside
    f_out = f(outside)
    while not math.isfinite(f_out) and abs(outside - inside) > xtol:
        mid = 0.5 * (inside + outside)
        f_mid = f(mid)
        inside, outside, f_out = (mid, outside, f_out) if f_mid <= 0 else (inside, mid, f_mid)
    if not math.isfinite(f_out):
        return 0.5 * (inside + outside)
    return float(brentq(f, inside, outside, xtol=xtol))


def _profile_ends(cost_at, best, step, bounds, level, warm):
    # Ends of {x : cost_at(x, warm)[0] ≤ level} about best: steps of step·k²/2, then Brent;
    # a bound the profile stays below up to is the end. cost_at → (cost, warm start).
    ends = []
    for direction, bound in ((-1.0, bounds[0]), (1.0, bounds[1])):
        inside, w_in, end = best, warm, bound
        for k in range(1, PROFILE_STEPS + 1):
            x = best + direction * step * k * k / 2.0
            x = bound if direction * (x - bound) >= 0 else x
            c, w = cost_at(x, w_in)
            if c > level:
                end = _crossing(lambda t, w0=w_in: cost_at(t, w0)[0] - level, inside, x,
                                1e-3 * step)
                break
            inside, w_in = x, w
            if x == bound:
                break
        ends.append(end)
    return tuple(ends)


def _wald_intervals(fit, level):  # (ends, methods): (Φ, ln ℓ) ± z·SE, μ's profile interval
    z = float(ndtri(0.5 + 0.5 * level))
    mid = {"phi": fit.coulomb_angle_rad, "ln_ell": math.log(fit.ell)}
    ends = {c: (mid[c] - z * se, mid[c] + z * se) for c, se in zip(mid, fit.stderr)}
    ends["m"] = tuple(mu_to_m(v, fit.tan_ref) for v in fit.mu_interval)
    return ends, {"phi": "wald", "ln_ell": "wald in ln ell", "m": "profile likelihood"}


@dataclass(frozen=True)
class _ThresholdFit(Outcome):
    """H_stop(θ) fitted in (Φ, ℓ, μ), μ 0 or inf at a ``limit`` ("mu->0", "mu->inf");
    ``covariance`` over ``cov_coordinates`` (Φ rad, ln ℓ[, m]), ``stderr`` of (Φ rad, ln ℓ),
    ``mu_interval`` μ's profile interval, ``at_bound`` ``phi``/``ell`` → "lower"/"upper"."""

    coulomb_angle_rad: float
    ell: float
    mu: float
    tan_ref: float
    covariance: np.ndarray
    cov_coordinates: tuple
    status: Status
    message: str
    stderr: tuple
    mu_interval: tuple
    limit: str | None
    fixed: dict
    at_bound: dict
    interval_finder: object = field(default=None, repr=False, compare=False, kw_only=True)
    intervals: dict = field(default_factory=dict, repr=False, compare=False, kw_only=True)

    @property
    def report(self):
        """The fit itself, read as ``fit.report.<name>`` (Φ, ℓ and μ with their errors)."""
        return self

    @property
    def coulomb_angle_deg(self) -> float:
        return math.degrees(self.coulomb_angle_rad)

    @property
    def coulomb_angle_stderr_deg(self) -> float:
        return math.degrees(self.stderr[0])

    @property
    def ell_stderr(self) -> float:
        return self.ell * float(self.stderr[1])

    @property
    def mu_value(self) -> float:
        return self.mu

    @property
    def gamma(self) -> float:
        """γ = 1/(tanΦ tanh(μ tanΦ)) (inf for μ = 0, 1/tanΦ for μ = inf)."""
        t = math.tan(self.coulomb_angle_rad)
        return math.inf if self.mu == 0 else 1.0 / (t * math.tanh(self.mu * t))

    def statement(self) -> str:  # one line on μ: the limit by name, or value and interval
        lo, hi = self.mu_interval
        pct = f"{100 * LEVEL:.0f} %"
        if self.fixed and "mu" in self.fixed:
            return f"μ held fixed at {fmt(self.mu_value)}"
        if self.limit is not None:
            side = (f"μ ≤ {fmt(hi)}" if self.limit == "mu->0" else f"μ ≥ {fmt(lo)}")
            if lo == 0.0 and math.isinf(hi):
                side = "any μ fits as well"
            return (f"the data prefer the {LIMIT_NAMES[self.limit]} limit, "
                    f"{LIMIT_LAWS[self.limit]} ({pct} profile interval: {side})")
        return f"μ = {self.mu:.4g}, {pct} profile interval [{fmt(lo)}, {fmt(hi)}]"

    def log_h(self, theta_deg, jacobian=False):
        """ln H_stop of the fit at ``theta_deg`` (degrees), shape (m,); inf at θ ≤ Φ."""
        return log_hstop_model(np.radians(theta_deg), self.coulomb_angle_rad, self.ell,
                               self.mu, jacobian=jacobian, tan_ref=self.tan_ref)

    def parameter_intervals(self, level=LEVEL) -> dict:
        """Φ (degrees), ℓ, μ: name → {"value", "interval": [lo, hi], "level",
        "interval_method", "stderr"}; a fixed parameter's interval is its value."""
        if level not in self.intervals:
            self.intervals[level] = self.interval_finder(self, level)
        ends, method = self.intervals[level]
        values = {"phi": self.coulomb_angle_rad, "ln_ell": math.log(self.ell),
                  "m": mu_to_m(self.mu, self.tan_ref)}
        out = {}
        for name, c, key, se, back in (
                ("coulomb_angle_deg", "phi", "phi", self.coulomb_angle_stderr_deg, math.degrees),
                ("ell", "ln_ell", "ell", self.ell_stderr, math.exp),
                ("mu", "m", "mu", None, lambda m: m_to_mu(m, self.tan_ref))):
            lo, hi = (values[c],) * 2 if key in self.fixed else ends[c]
            out[name] = {"value": back(values[c]), "interval": [back(lo), back(hi)],
                         "level": level, "stderr": se,
                         "interval_method": "fixed" if key in self.fixed else method[c]}
        return out

    def identifiable(self) -> dict:
        """fit.json's ``identifiable``: :meth:`parameter_intervals` (μ's with its ``limit``),
        γ, γμ = 1/tan²Φ at μ → 0, the statement on μ, what was fixed or at a bound."""
        out = self.parameter_intervals()
        out["mu"]["limit"] = self.limit
        return {**out, "gamma": self.gamma if math.isfinite(self.gamma) else None,
                "gamma_mu": (1.0 / math.tan(self.coulomb_angle_rad) ** 2
                             if self.limit == "mu->0" else None),
                "statement": self.statement(), "fixed": dict(self.fixed),
                "at_bound": dict(self.at_bound)}

    def stz_parameters(self, base=None):
        """STZParameters (``base``'s E0, α, ε0) reproducing the fitted A(θ) and ℓ to rounding;
        a μ limit becomes the finite μ nearest it within parameters.USABLE_RANGE."""
        tp, mu = math.tan(self.coulomb_angle_rad), self.mu
        if mu == 0.0:
            # tanh(μt)/tanh(μ tanΦ) = (t/tanΦ)(1 − O(μ²t²)): the smallest μ with γ ≤ 1e8.
            mu = max(USABLE_RANGE[0], 1.0001 / (USABLE_RANGE[1] * tp * tp))
        elif math.isinf(mu):
            mu = 20.0 / tp  # tanh(20) rounds to 1; μ tan θ ≤ 200 up to tan θ = 10 tan Φ
        gamma = 1.0 / (tp * math.tanh(mu * tp))
        return (base or STZParameters()).with_(gamma=gamma, mu=mu, ell=self.ell)

    def band(self, theta_deg, level=LEVEL):
        """Pointwise ``level`` band (lo, hi) of H_stop at ``theta_deg``, shape (m,) each: the
        delta method, ln H ± k √(g C gᵀ), k the :meth:`quantile` of (1 + level)/2."""
        log_h, jac = self.log_h(theta_deg, jacobian=True)
        g = jac[:, [COORDINATES.index(c) for c in self.cov_coordinates]]
        k = self.quantile(0.5 + 0.5 * level)
        with np.errstate(over="ignore", invalid="ignore"):
            half = k * np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", g, self.covariance, g), 0.0))
            return np.exp(log_h - half), np.exp(log_h + half)

    def quantile(self, q) -> float:  # normal with a known scale (σ, or probit), else t
        if getattr(self, "weighted", True):
            return float(ndtri(q))
        return float(stdtrit(self.dof, q)) if self.dof > 0 else math.nan


@dataclass(frozen=True)
class IdentifiableFit(_ThresholdFit):
    """An STZ fit of an H_stop table: ``residuals`` ln(H_model/H_data), ``weights`` 1/σ_ln
    (ones without σ), ``cost`` RSS or χ²; m is dropped from the covariance at a limit."""

    theta_rad: np.ndarray
    residuals: np.ndarray
    weights: np.ndarray
    cost: float
    dof: int
    weighted: bool
    coordinates: tuple
    condition_number: float
    nfev: int
    profile: MuProfile
    bounds: dict

    @property
    def n_points(self) -> int:
        return int(self.residuals.size)

    @property
    def correlation(self) -> np.ndarray:
        return _correlation(self.covariance)

    @property
    def rms(self) -> float:
        return float(np.sqrt(np.mean(self.residuals ** 2)))

    @property
    def chi2_pvalue(self) -> float:  # P(χ²_dof ≥ χ²) with known σ; nan otherwise
        known = self.weighted and self.dof > 0
        return float(gammaincc(0.5 * self.dof, 0.5 * self.cost)) if known else math.nan

    @property
    def warnings(self) -> tuple:
        """The misfit warning, one line, when the residuals are systematic: too few runs of
        their signs along θ (Wald–Wolfowitz), χ² too large for σ, or the rational law, with
        as many parameters, leaving an RSS F(dof, dof; 1 − MISFIT_P) times smaller."""
        theta = np.degrees(self.theta_rad)
        order = np.argsort(theta)
        data = np.exp(self.log_h(theta) - self.residuals)
        r = self.residuals[order]
        if self.dof <= 0 or self.rms <= ROUNDING_FACTOR * rounding_level(data):
            return ()
        pos = r >= 0
        n1, n2, n = int(pos.sum()), int((~pos).sum()), r.size
        runs = 1 + int(np.sum(pos[1:] != pos[:-1]))
        mean, var = 2.0 * n1 * n2 / n + 1.0, 2.0 * n1 * n2 * (2.0 * n1 * n2 - n) / (n * n * (n - 1))
        p_runs = float(ndtr((runs + 0.5 - mean) / math.sqrt(var))) if var > 0 else 1.0
        law = fit_law("empirical_law", theta, data, self.weights if self.weighted else None)
        ratio = self.cost / max(float(np.sum((law.residuals * self.weights) ** 2)), 1e-300)
        f_crit = float(fdtri(self.dof, law.dof, 1.0 - MISFIT_P)) if law.dof > 0 else math.inf
        why = [text for text, bad in (
            (f"{runs} runs of residual signs in {n} points (runs test p = {p_runs:.2g})",
             p_runs < MISFIT_P),
            (f"χ²/dof = {self.cost / self.dof:.3g} (p = {self.chi2_pvalue:.2g})",
             self.weighted and self.chi2_pvalue < MISFIT_P),
            (f"the rational law leaves an RSS {ratio:.3g}× smaller", ratio > f_crit)) if bad]
        if not why:
            return ()
        theta2 = law.parameters["theta2_deg"]
        cannot = (f"; the data fall towards H_stop = 0 at a finite angle (the rational law's "
                  f"θ2 = {theta2['value']:.4g}°), which the STZ threshold cannot do: it has no "
                  "finite θ2 (H_stop > 0 up to 90°)" if theta2["at_bound"] is None and r[-1] > 0
                  else "")
        return ("misfit: the residuals ln(H_model/H_data) are systematic, not noise: "
                + "; ".join(why) + cannot,)

    def to_dict(self) -> dict:  # fit.json's stz_fit
        known = self.weighted and self.dof > 0
        return {
            "coordinates": list(self.coordinates), "tan_ref": self.tan_ref,
            "correlation": {"names": list(self.cov_coordinates), "matrix": self.correlation},
            "condition_number": self.condition_number,
            "covariance": {"names": list(self.cov_coordinates), "matrix": self.covariance},
            "dof": self.dof, "cost": self.cost,  # RMS, n, weighted: model_comparison, data
            "chi2_per_dof": self.cost / self.dof if known else None,
            "chi2_pvalue": self.chi2_pvalue if self.weighted else None,
            "residual_std": (math.sqrt(self.cost / self.dof) if self.dof > 0 and not
                             self.weighted else None),
            "status": self.status, "success": self.ok, "message": self.message,
            "nfev": self.nfev, "bounds": {k: list(v) for k, v in self.bounds.items()},
            "band_method": BAND_METHOD,
            "profile": (None if self.profile.grid_m is None else
                        {"m": self.profile.grid_m, "cost": self.profile.grid_cost}),
        }


def check_values(mapping, what, allow_limits=False):
    """Refuse unknown names and values outside their domain (``--fix``, ``--start``)."""
    for name, value in mapping.items():
        if name not in NAMES:
            extra = (" (γ is not a coordinate of this fit: fix phi, the Coulomb angle in "
                     "degrees, instead; γ = 1/(tanΦ tanh(μ tanΦ)))" if name == "gamma"
                     else " (E0, alpha and eps0 do not enter H_stop)"
                     if name in ("E0", "alpha", "eps0") else "")
            raise InputError(f"{what}: unknown or unfittable parameter {name!r}; choose "
                             f"among {', '.join(NAMES)}{extra}")
        if not (allow_limits and name == "mu"):
            check_positive(f"{what} {name}", value)
        elif not value >= 0:
            raise InputError(f"{what} {name}={value:g}: must be ≥ 0 (0 and inf are the μ limits)")
        if name == "ell" and not ELL_RANGE[0] <= value <= ELL_RANGE[1]:
            raise InputError(f"{what} ell={value:g} is outside the usable range "
                             f"[{ELL_RANGE[0]:g}, {ELL_RANGE[1]:g}] (data units)")


def _check_bounds(bounds, theta_min):
    # The default bounds, narrowed by bounds; tan Φ must stay positive: Φ ≥ 1e-3°.
    out = {"phi": (1e-3, theta_min), "ell": (0.0, math.inf), "mu": (0.0, math.inf)}
    for name, (a, b) in bounds.items():
        if name not in NAMES:
            check_values({name: 1.0}, "--bounds")
        a, b = float(a), float(b)
        if not (0 <= a < b) or math.isnan(b) or math.isinf(a):
            raise InputError(f"--bounds {name}={a:g}:{b:g}: need 0 ≤ LO < HI with LO finite")
        if name == "ell" and (a > ELL_RANGE[1] or (math.isfinite(b) and b < ELL_RANGE[0])):
            raise InputError(f"--bounds ell={a:g}:{b:g} lies outside the usable range "
                             f"[{ELL_RANGE[0]:g}, {ELL_RANGE[1]:g}] (data units)")
        if name == "phi":
            if a >= theta_min:
                raise InputError(f"--bounds phi={a:g}:{b:g} lies at or above the smallest "
                                 f"data angle {theta_min:g}°; Φ must be below it")
            a, b = max(a, 1e-3), min(b, theta_min)
        out[name] = (a, b)
    return out


class _TableProblem:  # residuals of ln H in any subset of (Φ, ln ℓ, m), with the bounds

    def __init__(self, theta, log_data, w, tau, bnd):
        self.theta, self.log_data, self.w, self.tau = theta, log_data, w, tau
        with np.errstate(divide="ignore"):
            self.lo, self.hi = ({"phi": math.radians(bnd["phi"][k]),
                                 "ln_ell": np.log(bnd["ell"][k]),
                                 "m": mu_to_m(bnd["mu"][k], tau)} for k in (0, 1))
        self.nfev = 0

    def log_h(self, v, rows=slice(None), jacobian=False):
        return log_hstop_model(self.theta[rows], v["phi"], math.exp(v["ln_ell"]),
                               m_to_mu(v["m"], self.tau), jacobian=jacobian, tan_ref=self.tau)

    def residuals(self, v, keep=slice(None)):
        return self.w[keep] * (self.log_h(v, keep) - self.log_data[keep])

    def solve(self, coords, base, keep=slice(None)):  # → (values, cost, status, message)
        if not coords:
            return base, float(np.sum(self.residuals(base, keep) ** 2)), Status.CONVERGED, \
                "nothing free"
        idx = [COORDINATES.index(c) for c in coords]

        def unpack(x):
            return dict(base, **dict(zip(coords, x)))

        def jac(x):
            return self.w[keep][:, None] * self.log_h(unpack(x), keep, jacobian=True)[1][:, idx]

        try:
            sol = _lsq(lambda x: self.residuals(unpack(x), keep), jac,
                       [base[c] for c in coords], [self.lo[c] for c in coords],
                       [self.hi[c] for c in coords])
        except ValueError:  # the start, moved inside the bounds, jams an angle (Φ ≈ θ_min)
            return base, math.inf, Status.NOT_CONVERGED, "no finite start"
        self.nfev += int(sol.nfev)
        return unpack(sol.x), float(2.0 * sol.cost), _status_of(sol), str(sol.message)


def fit_identifiable(theta_deg, hstop, sigma=None, fixed=None, start=None,
                     bounds=None) -> IdentifiableFit:
    """Fit (Φ, ℓ, μ) of the STZ closed form to an H_stop table (method: docs/fit.md).

    Parameters
    ----------
    theta_deg, hstop : array_like, shape (n,) — angles (degrees), H_stop (> 0, unit of ℓ)
    sigma : array_like, shape (n,), optional — absolute uncertainties of H_stop: χ² fit
    fixed : dict, optional — ``phi`` (degrees), ``ell``, ``mu`` (0, inf: limits) held fixed
    start : dict, optional — first start of ``phi``, ``ell``, ``mu`` (the μ scan still runs)
    bounds : dict, optional — name → (lo, hi); ``phi`` in degrees, within (0, θ_min)
    """
    theta_deg = np.asarray(theta_deg, dtype=float)
    log_data = np.log(np.asarray(hstop, dtype=float))
    fixed = {k: float(v) for k, v in (fixed or {}).items()}
    start = {k: float(v) for k, v in (start or {}).items()}
    check_values(fixed, "--fix", allow_limits=True)
    check_values(start, "--start")
    for flag, other in (("--start", start), ("--bounds", bounds or {})):
        both = sorted(set(fixed) & set(other))
        if both:
            raise InputError(f"--fix {both[0]} with {flag} {both[0]}: a fixed parameter is not "
                             "fitted; drop one")
    free = [n for n in NAMES if n not in fixed]
    if not free:
        raise InputError("phi, ell and mu are all fixed: nothing to fit")
    distinct = np.unique(theta_deg).size
    weighted = sigma is not None
    # Without σ the scatter is estimated too: one angle more than the free parameters.
    needed = len(free) + (0 if weighted else 1)
    if distinct < needed:
        raise InputError(f"{theta_deg.size} data points for {len(free)} free parameters, at "
                         f"{distinct} distinct angle(s): at least {needed} distinct angles "
                         "are needed" + ("" if weighted else " to estimate the errors too")
                         + " (or fix some parameters)")
    theta = np.radians(theta_deg)
    theta_min = float(theta_deg.min())
    tau = math.tan(math.radians(theta_min))
    w = np.exp(log_data) / np.asarray(sigma, dtype=float) if weighted else np.ones_like(theta)
    bnd = _check_bounds(bounds or {}, theta_min)
    for name, v in list(fixed.items()) + list(start.items()):
        if name == "phi" and v >= theta_min:
            raise InputError(f"phi = {v:g}° is at or above the smallest data angle "
                             f"{theta_min:g}°, where the model would jam at every height; "
                             "choose phi below it")
        if name in start and not bnd[name][0] <= v <= bnd[name][1]:
            raise InputError(f"--start {name}={v:g} is outside its bounds "
                             f"[{bnd[name][0]:g}, {bnd[name][1]:g}]")
    prob = _TableProblem(theta, log_data, w, tau, bnd)
    m_bounds = (prob.lo["m"], prob.hi["m"])
    if "mu" not in fixed and not m_bounds[0] < m_bounds[1]:
        raise InputError(f"--bounds mu={bnd['mu'][0]:g}:{bnd['mu'][1]:g} is empty in double "
                         "precision (μ tan θ beyond ~1e16 is the μ → ∞ limit); use "
                         "--fix mu=inf for that limit")
    inner = [c for c, n in (("phi", "phi"), ("ln_ell", "ell")) if n not in fixed]
    base = {"phi": math.radians(fixed.get("phi", start.get("phi", theta_min - 1.0))),
            "ln_ell": math.log(fixed.get("ell", start.get("ell", 1.0))),
            "m": mu_to_m(fixed.get("mu", start.get("mu", 1.0)), tau)}
    base["phi"] = min(max(base["phi"], prob.lo["phi"]), prob.hi["phi"])
    scan = set(np.linspace(*m_bounds, PROFILE_POINTS).tolist())

    phis = [p for p in (math.radians(theta_min - off)
                        for off in (0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0))
            if prob.lo["phi"] < p < prob.hi["phi"]]

    def best_start(candidates):
        scored = []
        for c in candidates:
            r = prob.residuals(c)
            if not np.all(np.isfinite(r)):
                continue
            if "ln_ell" in inner:
                # ln H = ln ℓ + f: the optimal shift of ln ℓ is −Σw r/Σw², closed form.
                shift = -float(np.sum(w * r) / np.sum(w * w))
                new = min(max(c["ln_ell"] + shift, prob.lo["ln_ell"]), prob.hi["ln_ell"])
                r = r + w * (new - c["ln_ell"])
                c = dict(c, ln_ell=new)
            scored.append((float(r @ r), c))
        return min(scored, key=lambda s: s[0])[1] if scored else None

    def solve(m, warm):
        candidates = [] if warm is None else [dict(warm, m=m)]
        # The Φ screen guards the scan's points against a wrong basin.
        screened = "phi" in inner and (warm is None or m in scan)
        screen = [dict(base, phi=p, m=m) for p in phis]
        if screened:
            candidates += screen
        elif not candidates:
            candidates.append(dict(base, m=m))
        best = best_start(candidates)
        if best is None and "phi" in inner and not screened:
            best = best_start(screen)
        if best is None:
            return math.inf, None, None
        v, cost = prob.solve(inner, best)[:2]
        return cost, v, v

    def joint(m0, v0):
        m_start = m0 if start.get("mu") is None else mu_to_m(start["mu"], tau)
        v1, c1, status1, _ = prob.solve(inner + ["m"], dict(v0, m=m_start))
        return (v1["m"], c1, v1) if status1.ok else (m0, math.inf, None)

    engine = _Profile(solve, joint, dict(base) if start else None)

    dof = theta.size - len(free)
    if "mu" not in fixed and not math.isfinite(min(engine.at(m)[0]
                                                    for m in np.linspace(*m_bounds, 3))):
        raise InputError("no Coulomb angle within the bounds keeps every data angle in "
                         "the flowing region; widen --bounds for phi")

    def threshold(level, c):
        # The cost rise bounding the likelihood-ratio interval: χ²₁ with known σ, else
        # its F-test form c·F(1, dof; level)/dof.
        if weighted:
            return float(chdtri(1, 1.0 - level))
        return c * float(fdtri(1, dof, level)) / dof if dof > 0 else math.inf

    # Costs closer than Σ w² · (1e-14)² (rounding of the residuals) are a tie.
    tie = float(np.sum(w * w)) * 1e-14 ** 2
    prof = engine.run(fixed.get("mu"), tau, partial(threshold, LEVEL), m_bounds, tie)
    m, limit = prof.m_best, prof.limit
    cost, v = engine.at(m)
    if v is None:
        raise InputError("no start within the bounds keeps every data angle above the "
                         "Coulomb angle; widen --bounds for phi")
    # Polish the optimum once more, for its convergence status.
    v2, c2, status, msg = prob.solve(inner, v)
    if c2 <= cost:
        v = v2
    phi, ell = v["phi"], math.exp(v["ln_ell"])
    mu = 0.0 if limit == "mu->0" else math.inf if limit == "mu->inf" else m_to_mu(v["m"], tau)
    log_h, jac = log_hstop_model(prob.theta, phi, ell, mu, jacobian=True, tan_ref=tau)
    residuals = log_h - prob.log_data
    cost = float(np.sum((w * residuals) ** 2))
    coords = tuple(c for c, n in zip(COORDINATES, NAMES) if n in free)
    # At a μ limit ∂ln H/∂m = 0 exactly: the covariance is that of the coordinates left.
    cov_coords = tuple(c for c in coords if not (c == "m" and limit is not None))
    wj = (w[:, None] * jac)[:, [COORDINATES.index(c) for c in cov_coords]]
    scale = 1.0 if weighted else (cost / dof if dof > 0 else math.nan)
    cov = _inverse_gram(wj) * scale
    # Scaled columns: relative change for Φ and ℓ, absolute for m ∈ [0, 1].
    scaled = wj * np.array([phi if c == "phi" else 1.0 for c in cov_coords])
    sv = np.linalg.svd(scaled, compute_uv=False) if scaled.size else np.array([1.0])
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    se = dict(zip(cov_coords, np.sqrt(np.maximum(np.diag(cov), 0.0))))
    at_bound = {}
    for name, x in (("phi", math.degrees(phi)), ("ell", ell)):
        lo, hi = bnd[name]
        if name in free and lo > 0 and x <= lo * (1 + 1e-8):
            at_bound[name] = "lower"
        elif name in free and math.isfinite(hi) and x >= hi * (1 - 1e-8):
            at_bound[name] = "upper"
    best = dict(v, m=mu_to_m(mu, tau))

    def finder(fit, level):
        d = threshold(level, cost)
        ends = {"m": list(prof.interval_m if level == LEVEL else
                          engine.run(fixed.get("mu"), tau, d, m_bounds, tie).interval_m)}
        # A μ limit on the boundary: its likelihood ratio is ½χ²₀ + ½χ²₁, so the limit itself
        # is in only below that mixture's quantile; the interval stays open there otherwise.
        d_limit = threshold(2.0 * level - 1.0, cost)
        for k, e in enumerate((0.0, 1.0)):
            if "mu" not in fixed and ends["m"][k] == e and m_bounds[k] == e \
                    and engine.cost(e) > cost + max(d_limit, tie):
                ends["m"][k] = math.nextafter(e, 0.5)
        for c in ("phi", "ln_ell"):
            rest = [k for k in coords if k != c]
            starts = [0.5] if "m" in rest else []

            def cost_at(x, warm, c=c, rest=rest, starts=starts):
                if not np.all(np.isfinite(prob.residuals(dict(warm, **{c: x})))):
                    return math.inf, warm  # Φ at the smallest angle: that angle jams
                runs = [prob.solve(rest, dict(warm, **{c: x}, **({"m": m} if m else {})))
                        for m in [None] + starts]
                vv, cc = min(runs, key=lambda r: r[1])[:2]
                return cc, vv

            step = se.get(c, 0.0)
            step = step if step > 1e-12 * (1.0 + abs(best[c])) else 1e-3 * (1.0 + abs(best[c]))
            bounds = (prob.lo[c], prob.hi[c])
            if c == "ln_ell":  # ℓ's bounds may be 0 and ∞: the profile stops at ELL_RANGE
                bounds = tuple(np.clip(bounds, *np.log(ELL_RANGE)))
            ends[c] = (_profile_ends(cost_at, best[c], step, bounds, cost + max(d, tie), best)
                       if c in coords else (best[c],) * 2)
        return ends, {"phi": "profile likelihood", "ln_ell": "profile likelihood (in ln ell)",
                      "m": "profile likelihood, a mu limit by the 1/2 chi2_0 + 1/2 chi2_1 mixture"}

    return IdentifiableFit(phi, ell, mu, tau, cov, cov_coords, status, msg,
                           (se.get("phi", 0.0), se.get("ln_ell", 0.0)),
                           tuple(m_to_mu(m, tau) for m in prof.interval_m), limit, fixed,
                           at_bound, prob.theta, residuals, w, cost, dof, weighted, coords, cond,
                           prob.nfev, prof, bnd, interval_finder=finder)


def _leave_one_out(n, refit):  # refit(keep, i) for each point i, keep the others' mask
    return np.array([refit(np.arange(n) != i, i) for i in range(n)], dtype=float)


#: Upper bound on θ2 of the two-angle laws (degrees): θ2 → 90° is a degenerate limit.
THETA2_MAX_DEG = 89.0
#: How to read the comparison laws' standard errors (written next to them in fit.json).
STD_ERROR_NOTE = ("formal linearised errors sqrt(diag(s^2 (J^T J)^-1)), J = d(residuals)/dx, "
                  "x = ln p for the length scale, p for angles and friction coefficients, "
                  "s^2 = sum(r^2)/(n - p): ~68 % coverage when the model is right and the "
                  "scatter small; little meaning for a parameter at a bound")


def _two_angle_dlog(theta_deg, scale, theta1_deg, theta2_deg, exponential):
    # ∂ln H/∂(ln scale, θ1, θ2) (angles in degrees) of the rational or exponential law.
    t = np.tan(np.radians(theta_deg))
    th1, th2 = math.radians(theta1_deg), math.radians(theta2_deg)
    t1, t2 = math.tan(th1), math.tan(th2)
    c1, c2 = (math.pi / 180.0) / math.cos(th1) ** 2, (math.pi / 180.0) / math.cos(th2) ** 2
    if exponential:  # ln H = ln A_d + ln G, G = ln((t2 − t1)/(t − t1))
        g = np.log((t2 - t1) / (t - t1))
        d1, d2 = (1.0 / (t - t1) - 1.0 / (t2 - t1)) / g * c1, c2 / ((t2 - t1) * g)
    else:  # ln H = ln L + ln(t2 − t) − ln(t − t1)
        d1, d2 = c1 / (t - t1), c2 / (t2 - t)
    return np.column_stack([np.ones_like(t), d1, d2])


#: A comparison law: its ``names`` of parameters, ``hstop(θ_deg, *values)``, ``dlog``
#: ∂ln H/∂x (x = (ln p₀, p₁, …)) and its ``row`` label in the comparison table.
Law = namedtuple("Law", "key label formula source names hstop dlog row")

LAWS = {
    "ngf": Law("ngf", "NGF (Kamrin & Henann 2015)", model.NGF_FORMULA,
               model.NGF_SOURCE, ("A_d", "mu_s"), model.ngf_hstop,
               lambda th, a, mu_s: np.column_stack(
                   [np.ones(np.size(th)), 0.5 / (np.tan(np.radians(th)) - mu_s)]),
               "NGF (A·d, μs)"),
    "empirical_law": Law("empirical_law", "empirical law (Pouliquen & Forterre)",
                         model.EMPIRICAL_FORMULA, model.EMPIRICAL_SOURCE,
                         ("L", "theta1_deg", "theta2_deg"), model.empirical_hstop,
                         lambda th, *p: _two_angle_dlog(th, *p, exponential=False),
                         "Pouliquen rational (L, θ1, θ2)"),
    "exponential_law": Law("exponential_law", "exponential law (Pouliquen 1999)",
                           model.EXPONENTIAL_FORMULA, model.EXPONENTIAL_SOURCE,
                           ("A_d", "theta1_deg", "theta2_deg"), model.exponential_hstop,
                           lambda th, *p: _two_angle_dlog(th, *p, exponential=True),
                           "Pouliquen 1999 exp. (A·d, θ1, θ2)"),
}


@dataclass(frozen=True)
class LawFit(Outcome):
    """A comparison law fitted on ln H_stop: ``x`` the optimum in (ln p₀, p₁, …), ``parameters``
    name → value, std_error, bounds, at_bound (fit.json's entries)."""

    law: Law
    parameters: dict
    correlation: np.ndarray
    residuals: np.ndarray
    dof: int
    residual_std: float
    x: np.ndarray
    status: Status
    message: str
    nfev: int

    @property
    def values(self) -> dict:
        return {n: p["value"] for n, p in self.parameters.items()}

    @property
    def rms(self) -> float:
        return float(np.sqrt(np.mean(self.residuals ** 2)))

    def predict(self, theta_deg):
        """H_stop of the fitted law at ``theta_deg`` (degrees), shape as given."""
        return self.law.hstop(theta_deg, *self.values.values())

    def to_dict(self) -> dict:
        return {"model": self.law.label, "formula": self.law.formula, "source": self.law.source,
                "parameters": {n: dict(p) for n, p in self.parameters.items()},
                "std_error_note": STD_ERROR_NOTE,
                "correlation": {"names": list(self.law.names), "matrix": self.correlation},
                "dof": self.dof, "residual_std": self.residual_std, "status": self.status,
                "success": self.ok, "message": self.message, "nfev": self.nfev}


def fit_law(key, theta_deg, hstop, weights=None, x0=None) -> LawFit:
    """Fit the law ``key`` of :data:`LAWS` on ln H_stop, ``weights`` 1/σ_ln (then s = 1), from
    ``x0`` (fit coordinates, the LOO refits) or from its own starts."""
    law = LAWS[key]
    theta = np.asarray(theta_deg, dtype=float)
    log_data = np.log(np.asarray(hstop, dtype=float))
    p = len(law.names)
    if theta.size < p and x0 is None:
        raise InputError(f"{theta.size} data points for the {law.label}'s {p} parameters")
    w = np.ones_like(log_data) if weights is None else np.asarray(weights, dtype=float)
    tmin, tmax = float(theta.min()), float(theta.max())
    # Starts in the shape parameters; the scale starts at its closed-form optimum.
    if key == "ngf":
        tan_min = math.tan(math.radians(tmin))
        box = [(0.0, tan_min)]
        shapes = [(f * tan_min,) for f in (0.5, 0.9, 0.99)]
    else:
        theta2_max = THETA2_MAX_DEG if tmax < THETA2_MAX_DEG else 0.5 * (tmax + 90.0)
        box = [(0.0, tmin), (tmax, theta2_max)]
        shapes = [(max(tmin - d1, 0.5 * tmin), min(tmax + d2, 0.5 * (tmax + theta2_max)))
                  for d1 in (0.5, 3.0) for d2 in (2.0, 10.0)]
    lo, hi = np.array([-np.inf] + [b[0] for b in box]), np.array([np.inf] + [b[1] for b in box])

    def fun(x):
        with np.errstate(divide="ignore", invalid="ignore"):
            return w * (np.log(law.hstop(theta, math.exp(x[0]), *x[1:])) - log_data)

    def jac(x):
        return w[:, None] * law.dlog(theta, math.exp(x[0]), *x[1:])

    starts = [x0] if x0 is not None else [
        [-float(np.mean(np.log(law.hstop(theta, 1.0, *shape)) - log_data)), *shape]
        for shape in shapes]
    runs = [_lsq(fun, jac, x, lo, hi) for x in starts]
    best = min(runs, key=lambda s: (not s.status > 0, s.cost))
    x = best.x
    residuals = fun(x) / w
    dof = theta.size - p
    s = (1.0 if weights is not None else
         math.sqrt(2.0 * best.cost / dof) if dof > 0 else math.nan)
    cov = _inverse_gram(jac(x)) * s * s
    se = np.sqrt(np.diag(cov))
    values = [math.exp(x[0]), *map(float, x[1:])]
    tols = 1e-8 * np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    params = {}
    for k, (name, bounds) in enumerate(zip(law.names, [(0.0, math.inf)] + box)):
        std = values[0] * se[0] if k == 0 else float(se[k])
        side = ("upper" if hi[k] - x[k] <= tols[k] else "lower" if x[k] - lo[k] <= tols[k]
                else None)
        params[name] = {"value": values[k], "fixed": False, "std_error": std,
                        "relative_std_error": std / abs(values[k]), "bounds": list(bounds),
                        "at_bound": side}
    return LawFit(law, params, _correlation(cov), residuals, dof, s, x, _status_of(best),
                  str(best.message), int(sum(r.nfev for r in runs)))


def fit_empirical_law(theta_deg, hstop, weights=None) -> LawFit:
    """Fit L, θ1, θ2 of the empirical law on ln H_stop (θ1 < every angle < θ2)."""
    return fit_law("empirical_law", theta_deg, hstop, weights)


def rms_log_residual(h_model, h_data) -> float:
    """RMS of ln(H_model/H_data), the misfit every model is compared on."""
    r = np.log(np.asarray(h_model, dtype=float) / np.asarray(h_data, dtype=float))
    return float(np.sqrt(np.mean(r * r)))


#: Largest table with exact leave-one-out refits (larger: the leverage form).
LOO_EXACT_MAX = 40
ROUNDING_FACTOR = 2.0


class ComparisonEntry(namedtuple("ComparisonEntry", "name key n_params rms_log aic bic "
                                 "loo_rms_log loo_jammed loo_rms_log_finite chi2 note parameters "
                                 "loo_residuals")):
    """One model scored on the table: ``loo_jammed`` LOO residuals are infinite, the others'
    RMS is ``loo_rms_log_finite`` (NaN if none); ``chi2``, ``note``: None unweighted, unrounded."""

    def to_dict(self) -> dict:
        return {k: v for k, v in self._asdict().items() if k != "loo_residuals"}


def rounding_level(values) -> float:
    """RMS of the rounding error 0.5·10^(−k)/v of ln v, k the fewest decimals (≤ 12) of v."""
    v = np.asarray(values, dtype=float)
    k = np.full(v.shape, 12)
    for dec in range(12, -1, -1):
        k = np.where(np.abs(np.round(v, dec) - v) <= 1e-12 * np.abs(v), dec, k)
    return float(np.sqrt(np.mean((0.5 * 10.0 ** (-k) / v) ** 2)))


#: The column name that means H_stop is in bead diameters (the bundled tables').
BEAD_COLUMN = "hstop_d"


def check_bead_diameter(d, hstop_col: str) -> None:
    """``--d``: None, or a positive number (1 for a column already in bead diameters)."""
    if d is not None:
        check_positive("--d", check_number("--d", d))
    if d is not None and hstop_col == BEAD_COLUMN and d != 1.0:
        raise InputError(f"--d {d:g}: column {BEAD_COLUMN} is already in bead diameters "
                         "(d = 1); drop --d or name another unit's column with --hstop-col")


def compare_models(theta_deg, hstop, stz: IdentifiableFit, weights=None, unit=None,
                   paper_params=None):
    """Score ``stz`` (the STZ fit of ``theta_deg``, ``hstop``, shape (n,)), NGF and the two laws
    fitted, and the predictions (``paper_params``'s too) at the bead diameter ``unit`` (data
    unit); ``weights`` (n,): 1/σ_ln. → (list of ComparisonEntry, key → LawFit or None)."""
    theta = np.asarray(theta_deg, dtype=float)
    h = np.asarray(hstop, dtype=float)
    log_data = np.log(h)
    n = theta.size
    weighted = weights is not None
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    rounding = rounding_level(h)
    entries, fits = [], {}

    def entry(key, name, p, r, loo, params=None, may_note=True):
        chi2, rss = float(np.sum((w * r) ** 2)), float(np.sum(r * r))
        with np.errstate(divide="ignore"):
            base = chi2 if weighted else n * math.log(rss / n) if rss > 0 else -math.inf
        rms = float(np.sqrt(np.mean(r * r)))
        rounded = may_note and n > p and rms <= ROUNDING_FACTOR * rounding
        note = (f"fits the table to its rounding (RMS {rms:.2g} ≤ {ROUNDING_FACTOR:g} × "
                f"the rounding level {rounding:.2g}): the table was most likely sampled "
                "from this law") if rounded else None
        finite = loo[np.isfinite(loo)]
        entries.append(ComparisonEntry(
            name, key, p, rms, base + 2 * p, base + p * math.log(n),
            float(np.sqrt(np.mean(loo * loo))), int(np.sum(~np.isfinite(loo))),
            float(np.sqrt(np.mean(finite * finite))) if finite.size else math.nan,
            chi2 if weighted else None, note, params, loo))

    def law_loo(res):
        def refit(keep, i):
            fit = fit_law(res.law.key, theta[keep], h[keep],
                          None if weights is None else weights[keep], x0=res.x)
            with np.errstate(divide="ignore"):  # −inf: past the refit's θ2
                return np.log(fit.predict(theta[i:i + 1])[0])
        return _leave_one_out(n, refit)

    def loo_of(exact, r, jac):  # exact refits, or r_i/(1 − h_ii), h = WJ (JᵀW²J)⁻¹ JᵀW
        if n <= LOO_EXACT_MAX:
            return exact() - log_data
        q, _ = np.linalg.qr(w[:, None] * jac())
        with np.errstate(divide="ignore"):
            return r / (1.0 - np.sum(q * q, axis=1))

    cols = [COORDINATES.index(c) for c in stz.cov_coordinates]
    prob = _TableProblem(stz.theta_rad, log_data, stz.weights, stz.tan_ref, stz.bounds)
    base = {"phi": stz.coulomb_angle_rad, "ln_ell": math.log(stz.ell),
            "m": mu_to_m(stz.mu, stz.tan_ref)}
    loo = loo_of(lambda: _leave_one_out(n, lambda keep, i: prob.log_h(
        prob.solve(list(stz.coordinates), base, keep)[0], [i])[0]), stz.residuals,
                 lambda: stz.log_h(theta, jacobian=True)[1][:, cols])
    entry("stz", "STZ (Φ, ℓ, μ)", len(stz.coordinates), stz.residuals, loo)
    for key, law in LAWS.items():
        p = len(law.names)
        fits[key] = res = fit_law(key, theta, h, weights) if n >= p else None
        if res is None:
            continue
        loo = loo_of(lambda: law_loo(res), res.residuals,
                     lambda: law.dlog(theta, math.exp(res.x[0]), *res.x[1:]))
        entry(key, law.row, p, res.residuals, loo)
    for key, name, predict, params in predictions(unit, paper_params):
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.log(predict(theta) / h)
        entry(key, name, 0, r, r, params, may_note=False)
    # The source is named only when it is the one law that fits to rounding.
    if sum(e.note is not None for e in entries) > 1:
        entries = [e._replace(note=None) for e in entries]
    return entries, fits


def predictions(unit, paper_params):
    """The published NGF and STZ-paper predictions: (key, name, θ_deg → H_stop, params)."""
    if unit is None:
        return []
    a, mu_s = model.NGF_GLASS_BEADS["A"], model.NGF_GLASS_BEADS["mu_s"]
    out = [("ngf_published", f"NGF published (A = {a:g}, μs = {mu_s:g})",
            lambda t: model.ngf_hstop(t, a * unit, mu_s),
            {"A": a, "mu_s": mu_s, "A_d": a * unit,
             "source": model.NGF_GLASS_BEADS_SOURCE})]
    if paper_params is not None:
        p = paper_params.with_(ell=paper_params.ell * unit)
        out.append(("stz_paper", f"STZ paper ({paper_params.gamma:g}, {paper_params.mu:g}, "
                    f"{paper_params.ell:g} d)", lambda t: model.hstop_exact(t, p),
                    {"gamma": p.gamma, "mu": p.mu, "ell": p.ell}))
    return out


# Outcomes: P(flows) = Φ_N((ln H − ln H_stop(θ))/s), a probit (docs/fit.md).

#: Three parameters and a scatter need at least four outcomes.
MIN_OUTCOMES = 4
#: Bounds of the scatter s in ln H and of ℓ (unit of H).
SCATTER_BOUNDS = (1e-4, 10.0)
OUTCOMES_ELL_BOUNDS = (1e-3, 1e3)
#: Smallest Φ (degrees), the gap below θ_min and the start offsets below θ_min.
OUTCOMES_PHI_MIN_DEG, PHI_GAP_DEG = 0.5, 1e-6
START_PHI_OFFSETS_DEG = (0.3, 2.0, 6.0)
OUTCOMES_METHOD = ("probit likelihood P(flows) = Phi_N((ln H - ln H_stop(theta))/s), "
                   "SLSQP in (Phi, ln ell, ln s) at fixed mu, mu profiled")


@dataclass(frozen=True)
class OutcomesFit(_ThresholdFit):
    """Result of :func:`fit_outcomes`: ``scatter`` s, ``nll``; ``separable`` when every outcome
    is classified right (s is then not determined)."""

    scatter: float
    scatter_stderr: float
    nll: float
    predicted_flow: np.ndarray
    correct: np.ndarray

    @property
    def separable(self) -> bool:
        return bool(np.all(self.correct))


def check_outcomes(theta_deg, H, flows, where: str) -> None:
    """Refuse too few outcomes, one kind only, or outcomes no threshold orders (InputError)."""
    flows = np.asarray(flows, dtype=bool)
    n = flows.size
    if n < MIN_OUTCOMES:
        raise InputError(f"{where} has {n} outcomes; at least {MIN_OUTCOMES} are needed to "
                         "bound a threshold")
    if flows.all() or not flows.any():
        kind = "flows" if flows.all() else "stops"
        raise InputError(f"{where}: every outcome is '{kind}'; outcomes of one kind bound "
                         "nothing, give both flows and stops")
    angles = np.unique(np.asarray(theta_deg, dtype=float))
    if angles.size < 2:
        raise InputError(f"{where}: every outcome is at a single angle θ = {angles[0]:g}°, "
                         "which bounds H_stop there only, not Φ, ℓ and μ; give outcomes at "
                         "2 or more angles (3 or more to also bound μ)")
    reversed_at, ordered = reversed_angles(theta_deg, H, flows)
    if reversed_at and not ordered:
        raise InputError(
            f"{where}: inconsistent outcomes: at every angle with both kinds "
            f"({', '.join(f'{t:g}°' for t in reversed_at)}) every stop is thicker than every "
            "flow, which no threshold H_stop(θ) allows (check the outcome column)")


def reversed_angles(theta_deg, H, flows):
    """Angles with both kinds, every stop thicker than every flow, and the others: two lists."""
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


class ProbitLikelihood:
    """NLL and gradient in x = (Φ rad, ln ℓ, ln s[, m]); m fixed unless in x."""

    def __init__(self, theta_deg, H, flows, tau):
        self.theta = np.radians(np.asarray(theta_deg, dtype=float))
        self.log_H = np.log(np.asarray(H, dtype=float))
        self.sign = np.where(np.asarray(flows, dtype=bool), 1.0, -1.0)
        self.tau = tau

    def _terms(self, log_h, s):  # (finite, z, sign·z, ln L); log_h = ∞ (jams): a sure stop
        finite = np.isfinite(log_h)
        with np.errstate(invalid="ignore"):
            z = np.where(finite, (self.log_H - log_h) / s, -np.inf)
        wz = self.sign * z
        return finite, z, wz, float(np.sum(log_ndtr(wz)))

    def log_likelihood(self, phi, ell, mu, s) -> float:
        """ln L at Φ (rad), ℓ, μ and the scatter s, without the gradient (for sampling)."""
        return self._terms(log_hstop_model(self.theta, phi, ell, mu), s)[3]

    def __call__(self, x, m=None):
        phi, ell, s = x[0], math.exp(x[1]), math.exp(x[2])
        m = x[3] if m is None else m
        log_h, jac = log_hstop_model(self.theta, phi, ell, m_to_mu(m, self.tau),
                                     jacobian=True, tan_ref=self.tau)
        finite, z, wz, log_like = self._terms(log_h, s)
        value = -log_like
        # The inverse Mills ratio as exp(ln φ_N − ln Φ_N): stable for wz ≪ 0.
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
    # SLSQP: L-BFGS-B stalls on multithreaded BLAS under load and on line-search failures.
    return minimize(lik, x0, args=(m,), jac=True, method="SLSQP", bounds=bounds,
                    options={"ftol": 1e-13, "maxiter": 2000})


#: Φ points of the grid of the range of separable outcomes.
CONSISTENT_PHI_POINTS = 201


def _consistent_ranges(lik, phi_best, ln_ell_best, bounds, mu_fixed, m_best):
    # (ends, methods): Φ, ln ℓ, m where some (Φ, ℓ, m) classifies every outcome right (ln ℓ in
    # (max stops, min flows) of ln H − ln H_stop(θ; Φ, 1, m)); Φ by Brent, the rest a grid.
    m_grid = np.linspace(0.0, 1.0, PROFILE_POINTS) if mu_fixed is None else np.array([m_best])

    def gaps(phi):  # (gap, ln ℓ lo, ln ℓ hi), each at every m of the grid
        d = np.array([lik.log_H - log_hstop_model(lik.theta, phi, 1.0, m_to_mu(m, lik.tau))
                      for m in m_grid])
        lo, hi = d[:, lik.sign < 0].max(axis=1), d[:, lik.sign > 0].min(axis=1)
        return hi - lo, lo, hi

    def f(phi):  # ≤ 0 where some m separates the outcomes
        return -float(np.max(gaps(phi)[0]))

    grid = np.union1d(np.linspace(*bounds[0], CONSISTENT_PHI_POINTS), [phi_best])
    ok = np.flatnonzero([f(p) < 0 or p == phi_best for p in grid])
    ends = [_crossing(f, grid[i], grid[j], 1e-12) if 0 <= j < grid.size else grid[i]
            for i, j in ((ok[0], ok[0] - 1), (ok[-1], ok[-1] + 1))]
    rows = [gaps(p) for p in np.linspace(*ends, CONSISTENT_PHI_POINTS)]
    ell = np.concatenate([np.r_[lo[g > 0], hi[g > 0]] for g, lo, hi in rows] + [[ln_ell_best]])
    ms = np.concatenate([m_grid[g > 0] for g, _, _ in rows] + [[m_best]])
    method = "range consistent with every outcome (separable: the likelihood is flat there)"
    return ({"phi": tuple(ends), "ln_ell": tuple(np.clip([ell.min(), ell.max()], *bounds[1])),
             "m": (ms.min(), ms.max())}, dict.fromkeys(("phi", "ln_ell", "m"), method))


def fit_outcomes(theta_deg, H, flows, mu_fixed: float | None = None) -> OutcomesFit:
    """Fit (Φ, ℓ, μ) and the scatter s to flow/arrest outcomes by the probit likelihood.

    Parameters
    ----------
    theta_deg, H : array_like, shape (n,) — angles (degrees), layer heights (unit of ℓ)
    flows : array_like of bool, shape (n,) — where the layer flowed (see check_outcomes)
    mu_fixed : float, optional — hold μ at this value (0 and inf: the limits)
    """
    theta = np.asarray(theta_deg, dtype=float)
    flows = np.asarray(flows, dtype=bool)
    theta_min = float(theta[flows].min())
    tau = math.tan(math.radians(theta_min))
    lik = ProbitLikelihood(theta, H, flows, tau)
    bounds = [(math.radians(OUTCOMES_PHI_MIN_DEG), math.radians(theta_min - PHI_GAP_DEG)),
              tuple(map(math.log, OUTCOMES_ELL_BOUNDS)), tuple(map(math.log, SCATTER_BOUNDS))]

    def solve(m, warm):
        mu = m_to_mu(m, tau)
        # The warm start and one fresh start; every fresh start only for the first m.
        starts = [] if warm is None else [warm]
        for off in START_PHI_OFFSETS_DEG if warm is None else START_PHI_OFFSETS_DEG[1:2]:
            phi = math.radians(max(theta_min - off, OUTCOMES_PHI_MIN_DEG))
            shape = log_hstop_model(lik.theta, phi, 1.0, mu)
            ok = np.isfinite(shape)
            starts.append((phi, float(np.median(lik.log_H[ok] - shape[ok])), math.log(0.2)))
        best = min((_minimise(lik, x0, bounds, m) for x0 in starts), key=lambda s: s.fun)
        return 2.0 * float(best.fun), best, tuple(best.x)

    def joint(m0, best):
        sol = _minimise(lik, (*best.x, m0), bounds + [(0.0, 1.0)])
        if not sol.success:
            return m0, math.inf, None
        return float(sol.x[3]), 2.0 * float(sol.fun), tuple(sol.x[:3])

    engine = _Profile(solve, joint)
    prof = engine.run(mu_fixed, tau, CHI2_1_95)
    m, limit = prof.m_best, prof.limit
    best = engine.at(m)[1]
    mu = m_to_mu(m, tau)
    interior = limit is None and mu_fixed is None
    x = np.append(best.x, m) if interior else np.array(best.x)
    m_arg = None if interior else m
    with np.errstate(all="ignore"):
        h = 1e-5 * np.maximum(1.0, np.abs(x))
        h[3:] = np.minimum(h[3:], np.minimum(x[3:], 1.0 - x[3:]))  # m ± h within [0, 1]
        steps = np.diag(h)
        hess = np.column_stack([(lik(x + e, m_arg)[1] - lik(x - e, m_arg)[1]) / (2 * e[k])
                                for k, e in enumerate(steps)])
        try:
            cov = np.linalg.inv(0.5 * (hess + hess.T))
        except np.linalg.LinAlgError:
            cov = np.full_like(hess, np.nan)
    if np.any(np.diag(cov) <= 0) or not np.all(np.isfinite(cov)):
        cov = np.full_like(hess, np.nan)
    sd = np.sqrt(np.diag(cov))
    phi, ell, s = x[0], math.exp(x[1]), math.exp(x[2])
    predicted = lik.log_H > log_hstop_model(lik.theta, phi, ell, mu)
    ranges = None
    if np.all(predicted == flows):
        # The likelihood is flat where every outcome is classified right: that range, at any
        # level, and its half-width in standard errors.
        ranges = _consistent_ranges(lik, phi, x[1], bounds, mu_fixed, m)
        sd[:2] = [(b - a) / (2.0 * Z_975) for a, b in (ranges[0][c] for c in ("phi", "ln_ell"))]
    keep = [0, 1, 3][:2 + interior]
    return OutcomesFit(phi, ell, mu, tau, cov[np.ix_(keep, keep)], COORDINATES[:2 + interior],
                       Status.CONVERGED if best.success else Status.NOT_CONVERGED,
                       str(best.message), tuple(sd[:2]),
                       tuple(m_to_mu(m, tau) for m in prof.interval_m), prof.limit,
                       {} if mu_fixed is None else {"mu": mu_fixed}, {}, s, s * float(sd[2]),
                       float(best.fun), predicted, predicted == flows, interval_finder=(
                           _wald_intervals if ranges is None else lambda fit, level: ranges))


# Velocities: u = c u₁, u₁ the velocity at E0 = α = 1, c = E0^{3/2}/√α (docs/fit.md).
#: Relative tolerance and coarsest mesh level of the model's velocities u₁.
MODEL_RTOL = 1e-8
MODEL_N_START = 256
VELOCITY_METHOD = ("ln c = mean(ln u_data − ln u₁), u₁ the surface velocity of the "
                   "error-controlled nonlocal steady solver at E0 = α = 1")


@dataclass(frozen=True)
class VelocityFit(Outcome):
    """Result of :func:`fit_velocity_scale`: ``scale`` c = E0^{3/2}/√α; ``u_unit``,
    ``ubar_unit`` the model's velocities at c = 1; ``residuals`` ln(c u₁/u)."""

    scale: float
    stderr: float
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
    status: Status
    message: str
    kind: str = "surface"

    def to_dict(self) -> dict:  # fit.json's velocity (NaN interval ends for one layer)
        z, c, b = Z_975, self.scale, self.beta
        return {
            "velocity_kind": self.kind,
            "velocity_scale": {"value": c, "stderr": self.stderr,
                               "definition": "E0^(3/2)/sqrt(alpha)",
                               "interval": [c * math.exp(-z * self.stderr / c),
                                            c * math.exp(z * self.stderr / c)],
                               "level": LEVEL, "interval_method": "normal in ln c"},
            "flow_rule_beta": {"value": b, "stderr": self.beta_stderr,
                               "relative_scatter": self.beta_scatter,
                               "definition": "ubar/sqrt(g H) = beta H/H_stop(theta), g = 1; "
                                             "LSQ through 0, model's flows at data (theta, H)",
                               "interval": [b - z * self.beta_stderr, b + z * self.beta_stderr],
                               "level": LEVEL, "interval_method": "normal"},
            "rms_log_residual": self.rms, "n_points": int(self.residuals.size),
            "parameters_used": {"gamma": self.params.gamma, "mu": self.params.mu,
                                "ell": self.params.ell},
            "method": VELOCITY_METHOD, "N_start": self.N, "model_rtol": MODEL_RTOL,
            "status": self.status, "message": self.message,
        }


def fit_velocity_scale(theta_deg, H, u_surface, params, *, where: str = "velocity table",
                       kind: str = "surface") -> VelocityFit:
    """Fit c = E0^{3/2}/√α to surface (or depth-averaged) velocities at the given (γ, μ, ℓ).

    Parameters
    ----------
    theta_deg, H, u_surface : array_like, shape (n,) — θ (degrees), H (unit of ℓ), u > 0
    params : STZParameters — γ, μ, ℓ of the model (E0, α are replaced by 1)
    where : str — names the table in error messages
    kind : str — ``"surface"`` (u at y = H) or ``"mean"`` (ū = (1/H)∫₀ᴴ u dy) in the table
    """
    theta = np.asarray(theta_deg, dtype=float)
    H = np.asarray(H, dtype=float)
    u = np.asarray(u_surface, dtype=float)
    unit = params.with_(E0=1.0, alpha=1.0)
    hstop = np.asarray(model.hstop_exact(theta, unit), dtype=float)
    bad = np.flatnonzero(~(H > hstop))
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"{where}, row {i + 2}: H = {H[i]:g} ≤ H_stop(θ = {theta[i]:g}°) = "
            f"{hstop[i]:.4g} of the model, where no steady flow exists ({bad.size} such "
            "rows); drop them or check the parameters")
    u1, ubar1 = np.empty_like(u), np.empty_like(u)
    model_error, missed = 0.0, 0
    for i, (th, h) in enumerate(zip(theta, H)):
        ctl = controlled_profile(float(th), float(h), unit, MODEL_RTOL, N_start=MODEL_N_START)
        prof = ctl.profile
        if prof.status not in (Status.CONVERGED, Status.TOLERANCE_NOT_MET):
            raise SolverError(f"{where}, row {i + 2} (θ = {th:g}°, H = {h:g}): steady solver "
                              f"{prof.status}: {prof.message}", status=prof.status,
                              iterations=prof.iterations, residual=prof.residual)
        missed += prof.status != Status.CONVERGED
        u1[i] = prof.u[-1]
        y, first = np.unique(prof.y, return_index=True)  # element edges appear twice
        ubar1[i] = float(CubicSpline(y, prof.u[first]).integrate(0.0, prof.H)) / prof.H
        # ū's error: the profile's, and the quadrature's (bounded by the trapezoid's gap).
        trapezoid = float(np.sum(trapezoid_weights(prof.y) * prof.u) / prof.H)
        model_error = max(model_error, float(ctl.estimate["u_surface"]) if kind == "surface"
                          else float(ctl.estimate["profiles"]) + abs(trapezoid / ubar1[i] - 1))
    d = np.log(u) - np.log(u1 if kind == "surface" else ubar1)
    log_c = float(np.mean(d))
    n = d.size
    resid = log_c - d
    s = math.sqrt(float(resid @ resid) / (n - 1)) if n > 1 else math.nan
    scale = math.exp(log_c)
    # The data's scatter and the model's largest estimated error, in quadrature.
    stderr = scale * math.hypot(s / math.sqrt(n) if n > 1 else 0.0, model_error)
    if n >= 2:
        fr = proportional_fit(H / hstop, scale * ubar1 / np.sqrt(H))
        beta_se = fr.beta * math.hypot(fr.beta_se / fr.beta, stderr / scale)
        beta, beta_scatter = fr.beta, fr.relative_scatter
    else:
        beta = float(scale * ubar1[0] / math.sqrt(H[0]) / (H[0] / hstop[0]))
        beta_se, beta_scatter = math.nan, math.nan
    return VelocityFit(scale, stderr, hstop, u1, ubar1, resid, float(np.sqrt(np.mean(resid**2))),
                       beta, beta_se, beta_scatter, unit, MODEL_N_START,
                       Status.TOLERANCE_NOT_MET if missed else Status.CONVERGED,
                       f"{missed} of {n} model velocities missed the relative tolerance "
                       f"{MODEL_RTOL:g} (their estimated error is in the standard error)"
                       if missed else f"{n} model velocities within {MODEL_RTOL:g}", kind)
