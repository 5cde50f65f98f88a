"""How a computation ended: the status words, the result protocol and the one-line errors."""

from enum import Enum


class Word(str, Enum):
    """An enum member that is its word wherever a string is expected."""

    def __str__(self) -> str:  # Enum formats with str() once it is overridden
        return self.value


class Status(Word):
    """How a computation ended (the words' meanings: ``docs/conventions.md``)."""

    CONVERGED = "converged"
    CLOSED_FORM = "closed-form"
    TOLERANCE_NOT_MET = "tolerance-not-met"
    HORIZON_LIMITED = "horizon-limited"
    JAMS_AT_ANY_HEIGHT = "jams-at-any-height"
    JAMMED = "jammed"
    UNRESOLVED_THRESHOLD = "unresolved-threshold"
    MAX_ITERATIONS = "max-iterations"
    MAX_EVALUATIONS = "max-evaluations"
    NO_BRACKET = "no-bracket"
    PREDICATE_FAILED = "predicate-failed"
    ROUNDING_LIMIT = "rounding-limit"
    NOT_CONVERGED = "not-converged"
    INTEGRATION_FAILED = "integration-failed"
    SINGULAR = "singular"
    DIVERGED = "diverged"
    SINGULAR_JACOBIAN = "singular-jacobian"
    LINE_SEARCH_FAILED = "line-search-failed"
    OVERFLOW = "overflow"
    BLOW_UP = "blow-up"
    REFUSED = "refused"
    TIME_BUDGET = "time-budget"
    NOT_ESTIMATED = "not-estimated"
    OK = "ok"
    SOME_JAMMED = "some-jammed"

    @property
    def ok(self) -> bool:
        """True when the number can be used as it stands (converged, exact, or ∞ exactly)."""
        return self in (Status.CONVERGED, Status.CLOSED_FORM, Status.JAMS_AT_ANY_HEIGHT,
                        Status.JAMMED, Status.OK, Status.SOME_JAMMED)


class Outcome:
    """The result protocol: ``status`` (a :class:`Status`), ``message``; ``ok`` is ``status.ok``."""

    @property
    def ok(self) -> bool:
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
    """``value`` to ``digits`` significant digits, or as many more as it takes to read on its
    own side of ``bound``, a tolerance (1.03e-8 against 1e-8 reads "1.03e-08", not "1e-08")."""
    for d in range(digits, 18):
        text = f"{value:.{d}g}"
        shown = float(text)
        if (shown > bound) == (value > bound) and (shown < bound) == (value < bound):
            return text
    return repr(value)


class InputError(ValueError):
    """Input that cannot be used as given: the message says what is wrong and how to fix it."""


class WriteError(RuntimeError):
    """The machine could not take an output (a full disk or stdout): one line, exit 1."""


class SolverError(RuntimeError):
    """A method that missed its tolerance: ``status`` (why), ``iterations``, last ``residual``."""

    def __init__(self, message, status=Status.NOT_CONVERGED, iterations=None, residual=None):
        super().__init__(message)
        self.status = status
        self.iterations = iterations
        self.residual = residual

    def __str__(self):
        residual = None if self.residual is None else f"{self.residual:.3g}"
        details = {"status": self.status, "iterations": self.iterations, "residual": residual}
        shown = ", ".join(f"{key}={value}" for key, value in details.items() if value is not None)
        return f"{super().__str__()} ({shown})"
