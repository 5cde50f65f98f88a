"""The STZ threshold in the parameters a table determines: Coulomb angle Φ, size ℓ, and μ.

At fixed θ the STZ threshold depends on (γ, μ) only through the gain
A(θ) = γ tanθ tanh(μ tanθ). The Coulomb angle Φ (where A = 1) satisfies
γ = 1/(tanΦ tanh(μ tanΦ)), so

    A(θ) = tanθ tanh(μ tanθ) / (tanΦ tanh(μ tanΦ)),      H_stop = (2ℓ/q) arctan(1/q),
    q = √(A − 1).

Both ends of μ are limit models with finite H_stop:

* μ → 0: tanh x ≈ x, A → (tanθ/tanΦ)² (γ → ∞ with γμ → 1/tan²Φ);
* μ → ∞: tanh → 1, A → tanθ/tanΦ (γ → 1/tanΦ).

Φ and ℓ are what a table of H_stop(θ) pins down (Φ is where H_stop diverges, ℓ its
length scale); μ only shapes the approach, from the squared to the linear law, and is
often determined only one-sidedly. It is therefore fitted through the bounded coordinate

    m = μ τ / (1 + μ τ) ∈ [0, 1],     τ = tan θ_ref (a fixed reference angle),

which maps μ ∈ [0, ∞] onto a closed interval (both limits are ordinary points), and
reported by its profile-likelihood interval, see :func:`profile_mu`.

This module holds the model with its analytic Jacobian (:func:`log_hstop_model`), the
profile-likelihood scan of μ with limit naming (:func:`profile_mu`) and the report
(:class:`IdentifiableReport`, built by :func:`build_report`); any likelihood (least squares on ln H_stop, or a probit on
flow/arrest outcomes) can use them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Coordinate names of the fit, in Jacobian column order: Φ (radians), ln ℓ, m.
COORDINATES = ("phi", "ln_ell", "m")
#: Below this argument the series of 2x/sinh(2x) − 1 is used (its truncation error,
#: ~x⁸, is then below 1e-16 relative; the direct form would lose digits to cancellation).
_SERIES_BELOW = 0.05
#: m within this distance of 0 or 1 is the limit model: A differs from the limit by
#: O(μτ)² ≈ 1e-12 at m = 1e-6 (μ → 0), and by O(e^(−2/1e-6)) near m = 1.
LIMIT_M_TOL = 1e-6
#: The limits by name, and what the gain becomes there.
LIMIT_NAMES = {"mu->0": "μ → 0", "mu->inf": "μ → ∞"}
LIMIT_LAWS = {"mu->0": "A = (tan θ/tan Φ)²", "mu->inf": "A = tan θ/tan Φ"}
#: Points of the profile scan in m (uniform on [0, 1], ends included): fine enough that
#: a minimum between two points is found by the refinement that follows.
PROFILE_POINTS = 21
#: Tolerance on m of the interval ends (μ relative ≈ 1e-4 away from the limits).
INTERVAL_M_TOL = 1e-5


def _km1(x):
    """2x/sinh(2x) − 1 for x ≥ 0 (0 at x = 0, → −1 as x → ∞), without cancellation."""
    x = np.asarray(x, dtype=float)
    small = x < _SERIES_BELOW
    xs = np.where(small, x, 0.0)
    x2 = xs * xs
    series = x2 * (-2.0 / 3.0 + x2 * (14.0 / 45.0 - x2 * 62.0 / 945.0))
    xl = np.where(small, 1.0, x)
    with np.errstate(over="ignore", invalid="ignore"):
        # 2x/sinh(2x) = 4x e^{−2x}/(1 − e^{−4x}): no overflow for large x.
        direct = 4.0 * xl * np.exp(-2.0 * xl) / -np.expm1(-4.0 * xl) - 1.0
    direct = np.where(np.isinf(xl), -1.0, direct)
    return np.where(small, series, direct)


def mu_to_m(mu, tan_ref):
    """m = μτ/(1 + μτ); μ = inf gives 1."""
    mu = float(mu)
    return 1.0 if math.isinf(mu) else mu * tan_ref / (1.0 + mu * tan_ref)


def m_to_mu(m, tan_ref):
    """μ = m/((1 − m) τ); m = 1 gives inf."""
    m = float(m)
    return math.inf if m >= 1.0 else m / ((1.0 - m) * tan_ref)


def gamma_of(coulomb_angle_rad, mu):
    """γ = 1/(tanΦ tanh(μ tanΦ)) (inf for μ = 0, 1/tanΦ for μ = inf)."""
    t = math.tan(coulomb_angle_rad)
    if mu == 0:
        return math.inf
    return 1.0 / (t * math.tanh(mu * t)) if math.isfinite(mu) else 1.0 / t


def log_hstop_model(theta_rad, coulomb_angle_rad, ell, mu, *, jacobian=False, tan_ref=1.0):
    """ln H_stop(θ; Φ, ℓ, μ) of the STZ closed form, optionally with its Jacobian.

    Parameters
    ----------
    theta_rad : array_like, shape (n,)
        Inclinations (radians), in (0, π/2).
    coulomb_angle_rad : float
        Φ (radians), in (0, π/2).
    ell : float
        STZ size ℓ (> 0), in the length unit of the result.
    mu : float
        μ ≥ 0; 0 and ``inf`` are the limit models A = (tanθ/tanΦ)² and A = tanθ/tanΦ.
    jacobian : bool
        Also return ∂ ln H/∂(Φ, ln ℓ, m), shape (n, 3): Φ in radians at fixed μ, and
        m = μτ/(1 + μτ) with τ = ``tan_ref``.
    tan_ref : float
        τ of the coordinate m (> 0).

    Returns
    -------
    ndarray, shape (n,), or (ndarray, ndarray of shape (n, 3))
        ln H_stop; ``inf`` where θ ≤ Φ (the layer jams at every height; the Jacobian
        row is then NaN).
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
        # ln H = ln 2ℓ + ln arctan(1/q) − ln q with q² = A − 1: ∂/∂ln A = (A/2q) ∂/∂q.
        dlnh_dq = -1.0 / ((1.0 + q * q) * np.arctan(1.0 / q)) - 1.0 / q
        dlnh_dlna = dlnh_dq * (1.0 + q * q) / (2.0 * q)
    # ∂ln A/∂Φ at fixed μ = −(2/sin 2Φ)(1 + 2u/sinh 2u), u = μ tanΦ: between −4/sin 2Φ
    # (μ → 0) and −2/sin 2Φ (μ → ∞).
    u = mu * tp
    k_u = 1.0 + float(_km1(u))  # 2u/sinh 2u ∈ (0, 1]
    dlna_dphi = -2.0 / math.sin(2.0 * coulomb_angle_rad) * (1.0 + k_u)
    # ∂ln A/∂μ = [k(μ tanθ) − k(μ tanΦ)]/μ, k(x) = 2x/sinh 2x, and dμ/dm = (1 + μτ)²/τ;
    # both limits are flat in m (the difference is O(μ²) at 0 and O(e^{−2μ tanΦ}) at ∞).
    if mu == 0.0 or math.isinf(mu):
        dlna_dm = np.zeros_like(t)
    else:
        # (1 + μτ)²/(τμ) written so that it cannot overflow for huge μ.
        factor = (1.0 / mu + tan_ref) * (1.0 + mu * tan_ref) / tan_ref
        dlna_dm = (_km1(mu * t) - _km1(u)) * factor
    jac = np.column_stack([dlnh_dlna * dlna_dphi, np.ones_like(t), dlnh_dlna * dlna_dm])
    jac[~flows] = np.nan
    return log_h, jac


# --------------------------------------------------------------------------- profile of μ


@dataclass(frozen=True)
class MuProfile:
    """Profile of a cost (−2 ln likelihood up to a constant) over m ∈ [m_lo, m_hi].

    Attributes
    ----------
    m_best, cost_best : float
        Where the profile is lowest, and its value.
    interval_m : tuple of float
        The m with cost ≤ cost_best + delta, connected to m_best.
    grid_m, grid_cost : ndarray
        The scan (shape (PROFILE_POINTS,)), for the record.
    limit : str or None
        ``"mu->0"`` / ``"mu->inf"`` when the best m is the limit (0 or 1).
    """

    m_best: float
    cost_best: float
    interval_m: tuple
    grid_m: np.ndarray
    grid_cost: np.ndarray
    limit: str | None


def profile_mu(cost_at, delta, m_bounds=(0.0, 1.0), refine=None, tie=0.0):
    """Profile-likelihood scan of m with the interval {m : cost(m) ≤ min + delta}.

    Parameters
    ----------
    cost_at : callable
        m → cost minimised over the other parameters at that m (the caller keeps warm
        starts between calls); ``inf`` where no fit exists.
    delta : float or callable
        Cost increase that bounds the interval (e.g. the χ²₁ 95 % point 3.84 for
        −2 ln L with known σ), or a function of the minimum cost giving it (e.g. the
        F-test form RSS_min F(1, n − p)/(n − p) with σ estimated); ``inf``: no bound.
    m_bounds : tuple of float
        Range scanned, within [0, 1] (a ``--bounds`` on μ).
    refine : callable, optional
        m_start → (m, cost) of the fit with m free, started at ``m_start``; its result
        replaces the grid's best point when lower.
    tie : float
        Cost differences below this are rounding (e.g. n·(1e-14)² for least squares on
        ln H): a limit whose cost is within ``tie`` of the minimum is preferred (it is the
        simpler model), and the interval's threshold is at least ``tie``.

    Returns
    -------
    MuProfile
    """
    from scipy.optimize import brentq, minimize_scalar

    lo, hi = m_bounds
    grid = np.linspace(lo, hi, PROFILE_POINTS)
    costs = np.array([cost_at(m) for m in grid])
    k = int(np.argmin(costs))
    m_best, c_best = float(grid[k]), float(costs[k])
    # Refine the minimum inside its grid bracket (bounded Brent on the profile).
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    if b > a:
        sol = minimize_scalar(cost_at, bounds=(a, b), method="bounded",
                              options={"xatol": INTERVAL_M_TOL})
        if sol.fun < c_best:
            m_best, c_best = float(sol.x), float(sol.fun)
    if refine is not None:
        m_r, c_r = refine(m_best)
        if c_r <= c_best:
            m_best, c_best = float(m_r), float(c_r)
    limit = None
    # A limit that ties with the interior optimum to rounding is the simpler answer.
    ends = [(float(cost_at(e)), e) for e in (lo, hi) if e in (0.0, 1.0)]
    if ends:
        c_end, m_end = min(ends)
        if c_end <= c_best + tie:
            m_best, c_best = m_end, min(c_best, c_end)
    if m_best <= LIMIT_M_TOL and lo == 0.0:
        limit, m_best = "mu->0", 0.0
    elif m_best >= 1.0 - LIMIT_M_TOL and hi == 1.0:
        limit, m_best = "mu->inf", 1.0
    # The profile's own value at the optimum (the caller's inner fit there starts from
    # the refined point), so that the interval ends bracket a sign change.
    c_best = min(c_best, float(cost_at(m_best)))
    if callable(delta):
        delta = delta(c_best)
    level = c_best + max(delta, tie)

    def end(direction):
        # Walk the grid away from the best point to the first point above the level.
        inside = m_best
        for m in (grid[grid > m_best] if direction > 0 else grid[grid < m_best][::-1]):
            c = cost_at(float(m))
            if c > level:
                if not math.isfinite(c):
                    # brentq needs a finite sign change: move in to a finite point.
                    return _finite_end(cost_at, inside, float(m), level)
                if cost_at(inside) > level:
                    return inside
                return float(brentq(lambda x: cost_at(x) - level, inside, float(m),
                                    xtol=INTERVAL_M_TOL))
            inside = float(m)
        return hi if direction > 0 else lo

    interval = (end(-1), end(+1)) if math.isfinite(delta) else (lo, hi)
    return MuProfile(m_best, c_best, interval, grid, costs, limit)


def _finite_end(cost_at, inside, outside, level):
    """Bisect between a point inside the interval and one where the cost is infinite."""
    for _ in range(60):
        mid = 0.5 * (inside + outside)
        if cost_at(mid) <= level:
            inside = mid
        else:
            outside = mid
        if outside - inside < INTERVAL_M_TOL:
            break
    return 0.5 * (inside + outside)


# --------------------------------------------------------------------------- report


@dataclass(frozen=True)
class IdentifiableReport:
    """Φ, ℓ with standard errors and μ with its profile-likelihood interval.

    Attributes
    ----------
    coulomb_angle_deg, coulomb_angle_stderr_deg : float
        Φ and its standard error (degrees); ``nan`` error when not estimable.
    ell, ell_stderr : float
        ℓ and its standard error (length unit of the data).
    mu : float or None
        μ at the optimum; None when the optimum is a limit.
    mu_interval : tuple of float
        (lo, hi) of μ, 0 and ``inf`` allowed (one-sided intervals).
    limit : str or None
        ``"mu->0"``, ``"mu->inf"`` or None.
    level : float
        Confidence level of the interval (0.95).
    fixed : dict
        Coordinates held fixed (``phi`` in degrees, ``ell``, ``mu``) and their values.
    at_bound : dict
        ``phi`` / ``ell`` → "lower" / "upper" when the optimum is on that bound (its
        standard error then means little).
    """

    coulomb_angle_deg: float
    coulomb_angle_stderr_deg: float
    ell: float
    ell_stderr: float
    mu: float | None
    mu_interval: tuple
    limit: str | None
    level: float = 0.95
    fixed: dict | None = None
    at_bound: dict | None = None

    @property
    def mu_value(self) -> float:
        """μ as a number: 0 or inf at a limit."""
        if self.limit == "mu->0":
            return 0.0
        if self.limit == "mu->inf":
            return math.inf
        return float(self.mu)

    @property
    def gamma(self) -> float:
        return gamma_of(math.radians(self.coulomb_angle_deg), self.mu_value)

    def statement(self) -> str:
        """One line on μ: the limit by name, or the value with its interval."""
        lo, hi = self.mu_interval
        pct = f"{100 * self.level:.0f} %"
        if self.fixed and "mu" in self.fixed:
            return f"μ held fixed at {_fmt(self.mu_value)}"
        if self.limit is not None:
            side = (f"μ ≤ {_fmt(hi)}" if self.limit == "mu->0" else f"μ ≥ {_fmt(lo)}")
            if lo == 0.0 and math.isinf(hi):
                side = "any μ fits as well"
            return (f"the data prefer the {LIMIT_NAMES[self.limit]} limit, "
                    f"{LIMIT_LAWS[self.limit]} ({pct} profile interval: {side})")
        return f"μ = {self.mu:.4g}, {pct} profile interval [{_fmt(lo)}, {_fmt(hi)}]"

    def to_dict(self) -> dict:
        lo, hi = self.mu_interval
        gamma = self.gamma
        return {
            "coulomb_angle_deg": {"value": self.coulomb_angle_deg,
                                  "stderr": self.coulomb_angle_stderr_deg},
            "ell": {"value": self.ell, "stderr": self.ell_stderr},
            "mu": {"value": self.mu, "interval": [lo, hi], "limit": self.limit,
                   "level": self.level, "interval_method": "profile likelihood"},
            "gamma": gamma if math.isfinite(gamma) else None,
            "gamma_mu": (1.0 / math.tan(math.radians(self.coulomb_angle_deg)) ** 2
                         if self.limit == "mu->0" else None),
            "statement": self.statement(),
            "fixed": dict(self.fixed or {}),
            "at_bound": dict(self.at_bound or {}),
        }


def _fmt(x) -> str:
    return "∞" if math.isinf(x) else f"{x:.4g}"


def build_report(coulomb_angle_rad, coulomb_angle_se_rad, ell, ell_se, m_best, interval_m,
                 limit, tan_ref, level=0.95, fixed=None, at_bound=None) -> IdentifiableReport:
    """An :class:`IdentifiableReport` from a fit in (Φ, ln ℓ, m) and its μ profile.

    Parameters
    ----------
    coulomb_angle_rad, coulomb_angle_se_rad : float
        Φ and its standard error (radians).
    ell, ell_se : float
        ℓ and its standard error.
    m_best : float
        The optimum's m (ignored at a limit).
    interval_m : tuple of float
        :attr:`MuProfile.interval_m` (or (m, m) when μ is fixed).
    limit : str or None
        :attr:`MuProfile.limit`.
    tan_ref : float
        τ of m = μτ/(1 + μτ).
    level, fixed, at_bound
        As in :class:`IdentifiableReport`.
    """
    return IdentifiableReport(
        coulomb_angle_deg=math.degrees(coulomb_angle_rad),
        coulomb_angle_stderr_deg=math.degrees(coulomb_angle_se_rad),
        ell=ell, ell_stderr=ell_se,
        mu=None if limit is not None else m_to_mu(m_best, tan_ref),
        mu_interval=(m_to_mu(interval_m[0], tan_ref), m_to_mu(interval_m[1], tan_ref)),
        limit=limit, level=level, fixed=dict(fixed or {}), at_bound=dict(at_bound or {}))
