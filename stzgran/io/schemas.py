"""SHIM (removed at integration): these names now live in stzgran.io.output."""
from stzgran.io.output import (  # noqa: F401
    HSTOP_COLUMNS, PROFILE_COLUMNS, STABILITY_COLUMNS, WORK_PRECISION_COLUMNS)
