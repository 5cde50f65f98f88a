"""The fit's coordinates: parameters that must be positive are fitted as x = ln p (their
bounds become box bounds on ln p, so a step can never make them negative), angles and
friction coefficients as x = p.
"""

from __future__ import annotations

import math

import numpy as np

#: Relative margin kept between a start and its bounds (least_squares needs x0 inside).
_BOUND_MARGIN = 1e-9


def to_x(model, names, values):
    """The fit coordinates of ``values`` over the free ``names``, shape (p,)."""
    return np.array([math.log(values[n]) if n in model.log_params else values[n]
                     for n in names])


def from_x(model, names, x, fixed):
    """Every parameter of ``model`` (dict, in ``model.names`` order) from the fit
    coordinates ``x`` (shape (p,)) of ``names`` and the ``fixed`` values."""
    values = dict(fixed)
    for n, xi in zip(names, x):
        values[n] = math.exp(xi) if n in model.log_params else float(xi)
    return {n: values[n] for n in model.names}


def x_bounds(model, names, bounds):
    """Box bounds (lo, hi), each shape (p,), in the fit coordinates of ``names`` from
    ``bounds`` (name → (lo, hi) on p; lo = 0 becomes −∞ on ln p)."""
    lo, hi = [], []
    for n in names:
        a, b = bounds[n]
        if n in model.log_params:
            lo.append(math.log(a) if a > 0 else -np.inf)
            hi.append(math.log(b) if b < np.inf else np.inf)
        else:
            lo.append(a)
            hi.append(b)
    return np.array(lo), np.array(hi)


def inside(x, lo, hi):
    """x moved strictly inside [lo, hi] (least_squares rejects a start on a bound)."""
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    pad = _BOUND_MARGIN * np.maximum(span, 1.0)
    return np.minimum(np.maximum(x, lo + pad), hi - pad)


def usable(values) -> bool:
    """Every value finite and positive (a step that leaves that gives infinite
    residuals, which the trust region rejects)."""
    return all(math.isfinite(v) and v > 0 for v in values.values())
