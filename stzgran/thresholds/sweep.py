"""H_stop at one angle and sweeps over angles, for any method of the registry.

:func:`hstop_at` checks the settings, answers H_stop = ∞ below the Coulomb angle for
every method, and otherwise calls the method's per-angle function, found through
:mod:`stzgran.thresholds.registry` (so a run imports only its method's module: the closed
form needs no scipy). The methods are described in :mod:`stzgran.thresholds.exact`,
:mod:`stzgran.thresholds.linear`, :mod:`stzgran.thresholds.nonlinear` and
:mod:`stzgran.thresholds.dynamic`.

Every predicate is a smooth signed function of H with a simple root at H_stop, so the
root finder converges fast and its bracket is a guaranteed error bound for the predicate's
own root (docs/hstop.md, "Why the predicate is well-conditioned").

Below the Coulomb angle (A ≤ 1, θ ≤ Φ) A κ1(H) < 1 at every height because κ1 < 1: no
layer flows, however thick. Then H_stop = ∞ with status ``Status.JAMS_AT_ANY_HEIGHT``.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from stzgran.discretisation.mesh import MAX_INTERVALS, MIN_INTERVALS
from stzgran.errors import InputError
from stzgran.thresholds import registry
from stzgran.thresholds.limits import (
    DEFAULT_RTOL, GRID_SNAP, MAX_ANGLES, RTOL_MAX, RTOL_MIN, check_rtol,
)
from stzgran.thresholds.registry import DEFAULT_METHOD
from stzgran.thresholds.result import HstopResult, jams_at_any_height
from stzgran.model.stz import check_angle, linear_gain
from stzgran.parameters import STZParameters

__all__ = ["DEFAULT_METHOD", "DEFAULT_RTOL", "GRID_SNAP",
           "HstopResult", "MAX_ANGLES", "METHODS", "RTOL_MAX",
           "RTOL_MIN", "check_intervals", "check_method", "check_rtol", "default_intervals",
           "hstop_at", "hstop_sweep", "theta_grid"]

#: Methods computed by :func:`hstop_at` (read from the registry).
METHODS = registry.SWEEP_METHOD_NAMES
#: The methods on a mesh (they take N).
MESHED_METHODS = ("linear", "nonlinear", "dynamic")


def check_method(method: str) -> str:
    """Validate a method name against the sweep's methods."""
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    return method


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
    """Default mesh size N of a method (its registry entry's; 0 for the closed forms,
    which have no mesh)."""
    return registry.method(method).defaults["N"] if method in MESHED_METHODS else 0


def theta_grid(start: float, stop: float, step: float) -> np.ndarray:
    """Angles START, START + STEP, …, up to STOP, STOP included when on the grid.

    Parameters
    ----------
    start, stop, step : float
        Degrees; STEP > 0, STOP ≥ START, at most :data:`MAX_ANGLES` angles, all in
        (0°, 90°).

    Returns
    -------
    ndarray, shape (n,)
        The angles (degrees).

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


def hstop_at(theta_deg: float, params: STZParameters, method: str = DEFAULT_METHOD,
             rtol: float = DEFAULT_RTOL, N: int | None = None, guess: float | None = None,
             root_method: str = "itp", t_end: float | None = None) -> HstopResult:
    """H_stop at one angle.

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees), in (0°, 90°).
    params : STZParameters
    method : str
        One of :data:`METHODS` ("exact", "exact-bisection", "linear", "nonlinear",
        "dynamic").
    rtol : float
        Tolerance on the estimated relative error ``rel_error_estimate``, in (0, 0.1):
        the root finder shrinks its bracket to it, and a result whose whole estimate
        (bracket, discretisation, rounding) exceeds it has status ``tolerance-not-met``
        (its numbers kept; ``ok`` stays True).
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
        :data:`stzgran.thresholds.dynamic.DEFAULT_T_END`).

    Returns
    -------
    HstopResult
    """
    theta = float(check_angle(theta_deg))
    rtol = check_rtol(rtol)
    check_method(method)
    excess = float(linear_gain(math.tan(math.radians(theta)), params)) - 1.0
    if excess <= 0.0:
        return jams_at_any_height(theta, method)
    start = params.ell if guess is None or not math.isfinite(guess) else guess
    if method in MESHED_METHODS:
        N = check_intervals(default_intervals(method) if N is None else N)
    solve = registry.method(method).solver()
    return solve(theta, params, excess=excess, rtol=rtol, N=N, start=start,
                 root_method=root_method, t_end=t_end)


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
        One per angle; check ``result.ok`` (a failed angle has ``hstop = nan``) and
        ``result.status`` (``tolerance-not-met`` where the estimate exceeds rtol).
    """
    thetas = np.atleast_1d(np.asarray(thetas, dtype=float)).ravel()
    if thetas.size > MAX_ANGLES:
        raise InputError(f"{thetas.size} angles is more than the limit of {MAX_ANGLES}")
    check_angle(thetas)
    rtol = check_rtol(rtol)
    check_method(method)
    if method in MESHED_METHODS and N is not None:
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
