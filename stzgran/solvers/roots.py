"""An ITP root finder (bracketing, on log H) for a monotone flow/jam predicate in H.

The jamming threshold H_stop is the root of a predicate f(H) that is negative when a
layer of height H jams and positive when it flows (f increases through the root). This
module finds it without assuming anything about where it is:

1. :func:`find_bracket` starts from a guess and expands geometrically (a constant factor
   per step, i.e. a constant step in log H) until f changes sign, so the bracket is
   *found*, not assumed;
2. :func:`itp_root` shrinks the bracket with the ITP method (Oliveira & Takahashi, ACM
   TOMS 47 (2020) 5) or plain bisection, until hi − lo ≤ rtol · lo.

Both work on x = log H, so the relative tolerance on H becomes an absolute tolerance on x
and the geometric expansion becomes an arithmetic one. ITP is a safeguarded
interpolation method: its iterates always stay inside the bracket, and it never takes more
than n_½ + n0 steps, n_½ being the number of bisection steps for the same tolerance, while
converging superlinearly on smooth predicates. On a boolean predicate (values ±1) the
regula-falsi point is the midpoint, so ITP reduces exactly to bisection.

Failures are reported, never hidden: a result whose status is not
:attr:`Status.CONVERGED <stzgran.status.Status.CONVERGED>` has ``root = nan`` and
``ok = False``. The statuses are members of :class:`stzgran.status.Status`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from stzgran.errors import InputError
from stzgran.status import Status

#: Factor by which the bracket grows per expansion step (a doubling of H).
DEFAULT_EXPANSION_FACTOR = 2.0
#: Most expansion steps before giving up: 2^120 ≈ 1e36 covers any physical height ratio.
MAX_EXPANSIONS = 120
#: ITP truncation coefficient κ2 (the paper's recommended value; 1 ≤ κ2 < 1 + golden ratio).
ITP_KAPPA2 = 2.0
#: ITP slack n0: at most n0 steps more than bisection in the worst case.
ITP_N0 = 1
#: ITP truncation scale κ1 = ITP_KAPPA1_SCALE / (initial bracket width) (paper: 0.2 / (b − a)).
ITP_KAPPA1_SCALE = 0.2
#: ITP's projection is computed for a half-width target ε(1 − ITP_MARGIN) instead of ε: the
#: worst-case bound b − a ≤ 2ε·2^(n_max − j) is tight, and rounding of the iterates (one ulp
#: of log H per step) would otherwise overshoot it by a hair and cost one extra step.
ITP_MARGIN = 1e-4
#: Root-finding iteration cap: bisection from a ratio-2^120 bracket to rtol = 1e-16 takes
#: about 77 steps, so this is never reached by a monotone finite predicate.
MAX_ITERATIONS = 200


@dataclass(frozen=True)
class RootResult:
    """Outcome of a bracketed search for the root of a monotone predicate in H.

    Attributes
    ----------
    root : float
        Estimate of H_stop: the zero of the linear interpolant of f(log H) on the final
        bracket (its midpoint for a boolean predicate); ``nan`` unless ``ok``.
    lo, hi : float
        Final bracket, f(lo) ≤ 0 ≤ f(hi) (``nan`` if no bracket was found).
    f_lo, f_hi : float
        Predicate values at the bracket ends.
    evaluations : int
        Predicate evaluations in total (bracketing included).
    bracket_evaluations : int
        Evaluations spent finding the bracket.
    iterations : int
        Root-finding (ITP or bisection) steps after bracketing.
    status : Status
        ``CONVERGED``, ``NO_BRACKET``, ``PREDICATE_FAILED``, ``MAX_ITERATIONS`` or
        ``ROUNDING_LIMIT`` (rtol finer than double precision can resolve).
    message : str
        One line saying what happened.
    """

    root: float
    lo: float
    hi: float
    f_lo: float
    f_hi: float
    evaluations: int
    bracket_evaluations: int
    iterations: int
    status: Status
    message: str

    @property
    def ok(self) -> bool:
        """True when the bracket met rtol (``status`` is ``Status.CONVERGED``)."""
        return self.status == Status.CONVERGED

    @property
    def relative_width(self) -> float:
        """(hi − lo) / lo of the final bracket."""
        return (self.hi - self.lo) / self.lo if self.lo > 0 else math.nan

    @property
    def relative_error_bound(self) -> float:
        """Largest relative distance from ``root`` to a bracket end: a bound on the error
        of ``root`` against the predicate's own root."""
        return max(self.hi / self.root - 1.0, 1.0 - self.lo / self.root)


@dataclass(frozen=True)
class Bracket:
    """A sign change of the predicate: f(lo) ≤ 0 ≤ f(hi), lo ≤ hi (in H)."""

    lo: float
    hi: float
    f_lo: float
    f_hi: float
    evaluations: int
    status: Status
    message: str

    @property
    def ok(self) -> bool:
        """True when a sign change was found."""
        return self.status == Status.CONVERGED


class _CountedPredicate:
    """Wrap f(H) as a function of x = log H that counts calls and checks its values."""

    def __init__(self, f: Callable[[float], float]):
        self._f = f
        self.calls = 0

    def __call__(self, x: float) -> float:
        self.calls += 1
        value = self._f(math.exp(x))
        # A bool (flows / jams) becomes ±1; exact threshold hits are left to the float path.
        if isinstance(value, bool) or type(value).__name__ == "bool_":
            return 1.0 if value else -1.0
        return float(value)


def _check_rtol(rtol: float) -> None:
    if not (isinstance(rtol, (int, float)) and 0.0 < rtol < 1.0):
        raise InputError(f"relative tolerance must be in (0, 1), got {rtol!r}")


def _check_method(method: str) -> None:
    if method not in ("itp", "bisect"):
        raise InputError(f"unknown root-finding method {method!r}; use 'itp' or 'bisect'")


def _check_guess(guess: float) -> None:
    if not (math.isfinite(guess) and guess > 0):
        raise InputError(f"bracket guess must be finite and positive, got {guess!r}")


def find_bracket(f: Callable[[float], float], guess: float,
                 factor: float = DEFAULT_EXPANSION_FACTOR,
                 max_expansions: int = MAX_EXPANSIONS) -> Bracket:
    """Find lo < hi with f(lo) ≤ 0 ≤ f(hi) by geometric expansion from ``guess``.

    If f(guess) > 0 the layer flows and the search moves down (H → H/factor), otherwise up
    (H → H·factor), until the sign changes. The bracket then has hi/lo = factor (or
    lo = hi if f hits 0 exactly).

    Parameters
    ----------
    f : callable
        Predicate f(H) → float (or bool, True = flows), increasing through its root.
    guess : float
        Starting height (> 0).
    factor : float
        Expansion factor per step (> 1).
    max_expansions : int
        Steps allowed before reporting ``"no-bracket"``.
    """
    _check_guess(guess)
    if not (math.isfinite(factor) and factor > 1):
        raise InputError(f"expansion factor must be > 1, got {factor!r}")
    g = _CountedPredicate(f)
    return _bracket_log(g, math.log(guess), math.log(factor), max_expansions)


def _bracket_log(g: _CountedPredicate, x0: float, step: float, max_expansions: int) -> Bracket:
    def failed(status, message):
        return Bracket(math.nan, math.nan, math.nan, math.nan, g.calls, status, message)

    def settled(x, y, zero_message):
        """The search's outcome if f is NaN or exactly zero at H = e^x, else None."""
        if math.isnan(y):
            return failed(Status.PREDICATE_FAILED, f"predicate is NaN at H = {math.exp(x):.6g}")
        if y == 0.0:
            h = math.exp(x)
            return Bracket(h, h, 0.0, 0.0, g.calls, Status.CONVERGED, zero_message)
        return None

    y0 = g(x0)
    done = settled(x0, y0, "predicate is zero at the guess")
    if done is not None:
        return done
    direction = -1.0 if y0 > 0 else 1.0
    x, y = x0, y0
    for _ in range(max_expansions):
        x_new = x + direction * step
        y_new = g(x_new)
        done = settled(x_new, y_new, "predicate is zero")
        if done is not None:
            return done
        if (y_new > 0) != (y > 0):
            if direction > 0:
                return Bracket(math.exp(x), math.exp(x_new), y, y_new, g.calls, Status.CONVERGED,
                               "bracket found")
            return Bracket(math.exp(x_new), math.exp(x), y_new, y, g.calls, Status.CONVERGED,
                           "bracket found")
        x, y = x_new, y_new
    side = "flows" if y0 > 0 else "jams"
    return failed(Status.NO_BRACKET,
                  f"no sign change: the layer {side} at every H from {math.exp(x0):.6g} "
                  f"to {math.exp(x):.6g} ({max_expansions} expansions)")


def itp_root(f: Callable[[float], float], lo: float, hi: float, rtol: float = 1e-8,
             f_lo: float | None = None, f_hi: float | None = None,
             method: str = "itp") -> RootResult:
    """Shrink a bracket [lo, hi] of a monotone predicate until hi − lo ≤ rtol · lo.

    Parameters
    ----------
    f : callable
        Predicate f(H), f(lo) ≤ 0 ≤ f(hi).
    lo, hi : float
        Bracket, 0 < lo ≤ hi.
    rtol : float
        Relative width of the final bracket, in (0, 1).
    f_lo, f_hi : float, optional
        Known predicate values at the ends (saves two evaluations).
    method : {"itp", "bisect"}
        ITP (interpolate–truncate–project) or plain bisection, both on log H.

    Returns
    -------
    RootResult
        ``root`` lies in the final bracket, so its relative distance to the predicate's
        root is at most rtol.
    """
    _check_rtol(rtol)
    _check_method(method)
    g = _CountedPredicate(f)
    a, b = math.log(lo), math.log(hi)
    ya = g(a) if f_lo is None else float(f_lo)
    yb = g(b) if f_hi is None else float(f_hi)
    return _shrink(g, a, b, ya, yb, rtol, method, bracket_calls=0)


def _shrink(g: _CountedPredicate, a: float, b: float, ya: float, yb: float, rtol: float,
            method: str, bracket_calls: int) -> RootResult:
    iterations = 0

    def result(status, message):
        root = _final_estimate(a, b, ya, yb) if status == Status.CONVERGED else math.nan
        return RootResult(root, math.exp(a), math.exp(b), ya, yb, bracket_calls + g.calls,
                          bracket_calls, iterations, status, message)

    if math.isnan(ya) or math.isnan(yb):
        return result(Status.PREDICATE_FAILED, "predicate is NaN at a bracket end")
    if not (ya <= 0.0 <= yb) or a > b:
        return result(Status.NO_BRACKET,
                      f"[{math.exp(a):.6g}, {math.exp(b):.6g}] is not a bracket: "
                      f"f = ({ya:.3g}, {yb:.3g})")
    if yb == 0.0:
        a, ya = b, yb
    elif ya == 0.0:
        b, yb = a, ya
    # Target: b − a ≤ log(1 + rtol) ⇔ hi/lo ≤ 1 + rtol. ε is ITP's half-width target.
    eps = 0.5 * math.log1p(rtol)
    eps_projection = eps * (1.0 - ITP_MARGIN)
    width0 = b - a
    n_half = max(0, math.ceil(math.log2(width0 / (2 * eps_projection)))) if width0 > 0 else 0
    n_max = n_half + ITP_N0
    kappa1 = ITP_KAPPA1_SCALE / width0 if width0 > 0 else 0.0
    while b - a > 2 * eps:
        if iterations >= MAX_ITERATIONS:
            return result(Status.MAX_ITERATIONS, f"no convergence in {MAX_ITERATIONS} steps")
        x_half = 0.5 * (a + b)
        if not a < x_half < b:
            return result(Status.ROUNDING_LIMIT,
                          f"rtol = {rtol:g} is below the resolution of double precision at "
                          f"H = {math.exp(a):.6g} (bracket width {math.expm1(b - a):.2g}); "
                          "use rtol ≥ 1e-13")
        if method == "bisect" or yb == ya:
            x_new = x_half
        else:
            x_new = _itp_point(a, b, ya, yb, x_half, eps_projection, n_max, iterations,
                               kappa1)
        y_new = g(x_new)
        iterations += 1
        if math.isnan(y_new):
            return result(Status.PREDICATE_FAILED, f"predicate is NaN at H = {math.exp(x_new):.6g}")
        if y_new > 0:
            b, yb = x_new, y_new
        elif y_new < 0:
            a, ya = x_new, y_new
        else:
            a = b = x_new
            ya = yb = y_new
    return result(Status.CONVERGED, f"bracket width {math.expm1(b - a):.2g} ≤ rtol = {rtol:g} "
                             f"after {iterations} steps")


def _final_estimate(a, b, ya, yb):
    """H at the linear interpolant's zero in the final bracket [a, b] (x = log H).

    It lies in [a, b] because ya ≤ 0 ≤ yb, so the bracket still bounds its error, and on
    a smooth predicate it is far closer to the root than the midpoint (the error of the
    interpolant is O((b − a)²)). For a boolean predicate (ya = −1, yb = +1) it is the
    midpoint.
    """
    if yb == ya:
        return math.exp(0.5 * (a + b))
    x = (yb * a - ya * b) / (yb - ya)
    return math.exp(min(max(x, a), b))


def _itp_point(a, b, ya, yb, x_half, eps, n_max, j, kappa1):
    """One ITP step: interpolate (regula falsi), truncate towards the midpoint, project."""
    # Projection radius: keeps the worst case within n_max steps.
    r = eps * 2.0 ** (n_max - j) - 0.5 * (b - a)
    delta = kappa1 * (b - a) ** ITP_KAPPA2
    x_f = (yb * a - ya * b) / (yb - ya)
    sigma = math.copysign(1.0, x_half - x_f)
    x_t = x_f + sigma * delta if delta <= abs(x_half - x_f) else x_half
    x = x_t if abs(x_t - x_half) <= r else x_half - sigma * r
    # Stay strictly inside the bracket (rounding could land on an end).
    if not (a < x < b):
        x = x_half
    return x


def find_threshold(f: Callable[[float], float], guess: float, rtol: float = 1e-8,
                   method: str = "itp", factor: float = DEFAULT_EXPANSION_FACTOR,
                   max_expansions: int = MAX_EXPANSIONS) -> RootResult:
    """Bracket the root of a monotone predicate from ``guess``, then shrink it to ``rtol``.

    Parameters
    ----------
    f : callable
        Predicate f(H) → float (negative: jams, positive: flows) or bool (True: flows).
    guess : float
        Starting height (> 0); any positive value works, a close one saves evaluations.
    rtol : float
        Relative width of the final bracket, in (0, 1).
    method : {"itp", "bisect"}
        Root finder after bracketing.
    factor, max_expansions
        Bracket expansion (see :func:`find_bracket`).

    Returns
    -------
    RootResult
        ``root = nan`` and a failure ``status`` if no bracket was found or f failed.
    """
    _check_rtol(rtol)
    _check_method(method)
    _check_guess(guess)
    g = _CountedPredicate(f)
    br = _bracket_log(g, math.log(guess), math.log(factor), max_expansions)
    calls = g.calls
    if not br.ok:
        return RootResult(math.nan, br.lo, br.hi, br.f_lo, br.f_hi, calls, calls, 0,
                          br.status, br.message)
    g.calls = 0
    return _shrink(g, math.log(br.lo), math.log(br.hi), br.f_lo, br.f_hi, rtol, method,
                   bracket_calls=calls)
