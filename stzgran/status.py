"""How a computation ended: the one vocabulary every output prints, the result protocol,
and the two exceptions that carry a status.

:class:`Status` says how a computation ended (``Status.ok``: its number can be used as it
stands), :class:`Verdict` what a layer does at a given height, :class:`Check` whether a
computed number agrees with a statement. Their members are ``str`` subclasses, so they
compare equal to, serialise as and format as their words (CSV and sidecar ``status``).

The command line turns an :class:`InputError` into a one-line message and exit status 2,
a :class:`SolverError` into a one-line message with the solver's status and exit status 1.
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
    """How a computation ended."""

    #: The iteration met its tolerance (and the error estimate is within it).
    CONVERGED = "converged"
    #: Exact: a closed form, nothing iterated.
    CLOSED_FORM = "closed-form"
    #: The computation finished, but its error estimate exceeds the requested tolerance;
    #: the numbers are written, marked.
    TOLERANCE_NOT_MET = "tolerance-not-met"
    #: A finite time horizon leaves a band of undecided heights wider than the tolerance
    #: (dynamic H_stop); the band is the reported bracket.
    HORIZON_LIMITED = "horizon-limited"
    #: No layer of any height flows at this angle (below the Coulomb angle): H_stop = ∞.
    JAMS_AT_ANY_HEIGHT = "jams-at-any-height"
    #: The layer is jammed (H ≤ H_stop): the state at rest is the exact steady answer.
    JAMMED = "jammed"
    #: Too close to the threshold for the discretisation to resolve a flowing state.
    UNRESOLVED_THRESHOLD = "unresolved-threshold"
    #: An iteration stopped at its iteration cap.
    MAX_ITERATIONS = "max-iterations"
    #: A root finder stopped at its evaluation cap.
    MAX_EVALUATIONS = "max-evaluations"
    #: A root finder found no sign change in its search range.
    NO_BRACKET = "no-bracket"
    #: The predicate a root finder bisects on raised or returned no verdict.
    PREDICATE_FAILED = "predicate-failed"
    #: The bracket reached the rounding level of the predicate before the tolerance.
    ROUNDING_LIMIT = "rounding-limit"
    #: An iteration did not converge (no finer diagnosis).
    NOT_CONVERGED = "not-converged"
    #: The time integrator failed.
    INTEGRATION_FAILED = "integration-failed"
    #: A linear solve met a singular matrix.
    SINGULAR = "singular"
    #: A Newton iteration's residual left the floating-point range.
    DIVERGED = "diverged"
    #: A Newton iteration met a singular Jacobian.
    SINGULAR_JACOBIAN = "singular-jacobian"
    #: A damped Newton step found no decrease of the residual.
    LINE_SEARCH_FAILED = "line-search-failed"
    #: A floating-point overflow was trapped (a rate or an iterate beyond double range).
    OVERFLOW = "overflow"
    #: A time integration ended with non-finite values.
    BLOW_UP = "blow-up"
    #: A guard refused the case (its input is outside the method's domain).
    REFUSED = "refused"
    #: The computation did not finish within its wall-time budget.
    TIME_BUDGET = "time-budget"
    #: No error estimate could be formed (too coarse a mesh to coarsen, say).
    NOT_ESTIMATED = "not-estimated"
    #: A whole run (a command's sidecar): every result of it is usable.
    OK = "ok"
    #: A whole run: every result is usable, and some of the layers asked for jam.
    SOME_JAMMED = "some-jammed"

    @property
    def ok(self) -> bool:
        """True when the number can be used as it stands (it met its tolerance, or it is
        exact, or it is the exact answer ∞)."""
        return self in USABLE


#: The statuses whose numbers can be used as they stand.
USABLE = frozenset({Status.CONVERGED, Status.CLOSED_FORM, Status.JAMS_AT_ANY_HEIGHT,
                    Status.JAMMED, Status.OK, Status.SOME_JAMMED})


class Outcome:
    """The result protocol every result of stzgran follows: ``status``, ``ok``, ``message``.

    A result class (a dataclass, usually frozen) derives from this and defines the fields
    ``status`` (a :class:`Status`) and ``message`` (one line, generated from what ran).
    ``ok`` is never stored: it is ``status.ok``, so a missed tolerance, a horizon-limited
    bracket or an iteration that did not converge is never ok.
    """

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
    """``value`` to ``digits`` significant digits, or to as many more as it takes to read
    on its own side of ``bound``.

    A status compares an estimate with its tolerance; the text beside it must not
    contradict it: an estimate of 1.03e-8 against rtol 1e-8 reads "1.03e-08", not
    "1e-08 > rtol 1e-08".

    Parameters
    ----------
    value, bound : float
        The number shown and the one it is compared with (a tolerance).
    digits : int
        Significant digits when they suffice (a double needs at most 17).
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
    message : str
        What failed, in one line.
    status : Status
        Why it failed (e.g. ``Status.MAX_ITERATIONS``); default ``Status.NOT_CONVERGED``.
    iterations : int, optional
        Iterations performed before giving up.
    residual : float, optional
        Last residual norm.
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
