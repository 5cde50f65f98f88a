"""SHIM (removed at integration): these names now live in stzgran.studies.hstop."""
from stzgran.studies.hstop import CLI_METHOD_NAMES as CLI_METHODS  # noqa: F401
from stzgran.studies.hstop import DEFAULT_N, DEFAULT_T_END  # noqa: F401
