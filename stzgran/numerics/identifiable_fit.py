"""Least-squares fit of an H_stop(θ) table in the identifiable coordinates (Φ, ℓ, μ).

The misfit is that of every model ``stzgran fit`` compares: r_i = ln(H_model/H_data),
weighted by 1/σ_ln,i = H_i/σ_i when absolute uncertainties σ_i of H_stop are given
(then the cost is χ² = Σ (r_i/σ_ln,i)²), unweighted otherwise (cost = Σ r_i²).

Coordinates: Φ (radians), ln ℓ, and m = μτ/(1 + μτ) ∈ [0, 1] with τ = tan θ_min (see
:mod:`stzgran.numerics.identifiable`). The fit is a profile over m: at each m of a
uniform scan, (Φ, ln ℓ) are fitted by ``least_squares`` ('trf', analytic Jacobian),
warm-started from the previous m and from a screen of Φ just below θ_min (ℓ set to its
closed-form optimum, since ln H = ln ℓ + f(θ; Φ, μ)). The scan's minimum is refined by a
bounded Brent search in m, then by one fit with m free. μ's interval is the set of m
whose profile cost stays within the likelihood-ratio threshold of the minimum:
χ²₁(95 %) = 3.84 with known σ; RSS_min · F(1, n − p; 95 %)/(n − p) with unknown σ.

Standard errors of Φ and ℓ come from the covariance C = s² (JᵀJ)⁻¹ (s² = RSS/(n − p),
or 1 with known σ) over the free coordinates; when the optimum is a μ limit (m at 0 or
1, where ∂ ln H/∂m vanishes) or μ is fixed, over (Φ, ln ℓ) at that μ. The confidence band
of H_stop(θ) is the delta method on ln H with that C: ln H ± t · √(g C gᵀ), g = ∂ln H/∂x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.special import fdtri, gammaincc, stdtrit

from stzgran.errors import InputError
from stzgran.numerics.identifiable import (IdentifiableReport, log_hstop_model, m_to_mu,
                                           mu_to_m, profile_mu)
from stzgran.numerics.small_lsq import small_least_squares

#: Names --fix, --start and --bounds accept: Φ in degrees, ℓ, μ (0 and inf allowed).
NAMES = ("phi", "ell", "mu")
#: χ²₁ 95 % point: the profile-likelihood threshold with known σ.
CHI2_1_95 = 3.841458820694124
#: Two-sided 95 % normal quantile (band with known σ).
Z_975 = 1.959963984540054
LEVEL = 0.95
#: Trial Coulomb angles of each inner fit: θ_min minus these (degrees), ℓ projected.
PHI_OFFSETS_DEG = (0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0)
#: least_squares tolerances (as the γ, μ, ℓ fit: far below any error that matters).
TOL = 1e-12
MAX_NFEV = 500
#: Usable range of ℓ given to --fix, --start or as a finite bound (data units): beyond
#: it H_stop leaves the range any table or figure axis can hold (1e±30 is far outside
#: any granular length, and keeps ℓ·(2/q) arctan(1/q) and its plot finite).
ELL_RANGE = (1e-30, 1e30)
#: Rounding error of one residual ln H_model − ln H_data (ln H ~ 1–10 carries ~1e-15;
#: the profile's inner fits converge to 1e-12 in cost, relative): costs closer than
#: Σ w² · this² are a tie (see :func:`stzgran.numerics.identifiable.profile_mu`).
COST_ROUNDING = 1e-14
#: Default lower bound of Φ (degrees): tan Φ must stay positive.
PHI_MIN_DEG = 1e-3
BAND_METHOD = ("delta method on ln H_stop: ln H ± t(0.975, n−p) √(g C gᵀ), C the "
               "covariance of the free coordinates (Φ, ln ℓ, and m when the optimum is "
               "not a μ limit); with known σ, t → the normal 1.96 and C = (JᵀWJ)⁻¹")


@dataclass
class IdentifiableFit:
    """An STZ fit in (Φ, ℓ, μ).

    Attributes
    ----------
    report : IdentifiableReport
    coulomb_angle_rad, ell, mu : float
        The optimum (μ may be 0 or inf).
    tan_ref : float
        τ of the coordinate m.
    residuals : ndarray, shape (n,)
        ln(H_model/H_data).
    weights : ndarray, shape (n,)
        1/σ_ln (ones without σ).
    cost : float
        RSS (unweighted) or χ² (weighted).
    dof : int
        n − (number of free coordinates, m counted even at a limit).
    weighted : bool
    covariance : ndarray, shape (k, k)
        Of ``cov_coordinates``.
    cov_coordinates : tuple of str
    correlation : ndarray, shape (k, k)
        Correlation of ``cov_coordinates``, NaN where singular.
    coordinates : tuple of str
        All free coordinates.
    condition_number : float
        Of the scaled Jacobian (∂/∂ln Φ, ∂/∂ln ℓ, ∂/∂m) over ``cov_coordinates``.
    success : bool
    message : str
    nfev : int
        Residual evaluations of all least-squares runs.
    profile : MuProfile or None
    """

    report: IdentifiableReport
    coulomb_angle_rad: float
    ell: float
    mu: float
    tan_ref: float
    theta_rad: np.ndarray
    residuals: np.ndarray
    weights: np.ndarray
    cost: float
    dof: int
    weighted: bool
    covariance: np.ndarray
    cov_coordinates: tuple
    correlation: np.ndarray
    coordinates: tuple
    condition_number: float
    success: bool
    message: str
    nfev: int
    profile: object = None
    bounds: dict = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        return int(self.residuals.size)

    @property
    def rms(self) -> float:
        return float(np.sqrt(np.mean(self.residuals ** 2)))

    @property
    def chi2_pvalue(self) -> float:
        """P(χ²_dof ≥ χ²) with known σ; nan otherwise."""
        if not self.weighted or self.dof <= 0:
            return math.nan
        return float(gammaincc(0.5 * self.dof, 0.5 * self.cost))

    def log_h(self, theta_deg, jacobian=False):
        return log_hstop_model(np.radians(theta_deg), self.coulomb_angle_rad, self.ell,
                               self.mu, jacobian=jacobian, tan_ref=self.tan_ref)

    def band(self, theta_deg):
        """95 % pointwise band (lo, hi) of H_stop at ``theta_deg`` (shape (m,)); NaN
        without a degree of freedom."""
        log_h, jac = self.log_h(theta_deg, jacobian=True)
        cols = [("phi", "ln_ell", "m").index(c) for c in self.cov_coordinates]
        g = jac[:, cols]
        var = np.einsum("ij,jk,ik->i", g, self.covariance, g)
        if self.weighted:
            k = Z_975
        else:
            k = float(stdtrit(self.dof, 0.5 + 0.5 * LEVEL)) if self.dof > 0 else math.nan
        half = k * np.sqrt(np.maximum(var, 0.0))
        with np.errstate(over="ignore", invalid="ignore"):
            return np.exp(log_h - half), np.exp(log_h + half)

    def to_dict(self) -> dict:
        return {
            "coordinates": list(self.coordinates), "tan_ref": self.tan_ref,
            "correlation": {"names": list(self.cov_coordinates), "matrix": self.correlation},
            "condition_number": self.condition_number,
            "covariance": {"names": list(self.cov_coordinates), "matrix": self.covariance},
            "rms_log_residual": self.rms, "n_points": self.n_points, "dof": self.dof,
            "weighted": self.weighted, "cost": self.cost,
            "chi2_per_dof": (self.cost / self.dof if self.weighted and self.dof > 0
                             else None),
            "chi2_pvalue": self.chi2_pvalue if self.weighted else None,
            "residual_std": (math.sqrt(self.cost / self.dof) if self.dof > 0 and not
                             self.weighted else None),
            "success": self.success, "message": self.message, "nfev": self.nfev,
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "band_method": BAND_METHOD,
            "profile": (None if self.profile is None else
                        {"m": self.profile.grid_m, "cost": self.profile.grid_cost}),
        }


def _check(mapping, what, allow_limits=False):
    for name, value in mapping.items():
        if name not in NAMES:
            extra = (" (γ is not a coordinate of this fit: fix phi, the Coulomb angle in "
                     "degrees, instead; γ = 1/(tanΦ tanh(μ tanΦ)))" if name == "gamma"
                     else " (E0, alpha and eps0 do not enter H_stop)"
                     if name in ("E0", "alpha", "eps0") else "")
            raise InputError(f"{what}: unknown or unfittable parameter {name!r}; choose "
                             f"among {', '.join(NAMES)}{extra}")
        ok = value >= 0 if (allow_limits and name == "mu") else math.isfinite(value) and value > 0
        if not ok or math.isnan(value):
            raise InputError(f"{what} {name}={value:g}: must be "
                             + ("≥ 0 (0 and inf are the μ limits)" if allow_limits and
                                name == "mu" else "finite and positive"))
        if name == "ell" and not ELL_RANGE[0] <= value <= ELL_RANGE[1]:
            raise InputError(f"{what} ell={value:g} is outside the usable range "
                             f"[{ELL_RANGE[0]:g}, {ELL_RANGE[1]:g}] (data units)")


def fit_identifiable(theta_deg, hstop, sigma=None, fixed=None, start=None,
                     bounds=None) -> IdentifiableFit:
    """Fit (Φ, ℓ, μ) of the STZ closed form to an H_stop table (see module docstring).

    Parameters
    ----------
    theta_deg, hstop : array_like, shape (n,)
        Angles (degrees) and H_stop (> 0, unit of ℓ).
    sigma : array_like, shape (n,), optional
        Absolute uncertainties of H_stop (> 0): weighted fit, χ² with known σ.
    fixed : dict, optional
        ``phi`` (degrees), ``ell``, ``mu`` (0 and inf are the limits) held fixed.
    start : dict, optional
        First start of the inner fits (``phi``, ``ell``) and of the free-m refinement
        (``mu``); the profile scan of μ still runs, since the interval needs it.
    bounds : dict, optional
        name → (lo, hi): ``phi`` (degrees, within (0, θ_min)), ``ell``, ``mu`` (in [0, inf]).

    Raises
    ------
    InputError
        Unknown names, bad values or bounds, nothing to fit, too few points, or a fixed
        or start Φ at or above the smallest data angle.
    """
    theta_deg = np.asarray(theta_deg, dtype=float)
    log_data = np.log(np.asarray(hstop, dtype=float))
    fixed = {k: float(v) for k, v in (fixed or {}).items()}
    start = {k: float(v) for k, v in (start or {}).items()}
    _check(fixed, "--fix", allow_limits=True)
    _check(start, "--start")
    both = sorted(set(fixed) & set(start))
    if both:
        raise InputError(f"{both[0]} is both fixed and given a start value; drop one")
    free = [n for n in NAMES if n not in fixed]
    if not free:
        raise InputError("phi, ell and mu are all fixed: nothing to fit")
    if theta_deg.size < len(free):
        raise InputError(f"{theta_deg.size} data points for {len(free)} free parameters; "
                         "give more points or fix some parameters with --fix")
    theta = np.radians(theta_deg)
    theta_min = float(theta_deg.min())
    tau = math.tan(math.radians(theta_min))
    weighted = sigma is not None
    w = np.exp(log_data) / np.asarray(sigma, dtype=float) if weighted else np.ones_like(theta)
    bnd = _bounds(bounds or {}, theta_min)
    for name, v in list(fixed.items()) + list(start.items()):
        if name == "phi" and v >= theta_min:
            raise InputError(f"phi = {v:g}° is at or above the smallest data angle "
                             f"{theta_min:g}°, where the model would jam at every height; "
                             "choose phi below it")
        if name in bnd and name in start and not bnd[name][0] <= v <= bnd[name][1]:
            raise InputError(f"--start {name}={v:g} is outside its bounds "
                             f"[{bnd[name][0]:g}, {bnd[name][1]:g}]")
    inner = [c for c, n in (("phi", "phi"), ("ln_ell", "ell")) if n not in fixed]
    lo_x = {"phi": math.radians(bnd["phi"][0]), "ln_ell": _log(bnd["ell"][0])}
    hi_x = {"phi": math.radians(bnd["phi"][1]), "ln_ell": _log(bnd["ell"][1])}
    m_bounds = (mu_to_m(bnd["mu"][0], tau), mu_to_m(bnd["mu"][1], tau))
    if "mu" not in fixed and not m_bounds[0] < m_bounds[1]:
        raise InputError(f"--bounds mu={bnd['mu'][0]:g}:{bnd['mu'][1]:g} is empty in double "
                         "precision (μ tan θ beyond ~1e16 is the μ → ∞ limit); use "
                         "--fix mu=inf for that limit")
    counter = {"nfev": 0}

    def residuals(v):
        return _residuals(theta, log_data, w, tau, v)

    def solve(coords, base):
        v, cost, ok, msg, nfev = _solve(theta, log_data, w, tau, coords, base,
                                        (lo_x, hi_x, m_bounds))
        counter["nfev"] += nfev
        return v, cost, ok, msg

    def project_ell(v):
        if "ln_ell" not in inner:
            return v
        r = residuals(v)
        if not np.all(np.isfinite(r)):
            return None
        v = dict(v)
        v["ln_ell"] -= float(np.sum(w * r) / np.sum(w * w))
        v["ln_ell"] = min(max(v["ln_ell"], lo_x["ln_ell"]), hi_x["ln_ell"])
        return v

    base = {"phi": math.radians(fixed.get("phi", start.get("phi", theta_min - 1.0))),
            "ln_ell": math.log(fixed.get("ell", start.get("ell", 1.0))),
            "m": mu_to_m(fixed.get("mu", start.get("mu", 1.0)), tau)}
    base["phi"] = min(max(base["phi"], lo_x["phi"]), hi_x["phi"])
    memo, warm = {}, {"v": dict(base) if start else None}

    def inner_fit(m):
        m = float(m)
        if m in memo:
            return memo[m]
        candidates = [] if warm["v"] is None else [dict(warm["v"], m=m)]
        if "phi" in inner:
            for off in PHI_OFFSETS_DEG:
                phi = math.radians(theta_min - off)
                if lo_x["phi"] < phi < hi_x["phi"]:
                    candidates.append(dict(base, phi=phi, m=m))
        else:
            candidates.append(dict(base, m=m))
        scored = []
        for c in candidates:
            c = project_ell(c)
            if c is not None:
                r = residuals(c)
                if np.all(np.isfinite(r)):
                    scored.append((float(r @ r), c))
        if not scored:
            memo[m] = (math.inf, None, False, "no start keeps every angle above Φ")
            return memo[m]
        v, cost, ok, msg = solve(inner, min(scored, key=lambda s: s[0])[1])
        memo[m] = (cost, v, ok, msg)
        warm["v"] = v
        return memo[m]

    n = theta.size
    dof = n - len(free)
    if "mu" in fixed:
        m_fixed = mu_to_m(fixed["mu"], tau)
        cost, v, ok, msg = inner_fit(m_fixed)
        prof = None
        limit = ("mu->0" if fixed["mu"] == 0 else "mu->inf" if math.isinf(fixed["mu"])
                 else None)
        interval_m = (m_fixed, m_fixed)
    else:
        def refine(m0):
            c0, v0, _, _ = inner_fit(m0)
            if v0 is None:
                return m0, math.inf
            v1, c1, ok1, _ = solve(inner + ["m"], dict(v0, m=m0 if start.get("mu") is None
                                                       else mu_to_m(start["mu"], tau)))
            if not ok1:
                return m0, math.inf
            warm["v"] = v1  # the inner fit at the refined m starts from this point
            return v1["m"], c1

        pre = [inner_fit(m) for m in np.linspace(*m_bounds, 3)]
        c_ref = min(p[0] for p in pre)
        if not math.isfinite(c_ref):
            raise InputError("no Coulomb angle within the bounds keeps every data angle in "
                             "the flowing region; widen --bounds for phi")
        if weighted:
            delta = CHI2_1_95
        elif dof > 0:
            # Unknown σ: the F-test form of the likelihood ratio, s² estimated by RSS/dof.
            def delta(cost_best):
                return cost_best * float(fdtri(1, dof, LEVEL)) / dof
        else:
            delta = math.inf
        tie = float(np.sum(w * w)) * COST_ROUNDING ** 2
        prof = profile_mu(lambda m: inner_fit(m)[0], delta, m_bounds, refine, tie)
        cost, v, ok, msg = inner_fit(prof.m_best)
        limit, interval_m = prof.limit, prof.interval_m
    if v is None:
        raise InputError("no start within the bounds keeps every data angle above the "
                         "Coulomb angle; widen --bounds for phi")
    return _finish(v, cost, ok, msg, theta, log_data, w, tau, weighted, dof, free, fixed,
                   limit, interval_m, prof, counter["nfev"], bnd)


def _residuals(theta, log_data, w, tau, v):
    return w * (log_hstop_model(theta, v["phi"], math.exp(v["ln_ell"]),
                                m_to_mu(v["m"], tau)) - log_data)


def _solve(theta, log_data, w, tau, coords, base, box):
    """least_squares over ``coords`` (of phi, ln_ell, m) from ``base``; ``box`` holds
    the lower and upper bounds of phi and ln_ell and the m bounds."""
    lo_x, hi_x, m_bounds = box
    idx = [("phi", "ln_ell", "m").index(c) for c in coords]

    def unpack(x):
        v = dict(base)
        v.update(zip(coords, x))
        return v

    def fun(x):
        r = _residuals(theta, log_data, w, tau, unpack(x))
        # A step past Φ gives inf residuals, which 'trf' rejects (shrinks its region).
        return r if np.all(np.isfinite(r)) else np.full(r.shape, np.inf)

    def jac(x):
        v = unpack(x)
        _, j = log_hstop_model(theta, v["phi"], math.exp(v["ln_ell"]),
                               m_to_mu(v["m"], tau), jacobian=True, tan_ref=tau)
        return w[:, None] * j[:, idx]

    if not coords:
        return base, float(np.sum(_residuals(theta, log_data, w, tau, base) ** 2)), True, \
            "nothing free", 0
    lo = np.array([lo_x.get(c, m_bounds[0]) for c in coords])
    hi = np.array([hi_x.get(c, m_bounds[1]) for c in coords])
    x0 = np.array([base[c] for c in coords])
    pad = 1e-9 * np.maximum(np.where(np.isfinite(hi - lo), hi - lo, 1.0), 1e-300)
    x0 = np.minimum(np.maximum(x0, lo + pad), hi - pad)
    sol = least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", x_scale="jac",
                        ftol=TOL, xtol=TOL, gtol=TOL, max_nfev=MAX_NFEV)
    return unpack(sol.x), float(2.0 * sol.cost), sol.status > 0, str(sol.message), \
        int(sol.nfev)


def loo_log_predictions(fit: "IdentifiableFit", log_data):
    """ln H_stop at each data angle from a refit without that point (shape (n,)),
    started at the full-data optimum over the same free coordinates."""
    coords = fit.coordinates
    base = {"phi": fit.coulomb_angle_rad, "ln_ell": math.log(fit.ell),
            "m": mu_to_m(fit.mu, fit.tan_ref)}
    b = fit.bounds
    box = ({"phi": math.radians(b["phi"][0]), "ln_ell": _log(b["ell"][0])},
           {"phi": math.radians(b["phi"][1]), "ln_ell": _log(b["ell"][1])},
           (mu_to_m(b["mu"][0], fit.tan_ref), mu_to_m(b["mu"][1], fit.tan_ref)))
    lo = np.array([box[0].get(c, box[2][0]) for c in coords])
    hi = np.array([box[1].get(c, box[2][1]) for c in coords])
    idx = [("phi", "ln_ell", "m").index(c) for c in coords]
    out = np.empty(fit.n_points)
    keep = np.ones(fit.n_points, dtype=bool)

    def values(x):
        v = dict(base)
        v.update(zip(coords, x))
        return v["phi"], math.exp(v["ln_ell"]), m_to_mu(v["m"], fit.tan_ref)

    for i in range(fit.n_points):
        keep[i] = False
        th, ld, w = fit.theta_rad[keep], log_data[keep], fit.weights[keep]

        def fun(x):
            return w * (log_hstop_model(th, *values(x)) - ld)

        def jac(x):
            return w[:, None] * log_hstop_model(th, *values(x), jacobian=True,
                                                tan_ref=fit.tan_ref)[1][:, idx]

        x, _ = small_least_squares(fun, jac, [base[c] for c in coords], lo, hi)
        keep[i] = True
        out[i] = log_hstop_model(fit.theta_rad[i:i + 1], *values(x))[0]
    return out


def _log(x):
    return math.log(x) if x > 0 else -math.inf if x == 0 else math.inf


def _bounds(bounds, theta_min):
    out = {"phi": (PHI_MIN_DEG, theta_min), "ell": (0.0, math.inf), "mu": (0.0, math.inf)}
    for name, (a, b) in bounds.items():
        if name not in NAMES:
            _check({name: 1.0}, "--bounds")
        a, b = float(a), float(b)
        if not (0 <= a < b) or math.isnan(b):
            raise InputError(f"--bounds {name}: need 0 ≤ lo < hi, got {a:g}:{b:g}")
        if name == "ell" and (a > ELL_RANGE[1] or (math.isfinite(b) and b < ELL_RANGE[0])):
            raise InputError(f"--bounds ell={a:g}:{b:g} lies outside the usable range "
                             f"[{ELL_RANGE[0]:g}, {ELL_RANGE[1]:g}] (data units)")
        if name == "phi":
            if a >= theta_min:
                raise InputError(f"--bounds phi={a:g}:{b:g} lies at or above the smallest "
                                 f"data angle {theta_min:g}°; Φ must be below it")
            a, b = max(a, PHI_MIN_DEG), min(b, theta_min)
        out[name] = (a, b)
    return out


def _finish(v, cost, ok, msg, theta, log_data, w, tau, weighted, dof, free, fixed, limit,
            interval_m, prof, nfev, bnd):
    phi, ell, m = v["phi"], math.exp(v["ln_ell"]), v["m"]
    mu = 0.0 if limit == "mu->0" else math.inf if limit == "mu->inf" else m_to_mu(m, tau)
    log_h, jac = log_hstop_model(theta, phi, ell, mu, jacobian=True, tan_ref=tau)
    residuals = log_h - log_data
    coords = tuple(c for c, n in (("phi", "phi"), ("ln_ell", "ell"), ("m", "mu"))
                   if n in free)
    cov_coords = tuple(c for c in coords if not (c == "m" and limit is not None))
    idx = {"phi": 0, "ln_ell": 1, "m": 2}
    wj = w[:, None] * jac
    scale = 1.0 if weighted else (cost / dof if dof > 0 else math.nan)
    cov = _inverse(wj[:, [idx[c] for c in cov_coords]]) * scale
    # Scaled columns (relative change for Φ and ℓ, absolute for m ∈ [0, 1]).
    # At a μ limit ∂ln H/∂m = 0 exactly: the number is that of the coordinates left.
    scaled = wj[:, [idx[c] for c in cov_coords]].copy()
    if "phi" in cov_coords:
        scaled[:, 0] *= phi
    sv = np.linalg.svd(scaled, compute_uv=False) if scaled.size else np.array([1.0])
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.sqrt(np.diag(cov))
        corr = cov / np.outer(d, d)
    se = dict(zip(cov_coords, np.sqrt(np.maximum(np.diag(cov), 0.0))))
    report = IdentifiableReport(
        coulomb_angle_deg=math.degrees(phi),
        coulomb_angle_stderr_deg=(math.degrees(float(se["phi"])) if "phi" in se else 0.0),
        ell=ell, ell_stderr=(ell * float(se["ln_ell"]) if "ln_ell" in se else 0.0),
        mu=None if limit is not None else mu,
        mu_interval=(m_to_mu(interval_m[0], tau), m_to_mu(interval_m[1], tau)),
        limit=limit, level=LEVEL, fixed=dict(fixed), at_bound=_at_bound(v, bnd, free))
    return IdentifiableFit(report, phi, ell, mu, tau, theta, residuals, w,
                           float(np.sum((w * residuals) ** 2)), dof, weighted, cov,
                           cov_coords, corr, coords, cond, bool(ok), msg, nfev, prof, bnd)


def _at_bound(v, bnd, free):
    """Which of Φ, ℓ ended on a bound (relative 1e-8: least_squares stops there)."""
    out = {}
    for name, x in (("phi", math.degrees(v["phi"])), ("ell", math.exp(v["ln_ell"]))):
        if name not in free:
            continue
        lo, hi = bnd[name]
        if x <= lo * (1 + 1e-8) and lo > 0:
            out[name] = "lower"
        elif math.isfinite(hi) and x >= hi * (1 - 1e-8):
            out[name] = "upper"
    return out


def _inverse(j):
    """(JᵀJ)⁻¹ by SVD; NaN where J is rank-deficient."""
    if j.shape[1] == 0:
        return np.zeros((0, 0))
    _, s, vt = np.linalg.svd(j, full_matrices=False)
    if s[-1] <= s[0] * 1e-14:
        return np.full((j.shape[1],) * 2, math.nan)
    return (vt.T / s ** 2) @ vt
