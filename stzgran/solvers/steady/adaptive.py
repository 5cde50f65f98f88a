"""SHIM (removed at integration): these names now live in stzgran.solvers.steady."""
from stzgran.io.options import check_rtol  # noqa: F401
from stzgran.solvers.steady import (  # noqa: F401
    CONTROLLED, DEFAULT_MAX_N, DEFAULT_RTOL, FIELDS, LEVEL_NEWTON_TOL, METHODS, N0, SAFETY,
    SCALARS, ControlledProfile, check_max_n, controlled_profile,
)
