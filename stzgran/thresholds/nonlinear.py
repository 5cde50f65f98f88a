"""The ``nonlinear`` flow predicate: the steady nonlinear problem at height H, decided by b.

A thin adapter over :func:`stzgran.solvers.steady.steady_amplitude` (the profile
solver). That solver writes the steady strain rate as ε̇ = a φ with φ of unit mean and
solves for the shape φ and the amplitude variable b = a^{2/3} together; the equations are
regular in b, the flowing branch has b > 0, and b(H) passes through zero with a simple
root at the discrete H_stop (its module docstring). So the predicate here is the signed
number b(H), never "the amplitude looks small".

What this module adds for the root finder:

* a tighter Newton tolerance (1e-12, the solver's default 1e-10 as a fallback), so that
  b is smooth enough near its root for the interpolating root finder;
* continuation: each mesh keeps its last converged solution and passes it to the next
  call as Newton's starting point (successive heights of a root search are close, so
  Newton then needs 0–2 iterations);
* Richardson extrapolation in N: the discrete threshold converges like N⁻² (measured
  orders 1.99–2.00 on the composite mesh), so the predicate is
  b_R(H) = (4 b_2N(H) − b_N(H))/3, whose root is the extrapolated threshold;
* an error estimate: the Richardson table at the root plus the predicate's rounding
  noise, measured by probing b_R around the root (:meth:`NonlinearPredicate.probe`,
  :meth:`NonlinearPredicate.error_parts`). The noise grew like N² and ℓ/H while the
  steady solver summed its kernel residual in a form that cancelled (7e-8 of H at 89.8°,
  paper parameters, N = 500); with the residual summed as differences it is 6.9e-13 of
  H at 89.7° and 9.2e-13 at 24°, so the Richardson table dominates at every angle (at
  N = 500 it exceeds the default rtol 1e-8 from ~35° up, 1.2e-8 at 88°, while the
  actual error stays ≤ 1.5e-9; N = 1000 gives ≤ 1.5e-9);
* failures: a Newton failure makes the predicate NaN, so the root finder stops with
  status ``predicate-failed`` and the solver's message; no number is made up.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from stzgran.errors import InputError
from stzgran.discretisation.mesh import MIN_INTERVALS
from stzgran.solvers.steady import MAX_NEWTON_ITER, NEWTON_TOL, steady_amplitude
from stzgran.parameters import STZParameters
from stzgran.model.stz import linear_gain
from stzgran.thresholds.exact import rounding_part
from stzgran.thresholds.linear import DEFAULT_INTERVALS, linear_hstop
from stzgran.thresholds.result import RICHARDSON_PART, ErrorPart, HstopResult, from_root
from stzgran.solvers import roots
from stzgran.status import Status
from stzgran.thresholds.registry import method

#: Default intervals of the coarse mesh (the registry's, with its reason).
DEFAULT_NONLINEAR_N = method("nonlinear").defaults["N"]
#: Mesh of the profile solver: refined at the base (kernel layer) and graded as
#: √(H − y) at the free surface, which keeps the O(N⁻²) convergence of the threshold.
NONLINEAR_MESH = "composite"
#: Probes of the predicate around its root (see :meth:`NonlinearPredicate.probe`): this
#: many heights over H (1 ± PROBE_HALF_WIDTH). Twelve points leave 10 degrees of freedom
#: for the noise's standard deviation (its 1 % quantile is then 0.51 σ).
PROBE_POINTS = 12
PROBE_HALF_WIDTH = 2e-6
#: The noise term of the error estimate is this many standard deviations of the probed
#: noise: the root finder stops where one noisy value changes sign, whose distance to
#: the smooth root is |noise| / slope; 6 σ̂ ≥ 3 σ even when σ̂ is at its 1 % low quantile.
#: Measured over 200 heights at 89.8°: max |noise| = 2.8 σ.
NOISE_SIGMAS = 6.0
#: Name of the noise part of the error estimate (:meth:`NonlinearPredicate.error_parts`),
#: as a tolerance-not-met message states it.
NOISE_PART = f"rounding noise of b ({NOISE_SIGMAS:g} sigma)"
#: Newton tolerance asked of the profile solver first (its default is NEWTON_TOL = 1e-10).
#: Near the root b is small, and the residual-level noise of b decides how far
#: interpolation can go: at 1e-10 the root finder needed up to 21 evaluations per angle
#: (ITP falling back to bisection), at 1e-12 6–8, for ~6 more Newton iterations in all.
#: If a solve at 1e-12 fails (it did at θ = 85° with an earlier version of the solver),
#: the solver's default tolerance is tried before giving up.
NEWTON_TOL_TIGHT = 1e-12
#: Bracket expansion factor for the nonlinear method. Its bracket search starts from the
#: linear method's threshold, which differs from the nonlinear discrete one by O(N⁻²);
#: a 1 % step keeps every trial height where the b < 0 continuation of the steady solver
#: is valid (it is not, far below H_stop: measured Newton failures without a nearby start
#: at 0.05 H_stop for 24°–89° and at 0.25 H_stop for 89°; fine from 0.5 H_stop up).
NONLINEAR_BRACKET_FACTOR = 1.01
#: Relative tolerance of the linear solve that gives the nonlinear bracket search its
#: starting guess (a guess only needs to be within the 1 % expansion step).
NONLINEAR_GUESS_RTOL = 1e-6


class _MeshSolver:
    """steady_amplitude on one mesh size with continuation from the last solution."""

    def __init__(self, theta, params, N, max_iter):
        self.theta, self.params, self.N, self.max_iter = theta, params, N, max_iter
        self.previous = None
        self.newton_iterations = 0
        self.last_failure = ""
        self.last_failure_status = None

    def _solve(self, H, tol, initial):
        # A failing Newton run may overflow on its way; its status says so, and the
        # floating-point warnings would only clutter the terminal.
        with np.errstate(all="ignore"):
            res = steady_amplitude(self.theta, H, self.params, self.N,
                                   mesh_kind=NONLINEAR_MESH, tol=tol, initial=initial,
                                   max_iter=self.max_iter)
        self.newton_iterations += res.iterations
        return res

    def b(self, H: float) -> float:
        attempts = [(NEWTON_TOL_TIGHT, self.previous), (NEWTON_TOL, self.previous)]
        if self.previous is not None:
            # The continuation start can be poor after a large jump in H: retry afresh
            # (the solver then tries its threshold-mode and local starts).
            attempts.append((NEWTON_TOL, None))
        for tol, initial in attempts:
            res = self._solve(H, tol, initial)
            if res.ok:
                break
        if not res.ok:
            self.last_failure = (f"steady solver (N = {self.N}) failed at H = {H:.6g}: "
                                 f"{res.status}; {res.message}")
            self.last_failure_status = res.status
            return math.nan
        self.previous = res
        return res.b


class NonlinearPredicate:
    """Signed flow predicate b(H) of the steady nonlinear problem at angle θ.

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees), above the Coulomb angle.
    params : STZParameters
    N : int
        Intervals of the coarse mesh (the fine one has 2N).
    richardson : bool
        Return (4 b_2N − b_N)/3 (default) or b_N alone.
    max_iter : int
        Newton iteration cap of each steady solve (a solve that reaches it fails, and the
        predicate returns NaN).

    Attributes
    ----------
    last_failure : str
        Message of the last steady-solver failure ("" if none).
    last_failure_status : Status or None
        Its status (None if none).
    newton_iterations : int
        Newton iterations spent, all meshes.
    """

    def __init__(self, theta_deg: float, params: STZParameters, N: int = DEFAULT_NONLINEAR_N,
                 richardson: bool = True, max_iter: int = MAX_NEWTON_ITER):
        gain = float(linear_gain(math.tan(math.radians(float(theta_deg))), params))
        if gain <= 1.0:
            # Below Φ there is no flowing branch for b to follow: the steady solver's
            # threshold start has b < 0 far from any root and Newton fails (measured by
            # stzgran bench at Φ − 0.5°, H = ℓ and 10ℓ); the method's answer there is
            # "jams at every height" (hstop_at), not a number from a failed solve.
            raise InputError(f"θ = {float(theta_deg):g}° is at or below the Coulomb angle "
                             "(γ tanθ tanh(μ tanθ) ≤ 1): no layer flows at any height, and "
                             "the nonlinear predicate b(H) is defined above Φ only")
        self.theta = float(theta_deg)
        self.params = params
        self.N = int(N)
        self.richardson = bool(richardson)
        self._coarse = _MeshSolver(self.theta, params, self.N, max_iter)
        self._fine = (_MeshSolver(self.theta, params, 2 * self.N, max_iter) if richardson
                      else None)

    @property
    def last_failure(self) -> str:
        solvers = [self._coarse] + ([self._fine] if self._fine else [])
        return next((s.last_failure for s in solvers if s.last_failure), "")

    @property
    def last_failure_status(self):
        solvers = [self._coarse] + ([self._fine] if self._fine else [])
        return next((s.last_failure_status for s in solvers if s.last_failure), None)

    @property
    def newton_iterations(self) -> int:
        solvers = [self._coarse] + ([self._fine] if self._fine else [])
        return sum(s.newton_iterations for s in solvers)

    def __call__(self, H: float) -> float:
        b_n = self._coarse.b(H)
        if not self.richardson or math.isnan(b_n):
            return b_n
        b_2n = self._fine.b(H)
        return (4.0 * b_2n - b_n) / 3.0

    def probe(self, H: float) -> tuple[float, float]:
        """Slope and rounding noise of the predicate near a root H.

        b_R is evaluated at :data:`PROBE_POINTS` heights spread evenly over
        H (1 ± :data:`PROBE_HALF_WIDTH`) and a straight line is fitted by least squares.
        Over that range the curvature of the smooth b_R moves a point by ≲ 1e-11 H, so
        the residuals are the predicate's rounding noise (measured, paper parameters,
        N = 500: 9.2e-13 H at 24°, 6.9e-13 H at 89.7°; 7e-8 H at 89.8° before the steady
        solver summed its kernel residual as differences).

        Returns
        -------
        slope : float
            d b_R / dH of the fitted line (units of b per length).
        noise : float
            Standard deviation of the residuals (n − 2 degrees of freedom) converted to
            a relative error in H: σ_b / (|slope| H). NaN if a solve fails.
        """
        x = np.linspace(-PROBE_HALF_WIDTH, PROBE_HALF_WIDTH, PROBE_POINTS)
        values = np.array([self(H * (1.0 + xi)) for xi in x])
        if not np.all(np.isfinite(values)):
            return math.nan, math.nan
        coeffs = np.polyfit(x, values, 1)
        resid = values - np.polyval(coeffs, x)
        sigma = math.sqrt(float(resid @ resid) / (PROBE_POINTS - 2))
        slope = coeffs[0] / H
        return float(slope), sigma / abs(coeffs[0]) if coeffs[0] != 0 else math.inf

    def error_parts(self, H: float, slope: float, noise: float) -> tuple:
        """The relative error estimate of the extrapolated root H beyond the root
        bracket, in its two parts.

        (i) The h⁴ remainder, from the Richardson table at the root: the
        extrapolations from (N/2, N) and (N, 2N) differ by δb, and δb/(|b_R'| H) bounds
        the finer one's remainder (the coarser pair's is ~16 times larger); it falls as
        N grows. (ii) The rounding noise of b_R, ``noise`` (from :meth:`probe`) times
        :data:`NOISE_SIGMAS`: the root finder stops where the *computed* b_R changes
        sign, which is off the smooth root by the noise at that point over the slope;
        it is rounding, which a finer mesh does not lower (it grew like N² before the
        steady solver summed its kernel residual as differences). Part (ii) is what
        made the old constant floor of 1e-8 miss at steep slopes (measured noise 7e-8
        at 89.8°, paper parameters).

        Parameters
        ----------
        H : float
            The root of the extrapolated predicate.
        slope : float
            d b_R / dH there (from :meth:`probe`).
        noise : float
            Relative noise of the root, from :meth:`probe`.

        Returns
        -------
        (ErrorPart, ErrorPart)
            The Richardson table's part and the noise part (values NaN if a solve
            fails, or without Richardson extrapolation).
        """
        if not self.richardson:
            return (ErrorPart(RICHARDSON_PART, math.nan, falls_with_N=True),
                    ErrorPart(NOISE_PART, math.nan))
        coarse_n = max(MIN_INTERVALS, self.N // 2)
        r2 = (self.N / coarse_n) ** 2
        b_c = _MeshSolver(self.theta, self.params, coarse_n, self._coarse.max_iter).b(H)
        b_n = self._coarse.b(H)
        b_2n = self._fine.b(H)
        r_coarse = (r2 * b_n - b_c) / (r2 - 1.0)
        r_fine = (4.0 * b_2n - b_n) / 3.0
        return (ErrorPart(RICHARDSON_PART, abs(r_coarse - r_fine) / (abs(slope) * H),
                          falls_with_N=True),
                ErrorPart(NOISE_PART, NOISE_SIGMAS * noise))


def nonlinear_hstop(theta: float, params: STZParameters, *, excess: float, rtol: float,
                    N: int, start: float, root_method: str, **_settings) -> HstopResult:
    """The ``nonlinear`` method at one angle above Φ: the root of b(H), its bracket
    searched from the linear threshold in steps of :data:`NONLINEAR_BRACKET_FACTOR`.

    Parameters
    ----------
    theta : float
        Inclination (degrees).
    params : STZParameters
    excess : float
        A − 1 > 0 at this angle (for the linear seed).
    rtol : float
        Tolerance on the estimated relative error: the root finder shrinks its bracket
        to it, and a result whose whole estimate (bracket, Richardson table, noise,
        rounding) exceeds it has status ``tolerance-not-met``.
    N : int
        Intervals of the coarse composite mesh (the predicate also solves on 2N).
    start : float
        Starting height of the linear seed's bracket search (unit of ℓ).
    root_method : {"itp", "bisect"}

    Returns
    -------
    HstopResult
        Its bracket is the root finder's widened by the Richardson, noise and rounding
        estimates; a failed solve leaves ``hstop = nan`` and the solver's message.
    """
    seed = linear_hstop(theta, params, excess=excess, rtol=max(rtol, NONLINEAR_GUESS_RTOL),
                        N=DEFAULT_INTERVALS, start=start, root_method=root_method)
    if not seed.ok:
        return HstopResult(theta, math.nan, seed.status, "nonlinear", seed.bracket_lo,
                           seed.bracket_hi, math.nan, seed.evaluations, seed.iterations,
                           f"linear guess failed: {seed.message}")
    predicate = NonlinearPredicate(theta, params, N)
    root = roots.find_threshold(predicate, seed.hstop, rtol, method=root_method,
                                factor=NONLINEAR_BRACKET_FACTOR)
    if not root.ok:
        failure = predicate.last_failure
        res = from_root(theta, "nonlinear", root, rtol=rtol)
        return replace(res, message=res.message + (f"; {failure}" if failure else ""))
    # The slope and noise come from probes around the root, not from the secant over the
    # final bracket: that bracket can be narrower than the predicate's rounding noise
    # (steep slopes), and a secant through two noisy values is then meaningless.
    slope, noise = predicate.probe(root.root)
    parts = ((*predicate.error_parts(root.root, slope, noise), rounding_part(theta, params))
             if math.isfinite(slope) and math.isfinite(noise) else ())
    if not (parts and all(math.isfinite(p.value) for p in parts)):
        return HstopResult(theta, math.nan, Status.PREDICATE_FAILED, "nonlinear", root.lo,
                           root.hi, math.nan, root.evaluations, root.iterations,
                           f"error estimate failed: {predicate.last_failure}")
    res = from_root(theta, "nonlinear", root, rtol=rtol, parts=parts, widen=True)
    return replace(res, evaluations=res.evaluations + PROBE_POINTS,
                   message=res.message
                   + f"; bracket searched from the linear threshold {seed.hstop:.8g}"
                   + f"; {predicate.newton_iterations} Newton iterations")
