"""SHIM (removed at integration): these names now live in stzgran.solvers.steady."""
from stzgran.solvers.steady import local_model_deviation_estimate  # noqa: F401
