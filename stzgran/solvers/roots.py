"""SHIM (removed at integration): these names now live in stzgran.solvers.thresholds."""
from stzgran.solvers.thresholds import RootResult, find_threshold  # noqa: F401
