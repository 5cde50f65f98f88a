"""SHIM (removed at integration): these names now live in stzgran.solvers.dynamics."""
from stzgran.solvers.dynamics import GENERIC_INITIAL_STATE, integrate_shear_cell, late_slope  # noqa: F401
