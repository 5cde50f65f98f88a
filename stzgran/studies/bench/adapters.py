"""One H_stop evaluation by one configuration, whatever the method, as one record.

Library calls only: :func:`~stzgran.thresholds.sweep.hstop_at` for the four production
methods, the predicates with ``richardson=False`` for the ``raw`` variants,
:func:`~stzgran.thresholds.fixed_point.baseline_hstop` and
:func:`~stzgran.thresholds.dynamic.dynamic_threshold`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from stzgran.errors import InputError
from stzgran.thresholds.fixed_point import BASELINE_STEP_TOL, FORCED, baseline_hstop
from stzgran.thresholds.linear import LinearPredicate
from stzgran.thresholds.nonlinear import NONLINEAR_BRACKET_FACTOR, NonlinearPredicate
from stzgran.thresholds.nonlinear import NONLINEAR_GUESS_RTOL
from stzgran.thresholds.sweep import DEFAULT_RTOL, hstop_at
from stzgran.parameters import STZParameters
from stzgran.solvers import roots
from stzgran.status import Status
from stzgran.studies.bench.cases import Case
from stzgran.studies.bench.reference import gain

#: Statuses whose H_stop is charted and compared: a met tolerance, the closed form, the
#: baseline's finished (if forced, so biased) bisection, a finished root whose estimate
#: exceeds the rtol asked (the tight ends of the ladders: its value and estimate are what
#: the accuracy chart measures), the dynamic method's bracket limited by its horizon.
USABLE_STATUSES = frozenset({Status.CONVERGED, Status.CLOSED_FORM, FORCED,
                             Status.TOLERANCE_NOT_MET, Status.HORIZON_LIMITED})
#: The dynamic method's statuses that give an estimate (its bracket's midpoint).
_DYNAMIC_ESTIMATED = frozenset({Status.CONVERGED, Status.HORIZON_LIMITED})


@dataclass(frozen=True)
class HstopOutcome:
    """What one H_stop evaluation returned (uniform over methods).

    Attributes
    ----------
    hstop : float
        H_stop (units of ℓ's unit; NaN when the method gave none).
    status : str
        The method's status.
    rel_error_estimate : float
        The method's own estimate of its relative error (NaN where it has none).
    evaluations, iterations : int
        Predicate evaluations, and root-finding (or Picard) iterations.
    message : str
    """

    hstop: float
    status: str
    rel_error_estimate: float
    evaluations: int
    iterations: int
    message: str

    @property
    def ok(self) -> bool:
        """The H_stop is usable: its status is one of :data:`USABLE_STATUSES`."""
        return self.status in USABLE_STATUSES


def _raw_threshold(case: Case, theta: float, params: STZParameters) -> HstopOutcome:
    """The linear or nonlinear predicate without Richardson extrapolation."""
    if case.method == "linear":
        pred = LinearPredicate(gain(theta, params) - 1.0, params.ell, case.N,
                               richardson=False)
        root = roots.find_threshold(pred, params.ell, case.rtol)
    else:
        # As the nonlinear method does: bracket from the linear threshold in 1 % steps,
        # where the b < 0 continuation of the steady solver is valid.
        seed = hstop_at(theta, params, "linear", max(case.rtol, NONLINEAR_GUESS_RTOL))
        pred = NonlinearPredicate(theta, params, case.N, richardson=False)
        root = roots.find_threshold(pred, seed.hstop, case.rtol,
                                    factor=NONLINEAR_BRACKET_FACTOR)
        if root.status != Status.CONVERGED and pred.last_failure:
            root = replace(root, message=f"{root.message}; {pred.last_failure}")
    return HstopOutcome(root.root, root.status, math.nan, root.evaluations, root.iterations,
                        root.message + " (no Richardson extrapolation: no error estimate)")


def evaluate_hstop(case: Case, theta: float, params: STZParameters) -> HstopOutcome:
    """H_stop at one angle (degrees) by one configuration (see the module docstring)."""
    m = case.method
    if m in ("exact", "exact-bisection", "linear", "nonlinear") and case.variant != "raw":
        r = hstop_at(theta, params, m, case.rtol or DEFAULT_RTOL, case.N)
        return HstopOutcome(r.hstop, r.status, r.rel_error_estimate, r.evaluations,
                            r.iterations, r.message)
    if case.variant == "raw":
        return _raw_threshold(case, theta, params)
    if m == "fixed-point":
        r = baseline_hstop(theta, params, N=case.N, max_iter=case.option("max_iter"),
                           tol=BASELINE_STEP_TOL, flow_fraction=case.option("flow_fraction"),
                           rtol=case.rtol, kernel=case.option("kernel", "dense"))
        return HstopOutcome(r.hstop, r.status, math.nan, r.evaluations, r.picard_iterations,
                            r.message)
    if m == "dynamic":
        from stzgran.thresholds.dynamic import dynamic_threshold

        r = dynamic_threshold(theta, params, t_end=case.option("t_end"), N=case.N,
                              rel_tol=case.rtol)
        row = r.as_hstop_row(case.option("t_end"))
        return HstopOutcome(r.estimate if r.status in _DYNAMIC_ESTIMATED else math.nan,
                            r.status, row["rel_error_estimate"], row["evaluations"],
                            row["iterations"], row["message"])
    raise InputError(f"unknown method {m!r}")
