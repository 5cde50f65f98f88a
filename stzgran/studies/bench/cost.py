"""The cost study: wall time of one inner solve against N, for the cost exponents."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from stzgran.thresholds.linear import LinearPredicate
from stzgran.model.stz import hstop_exact
from stzgran.parameters import STZParameters
from stzgran.status import Status
from stzgran.studies.bench.cases import MID_DEG
from stzgran.studies.bench.reference import gain
from stzgran.studies.bench.timing import timed

#: Mesh sizes of the cost study (one evaluation of each method's inner solve); the
#: work-precision ladders stop at N ~ 1000, where fixed per-call overheads still dominate.
COST_NS = {"full": (1000, 2000, 4000, 8000, 16000, 32000), "quick": (256, 1024)}
#: Mesh sizes for the dense kernel matrix (N² memory: 8 × 2001² bytes = 32 MB at most).
DENSE_COST_NS = {"full": (250, 500, 1000, 2000), "quick": (64, 256)}
#: Height of the cost study, in H_stop (a flowing layer at the mid angle).
COST_HEIGHT_RATIO = 2.0


def _kernel_apply(op, dense: bool) -> float:
    """Build the kernel once and apply it (one Picard sweep's kernel cost)."""
    f = np.ones(op.size)
    if dense:
        return float((op.dense_quadrature_matrix() @ f)[0])
    return float(op.apply(f)[0])


def _cost_tasks(params: STZParameters, quick: bool):
    """(method, variant, N, fn) of the cost study at θ = MID_DEG, H = 2 H_stop."""
    from stzgran.discretisation.kernel import KernelOperator
    from stzgran.discretisation.mesh import uniform_mesh
    from stzgran.solvers.steady import steady_amplitude

    mode = "quick" if quick else "full"
    theta = MID_DEG
    H = COST_HEIGHT_RATIO * float(hstop_exact(theta, params))
    excess = gain(theta, params) - 1.0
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
            evaluations=1, iterations=0, status=Status.CONVERGED, ok=True, message=""))
        if callback is not None:
            callback(rows[-1])
    return rows


def count_cost_tasks(quick: bool) -> int:
    """Rows :func:`cost_scaling` will produce (three per N, one per dense N)."""
    mode = "quick" if quick else "full"
    return 3 * len(COST_NS[mode]) + len(DENSE_COST_NS[mode])
