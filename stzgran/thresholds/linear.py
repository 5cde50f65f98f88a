"""SHIM (removed at integration): these names now live in stzgran.solvers.thresholds."""
from stzgran.solvers.thresholds import LINEAR_N as DEFAULT_INTERVALS, LinearPredicate  # noqa: F401
