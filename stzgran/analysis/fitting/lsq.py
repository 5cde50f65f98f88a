"""The least-squares core every closed-form model is fitted with: residuals
r_i = ln(H_model(θ_i)/H_data(θ_i)) minimised by :func:`scipy.optimize.least_squares`
(trust-region reflective, with bounds, analytic Jacobian) from each start; the best run
becomes a :class:`~stzgran.analysis.fitting.result.FitResult`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from stzgran.analysis.fitting.degeneracy import analyse_degeneracy
from stzgran.analysis.fitting.result import FitResult, covariance
from stzgran.analysis.fitting.transforms import from_x, inside, to_x, usable, x_bounds

#: Termination tolerances of least_squares (relative change of cost, of x, and the
#: scaled gradient). 1e-12 is far below any error that matters (parameters to ~1e-6
#: relative when well conditioned) and still well above rounding in the cost (~1e-16).
FTOL = XTOL = GTOL = 1e-12
#: Function-evaluation budget per start; a well-posed fit of 12 points takes 10–100.
MAX_NFEV = 2000


def _run_start(model, names, fixed, log_data, x0, lo, hi, w=1.0):
    """One least_squares run from ``x0`` (fit coordinates) within [lo, hi]."""
    def fun(x):
        values = from_x(model, names, x, fixed)
        if not usable(values):
            return np.full(log_data.shape, np.inf)
        return w * (model.log_h(values) - log_data)

    def jac(x):
        values = from_x(model, names, x, fixed)
        scaled = model.dlog_h(values)
        cols = [model.names.index(n) for n in names]
        # ∂r/∂x: x = ln p for log parameters (scaled column as is), x = p otherwise.
        j = scaled[:, cols].copy()
        for k, n in enumerate(names):
            if n not in model.log_params:
                j[:, k] /= values[n]
        return np.asarray(w * np.ones(log_data.shape))[:, None] * j

    return least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", x_scale="jac",
                         ftol=FTOL, xtol=XTOL, gtol=GTOL, max_nfev=MAX_NFEV)


def projected_scale(model, values, name, log_data):
    """Set the log-scale parameter ``name`` (a length, ln H = ln name + f) optimally."""
    r = model.log_h(values) - log_data
    v = dict(values)
    v[name] = v[name] * math.exp(-float(np.mean(r)))
    return v


def fit_model(model, theta, hstop, starts, fixed, bounds, weights=None) -> FitResult:
    """Fit ``model`` on ln H_stop from every start; the best converged run's result.

    Parameters
    ----------
    model : _Model
    theta, hstop : ndarray, shape (n,)
        Data angles (degrees) and H_stop.
    starts : list of dict
        Starting values (every parameter of ``model``).
    fixed : dict
        Parameters held at their values.
    bounds : dict
        name → (lo, hi) of the free parameters.
    weights : ndarray, shape (n,), optional
        1/σ of ln H_stop (then s = 1, the scale is known).
    """
    names = tuple(n for n in model.names if n not in fixed)
    log_data = np.log(hstop)
    w = np.ones_like(log_data) if weights is None else np.asarray(weights, dtype=float)
    lo, hi = x_bounds(model, names, bounds)
    runs = []
    for start in starts:
        x0 = inside(to_x(model, names, start), lo, hi)
        sol = _run_start(model, names, fixed, log_data, x0, lo, hi, w)
        runs.append((start, sol))
    _, best = min(runs, key=lambda r: (not r[1].status > 0, r[1].cost))
    values = from_x(model, names, best.x, fixed)
    residuals = model.log_h(values) - log_data
    n, p = residuals.size, len(names)
    dof = n - p
    wr = w * residuals
    # With weights 1/σ_ln the scale is known (s = 1); without, s² = RSS/(n − p).
    s = (1.0 if weights is not None else
         math.sqrt(float(wr @ wr) / dof) if dof > 0 else math.nan)
    scaled = w[:, None] * model.dlog_h(values)[:, [model.names.index(k) for k in names]]
    std, rel, corr = covariance(names, values, scaled, s)
    span = hi - lo
    at_bound = {}
    for k, nme in enumerate(names):
        tol = 1e-8 * (span[k] if np.isfinite(span[k]) else 1.0)
        if best.x[k] - lo[k] <= tol:
            at_bound[nme] = "lower"
        elif hi[k] - best.x[k] <= tol:
            at_bound[nme] = "upper"
    summaries = [{"start": st, "end": from_x(model, names, sol.x, fixed),
                  "rms": float(np.sqrt(2.0 * sol.cost / n)), "status": int(sol.status),
                  "nfev": int(sol.nfev)} for st, sol in runs]
    return FitResult(
        model=model.key, label=model.label, formula=model.formula, source=model.source,
        names=names, values=values, fixed=dict(fixed), std_errors=std,
        relative_std_errors=rel, correlation=corr, residuals=residuals,
        rms=float(np.sqrt(np.mean(residuals * residuals))), dof=dof, residual_std=s,
        status=int(best.status), message=str(best.message), nfev=int(best.nfev),
        njev=int(best.njev or 0), total_nfev=int(sum(sol.nfev for _, sol in runs)),
        at_bound=at_bound, bounds={k: tuple(bounds[k]) for k in names},
        degeneracy=analyse_degeneracy(names, values, scaled, s), starts=summaries)
