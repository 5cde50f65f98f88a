"""SHIM (removed at integration): these names now live in stzgran.solvers.threshold_methods
and stzgran.io.options."""
from stzgran.io.options import check_rtol  # noqa: F401
from stzgran.solvers.threshold_methods import DEFAULT_RTOL, MAX_ANGLES  # noqa: F401
