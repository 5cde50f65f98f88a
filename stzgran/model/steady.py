"""SHIM (removed at integration): these names now live in stzgran.model."""
from stzgran.model import rate_coefficient, steady_temperature  # noqa: F401
