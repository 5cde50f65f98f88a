"""The arrest verdict: does a finite-horizon integration show a flowing or a jammed layer?

The thresholds below are the criterion's margins; :func:`classify_arrest` states it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stzgran.regression import loglog_slope
from stzgran.status import Verdict
from stzgran.solvers.dynamics.integration import RESOLUTION_FACTOR, EvolveResult

#: The verdict reads the last half decade of the horizon, [t_end/√10, t_end].
WINDOW_DECADES = 0.5
#: ... which must start after this many relaxation times (transients of the initial
#: state decay like exp(−t / relaxation_time); only the algebraic dynamics is left).
MIN_WINDOW_START = 100.0
#: A jamming layer whose strain rate falls below the integrator's resolution before the
#: window can start at MIN_WINDOW_START (fast fabric, ε0 ≪ 1, far below H_stop) may still
#: be judged jammed from an earlier window starting after DEEP_WINDOW_START relaxation
#: times, if u(H) has also fallen below DEEP_DECAY times its largest value. Measured on
#: the flowing side (the grid of the verdict study, H/H_stop = 1.001–3, t ≥ one
#: relaxation time): q never below −1.28 and u(H) never below 2.2e-5 of its running
#: maximum.
DEEP_WINDOW_START = 1.0
DEEP_DECAY = 1e-8
#: Jammed: the surface velocity decays faster than t^Q_JAM throughout the window, and
#: its log-slope rises by less than RISE_MIN across it.
#: Near the marginal state the flowing side never decays faster than about t^-1 (the
#: law u ∝ 1/t of the nonlinear regime, from which a layer above H_stop then saturates;
#: measured worst case −1.10 after MIN_WINDOW_START relaxation times over θ = 19–40°,
#: ε0 = 0.01–100, two parameter sets and three initial states), while a jamming layer
#: steepens to t^-3 or faster.
Q_JAM = -1.5
#: Flowing, settled: at t_end, u(H) and the whole strain-rate profile change by less
#: than this per e-fold of time, and these rates have decreased across the window.
Q_FLOW = 1e-3
#: Flowing, levelling off: q ≥ Q_LEVEL at t_end, having risen by at least RISE_MIN and
#: monotonically across the window (the decay slows down, away from the marginal law
#: t^-1 by as much as Q_JAM on the other side). A jamming layer's q falls through −1
#: (it can still be −0.23 at MIN_WINDOW_START relaxation times, but falling); the
#: largest late rise measured on the jamming side was 0.1, below q = −1.
Q_LEVEL = -0.5
RISE_MIN = 0.1
#: Slack on "q rises monotonically" (sample-to-sample) for the levelling-off test.
TREND_SLACK = 1e-3
#: Slack on "the rates of change decrease" for the settled test: rates this small
#: (per e-fold of time) are at the integrator's noise level, where "decrease" is moot.
SETTLED_SLACK = 1e-4


@dataclass(frozen=True)
class ArrestVerdict:
    """Verdict of a finite-horizon integration: does the layer flow or jam?

    Attributes
    ----------
    verdict : Verdict
        FLOWING, JAMMED or UNDECIDED.
    reason : str
        One sentence: which criterion decided, or why none could.
    evidence : dict
        The numbers the verdict rests on (window, log-slopes, rates, thresholds).
    """

    verdict: Verdict
    reason: str
    evidence: dict


def classify_arrest(result: EvolveResult) -> ArrestVerdict:
    """Decide flowing / jammed / undecided from an integration, honestly.

    The decay to the jammed state is algebraic, so "the amplitude looks small" proves
    nothing: a layer just above H_stop first decays like a jamming one. The criterion
    reads the log-slope q = d ln u(H)/d ln t over the window [t_end/√10, t_end]:

    * near the marginal jammed state (Δ → Λ tanh μζ, T → 0) the strain rate obeys, per
      depth, χ' = −(E0 c/ε0)[(1 − A K)(φχ) + (γζ/c) χ K(φχ)] with A = γζ tanh μζ, T
      slaved to χ. The nonlinear term alone gives u ∝ 1/t (q = −1); a layer above H_stop
      (1 − A K has a negative direction) decays more slowly and saturates (q → 0), one
      below it crosses over to the linear law χ ∝ t⁻², u ∝ t⁻³ (q → −3).
    * **jammed** if q ≤ Q_JAM = −1.5 at every sample of the window and q rises by less
      than RISE_MIN across it (the decay is past the marginal law, and not recovering);
    * **flowing** if at t_end |q| ≤ Q_FLOW and the relative rate of change of the whole
      strain-rate profile is ≤ Q_FLOW, both having decreased across the window: the
      layer is settling on a steady flow with u(H) > 0 (the only steady states are the
      flowing one and jammed ones, which have u = 0);
    * **flowing** also if q ≥ Q_LEVEL = −0.5 at t_end after rising monotonically by at
      least RISE_MIN = 0.1 across the window: the decay is slower than the marginal law by
      as much as the jamming criterion asks on the other side, and slowing down;
    * **undecided** otherwise, e.g. q near −1 (still in the nonlinear regime, or crossing
      over), or if the window starts before MIN_WINDOW_START relaxation times.

    The margins (0.5 either side of the marginal exponent −1) are wider than any excursion
    measured across θ = 19–40°, ε0 = 0.01–100, two parameter sets and three initial
    states (benchmarks/evolve_verdict_study.py; no wrong verdict in 1890).

    A deep, fast arrest (ε0 ≪ 1 far below H_stop) can fall below the integrator's
    resolution before the window may start; it is judged jammed from an earlier window
    (after DEEP_WINDOW_START relaxation times) if q ≤ Q_JAM throughout it and u(H) has
    dropped below DEEP_DECAY = 1e-8 of its peak, which no flowing layer does (measured).

    If T = 0 at every depth the layer has stopped exactly (finite-time arrest, possible
    after backward shear): jammed. Samples where χ or √T at the peak of the strain rate
    is within RESOLUTION_FACTOR absolute tolerances of 0 are dropped (``resolved``),
    which moves the window back to the last resolved half decade.
    """
    dyn = result.dyn
    t = result.t_samples
    u = result.surface_velocity
    q = result.log_slope
    rate = result.state_rate
    t_end = float(t[-1])
    thresholds = dict(Q_JAM=Q_JAM, Q_FLOW=Q_FLOW, Q_LEVEL=Q_LEVEL, RISE_MIN=RISE_MIN,
                      window_decades=WINDOW_DECADES,
                      min_window_start_relaxation_times=MIN_WINDOW_START,
                      resolution_factor=RESOLUTION_FACTOR)
    evidence = dict(t_end=t_end, relaxation_time=dyn.relaxation_time,
                    surface_velocity_start=float(result.states[0].surface_velocity),
                    surface_velocity_end=float(u[-1]), max_T_end=float(result.max_T[-1]),
                    thresholds=thresholds)
    if result.max_T[-1] == 0.0:
        return ArrestVerdict(Verdict.JAMMED,
                             "T = 0 at every depth: the layer has stopped exactly", evidence)
    resolved = result.resolved & (u != 0)
    last = int(np.nonzero(resolved)[0][-1]) if resolved.any() else -1
    if last < 0:
        return ArrestVerdict(Verdict.UNDECIDED, "the strain rate is below the integrator's "
                             "resolution at every sample; lower atol_rel", evidence)
    t_b = float(t[last])
    t_a = t_b * 10.0 ** (-WINDOW_DECADES)
    win = (t >= t_a * (1 - 1e-12)) & (t <= t_b)
    tw, uw, qw, rw = t[win], u[win], q[win], rate[win]
    evidence.update(
        window=[t_a, t_b],
        window_in_relaxation_times=[t_a / dyn.relaxation_time, t_b / dyn.relaxation_time],
        log_slope_start=float(qw[0]), log_slope_end=float(qw[-1]),
        log_slope_min=float(qw.min()), log_slope_max=float(qw.max()),
        profile_rate_end=float(rw[-1]), profile_rate_max=float(rw.max()),
        surface_velocity_exponent=loglog_slope(tw, uw, magnitude=True),
        max_T_exponent=loglog_slope(tw, result.max_T[win], magnitude=True),
        velocity_resolved_to=t_b,
    )
    peak = float(np.max(np.abs(u[:last + 1])))
    depth = float(abs(uw[-1]) / peak) if peak > 0 else 0.0
    evidence.update(decay_from_peak=depth)
    steep = bool(np.all(qw <= Q_JAM) and qw[-1] <= qw[0] + RISE_MIN)
    same_sign = bool(np.all(np.sign(uw) == np.sign(uw[0])))
    if (t_a < MIN_WINDOW_START * dyn.relaxation_time and steep and same_sign
            and depth <= DEEP_DECAY
            and t_a >= DEEP_WINDOW_START * dyn.relaxation_time):
        until = ("until it dropped below the integrator's resolution at" if last < t.size - 1
                 else "by t_end =")
        return ArrestVerdict(
            Verdict.JAMMED,
            f"u(H) fell to {depth:.2g} of its peak, decaying like t^{qw[-1]:.3g} (faster "
            f"than t^{Q_JAM:g}), {until} {t_b / dyn.relaxation_time:.3g} relaxation "
            "times: a deep, fast arrest no flowing layer shows", evidence)
    if t_a < MIN_WINDOW_START * dyn.relaxation_time:
        resolution_limited = last < t.size - 1
        return ArrestVerdict(
            Verdict.UNDECIDED,
            (f"the strain rate fell below the integrator's resolution at "
             f"{t_b / dyn.relaxation_time:.3g} relaxation times, before a verdict window "
             f"could start at {MIN_WINDOW_START:g}; lower atol_rel") if resolution_limited
            else (f"horizon too short: the window starts at "
                  f"{t_a / dyn.relaxation_time:.3g} relaxation times, fewer than "
                  f"{MIN_WINDOW_START:g}; raise t_end above "
                  f"{MIN_WINDOW_START * 10 ** WINDOW_DECADES * dyn.relaxation_time:.3g}"),
            evidence)
    if not same_sign:
        return ArrestVerdict(Verdict.UNDECIDED,
                             "the surface velocity changes sign in the window", evidence)
    if steep:
        return ArrestVerdict(
            Verdict.JAMMED,
            f"u(H) decays like t^{qw[-1]:.2f} at the end, faster than t^{Q_JAM:g} over the "
            "whole window and not recovering: past the marginal law u ∝ 1/t, on the "
            "jamming branch (T ~ 1/t², u ~ t⁻³ asymptotically)", evidence)
    if (abs(qw[-1]) <= Q_FLOW and rw[-1] <= Q_FLOW
            and abs(qw[-1]) <= abs(qw[0]) + SETTLED_SLACK and rw[-1] <= rw[0] + SETTLED_SLACK):
        return ArrestVerdict(
            Verdict.FLOWING,
            f"u(H) = {uw[-1]:.4g} and the strain-rate profile change by less than "
            f"{Q_FLOW:g} per e-fold of time at t_end, and less and less: a steady flow",
            evidence)
    if (Q_LEVEL <= qw[-1] <= 0.0 and qw[-1] - qw[0] >= RISE_MIN
            and np.all(np.diff(qw) >= -TREND_SLACK)):
        return ArrestVerdict(
            Verdict.FLOWING,
            f"the decay of u(H) slows from t^{qw[0]:.2f} to t^{qw[-1]:.2f} across the window: "
            f"slower than the marginal law u ∝ 1/t by more than {Q_LEVEL + 1:g} and "
            "levelling off towards a steady flow", evidence)
    return ArrestVerdict(
        Verdict.UNDECIDED,
        f"u(H) decays like t^{qw[-1]:.3g} at the end (between t^{Q_JAM:g}, jamming, and "
        f"steady, |q| ≤ {Q_FLOW:g}); the horizon is too short to tell, raise t_end",
        evidence)
