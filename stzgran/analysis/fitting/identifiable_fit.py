"""Least-squares fit of an H_stop(θ) table in the identifiable coordinates (Φ, ℓ, μ).

The result (:class:`IdentifiableFit`, with its band and leave-one-out predictions) is
in :mod:`stzgran.analysis.fitting.identifiable_result`.

The misfit is that of every model ``stzgran fit`` compares: r_i = ln(H_model/H_data),
weighted by 1/σ_ln,i = H_i/σ_i when absolute uncertainties σ_i of H_stop are given
(then the cost is χ² = Σ (r_i/σ_ln,i)²), unweighted otherwise (cost = Σ r_i²).

Coordinates: Φ (radians), ln ℓ, and m = μτ/(1 + μτ) ∈ [0, 1] with τ = tan θ_min (see
:mod:`stzgran.analysis.fitting.identifiable`). The fit is a profile over m: at each m of a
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

import numpy as np
from scipy.optimize import least_squares
from scipy.special import fdtri

from stzgran.errors import InputError
from stzgran.analysis.fitting.identifiable import (PROFILE_POINTS, log_hstop_model, m_to_mu,
                                           mu_to_m, profile_mu)
from stzgran.analysis.fitting.identifiable_result import (LEVEL, IdentifiableFit, finish,
                                                  log_or_inf, loo_log_predictions)
from stzgran.solvers.small_lsq import small_least_squares

__all__ = ["fit_identifiable", "IdentifiableFit", "loo_log_predictions", "NAMES"]

#: Names --fix, --start and --bounds accept: Φ in degrees, ℓ, μ (0 and inf allowed).
NAMES = ("phi", "ell", "mu")
#: χ²₁ 95 % point: the profile-likelihood threshold with known σ.
CHI2_1_95 = 3.841458820694124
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
#: Σ w² · this² are a tie (see :func:`stzgran.analysis.fitting.identifiable.profile_mu`).
COST_ROUNDING = 1e-14
#: Default lower bound of Φ (degrees): tan Φ must stay positive.
PHI_MIN_DEG = 1e-3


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
    lo_x = {"phi": math.radians(bnd["phi"][0]), "ln_ell": log_or_inf(bnd["ell"][0])}
    hi_x = {"phi": math.radians(bnd["phi"][1]), "ln_ell": log_or_inf(bnd["ell"][1])}
    m_bounds = (mu_to_m(bnd["mu"][0], tau), mu_to_m(bnd["mu"][1], tau))
    if "mu" not in fixed and not m_bounds[0] < m_bounds[1]:
        raise InputError(f"--bounds mu={bnd['mu'][0]:g}:{bnd['mu'][1]:g} is empty in double "
                         "precision (μ tan θ beyond ~1e16 is the μ → ∞ limit); use "
                         "--fix mu=inf for that limit")
    counter = {"nfev": 0}

    def residuals(v):
        return _residuals(theta, log_data, w, tau, v)

    def solve(coords, base, fast=False):
        v, cost, ok, msg, nfev = _solve(theta, log_data, w, tau, coords, base,
                                        (lo_x, hi_x, m_bounds), fast)
        counter["nfev"] += nfev
        return v, cost, ok, msg

    base = {"phi": math.radians(fixed.get("phi", start.get("phi", theta_min - 1.0))),
            "ln_ell": math.log(fixed.get("ell", start.get("ell", 1.0))),
            "m": mu_to_m(fixed.get("mu", start.get("mu", 1.0)), tau)}
    base["phi"] = min(max(base["phi"], lo_x["phi"]), hi_x["phi"])
    memo, warm = {}, {"v": dict(base) if start else None}
    scan = set(np.linspace(*m_bounds, PROFILE_POINTS).tolist())

    def inner_fit(m):
        m = float(m)
        if m in memo:
            return memo[m]
        def screen():
            out = []
            for off in PHI_OFFSETS_DEG:
                phi = math.radians(theta_min - off)
                if lo_x["phi"] < phi < hi_x["phi"]:
                    out.append(dict(base, phi=phi, m=m))
            return out

        def scored_of(candidates):
            scored = []
            for c in candidates:
                r = residuals(c)
                if not np.all(np.isfinite(r)):
                    continue
                if "ln_ell" in inner:
                    # ln H = ln ℓ + f: the optimal shift of ln ℓ is −Σw r/Σw², closed form.
                    shift = -float(np.sum(w * r) / np.sum(w * w))
                    new = min(max(c["ln_ell"] + shift, lo_x["ln_ell"]), hi_x["ln_ell"])
                    r = r + w * (new - c["ln_ell"])
                    c = dict(c, ln_ell=new)
                scored.append((float(np.einsum("i,i->", r, r)), c))
            return scored

        candidates = [] if warm["v"] is None else [dict(warm["v"], m=m)]
        # The Φ screen guards the scan's points against a wrong basin; the refinement's
        # points (Brent, interval ends) lie next to a solved one and start from it.
        screened = "phi" in inner and (warm["v"] is None or m in scan)
        if screened:
            candidates += screen()
        elif not candidates:
            candidates.append(dict(base, m=m))
        scored = scored_of(candidates)
        if not scored and "phi" in inner and not screened:
            scored = scored_of(screen())
        if not scored:
            memo[m] = (math.inf, None, False, "no start keeps every angle above Φ")
            return memo[m]
        v, cost, ok, msg = solve(inner, min(scored, key=lambda s: s[0])[1], fast=True)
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
    if v is not None:
        # Polish the optimum with scipy's 'trf' for its convergence status.
        v2, c2, ok, msg = solve(inner, v)
        if c2 <= cost:
            v, cost = v2, c2
    if v is None:
        raise InputError("no start within the bounds keeps every data angle above the "
                         "Coulomb angle; widen --bounds for phi")
    return finish(v, cost, ok, msg, theta, log_data, w, tau, weighted, dof, free, fixed,
                   limit, interval_m, prof, counter["nfev"], bnd)


def _residuals(theta, log_data, w, tau, v):
    return w * (log_hstop_model(theta, v["phi"], math.exp(v["ln_ell"]),
                                m_to_mu(v["m"], tau)) - log_data)


def _solve(theta, log_data, w, tau, coords, base, box, fast=False):
    """least_squares over ``coords`` (of phi, ln_ell, m) from ``base``; ``box`` holds
    the lower and upper bounds of phi and ln_ell and the m bounds. ``fast``: the bare
    Levenberg–Marquardt of :mod:`stzgran.solvers.small_lsq` instead of scipy's 'trf'
    (same tolerance, a tenth of the overhead; for the profile's many inner fits)."""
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
    if fast:
        x, cost, nfev = small_least_squares(fun, jac, x0, lo, hi)
        return unpack(x), float(cost), bool(np.isfinite(cost)), "small_least_squares", nfev
    sol = least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", x_scale="jac",
                        ftol=TOL, xtol=TOL, gtol=TOL, max_nfev=MAX_NFEV)
    return unpack(sol.x), float(2.0 * sol.cost), sol.status > 0, str(sol.message), \
        int(sol.nfev)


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


