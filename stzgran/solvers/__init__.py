"""Solvers: root finding (:mod:`.roots`), the steady Newton solver (:mod:`.steady`), the
time-dependent layer (:mod:`.dynamics`) and shear cell (:mod:`.shear_cell`), a small
least-squares routine, the independent reference (:mod:`.reference`) and the peer a user
would write (:mod:`.peer`).
"""
