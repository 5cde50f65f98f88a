"""The jamming threshold H_stop(θ) by three methods, and sweeps over angles.

Methods (``method=``):

``"exact"``
    The closed form H_stop = (2ℓ/q) arctan(1/q), q = √(A − 1), A = γ tanθ tanh(μ tanθ)
    (:func:`stzgran.model.stz.hstop_exact`, derived there and in the README). Accurate to
    rounding, so it meets every tolerance: it is the default.
``"exact-bisection"``
    A check of the closed form: the bracketing root finder on f(H) = A κ1(H) − 1 with the
    exact kernel eigenvalue κ1 (:func:`stzgran.model.stz.kernel_principal_eigenvalue`).
``"linear"``
    The bracketing root finder on f(H) = A κ_h(H) − 1, κ_h the principal eigenvalue of the
    discretised kernel (:mod:`stzgran.hstop.linear`), Richardson-extrapolated.
``"nonlinear"``
    The bracketing root finder on b(H), the amplitude variable of the steady nonlinear
    problem solved by the profile solver (:mod:`stzgran.hstop.nonlinear`,
    :mod:`stzgran.solvers.steady`), Richardson-extrapolated. Its bracket search starts
    from the linear method's threshold (the b → 0 limit of the same problem) with 1 %
    steps, and both ends are checked by the nonlinear predicate itself.
``"dynamic"``
    Bisection on the verdict of the time-dependent equations integrated to a horizon
    t_end (:func:`stzgran.hstop.dynamic.dynamic_threshold`, the integrator of
    ``stzgran evolve``): flowing, jammed, or undecided when the horizon is too short.
    Its result is the bracket [largest jammed H, smallest flowing H] around the band the
    horizon leaves undecided (status :data:`HORIZON_LIMITED`); the band shrinks like
    t_end^(-2/3) (about 2.5 % wide at 1e4), so rtol only sets how finely its edges are
    located, never below :data:`DYNAMIC_MIN_RTOL`.

Every predicate is a smooth signed function of H with a simple root at H_stop, so the
root finder converges fast and its bracket is a guaranteed error bound for the predicate's
own root (see the README, "Why the predicate is well-conditioned").

Below the Coulomb angle (A ≤ 1, θ ≤ Φ) A κ1(H) < 1 at every height because κ1 < 1: no
layer flows, however thick. Then H_stop = ∞ with status :data:`JAMS_AT_ANY_HEIGHT`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from stzgran.errors import InputError
from stzgran.solvers import roots as bisection
from stzgran.hstop.linear import (
    DEFAULT_INTERVALS, LinearPredicate, discrete_nu, richardson_nu,
)
from stzgran.discretisation.mesh import MAX_INTERVALS, MIN_INTERVALS
from stzgran.parameters import STZParameters
from stzgran.model.stz import check_angle, hstop_exact, kernel_principal_eigenvalue, linear_gain

#: Methods computed by :func:`hstop_at` (the CLI offers exact, linear, nonlinear, dynamic).
METHODS = ("exact", "exact-bisection", "linear", "nonlinear", "dynamic")
#: Status of the dynamic method: H_stop bracketed to the resolution of the horizon.
HORIZON_LIMITED = "horizon-limited"
#: The dynamic method locates the edges of its undecided band to at least this relative
#: precision (finer costs integrations without narrowing the band, which the horizon sets).
DYNAMIC_MIN_RTOL = 1e-3
#: Relative tolerance of the linear solve that gives the nonlinear bracket search its
#: starting guess (a guess only needs to be within the 1 % expansion step).
NONLINEAR_GUESS_RTOL = 1e-6
#: The fastest method meeting any tolerance ≥ rounding: the closed form.
DEFAULT_METHOD = "exact"
#: Default relative tolerance on H_stop.
DEFAULT_RTOL = 1e-8
#: Accepted tolerances: rtol must lie strictly between these.
RTOL_MIN, RTOL_MAX = 0.0, 0.1
#: Largest sweep accepted (a sweep is a list of per-angle records, kept in memory).
MAX_ANGLES = 100_000
#: Status of an angle at or below the Coulomb angle: H_stop = ∞ (no finite layer flows).
JAMS_AT_ANY_HEIGHT = "jams-at-any-height"
#: Status of the closed form.
CLOSED_FORM = "closed-form"
#: Rounding-error multiplier of the closed form's error estimate: tan, tanh, sqrt, arctan
#: and the division each add about one ulp; the cancellation in A − 1 is counted apart.
CLOSED_FORM_ULPS = 8
#: Relative tolerance for "STOP lies on the grid START + k·STEP" (absorbs decimal steps
#: such as 0.1 that are not exact in binary).
GRID_SNAP = 1e-9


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
    status : str
        ``"closed-form"``, ``"converged"``, ``"jams-at-any-height"`` or a failure status
        (``"no-bracket"``, ``"predicate-failed"``, ``"max-iterations"``, a solver status).
    method : str
        Method used.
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
    status: str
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
        return self.status in (CLOSED_FORM, bisection.CONVERGED, JAMS_AT_ANY_HEIGHT,
                               HORIZON_LIMITED)

    def to_dict(self) -> dict:
        return asdict(self)


def check_rtol(rtol) -> float:
    """Validate a relative tolerance on H_stop, in (0, 0.1)."""
    try:
        value = float(rtol)
    except (TypeError, ValueError):
        raise InputError(f"rtol must be a number, got {rtol!r}") from None
    if not (RTOL_MIN < value < RTOL_MAX):
        raise InputError(f"rtol {rtol!r} is outside (0, 0.1); give a relative tolerance "
                         "such as 1e-8")
    return value


def check_intervals(N) -> int:
    """Validate the mesh size of the linear and nonlinear methods (intervals on [0, H]).

    Both also use N/2 for their error estimates, hence the lower bound 2 × MIN_INTERVALS.
    """
    try:
        ok = not isinstance(N, bool) and int(N) == N and N >= 2 * MIN_INTERVALS
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise InputError(f"N must be an integer ≥ {2 * MIN_INTERVALS}, got {N!r}")
    # Richardson uses 2N: that mesh must fit too.
    if 2 * N > MAX_INTERVALS:
        raise InputError(f"N = {N} is too large: the methods also solve on 2N intervals, and "
                         f"at most {MAX_INTERVALS} are accepted; use N ≤ {MAX_INTERVALS // 2}")
    return int(N)


def default_intervals(method: str) -> int:
    """Default mesh size N of a method (0 for the closed forms, which have no mesh)."""
    from stzgran.solvers.dynamics import PREDICATE_N
    from stzgran.hstop.nonlinear import DEFAULT_NONLINEAR_N

    return {"linear": DEFAULT_INTERVALS, "nonlinear": DEFAULT_NONLINEAR_N,
            "dynamic": PREDICATE_N}.get(method, 0)


def theta_grid(start: float, stop: float, step: float) -> np.ndarray:
    """Angles START, START + STEP, …, up to STOP, STOP included when on the grid.

    Parameters
    ----------
    start, stop, step : float
        Degrees; STEP > 0, STOP ≥ START, at most :data:`MAX_ANGLES` angles, all in
        (0°, 90°).

    Raises
    ------
    InputError
        On STEP ≤ 0, STOP < START, too many angles or an angle outside (0°, 90°).
    """
    values = (start, stop, step)
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"theta range {start:g}:{stop:g}:{step:g} must be finite numbers")
    if step <= 0:
        raise InputError(f"theta range step must be positive, got {step:g}")
    if stop < start:
        raise InputError(f"theta range stop {stop:g} is below start {start:g}; "
                         "give START:STOP:STEP with STOP ≥ START")
    # Count before building, so that a huge range is refused without allocating it (and
    # before any float → int conversion: the ratio is inf for a subnormal step).
    ratio = (stop - start) / step * (1 + GRID_SNAP) + GRID_SNAP
    count = math.floor(ratio) + 1 if ratio < MAX_ANGLES else MAX_ANGLES + 1
    if count > MAX_ANGLES:
        many = f"{count}" if ratio < MAX_ANGLES else f"about {ratio:.3g}"
        raise InputError(f"theta range {start:g}:{stop:g}:{step:g} has {many} angles, more "
                         f"than the limit of {MAX_ANGLES}; use a larger step")
    grid = start + step * np.arange(count)
    # Land exactly on STOP (not 31.999999999) when it is on the grid.
    if abs(grid[-1] - stop) <= GRID_SNAP * max(step, abs(stop)):
        grid[-1] = stop
    return check_angle(grid)


def _rounding_error(theta: float, params: STZParameters) -> float:
    """Relative rounding error of H_stop computed from A = γ tanθ tanh(μ tanθ) in doubles.

    Every method evaluates A in double precision, so this is a floor of every method's
    error estimate. |d ln H / d ln(A − 1)| ≤ 1 (README), so the relative error of A − 1
    bounds that of H. It has two sources: the cancellation in A − 1 (ε·A/(A − 1)), and
    the degree-to-radian conversion, whose one-ulp error in θ is amplified by
    d ln tanθ / dθ = 1/(sinθ cosθ) (573 at 89.9°) and by d ln A / d ln tanθ ≤ 2
    (measured: without this term the closed form missed its estimate by up to 14× at
    89.9°, benchmarks/hstop_coverage.py).
    """
    rad = math.radians(theta)
    gain = float(linear_gain(math.tan(rad), params))
    eps = np.finfo(float).eps
    angle = eps * rad / (math.sin(rad) * math.cos(rad))
    return float(CLOSED_FORM_ULPS * eps + (2 * eps + 2 * angle) * gain / (gain - 1.0))


def _closed_form(theta: float, params: STZParameters) -> HstopResult:
    h = float(hstop_exact(theta, params))
    err = _rounding_error(theta, params)
    return HstopResult(theta, h, CLOSED_FORM, "exact", h * (1.0 - err), h * (1.0 + err),
                       err, 0, 0,
                       "closed form (2ℓ/q) arctan(1/q)")


def _exact_predicate(gain: float, ell: float) -> Callable[[float], float]:
    def f(H):
        return gain * kernel_principal_eigenvalue(H, ell) - 1.0
    return f


def _from_root(theta, method, root: bisection.RootResult, extra_error=0.0,
               widen=False) -> HstopResult:
    """The result of a root search; ``extra_error`` is the error of the predicate's root
    against the exact threshold (discretisation, or rounding for exact-bisection).

    With ``widen`` (discretised predicates) the reported bracket is the root finder's
    widened by ``extra_error`` on each side, lo (1 − e), hi (1 + e): the root finder
    brackets the *discrete* threshold, and the widened interval contains the exact one
    whenever the estimate holds.
    """
    if not root.converged:
        return HstopResult(theta, math.nan, root.status, method, root.lo, root.hi, math.nan,
                           root.evaluations, root.iterations, root.message)
    lo, hi = root.lo, root.hi
    if widen:
        lo, hi = lo * (1.0 - extra_error), hi * (1.0 + extra_error)
    return HstopResult(theta, root.root, bisection.CONVERGED, method, lo, hi,
                       float(root.relative_error_bound + extra_error), root.evaluations,
                       root.iterations, root.message)


def _linear_discretisation_error(H: float, ell: float, N: int) -> float:
    """Relative error estimate of the Richardson value of ν (hence of H_stop) at H.

    Two extrapolations, R1 from meshes (M, N) with M = N//2 and R2 from (N, 2N). R1 is
    the less accurate (its O(h⁴) remainder is 4r² = 16 times R2's, r = N/M, measured), so
    |R1 − R2| bounds R2's error with a wide margin. |d ln H / d ln ν| ≤ 1 at the root
    (README), so the relative error of ν bounds that of H.
    """
    coarse = max(MIN_INTERVALS, N // 2)
    r2 = (N / coarse) ** 2
    nu_c = discrete_nu(H, ell, coarse)
    nu_n = discrete_nu(H, ell, N)
    r1 = (r2 * nu_n - nu_c) / (r2 - 1.0)
    r2_value, _ = richardson_nu(H, ell, N)
    return abs(r1 - r2_value) / abs(r2_value)


def hstop_at(theta_deg: float, params: STZParameters, method: str = DEFAULT_METHOD,
             rtol: float = DEFAULT_RTOL, N: int | None = None, guess: float | None = None,
             root_method: str = "itp", t_end: float | None = None) -> HstopResult:
    """H_stop at one angle.

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees), in (0°, 90°).
    params : STZParameters
    method : {"exact", "exact-bisection", "linear", "nonlinear"}
    rtol : float
        Relative width of the root finder's final bracket, in (0, 0.1).
    N : int, optional
        Intervals of the linear method's uniform mesh or of the nonlinear method's
        composite mesh (both also use 2N); default :func:`default_intervals`.
    guess : float, optional
        Starting height of the bracket search (default ℓ; a sweep passes the previous
        angle's result).
    root_method : {"itp", "bisect"}
        Bracketing root finder.
    t_end : float, optional
        Horizon of the dynamic method (default
        :data:`stzgran.hstop.dynamic.DEFAULT_T_END`).

    Returns
    -------
    HstopResult
    """
    theta = float(check_angle(theta_deg))
    rtol = check_rtol(rtol)
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    excess = float(linear_gain(math.tan(math.radians(theta)), params)) - 1.0
    if excess <= 0.0:
        return HstopResult(theta, math.inf, JAMS_AT_ANY_HEIGHT, method, math.inf, math.inf,
                           0.0, 0, 0, "θ ≤ Φ: A κ1(H) < 1 at every H, no layer flows")
    if method == "exact":
        return _closed_form(theta, params)
    start = params.ell if guess is None or not math.isfinite(guess) else guess
    if method == "exact-bisection":
        root = bisection.find_threshold(_exact_predicate(excess + 1.0, params.ell), start,
                                        rtol, method=root_method)
        return _from_root(theta, method, root, extra_error=_rounding_error(theta, params))
    N = check_intervals(default_intervals(method) if N is None else N)
    if method == "dynamic":
        return _dynamic(theta, params, rtol, N, start, t_end)
    if method == "nonlinear":
        return _nonlinear(theta, params, rtol, N, start, root_method)
    predicate = LinearPredicate(excess, params.ell, N)
    root = bisection.find_threshold(predicate, start, rtol, method=root_method)
    extra = (_linear_discretisation_error(root.root, params.ell, N)
             + _rounding_error(theta, params)) if root.converged else 0.0
    return _from_root(theta, method, root, extra_error=extra, widen=True)


def _nonlinear(theta, params, rtol, N, start, root_method) -> HstopResult:
    """The nonlinear method: root of b(H), bracket searched from the linear threshold."""
    from stzgran.hstop.nonlinear import (
        NONLINEAR_BRACKET_FACTOR, PROBE_POINTS, NonlinearPredicate,
    )

    seed = hstop_at(theta, params, "linear", max(rtol, NONLINEAR_GUESS_RTOL), None, start,
                    root_method)
    if not seed.ok:
        return HstopResult(theta, math.nan, seed.status, "nonlinear", seed.bracket_lo,
                           seed.bracket_hi, math.nan, seed.evaluations, seed.iterations,
                           f"linear guess failed: {seed.message}")
    predicate = NonlinearPredicate(theta, params, N)
    root = bisection.find_threshold(predicate, seed.hstop, rtol, method=root_method,
                                    factor=NONLINEAR_BRACKET_FACTOR)
    if not root.converged:
        failure = predicate.last_failure
        res = _from_root(theta, "nonlinear", root)
        return HstopResult(**{**res.to_dict(), "message": res.message
                              + (f"; {failure}" if failure else "")})
    # The slope and noise come from probes around the root, not from the secant over the
    # final bracket: that bracket can be narrower than the predicate's rounding noise
    # (steep slopes), and a secant through two noisy values is then meaningless.
    slope, noise = predicate.probe(root.root)
    extra = (predicate.discretisation_error(root.root, slope, noise)
             + _rounding_error(theta, params)
             if math.isfinite(slope) and math.isfinite(noise) else math.nan)
    if not math.isfinite(extra):
        return HstopResult(theta, math.nan, bisection.PREDICATE_FAILED, "nonlinear", root.lo,
                           root.hi, math.nan, root.evaluations, root.iterations,
                           f"error estimate failed: {predicate.last_failure}")
    res = _from_root(theta, "nonlinear", root, extra_error=extra, widen=True)
    return HstopResult(**{**res.to_dict(), "evaluations": res.evaluations + PROBE_POINTS,
                          "message": res.message
                          + f"; bracket searched from the linear threshold {seed.hstop:.8g}"
                          + f"; {predicate.newton_iterations} Newton iterations"})


def _dynamic(theta, params, rtol, N, start, t_end) -> HstopResult:
    """The dynamic method: bisection on the time integration's flow/jam verdict."""
    from stzgran.hstop import dynamic

    horizon = dynamic.DEFAULT_T_END if t_end is None else float(t_end)
    if not (math.isfinite(horizon) and horizon > 0):
        raise InputError(f"t_end must be finite and positive, got {t_end!r}")
    found = dynamic.dynamic_threshold(theta, params, t_end=horizon, N=N, H_guess=start,
                                       rel_tol=max(rtol, DYNAMIC_MIN_RTOL))
    row = found.as_hstop_row(horizon)
    if found.status == "no-flow":
        row.update(status=JAMS_AT_ANY_HEIGHT, hstop=math.inf)
    elif found.status == "converged":
        row.update(status=bisection.CONVERGED)
    elif found.status == "horizon-limited":
        row.update(status=HORIZON_LIMITED)
    else:
        row.update(hstop=math.nan, rel_error_estimate=math.nan,
                   message=row["message"] + " (bisection stopped at its evaluation cap)")
    return HstopResult(**row)


def hstop_sweep(thetas, params: STZParameters, method: str = DEFAULT_METHOD,
                rtol: float = DEFAULT_RTOL, N: int | None = None,
                callback: Callable[[HstopResult], None] | None = None,
                root_method: str = "itp", t_end: float | None = None) -> list[HstopResult]:
    """H_stop at each angle, in the order given.

    Each numerical solve starts its bracket search from the previous finite result
    (continuation), which saves evaluations on a sorted sweep and costs nothing otherwise.

    Parameters
    ----------
    thetas : array_like, shape (n,)
        Angles (degrees), at most :data:`MAX_ANGLES`.
    params, method, rtol, N, root_method, t_end
        As for :func:`hstop_at`.
    callback : callable, optional
        Called with each angle's result (e.g. to advance a progress bar).

    Returns
    -------
    list of HstopResult
        One per angle; check ``result.ok`` (a failed angle has ``hstop = nan``).
    """
    thetas = np.atleast_1d(np.asarray(thetas, dtype=float)).ravel()
    if thetas.size > MAX_ANGLES:
        raise InputError(f"{thetas.size} angles is more than the limit of {MAX_ANGLES}")
    check_angle(thetas)
    rtol = check_rtol(rtol)
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    if method in ("linear", "nonlinear", "dynamic") and N is not None:
        check_intervals(N)
    results = []
    guess = None
    for theta in thetas:
        res = hstop_at(float(theta), params, method, rtol, N, guess, root_method, t_end)
        if math.isfinite(res.hstop):
            guess = res.hstop
        results.append(res)
        if callback is not None:
            callback(res)
    return results


def method_settings(method: str, *, rtol: float, N: int | None = None,
                    t_end: float | None = None) -> dict:
    """What a method does and with which settings, for a results sidecar.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`.
    rtol : float
        Relative tolerance of the root finder.
    N : int, optional
        Mesh intervals (linear, nonlinear, dynamic).
    t_end : float, optional
        Horizon of the dynamic method (model time units).

    Returns
    -------
    dict
        JSON-ready description: root finder, meshes, Richardson levels, predicate,
        error-estimate rule.
    """
    settings = {
        "rtol": rtol,
        "root_finder": "bracket by doubling H from ell (then from the previous angle's "
                       "H_stop), then ITP on log H until hi/lo - 1 <= rtol",
    }
    if method == "exact":
        settings.update(root_finder=None,
                        formula="H_stop = (2 ell/q) arctan(1/q), q = sqrt(A - 1), "
                                "A = gamma tan(theta) tanh(mu tan(theta)); rtol unused")
    elif method == "linear":
        settings.update(N=N, richardson_meshes=[N, 2 * N], error_estimate_mesh=N // 2,
                        mesh="uniform")
    elif method == "nonlinear":
        from stzgran.hstop.nonlinear import (
            NOISE_SIGMAS, PROBE_HALF_WIDTH, PROBE_POINTS,
        )

        settings.update(N=N, richardson_meshes=[N, 2 * N], error_estimate_mesh=N // 2,
                        noise_probe={"points": PROBE_POINTS,
                                     "relative_half_width": PROBE_HALF_WIDTH,
                                     "sigmas": NOISE_SIGMAS}, mesh="composite",
                        predicate="b = (mean strain rate)^(2/3) of the steady nonlinear "
                                  "problem (stzgran.solvers.steady)",
                        bracket="searched from the linear threshold in steps of 1 %")
    elif method == "dynamic":
        from stzgran.solvers import dynamics

        settings.update(
            N=N, mesh="graded", t_end=t_end, initial_state="uniform (mean-field flow)",
            predicate="verdict of stzgran.solvers.dynamics.classify_arrest on the time "
                      "integration to t_end (flowing / jammed / undecided)",
            root_finder="bracket grown by factors of 2 from ell (then from the previous "
                        "angle's estimate), then bisection of the gaps either side of the "
                        "undecided band until each is <= max(rtol, DYNAMIC_MIN_RTOL)",
            edge_rtol=max(rtol, DYNAMIC_MIN_RTOL),
            verdict_thresholds={"Q_JAM": dynamics.Q_JAM, "Q_LEVEL": dynamics.Q_LEVEL,
                                "Q_FLOW": dynamics.Q_FLOW, "RISE_MIN": dynamics.RISE_MIN,
                                "window_decades": dynamics.WINDOW_DECADES,
                                "min_window_start": dynamics.MIN_WINDOW_START},
            rel_error_estimate="half the relative width of [largest jammed H, smallest "
                               "flowing H]: the resolution of the horizon")
    return settings
