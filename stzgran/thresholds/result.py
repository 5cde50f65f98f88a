"""The result of an H_stop method at one angle (:class:`HstopResult`), and how a root
finder's outcome becomes one (:func:`from_root`), its status decided against the
tolerance on the whole error estimate."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from stzgran.solvers.roots import RootResult
from stzgran.status import Status, shown_against

#: The statuses of a usable H_stop: the closed form, a converged root, ∞ below Φ, and two
#: finished results that missed the tolerance, their numbers kept and marked: a root whose
#: total error estimate exceeds rtol, and the dynamic method's bracket, as fine as its
#: horizon allows (``rel_error_estimate`` says how fine for both); :attr:`Status.ok` counts
#: neither of the last two.
_USABLE = frozenset({Status.CLOSED_FORM, Status.CONVERGED, Status.JAMS_AT_ANY_HEIGHT,
                     Status.TOLERANCE_NOT_MET, Status.HORIZON_LIMITED})
#: Name of the discretisation part of the linear and nonlinear estimates: the difference
#: of the Richardson extrapolations from (N/2, N) and (N, 2N), as a message states it.
RICHARDSON_PART = "discretisation (Richardson table)"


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
        ``CLOSED_FORM``, ``CONVERGED``, ``JAMS_AT_ANY_HEIGHT``, ``TOLERANCE_NOT_MET`` (the
        root finder converged but ``rel_error_estimate`` exceeds rtol: value, bracket and
        estimate kept), ``HORIZON_LIMITED`` or a failure status (``NO_BRACKET``,
        ``PREDICATE_FAILED``, ``MAX_ITERATIONS``, a solver status).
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
        This is what rtol is a tolerance on.
    evaluations : int
        Predicate evaluations (bracket search included, and for ``nonlinear`` the
        noise probes of its error estimate); 0 for the closed form.
    iterations : int
        Root-finding steps after the bracket was found.
    message : str
        One line on what happened (for ``TOLERANCE_NOT_MET``: the estimate's parts
        against rtol, and whether a larger N can meet it).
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
        """A usable value (finite, or ∞ below Φ): it met its tolerance, or it is marked
        ``tolerance-not-met`` or ``horizon-limited`` and ``rel_error_estimate`` says how
        far it is from meeting it."""
        return self.status in _USABLE

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class ErrorPart:
    """One term of an error estimate beyond the root finder's bracket.

    Attributes
    ----------
    name : str
        What it estimates, a few words (e.g. :data:`RICHARDSON_PART`).
    value : float
        Its relative size.
    falls_with_N : bool
        A finer mesh lowers it (a discretisation error; not rounding or rounding noise).
    """

    name: str
    value: float
    falls_with_N: bool = False


def jams_at_any_height(theta: float, method: str) -> HstopResult:
    """The result below the Coulomb angle (A ≤ 1): no layer flows, H_stop = ∞."""
    return HstopResult(theta, math.inf, Status.JAMS_AT_ANY_HEIGHT, method, math.inf,
                       math.inf, 0.0, 0, 0, "θ ≤ Φ: A κ1(H) < 1 at every H, no layer flows")


def tolerance_message(estimate: float, rtol: float, bracket: float, parts) -> str:
    """One line on an estimate that exceeds rtol: its parts, and what can meet rtol.

    A larger N can meet rtol only if the parts that fall with N are larger than the
    excess ``estimate − rtol`` (everything else unchanged); otherwise only a looser rtol
    can, and the line says which parts set the floor.

    Parameters
    ----------
    estimate, rtol : float
        The total relative error estimate and the tolerance (estimate > rtol).
    bracket : float
        The root finder's bound on the distance to the predicate's root.
    parts : sequence of ErrorPart
        The other terms of the estimate.
    """
    terms = [ErrorPart("root-finder bracket", bracket), *parts]
    listed = ", ".join(f"{p.name} {p.value:.2g}" for p in terms)
    if parts:
        listed += f"; largest: {max(terms, key=lambda p: p.value).name}"
    head = (f"estimated relative error {shown_against(estimate, rtol, 3)} > rtol {rtol:g} "
            f"({listed})")
    meshed = [p for p in parts if p.falls_with_N]
    if not meshed:
        return f"{head}: loosen rtol"
    falling = sum(p.value for p in meshed)
    if falling > estimate - rtol:
        return (f"{head}: raise N, which lowers the {' and '.join(p.name for p in meshed)}, "
                "or loosen rtol")
    floor = [p.name for p in parts if not p.falls_with_N and p.value > 0.0]
    return (f"{head}: raising N cannot meet rtol (the parts that fall with N add up to "
            f"{falling:.2g}, less than the excess {estimate - rtol:.2g}; "
            f"{' and '.join(floor) or 'the bracket'} do not fall with N): loosen rtol")


def from_root(theta: float, method: str, root: RootResult, *, rtol: float, parts=(),
              widen: bool = False) -> HstopResult:
    """The result of a root search, its status decided against ``rtol``.

    Parameters
    ----------
    theta : float
        Inclination (degrees).
    method : str
    root : RootResult
        The root finder's outcome, its bracket shrunk to ``rtol``.
    rtol : float
        The tolerance on the total ``rel_error_estimate``: a converged root whose estimate
        exceeds it has status ``TOLERANCE_NOT_MET`` (value, bracket and estimate kept, the
        message saying why, see :func:`tolerance_message`).
    parts : sequence of ErrorPart
        The error of the predicate's root against the exact threshold (discretisation,
        rounding noise, rounding of A), added to the bracket's bound.
    widen : bool
        For discretised predicates: report the root finder's bracket widened by the
        parts on each side, lo (1 − e), hi (1 + e). The root finder brackets the
        *discrete* threshold, and the widened interval contains the exact one whenever
        the estimate holds.
    """
    if not root.ok:
        return HstopResult(theta, math.nan, root.status, method, root.lo, root.hi, math.nan,
                           root.evaluations, root.iterations, root.message)
    extra = float(sum(p.value for p in parts))
    lo, hi = root.lo, root.hi
    if widen:
        lo, hi = lo * (1.0 - extra), hi * (1.0 + extra)
    bracket = float(root.relative_error_bound)
    estimate = bracket + extra
    status, message = Status.CONVERGED, root.message
    if estimate > rtol:
        status = Status.TOLERANCE_NOT_MET
        message = f"{tolerance_message(estimate, rtol, bracket, parts)}; {root.message}"
    return HstopResult(theta, root.root, status, method, lo, hi, estimate, root.evaluations,
                       root.iterations, message)
