"""SHIM (removed at integration): these names now live in stzgran.parameters."""
from stzgran.parameters import MAX_RTOL, MIN_RTOL, check_positive, check_rtol  # noqa: F401
