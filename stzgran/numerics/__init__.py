"""Numerical methods: the nonlocal kernel, steady and time-dependent solvers, root finding."""
