"""SHIM (removed at integration): these names now live in stzgran.solvers.thresholds."""
from stzgran.solvers.thresholds import (  # noqa: F401
    DEFAULT_T_END, PREDICATE_N, DynamicThreshold, check_t_end, dynamic_threshold, dynamic_verdict,
)
