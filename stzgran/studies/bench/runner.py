"""``run_bench``: the four measurements of one run, their summary and their settings."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

from stzgran.errors import InputError
from stzgran.thresholds.fixed_point import (
    BASELINE_FLOW_FRACTION, BASELINE_MAX_ITER, BASELINE_N, BASELINE_RTOL, BASELINE_STEP_TOL,
)
from stzgran.thresholds.linear import DEFAULT_INTERVALS
from stzgran.thresholds.nonlinear import DEFAULT_NONLINEAR_N
from stzgran.parameters import STZParameters
from stzgran.budget import VERDICT_BUDGET_S
from stzgran.studies.bench.cases import (
    MID_DEG, PROFILE_HEIGHTS, PROFILE_THETA, hstop_cases, profile_ladders,
    profile_tolerance_ladders, work_precision_angles,
)
from stzgran.studies.bench.cost import (
    COST_HEIGHT_RATIO, COST_NS, DENSE_COST_NS, cost_scaling, count_cost_tasks,
)
from stzgran.studies.bench.machine import load_average, machine_description
from stzgran.studies.bench.profile import count_profile_tasks, profile_work_precision
from stzgran.studies.bench.stability import (
    EXTREME_RATIOS, QUICK_EXTREME_RATIOS, QUICK_STABILITY_RATIOS, STABILITY_RATIOS,
    count_stability_tasks, extreme_sets, stability_map,
)
from stzgran.studies.bench.summary import summarise
from stzgran.studies.bench.timing import MAX_REPEATS, MIN_TIMING_S
from stzgran.studies.bench.vocabulary import METHODS
from stzgran.studies.bench.work_precision import count_hstop_tasks, hstop_work_precision


@dataclass(frozen=True)
class BenchResult:
    """Everything ``stzgran bench`` writes.

    Attributes
    ----------
    work_precision : list of dict
        Rows of ``work_precision.csv`` (studies hstop, profile, cost).
    profile_references : dict
        {H: the profile reference at that height}.
    stability : list of dict
        Rows of ``stability.csv``.
    summary : dict
        :func:`~stzgran.studies.bench.summary.summarise` of the rows.
    machine : dict
        :func:`~stzgran.studies.bench.machine.machine_description`, with the load average
        at the end.
    settings : dict
        :func:`settings_description`.
    methods : tuple of str
        The methods run.
    seconds : float
        Wall time of the run (s).
    """

    work_precision: list
    profile_references: dict
    stability: list
    summary: dict
    machine: dict
    settings: dict
    methods: tuple = METHODS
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
                       extreme_sets=list(extreme_sets(quick)),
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
    """Run the studies (H_stop and profile work-precision, cost, stability map) and
    summarise them. ``callback`` is called with every row as it is made."""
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
    end_load = load_average()
    if end_load is not None:
        machine = {**machine, "load_average_end": end_load}
    return BenchResult(rows, refs, srows, summary, machine,
                       settings_description(params, quick, methods), tuple(methods),
                       time.perf_counter() - t0)


def count_tasks(params: STZParameters, quick: bool, methods=METHODS) -> int:
    """Progress-bar length of :func:`run_bench` (the rows it makes)."""
    return (count_hstop_tasks(quick, methods) + count_profile_tasks(quick)
            + count_cost_tasks(quick) + count_stability_tasks(params, quick, methods))
