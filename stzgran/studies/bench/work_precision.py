"""The H_stop work-precision study: every case at every angle, its error and its time."""

from __future__ import annotations

import math
from typing import Callable

from stzgran.parameters import STZParameters
from stzgran.studies.bench.adapters import HstopOutcome, evaluate_hstop
from stzgran.studies.bench.cases import hstop_cases, work_precision_angles
from stzgran.studies.bench.reference import hstop_reference
from stzgran.studies.bench.timing import timed
from stzgran.studies.bench.vocabulary import METHODS

#: Methods whose quick-mode cases run at the mid angle only (seconds per evaluation).
QUICK_MID_ONLY = ("fixed-point", "dynamic")


def _case_angles(case, angles, quick: bool):
    return angles[1:2] if quick and case.method in QUICK_MID_ONLY else angles


def hstop_work_precision(params: STZParameters, quick: bool,
                         callback: Callable[[dict], None] | None = None,
                         methods=METHODS) -> list[dict]:
    """Rows of the H_stop work-precision study: every case of
    :func:`~stzgran.studies.bench.cases.hstop_cases` at every angle of
    :func:`~stzgran.studies.bench.cases.work_precision_angles` (in quick mode the
    fixed-point and dynamic cases only at the mid angle).

    Each row: study, method, variant, label, theta_deg, N, rtol, options, value (H_stop),
    reference, rel_error = |value/reference − 1|, rel_error_estimate, time_s and cpu_s
    (fastest of ``repeats`` calls), evaluations, iterations, status, ok, message.
    """
    mode = "quick" if quick else "full"
    angles = work_precision_angles(params)
    refs = {t: hstop_reference(t, params) for t in angles}
    rows = []
    for case in hstop_cases(quick):
        if case.method not in methods:
            continue
        for theta in _case_angles(case, angles, quick):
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
                iterations=out.iterations, status=out.status, ok=out.ok,
                message=out.message))
            if callback is not None:
                callback(rows[-1])
    return rows


def count_hstop_tasks(quick: bool, methods=METHODS) -> int:
    """Rows :func:`hstop_work_precision` will produce (three angles per case)."""
    return sum(1 if quick and case.method in QUICK_MID_ONLY else 3
               for case in hstop_cases(quick) if case.method in methods)
