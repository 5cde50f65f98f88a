"""Discretisation of the depth: meshes on [0, H] (:mod:`.mesh`) and the nonlocal creation
kernel's O(N) operator on them (:mod:`.kernel`).
"""
