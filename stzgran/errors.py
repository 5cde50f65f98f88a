"""SHIM (removed at integration): these names now live in stzgran.status."""
from stzgran.status import InputError, SolverError  # noqa: F401
