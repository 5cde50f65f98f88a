"""The exact H_stop methods: the closed form (``exact``) and the root finder on the exact
predicate (``exact-bisection``), and the rounding error every method inherits.

``"exact"``
    The closed form H_stop = (2ℓ/q) arctan(1/q), q = √(A − 1), A = γ tanθ tanh(μ tanθ)
    (:func:`stzgran.model.stz.hstop_exact`, derived there and in docs/model.md). Accurate to
    rounding, so it meets every tolerance: it is the default.
``"exact-bisection"``
    A check of the closed form: the bracketing root finder on f(H) = A κ1(H) − 1 with the
    exact kernel eigenvalue κ1 (:func:`stzgran.model.stz.kernel_principal_eigenvalue`).

Both need numpy only (no scipy beyond what :mod:`stzgran.model.stz` loads).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from stzgran.thresholds.result import ErrorPart, HstopResult, from_root
from stzgran.model.stz import hstop_exact, kernel_principal_eigenvalue, linear_gain
from stzgran.parameters import STZParameters
from stzgran.solvers import roots
from stzgran.status import Status

#: Rounding-error multiplier of the closed form's error estimate: tan, tanh, sqrt, arctan
#: and the division each add about one ulp; the cancellation in A − 1 is counted apart.
CLOSED_FORM_ULPS = 8


def rounding_error(theta: float, params: STZParameters) -> float:
    """Relative rounding error of H_stop computed from A = γ tanθ tanh(μ tanθ) in doubles.

    Every method evaluates A in double precision, so this is a floor of every method's
    error estimate. |d ln H / d ln(A − 1)| ≤ 1 (docs/hstop.md), so the relative error of A − 1
    bounds that of H. It has two sources: the cancellation in A − 1 (ε·A/(A − 1)), and
    the degree-to-radian conversion, whose one-ulp error in θ is amplified by
    d ln tanθ / dθ = 1/(sinθ cosθ) (573 at 89.9°) and by d ln A / d ln tanθ ≤ 2
    (measured: without this term the closed form missed its estimate by up to 14× at
    89.9°, benchmarks/hstop_coverage.py).

    Parameters
    ----------
    theta : float
        Inclination (degrees), above the Coulomb angle (A > 1).
    params : STZParameters

    Returns
    -------
    float
        Relative error bound (dimensionless).
    """
    rad = math.radians(theta)
    gain = float(linear_gain(math.tan(rad), params))
    eps = np.finfo(float).eps
    angle = eps * rad / (math.sin(rad) * math.cos(rad))
    return float(CLOSED_FORM_ULPS * eps + (2 * eps + 2 * angle) * gain / (gain - 1.0))


def rounding_part(theta: float, params: STZParameters) -> ErrorPart:
    """:func:`rounding_error` as a term of a root's error estimate (no N lowers it)."""
    return ErrorPart("rounding of A(θ)", rounding_error(theta, params))


def closed_form_hstop(theta: float, params: STZParameters, **_settings) -> HstopResult:
    """The ``exact`` method at one angle above Φ: the closed form, bracketed by its
    rounding error (the sweep's other settings do not apply and are ignored)."""
    h = float(hstop_exact(theta, params))
    err = rounding_error(theta, params)
    return HstopResult(theta, h, Status.CLOSED_FORM, "exact", h * (1.0 - err),
                       h * (1.0 + err), err, 0, 0, "closed form (2ℓ/q) arctan(1/q)")


def exact_predicate(gain: float, ell: float) -> Callable[[float], float]:
    """f(H) = A κ1(H) − 1 with the exact kernel eigenvalue (A = ``gain``; ℓ = ``ell``)."""
    def f(H):
        return gain * kernel_principal_eigenvalue(H, ell) - 1.0
    return f


def bisection_hstop(theta: float, params: STZParameters, *, excess: float, rtol: float,
                    start: float, root_method: str, **_settings) -> HstopResult:
    """The ``exact-bisection`` method at one angle above Φ.

    Parameters
    ----------
    theta : float
        Inclination (degrees).
    params : STZParameters
    excess : float
        A − 1 > 0 at this angle.
    rtol : float
        Tolerance on the estimated relative error: the root finder shrinks its bracket
        to it, and a result whose estimate (bracket plus rounding) exceeds it has status
        ``tolerance-not-met``.
    start : float
        Starting height of the bracket search (unit of ℓ).
    root_method : {"itp", "bisect"}
    """
    root = roots.find_threshold(exact_predicate(excess + 1.0, params.ell), start, rtol,
                                method=root_method)
    return from_root(theta, "exact-bisection", root, rtol=rtol,
                     parts=(rounding_part(theta, params),))
