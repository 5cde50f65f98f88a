"""The words of the bench: which methods it runs, and how a verdict is judged.

This module loads nothing heavy (it reads :mod:`stzgran.thresholds.registry` and
:mod:`stzgran.status` only), so that ``stzgran bench --help`` can list the methods
without numpy.
"""

from __future__ import annotations

from stzgran.thresholds.registry import METHOD_NAMES, VERDICT_METHOD_NAMES
from stzgran.status import Status, Verdict, Word

#: H_stop methods, in the order of the tables and charts (the registry's list).
METHODS = METHOD_NAMES
#: Methods that give a verdict at one height (the stability map); "exact" is the reference.
VERDICT_METHODS = VERDICT_METHOD_NAMES


class Outcome(Word):
    """A method's verdict at one height against the exact verdict (the stability map's
    ``outcome`` column and colours)."""

    #: The method's verdict is the exact one.
    CORRECT = "correct"
    #: The method said flowing where the layer jams, or the reverse.
    WRONG = "wrong"
    #: The method answered, and its answer was that it cannot tell.
    UNDECIDED = "undecided"
    #: No verdict: the method's iteration, integration or time budget ran out.
    NOT_CONVERGED = "not-converged"
    #: No verdict: the iterate left the floating-point range (a non-finite predicate,
    #: a floating-point overflow, or a solver status saying it diverged).
    BLOW_UP = "blow-up"
    #: No verdict: a guard of the method refused the case (an InputError).
    REFUSED = "refused"


#: Solver statuses that mean the iterate left the floating-point range.
DIVERGED_STATUSES = frozenset({Status.DIVERGED, Status.OVERFLOW, Status.BLOW_UP})


def failure_outcome(status: str) -> Outcome:
    """The outcome of a verdict that failed with solver ``status``: a blow-up if the
    status says the iterate diverged, else not converged."""
    return Outcome.BLOW_UP if status in DIVERGED_STATUSES else Outcome.NOT_CONVERGED


def judge(verdict: Verdict, exact: Verdict) -> Outcome:
    """A verdict the method gave, against the exact one."""
    if verdict == Verdict.UNDECIDED:
        return Outcome.UNDECIDED
    return Outcome.CORRECT if verdict == exact else Outcome.WRONG
