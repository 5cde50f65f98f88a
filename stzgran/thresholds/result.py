"""The result of an H_stop method at one angle (:class:`HstopResult`), and how a root
finder's outcome becomes one (:func:`from_root`)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from stzgran.solvers.roots import RootResult
from stzgran.status import Status

#: The statuses of a usable H_stop: the closed form, a converged root, ∞ below Φ, and the
#: dynamic method's bracket, as fine as its horizon allows (``rel_error_estimate`` says
#: how fine); :attr:`Status.ok` does not count the last, which is not converged.
_USABLE = frozenset({Status.CLOSED_FORM, Status.CONVERGED, Status.JAMS_AT_ANY_HEIGHT,
                     Status.HORIZON_LIMITED})


@dataclass(frozen=True)
class HstopResult:
    """H_stop at one angle.

    Attributes
    ----------
    theta_deg : float
        Inclination (degrees).
    hstop : float
        H_stop in the length unit of ℓ; ``inf`` below the Coulomb angle; ``nan`` if the
        method failed (``status`` says how).
    status : Status
        ``CLOSED_FORM``, ``CONVERGED``, ``JAMS_AT_ANY_HEIGHT``, ``HORIZON_LIMITED`` or a
        failure status (``NO_BRACKET``, ``PREDICATE_FAILED``, ``MAX_ITERATIONS``, a
        solver status).
    method : str
        Method used (a name of :mod:`stzgran.thresholds.registry`).
    bracket_lo, bracket_hi : float
        An interval that contains the exact threshold when the estimate holds: for
        ``linear`` and ``nonlinear`` the root finder's final bracket (of the discrete
        threshold) widened by the discretisation estimate on each side; for
        ``exact-bisection`` the root finder's bracket; for the closed form
        hstop (1 ± rounding estimate); for ``dynamic`` [largest jammed, smallest flowing].
    rel_error_estimate : float
        Estimated relative error of hstop against the exact threshold: the bracket's bound
        on the distance to the predicate's root plus, for ``linear``, the Richardson
        estimate of the discretisation error, for ``nonlinear`` the Richardson table and
        the predicate's measured rounding noise, or for the closed form its rounding error.
    evaluations : int
        Predicate evaluations (bracket search included, and for ``nonlinear`` the
        noise probes of its error estimate); 0 for the closed form.
    iterations : int
        Root-finding steps after the bracket was found.
    message : str
        One line on what happened.
    """

    theta_deg: float
    hstop: float
    status: Status
    method: str
    bracket_lo: float
    bracket_hi: float
    rel_error_estimate: float
    evaluations: int
    iterations: int
    message: str

    @property
    def ok(self) -> bool:
        """A value (finite, or ∞ below Φ) that met its tolerance (for the dynamic method:
        bracketed as finely as its horizon allows, ``rel_error_estimate`` says how)."""
        return self.status in _USABLE

    def to_dict(self) -> dict:
        return asdict(self)


def jams_at_any_height(theta: float, method: str) -> HstopResult:
    """The result below the Coulomb angle (A ≤ 1): no layer flows, H_stop = ∞."""
    return HstopResult(theta, math.inf, Status.JAMS_AT_ANY_HEIGHT, method, math.inf,
                       math.inf, 0.0, 0, 0, "θ ≤ Φ: A κ1(H) < 1 at every H, no layer flows")


def from_root(theta: float, method: str, root: RootResult, extra_error: float = 0.0,
              widen: bool = False) -> HstopResult:
    """The result of a root search; ``extra_error`` is the error of the predicate's root
    against the exact threshold (discretisation, or rounding for exact-bisection).

    With ``widen`` (discretised predicates) the reported bracket is the root finder's
    widened by ``extra_error`` on each side, lo (1 − e), hi (1 + e): the root finder
    brackets the *discrete* threshold, and the widened interval contains the exact one
    whenever the estimate holds.
    """
    if not root.ok:
        return HstopResult(theta, math.nan, root.status, method, root.lo, root.hi, math.nan,
                           root.evaluations, root.iterations, root.message)
    lo, hi = root.lo, root.hi
    if widen:
        lo, hi = lo * (1.0 - extra_error), hi * (1.0 + extra_error)
    return HstopResult(theta, root.root, Status.CONVERGED, method, lo, hi,
                       float(root.relative_error_bound + extra_error), root.evaluations,
                       root.iterations, root.message)
