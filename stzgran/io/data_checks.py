"""SHIM (removed at integration): these names now live in stzgran.io.tables."""
from stzgran.io.tables import (  # noqa: F401
    MAX_TABLE_BYTES, check_distinct_columns, check_file_size, check_rows, load_sigma,
    sanity_warnings)
