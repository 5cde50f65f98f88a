"""Analysis of computed or measured results: fitting the model and the comparison laws to
H_stop tables, outcomes and velocities (:mod:`.fitting`).
"""
