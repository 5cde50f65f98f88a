"""Armijo backtracking for the damped Newton iterations of the steady solvers.

Both the banded finite-difference Newton (:mod:`stzgran.solvers.steady.system`) and the
dense spectral one (:mod:`stzgran.solvers.steady.spectral`) take a step dx from x and
halve its damping λ until the squared residual has decreased sufficiently.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

#: Sufficient-decrease constant of the Armijo backtracking line search.
ARMIJO = 1e-4
#: Smallest damping factor tried before the line search gives up.
MIN_DAMPING = 2.0 ** -30


def backtrack(residual: Callable[[np.ndarray], np.ndarray], x: np.ndarray, dx: np.ndarray,
              F: np.ndarray, lam: float, merit_floor: float = 0.0):
    """The first damping λ, λ/2, λ/4, … with |F(x + λ dx)|² ≤ (1 − 2 ARMIJO λ) |F(x)|².

    Parameters
    ----------
    residual : callable
        x ↦ F(x), arrays of one shape (n,).
    x, dx, F : ndarray, shape (n,)
        The iterate, the Newton step, and F(x).
    lam : float
        The first damping tried (at most 1: the step kept inside the unknowns' bounds).
    merit_floor : float
        A squared residual at or below this is accepted whatever the decrease (rounding).

    Returns
    -------
    (x_try, F_try, lam) or None
        The accepted point, its residual and damping; None when λ fell below MIN_DAMPING
        (a non-finite trial counts as no decrease).
    """
    merit = float(F @ F)
    while True:
        x_try = x + lam * dx
        F_try = residual(x_try)
        merit_try = float(F_try @ F_try)
        if np.isfinite(merit_try) and (merit_try <= (1.0 - 2.0 * ARMIJO * lam) * merit
                                       or merit_try <= merit_floor):
            return x_try, F_try, lam
        lam *= 0.5
        if lam < MIN_DAMPING:
            return None
