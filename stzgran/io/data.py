"""SHIM (removed at integration): these names now live in stzgran.io.tables."""
from stzgran.io.tables import (  # noqa: F401
    BUNDLED_TABLES, DEFAULT_HSTOP_COLUMN, DEFAULT_TABLE, DEFAULT_THETA_COLUMN, HstopTable,
    as_hstop_table, bundled_table_path, load_hstop_table, mark_bundled, resolve_data)
