"""Each method's flow/jam verdict at one height, with its default settings, as one record.

A verdict is judged by what the method returned and what it raised, never by the words of
its messages: a non-finite predicate value or a floating-point overflow is a blow-up, a
solver status saying the iterate diverged is a blow-up, any other solver failure or an
exhausted time budget is not converged, and a guard (InputError) is a refusal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stzgran.errors import InputError, SolverError
from stzgran.thresholds.fixed_point import (
    BASELINE_FLOW_FRACTION, BASELINE_MAX_ITER, BASELINE_N, BASELINE_STEP_TOL, PicardPredicate,
)
from stzgran.thresholds.linear import DEFAULT_INTERVALS, LinearPredicate
from stzgran.thresholds.nonlinear import DEFAULT_NONLINEAR_N, NonlinearPredicate
from stzgran.parameters import STZParameters
from stzgran.status import Status, Verdict
from stzgran.budget import OverBudget, time_budget
from stzgran.studies.bench.reference import gain
from stzgran.studies.bench.vocabulary import (
    Outcome, failure_outcome, judge,
)


@dataclass(frozen=True)
class MethodVerdict:
    """One method's verdict at one (θ, H).

    Attributes
    ----------
    verdict : Verdict or None
        What the method says the layer does; None when it gave no verdict (see
        :attr:`failure`).
    status : str
        The method's status (or a :class:`~stzgran.status.Status`).
    iterations : int
    value : float
        The predicate value (A κ_h − 1, b, Picard amplitude, u(H) at t_end); NaN if none.
    message : str
    naive : Verdict or None
        Fixed-point only: the baseline's forced τ verdict.
    failure : Outcome or None
        Why there is no verdict: NOT_CONVERGED, BLOW_UP or REFUSED (None if there is one).
    """

    verdict: Verdict | None
    status: str
    iterations: int
    value: float
    message: str
    naive: Verdict | None = None
    failure: Outcome | None = None


def _verdict_linear(theta, H, params, N):
    f = LinearPredicate(gain(theta, params) - 1.0, params.ell, N)(H)
    if not math.isfinite(f):
        return MethodVerdict(None, Status.PREDICATE_FAILED, 0, f,
                             "linear predicate not finite", failure=Outcome.BLOW_UP)
    return MethodVerdict(Verdict.FLOWING if f > 0 else Verdict.JAMMED, Status.CONVERGED, 0,
                         f, f"A κ_h − 1 = {f:.3g} (Richardson N = {N}, {2 * N})")


def _verdict_nonlinear(theta, H, params, N):
    if gain(theta, params) <= 1.0:
        # The method's rule (hstop_at): θ ≤ Φ jams at every height, no solve.
        return MethodVerdict(Verdict.JAMMED, Status.JAMS_AT_ANY_HEIGHT, 0, math.nan,
                             "θ ≤ Φ: A κ1(H) < 1 at every H, no layer flows")
    pred = NonlinearPredicate(theta, params, N)
    b = pred(H)
    if math.isnan(b):
        # The failing steady solve's status says whether the iterate diverged (a blow-up).
        status = pred.last_failure_status or Status.PREDICATE_FAILED
        return MethodVerdict(None, status, pred.newton_iterations, b,
                             pred.last_failure or "steady solver failed",
                             failure=failure_outcome(status))
    return MethodVerdict(Verdict.FLOWING if b > 0 else Verdict.JAMMED, Status.CONVERGED,
                         pred.newton_iterations, b,
                         f"b_R = {b:.3g} (Richardson N = {N}, {2 * N})")


def _verdict_fixed_point(theta, H, params, N):
    pred = PicardPredicate(theta, params, N, BASELINE_MAX_ITER, BASELINE_STEP_TOL,
                           BASELINE_FLOW_FRACTION)
    v = pred.verdict(H)
    naive = v.naive
    if not math.isfinite(v.amplitude):
        return MethodVerdict(None, v.status, v.iterations, v.amplitude,
                             "Picard iterate not finite", naive=naive,
                             failure=Outcome.BLOW_UP)
    return MethodVerdict(v.verdict, v.status, v.iterations, v.amplitude,
                         f"Picard {v.status} after {v.iterations} sweeps, amplitude "
                         f"{v.amplitude / v.start:.3g} × start (naive verdict: {naive})",
                         naive=naive)


def _verdict_dynamic(theta, H, params, N=None):
    from stzgran.thresholds.dynamic import dynamic_verdict
    from stzgran.thresholds.dynamic import PREDICATE_N

    # As dynamic_threshold does: below Φ there is no mean-field flow to start from.
    init = "uniform" if gain(theta, params) > 1.0 else "jammed"
    verdict, result = dynamic_verdict(theta, H, params, N=N or PREDICATE_N, init=init)
    u_end = float(result.surface_velocity[-1])
    if not math.isfinite(u_end):
        return MethodVerdict(None, Status.BLOW_UP, result.nsteps, u_end,
                             f"surface velocity not finite ({result.status}: "
                             f"{result.message})", failure=Outcome.BLOW_UP)
    # The integration's verdict is its status too (the integrator itself finished).
    return MethodVerdict(Verdict(verdict.verdict), verdict.verdict, result.nsteps, u_end,
                         verdict.reason)


#: Each verdict method's adapter and default mesh (None: the method's own default).
_VERDICTS = {"linear": (_verdict_linear, DEFAULT_INTERVALS),
             "nonlinear": (_verdict_nonlinear, DEFAULT_NONLINEAR_N),
             "fixed-point": (_verdict_fixed_point, BASELINE_N),
             "dynamic": (_verdict_dynamic, None)}


def method_verdict(method: str, theta: float, H: float, params: STZParameters,
                   budget_s: float | None = None) -> MethodVerdict:
    """A method's verdict at one height (θ in degrees) with its default settings.

    ``budget_s`` bounds the wall time (see
    :data:`~stzgran.studies.bench.budget.VERDICT_BUDGET_S`); a verdict over budget fails
    as not converged, status ``"time-budget"``.

    A guard (:class:`~stzgran.errors.InputError`, the method refusing the case) fails as
    refused; a :class:`~stzgran.errors.SolverError` as a blow-up if its status says the
    iterate diverged, else not converged; a floating-point overflow as a blow-up. Any
    other exception propagates: it is a bug, not a verdict.
    """
    fn, N = _VERDICTS[method]
    try:
        with time_budget(budget_s), np.errstate(over="raise", invalid="ignore",
                                                divide="ignore", under="ignore"):
            return fn(theta, H, params, N)
    except OverBudget:
        return MethodVerdict(None, Status.TIME_BUDGET, 0, math.nan,
                             f"no verdict within the bench's budget of {budget_s:g} s",
                             failure=Outcome.NOT_CONVERGED)
    except InputError as exc:
        return MethodVerdict(None, Status.REFUSED, 0, math.nan, str(exc),
                             failure=Outcome.REFUSED)
    except SolverError as exc:
        return MethodVerdict(None, exc.status, exc.iterations or 0, math.nan, str(exc),
                             failure=failure_outcome(exc.status))
    except (FloatingPointError, OverflowError) as exc:
        return MethodVerdict(None, Status.OVERFLOW, 0, math.nan,
                             f"floating-point overflow: {exc}", failure=Outcome.BLOW_UP)


def outcome(verdict: MethodVerdict, exact: Verdict) -> Outcome:
    """Classify a verdict against the exact one."""
    if verdict.failure is not None:
        return verdict.failure
    return judge(verdict.verdict, exact)
