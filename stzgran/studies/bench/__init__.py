"""``stzgran bench``: speed against accuracy of every H_stop method, and where each fails.

Three studies, all measured in one run on the same machine:

* **work-precision (H_stop)** — every method over a ladder of mesh sizes N and
  tolerances, at three angles (near the Coulomb angle Φ, mid-range, steep): the relative
  error of H_stop against the closed form and the wall time of one evaluation
  (:func:`hstop_work_precision`);
* **work-precision (profile)** — the steady profile solver's surface velocity u(H) on
  uniform, graded and composite meshes, the error-controlled solver over an rtol ladder,
  the scipy solve_bvp peer over a tol ladder and the fixed-point baseline, against the
  independent reference stzgran.solvers.reference (:func:`profile_work_precision`);
* **stability** — each method's flow/jam verdict at single heights over a grid of θ and
  H/H_stop and over extreme parameter sets, against the exact verdict sign(A κ1(H) − 1),
  with status, iterations and time (:func:`stability_map`).

:func:`summarise` turns the rows into the measured orders of convergence, cost exponents,
ratios against the straightforward baseline (dense kernel, fixed-point iteration,
bisection) at equal accuracy, and the which-method-when table.

Methods (``METHODS``): ``exact`` (closed form), ``exact-bisection`` (root finder on the
exact κ1), ``linear`` (principal eigenvalue of the discretised operator), ``nonlinear``
(Newton on the steady problem's amplitude b, :mod:`stzgran.solvers.steady`),
``fixed-point`` (the baseline of :mod:`stzgran.hstop.fixed_point`) and ``dynamic`` (the
time-dependent integrator's verdict, :mod:`stzgran.solvers.dynamics`).
"""

from __future__ import annotations

import math
import os
import platform
import signal
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Callable

import numpy as np

from stzgran.errors import InputError, SolverError
from stzgran.solvers import roots as bisection
from stzgran.hstop.fixed_point import (
    BASELINE_FLOW_FRACTION, BASELINE_MAX_ITER, BASELINE_N, BASELINE_RTOL, BASELINE_STEP_TOL,
    PicardPredicate, baseline_hstop,
)
from stzgran.hstop.sweep import NONLINEAR_GUESS_RTOL, hstop_at
from stzgran.hstop.linear import DEFAULT_INTERVALS, LinearPredicate
from stzgran.hstop.nonlinear import (
    DEFAULT_NONLINEAR_N, NONLINEAR_BRACKET_FACTOR, NonlinearPredicate,
)
from stzgran.solvers.steady import solve_picard, steady_profile
from stzgran.parameters import STZParameters
from stzgran.model.stz import coulomb_angle, hstop_exact, kernel_principal_eigenvalue, linear_gain

#: H_stop methods, in the order of the tables and charts.
METHODS = ("exact", "exact-bisection", "linear", "nonlinear", "fixed-point", "dynamic")
#: Methods that give a verdict at one height (the stability map); "exact" is the reference.
VERDICT_METHODS = ("linear", "nonlinear", "fixed-point", "dynamic")
#: Outcomes of a verdict against the exact one (the stability map's colours).
OUTCOMES = ("correct", "wrong", "undecided", "not-converged", "blow-up", "refused")

#: Angles of the work-precision study: Φ + NEAR_PHI_DEG (near the Coulomb angle, where
#: H_stop ≈ 9/√(θ − Φ) diverges), MID_DEG and STEEP_DEG for the paper's parameters.
NEAR_PHI_DEG = 0.2
MID_DEG = 24.0
STEEP_DEG = 60.0
#: Steepest angle of the stability grid (the issue's range: just above Φ to 60°).
STABILITY_MAX_DEG = 60.0
#: Offsets above Φ of the stability grid's near-Φ angles (degrees).
NEAR_PHI_OFFSETS = (0.05, 0.2, 0.5)
#: Fixed angles of the full stability grid (degrees; those ≤ Φ + 0.5° are dropped).
STABILITY_ANGLES = (20.0, 22.0, 24.0, 27.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0)
#: H / H_stop of the full stability grid: 0.5 … 2, dense near the threshold where the
#: naive methods fail.
STABILITY_RATIOS = (0.5, 0.7, 0.9, 0.97, 0.99, 0.997, 1.003, 1.01, 1.03, 1.1, 1.4, 2.0)
#: H / H_stop of the quick stability grid.
QUICK_STABILITY_RATIOS = (0.5, 0.99, 1.01, 2.0)
#: Coarser ratios for the extreme parameter sets (full run, quick run).
EXTREME_RATIOS = (0.5, 0.9, 0.99, 1.01, 1.1, 2.0)
QUICK_EXTREME_RATIOS = (0.5, 2.0)
#: Below-Φ probes: θ = Φ − BELOW_PHI_DEG at H = these multiples of ℓ (exact verdict:
#: jams at every height).
BELOW_PHI_DEG = 0.5
BELOW_PHI_HEIGHTS = (1.0, 100.0)
#: Extreme parameter sets: one parameter of the paper's fit moved far each way. Φ ranges
#: from 1.8° (γ = 1000) to 78.7° (γ = 0.2); μ = 200 puts μ tan θ above the solvers'
#: overflow guard (stzgran.model.stz.MAX_MU_ZETA) at the steep angles.
EXTREME_SETS = {
    "gamma=0.2": dict(gamma=0.2),
    "gamma=1000": dict(gamma=1000.0),
    "mu=0.02": dict(mu=0.02),
    "mu=200": dict(mu=200.0),
    "ell=0.001": dict(ell=1e-3),
    "ell=1000": dict(ell=1e3),
}
#: Steepest angle used for an extreme set whose Φ is above 50° (halfway to 89°).
EXTREME_STEEP_CAP = 89.0

#: Timing: repeat a measurement until this much wall time has been spent (seconds), …
MIN_TIMING_S = {"full": 0.3, "quick": 0.02}
#: … at most this many times; the minimum is reported (least disturbed by other load).
MAX_REPEATS = {"full": 25, "quick": 3}

#: Tolerance of the root finder in the N ladders: small enough that the bracket never
#: limits the error above 1e-12 (linear) / 1e-10 (nonlinear, whose b has residual-level
#: noise ~1e-12 near its root).
LINEAR_LADDER_RTOL = 1e-12
NONLINEAR_LADDER_RTOL = 1e-10
#: Errors below this are at the rounding floor and left out of order fits.
ORDER_FLOOR = 1e-12
#: Order and cost fits use the finest this-many points of a ladder above the floor.
FIT_POINTS = 4
#: Cost exponents are fitted on N ≥ this (below it fixed overheads dominate).
COST_MIN_N = 64

#: Profile study: angle (degrees) and heights (the paper's Fig. 1 heights).
PROFILE_THETA = 24.0
PROFILE_HEIGHTS = {"full": (5.0, 40.0), "quick": (10.0,)}
#: Meshes of the profile solver compared.
PROFILE_MESHES = ("uniform", "graded", "composite")
#: Tolerances of the profile study's error-controlled solver and solve_bvp peer ladders.
PROFILE_TOLERANCES = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)


# ------------------------------------------------------------------------- settings


@dataclass(frozen=True)
class Case:
    """One configuration of one H_stop method (a point of a work-precision ladder).

    Attributes
    ----------
    method : str
        One of :data:`METHODS`.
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
        return dict(self.options).get(name, default)

    def label(self) -> str:
        return f"{self.method} ({self.variant})"


def _ladder(method, variant, Ns=(None,), rtols=(None,), baseline_N=None, **options):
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


def check_bench_parameters(params: STZParameters) -> float:
    """Φ (degrees) if the study's angles above it fit below :data:`EXTREME_STEEP_CAP`,
    else an InputError naming Φ (not an angle the user never typed). Also refuses, before
    any work, a missing mpmath: the profile study's independent reference needs it."""
    import importlib.util

    if importlib.util.find_spec("mpmath") is None:
        raise InputError("stzgran bench needs mpmath for the independent reference of its "
                         "profile study: pip install mpmath (or pip install -e '.[test]')")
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


# --------------------------------------------------------------------------- timing


@dataclass(frozen=True)
class Timed:
    """A measured call: its value, the minimum wall and CPU time over repeats."""

    value: object
    seconds: float
    cpu_seconds: float
    repeats: int


def timed(fn: Callable[[], object], mode: str) -> Timed:
    """Call ``fn`` repeatedly (see :data:`MIN_TIMING_S`) and keep the fastest run.

    The minimum is the least disturbed by other processes on a shared machine; the CPU
    time (of this process) is reported beside it because on a loaded machine wall time
    exceeds it.
    """
    walls, cpus, value = [], [], None
    spent = 0.0
    while True:
        c0, t0 = time.process_time(), time.perf_counter()
        value = fn()
        wall = time.perf_counter() - t0
        walls.append(wall)
        cpus.append(time.process_time() - c0)
        spent += wall
        if spent >= MIN_TIMING_S[mode] or len(walls) >= MAX_REPEATS[mode]:
            break
    k = int(np.argmin(walls))
    return Timed(value, walls[k], cpus[k], len(walls))


# ---------------------------------------------------------------- references


def hstop_reference(theta_deg: float, params: STZParameters) -> tuple[float, str]:
    """The exact H_stop and what computed it.

    The closed form :func:`~stzgran.model.stz.hstop_exact` evaluated in 40-digit arithmetic
    (mpmath, from the same binary inputs) when mpmath is installed, so that the
    double-precision closed form's own rounding (≤ 1e-14) is measurable too; otherwise
    :func:`~stzgran.model.stz.hstop_exact` itself. Both agree to ≤ 1e-14 relative
    (tests/test_hstop_exact.py), far below every other method's error.
    """
    try:
        import mpmath
    except ImportError:  # pragma: no cover - mpmath ships with sympy, usually present
        return float(hstop_exact(theta_deg, params)), "hstop_exact (double precision)"
    with mpmath.workdps(40):
        z = mpmath.tan(mpmath.mpf(float(theta_deg)) * mpmath.pi / 180)
        A = mpmath.mpf(params.gamma) * z * mpmath.tanh(mpmath.mpf(params.mu) * z)
        if A <= 1:
            return math.inf, "closed form in 40-digit arithmetic (mpmath)"
        q = mpmath.sqrt(A - 1)
        value = float(2 * mpmath.mpf(params.ell) * mpmath.atan(1 / q) / q)
    return value, "closed form in 40-digit arithmetic (mpmath)"


def _gain(theta_deg: float, params: STZParameters) -> float:
    """The zero-amplitude gain A = γ tanθ tanh(μ tanθ) at one angle (flow needs A > 1)."""
    return float(linear_gain(math.tan(math.radians(theta_deg)), params))


def exact_verdict(theta_deg: float, H: float, params: STZParameters) -> tuple[str, float]:
    """sign(A κ1(H) − 1): the exact verdict and its value (κ1 < 1, so θ ≤ Φ jams)."""
    gain = _gain(theta_deg, params)
    value = gain * kernel_principal_eigenvalue(H, params.ell) - 1.0
    return ("flows" if value > 0 else "jams"), value


# ------------------------------------------------------------- H_stop evaluation


@dataclass
class HstopOutcome:
    """What one H_stop evaluation returned (uniform over methods)."""

    hstop: float
    status: str
    rel_error_estimate: float
    evaluations: int
    iterations: int
    message: str


def _raw_threshold(case: Case, theta: float, params: STZParameters) -> HstopOutcome:
    """The linear or nonlinear predicate without Richardson extrapolation."""
    excess = _gain(theta, params) - 1.0
    if case.method == "linear":
        pred = LinearPredicate(excess, params.ell, case.N, richardson=False)
        root = bisection.find_threshold(pred, params.ell, case.rtol)
    else:
        # As the nonlinear method does: bracket from the linear threshold in 1 % steps,
        # where the b < 0 continuation of the steady solver is valid.
        seed = hstop_at(theta, params, "linear", max(case.rtol, NONLINEAR_GUESS_RTOL))
        pred = NonlinearPredicate(theta, params, case.N, richardson=False)
        root = bisection.find_threshold(pred, seed.hstop, case.rtol,
                                        factor=NONLINEAR_BRACKET_FACTOR)
        if not root.converged and pred.last_failure:
            root = bisection.RootResult(**{**root.__dict__,
                                           "message": f"{root.message}; {pred.last_failure}"})
    return HstopOutcome(root.root, root.status, math.nan, root.evaluations, root.iterations,
                        root.message + " (no Richardson extrapolation: no error estimate)")


def evaluate_hstop(case: Case, theta: float, params: STZParameters) -> HstopOutcome:
    """H_stop at one angle by one configuration.

    Library calls only: :func:`~stzgran.hstop.sweep.hstop_at` for the four production
    methods, the predicates with ``richardson=False`` for the ``raw`` variants,
    :func:`~stzgran.hstop.fixed_point.baseline_hstop` and
    :func:`~stzgran.hstop.dynamic.dynamic_threshold`.
    """
    m = case.method
    if m in ("exact", "exact-bisection", "linear", "nonlinear") and case.variant != "raw":
        r = hstop_at(theta, params, m, case.rtol or 1e-8, case.N)
        return HstopOutcome(r.hstop, r.status, r.rel_error_estimate, r.evaluations,
                            r.iterations, r.message)
    if case.variant == "raw":
        return _raw_threshold(case, theta, params)
    if m == "fixed-point":
        r = baseline_hstop(theta, params, N=case.N, max_iter=case.option("max_iter"),
                           tol=BASELINE_STEP_TOL, flow_fraction=case.option("flow_fraction"),
                           rtol=case.rtol, kernel=case.option("kernel", "dense"))
        return HstopOutcome(r.hstop, r.status, math.nan, r.evaluations, r.picard_iterations,
                            r.message)
    if m == "dynamic":
        from stzgran.hstop.dynamic import dynamic_threshold

        r = dynamic_threshold(theta, params, t_end=case.option("t_end"), N=case.N,
                              rel_tol=case.rtol)
        row = r.as_hstop_row(case.option("t_end"))
        ok = r.status in ("converged", "horizon-limited")
        return HstopOutcome(r.estimate if ok else math.nan, r.status,
                            row["rel_error_estimate"], row["evaluations"],
                            row["iterations"], row["message"])
    raise InputError(f"unknown method {m!r}")


def _ok_status(status: str) -> bool:
    return status in ("closed-form", "converged", "forced-verdicts", "horizon-limited")


def hstop_work_precision(params: STZParameters, quick: bool,
                         callback: Callable[[dict], None] | None = None,
                         methods=METHODS) -> list[dict]:
    """Rows of the H_stop work-precision study: every case of :func:`hstop_cases` at every
    angle of :func:`work_precision_angles` (in quick mode the fixed-point and dynamic
    cases only at the mid angle).

    Each row: study, method, variant, label, theta_deg, N, rtol, options, value (H_stop),
    reference, rel_error = |value/reference − 1|, rel_error_estimate, time_s and cpu_s
    (fastest of ``repeats`` calls), evaluations, iterations, status, message.
    """
    mode = "quick" if quick else "full"
    angles = work_precision_angles(params)
    refs = {t: hstop_reference(t, params) for t in angles}
    rows = []
    for case in hstop_cases(quick):
        if case.method not in methods:
            continue
        case_angles = angles[1:2] if quick and case.method in ("fixed-point", "dynamic") \
            else angles
        for theta in case_angles:
            meas = timed(lambda: evaluate_hstop(case, theta, params), mode)
            out: HstopOutcome = meas.value
            ref, ref_name = refs[theta]
            err = abs(out.hstop / ref - 1.0) if math.isfinite(out.hstop) else math.nan
            rows.append(dict(
                study="hstop", method=case.method, variant=case.variant, label=case.label(),
                baseline=case.baseline, theta_deg=theta, H=math.nan,
                N=case.N if case.N is not None else 0,
                rtol=case.rtol if case.rtol is not None else math.nan,
                options=";".join(f"{k}={v}" for k, v in case.options),
                value=out.hstop, reference=ref,
                reference_kind=(f"{ref_name}: the same formula, so this error is rounding "
                                "only" if case.method == "exact" else ref_name),
                rel_error=err,
                rel_error_estimate=out.rel_error_estimate, time_s=meas.seconds,
                cpu_s=meas.cpu_seconds, repeats=meas.repeats, evaluations=out.evaluations,
                iterations=out.iterations, status=out.status, ok=_ok_status(out.status),
                message=out.message))
            if callback is not None:
                callback(rows[-1])
    return rows


def count_hstop_tasks(quick: bool, methods=METHODS) -> int:
    n = 0
    for case in hstop_cases(quick):
        if case.method in methods:
            n += 1 if quick and case.method in ("fixed-point", "dynamic") else 3
    return n


# ------------------------------------------------------------ profile solver


def profile_ladders(quick: bool):
    """(variant, N) pairs of the profile study."""
    if quick:
        steady = [(m, N) for m in PROFILE_MESHES for N in (25, 100, 400)]
        return steady + [("picard-dense", N) for N in (25, 100)]
    Ns = (25, 50, 100, 200, 400, 800, 1600, 3200, 6400)
    return ([(m, N) for m in PROFILE_MESHES for N in Ns]
            + [("picard-dense", N) for N in (25, 50, 100, 200, 400, 800)])


def profile_reference(theta: float, H: float, params: STZParameters) -> dict:
    """u(H) from the independent reference solver (stzgran.solvers.reference), with its estimate."""
    from stzgran.solvers.reference import reference_profile

    r = reference_profile(theta, H, params)
    if not r.converged:
        raise SolverError(f"profile reference at H = {H:g} did not converge "
                          f"(estimate {r.error_estimate['u_surface']:.1g})", status=r.status)
    return dict(u=r.u_surface, error_estimate=r.error_estimate["u_surface"],
                kind="stzgran.solvers.reference (spectral-element Nyström, 12 digits)")


def profile_tolerance_ladders(quick: bool):
    """(variant, tolerance) pairs of the error-controlled solver and of the solve_bvp peer."""
    tols = (1e-3, 1e-6) if quick else PROFILE_TOLERANCES
    return [("adaptive", t) for t in tols] + [("solve_bvp", t) for t in tols]


def profile_work_precision(params: STZParameters, quick: bool,
                           callback: Callable[[dict], None] | None = None):
    """Rows of the profile study and the references used (one per height).

    Fixed-N ladders of the plain solver on three meshes and the Picard baseline, plus
    tolerance ladders of the error-controlled solver (``adaptive``: rtol on u(H), T(0),
    Δ(0); N is its finest level) and of the scipy solve_bvp peer (``solve_bvp``: its tol;
    N is its final node count).
    """
    from stzgran.solvers.steady.adaptive import SCALARS, controlled_profile
    from stzgran.solvers.peer import peer_profile

    mode = "quick" if quick else "full"
    rows, refs = [], {}
    for H in PROFILE_HEIGHTS[mode]:
        ref = profile_reference(PROFILE_THETA, H, params)
        refs[H] = ref
        tasks = [(v, N, math.nan) for v, N in profile_ladders(quick)]
        tasks += [(v, None, t) for v, t in profile_tolerance_ladders(quick)]
        for variant, N, tol in tasks:
            if variant == "picard-dense":
                def solve(N=N):
                    return solve_picard(PROFILE_THETA, H, params, N, mesh_kind="uniform",
                                        kernel="dense", tol=BASELINE_STEP_TOL,
                                        max_iter=BASELINE_MAX_ITER)
                method = "fixed-point"
            elif variant == "adaptive":
                def solve(tol=tol):
                    return controlled_profile(PROFILE_THETA, H, params, tol, control=SCALARS)
                method = "newton"
            elif variant == "solve_bvp":
                def solve(tol=tol):
                    return peer_profile(PROFILE_THETA, H, params, tol)
                method = "peer"
            else:
                def solve(N=N, kind=variant):
                    return steady_profile(PROFILE_THETA, H, params, N, mesh_kind=kind)
                method = "newton"
            meas = timed(solve, mode)
            out = meas.value
            if variant == "solve_bvp":
                u_h, N = out["u_surface"], out["nodes"]
                status = "converged" if out["status"] == 0 else f"solve_bvp-{out['status']}"
                iterations, message, estimate = 0, out["message"], math.nan
            else:
                prof = out.profile if variant == "adaptive" else out
                u_h, status = float(prof.u[-1]), prof.status
                iterations, message = prof.iterations, prof.message
                estimate = out.estimate["u_surface"] if variant == "adaptive" else math.nan
                if variant == "adaptive":
                    N = out.solved[-1]
            rows.append(dict(
                study="profile", method=method, variant=variant,
                label=f"profile {method} ({variant})", baseline=variant == "picard-dense",
                theta_deg=PROFILE_THETA, H=H, N=N, rtol=tol, options="",
                value=u_h, reference=ref["u"], reference_kind=ref["kind"],
                rel_error=abs(u_h / ref["u"] - 1.0), rel_error_estimate=estimate,
                time_s=meas.seconds, cpu_s=meas.cpu_seconds, repeats=meas.repeats,
                evaluations=1, iterations=iterations, status=status,
                ok=status == "converged", message=message))
            if callback is not None:
                callback(rows[-1])
    return rows, refs


def count_profile_tasks(quick: bool) -> int:
    return len(PROFILE_HEIGHTS["quick" if quick else "full"]) * (
        len(profile_ladders(quick)) + len(profile_tolerance_ladders(quick)))


# -------------------------------------------------------------- cost scaling

#: Mesh sizes of the cost study (one evaluation of each method's inner solve); the
#: work-precision ladders stop at N ~ 1000, where fixed per-call overheads still dominate.
COST_NS = {"full": (1000, 2000, 4000, 8000, 16000, 32000), "quick": (256, 1024)}
#: Mesh sizes for the dense kernel matrix (N² memory: 8 × 2001² bytes = 32 MB at most).
DENSE_COST_NS = {"full": (250, 500, 1000, 2000), "quick": (64, 256)}
#: Height of the cost study, in H_stop (a flowing layer at the mid angle).
COST_HEIGHT_RATIO = 2.0


def _cost_tasks(params: STZParameters, quick: bool):
    """(method, variant, N, fn) of the cost study at θ = MID_DEG, H = 2 H_stop."""
    from stzgran.discretisation.kernel import KernelOperator
    from stzgran.discretisation.mesh import uniform_mesh
    from stzgran.solvers.steady import steady_amplitude

    mode = "quick" if quick else "full"
    theta = MID_DEG
    H = COST_HEIGHT_RATIO * float(hstop_exact(theta, params))
    excess = _gain(theta, params) - 1.0
    tasks = []
    for N in COST_NS[mode]:
        tasks.append(("linear", "eigen-solve", N,
                      lambda N=N: LinearPredicate(excess, params.ell, N, richardson=False)(H)))
        tasks.append(("nonlinear", "newton-solve", N,
                      lambda N=N: steady_amplitude(theta, H, params, N).b))
        tasks.append(("fixed-point", "fast-kernel-apply", N,
                      lambda N=N: _kernel_apply(KernelOperator(uniform_mesh(H, N),
                                                               params.ell), dense=False)))
    for N in DENSE_COST_NS[mode]:
        tasks.append(("fixed-point", "dense-kernel-apply", N,
                      lambda N=N: _kernel_apply(KernelOperator(uniform_mesh(H, N),
                                                               params.ell), dense=True)))
    return tasks


def _kernel_apply(op, dense: bool) -> float:
    """Build the kernel once and apply it (one Picard sweep's kernel cost)."""
    f = np.ones(op.size)
    if dense:
        return float((op.dense_quadrature_matrix() @ f)[0])
    return float(op.apply(f)[0])


def cost_scaling(params: STZParameters, quick: bool,
                 callback: Callable[[dict], None] | None = None) -> list[dict]:
    """Rows (study ``"cost"``): wall time of one inner solve against N, for the cost
    exponents: one eigen-solve of the linear method, one Newton solve of the steady
    problem (from its default start), one kernel build-and-apply, fast and dense."""
    mode = "quick" if quick else "full"
    rows = []
    for method, variant, N, fn in _cost_tasks(params, quick):
        meas = timed(fn, mode)
        rows.append(dict(
            study="cost", method=method, variant=variant, label=f"cost {method} ({variant})",
            baseline=variant == "dense-kernel-apply", theta_deg=MID_DEG, H=math.nan, N=N,
            rtol=math.nan, options="", value=float(meas.value), reference=math.nan,
            reference_kind="", rel_error=math.nan, rel_error_estimate=math.nan,
            time_s=meas.seconds, cpu_s=meas.cpu_seconds, repeats=meas.repeats,
            evaluations=1, iterations=0, status="converged", ok=True, message=""))
        if callback is not None:
            callback(rows[-1])
    return rows


def count_cost_tasks(quick: bool) -> int:
    mode = "quick" if quick else "full"
    return 3 * len(COST_NS[mode]) + len(DENSE_COST_NS[mode])


# ------------------------------------------------------------------ verdicts


@dataclass
class Verdict:
    """One method's verdict at one (θ, H)."""

    verdict: str          # "flows", "jams", "undecided" or "" (no verdict)
    status: str
    iterations: int
    value: float          # the predicate value (f, b, amplitude, u(H)); NaN if none
    message: str
    naive: str = ""       # fixed-point only: the baseline's forced verdict
    kind: str = ""        # "", "not-converged", "blow-up" or "refused" when no verdict


#: Steady-solver statuses that mean the iterate left the range of numbers.
_BLOW_UP_WORDS = ("diverged", "overflow", "nan", "inf ")


def _failure_kind(message: str) -> str:
    text = message.lower()
    return "blow-up" if any(w in text for w in _BLOW_UP_WORDS) else "not-converged"


def _verdict_linear(theta, H, params, N):
    excess = _gain(theta, params) - 1.0
    pred = LinearPredicate(excess, params.ell, N)
    f = pred(H)
    if not math.isfinite(f):
        return Verdict("", "predicate-failed", 0, f, "linear predicate not finite",
                       kind="blow-up")
    return Verdict("flows" if f > 0 else "jams", "converged", 0, f,
                   f"A κ_h − 1 = {f:.3g} (Richardson N = {N}, {2 * N})")


def _verdict_nonlinear(theta, H, params, N):
    if _gain(theta, params) <= 1.0:
        # The method's rule (hstop_at): θ ≤ Φ jams at every height, no solve.
        return Verdict("jams", "jams-at-any-height", 0, math.nan,
                       "θ ≤ Φ: A κ1(H) < 1 at every H, no layer flows")
    pred = NonlinearPredicate(theta, params, N)
    b = pred(H)
    if math.isnan(b):
        msg = pred.last_failure or "steady solver failed"
        return Verdict("", "predicate-failed", pred.newton_iterations, b, msg,
                       kind=_failure_kind(msg))
    return Verdict("flows" if b > 0 else "jams", "converged", pred.newton_iterations, b,
                   f"b_R = {b:.3g} (Richardson N = {N}, {2 * N})")


def _verdict_fixed_point(theta, H, params, N):
    pred = PicardPredicate(theta, params, N, BASELINE_MAX_ITER, BASELINE_STEP_TOL,
                           BASELINE_FLOW_FRACTION)
    v = pred.verdict(H)
    if not math.isfinite(v.amplitude):
        return Verdict("", v.status, v.iterations, v.amplitude,
                       "Picard iterate not finite", naive=v.naive, kind="blow-up")
    return Verdict(v.verdict, v.status, v.iterations, v.amplitude,
                   f"Picard {v.status} after {v.iterations} sweeps, amplitude "
                   f"{v.amplitude / v.start:.3g} × start (naive verdict: {v.naive})",
                   naive=v.naive)


def _verdict_dynamic(theta, H, params, N=None):
    from stzgran.hstop.dynamic import dynamic_verdict
    from stzgran.solvers.dynamics import PREDICATE_N

    gain = _gain(theta, params)
    # As dynamic_threshold does: below Φ there is no mean-field flow to start from.
    init = "uniform" if gain > 1.0 else "jammed"
    verdict, result = dynamic_verdict(theta, H, params, N=N or PREDICATE_N, init=init)
    word = {"flowing": "flows", "jammed": "jams"}.get(verdict.verdict, "undecided")
    u_end = float(result.surface_velocity[-1])
    if not math.isfinite(u_end):
        return Verdict("", "blow-up", result.nsteps, u_end,
                       f"surface velocity not finite ({result.status}: {result.message})",
                       kind="blow-up")
    return Verdict(word, verdict.verdict, result.nsteps, u_end, verdict.reason)


#: Wall-time budget of one verdict (seconds). The dynamic method has no step cap, and at
#: μ = 200 near Φ its integration to t_end = 1e4 ran for minutes (steps growing with the
#: horizon: 1344, 2641, 5960 steps to t_end = 10, 100, 1000); a verdict over budget is
#: recorded as not converged (status "time-budget") instead of stalling the study.
VERDICT_BUDGET_S = {"full": 30.0, "quick": 10.0}


class _OverBudget(Exception):
    """Raised by SIGALRM inside a verdict that exceeded its wall-time budget."""


@contextmanager
def _time_budget(seconds):
    """Interrupt the block after ``seconds`` of wall time (main thread, Unix only;
    elsewhere the block runs unbounded)."""
    if (seconds is None or not hasattr(signal, "setitimer")
            or threading.current_thread() is not threading.main_thread()):
        yield
        return

    def _alarm(signum, frame):
        raise _OverBudget()

    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


_VERDICTS = {"linear": (_verdict_linear, DEFAULT_INTERVALS),
             "nonlinear": (_verdict_nonlinear, DEFAULT_NONLINEAR_N),
             "fixed-point": (_verdict_fixed_point, BASELINE_N),
             "dynamic": (_verdict_dynamic, None)}


def method_verdict(method: str, theta: float, H: float, params: STZParameters,
                   budget_s: float | None = None) -> Verdict:
    """A method's verdict at one height with its default settings.

    ``budget_s`` bounds the wall time (see :data:`VERDICT_BUDGET_S`); a verdict over
    budget has kind ``"not-converged"`` and status ``"time-budget"``.

    A guard (:class:`~stzgran.errors.InputError`, the method refusing the case) gives
    kind ``"refused"``; a :class:`~stzgran.errors.SolverError` gives ``"not-converged"``
    or ``"blow-up"``; floating-point overflow gives ``"blow-up"``. Any other exception
    propagates: it is a bug, not a verdict.
    """
    fn, N = _VERDICTS[method]
    try:
        with _time_budget(budget_s), np.errstate(over="raise", invalid="ignore",
                                                 divide="ignore", under="ignore"):
            return fn(theta, H, params, N)
    except _OverBudget:
        return Verdict("", "time-budget", 0, math.nan,
                       f"no verdict within the bench's budget of {budget_s:g} s",
                       kind="not-converged")
    except InputError as exc:
        return Verdict("", "refused", 0, math.nan, str(exc), kind="refused")
    except SolverError as exc:
        return Verdict("", exc.status, exc.iterations or 0, math.nan, str(exc),
                       kind=_failure_kind(str(exc)))
    except (FloatingPointError, OverflowError) as exc:
        return Verdict("", "overflow", 0, math.nan, f"floating-point overflow: {exc}",
                       kind="blow-up")


def outcome(verdict: Verdict, exact: str) -> str:
    """Classify a verdict against the exact one (one of :data:`OUTCOMES`)."""
    if verdict.kind:
        return verdict.kind
    if verdict.verdict == "undecided":
        return "undecided"
    return "correct" if verdict.verdict == exact else "wrong"


@dataclass(frozen=True)
class StabilityPoint:
    """A (parameter set, θ, H) point of the stability map."""

    set_name: str
    params: STZParameters
    theta_deg: float
    H: float
    ratio: float          # H / H_stop (0 below Φ, where H_stop = ∞)


def _paper_grid(params: STZParameters, quick: bool) -> list[StabilityPoint]:
    phi = coulomb_angle(params)
    hstop = lambda t: float(hstop_exact(t, params))  # noqa: E731
    if quick:
        thetas = [phi + 0.2, MID_DEG, STEEP_DEG]
        ratios = QUICK_STABILITY_RATIOS
    else:
        thetas = [phi + d for d in NEAR_PHI_OFFSETS] + [
            t for t in STABILITY_ANGLES if t > phi + NEAR_PHI_OFFSETS[-1]]
        ratios = STABILITY_RATIOS
    pts = [StabilityPoint("main", params, t, r * hstop(t), r) for t in thetas for r in ratios]
    if phi > BELOW_PHI_DEG:
        pts += [StabilityPoint("main", params, phi - BELOW_PHI_DEG, k * params.ell, 0.0)
                for k in (BELOW_PHI_HEIGHTS[:1] if quick else BELOW_PHI_HEIGHTS)]
    return pts


def _extreme_angles(params: STZParameters) -> list[float]:
    """Near Φ, mid and steep angles for an extreme set (steep: 60°, or halfway from Φ to
    89° when Φ > 50°)."""
    phi = coulomb_angle(params)
    steep = STABILITY_MAX_DEG if phi < 50.0 else 0.5 * (phi + EXTREME_STEEP_CAP)
    return [phi + NEAR_PHI_DEG, 0.5 * (phi + steep), steep]


def _extreme_sets(quick: bool) -> dict:
    """The extreme parameter sets of the run: all of :data:`EXTREME_SETS`, the first in
    quick mode."""
    return dict(list(EXTREME_SETS.items())[:1]) if quick else EXTREME_SETS


def stability_points(params: STZParameters, quick: bool) -> list[StabilityPoint]:
    """The main grid for ``params`` and (full run only; one set in quick mode) the
    extreme parameter sets of :data:`EXTREME_SETS`."""
    pts = _paper_grid(params, quick)
    for name, change in _extreme_sets(quick).items():
        p = params.with_(**change)
        phi = coulomb_angle(p)
        thetas = _extreme_angles(p)
        ratios = QUICK_EXTREME_RATIOS if quick else EXTREME_RATIOS
        pts += [StabilityPoint(name, p, t, r * float(hstop_exact(t, p)), r)
                for t in (thetas[1:2] if quick else thetas) for r in ratios]
        if phi > BELOW_PHI_DEG and not quick:
            pts.append(StabilityPoint(name, p, phi - BELOW_PHI_DEG, 10.0 * p.ell, 0.0))
    return pts


def stability_map(params: STZParameters, quick: bool,
                  callback: Callable[[dict], None] | None = None,
                  methods=VERDICT_METHODS) -> list[dict]:
    """Rows of the stability map: one per (point, method).

    Columns: set, gamma, mu, ell, coulomb_angle_deg, theta_deg, H, hstop_exact,
    H_over_hstop, method, verdict, exact_verdict, exact_value, outcome, status,
    iterations, value, time_s, naive_verdict (fixed-point), naive_outcome, message.
    """
    rows = []
    budget = VERDICT_BUDGET_S["quick" if quick else "full"]
    for pt in stability_points(params, quick):
        exact, exact_value = exact_verdict(pt.theta_deg, pt.H, pt.params)
        hs = float(hstop_exact(pt.theta_deg, pt.params))
        phi = coulomb_angle(pt.params)
        for method in methods:
            if method not in VERDICT_METHODS:
                continue
            c0, t0 = time.process_time(), time.perf_counter()
            v = method_verdict(method, pt.theta_deg, pt.H, pt.params, budget)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            naive_outcome = "" if not v.naive else (
                "correct" if v.naive == exact else "wrong")
            rows.append(dict(
                set=pt.set_name, gamma=pt.params.gamma, mu=pt.params.mu, ell=pt.params.ell,
                coulomb_angle_deg=phi, theta_deg=pt.theta_deg, H=pt.H,
                hstop_exact=hs, H_over_hstop=pt.ratio, method=method, verdict=v.verdict,
                exact_verdict=exact, exact_value=exact_value, outcome=outcome(v, exact),
                status=v.status, iterations=v.iterations, value=v.value, time_s=wall,
                cpu_s=cpu, naive_verdict=v.naive, naive_outcome=naive_outcome,
                message=v.message))
            if callback is not None:
                callback(rows[-1])
    return rows


def count_stability_tasks(params: STZParameters, quick: bool, methods=VERDICT_METHODS) -> int:
    return len(stability_points(params, quick)) * len(
        [m for m in methods if m in VERDICT_METHODS])


# ----------------------------------------------------------------- summaries


def fit_slope(x, y) -> float:
    """Least-squares slope of log y against log x (NaN with fewer than two points)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


def _ladder_rows(rows, method, variant, theta=None, H=None):
    sel = [r for r in rows if r["method"] == method and r["variant"] == variant and r["ok"]
           and (theta is None or r["theta_deg"] == theta) and (H is None or r["H"] == H)]
    return sorted(sel, key=lambda r: r["N"])


def convergence_order(rows) -> dict:
    """Order p of error ∝ N^(−p), from the finest FIT_POINTS points above ORDER_FLOOR
    (and above 10× the ladder's rtol, which would otherwise cap the error)."""
    usable = [r for r in rows if math.isfinite(r["rel_error"]) and r["rel_error"] > ORDER_FLOOR
              and not (r["rtol"] > 0 and r["rel_error"] < 10 * r["rtol"])]
    usable = usable[-FIT_POINTS:]
    slope = fit_slope([r["N"] for r in usable], [r["rel_error"] for r in usable])
    return dict(order=-slope if math.isfinite(slope) else math.nan,
                N=[r["N"] for r in usable], errors=[r["rel_error"] for r in usable])


def cost_exponent(rows) -> dict:
    """Exponent k of time ∝ N^k over N ≥ COST_MIN_N (finest FIT_POINTS points)."""
    usable = [r for r in rows if r["N"] >= COST_MIN_N][-FIT_POINTS:]
    slope = fit_slope([r["N"] for r in usable], [r["time_s"] for r in usable])
    return dict(exponent=slope, N=[r["N"] for r in usable],
                times_s=[r["time_s"] for r in usable])


#: Ladders whose order and cost are reported: (method, variant, study).
ORDER_LADDERS = (("linear", "richardson"), ("linear", "raw"), ("nonlinear", "richardson"),
                 ("nonlinear", "raw"), ("fixed-point", "dense"))
PROFILE_LADDERS = ("uniform", "graded", "composite", "picard-dense")


def equal_accuracy_ratios(rows) -> list[dict]:
    """Per angle: the baseline's error e_b and time t_b, and for every other method the
    least time of a configuration reaching error ≤ e_b, with the ratio t_b / t_method.

    The baseline's own method (its other variants: kernel, τ) is not a competitor; its
    variants are reported apart, under ``baseline_variants``.
    """
    out = []
    hrows = [r for r in rows if r["study"] == "hstop"]
    for base in [r for r in hrows if r["baseline"]]:
        theta, e_b, t_b = base["theta_deg"], base["rel_error"], base["time_s"]
        entry = dict(theta_deg=theta, baseline_error=e_b, baseline_time_s=t_b, methods={})
        for r in hrows:
            if (r["method"] == base["method"] and r["theta_deg"] == theta
                    and not r["baseline"] and r["ok"]):
                entry.setdefault("baseline_variants", []).append(dict(
                    config=f"{r['variant']} N={r['N']} {r['options']}".strip(),
                    error=r["rel_error"], time_s=r["time_s"], ratio=t_b / r["time_s"]))
        for m in [m for m in METHODS if m != base["method"]]:
            cand = [r for r in hrows if r["method"] == m and r["theta_deg"] == theta
                    and r["ok"] and math.isfinite(r["rel_error"]) and r["rel_error"] <= e_b
                    and not r["baseline"]]
            if not cand:
                entry["methods"][m] = dict(time_s=math.nan, ratio=math.nan, error=math.nan,
                                           config="none reaches the baseline's error")
                continue
            best = min(cand, key=lambda r: r["time_s"])
            entry["methods"][m] = dict(
                time_s=best["time_s"], ratio=t_b / best["time_s"], error=best["rel_error"],
                config=f"{best['variant']} N={best['N']} rtol={best['rtol']:g} "
                       f"{best['options']}".strip())
        out.append(entry)
    return out


def stability_counts(srows) -> dict:
    """Per method: counts of each outcome, and of the fixed-point's naive verdicts."""
    counts = {}
    for m in VERDICT_METHODS:
        mine = [r for r in srows if r["method"] == m]
        if not mine:
            continue
        c = {o: sum(r["outcome"] == o for r in mine) for o in OUTCOMES}
        c["total"] = len(mine)
        c["median_time_s"] = float(np.median([r["time_s"] for r in mine]))
        c["max_time_s"] = float(max(r["time_s"] for r in mine))
        if m == "fixed-point":
            c["naive_wrong"] = sum(r["naive_outcome"] == "wrong" for r in mine)
        bad = [r for r in mine if r["outcome"] != "correct"]
        c["failures"] = [dict(set=r["set"], theta_deg=round(r["theta_deg"], 4),
                              H_over_hstop=r["H_over_hstop"], outcome=r["outcome"],
                              status=r["status"], message=r["message"][:160]) for r in bad]
        counts[m] = c
    return counts


def summarise(wp_rows, srows) -> dict:
    """Orders, cost exponents, equal-accuracy ratios, stability counts, method table."""
    hrows = [r for r in wp_rows if r["study"] == "hstop"]
    prows = [r for r in wp_rows if r["study"] == "profile"]
    angles = sorted({r["theta_deg"] for r in hrows})
    orders, costs = {}, {}
    for method, variant in ORDER_LADDERS:
        key = f"{method} ({variant})"
        for theta in angles:
            lad = _ladder_rows(hrows, method, variant, theta)
            if len(lad) >= 2:
                orders.setdefault(key, {})[f"{theta:.4f}"] = convergence_order(lad)
                costs.setdefault(key, {})[f"{theta:.4f}"] = cost_exponent(lad)
    for variant in PROFILE_LADDERS:
        key = f"profile ({variant})"
        for H in sorted({r["H"] for r in prows}):
            lad = _ladder_rows(prows, "fixed-point" if variant == "picard-dense" else "newton",
                               variant, H=H)
            if len(lad) >= 2:
                orders.setdefault(key, {})[f"H={H:g}"] = convergence_order(lad)
                costs.setdefault(key, {})[f"H={H:g}"] = cost_exponent(lad)
    crows = [r for r in wp_rows if r["study"] == "cost"]
    for label in dict.fromkeys(r["label"] for r in crows):
        lad = sorted([r for r in crows if r["label"] == label], key=lambda r: r["N"])
        slope = fit_slope([r["N"] for r in lad], [r["time_s"] for r in lad])
        costs[label] = dict(exponent=slope, N=[r["N"] for r in lad],
                            times_s=[r["time_s"] for r in lad])
    coverage = {}
    for m in METHODS:
        est = [r for r in hrows if r["method"] == m and r["ok"]
               and math.isfinite(r["rel_error_estimate"]) and math.isfinite(r["rel_error"])]
        if est:
            under = [r for r in est if r["rel_error"] > r["rel_error_estimate"]]
            coverage[m] = dict(rows=len(est), error_above_estimate=len(under),
                               worst_ratio=max(r["rel_error"] / r["rel_error_estimate"]
                                               for r in est if r["rel_error_estimate"] > 0))
    table = {}
    for m in METHODS:
        mine = [r for r in hrows if r["method"] == m and r["ok"]
                and math.isfinite(r["rel_error"])]
        if not mine:
            continue
        table[m] = dict(
            best_error=max(min(r["rel_error"] for r in mine if r["theta_deg"] == t)
                           for t in {r["theta_deg"] for r in mine}),
            worst_error=max(r["rel_error"] for r in mine),
            min_time_s=min(r["time_s"] for r in mine),
            max_time_s=max(r["time_s"] for r in mine),
            failed_cases=sum(1 for r in hrows if r["method"] == m and not r["ok"]))
    return dict(orders=orders, cost_exponents=costs, estimate_coverage=coverage,
                equal_accuracy=equal_accuracy_ratios(wp_rows),
                stability=stability_counts(srows), methods=table)


# ------------------------------------------------------------------- machine


def machine_description() -> dict:
    """CPU count, affinity, load, Python, numpy/scipy versions and the BLAS numpy uses."""
    import numpy
    import scipy

    info = dict(cpu_count=os.cpu_count(), platform=platform.platform(),
                processor=platform.processor() or platform.machine(),
                python=platform.python_version(), numpy=numpy.__version__,
                scipy=scipy.__version__)
    if hasattr(os, "sched_getaffinity"):
        info["cpus_available"] = len(os.sched_getaffinity(0))
    if hasattr(os, "getloadavg"):
        info["load_average_1_5_15"] = list(os.getloadavg())
    try:
        from threadpoolctl import threadpool_info

        info["blas"] = threadpool_info()
        info["blas_source"] = "threadpoolctl"
    except ImportError:
        try:
            config = numpy.show_config(mode="dicts")
            deps = config.get("Build Dependencies", {})
            info["blas"] = {k: {kk: v.get(kk) for kk in ("name", "version",
                                                         "openblas configuration") if kk in v}
                            for k, v in deps.items() if k in ("blas", "lapack")}
            info["blas_source"] = "numpy.show_config (build configuration)"
        except (TypeError, AttributeError):  # numpy < 1.25 has no mode="dicts"
            info["blas"] = "unknown"
            info["blas_source"] = "unavailable"
    return info


@dataclass
class BenchResult:
    """Everything ``stzgran bench`` writes."""

    work_precision: list
    profile_references: dict
    stability: list
    summary: dict
    machine: dict
    settings: dict
    seconds: float = 0.0


def settings_description(params: STZParameters, quick: bool, methods) -> dict:
    """The study's settings, for bench.json."""
    mode = "quick" if quick else "full"
    return dict(
        mode=mode, methods=list(methods),
        work_precision_angles_deg=list(work_precision_angles(params)),
        hstop_cases=[dict(method=c.method, variant=c.variant, N=c.N, rtol=c.rtol,
                          options=dict(c.options)) for c in hstop_cases(quick)
                     if c.method in methods],
        profile=dict(theta_deg=PROFILE_THETA, heights=list(PROFILE_HEIGHTS[mode]),
                     ladders=[dict(variant=v, N=n) for v, n in profile_ladders(quick)],
                     tolerance_ladders=[dict(variant=v, tol=t)
                                        for v, t in profile_tolerance_ladders(quick)],
                     reference="stzgran.solvers.reference (12 digits)"),
        stability=dict(verdict_budget_s=VERDICT_BUDGET_S[mode],
                       ratios=list(QUICK_STABILITY_RATIOS if quick else STABILITY_RATIOS),
                       extreme_sets=list(_extreme_sets(quick)),
                       extreme_ratios=list(QUICK_EXTREME_RATIOS if quick else EXTREME_RATIOS),
                       verdict_defaults=dict(linear_N=DEFAULT_INTERVALS,
                                             nonlinear_N=DEFAULT_NONLINEAR_N,
                                             fixed_point_N=BASELINE_N,
                                             fixed_point_max_iter=BASELINE_MAX_ITER,
                                             fixed_point_flow_fraction=BASELINE_FLOW_FRACTION)),
        cost=dict(theta_deg=MID_DEG, H_over_hstop=COST_HEIGHT_RATIO, N=list(COST_NS[mode]),
                  dense_N=list(DENSE_COST_NS[mode])),
        baseline=dict(N=BASELINE_N, mesh="uniform", kernel="dense", max_iter=BASELINE_MAX_ITER,
                      step_tol=BASELINE_STEP_TOL, flow_fraction=BASELINE_FLOW_FRACTION,
                      rtol=BASELINE_RTOL, root_finder="bisection"),
        timing=dict(min_seconds=MIN_TIMING_S[mode], max_repeats=MAX_REPEATS[mode],
                    statistic="minimum wall time over repeats (CPU time of that run beside)"),
    )


def run_bench(params: STZParameters, quick: bool = False, methods=METHODS,
              callback: Callable[[dict], None] | None = None) -> BenchResult:
    """Run the three studies and summarise them (see the module docstring)."""
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise InputError(f"unknown method(s) {', '.join(unknown)}; use any of "
                         f"{', '.join(METHODS)}")
    t0 = time.perf_counter()
    machine = machine_description()
    wp = hstop_work_precision(params, quick, callback, methods)
    prof_rows, refs = profile_work_precision(params, quick, callback)
    cost_rows = cost_scaling(params, quick, callback)
    srows = stability_map(params, quick, callback, methods)
    rows = wp + prof_rows + cost_rows
    summary = summarise(rows, srows)
    if hasattr(os, "getloadavg"):
        machine["load_average_end"] = list(os.getloadavg())
    return BenchResult(rows, refs, srows, summary, machine,
                       settings_description(params, quick, methods),
                       time.perf_counter() - t0)


def count_tasks(params: STZParameters, quick: bool, methods=METHODS) -> int:
    """Progress-bar length of :func:`run_bench`."""
    return (count_hstop_tasks(quick, methods) + count_profile_tasks(quick)
            + count_cost_tasks(quick) + count_stability_tasks(params, quick, methods))
