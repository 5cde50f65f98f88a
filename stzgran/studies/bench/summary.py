"""The bench's summary: measured orders of convergence, cost exponents, estimate coverage,
ratios against the baseline at equal accuracy, verdict counts and the method table."""

from __future__ import annotations

import math
import statistics

from stzgran.regression import loglog_slope
from stzgran.studies.bench.vocabulary import METHODS, VERDICT_METHODS, Outcome

#: Errors below this are at the rounding floor and left out of order fits.
ORDER_FLOOR = 1e-12
#: Order and cost fits use the finest this-many points of a ladder above the floor.
FIT_POINTS = 4
#: Cost exponents are fitted on N ≥ this (below it fixed overheads dominate).
COST_MIN_N = 64
#: A ladder whose error is below this multiple of its rtol is capped by the root finder,
#: not by the mesh: left out of order fits.
RTOL_CAP_FACTOR = 10
#: Characters of a failure's message kept in the summary.
FAILURE_MESSAGE_CHARS = 160
#: Ladders whose order and cost are reported: (method, variant) of the H_stop study, and
#: the profile study's variants.
ORDER_LADDERS = (("linear", "richardson"), ("linear", "raw"), ("nonlinear", "richardson"),
                 ("nonlinear", "raw"), ("fixed-point", "dense"))
PROFILE_LADDERS = ("uniform", "graded", "composite", "picard-dense")


def _ladder_rows(rows, method, variant, theta=None, H=None):
    sel = [r for r in rows if r["method"] == method and r["variant"] == variant and r["ok"]
           and (theta is None or r["theta_deg"] == theta) and (H is None or r["H"] == H)]
    return sorted(sel, key=lambda r: r["N"])


def convergence_order(rows) -> dict:
    """Order p of error ∝ N^(−p), from the finest FIT_POINTS points above ORDER_FLOOR
    (and above RTOL_CAP_FACTOR × the ladder's rtol, which would otherwise cap the error).
    ``rows`` are sorted by N."""
    usable = [r for r in rows if math.isfinite(r["rel_error"]) and r["rel_error"] > ORDER_FLOOR
              and not (r["rtol"] > 0 and r["rel_error"] < RTOL_CAP_FACTOR * r["rtol"])]
    usable = usable[-FIT_POINTS:]
    slope = loglog_slope([r["N"] for r in usable], [r["rel_error"] for r in usable])
    return dict(order=-slope if math.isfinite(slope) else math.nan,
                N=[r["N"] for r in usable], errors=[r["rel_error"] for r in usable])


def cost_exponent(rows) -> dict:
    """Exponent k of time ∝ N^k over N ≥ COST_MIN_N (finest FIT_POINTS points)."""
    usable = [r for r in rows if r["N"] >= COST_MIN_N][-FIT_POINTS:]
    slope = loglog_slope([r["N"] for r in usable], [r["time_s"] for r in usable])
    return dict(exponent=slope, N=[r["N"] for r in usable],
                times_s=[r["time_s"] for r in usable])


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
        c = {o.value: sum(r["outcome"] == o for r in mine) for o in Outcome}
        c["total"] = len(mine)
        c["median_time_s"] = float(statistics.median(r["time_s"] for r in mine))
        c["max_time_s"] = float(max(r["time_s"] for r in mine))
        if m == "fixed-point":
            c["naive_wrong"] = sum(r["naive_outcome"] == Outcome.WRONG for r in mine)
        bad = [r for r in mine if r["outcome"] != Outcome.CORRECT]
        c["failures"] = [dict(set=r["set"], theta_deg=round(r["theta_deg"], 4),
                              H_over_hstop=r["H_over_hstop"], outcome=r["outcome"],
                              status=r["status"],
                              message=r["message"][:FAILURE_MESSAGE_CHARS]) for r in bad]
        counts[m] = c
    return counts


def _orders_and_costs(hrows, prows):
    """Orders and cost exponents of every ladder, by angle (H_stop) or height (profile)."""
    orders, costs = {}, {}
    for method, variant in ORDER_LADDERS:
        key = f"{method} ({variant})"
        for theta in sorted({r["theta_deg"] for r in hrows}):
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
    return orders, costs


def _estimate_coverage(hrows) -> dict:
    """Per method: rows with an error estimate, and how many errors exceeded it."""
    coverage = {}
    for m in METHODS:
        est = [r for r in hrows if r["method"] == m and r["ok"]
               and math.isfinite(r["rel_error_estimate"]) and math.isfinite(r["rel_error"])]
        if est:
            under = [r for r in est if r["rel_error"] > r["rel_error_estimate"]]
            coverage[m] = dict(rows=len(est), error_above_estimate=len(under),
                               worst_ratio=max(r["rel_error"] / r["rel_error_estimate"]
                                               for r in est if r["rel_error_estimate"] > 0))
    return coverage


def _method_table(hrows) -> dict:
    """Per method: best and worst error, least and most time, failed cases."""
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
    return table


def summarise(wp_rows, srows) -> dict:
    """Orders, cost exponents, equal-accuracy ratios, stability counts, method table."""
    hrows = [r for r in wp_rows if r["study"] == "hstop"]
    prows = [r for r in wp_rows if r["study"] == "profile"]
    orders, costs = _orders_and_costs(hrows, prows)
    crows = [r for r in wp_rows if r["study"] == "cost"]
    for label in dict.fromkeys(r["label"] for r in crows):
        lad = sorted([r for r in crows if r["label"] == label], key=lambda r: r["N"])
        slope = loglog_slope([r["N"] for r in lad], [r["time_s"] for r in lad])
        costs[label] = dict(exponent=slope, N=[r["N"] for r in lad],
                            times_s=[r["time_s"] for r in lad])
    return dict(orders=orders, cost_exponents=costs, estimate_coverage=_estimate_coverage(hrows),
                equal_accuracy=equal_accuracy_ratios(wp_rows),
                stability=stability_counts(srows), methods=_method_table(hrows))
