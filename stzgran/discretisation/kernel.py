"""SHIM (removed at integration): these names now live in stzgran.solvers.mesh."""
from stzgran.solvers.mesh import KernelOperator, mass_matrix, tridiagonal_product  # noqa: F401
