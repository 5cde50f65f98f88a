"""The Picard (fixed-point) baseline of the steady problem, kept for benchmarks.

Its start and its naive "decayed" verdict are also what the fixed-point H_stop method
(:mod:`stzgran.thresholds.fixed_point`) bisects on; :func:`picard_start_amplitude` is the one
home of that start's size.
"""

from __future__ import annotations

import math

import numpy as np

from stzgran.discretisation.mesh import Mesh
from stzgran.errors import InputError
from stzgran.model.stz import (
    bagnold_coefficient, check_angle, check_rates, hstop_exact, shear_stress,
    stress_ratio,
)
from stzgran.model.steady import rate_coefficient, steady_temperature
from stzgran.parameters import STZParameters
from stzgran.solvers.steady.inputs import DEFAULT_N, _check_height, _resolve_mesh
from stzgran.solvers.steady.profile import _trapezoid_cumulative
from stzgran.solvers.steady.results import SteadyProfile
from stzgran.solvers.steady.starts import _positive_cubic_root
from stzgran.solvers.steady.system import _system_for
from stzgran.status import Status

#: Fixed-point iteration cap of the Picard baseline.
MAX_PICARD_ITER = 20000
#: Picard's naive "jammed" heuristic: amplitude below this fraction of the initial one.
#: Only the baseline uses it; the real solvers decide flow by the exact criterion.
PICARD_DECAY = 1e-8


def _start_coefficient(theta_deg: float, params: STZParameters) -> float:
    """The coefficient K of Picard's start ε̇ = (g K)^{3/2}: the model's Bagnold coefficient
    where it is positive, else sinh(μζ) (at or below the Coulomb angle: an upper bound of
    the rate, from ε̇^{2/3} ≤ g s in (1))."""
    bagnold = float(bagnold_coefficient(float(stress_ratio(theta_deg)), params))
    return bagnold if bagnold > 0 else math.sinh(check_rates(theta_deg, params))


def picard_start_amplitude(theta_deg: float, H: float, params: STZParameters) -> float:
    """Max strain rate of :func:`solve_picard`'s start, the local closed form at the base.

    The start is ε̇ = (g K)^{3/2}, g = E0 (σ/α)^{1/3} (:func:`_start_coefficient` for K);
    its maximum is at the base, σ = H sin θ. ``PICARD_DECAY`` times it is the "decayed"
    level of the naive verdict.

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees), in (0, 90) with μ tan θ within the model's range.
    H : float
        Layer height (length unit of ℓ).
    params : STZParameters

    Returns
    -------
    float
        The start's max strain rate (time⁻¹).
    """
    g0 = float(rate_coefficient(shear_stress(0.0, H, theta_deg), params))
    return (g0 * _start_coefficient(theta_deg, params)) ** 1.5


def solve_picard(theta_deg, H, params: STZParameters, N: int = DEFAULT_N, *,
                 mesh: Mesh | None = None, mesh_kind: str = "uniform", kernel: str = "dense",
                 tol: float = 1e-8, max_iter: int = MAX_PICARD_ITER) -> SteadyProfile:
    """The straightforward baseline: fixed-point (Picard) iteration on ε̇.

    Each sweep computes ω = ζ K_ℓ[ε̇] and solves the local equation (1) for ε̇ at every
    node, starting from the local closed form (or, at or below the Coulomb angle, from the
    upper bound ε̇ = (g s)^{3/2}). The map is monotone, and near H_stop its linearisation
    has spectral radius → 1, so the number of sweeps grows without bound there; its
    stopping test (relative change ≤ ``tol``) also understates the error by 1/(1 − ρ).
    It is kept for benchmarks, not used by the command line.

    Parameters
    ----------
    theta_deg, H, params, N, mesh, mesh_kind
        As for :func:`steady_amplitude` (default mesh: uniform).
    kernel : {"dense", "fast"}
        ``"dense"``: the O(N²) product-integration matrix
        (:meth:`KernelOperator.dense_quadrature_matrix`); ``"fast"``: the O(N) operator.
    tol : float
        Stop when max |Δε̇| ≤ tol · max ε̇.
    max_iter : int
        Sweep cap.

    Returns
    -------
    SteadyProfile
        ``method`` ``"picard-dense"`` or ``"picard-fast"``; ``status``
        :attr:`Status.CONVERGED`, :attr:`Status.DECAYED` (the amplitude fell below
        ``PICARD_DECAY`` of its start, :func:`picard_start_amplitude`: the naive "looks
        jammed" verdict, reported as such and not as a decision) or
        :attr:`Status.MAX_ITERATIONS`.
    """
    if kernel not in ("dense", "fast"):
        raise InputError(f"unknown kernel {kernel!r}; use 'dense' or 'fast'")
    check_angle(theta_deg)
    H = _check_height(H)
    mesh = _resolve_mesh(H, N, mesh, mesh_kind, params.ell)
    system = _system_for(theta_deg, mesh, params)
    op = system.op
    if kernel == "dense":
        W = op.dense_quadrature_matrix()
        smooth = W.__matmul__
    else:
        smooth = op.apply
    sigma = shear_stress(mesh.y, H, theta_deg)
    g = system.g
    inv_g = np.where(system.free, 1.0 / system.g_safe, np.inf)
    rate = (g * _start_coefficient(theta_deg, params)) ** 1.5
    start = picard_start_amplitude(theta_deg, H, params)
    status, it, change = Status.MAX_ITERATIONS, 0, math.inf
    omega = system.zeta * smooth(rate)
    for it in range(1, max_iter + 1):
        new = _positive_cubic_root(inv_g, system.c / (system.gamma * omega), system.s) ** 3
        top = float(np.max(new))
        change = float(np.max(np.abs(new - rate))) / top if top > 0 else 0.0
        rate = new
        omega = system.zeta * smooth(rate)
        if top < PICARD_DECAY * start:
            status = Status.DECAYED
            break
        if change <= tol:
            status = Status.CONVERGED
            break
    Delta = rate / (params.gamma * omega)
    T = steady_temperature(sigma, rate, params)
    u = _trapezoid_cumulative(mesh.y, 2.0 * rate)
    message = {
        Status.CONVERGED: f"Picard converged in {it} sweeps (relative change {change:.2g})",
        Status.DECAYED: f"amplitude decayed below {PICARD_DECAY:g} of its start after {it} sweeps",
        Status.MAX_ITERATIONS: f"Picard did not converge in {max_iter} sweeps "
                               f"(relative change {change:.2g})"}[status]
    return SteadyProfile(float(theta_deg), H, mesh.y, Delta, T, rate, omega, u, status, it,
                         change, message, f"picard-{kernel}", mesh.N, mesh.kind,
                         hstop=float(hstop_exact(theta_deg, params)))
