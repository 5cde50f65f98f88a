"""Leave-one-out predictions and log-H Jacobians of a fitted comparison model (for the
model comparison's LOO misfit and leverages).
"""

from __future__ import annotations

import numpy as np

from stzgran.analysis.fitting.models import BUILDERS
from stzgran.analysis.fitting.result import FitResult
from stzgran.analysis.fitting.transforms import from_x, to_x, usable, x_bounds

def loo_log_predictions(result: FitResult, theta_deg, hstop, weights=None):
    """ln H at each data angle from a refit of the comparison model without that point,
    started at ``result``'s optimum within its bounds; shape (n,)."""
    from stzgran.solvers.small_lsq import small_least_squares

    theta = np.asarray(theta_deg, dtype=float)
    log_data = np.log(np.asarray(hstop, dtype=float))
    w = np.ones_like(log_data) if weights is None else np.asarray(weights, dtype=float)
    names = result.names
    lo, hi = x_bounds(BUILDERS[result.model](theta), names, result.bounds)
    x0 = to_x(BUILDERS[result.model](theta), names, result.values)
    out = np.empty(theta.size)
    keep = np.ones(theta.size, dtype=bool)
    for i in range(theta.size):
        keep[i] = False
        model = BUILDERS[result.model](theta[keep])
        cols = [model.names.index(n) for n in names]
        ld, wk = log_data[keep], w[keep]

        def fun(x):
            values = from_x(model, names, x, {})
            if not usable(values):
                return np.full(ld.shape, np.inf)
            return wk * (model.log_h(values) - ld)

        def jac(x):
            values = from_x(model, names, x, {})
            j = model.dlog_h(values)[:, cols].copy()
            for k, n in enumerate(names):
                if n not in model.log_params:
                    j[:, k] /= values[n]
            return wk[:, None] * j

        x, _, _ = small_least_squares(fun, jac, x0, lo, hi)
        keep[i] = True
        one = BUILDERS[result.model](theta[i:i + 1])
        out[i] = float(one.log_h(from_x(one, names, x, {}))[0])
    return out


def log_h_jacobian(result: FitResult, theta_deg):
    """∂ ln H/∂x of a comparison model at ``theta_deg`` over its free parameters (x = ln p
    or p), shape (n, p); for leverages (invariant to column scaling)."""
    model = BUILDERS[result.model](np.asarray(theta_deg, dtype=float))
    return model.dlog_h(result.values)[:, [model.names.index(k) for k in result.names]]
