"""The ``dynamic`` method of the H_stop sweep: bisection on the verdict of the
time-dependent equations integrated to a horizon t_end
(:func:`stzgran.hstop.dynamic.dynamic_threshold`, the integrator of ``stzgran evolve``).

Its result is the bracket [largest jammed H, smallest flowing H] around the band the
horizon leaves undecided (status ``Status.HORIZON_LIMITED``); the band shrinks like
t_end^(-2/3) (about 2.5 % wide at 1e4), so rtol only sets how finely its edges are
located, never below :data:`DYNAMIC_MIN_RTOL`. This module turns that bracket into an
:class:`~stzgran.hstop.result.HstopResult`; the method itself lives in
:mod:`stzgran.hstop.dynamic`.
"""

from __future__ import annotations

import math

from stzgran.errors import InputError
from stzgran.hstop import dynamic
from stzgran.hstop.result import HstopResult
from stzgran.parameters import STZParameters
from stzgran.status import Status

#: The dynamic method locates the edges of its undecided band to at least this relative
#: precision (finer costs integrations without narrowing the band, which the horizon sets).
DYNAMIC_MIN_RTOL = 1e-3


def check_t_end(t_end: float | None, name: str = "t_end") -> float:
    """The horizon (model time units): ``t_end``, or the default when None; finite, > 0
    (else an InputError naming the setting ``name``)."""
    horizon = dynamic.DEFAULT_T_END if t_end is None else float(t_end)
    if not (math.isfinite(horizon) and horizon > 0):
        shown = f"{horizon:g}" if name.startswith("--") else repr(t_end)
        raise InputError(f"{name} must be finite and positive, got {shown}")
    return horizon


def dynamic_hstop(theta: float, params: STZParameters, *, rtol: float, N: int,
                  start: float, t_end: float | None, **_settings) -> HstopResult:
    """The ``dynamic`` method at one angle above Φ.

    Parameters
    ----------
    theta : float
        Inclination (degrees).
    params : STZParameters
    rtol : float
        Relative precision of the band's edges (at least :data:`DYNAMIC_MIN_RTOL`).
    N : int
        Intervals of the graded mesh of the integration.
    start : float
        First height tried (unit of ℓ).
    t_end : float or None
        Horizon (default :data:`stzgran.hstop.dynamic.DEFAULT_T_END`).

    Returns
    -------
    HstopResult
        ``hstop`` the bracket's midpoint; ``nan`` when the bisection reached its
        evaluation cap.
    """
    horizon = check_t_end(t_end)
    found = dynamic.dynamic_threshold(theta, params, t_end=horizon, N=N, H_guess=start,
                                      rel_tol=max(rtol, DYNAMIC_MIN_RTOL))
    row = found.as_hstop_row(horizon)
    if found.status == Status.NO_FLOW:
        row.update(status=Status.JAMS_AT_ANY_HEIGHT, hstop=math.inf)
    elif found.status in (Status.CONVERGED, Status.HORIZON_LIMITED):
        row.update(status=Status(found.status))
    else:
        row.update(status=Status(found.status), hstop=math.nan, rel_error_estimate=math.nan,
                   message=row["message"] + " (bisection stopped at its evaluation cap)")
    return HstopResult(**row)
