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
