"""Error-controlled steady profiles: spectral collocation, else extrapolation across nested
meshes; an a-posteriori estimate either way.

:func:`controlled_profile` first raises the degree of the spectral collocation
(:mod:`stzgran.solvers.steady.spectral_control`; geometric convergence, so a few levels
reach 1e-10). Where that misses rtol within its cap (layers within ~1e-5 of H_stop,
where the collocation's rounding floor grows as 1/(G κ1 − 1)), the finite-difference
levels below are solved too and the result with the smaller estimate is reported.

The nonlocal solver of :mod:`stzgran.solvers.steady` runs in its threshold-matched form
(the discrete threshold is the exact H_stop, so the O(h²) shift that 1/(H/H_stop − 1)
amplifies near the threshold is gone) on nested composite meshes of N_k = N_0 2^k
intervals. The composite mesh is a smooth map of a uniform parameter s, so the nodes of
level k are every other node of level k + 1, and nodal values have an error expansion in
powers of h ∝ 1/N:

* away from H_stop, X_N = X + c₂ N⁻² + c₃ N⁻³ + c₄ N⁻⁴ + … (measured: extrapolating N⁻²
  and N⁻⁴ leaves 1e-15 at 20 H_stop; at 2.9 H_stop an N⁻³ term is visible);
* close to H_stop the surface correction ∝ b (H − y)^(−1/3), cut off at H − y ~ b³ (far
  below the last cell), adds a N^(−4/3) term (measured: level differences shrink by
  2^(4/3) = 2.52 per doubling at 1.0001 H_stop).

The extrapolation, its candidates and its estimate are those of
:mod:`stzgran.solvers.steady.extrapolation`.

Adaptivity: levels are added one doubling at a time (every earlier level is reused) until
the estimate meets rtol, until the next level would exceed ``max_N`` (the cost cap;
beyond :data:`ROUNDING_N` rounding spoils the finest levels, so larger caps are refused),
or until a new level makes the estimate grow by ROUNDING_GROWTH (rounding reached earlier,
as for thin layers near H_stop); the smallest estimate seen is reported.
The profiles are reported on the nodes of the coarsest level of the chosen window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from stzgran.discretisation.mesh import check_height_over_ell, composite_mesh
from stzgran.errors import InputError
from stzgran.model.stz import gain_defect, hstop_exact
from stzgran.parameters import STZParameters
from stzgran.solvers.steady.amplitude import steady_amplitude
from stzgran.solvers.steady.local_model import BASE_LAYER_BLS, base_layer_width  # noqa: F401
from stzgran.solvers.steady.profile import (_jammed_profile, _profile_from_amplitude,
                                           steady_profile)
from stzgran.solvers.steady.extrapolation import (
    CONTROLLED, FIELDS, ROUNDING_FLOOR, SAFETY, SCALARS, _best, _plain,
)
from stzgran.solvers.steady.results import SteadyProfile
from stzgran.solvers.steady.spectral_control import SpectralControl, spectral_profile
from stzgran.solvers.steady.system import MAX_NEWTON_ITER
from stzgran.status import Status, shown_against

#: The discretisations :func:`controlled_profile` can use ("auto": spectral, then
#: finite differences if it misses rtol).
METHODS = ("auto", "spectral", "differences")
#: Smallest rtol accepted: below ~1e-12 the answers are at double precision's rounding
#: floor (amplified by the mesh's conditioning), so no estimate could certify them.
MIN_RTOL = 1e-12
#: Default relative tolerance of u(H), T(0), Δ(0) and the profiles.
DEFAULT_RTOL = 1e-6
#: Coarsest level N (levels 64 … 512 cost about one solve at N = 1000).
N0 = 64
#: Finest level, in intervals, beyond which rounding dominates the discretisation error
#: (measured at 24°: level differences stop shrinking between N = 8192 and 16384 at
#: 1.0001 H_stop, and beyond 16384 at 1.01–1.5 H_stop); the largest accepted cap.
ROUNDING_N = 16384
#: Default cap on the finest level (the cost cap).
DEFAULT_MAX_N = ROUNDING_N
#: Relative rounding error of the gain defect G κ1(H) − 1 computed in double precision
#: (κ1 by brentq to 4 eps, G = γζ s/c to a few eps; ×10 margin).
DEFECT_ROUNDING = 1e-14
#: A level whose best estimate exceeds the best one seen by this factor marks the
#: rounding floor: refinement stops there.
ROUNDING_GROWTH = 4.0
#: Newton tolerance of every level (scaled residual), far below the estimates.
LEVEL_NEWTON_TOL = 1e-12


def check_rtol(rtol) -> float:
    """Refuse an rtol that is not a number in [MIN_RTOL, 1)."""
    try:
        value = float(rtol)
    except (TypeError, ValueError):
        raise InputError(f"--rtol {rtol!r}: must be a number, e.g. --rtol 1e-6") from None
    if not (math.isfinite(value) and MIN_RTOL <= value < 1.0):
        raise InputError(f"--rtol {rtol}: must be at least {MIN_RTOL:g} (double precision's "
                         "limit) and below 1, e.g. --rtol 1e-6")
    return value


def check_max_n(max_N) -> int:
    """Refuse a cost cap that leaves no room for three levels or exceeds ROUNDING_N."""
    if int(max_N) != max_N or not 4 * 4 <= max_N <= ROUNDING_N:
        raise InputError(f"--max-N {max_N}: the finest level must be an integer between 16 "
                         f"and {ROUNDING_N} (beyond it rounding errors grow with N instead of "
                         "shrinking)")
    return int(max_N)


@dataclass(frozen=True)
class ControlledProfile:
    """An extrapolated profile and its estimate.

    Attributes
    ----------
    profile : SteadyProfile
        The extrapolated profile on the nodes of the window's coarsest level (``status``
        :attr:`Status.CONVERGED`, :attr:`Status.TOLERANCE_NOT_MET`, :attr:`Status.JAMMED`,
        :attr:`Status.UNRESOLVED_THRESHOLD` or a solver failure).
    rtol : float
    estimate : dict
        Relative error estimates of ``u_surface``, ``T_base``, ``Delta_base`` and
        ``profiles`` (max over the fields of max-norm difference over max-norm field).
    levels : list of int
        N of the levels in the chosen window (all levels solved are in ``solved``).
    scheme : str
        The chosen candidate, e.g. ``"N^-2, N^-4"``, or ``"plain"``.
    solved : list of int
        N of every level solved.
    solves : int
        Total Newton solves (cost, in solves of increasing N).
    cost : int
        Σ N over all levels solved (the work measure of the benchmarks).
    """

    profile: SteadyProfile
    rtol: float
    estimate: dict = field(default_factory=dict)
    levels: list = field(default_factory=list)
    solves: int = 0
    cost: int = 0
    scheme: str = ""
    solved: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Every controlled estimate met rtol (a jammed layer has no estimate: False)."""
        return self.profile.status == Status.CONVERGED and bool(self.estimate)


def _level(theta_deg, H, params, N, initial, max_iter):
    mesh = composite_mesh(H, N, params.ell, base_layer=base_layer_width(theta_deg, params))
    amp = steady_amplitude(theta_deg, H, params, mesh=mesh, tol=LEVEL_NEWTON_TOL,
                           max_iter=max_iter, initial=initial, match_threshold=True)
    if not amp.ok and initial is not None:
        amp = steady_amplitude(theta_deg, H, params, mesh=mesh, tol=LEVEL_NEWTON_TOL,
                               max_iter=max_iter, match_threshold=True)
    return amp


def _defect_floor(theta_deg, H, params) -> float:
    """Rounding floor of u(H) from the gain defect, 1.5 · DEFECT_ROUNDING / (G κ1(H) − 1).

    b ∝ G κ1 − 1 near H_stop and u ∝ b^{3/2}: a rounding δ in G κ1 is a relative error
    1.5 δ/(G κ1 − 1) in u(H), the same at every level, so no level difference shows it
    (measured at 1 + 1e-6 H_stop, 20°, γ = 5, μ = 2, ℓ = 2: 1.6e-9 against the reference
    while the levels agreed to 1e-11).
    """
    defect = gain_defect(theta_deg, H, params)
    return 1.5 * DEFECT_ROUNDING / defect if defect > 0 else math.inf


def controlled_profile(theta_deg, H, params: STZParameters, rtol: float = DEFAULT_RTOL, *,
                       max_N: int = DEFAULT_MAX_N, N_start: int = N0,
                       control: tuple = CONTROLLED,
                       max_iter: int = MAX_NEWTON_ITER,
                       method: str = "auto") -> ControlledProfile:
    """Steady nonlocal profile with relative error ≤ rtol, or an honest estimate.

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees).
    H : float
        Layer height (length unit of ℓ).
    params : STZParameters
    rtol : float
        Relative tolerance of u(H), T(0), Δ(0) and the profiles (max-norm).
    max_N : int
        Cost cap: the finest level's number of intervals (and the spectral levels' Σ n_e).
    N_start : int
        Coarsest level.
    control : tuple of str
        The estimates that must meet rtol (default all of ``CONTROLLED``; benchmarks
        against a peer that reports only the scalars pass :data:`SCALARS`). Every
        estimate is computed and reported either way; ``status`` follows ``control``.
    max_iter : int
        Newton iteration cap of each level (a level that reaches it fails the solve).
    method : {"auto", "spectral", "differences"}
        ``"auto"``: the spectral collocation of
        :mod:`stzgran.solvers.steady.spectral_control` first; if it misses rtol, the
        finite-difference levels and their extrapolation, and the result with the smaller
        estimate. ``"spectral"`` or ``"differences"``: only that one (benchmarks and
        tests of each).

    Returns
    -------
    ControlledProfile
        ``profile.status`` is :attr:`Status.CONVERGED` when every estimate is ≤ rtol,
        :attr:`Status.TOLERANCE_NOT_MET` when the cap was reached first (the best values
        and their estimates are kept), :attr:`Status.JAMMED` for H ≤ H_stop, or a solver
        failure.
    """
    rtol = check_rtol(rtol)
    max_N = check_max_n(max_N)
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    hstop = float(hstop_exact(theta_deg, params))
    if H <= hstop:
        return ControlledProfile(steady_profile(theta_deg, H, params, N_start), rtol)
    check_height_over_ell(H, params.ell)
    chosen = np.array([CONTROLLED.index(name) for name in control])
    floor = ROUNDING_FLOOR + _defect_floor(theta_deg, H, params)
    spectral = None
    if method in ("auto", "spectral"):
        spectral = spectral_profile(theta_deg, H, params, rtol, chosen, floor, hstop,
                                    max_degree=max_N, max_iter=max_iter)
        if spectral.profile is not None and (spectral.profile.ok or method == "spectral"):
            return _from_spectral(spectral, rtol)
    if method == "spectral":
        # No level with an estimate: zero fields marked as a failure (no other solve).
        why = (f"spectral collocation: Newton failed at total degree {spectral.degrees[-1]}"
               if spectral.degrees else
               f"spectral collocation: no level fits the cost cap {max_N}")
        prof = _jammed_profile(theta_deg, H, composite_mesh(H, N_start, params.ell),
                               "nonlocal", hstop, why, status=Status.NOT_CONVERGED)
        return ControlledProfile(prof, rtol, {}, [], 0, 0, "spectral", spectral.degrees)
    differences = _extrapolated(theta_deg, H, params, rtol, max_N, N_start, chosen, floor,
                                hstop, max_iter)
    if spectral is not None and spectral.profile is not None and differences.estimate:
        # Both missed rtol: report the one with the smaller controlled estimate.
        worst = max(spectral.estimate[name] for name in control)
        if worst < max(differences.estimate[name] for name in control):
            return _from_spectral(spectral, rtol)
    return differences


def _from_spectral(spectral: SpectralControl, rtol) -> ControlledProfile:
    return ControlledProfile(spectral.profile, rtol, spectral.estimate, spectral.degrees[-2:],
                             len(spectral.degrees), sum(spectral.degrees), "spectral",
                             list(spectral.degrees))


def _extrapolated(theta_deg, H, params, rtol, max_N, N_start, chosen, floor, hstop,
                  max_iter) -> ControlledProfile:
    """The finite-difference levels and their Richardson extrapolation (see the module
    docstring)."""
    control = [CONTROLLED[i] for i in chosen]
    N = max(4, min(int(N_start), max_N // 4))
    profs, amps = [], []
    best, best_worst, stopped = None, math.inf, ""
    cost = 0
    while True:
        amp = _level(theta_deg, H, params, N, amps[-1] if amps else None, max_iter)
        amps.append(amp)
        cost += N
        if not (amp.ok and amp.b > 0):
            prof = replace(
                steady_profile(theta_deg, H, params, N, mesh=amp.mesh, match_threshold=True),
                status=amp.status if not amp.ok else Status.UNRESOLVED_THRESHOLD,
                message=f"level N = {N}: {amp.message}")
            return ControlledProfile(prof, rtol, {}, [N], len(amps), cost, "",
                                     [a.N for a in amps])
        profs.append(_profile_from_amplitude(amp, params, hstop))
        if len(profs) >= 3:
            result = _best(profs, chosen, floor)
            worst = float(np.max(result[1][chosen]))
            if best is None or worst < best_worst:
                best, best_worst = result, worst
            elif worst > ROUNDING_GROWTH * best_worst:
                # The new level made the estimate grow: rounding has taken over (thin or
                # near-threshold layers reach it below ROUNDING_N), so finer levels cannot
                # help; the best estimate seen is kept.
                stopped = f"; the estimate grew at N = {N} (rounding), so no finer level"
                break
            if best_worst <= rtol:
                break
        if 2 * N > max_N:
            if best is None:
                value, est, window = _plain(profs)
                best = (value, est + floor, window, "plain")
            break
        N *= 2
    value, est, window, scheme = best
    estimate = {name: float(v) for name, v in zip(CONTROLLED, est)}
    base = next(p for p in profs if p.N == window[0])
    _, fields = value
    # Nodal extrapolation of u leaves u(0) = 0 exact; the scalars are the same numbers.
    met = all(estimate[name] <= rtol for name in control)
    shown = ", ".join(f"{k} {shown_against(v, rtol)}" for k, v in estimate.items())
    levels = "/".join(str(n) for n in window)
    base = replace(
        base, **fields,
        status=Status.CONVERGED if met else Status.TOLERANCE_NOT_MET,
        message=(f"{scheme} extrapolation on N = {levels}: estimated relative errors "
                 f"{shown} ({'≤' if met else '>'} rtol {rtol:g}){stopped}"),
        iterations=sum(a.iterations for a in amps))
    return ControlledProfile(base, rtol, estimate, window, len(amps), cost, scheme,
                             [a.N for a in amps])


#: Names other modules read from here; the extrapolation's live in
#: :mod:`stzgran.solvers.steady.extrapolation`.
__all__ = [
    "BASE_LAYER_BLS", "CONTROLLED", "ControlledProfile", "DEFAULT_MAX_N", "DEFAULT_RTOL",
    "DEFECT_ROUNDING", "FIELDS", "LEVEL_NEWTON_TOL", "MIN_RTOL", "N0", "ROUNDING_GROWTH",
    "ROUNDING_N", "SAFETY", "SCALARS", "check_max_n", "check_rtol", "controlled_profile",
]
