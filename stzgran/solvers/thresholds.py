"""H_stop(θ) by each method of :mod:`stzgran.solvers.threshold_methods`: :func:`hstop_sweep`
(``docs/hstop.md``). scipy and the solvers load on use: the closed form needs neither."""

from __future__ import annotations

import math
import time
from collections import namedtuple
from dataclasses import dataclass, replace
from functools import partial
from typing import Callable

import numpy as np

from stzgran.model import check_angle, hstop_exact, kernel_principal_eigenvalue, linear_gain
from stzgran.parameters import STZParameters, check_number, check_positive, check_rtol
from stzgran.solvers.mesh import (H_OVER_ELL_RANGE, MAX_INTERVALS, MIN_INTERVALS, mass_matrix,
                                  tridiagonal_product, uniform_mesh)
from stzgran.solvers.threshold_methods import (DEFAULT_METHOD, DEFAULT_T_END, MAX_ANGLES,
                                               MESHED_METHOD_NAMES, METHOD_NAMES, default_rtol,
                                               method)
from stzgran.status import InputError, Outcome, SolverError, Status, Verdict, shown_against

EPS = float(np.finfo(float).eps)
LINEAR_N = method("linear").defaults["N"]
PREDICATE_N = method("dynamic").defaults["N"]
USABLE_STATUSES = frozenset({Status.CLOSED_FORM, Status.CONVERGED, Status.JAMS_AT_ANY_HEIGHT,
                             Status.TOLERANCE_NOT_MET, Status.HORIZON_LIMITED})  #: H_stop written
RICHARDSON_PART = "discretisation (Richardson table)"
ROOT_SHARE = 0.01    #: the root finder's share of rtol
ROOT_FLOOR = 1e-13    #: but no less than what doubles resolve on log H
X_RTOL = 4 * EPS    #: scipy's smallest relative tolerance on x = log H
NONLINEAR_MESH = "composite"
#: The noise probe: b_R at PROBE_POINTS heights over H (1 ± PROBE_HALF_WIDTH); NOISE_SIGMAS σ̂.
PROBE_POINTS = 12
PROBE_HALF_WIDTH = 2e-6
NOISE_SIGMAS = 6.0
NEWTON_TOL_TIGHT = 1e-12    #: asked first (keeps b smooth near its root), then the default
NONLINEAR_BRACKET_FACTOR = 1.01     #: 1 % steps stay where the b < 0 continuation is valid
DYNAMIC_MIN_RTOL = 1e-3     #: smallest gap bisected beside the band (the horizon sets it)
DYNAMIC_SECONDS = 60.0      #: wall-time budget of one angle's dynamic bisection (s)
DYNAMIC_MAX_RUNS = 40       #: and its cap on time integrations
MAX_REFINE = 8      #: the cost cap: N is doubled up to 8 × its start while rtol is missed
MAX_EXPANSIONS = 120    #: bracket steps of the root finder


@dataclass(frozen=True)
class HstopResult(Outcome):
    """H_stop at one angle, a row of ``hstop.csv`` (its columns in ``docs/hstop.md``)."""

    theta_deg: float
    hstop: float
    status: Status
    method: str
    bracket_lo: float
    bracket_hi: float
    rel_error_estimate: float
    evaluations: int
    iterations: int
    message: str


#: A named relative part of an error estimate; ``falls_with_N`` if a finer mesh lowers it.
ErrorPart = namedtuple("ErrorPart", ["name", "value", "falls_with_N"], defaults=[False])


def tolerance_message(estimate: float, rtol: float, bracket: float, parts) -> str:
    """One line on an estimate above rtol: its parts, and whether raising N can meet rtol."""
    terms = [*([ErrorPart("root-finder bracket", bracket)] if bracket > 0 else []), *parts]
    listed = ", ".join(f"{p.name} {p.value:.2g}" for p in terms)
    if len(terms) > 1:
        listed += f"; largest: {max(terms, key=lambda p: p.value).name}"
    head = f"estimated relative error {shown_against(estimate, rtol, 3)} > rtol {rtol:g} ({listed})"
    meshed = [p for p in parts if p.falls_with_N]
    falling = sum(p.value for p in meshed)
    if meshed and falling > estimate - rtol:
        return (f"{head}: raise N, which lowers the {' and '.join(p.name for p in meshed)}, "
                "or loosen rtol")
    if meshed:
        head += (f": raising N cannot meet rtol (the parts that fall with N add up to "
                 f"{falling:.2g}, less than the excess {estimate - rtol:.2g})")
    return f"{head}: loosen rtol"


def from_root(theta: float, method: str, root: HstopResult, *, rtol: float,
              parts=()) -> HstopResult:
    """The result of a root search at ``theta`` (degrees), bound and bracket widened by parts."""
    extra = float(sum(p.value for p in parts)) if root.ok else 0.0
    estimate = root.rel_error_estimate + extra    # nan, as the root, unless ok
    res = replace(root, theta_deg=theta, method=method, rel_error_estimate=estimate,
                  bracket_lo=root.bracket_lo * (1.0 - extra),
                  bracket_hi=root.bracket_hi * (1.0 + extra))
    if not estimate > rtol:     # met, or nan: failed
        return res
    advice = tolerance_message(estimate, rtol, root.rel_error_estimate, parts)
    return replace(res, status=Status.TOLERANCE_NOT_MET, message=f"{advice}; {root.message}")


def find_threshold(f: Callable[[float], float], guess: float, rtol: float = 1e-8,
                   method: str = "brentq", factor: float = 2.0) -> HstopResult:
    """The root of a monotone f(H) (< 0 or False: jams) to ``rtol``, bracketed from ``guess`` (ℓ)
    by ``factor`` a step, then scipy's ``method`` on log H; an HstopResult of theta_deg nan."""
    import scipy.optimize

    values, calls, lo, hi = {}, 0, math.nan, math.nan

    def g(x):
        nonlocal calls
        if x not in values:     # scipy evaluates the bracket ends again: they are known
            calls += 1
            v = f(math.exp(x))
            v = (1.0 if v else -1.0) if isinstance(v, (bool, np.bool_)) else float(v)
            if math.isnan(v):
                raise FloatingPointError(math.exp(x))
            values[x] = v
        return values[x]

    def result(status, message, root=math.nan, bound=math.nan, iterations=0):
        return HstopResult(math.nan, root, status, method, lo, hi, bound, calls, iterations,
                           message)

    try:
        a = b = math.log(guess)
        step = math.log(factor) * (-1.0 if g(a) > 0 else 1.0)
        for _ in range(MAX_EXPANSIONS + 1):     # the guess, then each expansion
            if (g(b) > 0) != (g(a) > 0):
                break
            a, b = b, b + step
        else:
            return result(Status.NO_BRACKET, f"no sign change: the layer "
                          f"{'jams' if step > 0 else 'flows'} at every H from {guess:.6g} to "
                          f"{math.exp(a):.6g} ({MAX_EXPANSIONS} expansions)")
        a, b = min(a, b), max(a, b)
        lo, hi = math.exp(a), math.exp(b)
        xtol = math.log1p(rtol) - X_RTOL * max(abs(a), abs(b)) - 2 * EPS
        if xtol <= 0.0:
            return result(Status.ROUNDING_LIMIT, f"rtol = {rtol:g} is below the resolution of "
                          f"double precision at H = {lo:.6g}")
        x, info = getattr(scipy.optimize, method)(g, a, b, xtol=xtol, rtol=X_RTOL,
                                                  full_output=True, disp=False)
    except FloatingPointError as nan:     # raised by g, or by f under np.errstate
        return result(Status.PREDICATE_FAILED, f"predicate is NaN at H = {nan.args[0]:.6g}")
    if not info.converged:
        return result(Status.MAX_ITERATIONS, f"no convergence in {info.iterations} steps",
                      iterations=info.iterations)
    delta = xtol + X_RTOL * abs(x)      # scipy's guarantee: |x − x*| ≤ delta
    lo, hi = math.exp(max(x - delta, a)), math.exp(min(x + delta, b))
    bound = math.expm1(delta) + EPS
    return result(Status.CONVERGED, f"{method} on log H: within {bound:.2g} of the predicate's "
                  f"root after {info.iterations} steps", math.exp(x), bound, info.iterations)


def rounding_part(theta: float, params: STZParameters) -> ErrorPart:
    """H_stop's relative rounding error at ``theta`` (degrees, > Φ): A − 1's, which no N lowers."""
    rad = math.radians(theta)
    gain = float(linear_gain(math.tan(rad), params))
    angle = EPS * rad / (math.sin(rad) * math.cos(rad))
    # 8 ulps: tan, tanh, sqrt, arctan and the division each add about one.
    return ErrorPart("rounding of A(θ)", 8 * EPS + (2 * EPS + 2 * angle) * gain / (gain - 1.0))


def exact_hstop(theta: float, params: STZParameters, *, excess: float, rtol: float,
                start: float, bisect: bool = False, **_settings) -> HstopResult:
    """The ``exact`` method (the closed form) or, ``bisect``, ``exact-bisection`` (the root of
    A κ1(H) − 1 with the exact κ1), bracketed by the rounding error (> rtol near Φ)."""
    if bisect:
        gain = excess + 1.0
        root = find_threshold(lambda H: gain * kernel_principal_eigenvalue(H, params.ell) - 1.0,
                              start, max(ROOT_SHARE * rtol, ROOT_FLOOR))
    else:
        h = float(hstop_exact(theta, params))
        root = HstopResult(theta, h, Status.CLOSED_FORM, "exact", h, h, 0.0, 0, 0,
                           "closed form (2ℓ/q) arctan(1/q)")
    return from_root(theta, "exact-bisection" if bisect else "exact", root, rtol=rtol,
                     parts=(rounding_part(theta, params),))


def robin_pencil(mesh, ell: float):
    """The P1 pencil (ℓ²S + ℓB, M) on ``mesh`` as (off, diag) pairs of shapes (N,) and (N + 1,)."""
    link = ell * ell / mesh.h
    stiff_diag = np.append(link, 0.0) + np.insert(link, 0, 0.0)
    stiff_diag[[0, -1]] += ell
    return (-link, stiff_diag), mass_matrix(mesh)


def principal_eigenpair(mesh, ell: float):
    """(ν, w): the smallest eigenpair of (ℓ²S + ℓB) w = ν M w on ``mesh`` (w > 0, shape (N + 1,),
    wᵀMw = 1) by Rayleigh-quotient iteration; SolverError unless w has one sign and is accurate."""
    from scipy.linalg import lapack

    def solve(off, diag, rhs):      # dgtsv overwrites its inputs; None if singular
        *_, x, info = lapack.dgtsv(off.copy(), diag.copy(), off.copy(), rhs)
        return x if info == 0 and np.all(np.isfinite(x)) else None

    (s_off, s_diag), (m_off, m_diag) = robin_pencil(mesh, ell)
    w = np.ones(mesh.y.size)
    for _ in range(2):      # zero-shift steps: the first competing mode is the third, ν1/ν3 ≤ 1/9
        w = solve(s_off, s_diag, tridiagonal_product(m_off, m_diag, w))
        w /= np.max(np.abs(w))
    rho = math.nan
    for _ in range(12):     # cubic convergence: 3 normally do
        mw = tridiagonal_product(m_off, m_diag, w)
        dw = np.diff(w)     # the stiffness form as squares of differences: no cancellation
        rho_new = (ell * ell * float(np.sum(dw * dw / mesh.h))
                   + ell * (w[0] ** 2 + w[-1] ** 2)) / float(w @ mw)
        change, rho = abs(rho_new - rho), rho_new
        if change <= 1e-12 * rho:
            break
        for nudge in (0.0, 64 * EPS, 1e-12, 1e-9):     # off a shift singular to rounding (h ≪ ℓ)
            shift = rho * (1.0 + nudge)
            z = solve(s_off - shift * m_off, s_diag - shift * m_diag, mw)
            if z is not None:
                break
        if z is None:
            break
        w = z / np.max(np.abs(z))
    aw = np.abs(w)
    r = tridiagonal_product(s_off, s_diag, w) - rho * tridiagonal_product(m_off, m_diag, w)
    scale = (tridiagonal_product(np.abs(s_off), s_diag, aw)
             + rho * tridiagonal_product(m_off, m_diag, aw))
    residual = float(np.max(np.abs(r)) / np.max(scale))
    if not residual <= 1e-12 or not (np.all(w > 0) or np.all(w < 0)):
        raise SolverError("principal eigenvalue: no eigenvector of one sign with a backward "
                          "error ≤ 1e-12", residual=residual)
    return rho, aw / math.sqrt(float(aw @ tridiagonal_product(m_off, m_diag, aw)))


def discrete_nu(H: float, ell: float, N: int) -> float:
    """ν_h of the uniform N-interval mesh on [0, H] (κ_h = 1/(1 + ν_h))."""
    return principal_eigenpair(uniform_mesh(H, N), ell)[0]


def richardson_table(value: Callable[[int], float], N: int) -> tuple[float, float]:
    """(bound, R(N, 2N)): value(n) with O(h²) removed, bound |R(N/2, N) − R(N, 2N)|/(r² − 1)."""
    coarse = max(MIN_INTERVALS, N // 2)
    r2 = (N / coarse) ** 2
    v_c, v_n, v_2n = (value(n) for n in (coarse, N, 2 * N))
    fine = (4.0 * v_2n - v_n) / 3.0
    return abs((r2 * v_n - v_c) / (r2 - 1.0) - fine) / (r2 - 1.0), fine


def refined(solve: Callable, N: int, rtol: float, refine: bool = True) -> HstopResult:
    """``solve(n, guess, factor)`` → (HstopResult, its parts) at n = N, 2N, … ≤ MAX_REFINE N
    (N alone unless ``refine``) while the parts that fall with n exceed the estimate's excess."""
    res, parts = solve(N, None, None)
    cap = min(MAX_REFINE * N, MAX_INTERVALS // 2) if refine else N
    first, evaluations = N, res.evaluations
    while (res.status == Status.TOLERANCE_NOT_MET and 2 * N <= cap
           and sum(p.value for p in parts if p.falls_with_N) > res.rel_error_estimate - rtol):
        N *= 2     # the root moves by less than the estimate: a bracket of 4 estimates
        res, parts = solve(N, res.hstop, 1.0 + max(4.0 * res.rel_error_estimate, 1e-6))
        evaluations += res.evaluations
    capped = res.status == Status.TOLERANCE_NOT_MET and 2 * N > cap
    note = (" (the cost cap)" if refine else " (as given: not raised)") if capped else ""
    return replace(res, evaluations=evaluations, message=f"N = {N}{note}, from {first}; "
                                                         f"{res.message}")


def LinearPredicate(gain_minus_one: float, ell: float, N: int = LINEAR_N) -> Callable:
    """f(H) = A κ_h(H) − 1 = (A − 1 − ν)/(1 + ν), ν = (4 ν_2N − ν_N)/3 (O(h²) removed)."""
    def f(H: float) -> float:
        nu = (4.0 * discrete_nu(H, ell, 2 * N) - discrete_nu(H, ell, N)) / 3
        return (gain_minus_one - nu) / (1.0 + nu)
    return f


def linear_hstop(theta: float, params: STZParameters, *, excess: float, rtol: float, N: int,
                 start: float, refine: bool = True, **_settings) -> HstopResult:
    """The ``linear`` method: the root of A κ_h(H) − 1, ν's Richardson table in its estimate."""
    def solve(n, guess, factor):
        root = find_threshold(LinearPredicate(excess, params.ell, n), guess or start,
                              max(ROOT_SHARE * rtol, ROOT_FLOOR), factor=factor or 2.0)
        parts = ()
        if root.ok:
            table, nu = richardson_table(lambda m: discrete_nu(root.hstop, params.ell, m), n)
            parts = (ErrorPart(RICHARDSON_PART, table / abs(nu), falls_with_N=True),
                     rounding_part(theta, params))
        return from_root(theta, "linear", root, rtol=rtol, parts=parts), parts
    return refined(solve, N, rtol, refine)


class NonlinearPredicate:
    """b_R(H) = (4 b_2N − b_N)/3, b the steady amplitude at ``theta_deg``; NaN if a solve fails."""

    def __init__(self, theta_deg: float, params: STZParameters, N: int):
        self.theta, self.params, self.N = float(theta_deg), params, int(N)
        self.last_failure, self.last_failure_status = "", None
        self._previous = {}
        self.newton_iterations = self.solves = self.fallbacks = 0

    def b(self, H: float, N: int) -> float:
        from stzgran.solvers.steady import MAX_NEWTON_ITER, NEWTON_TOL, steady_amplitude

        self.solves += 1
        previous = self._previous.get(N)
        attempts = [(NEWTON_TOL_TIGHT, previous), (NEWTON_TOL, previous)]
        for tol, initial in attempts + ([(NEWTON_TOL, None)] if previous else []):
            with np.errstate(all="ignore"):     # a failing Newton run may overflow
                res = steady_amplitude(self.theta, H, self.params, N, initial=initial,
                                       mesh_kind=NONLINEAR_MESH, tol=tol, max_iter=MAX_NEWTON_ITER)
            self.newton_iterations += res.iterations
            if res.ok:
                self.fallbacks += tol != NEWTON_TOL_TIGHT
                self._previous[N] = res
                return res.b
        self.last_failure = (f"steady solver (N = {N}) failed at H = {H:.6g}: "
                             f"{res.status}; {res.message}")
        self.last_failure_status = res.status
        return math.nan

    def __call__(self, H: float) -> float:
        b_n = self.b(H, self.N)
        return b_n if math.isnan(b_n) else (4.0 * self.b(H, 2 * self.N) - b_n) / 3.0

    def probe(self, H: float) -> tuple[float, float]:
        """(slope d b_R/dH, noise as a relative error in H) of a line fitted to b_R near H."""
        x = np.linspace(-PROBE_HALF_WIDTH, PROBE_HALF_WIDTH, PROBE_POINTS)
        values = np.array([self(H * (1.0 + xi)) for xi in x])
        if not np.all(np.isfinite(values)):
            return math.nan, math.nan
        coeffs = np.polyfit(x, values, 1)
        resid = values - np.polyval(coeffs, x)
        sigma = math.sqrt(float(resid @ resid) / (PROBE_POINTS - 2))
        return float(coeffs[0] / H), sigma / abs(coeffs[0]) if coeffs[0] != 0 else math.inf


def nonlinear_hstop(theta: float, params: STZParameters, *, excess: float, rtol: float,
                    N: int, start: float, refine: bool = True, **_settings) -> HstopResult:
    """The ``nonlinear`` method: the root of b(H), from the linear threshold in steps of 1 %."""
    seed = linear_hstop(theta, params, excess=excess, rtol=max(rtol, 1e-6), N=LINEAR_N,
                        start=start)
    if not (seed.ok or seed.status == Status.TOLERANCE_NOT_MET):
        return replace(seed, method="nonlinear", message=f"linear start failed: {seed.message}")
    predicate = NonlinearPredicate(theta, params, N)

    def solve(n, guess, factor):
        predicate.N = n     # one predicate: each mesh's Newton runs start from its last solution
        root = find_threshold(predicate, guess or seed.hstop, max(ROOT_SHARE * rtol, ROOT_FLOOR),
                              factor=factor or NONLINEAR_BRACKET_FACTOR)
        if root.ok:
            slope, noise = predicate.probe(root.hstop)
            table, _ = richardson_table(lambda m: predicate.b(root.hstop, m), n)
            parts = (ErrorPart(RICHARDSON_PART, table / (abs(slope) * root.hstop), True),
                     ErrorPart(f"rounding noise of b ({NOISE_SIGMAS:g} sigma)",
                               NOISE_SIGMAS * noise), rounding_part(theta, params))
            if all(math.isfinite(p.value) for p in parts):
                res = from_root(theta, "nonlinear", root, rtol=rtol, parts=parts)
                return replace(res, evaluations=res.evaluations + PROBE_POINTS + 1), parts
            root = replace(root, hstop=math.nan, rel_error_estimate=math.nan,
                           status=Status.PREDICATE_FAILED, message="error estimate failed")
        res = from_root(theta, "nonlinear", root, rtol=rtol)
        return replace(res, message="; ".join(filter(None, (res.message,
                                                          predicate.last_failure)))), ()
    res = refined(solve, N, rtol, refine)
    if not res.ok and res.status != Status.TOLERANCE_NOT_MET:
        return res
    return replace(res, message=f"{res.message}; from the linear threshold {seed.hstop:.8g}; "
                   f"{predicate.newton_iterations} Newton iterations in {predicate.solves} "
                   f"solves, {predicate.fallbacks} at the solver's default tolerance")


def dynamic_verdict(theta_deg, H, params: STZParameters, t_end=DEFAULT_T_END, N=PREDICATE_N,
                    init="uniform"):
    """(ArrestVerdict, EvolveResult) of H at ``theta_deg`` run to t_end from ``init``."""
    from stzgran.solvers import dynamics

    dyn = dynamics.LayerDynamics(theta_deg, H, params, N=N)
    z0 = dyn.initial_state(*dynamics.initial_fields(dyn, init)[:3])
    result = dynamics.evolve(dyn, z0, t_end, n_out=2)
    return dynamics.classify_arrest(result), result


def bracket_result(theta_deg: float, t_end: float, H_jammed: float, H_flowing: float,
                   undecided: list, status: Status, runs: int, bracketing: int) -> HstopResult:
    """The midpoint of [H_jammed (or 0), H_flowing (or inf)], within (H_flowing/H_jammed − 1)/2."""
    band = f" (band from H = {undecided[0]:.6g} to {undecided[-1]:.6g})" if undecided else ""
    bound = 0.5 * (H_flowing / H_jammed - 1.0) if H_jammed else math.inf
    return HstopResult(theta_deg, 0.5 * (H_jammed + H_flowing), status, "dynamic", H_jammed,
                       H_flowing, bound, runs, runs - bracketing,
                       f"dynamic predicate, horizon t_end = {t_end:g}: jammed at H ≤ "
                       f"{H_jammed:.6g}, flowing at H ≥ {H_flowing:.6g}, {len(undecided)} "
                       f"undecided in between{band}")


def dynamic_threshold(theta_deg, params: STZParameters, t_end=DEFAULT_T_END, N=PREDICATE_N,
                      H_guess=None, rel_tol=2e-3, max_seconds=None) -> HstopResult:
    """Bracket H_stop at θ > Φ: both edges of the undecided band bisected from ``H_guess`` (2ℓ)
    to ``rel_tol`` in ≤ DYNAMIC_MAX_RUNS runs and ``max_seconds`` (else status time-budget)."""
    from stzgran.budget import OverBudget, time_budget

    verdicts, late = {}, []
    deadline = time.monotonic() + (math.inf if max_seconds is None else max_seconds)

    def flows(H, above):     # NaN past the caps (runs, seconds) or the meshed heights
        if H not in verdicts:
            left = deadline - time.monotonic()
            if late or left <= 0 or len(verdicts) >= DYNAMIC_MAX_RUNS or not (
                    H_OVER_ELL_RANGE[0] <= H / params.ell <= H_OVER_ELL_RANGE[1]):
                late.extend([H] if left <= 0 else [])
                return math.nan
            try:
                with time_budget(None if max_seconds is None else left):
                    verdicts[H], _ = dynamic_verdict(theta_deg, H, params, t_end, N)
            except OverBudget:
                late.append(H)
                return math.nan
            except SolverError as exc:     # say where: a sweep has many angles and heights
                raise SolverError(f"dynamic method at θ = {theta_deg:g}°, H = {H:.6g} "
                                  f"({len(verdicts)} heights judged): {exc.args[0]}; the "
                                  "linear method gives the same threshold", exc.status) from exc
        return verdicts[H].verdict in above

    def edge(*above):
        return find_threshold(lambda H: flows(H, above), start, rel_tol, method="bisect")

    start = 2.0 * params.ell if H_guess is None else float(H_guess)
    lower = edge(Verdict.FLOWING, Verdict.UNDECIDED)
    upper = edge(Verdict.FLOWING)
    seen = [(H, v.verdict) for H, v in verdicts.items()]
    H_j = max((H for H, v in seen if v == Verdict.JAMMED), default=0.0)
    H_f = min((H for H, v in seen if v == Verdict.FLOWING), default=math.inf)
    und = sorted(H for H, v in seen if v == Verdict.UNDECIDED and H_j < H < H_f)
    status = (Status.MAX_EVALUATIONS if not (lower.ok and upper.ok)
              else Status.HORIZON_LIMITED if und else Status.CONVERGED)
    return bracket_result(theta_deg, t_end, H_j, H_f, und, Status.TIME_BUDGET if late else status,
                          len(verdicts), min(lower.evaluations - lower.iterations, len(verdicts)))


def dynamic_hstop(theta: float, params: STZParameters, *, rtol: float, N: int,
                  start: float, t_end: float | None, **_settings) -> HstopResult:
    """The ``dynamic`` method: the band's gaps bisected to max(rtol, DYNAMIC_MIN_RTOL)."""
    horizon = DEFAULT_T_END if t_end is None else check_positive("t_end", float(t_end))
    found = dynamic_threshold(theta, params, t_end=horizon, N=N, H_guess=start,
                              rel_tol=max(rtol, DYNAMIC_MIN_RTOL), max_seconds=DYNAMIC_SECONDS)
    estimate, said, status = found.rel_error_estimate, found.message, found.status
    if status in (Status.CONVERGED, Status.HORIZON_LIMITED) and estimate <= rtol:
        return replace(found, status=Status.CONVERGED)     # a band, if any, narrower than rtol
    missed = f"the estimate {estimate:.3g} > rtol {rtol:g}"
    why = {Status.CONVERGED: f"{missed}: the bisection stops at gaps of {DYNAMIC_MIN_RTOL:g};",
           Status.HORIZON_LIMITED: f"the horizon cannot tell them, so {missed}; raise t_end or",
           Status.TIME_BUDGET: f"stopped at the per-angle budget of {DYNAMIC_SECONDS:g} s "
                               f"after {found.evaluations} runs;"}
    if status not in why:
        return replace(found, hstop=math.nan, rel_error_estimate=math.nan, message=f"{said} "
                       "(stopped at the evaluation cap or the heights a mesh resolves)")
    return replace(found, hstop=found.hstop if estimate < math.inf else math.nan,
                   status=Status.TOLERANCE_NOT_MET if status == Status.CONVERGED else status,
                   message=f"{said}: {why[status]} use the linear method (the same threshold, "
                           "to rtol)")


#: Each method's solve(theta, params, *, excess=A − 1, rtol, N, start, t_end, refine).
SOLVERS = {"exact": exact_hstop, "exact-bisection": partial(exact_hstop, bisect=True),
           "linear": linear_hstop, "nonlinear": nonlinear_hstop, "dynamic": dynamic_hstop}
GRID_SNAP = 1e-9    #: relative tolerance of "STOP is on the grid" (0.1 is inexact in binary)


def check_intervals(N) -> int:
    """The mesh size N: an integer with N/2 ≥ MIN_INTERVALS and 2N ≤ MAX_INTERVALS."""
    if not 2 * MIN_INTERVALS <= check_number("N", N) <= MAX_INTERVALS // 2 or int(N) != N:
        raise InputError(f"N must be an integer in [{2 * MIN_INTERVALS}, {MAX_INTERVALS // 2}] "
                         f"(the methods also solve on N/2 and 2N intervals), got {N!r}")
    return int(N)


def default_intervals(name: str) -> int:
    """Default mesh size N of a method (0 for the closed forms, which have no mesh)."""
    return method(name).defaults.get("N", 0)


def theta_grid(start: float, stop: float, step: float) -> np.ndarray:
    """START, START + STEP, … ≤ STOP (degrees, shape (n,); STOP included when on the grid)."""
    if not (all(math.isfinite(v) for v in (start, stop, step)) and step > 0 and stop >= start):
        raise InputError(f"theta range {start:g}:{stop:g}:{step:g} must be finite, with STEP > 0 "
                         "and STOP ≥ START")
    # Counted before building, so that a huge range is refused without allocating it.
    ratio = (stop - start) / step * (1 + GRID_SNAP) + GRID_SNAP
    if ratio >= MAX_ANGLES:
        raise InputError(f"theta range {start:g}:{stop:g}:{step:g} has about {ratio:.3g} "
                         f"angles, more than the limit of {MAX_ANGLES}; use a larger step")
    grid = start + step * np.arange(math.floor(ratio) + 1)
    if abs(grid[-1] - stop) <= GRID_SNAP * max(step, abs(stop)):
        grid[-1] = stop     # exactly STOP (not 31.999999999) when it is on the grid
    return check_angle(grid)


def hstop_at(theta_deg: float, params: STZParameters, method: str = DEFAULT_METHOD,
             rtol: float | None = None, N: int | None = None, guess: float | None = None,
             t_end: float | None = None) -> HstopResult:
    """H_stop at one angle, its ``rel_error_estimate`` held to ``rtol``.

    Parameters
    ----------
    theta_deg : float — inclination (degrees, in (0°, 90°))
    method : str — a name of :data:`~stzgran.solvers.threshold_methods.METHOD_NAMES`
    rtol : float, optional — on the estimated relative error (default: the method's own)
    N : int, optional — mesh intervals, kept as given; by default :func:`default_intervals`,
        which linear and nonlinear double to meet rtol (≤ MAX_REFINE×)
    guess : float, optional — first height of the bracket search (default ℓ)
    t_end : float, optional — the dynamic horizon (model time units, default 1e6)
    """
    theta = float(check_angle(theta_deg))
    if method not in SOLVERS:
        raise InputError(f"unknown method {method!r}; use one of {', '.join(METHOD_NAMES)}")
    rtol = check_rtol(default_rtol(method) if rtol is None else rtol)
    refine = N is None
    if method in MESHED_METHOD_NAMES:
        N = check_intervals(default_intervals(method) if N is None else N)
    excess = float(linear_gain(math.tan(math.radians(theta)), params)) - 1.0
    if excess <= 0.0:
        return HstopResult(theta, math.inf, Status.JAMS_AT_ANY_HEIGHT, method, math.inf,
                           math.inf, 0.0, 0, 0, "θ ≤ Φ: A κ1(H) < 1 at every H, no layer flows")
    start = params.ell if guess is None or not math.isfinite(guess) else guess
    return SOLVERS[method](theta, params, excess=excess, rtol=rtol, N=N,
                           start=check_positive("guess", start), t_end=t_end, refine=refine)


def hstop_sweep(thetas, params: STZParameters, method: str = DEFAULT_METHOD,
                rtol: float | None = None, N: int | None = None, callback: Callable | None = None,
                t_end: float | None = None) -> list[HstopResult]:
    """:func:`hstop_at` at each angle of ``thetas`` (degrees, shape (n,)), each search from the
    last finite H_stop; ``callback(result)`` after each."""
    thetas = np.atleast_1d(check_angle(thetas)).ravel()     # every angle before the first solve
    if thetas.size > MAX_ANGLES:
        raise InputError(f"{thetas.size} angles is more than the limit of {MAX_ANGLES}")
    flowing = thetas[linear_gain(np.tan(np.radians(thetas)), params) > 1.0]
    if method == "dynamic" and flowing.size:  # the angles ≤ Φ are answered without integrating
        from stzgran.solvers.dynamics import check_integrable

        check_integrable(flowing, params)
    results, guess = [], None
    for theta in thetas:
        res = hstop_at(float(theta), params, method, rtol, N, guess, t_end)
        guess = res.hstop if math.isfinite(res.hstop) else guess
        results.append(res)
        if callback is not None:
            callback(res)
    return results


def method_settings(name: str, *, rtol: float, N: int | None = None,
                    t_end: float | None = None, refine: bool = True) -> dict:
    """What method ``name`` does and with which settings, JSON-ready, for a sidecar."""
    if name == "exact":
        return {"rtol": rtol, "formula": "H_stop = (2 ell/q) arctan(1/q), q = sqrt(A - 1)"}
    if name == "dynamic":
        from stzgran.solvers import dynamics

        return {"rtol": rtol, "N": N, "mesh": "graded", "t_end": t_end, "initial_state": "uniform",
                "edge_rtol": max(rtol, DYNAMIC_MIN_RTOL),
                "verdict_thresholds": dynamics.VERDICT_THRESHOLDS}
    settings = {"rtol": rtol, "brentq_rtol": f"max({ROOT_SHARE:g} rtol, {ROOT_FLOOR:g})"}
    if name in ("linear", "nonlinear"):
        settings.update(N=N, N_cap=MAX_REFINE * N if refine else N,
                        mesh="uniform" if name == "linear" else NONLINEAR_MESH)
    if name == "nonlinear":
        settings.update(noise_probe={"points": PROBE_POINTS, "sigmas": NOISE_SIGMAS,
                                     "relative_half_width": PROBE_HALF_WIDTH},
                        newton_tol=NEWTON_TOL_TIGHT, bracket_factor=NONLINEAR_BRACKET_FACTOR)
    return settings
