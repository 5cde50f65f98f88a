"""Exceptions shared by every layer of stzgran.

The command line turns an :class:`InputError` into a one-line message and exit status 2,
and a :class:`SolverError` into a one-line message with the solver's status and exit
status 1. Library users catch them like any ``ValueError`` / ``RuntimeError``.
"""

from stzgran.status import Status


class InputError(ValueError):
    """Input that cannot be used as given: the message says what is wrong and how to fix it."""


class SolverError(RuntimeError):
    """A numerical method that did not reach its tolerance.

    Parameters
    ----------
    message : str
        What failed, in one line.
    status : Status
        Why it failed, a word of :class:`stzgran.status.Status` (e.g.
        ``Status.MAX_ITERATIONS``); default ``Status.NOT_CONVERGED``.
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
        parts = [super().__str__(), f"status={self.status}"]
        if self.iterations is not None:
            parts.append(f"iterations={self.iterations}")
        if self.residual is not None:
            parts.append(f"residual={self.residual:.3g}")
        return " ".join([parts[0] + " (" + ", ".join(parts[1:]) + ")"])
