"""Models of H_stop(θ) compared on the same data with the same misfit.

Every entry is scored on the misfit its fit minimised: r_i = ln(H_model/H_data), weighted
by 1/σ_ln,i when σ is given. The table reports

* ``rms_log``: √(Σ r_i²/n) (unweighted, comparable across tables);
* ``aic`` = n ln(RSS/n) + 2p and ``bic`` = n ln(RSS/n) + p ln n (Gaussian scatter of
  ln H_stop with an unknown common variance; RSS = Σ r_i²), or χ² + 2p and χ² + p ln n
  with known σ (χ² = Σ (r_i/σ_ln,i)²); p is the number of parameters fitted (0 for a
  prediction);
* ``loo_rms_log``: RMS of the leave-one-out residuals, ln of the refit-without-point-i
  prediction over H_i. Exact refits (from the full-data optimum) up to
  :data:`LOO_EXACT_MAX` points; beyond, the one-step leverage form r_i/(1 − h_ii), h the
  hat matrix of the weighted Jacobian (exact for a linear model).

A model that fits a table to the rounding of its values was most likely the law the
table was sampled from: :func:`rounding_level` estimates that rounding from the digits
the values carry, and such entries say so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stzgran.model import empirical
from stzgran.analysis.fitting.laws import fit_empirical_law, fit_exponential_law, fit_ngf
from stzgran.analysis.fitting.loo import log_h_jacobian, loo_log_predictions as law_loo_predictions
from stzgran.analysis.fitting.identifiable_fit import IdentifiableFit, loo_log_predictions

#: Tables up to this many points get exact leave-one-out refits (each a few ms).
LOO_EXACT_MAX = 40
#: A model "fits to rounding" when its RMS is within this factor of the RMS rounding
#: error of ln H (a half unit in the last digit of each value): beyond 2 the residuals
#: are more than rounding.
ROUNDING_FACTOR = 2.0
#: Most decimals looked for when estimating a table's rounding.
MAX_DECIMALS = 12


@dataclass(frozen=True)
class ComparisonEntry:
    """One row of the comparison (see the module docstring for each score)."""

    key: str
    name: str
    n_params: int
    rms_log: float
    aic: float
    bic: float
    loo_rms_log: float
    loo_jammed: int
    chi2: float | None
    note: str | None
    parameters: dict
    loo_residuals: np.ndarray

    @property
    def n_points(self) -> int:
        return int(self.loo_residuals.size)

    @property
    def loo_rms_finite(self) -> float:
        """LOO RMS over the points the refit does not predict jammed (NaN if none)."""
        r = self.loo_residuals[np.isfinite(self.loo_residuals)]
        return float(np.sqrt(np.mean(r * r))) if r.size else math.nan

    def to_dict(self) -> dict:
        return {"name": self.name, "key": self.key, "n_params": self.n_params,
                "rms_log": self.rms_log, "aic": self.aic, "bic": self.bic,
                "loo_rms_log": self.loo_rms_log, "loo_jammed": self.loo_jammed,
                "loo_rms_log_finite": self.loo_rms_finite,
                "chi2": self.chi2, "note": self.note,
                "parameters": self.parameters}


def rounding_level(values) -> float:
    """RMS over the values of the largest rounding error of ln v, 0.5·10^(−k)/v, with k
    the fewest decimals that reproduce v (a float read from a CSV keeps them)."""
    v = np.asarray(values, dtype=float)
    k = np.full(v.shape, MAX_DECIMALS)
    for dec in range(MAX_DECIMALS, -1, -1):
        exact = np.abs(np.round(v, dec) - v) <= 1e-12 * np.abs(v)
        k = np.where(exact, dec, k)
    return float(np.sqrt(np.mean((0.5 * 10.0 ** (-k) / v) ** 2)))


def _scores(r, w, p, weighted, loo_r):
    n = r.size
    chi2 = float(np.sum((w * r) ** 2))
    rss = float(np.sum(r * r))
    with np.errstate(divide="ignore"):
        base = chi2 if weighted else n * math.log(rss / n) if rss > 0 else -math.inf
    return (float(np.sqrt(np.mean(r * r))), base + 2 * p, base + p * math.log(n),
            float(np.sqrt(np.mean(loo_r * loo_r))), int(np.sum(~np.isfinite(loo_r))),
            chi2 if weighted else None)


def _leverage_loo(r, w, jac):
    """r_i/(1 − h_ii) with h = WJ (JᵀW²J)⁻¹ JᵀW."""
    wj = w[:, None] * jac
    q, _ = np.linalg.qr(wj)
    h = np.sum(q * q, axis=1)
    with np.errstate(divide="ignore"):
        return r / (1.0 - h)


def compare_models(theta_deg, hstop, stz: IdentifiableFit, weights=None, d=None,
                   bead_unit=False, paper_params=None):
    """Fit and score STZ, NGF, the rational and the exponential laws; add predictions.

    Parameters
    ----------
    theta_deg, hstop : ndarray, shape (n,)
    stz : IdentifiableFit
        The STZ fit of the same data.
    weights : ndarray, shape (n,), optional
        1/σ_ln (weighted fit).
    d : float, optional
        Bead diameter in the data's length unit (NGF A per grain, and the published
        NGF calibration in that unit).
    bead_unit : bool
        H_stop is already in bead diameters (so d = 1 for the prediction).
    paper_params : STZParameters, optional
        The paper's values, scored as a prediction (lengths in bead diameters).

    Returns
    -------
    list of ComparisonEntry, dict of fitted comparison models (key → FitResult or None)
    """
    theta = np.asarray(theta_deg, dtype=float)
    h = np.asarray(hstop, dtype=float)
    log_data = np.log(h)
    n = theta.size
    weighted = weights is not None
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    rounding = rounding_level(h)
    entries, fits = [], {}

    def note_for(rms):
        if rms <= ROUNDING_FACTOR * rounding:
            return (f"fits the table to its rounding (RMS {rms:.2g} ≤ {ROUNDING_FACTOR:g} × "
                    f"the rounding level {rounding:.2g}): the table was most likely "
                    "sampled from this law")
        return None

    # STZ.
    if n <= LOO_EXACT_MAX:
        loo = loo_log_predictions(stz, log_data) - log_data
    else:
        _, jac = stz.log_h(theta, jacobian=True)
        cols = [("phi", "ln_ell", "m").index(c) for c in stz.cov_coordinates]
        loo = _leverage_loo(stz.residuals, w, jac[:, cols])
    rep = stz.report
    scores = _scores(stz.residuals, w, len(stz.coordinates), weighted, loo)
    entries.append(ComparisonEntry(
        "stz", "STZ (Φ, ℓ, μ)", len(stz.coordinates), *scores, note_for(scores[0]),
        {"coulomb_angle_deg": rep.coulomb_angle_deg, "ell": rep.ell, "mu": rep.mu_value},
        loo))

    for key, name, func, p in (
            ("ngf", "NGF (A·d, μs)", fit_ngf, 2),
            ("empirical_law", "Pouliquen rational (L, θ1, θ2)", fit_empirical_law, 3),
            ("exponential_law", "Pouliquen 1999 exp. (A·d, θ1, θ2)",
             fit_exponential_law, 3)):
        if n < p:
            fits[key] = None
            continue
        res = func(theta, h, weights=weights)
        fits[key] = res
        r = res.residuals
        if n <= LOO_EXACT_MAX:
            loo = law_loo_predictions(res, theta, h, weights) - log_data
        else:
            loo = _leverage_loo(r, w, log_h_jacobian(res, theta))
        scores = _scores(r, w, p, weighted, loo)
        params = dict(res.values)
        if d is not None and "A_d" in params:
            params["A_per_grain"] = params["A_d"] / d
        entries.append(ComparisonEntry(key, name, p, *scores, note_for(scores[0]), params,
                                       loo))

    unit = 1.0 if bead_unit else d
    for key, name, predict, params in _predictions(unit, paper_params):
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.log(predict(theta) / h)
        scores = _scores(r, w, 0, weighted, r)
        entries.append(ComparisonEntry(key, name, 0, *scores, None, params, r))
    return entries, fits


def _predictions(unit, paper_params):
    """Models with nothing fitted: the NGF's published calibration and the STZ paper."""
    out = []
    if unit is None:
        return out
    a, mu_s = empirical.NGF_GLASS_BEADS["A"], empirical.NGF_GLASS_BEADS["mu_s"]
    out.append(("ngf_published", f"NGF published (A = {a:g}, μs = {mu_s:g})",
                lambda t: empirical.ngf_hstop(t, a * unit, mu_s),
                {"A": a, "mu_s": mu_s, "A_d": a * unit,
                 "source": empirical.NGF_GLASS_BEADS_SOURCE}))
    if paper_params is not None:
        from stzgran.model.stz import hstop_exact

        p = paper_params.with_(ell=paper_params.ell * unit)
        out.append(("stz_paper",
                    f"STZ paper ({paper_params.gamma:g}, {paper_params.mu:g}, "
                    f"{paper_params.ell:g} d)",
                    lambda t: hstop_exact(t, p),
                    {"gamma": p.gamma, "mu": p.mu, "ell": p.ell}))
    return out
