"""SHIM (removed at integration): these names now live in stzgran.model."""
from stzgran.model import (  # noqa: F401
    MAX_MU_ZETA, DepthProfile, LocalProfile, ShearCellState, bagnold_coefficient, check_angle,
    check_rates, coulomb_angle, gain_defect, hstop_exact, kernel_principal_eigenvalue,
    linear_gain, local_profile, shear_cell, shear_stress, steady_residuals,
    strain_rate, stress_ratio)
