"""A bare Levenberg–Marquardt for tiny bounded least-squares problems (p ≤ 3 unknowns).

Used for the leave-one-out refits of ``stzgran fit``: each starts next to its optimum (the
full-data fit), so a handful of damped Gauss–Newton steps converge, and the per-call
overhead of :func:`scipy.optimize.least_squares` (~0.3 ms per iteration) would dominate.
Bounds are kept by projecting each trial point onto the box; a trial point with
non-finite residuals (e.g. past the model's yield angle) counts as a worse cost, which
raises the damping, as ``least_squares`` ('trf') does by shrinking its trust region.
"""

from __future__ import annotations

import numpy as np

#: Relative decrease of the cost, and relative step, below which the iteration stops:
#: as the main fits' 1e-12 tolerances.
TOL = 1e-12
MAX_ITER = 100
#: Damping: start, factors on success and failure, and the value beyond which no step
#: can lower the cost any more (the point is a minimum to rounding).
LAMBDA0, LAMBDA_DOWN, LAMBDA_UP, LAMBDA_MAX = 1e-3, 1.0 / 3.0, 10.0, 1e8


def small_least_squares(fun, jac, x0, lo, hi):
    """Minimise Σ fun(x)² over lo ≤ x ≤ hi from x0.

    Parameters
    ----------
    fun : callable
        x (shape (p,)) → residuals, shape (n,).
    jac : callable
        x → ∂fun/∂x, shape (n, p).
    x0, lo, hi : array_like, shape (p,)

    Returns
    -------
    x : ndarray, shape (p,)
    cost : float
        Σ fun(x)² at the returned x.
    """
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    x = np.clip(np.asarray(x0, dtype=float), lo, hi)
    r = fun(x)
    cost = float(r @ r) if np.all(np.isfinite(r)) else np.inf
    lam = LAMBDA0
    for _ in range(MAX_ITER):
        j = jac(x)
        a = j.T @ j
        g = j.T @ r
        scale = np.diag(a).copy()
        scale[scale <= 0] = 1.0
        while True:
            try:
                step = np.linalg.solve(a + lam * np.diag(scale), -g)
            except np.linalg.LinAlgError:
                step = np.zeros_like(x)
            if np.linalg.norm(step) <= TOL * (np.linalg.norm(x) + TOL):
                return x, cost
            xn = np.clip(x + step, lo, hi)
            rn = fun(xn)
            cn = float(rn @ rn) if np.all(np.isfinite(rn)) else np.inf
            if cn < cost:
                break
            lam *= LAMBDA_UP
            if lam > LAMBDA_MAX:
                return x, cost
        moved = np.linalg.norm(xn - x) <= TOL * (np.linalg.norm(x) + TOL)
        small = cost - cn <= TOL * cost
        x, r, cost = xn, rn, cn
        lam = max(lam * LAMBDA_DOWN, 1e-15)
        if moved or small:
            break
    return x, cost
