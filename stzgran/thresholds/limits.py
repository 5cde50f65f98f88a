"""Defaults and accepted ranges of the H_stop sweep, and the checks of its settings that
need no numpy (so that ``stzgran hstop --help`` can show them without loading it)."""

from __future__ import annotations

from stzgran.errors import InputError

#: Default relative tolerance on H_stop: far above rounding (the closed form meets it
#: exactly) and below any experimental precision.
DEFAULT_RTOL = 1e-8
#: Accepted tolerances: rtol must lie strictly between these (above 0.1 a bracket would
#: no longer locate a threshold).
RTOL_MIN, RTOL_MAX = 0.0, 0.1
#: Largest sweep accepted (a sweep is a list of per-angle records, kept in memory).
MAX_ANGLES = 100_000
#: Relative tolerance for "STOP lies on the grid START + k·STEP" (absorbs decimal steps
#: such as 0.1 that are not exact in binary).
GRID_SNAP = 1e-9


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
