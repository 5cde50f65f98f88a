"""Inputs of the steady solvers: the layer height and the mesh."""

from __future__ import annotations

import math

from stzgran.discretisation.mesh import (Mesh, check_grid_size, check_height_over_ell,
                                         make_mesh)
from stzgran.errors import InputError

#: Default number of mesh intervals. Measured relative errors of u(H), T(0), Δ(0) at this N
#: (θ = 24°, benchmarks/profile_convergence.py): ≤ 1.4e-6 for H = 5, 40, 400; ≤ 4e-6 at
#: 1.5 H_stop; ≤ 2e-4 at 1.01 H_stop, where the amplitude itself is ~1e-4 of H = 5's.
DEFAULT_N = 1000
#: Default mesh: refined at the base (ℓ-wide kernel layer) and graded at the surface.
DEFAULT_MESH = "composite"


def _check_height(H) -> float:
    """H as a float, or an InputError unless it is a finite positive number."""
    try:
        H = float(H)
    except (TypeError, ValueError):
        raise InputError(f"layer height H must be a number, got {H!r}") from None
    if not (math.isfinite(H) and H > 0):
        raise InputError(f"layer height H must be finite and positive, got {H!r}")
    return H


def _resolve_mesh(H, N, mesh, mesh_kind, ell) -> Mesh:
    """The given mesh (checked against H), or a new one of ``mesh_kind`` with N intervals."""
    if mesh is not None:
        if not math.isclose(mesh.H, H, rel_tol=1e-12):
            raise InputError(f"mesh height {mesh.H} differs from H = {H}")
        return mesh
    check_grid_size(N)
    check_height_over_ell(H, ell)
    return make_mesh(mesh_kind, H, int(N), ell=ell)
