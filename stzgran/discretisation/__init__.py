"""SHIM (removed at integration): the discretisation now lives in stzgran.solvers.mesh."""
