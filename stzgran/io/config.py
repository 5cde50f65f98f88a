"""SHIM (removed at integration): these names now live in stzgran.parameters."""
from stzgran.parameters import load_config, resolve_parameters  # noqa: F401
