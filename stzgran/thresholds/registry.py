"""SHIM (removed at integration): these names now live in stzgran.solvers.threshold_methods."""
from stzgran.solvers.threshold_methods import (  # noqa: F401
    CLI_METHOD_NAMES, DEFAULT_METHOD, METHOD_NAMES, METHODS, VERDICT_METHOD_NAMES, Method, method,
)
