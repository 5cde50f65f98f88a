"""SHIM (removed at integration): these names now live in stzgran.fitting."""
from stzgran.fitting import fit_empirical_law, fit_exponential_law, fit_ngf, rms_log_residual  # noqa: F401
