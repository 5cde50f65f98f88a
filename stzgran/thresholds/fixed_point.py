"""The straightforward baseline: dense kernel matrix, fixed-point iteration, bisection.

This is what a first implementation of H_stop would do, kept as the yardstick of
``benchmarks/hstop_speed.py`` and ``stzgran bench`` (it is not offered by ``stzgran
hstop``):

1. at a trial height H, solve the steady nonlocal problem by fixed-point (Picard)
   iteration on a uniform mesh, with the kernel as the dense O(N²) product-integration
   matrix (:func:`stzgran.solvers.steady.solve_picard`, ``kernel="dense"``);
2. call the layer *flowing* if the final strain-rate amplitude exceeds a fraction τ of
   the starting one (the local closed form's), *jammed* otherwise — the "amplitude looks
   small" test, applied whether or not the iteration converged;
3. bisect on H with that boolean verdict until the bracket is rtol wide.

Its two defects are structural, and the benchmarks measure them: the flowing amplitude
vanishes like (H − H_stop)^{3/2} at the threshold, so the τ test switches where
a ≈ τ a_start, i.e. at H_stop (1 + O(τ^{2/3})) — a bias no solver accuracy removes; and
near H_stop the fixed-point map's spectral radius A κ1 → 1, so the iteration stops on its
cap and the verdict is forced on an unconverged iterate. A uniform mesh adds an O(1/N)
shift of the discrete threshold (ε̇ ∝ √(H − y) at the free surface).

:class:`PicardVerdict` keeps both readings apart: ``naive`` is the baseline's forced τ
verdict, ``verdict`` the honest one (flowing only if the iteration converged to a
nonzero state, jammed only if the amplitude decayed below
:data:`~stzgran.solvers.steady.PICARD_DECAY` of its start, undecided if it hit its cap).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from stzgran.errors import InputError
from stzgran.solvers import roots
from stzgran.solvers.steady import picard_start_amplitude, solve_picard
from stzgran.parameters import STZParameters
from stzgran.model.stz import check_angle
from stzgran.status import Status, Verdict
from stzgran.thresholds.registry import method

#: Mesh intervals of the baseline (uniform; the registry's default).
BASELINE_N = method("fixed-point").defaults["N"]
#: Picard sweeps allowed per height. Near H_stop convergence needs ~1/|1 − A κ1| sweeps,
#: so the cap is what stops the iteration there.
BASELINE_MAX_ITER = 3000
#: Picard stops when the max change is below this fraction of the amplitude.
BASELINE_STEP_TOL = 1e-10
#: "Flows" iff the final amplitude exceeds this fraction τ of the starting one.
BASELINE_FLOW_FRACTION = 1e-3
#: Bisection tolerance of the baseline (relative bracket width).
BASELINE_RTOL = 1e-4
#: Kernels accepted (see :func:`stzgran.solvers.steady.solve_picard`).
KERNELS = ("dense", "fast")
#: Status of a baseline H_stop whose every verdict came from a converged or decayed
#: iteration, and of one with at least one verdict forced at the iteration cap.
#: (``FORCED`` is the baseline's own word: stzgran.status.Status has no member for it.)
CLEAN, FORCED = Status.CONVERGED, "forced-verdicts"


@dataclass(frozen=True)
class PicardVerdict:
    """The fixed-point verdict at one height.

    Attributes
    ----------
    H : float
        Layer height.
    verdict : Verdict
        Honest reading: flowing if Picard converged (to a state above the decay
        floor), jammed if the amplitude decayed below ``PICARD_DECAY`` of its start,
        undecided if the iteration hit its cap.
    naive : Verdict
        The baseline's reading: flows iff final amplitude > τ × start (always given,
        converged or not).
    status : str
        Status of :func:`~stzgran.solvers.steady.solve_picard`: ``"converged"``,
        ``"decayed"`` or ``"max-iterations"``.
    iterations : int
        Picard sweeps.
    amplitude, start : float
        Final and starting max strain rate.
    change : float
        Last relative change max|Δε̇| / max ε̇.
    seconds : float
        Wall time of this evaluation.
    """

    H: float
    verdict: str
    naive: str
    status: str
    iterations: int
    amplitude: float
    start: float
    change: float
    seconds: float


class PicardPredicate:
    """The fixed-point flow test at angle θ, one Picard solve per call.

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees).
    params : STZParameters
    N : int
        Uniform mesh intervals.
    max_iter : int
        Picard sweep cap.
    tol : float
        Picard's relative step tolerance.
    flow_fraction : float
        τ of the naive verdict, in (0, 1).
    kernel : {"dense", "fast"}
        Dense product-integration matrix (the baseline) or the O(N) operator.

    Calling it with H returns True iff the *naive* verdict is flowing (what bisection
    consumes); every call's :class:`PicardVerdict` is appended to :attr:`history`.
    """

    def __init__(self, theta_deg, params: STZParameters, N: int = BASELINE_N,
                 max_iter: int = BASELINE_MAX_ITER, tol: float = BASELINE_STEP_TOL,
                 flow_fraction: float = BASELINE_FLOW_FRACTION, kernel: str = "dense"):
        if kernel not in KERNELS:
            raise InputError(f"unknown kernel {kernel!r}; use 'dense' or 'fast'")
        if not (0.0 < flow_fraction < 1.0):
            raise InputError(f"flow fraction must lie in (0, 1), got {flow_fraction!r}")
        if int(max_iter) != max_iter or max_iter < 1:
            raise InputError(f"max_iter must be a positive integer, got {max_iter!r}")
        self.theta = float(check_angle(theta_deg))
        self.params = params
        self.N, self.max_iter, self.tol = int(N), int(max_iter), float(tol)
        self.flow_fraction, self.kernel = float(flow_fraction), kernel
        self.history: list[PicardVerdict] = []

    def verdict(self, H: float) -> PicardVerdict:
        """One Picard solve at height H, both readings."""
        t0 = time.perf_counter()
        with np.errstate(all="ignore"):
            prof = solve_picard(self.theta, H, self.params, self.N, mesh_kind="uniform",
                                kernel=self.kernel, tol=self.tol, max_iter=self.max_iter)
        seconds = time.perf_counter() - t0
        amplitude = float(np.max(prof.strain_rate))
        start = picard_start_amplitude(self.theta, H, self.params)
        naive = Verdict.FLOWING if amplitude > self.flow_fraction * start else Verdict.JAMMED
        honest = {Status.CONVERGED: Verdict.FLOWING,
                  Status.DECAYED: Verdict.JAMMED}.get(prof.status, Verdict.UNDECIDED)
        record = PicardVerdict(float(H), honest, naive, prof.status, prof.iterations,
                               amplitude, start, float(prof.residual), seconds)
        self.history.append(record)
        return record

    def __call__(self, H: float) -> bool:
        return self.verdict(H).naive == Verdict.FLOWING

    @property
    def iterations(self) -> int:
        """Picard sweeps over all calls."""
        return sum(v.iterations for v in self.history)

    @property
    def capped(self) -> int:
        """Calls that stopped on the sweep cap (their naive verdict was forced)."""
        return sum(v.status == "max-iterations" for v in self.history)

    @property
    def overridden(self) -> int:
        """Calls where Picard converged to a flowing state but the τ rule said jammed
        (the flowing amplitude was below τ × start: the rule's bias near H_stop)."""
        return sum(v.status == Status.CONVERGED and v.naive == Verdict.JAMMED for v in self.history)


@dataclass(frozen=True)
class BaselineResult:
    """H_stop by the baseline at one angle.

    Attributes
    ----------
    theta_deg, hstop : float
        Angle and the bisection's estimate (midpoint of the final bracket in log H);
        NaN if bisection failed.
    status : str
        ``"converged"`` (every verdict agrees with its converged or decayed iteration),
        ``"forced-verdicts"`` (at least one forced at the cap, or a converged flowing
        state called jammed by the τ rule: see ``capped``, ``overridden``) or the root
        finder's failure status.
    lo, hi : float
        Final bracket.
    evaluations : int
        Picard solves (heights tried).
    picard_iterations : int
        Picard sweeps over all heights.
    capped : int
        Heights whose verdict was forced at the sweep cap.
    overridden : int
        Heights where the τ rule called a converged flowing state "jammed".
    message : str
    """

    theta_deg: float
    hstop: float
    status: str
    lo: float
    hi: float
    evaluations: int
    picard_iterations: int
    capped: int
    overridden: int
    message: str

    @property
    def ok(self) -> bool:
        """Every verdict came from a converged or decayed iteration (``CLEAN``)."""
        return self.status == CLEAN


def baseline_hstop(theta_deg, params: STZParameters, N: int = BASELINE_N,
                   max_iter: int = BASELINE_MAX_ITER, tol: float = BASELINE_STEP_TOL,
                   flow_fraction: float = BASELINE_FLOW_FRACTION,
                   rtol: float = BASELINE_RTOL, kernel: str = "dense",
                   guess: float | None = None) -> BaselineResult:
    """H_stop by bisection on the naive fixed-point verdict (the baseline).

    Parameters
    ----------
    theta_deg : float
        Inclination (degrees).
    params : STZParameters
    N, max_iter, tol, flow_fraction, kernel
        As for :class:`PicardPredicate`.
    rtol : float
        Relative width of the final bracket.
    guess : float, optional
        Start of the bracket search (default ℓ, by doubling H as
        :func:`stzgran.solvers.roots.find_threshold` does).

    Returns
    -------
    BaselineResult
    """
    pred = PicardPredicate(theta_deg, params, N, max_iter, tol, flow_fraction, kernel)
    start = params.ell if guess is None else float(guess)
    root = roots.find_threshold(pred, start, rtol, method="bisect")
    if not root.ok:
        status, message = root.status, root.message
    elif pred.capped or pred.overridden:
        status = FORCED
        message = (f"{pred.capped} of {len(pred.history)} heights hit the {max_iter}-sweep "
                   f"cap (verdict forced by 'amplitude > {flow_fraction:g} × start' on an "
                   f"unconverged iterate); at {pred.overridden} the rule called a converged "
                   "flowing state jammed")
    else:
        status, message = CLEAN, root.message
    return BaselineResult(float(theta_deg), root.root, status, root.lo, root.hi,
                          len(pred.history), pred.iterations, pred.capped, pred.overridden,
                          message)
