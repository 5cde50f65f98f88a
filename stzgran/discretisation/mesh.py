"""SHIM (removed at integration): these names now live in stzgran.solvers.mesh."""
from stzgran.solvers.mesh import (  # noqa: F401
    H_OVER_ELL_RANGE, MAX_INTERVALS, MIN_INTERVALS, Mesh, check_height_over_ell, graded_mesh,
    make_mesh, trapezoid_weights, uniform_mesh,
)
