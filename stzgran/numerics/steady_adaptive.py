"""Error-controlled steady profiles: Richardson extrapolation with an a-posteriori estimate.

The nonlocal solver of :mod:`stzgran.numerics.steady` is run in its threshold-matched form
(the discrete threshold is the exact H_stop, so the O(h²) shift that 1/(H/H_stop − 1)
amplifies near the threshold is gone) on nested composite meshes of N, 2N and 4N
intervals. The composite mesh is a smooth map of a uniform parameter s, so the nodes of
the N mesh are every other node of the 2N mesh and nodal values have an error expansion
X_N = X + c₂ h² + c₃ h³ + … away from the threshold.

Levels and estimate
-------------------
With R₁ = (4 X_2N − X_N)/3 and R₂ = (4 X_4N − X_2N)/3 (order-2 Richardson on the nodes
of the coarser mesh of each pair), the reported value is R₂ and its estimate is

    E = SAFETY · max(|R₂ − R₁|, |X_4N − X_2N| · [not asymptotic]) / |R₂|.

|R₂ − R₁| is about the error of R₁; when the extrapolated values converge at order q ≥ 3
it exceeds the error of R₂ by 2^q − 1 ≥ 7. Close to H_stop the surface correction
∝ b (H − y)^(−1/3) leaves a term ∝ N^(−4/3) that Richardson does not remove; then
|R₂ − R₁| ≈ 1.5 × the error of R₂ and SAFETY covers it. The sequence counts as asymptotic
when the plain differences shrink by a factor in [RATIO_MIN, RATIO_MAX] per doubling; if
not (rounding, or a mesh too coarse for the layers), the plain difference of the two finest
levels enters the estimate as well.

Adaptivity: from N = ``N0`` the triple is shifted by one doubling (one new level, two
reused) until E ≤ rtol for u(H), T(0), Δ(0) and the profiles,
or until the finest level would exceed ``max_N`` (the cost cap; beyond
:data:`ROUNDING_N` rounding, amplified by the conditioning of the graded mesh, spoils the
finest levels, so larger caps are refused).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from stzgran.errors import InputError
from stzgran.numerics.mesh import make_mesh
from stzgran.numerics.steady import (
    SteadyProfile, _profile_from_amplitude, steady_amplitude, steady_profile,
)
from stzgran.parameters import STZParameters
from stzgran.physics import hstop_exact

#: Smallest rtol accepted: below ~1e-12 the answers are at double precision's rounding
#: floor (amplified by the mesh's conditioning), so no estimate could certify them.
MIN_RTOL = 1e-12
#: Default relative tolerance of u(H), T(0), Δ(0) and the profiles.
DEFAULT_RTOL = 1e-6
#: Coarsest level N (its triple N, 2N, 4N costs about 1.8 solves at N = 1000).
N0 = 128
#: Finest level, in intervals, beyond which rounding dominates the discretisation error
#: (measured: differences between levels stop shrinking beyond N ≈ 4000–16000 at
#: 1.0001–1.5 H_stop); the largest accepted cap.
ROUNDING_N = 16384
#: Default cap on the finest level (the cost cap).
DEFAULT_MAX_N = ROUNDING_N
#: Safety factor on the level difference (see the module docstring).
SAFETY = 3.0
#: Plain level differences shrinking per doubling by a factor within these bounds count
#: as asymptotic (order between 1 and ~2.6; 4 is pure second order).
RATIO_MIN, RATIO_MAX = 2.0, 6.5
#: Newton tolerance of every level (scaled residual), far below the estimates.
LEVEL_NEWTON_TOL = 1e-12
#: Names of the scalar observables, in the order of ``rel_error_estimate``.
SCALARS = ("u_surface", "T_base", "Delta_base")
#: Fields extrapolated node by node.
FIELDS = ("Delta", "T", "strain_rate", "omega", "u")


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


@dataclass
class ControlledProfile:
    """An extrapolated profile and its estimate.

    Attributes
    ----------
    profile : SteadyProfile
        R₂ on the nodes of the 2N mesh (``status`` ``"converged"``, ``"tolerance-not-met"``,
        ``"jammed"`` or a solver failure).
    rtol : float
    estimate : dict
        Relative error estimates of ``u_surface``, ``T_base``, ``Delta_base`` and
        ``profiles`` (max over the fields of max-norm difference over max-norm field).
    levels : list of int
        The three N of the final triple.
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

    @property
    def met(self) -> bool:
        return bool(self.estimate) and all(v <= self.rtol for v in self.estimate.values())


def _scalars(prof: SteadyProfile) -> np.ndarray:
    return np.array([prof.u[-1], prof.T[0], prof.Delta[0]])


def _level(theta_deg, H, params, N, initial):
    mesh = make_mesh("composite", H, N, ell=params.ell)
    amp = steady_amplitude(theta_deg, H, params, mesh=mesh, tol=LEVEL_NEWTON_TOL,
                           initial=initial, match_threshold=True)
    if not amp.converged and initial is not None:
        amp = steady_amplitude(theta_deg, H, params, mesh=mesh, tol=LEVEL_NEWTON_TOL,
                               match_threshold=True)
    return amp


def _richardson(coarse, fine):
    """(4 X_fine − X_coarse)/3 on the coarse nodes, for arrays or scalars."""
    return (4.0 * fine - coarse) / 3.0


def _estimate(profs):
    """Estimates and R₂ from three profiles on N, 2N, 4N (see the module docstring)."""
    x1, x2, x4 = (_scalars(p) for p in profs)
    r1, r2 = _richardson(x1, x2), _richardson(x2, x4)
    d12, d24 = np.abs(x2 - x1), np.abs(x4 - x2)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = d12 / d24
    asymptotic = (ratio >= RATIO_MIN) & (ratio <= RATIO_MAX)
    # An exact zero difference (both ≤ rounding) is asymptotic enough.
    asymptotic |= (d12 == 0.0) & (d24 == 0.0)
    spread = np.where(asymptotic, np.abs(r2 - r1), np.maximum(np.abs(r2 - r1), d24))
    est = SAFETY * spread / np.abs(r2)
    estimate = {name: float(v) for name, v in zip(SCALARS, est)}
    worst = 0.0
    fields_r2 = {}
    for name in FIELDS:
        a, b, c = (getattr(p, name) for p in profs)
        f_r1 = _richardson(a, b[::2])
        f_r2 = _richardson(b, c[::2])
        fields_r2[name] = f_r2
        scale = float(np.max(np.abs(f_r2)))
        if scale > 0:
            pair = np.abs(f_r2[::2] - f_r1)
            plain = np.abs(c[::4] - b[::2])
            worst = max(worst, float(np.max(np.maximum(pair, plain if not np.all(asymptotic)
                                                       else 0.0))) / scale)
    estimate["profiles"] = SAFETY * worst
    return estimate, fields_r2, r2, ratio


def controlled_profile(theta_deg, H, params: STZParameters, rtol: float = DEFAULT_RTOL, *,
                       max_N: int = DEFAULT_MAX_N, N_start: int = N0) -> ControlledProfile:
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
        Cost cap: the finest level's number of intervals.
    N_start : int
        Coarsest first level.

    Returns
    -------
    ControlledProfile
        ``profile.status`` is ``"converged"`` when every estimate is ≤ rtol,
        ``"tolerance-not-met"`` when the cap was reached first (the values and estimates
        of the last triple are kept), ``"jammed"`` for H ≤ H_stop, or a solver failure.
    """
    rtol = check_rtol(rtol)
    max_N = check_max_n(max_N)
    hstop = float(hstop_exact(theta_deg, params))
    if H <= hstop:
        return ControlledProfile(steady_profile(theta_deg, H, params, N_start), rtol)
    N = max(4, min(int(N_start), max_N // 4))
    amps = {}
    solves = cost = 0
    previous = None

    def solve(n):
        nonlocal solves, cost, previous
        if n not in amps:
            amp = _level(theta_deg, H, params, n, previous)
            solves += 1
            cost += n
            amps[n] = amp
            previous = amp
        return amps[n]

    while True:
        triple = [solve(N * k) for k in (1, 2, 4)]
        bad = next((a for a in triple if not (a.converged and a.b > 0)), None)
        if bad is not None:
            prof = steady_profile(theta_deg, H, params, bad.N, mesh=bad.mesh,
                                  match_threshold=True)
            prof.status = bad.status if not bad.converged else "unresolved-threshold"
            prof.message = f"level N = {bad.N}: {bad.message}"
            return ControlledProfile(prof, rtol, {}, [N, 2 * N, 4 * N], solves, cost)
        profs = [_profile_from_amplitude(a, params, hstop) for a in triple]
        estimate, fields, _, ratio = _estimate(profs)
        worst = max(estimate.values())
        if worst <= rtol or 8 * N > max_N:
            break
        # Doubling reuses two of the three levels, so a sequence of doublings costs
        # about as much as one jump to the final triple, and it never overshoots by more
        # than one level (the estimate's rate varies from N^(−4/3) to N^(−4)).
        N *= 2
    base = profs[1]
    for name, values in fields.items():
        setattr(base, name, values)
    met = worst <= rtol
    base.status = "converged" if met else "tolerance-not-met"
    shown = ", ".join(f"{k} {v:.2g}" for k, v in estimate.items())
    base.message = (f"Richardson on N = {N}, {2 * N}, {4 * N}: estimated relative errors "
                    f"{shown} ({'≤' if met else '>'} rtol {rtol:g})")
    base.iterations = sum(a.iterations for a in amps.values())
    return ControlledProfile(base, rtol, estimate, [N, 2 * N, 4 * N], solves, cost)


# ------------------------------------------------------------------ --model auto


#: Mesh intervals of the calibration solve of the pointwise local deviation.
_POINTWISE_CALIBRATION_N = 1000


def pointwise_local_deviation(profile: SteadyProfile, params: STZParameters) -> float:
    """Largest pointwise deviation of the local closed form from a nonlocal profile.

    max over X ∈ {Δ, T, u} of max_y |X − X_local| / max_y |X|, and over the reported
    scalars u(H), T(0), Δ(0) of their relative deviations: the base boundary layer
    (Δ up, T down over ~ℓ_bl) and the surface layer (Δ → 0 over ~ℓ) are included. These
    layers keep their width and amplitude as H grows, so this does not decay like the
    depth-averaged deviation :func:`stzgran.numerics.steady.local_deviation`.
    """
    from stzgran.physics import local_profile

    loc = local_profile(profile.theta_deg, profile.H, profile.y, params)
    if not loc.flows:
        return math.inf
    worst = 0.0
    for name in ("Delta", "T", "u"):
        mine, theirs = getattr(profile, name), getattr(loc, name)
        worst = max(worst, float(np.max(np.abs(mine - theirs))) / float(np.max(np.abs(mine))))
    for mine, theirs in ((profile.u[-1], loc.u[-1]), (profile.T[0], loc.T[0]),
                         (profile.Delta[0], loc.Delta[0])):
        worst = max(worst, abs(theirs / mine - 1.0))
    return worst


def local_model_deviation_estimate(theta_deg, H, params: STZParameters) -> float:
    """Estimated pointwise deviation of the local closed form at height H (see above).

    Measured on a nonlocal solve at the calibration height H_ref of
    :func:`stzgran.numerics.steady.local_deviation_estimate` (cached per angle). The base
    and surface layers make the pointwise deviation tend to a constant for H ≫ ℓ, ℓ_bl, and
    it is larger for thinner layers, so the estimate is that constant for H ≥ H_ref and
    inf below (the local model is then never certified).
    """
    from stzgran.numerics.steady import _calibration_height

    H_ref = _calibration_height(theta_deg, params)
    if not (math.isfinite(H_ref) and H >= H_ref):
        return math.inf
    return _pointwise_constant(float(theta_deg), params)


@functools.lru_cache(maxsize=64)
def _pointwise_constant(theta_deg, params: STZParameters) -> float:
    from stzgran.numerics.steady import _calibration_height

    prof = steady_profile(theta_deg, _calibration_height(theta_deg, params), params,
                          _POINTWISE_CALIBRATION_N, model="nonlocal")
    return pointwise_local_deviation(prof, params) if prof.flows else math.inf
