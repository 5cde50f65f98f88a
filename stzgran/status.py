"""How a computation ended: the status vocabulary, the result protocol and the two
exceptions that carry a status.

Members of :class:`Status`, :class:`Verdict` and :class:`Check` are ``str`` subclasses:
they compare, serialise and format as their words (the CSV and sidecar ``status``). The
command line turns an :class:`InputError` into one line and exit 2, a
:class:`SolverError` into one line with the solver's status and exit 1.
"""

from __future__ import annotations

import math
from enum import Enum


class Word(str, Enum):
    """An enum member that is its word wherever a string is expected."""

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


class Status(Word):
    """How a computation ended; ``Status.ok``: its number can be used as it stands."""

    CONVERGED = "converged"
    #: Exact: a closed form, nothing iterated.
    CLOSED_FORM = "closed-form"
    #: Finished, but the error estimate exceeds the tolerance; numbers written, marked.
    TOLERANCE_NOT_MET = "tolerance-not-met"
    #: A finite horizon leaves an undecided band wider than the tolerance (dynamic H_stop).
    HORIZON_LIMITED = "horizon-limited"
    #: Below the Coulomb angle no layer flows: H_stop = ∞.
    JAMS_AT_ANY_HEIGHT = "jams-at-any-height"
    #: H ≤ H_stop: the state at rest is the exact steady answer.
    JAMMED = "jammed"
    #: Too close to the threshold for the discretisation to resolve a flowing state.
    UNRESOLVED_THRESHOLD = "unresolved-threshold"
    MAX_ITERATIONS = "max-iterations"
    MAX_EVALUATIONS = "max-evaluations"
    #: A root finder found no sign change in its search range.
    NO_BRACKET = "no-bracket"
    #: The predicate a root finder bisects on raised or returned no verdict.
    PREDICATE_FAILED = "predicate-failed"
    #: The bracket reached the predicate's rounding level before the tolerance.
    ROUNDING_LIMIT = "rounding-limit"
    NOT_CONVERGED = "not-converged"
    INTEGRATION_FAILED = "integration-failed"
    #: A linear solve met a singular matrix.
    SINGULAR = "singular"
    #: A Newton residual left the floating-point range.
    DIVERGED = "diverged"
    SINGULAR_JACOBIAN = "singular-jacobian"
    #: A damped Newton step found no decrease of the residual.
    LINE_SEARCH_FAILED = "line-search-failed"
    #: A trapped floating-point overflow (a rate or an iterate beyond double range).
    OVERFLOW = "overflow"
    #: A time integration ended with non-finite values.
    BLOW_UP = "blow-up"
    #: A guard refused the case (outside the method's domain).
    REFUSED = "refused"
    #: Not finished within the wall-time budget.
    TIME_BUDGET = "time-budget"
    #: No error estimate could be formed (a mesh too coarse to coarsen, say).
    NOT_ESTIMATED = "not-estimated"
    #: A whole run (a sidecar): every result is usable.
    OK = "ok"
    #: A whole run: every result is usable, and some layers jam.
    SOME_JAMMED = "some-jammed"

    @property
    def ok(self) -> bool:
        """True when the number can be used as it stands (converged, exact, or ∞ exactly)."""
        return self in USABLE


#: The statuses whose numbers can be used as they stand.
USABLE = frozenset({Status.CONVERGED, Status.CLOSED_FORM, Status.JAMS_AT_ANY_HEIGHT,
                    Status.JAMMED, Status.OK, Status.SOME_JAMMED})


class Outcome:
    """The result protocol: a result class defines ``status`` (a :class:`Status`) and
    ``message`` (one line); ``ok`` is never stored, it is ``status.ok``."""

    @property
    def ok(self) -> bool:
        """``status.ok``: the numbers can be used as they stand."""
        return Status(self.status).ok


class Verdict(Word):
    """What a layer of a given height does."""

    FLOWING = "flowing"
    JAMMED = "jammed"
    UNDECIDED = "undecided"


class Check(Word):
    """A computed number against a statement."""

    AGREES = "agrees"
    DISAGREES = "disagrees"


def shown_against(value: float, bound: float, digits: int = 2) -> str:
    """``value`` to ``digits`` significant digits, or as many more as it takes to read on
    its own side of ``bound`` (1.03e-8 against 1e-8 reads "1.03e-08", not "1e-08").

    Parameters
    ----------
    value, bound : float — the number shown and the one it is compared with (a tolerance)
    digits : int — significant digits when they suffice
    """
    if not (math.isfinite(value) and math.isfinite(bound)):
        return f"{value:.{digits}g}"
    for d in range(digits, 18):
        text = f"{value:.{d}g}"
        shown = float(text)
        if (shown > bound) == (value > bound) and (shown < bound) == (value < bound):
            return text
    return repr(value)


class InputError(ValueError):
    """Input that cannot be used as given: the message says what is wrong and how to fix it."""


class SolverError(RuntimeError):
    """A numerical method that did not reach its tolerance.

    Parameters
    ----------
    message : str — what failed, in one line
    status : Status — why it failed; default ``Status.NOT_CONVERGED``
    iterations : int, optional — iterations performed before giving up
    residual : float, optional — last residual norm
    """

    def __init__(self, message, status=Status.NOT_CONVERGED, iterations=None, residual=None):
        super().__init__(message)
        self.status = status
        self.iterations = iterations
        self.residual = residual

    def __str__(self):
        details = [f"status={self.status}"]
        if self.iterations is not None:
            details.append(f"iterations={self.iterations}")
        if self.residual is not None:
            details.append(f"residual={self.residual:.3g}")
        return f"{super().__str__()} ({', '.join(details)})"
