"""Steady profiles: the physical fields assembled from the amplitude solve, or closed forms.

:func:`steady_profile` decides jammed layers by the exact criterion, picks the model
(local closed form, nonlocal Newton, or "auto" by the calibrated deviation estimate of
:mod:`stzgran.solvers.steady.local_model`) and returns a
:class:`~stzgran.solvers.steady.results.SteadyProfile`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from stzgran.discretisation.mesh import Mesh, check_grid_size, uniform_mesh
from stzgran.errors import InputError
from stzgran.model.stz import check_rates, hstop_exact, local_profile, shear_stress
from stzgran.model.steady import steady_temperature
from stzgran.parameters import STZParameters
from stzgran.solvers.steady.amplitude import steady_amplitude
from stzgran.solvers.steady.inputs import DEFAULT_MESH, DEFAULT_N, _check_height, _resolve_mesh
from stzgran.solvers.steady.local_model import local_deviation, local_deviation_estimate
from stzgran.solvers.steady.results import AmplitudeResult, SteadyProfile
from stzgran.solvers.steady.system import MAX_NEWTON_ITER, NEWTON_TOL
from stzgran.status import Status

#: The models :func:`steady_profile` accepts.
MODELS = ("auto", "local", "nonlocal")


def _trapezoid_cumulative(y, f):
    """∫_0^y f dy' by the trapezoid rule on the nodes; y and f shape (n,), result (n,)."""
    out = np.zeros_like(f)
    out[1:] = np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(y))
    return out


def _jammed_profile(theta_deg, H, mesh, method, hstop, message,
                    status=Status.JAMMED, **fields) -> SteadyProfile:
    """Zero rate, temperature and velocity on the mesh's nodes, Δ undefined (NaN).

    ``status`` and ``fields`` (any further SteadyProfile field) let a solver report a
    zero profile that is not an exact jam (an unresolved threshold, a failure).
    """
    zero = np.zeros_like(mesh.y)
    base = dict(iterations=0, residual=0.0)
    base.update(fields)
    return SteadyProfile(float(theta_deg), H, mesh.y, np.full_like(mesh.y, np.nan), zero,
                         zero.copy(), zero.copy(), zero.copy(), status=status, message=message,
                         method=method, N=mesh.N, mesh_kind=mesh.kind, hstop=hstop, **base)


def _profile_from_amplitude(amp: AmplitudeResult, params: STZParameters, hstop,
                            **fields) -> SteadyProfile:
    """The physical fields of an amplitude solution: a = b^{3/2}, ε̇ = a φ, ω = a ψ,
    Δ = φ/(γψ), T = (σ ε̇/α)^{2/3}, u = ∫ 2ε̇ dy; ``fields`` override SteadyProfile fields."""
    mesh = amp.mesh
    y = mesh.y
    sigma = shear_stress(y, amp.H, amp.theta_deg)
    a = amp.b ** 1.5
    rate = a * amp.phi
    omega = a * amp.psi
    Delta = amp.phi / (params.gamma * amp.psi)
    T = steady_temperature(sigma, rate, params)
    u = _trapezoid_cumulative(y, 2.0 * rate)
    base = dict(status=Status.CONVERGED, iterations=amp.iterations, residual=amp.residual,
                message=amp.message, b=amp.b)
    base.update(fields)
    return SteadyProfile(amp.theta_deg, amp.H, y, Delta, T, rate, omega, u,
                         method="nonlocal", N=mesh.N, mesh_kind=mesh.kind, hstop=hstop, **base)


def steady_profile(theta_deg, H, params: STZParameters, N: int = DEFAULT_N, *,
                   model: str = "nonlocal", mesh: Mesh | None = None,
                   mesh_kind: str = DEFAULT_MESH, tol: float = NEWTON_TOL,
                   model_tol: float | None = None, max_iter: int = MAX_NEWTON_ITER,
                   initial: AmplitudeResult | None = None,
                   match_threshold: bool = False) -> SteadyProfile:
    """Steady profile Δ, T, ε̇, ω, u of a layer of height H on a plane inclined at θ.

    The layer is ``"jammed"`` (zero rate and temperature, Δ undefined) when
    H ≤ H_stop(θ) by the exact criterion :func:`stzgran.model.stz.hstop_exact`
    (equivalently γζ tanh(μζ) κ1(H) ≤ 1): it has no flowing steady state there.

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees, in (0, 90)).
    H : float
        Layer height (> 0).
    params : STZParameters
    N : int
        Mesh intervals.
    model : {"nonlocal", "local", "auto"}
        ``"nonlocal"``: the Newton solver of the package docstring. ``"local"``: the
        closed form of :func:`stzgran.model.stz.local_profile` (H ≫ ℓ limit; still jammed
        below H_stop). ``"auto"``: local where :func:`local_deviation_estimate` ≤
        ``model_tol``, nonlocal otherwise.
    mesh, mesh_kind : optional
        Nodes, or the kind of mesh to build (see :func:`steady_amplitude`).
    tol : float
        Newton tolerance (scaled residual).
    model_tol : float, optional
        Accuracy asked of the local model under ``"auto"`` (required then).
    max_iter : int
        Newton cap per start.
    initial : AmplitudeResult, optional
        Continuation start for Newton.
    match_threshold : bool
        Discretisation whose threshold is the exact H_stop (see
        :func:`~stzgran.solvers.steady.system._system_for`).

    Returns
    -------
    SteadyProfile
        ``status`` is :attr:`Status.CONVERGED`, :attr:`Status.JAMMED`,
        :attr:`Status.UNRESOLVED_THRESHOLD` or a failure (then the fields are the last
        iterate's and must not be used).
    """
    if model not in MODELS:
        raise InputError(f"unknown model {model!r}; use one of {', '.join(MODELS)}")
    check_rates(theta_deg, params)
    H = _check_height(H)
    if model == "auto" and (model_tol is None or not model_tol > 0):
        raise InputError("model 'auto' needs a positive tolerance model_tol")
    hstop = float(hstop_exact(theta_deg, params))
    if H <= hstop:
        # A jammed layer needs nodes only to write its zero fields on: a layer too thin
        # (or too thick) for the refined mesh gets them on the uniform one.
        try:
            mesh = _resolve_mesh(H, N, mesh, mesh_kind, params.ell)
        except InputError:
            check_grid_size(N)
            mesh = uniform_mesh(H, int(N))
    else:
        mesh = _resolve_mesh(H, N, mesh, mesh_kind, params.ell)
    if H <= hstop:
        # The exact criterion, never the size of an iterate: no flowing state exists.
        if math.isinf(hstop):
            why = f"θ = {theta_deg:g}° is at or below the Coulomb angle: no layer flows"
        else:
            why = (f"H = {H:g} ≤ H_stop(θ = {theta_deg:g}°) = {hstop:.6g}: "
                   "no flowing steady state")
        return _jammed_profile(theta_deg, H, mesh, "nonlocal" if model == "auto" else model,
                               hstop, why)
    deviation = math.nan
    if model == "auto":
        deviation = local_deviation_estimate(theta_deg, H, params)
        model = "local" if deviation <= model_tol else "nonlocal"
    if model == "local":
        loc = local_profile(theta_deg, H, mesh.y, params)
        return SteadyProfile(float(theta_deg), H, mesh.y, loc.Delta, loc.T, loc.strain_rate,
                             loc.omega, loc.u, Status.CONVERGED, 0, 0.0,
                             "closed-form local solution (H ≫ ℓ limit)", "local", mesh.N,
                             mesh.kind, hstop=hstop, local_deviation=deviation)
    amp = steady_amplitude(theta_deg, H, params, mesh=mesh, tol=tol, max_iter=max_iter,
                           initial=initial, match_threshold=match_threshold)
    solved = dict(iterations=amp.iterations, residual=amp.residual, b=amp.b,
                  local_deviation=deviation)
    if amp.ok and amp.b > 0.0:
        prof = _profile_from_amplitude(amp, params, hstop, **solved)
        return replace(prof, extra={**prof.extra,
                                    "local_deviation_measured": local_deviation(prof, params)})
    if amp.ok:
        return _jammed_profile(
            theta_deg, H, mesh, "nonlocal", hstop,
            (f"H = {H:g} exceeds H_stop = {hstop:.6g} but on this N = {mesh.N} mesh the "
             f"discrete threshold lies above H (b = {amp.b:.3g}); increase N"),
            status=Status.UNRESOLVED_THRESHOLD, **solved)
    failed = dict(solved, status=amp.status, message=amp.message)
    if amp.b > 0:
        return _profile_from_amplitude(amp, params, hstop, **failed)
    return _jammed_profile(theta_deg, H, mesh, "nonlocal", hstop, **failed)
