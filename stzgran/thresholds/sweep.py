"""SHIM (removed at integration): these names now live in stzgran.solvers.thresholds."""
from stzgran.solvers.threshold_methods import DEFAULT_METHOD, DEFAULT_RTOL, MAX_ANGLES  # noqa: F401
from stzgran.solvers.thresholds import (  # noqa: F401
    HstopResult, check_intervals, default_intervals, hstop_at, hstop_sweep, theta_grid,
)
