"""SHIM (removed at integration): these names now live in stzgran.fitting."""
from stzgran.fitting import (BAND_METHOD, LEVEL, Z_975, IdentifiableFit,  # noqa: F401
                             loo_log_predictions)
