"""SHIM (removed at integration): these names now live in stzgran.fitting."""
from stzgran.fitting import (CHI2_1_95, NAMES, TOL, IdentifiableFit, fit_identifiable,  # noqa: F401
                             loo_log_predictions)
