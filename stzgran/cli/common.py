"""SHIM (removed at integration): these names now live in stzgran.cli and stzgran.budget."""
from stzgran.budget import Timer  # noqa: F401
from stzgran.cli import (max_seconds_option, note_progress, out_option,  # noqa: F401
                         parameter_options, progress, quiet_option, report_written)
