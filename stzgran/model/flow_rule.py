"""SHIM (removed at integration): these names now live in stzgran.model."""
from stzgran.model import POULIQUEN_BETA, thick_limit_beta  # noqa: F401
