"""Checks of option values the studies share; each message names the option.

The command line parses an option into a number; whether the number is usable is the
study's question (it may be called without the command line), so the check lives here,
below both, and its message names the option the way the user typed it.
"""

from __future__ import annotations

import math

from stzgran.errors import InputError


def check_positive(option: str, value: float) -> float:
    """``value`` if it is finite and positive.

    Parameters
    ----------
    option : str
        The option's name as typed (``"--t-end"``), for the message.
    value : float

    Raises
    ------
    InputError
        If ``value`` is zero, negative, infinite or NaN.
    """
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{option} must be finite and positive, got {value:g}")
    return value


#: Tightest relative tolerance any method accepts: a few hundred ulps of a double, the
#: level below which rounding, not the discretisation, decides the error.
MIN_RTOL = 1e-12
#: Loosest relative tolerance accepted: above it a bracket or an estimate no longer
#: locates a threshold or resolves a profile.
MAX_RTOL = 0.1


def check_rtol(rtol, name: str = "rtol", minimum: float = MIN_RTOL,
               maximum: float = MAX_RTOL) -> float:
    """The one validator of a relative tolerance: ``rtol`` as a float in [minimum, maximum].

    Parameters
    ----------
    rtol : float
        The tolerance given (a bool is refused: it is not a number).
    name : str
        How the message names it (``"rtol"`` for the API, ``"--rtol"`` for the CLI).
    minimum, maximum : float
        The accepted range; a method that cannot reach ``MIN_RTOL`` passes its own floor.

    Raises
    ------
    InputError
        If ``rtol`` is not a real number in the range.
    """
    if isinstance(rtol, bool):
        raise InputError(f"{name} must be a number, got {rtol!r}")
    try:
        value = float(rtol)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, e.g. {name} 1e-8, got {rtol!r}") from None
    if not (math.isfinite(value) and minimum <= value <= maximum):
        raise InputError(f"{name} {rtol!r} is outside [{minimum:g}, {maximum:g}]; give a "
                         "relative tolerance such as 1e-8")
    return value
