"""SHIM (removed at integration): the H_stop methods now live in stzgran.solvers.thresholds
and their list in stzgran.solvers.threshold_methods."""
