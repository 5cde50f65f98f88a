"""SHIM (removed at integration): these names now live in stzgran.solvers.thresholds."""
from stzgran.solvers.thresholds import (  # noqa: F401
    NONLINEAR_BRACKET_FACTOR, NONLINEAR_GUESS_RTOL, NONLINEAR_N as DEFAULT_NONLINEAR_N,
    NonlinearPredicate,
)
