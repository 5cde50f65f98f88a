"""Studies: the application layer that strings io, numerics and physics together.

A study computes a set of results and judges them (e.g. :mod:`stzgran.studies.paper`, each
statement of the paper against the numbers stzgran computes). Import order: cli → studies →
io → numerics → physics.
"""
