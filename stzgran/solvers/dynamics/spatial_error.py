"""Spatial discretisation error of the final state of a time integration (``stzgran evolve``).

The integrator controls its time error (``rtol``) but not the error of the mesh: a
final state computed on N intervals differs from the N → ∞ one by an amount that
depends on N, the mesh and the state (O(N⁻²) for a settled flow on the graded mesh,
measured; only O(N⁻¹) for a layer still jamming at t_end, measured orders 0.93–0.95).

The estimate re-runs the same integration (same initial state, horizon and settings) on
meshes of N/2 and N/4 intervals of the same kind and compares three numbers of the final
state, u(H), T(0) and Δ(0). With f_0, f_1, f_2 the values on N, N/2, N/4 intervals,
d_1 = |f_0 − f_1| and d_2 = |f_1 − f_2|, the observed ratio r = d_2/d_1 (2^p for order
p) gives the geometric-series estimate of f_0's error, d_1/(r − 1), multiplied by
:data:`SAFETY`. The ratio used is capped at 2^:data:`MAX_ORDER` (a higher observed order
is a coincidence of the error terms, and would shrink the estimate). When r is below
:data:`MIN_RATIO` the sequence is not yet converging at the rate of any order
worth extrapolating: the estimate is then SAFETY · max(d_1, d_2)/(MIN_RATIO − 1) and the
result says ``asymptotic: false``.

Cost: two more integrations on meshes of N/2 and N/4 intervals. The integrator's step
count depends little on N and its cost per step is O(N) plus a fixed overhead, so the
extra is 0.5–1.5× the fine run's time (measured, benchmarks/evolve_error.py).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Callable

from stzgran.errors import SolverError
from stzgran.discretisation.mesh import MIN_INTERVALS
from stzgran.status import Status, shown_against

#: Quantities of the final state whose error is estimated.
FINAL_QUANTITIES = ("u_surface", "T_base", "Delta_base")
#: The coarser meshes have N // 2 and N // 4 intervals.
COARSENINGS = (2, 4)
#: Smallest N with an estimate: N/4 must still be a valid mesh.
MIN_N = COARSENINGS[-1] * MIN_INTERVALS
#: Multiplier of the extrapolated error d_1/(r − 1), for ratios that have not settled:
#: on a layer still jamming at t_end (θ = 24°, H = 1.5, steady start) the observed
#: ratio falls from 3.3 (N = 64) to 1.9 (N = 256) on its way to order ~1, so the plain
#: extrapolation at N = 64 is only 1.19× the actual error (measured against N = 1024).
#: With 2.5 it is 1.5× there, and 2.5× the actual error of a settled flow (r = 4).
SAFETY = 2.5
#: Design order of the spatial discretisation (P1 kernel, graded mesh): observed ratios
#: above 2^MAX_ORDER are capped to it.
MAX_ORDER = 2.0
#: Observed ratios below this (order < 0.58) count as not yet asymptotic.
MIN_RATIO = 1.5
#: Default tolerance on each relative estimate (1 %): above it ``stzgran evolve`` warns
#: and marks the result ``tolerance-not-met``.
DEFAULT_SPACE_RTOL = 1e-2


def final_quantities(state) -> dict:
    """u(H), T(0), Δ(0) of a :class:`stzgran.solvers.dynamics.LayerState`."""
    return {"u_surface": float(state.u[-1]), "T_base": float(state.T[0]),
            "Delta_base": float(state.Delta[0])}


@dataclass(frozen=True)
class SpatialErrorEstimate:
    """Estimated relative spatial error of the final state.

    Attributes
    ----------
    rel_error_estimate : dict
        Per quantity of :data:`FINAL_QUANTITIES`: the estimated relative error of the
        value on N intervals (NaN if not estimated).
    values : dict
        Per mesh size (as a string, for JSON): the quantities on that mesh.
    observed_ratio : dict
        Per quantity: d_2/d_1 (NaN when d_1 = 0).
    asymptotic : dict
        Per quantity: whether the observed ratio reached :data:`MIN_RATIO`.
    rtol : float
        The tolerance the estimates are compared with.
    status : Status
        CONVERGED (every estimate within ``rtol``), TOLERANCE_NOT_MET or NOT_ESTIMATED.
    seconds : float
        Wall time of the coarse integrations.
    message : str
        One line on what was done.
    """

    rel_error_estimate: dict
    values: dict
    observed_ratio: dict
    asymptotic: dict
    rtol: float
    status: Status
    seconds: float
    message: str

    @property
    def ok(self) -> bool:
        """Whether every estimate is within ``rtol`` (see :attr:`Status.ok`)."""
        return self.status.ok

    def to_dict(self) -> dict:
        out = asdict(self)
        out["method"] = (f"re-run on N/{COARSENINGS[0]} and N/{COARSENINGS[1]} intervals; "
                         f"{SAFETY:g} d1/(r - 1), r = d2/d1 capped at "
                         f"2^{MAX_ORDER:g}; not asymptotic below r = {MIN_RATIO:g}")
        return out


def extrapolated_error(f0: float, f1: float, f2: float) -> tuple[float, float, bool]:
    """Relative error estimate of f0 from its values on N, N/2, N/4 intervals.

    Returns
    -------
    estimate : float
        Relative to |f0| (inf if f0 = 0 while the values differ; 0 if all agree).
    ratio : float
        Observed d_2/d_1 (NaN if d_1 = 0).
    asymptotic : bool
        Whether the ratio reached :data:`MIN_RATIO`.
    """
    d1, d2 = abs(f0 - f1), abs(f1 - f2)
    ratio = d2 / d1 if d1 > 0 else math.nan
    if d1 > 0 and ratio >= MIN_RATIO:
        absolute = SAFETY * d1 / (min(ratio, 2.0 ** MAX_ORDER) - 1.0)
        asymptotic = True
    else:
        absolute = SAFETY * max(d1, d2) / (MIN_RATIO - 1.0)
        asymptotic = d1 == d2 == 0.0
    if absolute == 0.0:
        return 0.0, ratio, asymptotic
    return (absolute / abs(f0) if f0 != 0 else math.inf), ratio, asymptotic


def estimate_spatial_error(run: Callable[[int], object], N: int, fine_state,
                           rtol: float = DEFAULT_SPACE_RTOL) -> SpatialErrorEstimate:
    """Estimate the spatial error of ``fine_state`` by re-running on coarser meshes.

    Parameters
    ----------
    run : callable
        ``run(n)`` integrates the same problem on a mesh of n intervals and returns its
        :class:`stzgran.solvers.dynamics.EvolveResult`.
    N : int
        Intervals of the fine run.
    fine_state : LayerState
        Final state of the fine run.
    rtol : float
        Tolerance on each relative estimate.
    """
    nan = {q: math.nan for q in FINAL_QUANTITIES}
    fine = final_quantities(fine_state)
    if N < MIN_N:
        return SpatialErrorEstimate(nan, {str(N): fine}, nan, {q: False for q in nan}, rtol,
                                    Status.NOT_ESTIMATED, 0.0,
                                    f"not estimated: needs N ≥ {MIN_N} (N/4 ≥ "
                                    f"{MIN_INTERVALS} intervals)")
    t0 = time.perf_counter()
    values = {str(N): fine}
    try:
        for k in COARSENINGS:
            values[str(N // k)] = final_quantities(run(N // k).states[-1])
    except SolverError as exc:
        return SpatialErrorEstimate(nan, values, nan, {q: False for q in nan}, rtol,
                                    Status.NOT_ESTIMATED, time.perf_counter() - t0,
                                    f"not estimated: the run on {N // k} intervals failed "
                                    f"({exc})")
    seconds = time.perf_counter() - t0
    coarse1, coarse2 = values[str(N // COARSENINGS[0])], values[str(N // COARSENINGS[1])]
    est, ratio, asym = {}, {}, {}
    for q in FINAL_QUANTITIES:
        est[q], ratio[q], asym[q] = extrapolated_error(fine[q], coarse1[q], coarse2[q])
    worst = max(est, key=lambda q: est[q])
    status = Status.CONVERGED if est[worst] <= rtol else Status.TOLERANCE_NOT_MET
    message = (f"spatial error estimate (N = {N} against {N // COARSENINGS[0]} and "
               f"{N // COARSENINGS[1]}): largest {shown_against(est[worst], rtol)} in {worst}, "
               + ("within" if status.ok else "above") + f" the tolerance {rtol:g}")
    return SpatialErrorEstimate(est, values, ratio, asym, rtol, status, seconds, message)
