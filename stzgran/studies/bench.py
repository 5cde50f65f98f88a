"""``stzgran bench`` (docs/bench.md): speed against accuracy of every H_stop method, and
where each fails; entry :func:`run_bench`."""

import importlib.util
import math
import os
import platform
import statistics
import time
from collections import namedtuple
from dataclasses import asdict, dataclass
from functools import partial

import numpy as np
import pandas as pd

from stzgran.budget import OverBudget, time_budget
from stzgran.io.output import STABILITY_COLUMNS, WORK_PRECISION_COLUMNS, sidecar
from stzgran.model import (MAX_MU_ZETA, check_rates, coulomb_angle, gain_defect, hstop_exact,
                           linear_gain)
from stzgran.parameters import STZParameters
from stzgran.plotting.bench import (OUTCOME_STYLES, comparison_words, plot_stability,
                                    plot_work_precision, stability_text, verdict_words,
                                    work_precision_text)
from stzgran.plotting.figures import add_figures
from stzgran.regression import loglog_slope
from stzgran.solvers.peer import peer_profile
from stzgran.solvers.threshold_methods import METHOD_NAMES as METHODS  # the tables' order
from stzgran.solvers.threshold_methods import VERDICT_METHOD_NAMES as VERDICT_METHODS, method
from stzgran.solvers.thresholds import (USABLE_STATUSES, LinearPredicate, NonlinearPredicate,
                                        dynamic_verdict, hstop_at)
from stzgran.status import InputError, Outcome, SolverError, Status, Verdict, Word
from stzgran.studies.profile import check_settings, solve_height

#: Angles (degrees): work-precision at Φ + NEAR_PHI_DEG, MID_DEG, STEEP_DEG; the full stability
#: grid's near-Φ offsets above Φ; the steepest angle of a set whose Φ is high; below-Φ probes
#: at Φ − BELOW_PHI_DEG.
NEAR_PHI_DEG = 0.2
MID_DEG = 24.0
STEEP_DEG = 60.0
NEAR_PHI_OFFSETS = (0.05, 0.2, 0.5)
EXTREME_STEEP_CAP = 89.0
BELOW_PHI_DEG = 0.5
#: Profile study's angles (degrees; benchmarks/profile_peer.py's grid), the first alone if quick.
PROFILE_THETAS = (24.0, 30.0, 20.0)
#: Per mode: profile heights (ℓ) and multiples of H_stop(θ), tolerances, accuracies compared;
#: timing (repeats until min_timing_s, s); a verdict's budget (s: the dynamic method's steps
#: grow near Φ at μ = 200); the stability grids' H/H_stop, dense near 1.
MODES = {"full": dict(heights=(5.0, 10.0, 20.0, 40.0), hstop_multiples=(1e3,),
                      accuracies=(1e-4, 1e-6, 1e-8, 1e-10),
                      tols=tuple(10.0 ** -k for k in range(3, 13)), min_timing_s=0.3,
                      max_repeats=25, budget_s=30.0,
                      ratios=(0.5, 0.7, 0.9, 0.97, 0.99, 0.997, 1.003, 1.01, 1.03, 1.1, 1.4, 2.0),
                      extreme_ratios=(0.5, 0.9, 0.99, 1.01, 1.1, 2.0)),
         "quick": dict(heights=(5.0, 40.0), hstop_multiples=(), tols=(1e-4, 1e-6, 1e-8, 1e-10),
                       accuracies=(1e-6, 1e-10), min_timing_s=0.02, max_repeats=3,
                       budget_s=10.0, ratios=(0.5, 0.99, 1.01, 2.0), extreme_ratios=(0.5, 2.0))}
#: One parameter of the paper's fit moved far each way (Φ from 1.8° to 78.7°).
EXTREME_SETS = {"gamma=0.2": dict(gamma=0.2), "gamma=1000": dict(gamma=1000.0),
                "mu=0.02": dict(mu=0.02), "mu=200": dict(mu=200.0),
                "ell=0.001": dict(ell=1e-3), "ell=1000": dict(ell=1e3)}
#: Points of an order or cost fit: the finest ones.
FIT_POINTS = 4


#: A method's verdict against the exact one (stability.csv's ``outcome``): correct, wrong,
#: undecided, not-converged, blow-up, refused (the words the stability map draws).
VerdictOutcome = Word("VerdictOutcome", {w.upper().replace("-", "_"): w for w in OUTCOME_STYLES})
#: The outcome of a method that gave no verdict, by its status (else not converged).
FAILURES = {Status.REFUSED: VerdictOutcome.REFUSED, Status.DIVERGED: VerdictOutcome.BLOW_UP,
            Status.OVERFLOW: VerdictOutcome.BLOW_UP, Status.BLOW_UP: VerdictOutcome.BLOW_UP}
#: One point of a work-precision ladder (None: the method's default).
Case = namedtuple("Case", "method variant N rtol t_end", defaults=(None, None, None))
#: Ladders per mode: (method, variant, Ns, rtols, horizons t_end), None for the default;
#: the N ladders' rtol is below the error they measure.
LADDERS = {"quick": (("exact", "closed-form", None, None, None),
                     ("exact-bisection", "rtol", None, (1e-4, 1e-10), None),
                     ("linear", "richardson", (8, 32, 128), (1e-12,), None),
                     ("nonlinear", "richardson", (16, 64), (1e-10,), None),
                     ("dynamic", "horizon", (32,), (2e-2,), (1e3,))),
           "full": (("exact", "closed-form", None, None, None),
                    ("exact-bisection", "rtol", None, (1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12), None),
                    ("linear", "richardson", (8, 16, 32, 64, 128, 256, 512, 1024), (1e-12,), None),
                    ("linear", "rtol", None, (1e-2, 1e-4, 1e-6, 1e-8, 1e-10), None),
                    ("nonlinear", "richardson", (16, 32, 64, 128, 256, 500, 1000), (1e-10,), None),
                    ("nonlinear", "rtol", None, (1e-2, 1e-4, 1e-6, 1e-8), None),
                    ("dynamic", "horizon", (32,), (2e-3,), (1e3, 1e4, 1e5, 1e6)),
                    ("dynamic", "mesh", (64, 128), (2e-3,), (1e4,)))}


def hstop_cases(quick: bool) -> list[Case]:
    """The work-precision ladders of every H_stop method (reduced with ``quick``)."""
    return [Case(m, variant, N, r, t_end)
            for m, variant, Ns, rtols, t_ends in LADDERS["quick" if quick else "full"]
            for t_end in t_ends or (None,) for N in Ns or (None,) for r in rtols or (None,)]


def profile_cases(params: STZParameters, quick: bool) -> list[tuple[float, float]]:
    """(θ in degrees, H in units of ℓ) of the profile study: the flowing heights (H > H_stop)."""
    mode, cases = MODES["quick" if quick else "full"], []
    for theta in PROFILE_THETAS[:1 if quick else None]:
        hs = float(hstop_exact(theta, params))
        heights = mode["heights"] + tuple(k * hs for k in mode["hstop_multiples"])
        cases += [(theta, H) for H in heights if H > hs]  # none at θ ≤ Φ (H_stop = ∞)
    return cases


def check_bench_parameters(params: STZParameters, quick: bool = False) -> None:
    """An InputError if mpmath is missing or the study cannot run at ``params``."""
    if importlib.util.find_spec("mpmath") is None:
        raise InputError("stzgran bench needs mpmath for the independent reference of its "
                         "profile study: pip install mpmath (or pip install -e '.[test]')")
    steepest = max(PROFILE_THETAS[:1 if quick else None])
    try:
        check_rates(steepest, params)
    except InputError as exc:
        raise InputError(f"the profile study of stzgran bench runs up to θ = {steepest:g}°, "
                         f"where {str(exc).split('; use')[0]}; use μ ≤ "
                         f"{MAX_MU_ZETA / math.tan(math.radians(steepest)):.4g}") from None
    phi = coulomb_angle(params)
    if phi + NEAR_PHI_OFFSETS[-1] >= EXTREME_STEEP_CAP:
        raise InputError(
            f"the Coulomb angle Φ = {phi:.6g}° (γ = {params.gamma:g}, μ = {params.mu:g}) "
            f"leaves no flowing angle below {EXTREME_STEEP_CAP:g}° to benchmark; use a larger "
            f"γ or μ (Φ ≤ {EXTREME_STEEP_CAP - NEAR_PHI_OFFSETS[-1]:g}° is needed)")


def work_precision_angles(params: STZParameters) -> tuple[float, ...]:
    """Near-Φ, mid, steep angles (degrees): Φ + 0.2°, 24°, 60° (Φ > 23°: thirds to 89°)."""
    phi = coulomb_angle(params)
    if phi + 1.0 < MID_DEG:
        return (phi + NEAR_PHI_DEG, MID_DEG, STEEP_DEG)
    return (phi + NEAR_PHI_DEG, phi + (EXTREME_STEEP_CAP - phi) / 3,
            phi + 2 * (EXTREME_STEEP_CAP - phi) / 3)


def hstop_reference(theta_deg: float, params: STZParameters) -> tuple[float, str]:
    """The exact H_stop (units of ℓ; ∞ at θ ≤ Φ) in 40-digit arithmetic, and its name."""
    import mpmath

    with mpmath.workdps(40):
        z = mpmath.tan(mpmath.mpf(float(theta_deg)) * mpmath.pi / 180)
        A = mpmath.mpf(params.gamma) * z * mpmath.tanh(mpmath.mpf(params.mu) * z)
        q = mpmath.sqrt(A - 1) if A > 1 else None
        value = float(2 * mpmath.mpf(params.ell) * mpmath.atan(1 / q) / q) if q else math.inf
    return value, "closed form in 40-digit arithmetic (mpmath)"


def _measure(mode: dict, solve, reference: float, **fields) -> dict:
    runs = []  # (wall, CPU) of each repeat; the row keeps the fastest
    while sum(w for w, _ in runs) < mode["min_timing_s"] and len(runs) < mode["max_repeats"]:
        c0, t0 = time.process_time(), time.perf_counter()
        out = solve()
        runs.append((time.perf_counter() - t0, time.process_time() - c0))
    row = dict(baseline=False, H=math.nan, N=0, rtol=math.nan, options="",
               rel_error_estimate=math.nan, evaluations=1, iterations=0, message="")
    row.update(fields, reference=reference, rel_error=abs(out["value"] / reference - 1.0)
               if math.isfinite(out["value"]) else math.nan)
    row.update(out, time_s=min(runs)[0], cpu_s=min(runs)[1], repeats=len(runs))
    return {**row, "ok": Status(row["status"]).ok}


def _hstop_row(case: Case, theta: float, params: STZParameters, mode: dict) -> dict:
    def solve():
        r = hstop_at(theta, params, case.method, case.rtol, case.N, t_end=case.t_end)
        return dict(value=r.hstop, rel_error_estimate=r.rel_error_estimate, status=r.status,
                    evaluations=r.evaluations, iterations=r.iterations, message=r.message)

    ref, kind = hstop_reference(theta, params)
    return _measure(mode, solve, ref, study="hstop", method=case.method, variant=case.variant,
                    label=f"{case.method} ({case.variant})", theta_deg=theta,
                    N=case.N or method(case.method).defaults.get("N", 0),
                    rtol=case.rtol or math.nan, reference_kind=(
                        f"{kind}: the same formula, so this error is rounding only"
                        if case.method == "exact" else kind),
                    options=f"t_end={case.t_end:g}" if case.t_end else "")


def _profile(variant: str, tol: float, theta: float, H: float, params: STZParameters,
             ref: dict) -> dict:
    # The peer, or the public call stzgran.profile(θ, H, rtol=tol) with its validation.
    if variant == "solve_bvp":
        out = peer_profile(theta, H, params, tol)
        scalars = (out["u_surface"], out["T_base"], out["Delta_base"])
        got = dict(N=out["nodes"], message=f"solve_bvp status {out['status']}: {out['message']}",
                   status=Status.CONVERGED if out["status"] == 0 else Status.NOT_CONVERGED)
    else:
        rtol, N, max_N, max_iter = check_settings(theta, params, tol)
        p = solve_height(theta, H, params, rtol, N, max_N, "nonlocal", max_iter, "auto")
        scalars = (float(p.u[-1]), float(p.T[0]), float(p.Delta[0]))
        got = dict(N=max(p.degrees or p.intervals), status=p.status, iterations=p.iterations,
                   message=p.message, rel_error_estimate=max(p.rel_error_estimate.values()))
    errors = [abs(v / ref[k] - 1.0) for v, k in zip(scalars, ("u", "T_base", "Delta_base"))]
    return {**got, "value": scalars[0], "rel_error": max(errors) if all(map(math.isfinite, errors))
            else math.nan}


def _profile_row(variant: str, tol: float, theta: float, H: float, params: STZParameters,
                 mode: dict, refs: dict) -> dict:
    from stzgran.solvers.reference import reference_profile

    if (theta, H) not in refs:
        r = reference_profile(theta, H, params)
        if r.status != Status.CONVERGED:
            raise SolverError(f"profile reference at θ = {theta:g}°, H = {H:g} did not converge "
                              f"(estimate {r.error_estimate['u_surface']:.1g})", status=r.status)
        refs[theta, H] = dict(u=r.u_surface, T_base=r.T_base, Delta_base=r.Delta_base,
                              error_estimate=max(r.error_estimate.values()),
                              kind="stzgran.solvers.reference (spectral-element Nyström, "
                                   "12 digits): worst of u(H), T(0), Δ(0)")
        for v in ("adaptive", "solve_bvp"):  # one untimed call each: imports, caches
            _profile(v, tol, theta, H, params, refs[theta, H])
    ref = refs[theta, H]
    name = "peer" if variant == "solve_bvp" else "stzgran.profile"
    return _measure(mode, lambda: _profile(variant, tol, theta, H, params, ref), ref["u"],
                    study="profile", method=name, variant=variant, label=name,
                    baseline=variant == "solve_bvp", theta_deg=theta, H=H, rtol=tol,
                    reference_kind=ref["kind"])


def bench_tasks(params: STZParameters, quick: bool, methods=METHODS, refs=None) -> list:
    """Every row :func:`run_bench` makes, in order, as (table, task): ``task()`` returns one
    row of ``table``; the profile references go into ``refs`` ({(θ, H): reference})."""
    mode = MODES["quick" if quick else "full"]
    refs = {} if refs is None else refs
    angles = work_precision_angles(params)
    # Quick mode runs the slow dynamic cases at the mid angle only.
    tasks = [("work_precision", partial(_hstop_row, case, theta, params, mode))
             for theta in angles for case in hstop_cases(quick) if case.method in methods
             and not (quick and case.method == "dynamic" and theta != angles[1])]
    tasks += [("work_precision", partial(_profile_row, variant, tol, theta, H, params, mode,
                                         refs))
              for theta, H in profile_cases(params, quick) for variant in ("adaptive", "solve_bvp")
              for tol in mode["tols"]]
    return tasks + [("stability", partial(_stability_row, name, pt, mode["budget_s"]))
                    for pt in stability_points(params, quick)
                    for name in VERDICT_METHODS if name in methods]


@dataclass(frozen=True)
class MethodVerdict(Outcome):
    """One method's verdict at one (θ, H), None if there is none; ``value`` the predicate
    (A κ_h − 1, b or u(H) at t_end; NaN if none)."""

    verdict: Verdict | None
    status: Status
    iterations: int
    value: float
    message: str

    def judged(self, exact: Verdict) -> VerdictOutcome:
        """This verdict against the exact one; if none, why not (by status, never by message)."""
        if self.verdict is None:
            return FAILURES.get(self.status, VerdictOutcome.NOT_CONVERGED)
        if self.verdict == Verdict.UNDECIDED:
            return VerdictOutcome.UNDECIDED
        return VerdictOutcome.CORRECT if self.verdict == exact else VerdictOutcome.WRONG


def _signed(value: float, status, iterations: int, message: str) -> MethodVerdict:
    if not math.isfinite(value):
        return MethodVerdict(None, status, iterations, value, message)
    return MethodVerdict(Verdict.FLOWING if value > 0 else Verdict.JAMMED, Status.CONVERGED,
                         iterations, value, message)


def method_verdict(name: str, theta: float, H: float, params: STZParameters,
                   budget_s: float | None = None) -> MethodVerdict:
    """A verdict method's verdict at one height (θ in degrees) with its default settings;
    failed if over ``budget_s`` (s, wall time), refused by a guard or failing (not bugs)."""
    N = method(name).defaults["N"]
    try:
        with time_budget(budget_s), np.errstate(all="ignore", over="raise"):
            A = float(linear_gain(math.tan(math.radians(theta)), params))
            if name == "linear":
                f = LinearPredicate(A - 1.0, params.ell, N)(H)
                return _signed(f, Status.PREDICATE_FAILED, 0,
                               f"A κ_h − 1 = {f:.3g} (Richardson N = {N}, {2 * N})")
            if name == "nonlinear" and A <= 1.0:  # the method's rule (hstop_at): no solve
                return MethodVerdict(Verdict.JAMMED, Status.JAMS_AT_ANY_HEIGHT, 0, math.nan,
                                     "θ ≤ Φ: A κ1(H) < 1 at every H, no layer flows")
            if name == "nonlinear":
                pred = NonlinearPredicate(theta, params, N)
                b = pred(H)
                return _signed(b, pred.last_failure_status or Status.PREDICATE_FAILED,
                               pred.newton_iterations, pred.last_failure if math.isnan(b)
                               else f"b_R = {b:.3g} (Richardson N = {N}, {2 * N})")
            # As dynamic_threshold does: below Φ there is no mean-field flow to start from.
            verdict, result = dynamic_verdict(theta, H, params, N=N,
                                              init="uniform" if A > 1.0 else "jammed")
            u_end = float(result.surface_velocity[-1])
            if not math.isfinite(u_end):
                return MethodVerdict(None, Status.BLOW_UP, result.nsteps, u_end,
                                     f"surface velocity not finite ({result.message})")
            return MethodVerdict(Verdict(verdict.verdict), Status(result.status),
                                 result.nsteps, u_end, verdict.reason)
    except OverBudget:
        return MethodVerdict(None, Status.TIME_BUDGET, 0, math.nan,
                             f"no verdict within the bench's budget of {budget_s:g} s")
    except InputError as exc:
        return MethodVerdict(None, Status.REFUSED, 0, math.nan, str(exc))
    except SolverError as exc:
        return MethodVerdict(None, Status(exc.status), exc.iterations or 0, math.nan, str(exc))
    except (FloatingPointError, OverflowError) as exc:
        return MethodVerdict(None, Status.OVERFLOW, 0, math.nan, f"floating-point overflow: {exc}")


#: A point of the stability map: θ in degrees, H in units of ℓ, ratio = H/H_stop (0 below Φ).
StabilityPoint = namedtuple("StabilityPoint", "set_name params theta_deg H ratio")


def stability_points(params: STZParameters, quick: bool) -> list[StabilityPoint]:
    """The main grid for ``params`` and the extreme sets' points (fewer with ``quick``)."""
    mode = MODES["quick" if quick else "full"]
    phi = coulomb_angle(params)
    main = (work_precision_angles(params) if quick else
            [phi + d for d in NEAR_PHI_OFFSETS]
            + [t for t in (20.0, 22.0, 24.0, 27.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0)
               if t > phi + NEAR_PHI_OFFSETS[-1]])
    # Below-Φ probes at these heights (units of ℓ), the extreme sets' at 10.
    sets = [("main", params, main, mode["ratios"], (1.0,) if quick else (1.0, 100.0))]
    for name, change in list(EXTREME_SETS.items())[:1 if quick else None]:
        p = params.with_(**change)
        phi = coulomb_angle(p)
        steep = STEEP_DEG if phi < 50.0 else 0.5 * (phi + EXTREME_STEEP_CAP)
        thetas = (phi + NEAR_PHI_DEG, 0.5 * (phi + steep), steep)
        sets.append((name, p, thetas[1:2] if quick else thetas, mode["extreme_ratios"],
                     () if quick else (10.0,)))
    pts = []
    for name, p, thetas, ratios, below in sets:
        pts += [StabilityPoint(name, p, t, r * float(hstop_exact(t, p)), r)
                for t in thetas for r in ratios]
        phi = coulomb_angle(p)
        if phi > BELOW_PHI_DEG:
            pts += [StabilityPoint(name, p, phi - BELOW_PHI_DEG, k * p.ell, 0.0) for k in below]
    return pts


def _stability_row(name: str, pt: StabilityPoint, budget_s: float) -> dict:
    exact_value = float(gain_defect(pt.theta_deg, pt.H, pt.params))  # A κ1(H) − 1
    exact = Verdict.FLOWING if exact_value > 0 else Verdict.JAMMED
    c0, t0 = time.process_time(), time.perf_counter()
    v = method_verdict(name, pt.theta_deg, pt.H, pt.params, budget_s)
    return {**asdict(v), "verdict": v.verdict or "", "outcome": v.judged(exact),
            "time_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
            "set": pt.set_name, "gamma": pt.params.gamma, "mu": pt.params.mu,
            "ell": pt.params.ell, "coulomb_angle_deg": coulomb_angle(pt.params),
            "theta_deg": pt.theta_deg, "H": pt.H, "H_over_hstop": pt.ratio, "method": name,
            "hstop_exact": float(hstop_exact(pt.theta_deg, pt.params)),
            "exact_verdict": exact, "exact_value": exact_value}


def ladder_fit(rows, kind: str) -> dict:
    """Of rows sorted by N, the order p of error ∝ N^(−p) (``kind`` "order") or the exponent k
    of time ∝ N^k ("exponent"), with the ``N`` and ``values`` fitted (the finest ones)."""
    if kind == "order":  # below 1e-12 or 10 rtol the root finder, not the mesh, limits it
        rows = [r for r in rows if math.isfinite(r["rel_error"]) and r["rel_error"] > 1e-12
                and not (r["rtol"] > 0 and r["rel_error"] < 10 * r["rtol"])]
    y, sign = ("rel_error", -1.0) if kind == "order" else ("time_s", 1.0)
    rows = [r for r in rows if kind == "order" or r["N"] >= 64][-FIT_POINTS:]  # overheads
    N, values = [r["N"] for r in rows], [r[y] for r in rows]
    return {kind: sign * loglog_slope(N, values), "N": N, "values": values}


def summarise(wp_rows, srows, accuracies=MODES["full"]["accuracies"]) -> dict:
    """bench.json's summary: orders, cost exponents, estimate coverage, speed-ups over the peer
    per accuracy and (θ, H), verdict counts and failures, rows that missed their tolerance."""
    usable = [r for r in wp_rows if r["status"] in USABLE_STATUSES]
    hstop = [r for r in usable if r["study"] == "hstop"]
    orders, costs, coverage, counts, equal = {}, {}, {}, {}, []
    for m in ("linear", "nonlinear"):
        for theta in sorted({r["theta_deg"] for r in hstop}):
            lad = sorted((r for r in hstop if (r["method"], r["variant"], r["theta_deg"])
                          == (m, "richardson", theta)), key=lambda r: r["N"])
            if len(lad) >= 2:
                for fits, kind in ((orders, "order"), (costs, "exponent")):
                    fits.setdefault(f"{m} (richardson)", {})[f"{theta:.4f}"] = ladder_fit(lad, kind)
    for m in METHODS:
        est = [r for r in hstop if r["method"] == m
               and math.isfinite(r["rel_error_estimate"]) and math.isfinite(r["rel_error"])]
        if est:
            coverage[m] = dict(rows=len(est), error_above_estimate=sum(
                r["rel_error"] > r["rel_error_estimate"] for r in est), worst_ratio=max(
                (r["rel_error"] / r["rel_error_estimate"] for r in est
                 if r["rel_error_estimate"] > 0), default=math.nan))
    for m in dict.fromkeys(r["method"] for r in srows):
        mine = [r for r in srows if r["method"] == m]
        counts[m] = {o.value: sum(r["outcome"] == o for r in mine) for o in VerdictOutcome}
        counts[m].update(
            total=len(mine), median_time_s=float(statistics.median(r["time_s"] for r in mine)),
            max_time_s=float(max(r["time_s"] for r in mine)),
            failures=[{k: r[k] for k in ("set", "theta_deg", "H_over_hstop", "outcome",
                                         "status", "message")}
                      for r in mine if r["outcome"] != VerdictOutcome.CORRECT])
    prows = [r for r in wp_rows if r["study"] == "profile" and r["ok"]]
    none = dict(rtol=math.nan, rel_error=math.nan, time_s=math.nan)
    for theta, H in dict.fromkeys((r["theta_deg"], r["H"]) for r in prows):
        for acc in accuracies:
            # Each solver's fastest ok run at least as accurate (profile_peer.py's reading).
            peer, mine = (min((r for r in prows if (r["theta_deg"], r["H"]) == (theta, H)
                               and r["baseline"] == b and r["rel_error"] <= acc),
                              key=lambda r: r["time_s"], default=none) for b in (True, False))
            equal.append(dict(theta_deg=theta, H=H, accuracy=acc, peer_tol=peer["rtol"],
                              peer_error=peer["rel_error"], peer_time_s=peer["time_s"],
                              rtol=mine["rtol"], error=mine["rel_error"],
                              time_s=mine["time_s"], ratio=peer["time_s"] / mine["time_s"]))
    return dict(orders=orders, cost_exponents=costs, estimate_coverage=coverage,
                equal_accuracy=equal, stability=counts,
                tolerance_not_met=sum(not r["ok"] for r in usable))


#: Everything ``stzgran bench`` writes: ``tables`` {CSV name: rows}; ``seconds`` in s.
BenchResult = namedtuple("BenchResult", "tables profile_references summary machine settings "
                         "methods seconds")


def settings_description(params: STZParameters, quick: bool, methods) -> dict:
    """bench.json's settings: the mode's :data:`MODES` entry and what it gives (cases: CSV rows)."""
    mode = "quick" if quick else "full"
    return dict(mode=mode, methods=list(methods), **MODES[mode],
                work_precision_angles_deg=list(work_precision_angles(params)),
                extreme_sets=dict(list(EXTREME_SETS.items())[:1 if quick else None]),
                verdict_defaults={m: dict(method(m).defaults) for m in VERDICT_METHODS},
                timing="minimum wall time over repeats (CPU time of that run beside)")


def check_methods(methods: str) -> tuple[str, ...]:
    """The methods of a comma-separated string, in :data:`METHODS` order (else InputError)."""
    names = [m.strip() for m in methods.split(",") if m.strip()]
    bad = [m for m in names if m not in METHODS]
    if not names or bad:
        raise InputError(f"--methods {methods!r}: unknown method(s) {', '.join(bad) or '(none)'}; "
                         f"give a comma-separated subset of {','.join(METHODS)}")
    return tuple(m for m in METHODS if m in names)


def run_bench(params: STZParameters, quick: bool = False, methods=METHODS,
              callback=None) -> BenchResult:
    """Run and summarise the studies of ``methods``; ``callback`` gets every row when made."""
    t0 = time.perf_counter()
    deps = np.show_config(mode="dicts").get("Build Dependencies", {})  # numpy's BLAS, LAPACK
    machine = dict(cpu_count=os.cpu_count(), cpus_available=len(os.sched_getaffinity(0))
                   if hasattr(os, "sched_getaffinity") else None,
                   processor=platform.processor() or platform.machine(),
                   load_average_1_5_15=list(os.getloadavg()),
                   blas={k: {kk: v.get(kk) for kk in ("name", "version") if kk in v}
                         for k, v in deps.items() if k in ("blas", "lapack")})
    tables, refs = {"work_precision": [], "stability": []}, {}
    for table, task in bench_tasks(params, quick, methods, refs):
        tables[table].append(task())
        (callback or (lambda row: None))(tables[table][-1])
    machine["load_average_end"] = list(os.getloadavg())
    mode = MODES["quick" if quick else "full"]
    return BenchResult(tables, refs, summarise(*tables.values(), mode["accuracies"]), machine,
                       settings_description(params, quick, methods), tuple(methods),
                       time.perf_counter() - t0)


def write_bench(result: BenchResult, out, params: STZParameters, *, started: float) -> None:
    """Write the CSVs, figures and bench.json into ``out``; ``started``: perf_counter() at start."""
    texts = (work_precision_text(result.summary, params),
             stability_text(result.summary, result.methods))
    wp, stability = result.tables.values()
    charted = [r for r in wp if r["status"] in USABLE_STATUSES]  # a value, maybe a missed rtol
    heights = [min(result.settings["heights"]), max(result.settings["heights"])]  # in (d)
    figures = (plot_work_precision(charted, work_precision_angles(params),
                                   result.summary["equal_accuracy"], heights, text=texts[0]),
               plot_stability(stability, result.methods, text=texts[1]))
    results = dict(machine=result.machine, compute_time_s=result.seconds, summary=result.summary,
                   profile_references={f"theta={t:g},H={h:g}": r
                                       for (t, h), r in result.profile_references.items()})
    for (name, rows), columns, fig in zip(result.tables.items(),
                                          (WORK_PRECISION_COLUMNS, STABILITY_COLUMNS), figures):
        table = pd.DataFrame(rows, columns=[c for c in columns if not rows or c in rows[0]])
        out.write_csv(f"{name}.csv", table)
        out.save_figure(f"{name}.png", fig)
    out.write_json("bench.json", add_figures(sidecar(
        "bench", params, method=",".join(result.methods), settings=result.settings,
        status=Status.OK, wall_time_s=time.perf_counter() - started, results=results), *texts))


def summary_lines(result: BenchResult) -> list[str]:
    """What the command prints: speed-ups over the peer, verdict counts, the run's time."""
    return (comparison_words(result.summary["equal_accuracy"])
            + [f"{m:12s} verdicts: {verdict_words(c)}"
               for m, c in result.summary["stability"].items()]
            + [f"computed in {result.seconds:.3g} s"])
