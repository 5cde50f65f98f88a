"""A bare Levenberg–Marquardt for tiny bounded least-squares problems (p ≤ 3 unknowns).

Used for the many small refits of ``stzgran fit`` (the inner fits of the μ profile, the
leave-one-out refits): each starts close to its optimum, so a handful of damped
Gauss–Newton steps converge, and the per-iteration overhead of
:func:`scipy.optimize.least_squares` (~0.3 ms) would dominate their cost.
Bounds are kept by projecting each trial point onto the box, and a coordinate on its
bound whose gradient points outwards is held there (an active set); a trial point with
non-finite residuals (e.g. past the model's yield angle) counts as a worse cost, which
raises the damping, as ``least_squares`` ('trf') does by shrinking its trust region.
"""

from __future__ import annotations

import math

import numpy as np

#: Relative decrease of the cost, and relative step, below which the iteration stops:
#: as the main fits' 1e-12 tolerances.
TOL = 1e-12
#: Cosine between the residual vector and each Jacobian column at convergence (it is 0 at
#: the minimum; rounding leaves ~1e-14).
GTOL = 1e-10
MAX_ITER = 100
#: Damping: start, factors on success and failure, and the value beyond which no step
#: can lower the cost any more (the point is a minimum to rounding).
LAMBDA0, LAMBDA_DOWN, LAMBDA_UP, LAMBDA_MAX = 1e-3, 1.0 / 3.0, 10.0, 1e8


def _sq(r) -> float:
    # einsum, not BLAS: on a loaded machine a threaded BLAS call on n ~ 1e4 waits for
    # busy cores (measured 100× slower than single-threaded); p ≤ 3 needs no BLAS.
    return float(np.einsum("i,i->", r, r))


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
    nfev : int
        Evaluations of ``fun``.
    """
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    x = np.clip(np.asarray(x0, dtype=float), lo, hi)
    r = fun(x)
    nfev = 1
    cost = _sq(r) if np.all(np.isfinite(r)) else np.inf
    lam = LAMBDA0
    for _ in range(MAX_ITER):
        j = jac(x)
        a = np.einsum("ij,ik->jk", j, j)
        g = np.einsum("ij,i->j", j, r)
        # Converged when the residual is orthogonal to every free column (cosine below
        # GTOL); a column pushing against its bound does not count.
        free = ~(((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0)))
        norms = np.sqrt(np.diag(a)) * math.sqrt(max(cost, 1e-300))
        with np.errstate(divide="ignore", invalid="ignore"):
            cosine = np.where(norms > 0, np.abs(g) / norms, 0.0)
        if not np.any(free) or np.max(cosine[free]) <= GTOL:
            break
        scale = np.diag(a).copy()
        scale[scale <= 0] = 1.0
        idx = np.flatnonzero(free)  # coordinates held at a bound take no step
        sub = np.ix_(idx, idx)
        while True:
            step = np.zeros_like(x)
            try:
                step[idx] = np.linalg.solve(a[sub] + lam * np.diag(scale[idx]), -g[idx])
            except np.linalg.LinAlgError:
                pass
            if np.linalg.norm(step) <= TOL * (np.linalg.norm(x) + TOL):
                return x, cost, nfev
            xn = np.clip(x + step, lo, hi)
            rn = fun(xn)
            nfev += 1
            cn = _sq(rn) if np.all(np.isfinite(rn)) else np.inf
            if cn < cost:
                break
            lam *= LAMBDA_UP
            if lam > LAMBDA_MAX:
                return x, cost, nfev
        # A tiny relative decrease ends the iteration only after a near-Gauss–Newton
        # step (small damping): a heavily damped step can decrease little far from the
        # minimum.
        small = cost - cn <= TOL * cost and lam <= LAMBDA0
        x, r, cost = xn, rn, cn
        lam = max(lam * LAMBDA_DOWN, 1e-15)
        if small:
            break
    return x, cost, nfev
