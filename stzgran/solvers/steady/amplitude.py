"""The amplitude-scaled steady solve at one height: the flow/jam predicate b(H)."""

from __future__ import annotations

from dataclasses import replace

from stzgran.discretisation.mesh import Mesh
from stzgran.model.stz import check_angle
from stzgran.parameters import STZParameters
from stzgran.solvers.steady.continuation import _continue_in_height
from stzgran.solvers.steady.inputs import DEFAULT_MESH, DEFAULT_N, _check_height, _resolve_mesh
from stzgran.solvers.steady.results import AmplitudeResult
from stzgran.solvers.steady.starts import _amplitude_on_mesh
from stzgran.solvers.steady.system import MAX_NEWTON_ITER, NEWTON_TOL


def steady_amplitude(theta_deg, H, params: STZParameters, N: int = DEFAULT_N, *,
                     mesh: Mesh | None = None, mesh_kind: str = DEFAULT_MESH,
                     tol: float = NEWTON_TOL, max_iter: int = MAX_NEWTON_ITER,
                     initial: AmplitudeResult | None = None,
                     match_threshold: bool = False) -> AmplitudeResult:
    """Solve the amplitude-scaled steady problem (2): b = (mean ε̇)^{2/3} and the shape φ.

    This is the flow/jam predicate for root finders: b(H) is smooth and has a simple
    root at the discrete H_stop (which converges to :func:`stzgran.model.stz.hstop_exact`
    at O(N⁻²) on the graded and composite meshes); b > 0 means the layer flows. It never
    decides from "the amplitude looks small": b is computed at b = 0 as easily as
    anywhere else. Cost: O(N) per Newton step.

    Parameters
    ----------
    theta_deg : float
        Inclination in degrees, in (0, 90).
    H : float
        Layer height (> 0), length unit of ℓ.
    params : STZParameters
    N : int
        Number of mesh intervals (ignored when ``mesh`` is given).
    mesh : Mesh, optional
        Nodes to use instead of ``make_mesh(mesh_kind, H, N)``.
    mesh_kind : str
        ``"composite"`` (default), ``"graded"`` or ``"uniform"``.
    tol : float
        Newton tolerance on the max-norm of the scaled residual.
    max_iter : int
        Newton iteration cap per start.
    initial : AmplitudeResult, optional
        A solution at a nearby H (continuation start; tried first).
    match_threshold : bool
        Put the discrete threshold on the exact H_stop (see
        :func:`~stzgran.solvers.steady.system._system_for`); then
        b has its root at :func:`stzgran.model.stz.hstop_exact` itself.

    Returns
    -------
    AmplitudeResult
        Check ``ok``: any status but :attr:`Status.CONVERGED` is a failure and ``b`` is then
        the best iterate, not a solution.
    """
    check_angle(theta_deg)
    H = _check_height(H)
    mesh = _resolve_mesh(H, N, mesh, mesh_kind, params.ell)
    result = _amplitude_on_mesh(theta_deg, mesh, params, tol, max_iter, initial, True,
                                match_threshold)
    if result.ok or initial is not None:
        return result
    continued = _continue_in_height(theta_deg, mesh, params, tol, max_iter, match_threshold)
    if continued is None:
        return result
    return replace(continued, iterations=continued.iterations + result.iterations)
