"""SHIM (removed at integration): these names now live in stzgran.fitting."""
from stzgran.fitting import (CHI2_1_95, COST_ROUNDING, ELL_RANGE, MAX_NFEV, NAMES,  # noqa: F401
                             PHI_MIN_DEG, PHI_OFFSETS_DEG, TOL, IdentifiableFit,
                             fit_identifiable, loo_log_predictions)
