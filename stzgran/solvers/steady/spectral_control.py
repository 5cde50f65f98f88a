"""SHIM (removed at integration): these names now live in stzgran.solvers.steady."""
from stzgran.solvers.steady import (  # noqa: F401
    DEGREES, OUTPUT_INTERVALS, SPECTRAL_SAFETY as SAFETY,
)
