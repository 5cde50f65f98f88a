"""The profile work-precision study: the steady solver's u(H) on three meshes, the
error-controlled solver, the scipy solve_bvp peer and the Picard baseline, against the
independent reference."""

from __future__ import annotations

import math
from typing import Callable

from stzgran.thresholds.fixed_point import BASELINE_MAX_ITER, BASELINE_STEP_TOL
from stzgran.parameters import STZParameters
from stzgran.solvers.steady import solve_picard, steady_profile
from stzgran.status import Status
from stzgran.studies.bench.cases import (
    PROFILE_HEIGHTS, PROFILE_THETA, profile_ladders, profile_tolerance_ladders,
)
from stzgran.studies.bench.reference import profile_reference
from stzgran.studies.bench.timing import timed

#: solve_bvp's status code of success (scipy.integrate.solve_bvp: 0 = converged).
_SOLVE_BVP_SUCCESS = 0


def _solver(variant: str, N, tol, H: float, params: STZParameters):
    """(method, zero-argument solve) of one profile configuration."""
    if variant == "picard-dense":
        return "fixed-point", lambda: solve_picard(
            PROFILE_THETA, H, params, N, mesh_kind="uniform", kernel="dense",
            tol=BASELINE_STEP_TOL, max_iter=BASELINE_MAX_ITER)
    if variant == "adaptive":
        from stzgran.solvers.steady.adaptive import SCALARS, controlled_profile

        return "newton", lambda: controlled_profile(PROFILE_THETA, H, params, tol,
                                                    control=SCALARS)
    if variant == "solve_bvp":
        from stzgran.solvers.peer import peer_profile

        return "peer", lambda: peer_profile(PROFILE_THETA, H, params, tol)
    return "newton", lambda: steady_profile(PROFILE_THETA, H, params, N, mesh_kind=variant)


def _reading(variant: str, N, out):
    """(u(H), N, status, iterations, message, estimate) of one solve's result."""
    if variant == "solve_bvp":
        status = (Status.CONVERGED if out["status"] == _SOLVE_BVP_SUCCESS
                  else f"solve_bvp-{out['status']}")
        return out["u_surface"], out["nodes"], status, 0, out["message"], math.nan
    if variant == "adaptive":
        prof = out.profile
        # N is the finest level the error control solved.
        return (float(prof.u[-1]), out.solved[-1], prof.status, prof.iterations,
                prof.message, out.estimate["u_surface"])
    return float(out.u[-1]), N, out.status, out.iterations, out.message, math.nan


def profile_work_precision(params: STZParameters, quick: bool,
                           callback: Callable[[dict], None] | None = None):
    """Rows of the profile study and the references used (one per height).

    Fixed-N ladders of the plain solver on three meshes and the Picard baseline, plus
    tolerance ladders of the error-controlled solver (``adaptive``: rtol on u(H), T(0),
    Δ(0); N is its finest level) and of the scipy solve_bvp peer (``solve_bvp``: its tol;
    N is its final node count).

    Returns
    -------
    (list of dict, dict)
        The rows (columns of ``work_precision.csv``) and {H: reference} (see
        :func:`~stzgran.studies.bench.reference.profile_reference`).
    """
    mode = "quick" if quick else "full"
    rows, refs = [], {}
    for H in PROFILE_HEIGHTS[mode]:
        ref = profile_reference(PROFILE_THETA, H, params)
        refs[H] = ref
        tasks = [(v, N, math.nan) for v, N in profile_ladders(quick)]
        tasks += [(v, None, t) for v, t in profile_tolerance_ladders(quick)]
        for variant, N, tol in tasks:
            method, solve = _solver(variant, N, tol, H, params)
            meas = timed(solve, mode)
            u_h, N, status, iterations, message, estimate = _reading(variant, N, meas.value)
            rows.append(dict(
                study="profile", method=method, variant=variant,
                label=f"profile {method} ({variant})", baseline=variant == "picard-dense",
                theta_deg=PROFILE_THETA, H=H, N=N, rtol=tol, options="",
                value=u_h, reference=ref["u"], reference_kind=ref["kind"],
                rel_error=abs(u_h / ref["u"] - 1.0), rel_error_estimate=estimate,
                time_s=meas.seconds, cpu_s=meas.cpu_seconds, repeats=meas.repeats,
                evaluations=1, iterations=iterations, status=status,
                ok=status == Status.CONVERGED, message=message))
            if callback is not None:
                callback(rows[-1])
    return rows, refs


def count_profile_tasks(quick: bool) -> int:
    """Rows :func:`profile_work_precision` will produce."""
    return len(PROFILE_HEIGHTS["quick" if quick else "full"]) * (
        len(profile_ladders(quick)) + len(profile_tolerance_ladders(quick)))
