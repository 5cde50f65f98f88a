"""Brent's bracketed root finder, for the model's closed forms.

A line-by-line transcription of scipy's ``brentq`` (``scipy/optimize/Zeros/brentq.c``,
itself after Brent 1973, ch. 4): the same iterates, bit for bit, so the closed forms give
the numbers they gave through scipy. It lives here so that the model needs no scipy at
import: ``stzgran hstop`` with the exact method then loads neither scipy nor pandas.
"""

from __future__ import annotations

import math
from typing import Callable

from stzgran.errors import SolverError
from stzgran.status import Status


def brentq(f: Callable[[float], float], xa: float, xb: float, xtol: float, rtol: float,
           maxiter: int) -> float:
    """The root of ``f`` in [xa, xb], where f changes sign.

    Parameters
    ----------
    f : callable float → float
    xa, xb : float
        The bracket; f(xa) and f(xb) have opposite signs (or one is zero).
    xtol, rtol : float
        Stop when the bracket is below ``xtol + rtol·|x|`` (scipy's convention).
    maxiter : int
        Iteration cap.

    Raises
    ------
    SolverError
        If f does not change sign on the bracket, or the cap is reached.
    """
    xpre, xcur = float(xa), float(xb)
    xblk = fblk = spre = scur = 0.0
    fpre, fcur = f(xpre), f(xcur)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if math.copysign(1.0, fpre) == math.copysign(1.0, fcur):
        raise SolverError("brentq: f(a) and f(b) must have different signs",
                          status=Status.NO_BRACKET)
    for _ in range(maxiter):
        if fpre != 0.0 and fcur != 0.0 and \
                math.copysign(1.0, fpre) != math.copysign(1.0, fcur):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # interpolate
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # extrapolate (inverse quadratic)
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):  # good short step
                spre, scur = scur, stry
            else:
                spre = scur = sbis
        else:
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        xcur += scur if abs(scur) > delta else (delta if sbis > 0 else -delta)
        fcur = f(xcur)
    raise SolverError(f"brentq: no convergence in {maxiter} iterations",
                      status=Status.MAX_ITERATIONS)
