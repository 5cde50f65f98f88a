"""Solvers: root finding, the steady, time-dependent and reference solvers, the peer."""
