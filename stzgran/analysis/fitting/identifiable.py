"""SHIM (removed at integration): these names now live in stzgran.fitting."""
from stzgran.fitting import (COORDINATES, INTERVAL_M_TOL, LIMIT_LAWS, LIMIT_M_TOL,  # noqa: F401
                             LIMIT_NAMES, PROFILE_POINTS, IdentifiableReport, MuProfile,
                             gamma_of, log_hstop_model, m_to_mu, mu_to_m, profile_mu)
