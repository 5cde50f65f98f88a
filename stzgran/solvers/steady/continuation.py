"""Natural continuation in the layer height H, the last resort of the amplitude solve."""

from __future__ import annotations

import math
from dataclasses import replace

from stzgran.discretisation.mesh import Mesh, make_mesh
from stzgran.model.stz import hstop_exact
from stzgran.solvers.steady.starts import _amplitude_on_mesh

#: Continuation in H (fallback) starts at this multiple of H_stop, …
_CONTINUATION_START = 1.5
#: … with a first height ratio of …
_CONTINUATION_FACTOR = 1.5
#: … never below this ratio, …
_CONTINUATION_MIN_FACTOR = 1.01
#: … and at most this many steps.
_CONTINUATION_MAX_STEPS = 200


def _continue_in_height(theta_deg, mesh: Mesh, params, tol, max_iter, match_threshold=False):
    """Natural continuation in H from near H_stop, where the threshold start is reliable.

    Used only when both direct starts fail (measured: within ~0.1° of the Coulomb angle,
    H ≳ 5 H_stop). Heights grow geometrically by a factor that doubles its exponent after
    a success and is square-rooted after a failure; intermediate meshes are of the same
    kind and size. Returns None if continuation is impossible or stalls.
    """
    hstop = float(hstop_exact(theta_deg, params))
    H = mesh.H
    H_cur = _CONTINUATION_START * hstop
    if not (math.isfinite(hstop) and H_cur < H):
        return None

    def mesh_at(height):
        if height >= H:
            return mesh
        if mesh.kind in ("uniform", "graded", "composite"):
            return make_mesh(mesh.kind, height, mesh.N, ell=params.ell)
        return Mesh(mesh.y * (height / H), height, mesh.kind, mesh.grading)

    prev = _amplitude_on_mesh(theta_deg, mesh_at(H_cur), params, tol, max_iter, None, True,
                              match_threshold)
    total, steps = prev.iterations, 0
    factor = _CONTINUATION_FACTOR
    while prev.ok and steps < _CONTINUATION_MAX_STEPS:
        H_next = min(H, H_cur * factor)
        trial = _amplitude_on_mesh(theta_deg, mesh_at(H_next), params, tol, max_iter, prev,
                                   False, match_threshold)
        total += trial.iterations
        steps += 1
        if trial.ok:
            prev, H_cur = trial, H_next
            if H_cur >= H:
                return replace(
                    trial, iterations=total,
                    message=(f"Newton by continuation in H from {_CONTINUATION_START:g} "
                             f"H_stop converged ({steps} steps, {total} iterations)"))
            factor = factor ** 2
        else:
            factor = math.sqrt(factor)
            if factor < _CONTINUATION_MIN_FACTOR:
                break
    return None
