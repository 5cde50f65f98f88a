"""The configurations the bench measures: the H_stop ladders, the profile ladders and the
angles of the work-precision study."""

from __future__ import annotations

import math
from dataclasses import dataclass

from stzgran.errors import InputError
from stzgran.thresholds.fixed_point import (
    BASELINE_FLOW_FRACTION, BASELINE_MAX_ITER, BASELINE_N, BASELINE_RTOL,
)
from stzgran.thresholds.linear import DEFAULT_INTERVALS
from stzgran.thresholds.nonlinear import DEFAULT_NONLINEAR_N
from stzgran.model.stz import MAX_MU_ZETA, check_rates, coulomb_angle
from stzgran.parameters import STZParameters

#: Angles of the work-precision study: Φ + NEAR_PHI_DEG (near the Coulomb angle, where
#: H_stop ≈ 9/√(θ − Φ) diverges), MID_DEG and STEEP_DEG for the paper's parameters.
NEAR_PHI_DEG = 0.2
MID_DEG = 24.0
STEEP_DEG = 60.0
#: Offsets above Φ of the stability grid's near-Φ angles (degrees); the largest bounds
#: the Φ a parameter set may have (:func:`check_bench_parameters`).
NEAR_PHI_OFFSETS = (0.05, 0.2, 0.5)
#: Steepest angle used for an extreme set whose Φ is above 50° (halfway to 89°).
EXTREME_STEEP_CAP = 89.0

#: Tolerance of the root finder in the N ladders: small enough that the bracket never
#: limits the error above 1e-12 (linear) / 1e-10 (nonlinear, whose b has residual-level
#: noise ~1e-12 near its root).
LINEAR_LADDER_RTOL = 1e-12
NONLINEAR_LADDER_RTOL = 1e-10

#: Profile study: angle (degrees) and heights (the paper's Fig. 1 heights).
PROFILE_THETA = 24.0
PROFILE_HEIGHTS = {"full": (5.0, 40.0), "quick": (10.0,)}
#: Meshes of the profile solver compared.
PROFILE_MESHES = ("uniform", "graded", "composite")
#: Tolerances of the profile study's error-controlled solver and solve_bvp peer ladders.
PROFILE_TOLERANCES = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)


@dataclass(frozen=True)
class Case:
    """One configuration of one H_stop method (a point of a work-precision ladder).

    Attributes
    ----------
    method : str
        One of :data:`~stzgran.studies.bench.vocabulary.METHODS`.
    variant : str
        Ladder it belongs to (e.g. ``"richardson"``, ``"raw"``, ``"rtol"``, ``"dense"``).
    N : int or None
        Mesh intervals (None for the closed forms).
    rtol : float or None
        Root-finder tolerance (or the dynamic method's bracket tolerance).
    options : tuple of (str, value)
        Further settings (fixed-point cap and τ, dynamic horizon).
    baseline : bool
        The straightforward baseline's own configuration (the ratios' denominator).
    """

    method: str
    variant: str
    N: int | None = None
    rtol: float | None = None
    options: tuple = ()
    baseline: bool = False

    def option(self, name, default=None):
        """The value of one of :attr:`options` (``default`` if it is not set)."""
        return dict(self.options).get(name, default)

    def label(self) -> str:
        return f"{self.method} ({self.variant})"


def _ladder(method, variant, Ns=(None,), rtols=(None,), baseline_N=None, **options):
    """Every (N, rtol) pair as a Case; the one at ``baseline_N`` is the baseline."""
    opts = tuple(sorted(options.items()))
    return [Case(method, variant, N, r, opts,
                 baseline=baseline_N is not None and N == baseline_N)
            for N in Ns for r in rtols]


def hstop_cases(quick: bool) -> list[Case]:
    """The work-precision ladders of every H_stop method (reduced with ``quick``)."""
    if quick:
        return (_ladder("exact", "closed-form")
                + _ladder("exact-bisection", "rtol", rtols=(1e-4, 1e-10))
                + _ladder("linear", "richardson", Ns=(8, 32, 128), rtols=(LINEAR_LADDER_RTOL,))
                + _ladder("linear", "raw", Ns=(8, 32, 128), rtols=(LINEAR_LADDER_RTOL,))
                + _ladder("nonlinear", "richardson", Ns=(16, 64),
                          rtols=(NONLINEAR_LADDER_RTOL,))
                + _ladder("nonlinear", "raw", Ns=(16, 64), rtols=(NONLINEAR_LADDER_RTOL,))
                + _ladder("fixed-point", "dense", Ns=(25,), rtols=(1e-3,), baseline_N=25,
                          max_iter=300, flow_fraction=BASELINE_FLOW_FRACTION)
                + _ladder("dynamic", "horizon", Ns=(32,), rtols=(2e-2,), t_end=1e3))
    pow2 = (8, 16, 32, 64, 128, 256, 512, 1024)
    return (_ladder("exact", "closed-form")
            + _ladder("exact-bisection", "rtol", rtols=(1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12))
            + _ladder("linear", "richardson", Ns=pow2, rtols=(LINEAR_LADDER_RTOL,))
            + _ladder("linear", "raw", Ns=pow2, rtols=(LINEAR_LADDER_RTOL,))
            + _ladder("linear", "rtol", Ns=(DEFAULT_INTERVALS,),
                      rtols=(1e-2, 1e-4, 1e-6, 1e-8, 1e-10))
            + _ladder("nonlinear", "richardson", Ns=(16, 32, 64, 128, 256, 500, 1000),
                      rtols=(NONLINEAR_LADDER_RTOL,))
            + _ladder("nonlinear", "raw", Ns=(16, 32, 64, 128, 256, 512, 1024, 2048),
                      rtols=(NONLINEAR_LADDER_RTOL,))
            + _ladder("nonlinear", "rtol", Ns=(DEFAULT_NONLINEAR_N,),
                      rtols=(1e-2, 1e-4, 1e-6, 1e-8))
            + _ladder("fixed-point", "dense", Ns=(25, 50, 100, 200), rtols=(BASELINE_RTOL,),
                      baseline_N=BASELINE_N, max_iter=BASELINE_MAX_ITER,
                      flow_fraction=BASELINE_FLOW_FRACTION)
            + _ladder("fixed-point", "dense-tau", Ns=(BASELINE_N,), rtols=(BASELINE_RTOL,),
                      max_iter=BASELINE_MAX_ITER, flow_fraction=1e-2)
            + _ladder("fixed-point", "dense-tau", Ns=(BASELINE_N,), rtols=(BASELINE_RTOL,),
                      max_iter=BASELINE_MAX_ITER, flow_fraction=1e-5)
            + _ladder("fixed-point", "fast-kernel", Ns=(BASELINE_N, 400),
                      rtols=(BASELINE_RTOL,), max_iter=BASELINE_MAX_ITER,
                      flow_fraction=BASELINE_FLOW_FRACTION, kernel="fast")
            + [c for t_end in (1e3, 1e4, 1e5, 1e6)
               for c in _ladder("dynamic", "horizon", Ns=(32,), rtols=(2e-3,), t_end=t_end)]
            + _ladder("dynamic", "mesh", Ns=(64, 128), rtols=(2e-3,), t_end=1e4))


def profile_ladders(quick: bool):
    """(variant, N) pairs of the profile study."""
    if quick:
        steady = [(m, N) for m in PROFILE_MESHES for N in (25, 100, 400)]
        return steady + [("picard-dense", N) for N in (25, 100)]
    Ns = (25, 50, 100, 200, 400, 800, 1600, 3200, 6400)
    return ([(m, N) for m in PROFILE_MESHES for N in Ns]
            + [("picard-dense", N) for N in (25, 50, 100, 200, 400, 800)])


def profile_tolerance_ladders(quick: bool):
    """(variant, tolerance) pairs of the error-controlled solver and of the solve_bvp peer."""
    tols = (1e-3, 1e-6) if quick else PROFILE_TOLERANCES
    return [("adaptive", t) for t in tols] + [("solve_bvp", t) for t in tols]


def check_bench_parameters(params: STZParameters) -> float:
    """Φ (degrees) if the study's angles above it fit below :data:`EXTREME_STEEP_CAP`,
    else an InputError naming Φ (not an angle the user never typed). Also refuses, before
    any work, a missing mpmath: the profile study's independent reference needs it."""
    import importlib.util

    if importlib.util.find_spec("mpmath") is None:
        raise InputError("stzgran bench needs mpmath for the independent reference of its "
                         "profile study: pip install mpmath (or pip install -e '.[test]')")
    try:
        check_rates(PROFILE_THETA, params)
    except InputError as exc:
        raise InputError(f"the profile study of stzgran bench runs at θ = {PROFILE_THETA:g}°, "
                         f"where {str(exc).split('; use')[0]}; use μ ≤ "
                         f"{MAX_MU_ZETA / math.tan(math.radians(PROFILE_THETA)):.4g}") from None
    phi = coulomb_angle(params)
    if phi + max(NEAR_PHI_OFFSETS) >= EXTREME_STEEP_CAP:
        raise InputError(
            f"the Coulomb angle Φ = {phi:.6g}° (γ = {params.gamma:g}, μ = {params.mu:g}) "
            f"leaves no flowing angle below {EXTREME_STEEP_CAP:g}° to benchmark; Φ falls as "
            f"γ μ grows: use a larger γ or μ (Φ ≤ "
            f"{EXTREME_STEEP_CAP - max(NEAR_PHI_OFFSETS):g}° is needed)")
    return phi


def work_precision_angles(params: STZParameters) -> tuple[float, ...]:
    """Near Φ, mid-range and steep angles (degrees) for a parameter set.

    Φ + 0.2°, then 24° and 60° for the paper's parameters; for a set whose Φ is above
    24° the mid and steep angles move to the thirds of (Φ, 89°).
    """
    phi = coulomb_angle(params)
    near = phi + NEAR_PHI_DEG
    if phi + 1.0 < MID_DEG:
        return (near, MID_DEG, STEEP_DEG)
    return (near, phi + (EXTREME_STEEP_CAP - phi) / 3, phi + 2 * (EXTREME_STEEP_CAP - phi) / 3)
