"""SHIM (removed at integration): these names now live in stzgran.solvers.dynamics."""
from stzgran.solvers.dynamics import DEFAULT_SPACE_RTOL, estimate_spatial_error  # noqa: F401
