"""SHIM (removed at integration): this name now lives in stzgran.solvers.thresholds."""
from stzgran.solvers.thresholds import method_settings  # noqa: F401
