"""The result of an STZ fit in (Φ, ℓ, μ): report, covariance, band, leave-one-out.

See :mod:`stzgran.analysis.fitting.identifiable_fit` for the fit and
:mod:`stzgran.analysis.fitting.identifiable` for the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.special import gammaincc, stdtrit

from stzgran.analysis.fitting.identifiable import (IdentifiableReport, build_report, log_hstop_model,
                                           m_to_mu, mu_to_m)
from stzgran.solvers.small_lsq import small_least_squares

#: Confidence level of the band and of μ's interval.
LEVEL = 0.95
#: Two-sided 95 % normal quantile (band with known σ).
Z_975 = 1.959963984540054
BAND_METHOD = ("delta method on ln H_stop: ln H ± t(0.975, n−p) √(g C gᵀ), C the "
               "covariance of the free coordinates (Φ, ln ℓ, and m when the optimum is "
               "not a μ limit); with known σ, t → the normal 1.96 and C = (JᵀWJ)⁻¹")


@dataclass(frozen=True)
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
    ok : bool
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
    ok: bool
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
            "success": self.ok, "message": self.message, "nfev": self.nfev,
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "band_method": BAND_METHOD,
            "profile": (None if self.profile is None else
                        {"m": self.profile.grid_m, "cost": self.profile.grid_cost}),
        }


def loo_log_predictions(fit: "IdentifiableFit", log_data):
    """ln H_stop at each data angle from a refit without that point (shape (n,)),
    started at the full-data optimum over the same free coordinates."""
    coords = fit.coordinates
    base = {"phi": fit.coulomb_angle_rad, "ln_ell": math.log(fit.ell),
            "m": mu_to_m(fit.mu, fit.tan_ref)}
    b = fit.bounds
    box = ({"phi": math.radians(b["phi"][0]), "ln_ell": log_or_inf(b["ell"][0])},
           {"phi": math.radians(b["phi"][1]), "ln_ell": log_or_inf(b["ell"][1])},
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

        x, _, _ = small_least_squares(fun, jac, [base[c] for c in coords], lo, hi)
        keep[i] = True
        out[i] = log_hstop_model(fit.theta_rad[i:i + 1], *values(x))[0]
    return out


def log_or_inf(x):
    """ln x, with ln 0 = −inf and ln inf = inf (bounds)."""
    return math.log(x) if x > 0 else -math.inf if x == 0 else math.inf


def finish(v, cost, ok, msg, theta, log_data, w, tau, weighted, dof, free, fixed, limit,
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
    report = build_report(phi, float(se["phi"]) if "phi" in se else 0.0, ell,
                          ell * float(se["ln_ell"]) if "ln_ell" in se else 0.0,
                          mu_to_m(mu, tau), interval_m, limit, tau, LEVEL, fixed,
                          _at_bound(v, bnd, free))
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
