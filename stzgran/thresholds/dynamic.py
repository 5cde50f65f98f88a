"""The dynamic H_stop method: integrate the layer and bisect on its long-time verdict.

A height is judged flowing or jammed by integrating the full dynamics from a perturbed
state over a finite horizon (:func:`dynamic_verdict`); :func:`dynamic_threshold` bisects on
that verdict. A finite horizon leaves a band of undecided heights around H_stop, which the
result reports as its bracket (status ``horizon-limited`` when the band is wider than the
requested tolerance; ``tolerance-not-met`` when there is no band but the bisection, which
stops at :data:`DYNAMIC_MIN_RTOL`, left a bracket coarser than asked).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stzgran.discretisation.mesh import H_OVER_ELL_RANGE
from stzgran.errors import InputError
from stzgran.thresholds.result import HstopResult, tolerance_message
from stzgran.parameters import STZParameters
from stzgran.model.stz import check_angle, linear_gain
from stzgran.status import Status, Verdict
from stzgran.solvers.dynamics import (DEFAULT_RTOL, LayerDynamics, classify_arrest,
                                      evolve, jammed_initial_state, uniform_initial_state)
from stzgran.thresholds.registry import method

# ---------------------------------------------------------------------- dynamic H_stop
#: Default horizon and mesh of the dynamic predicate (the registry's, with their reasons).
DEFAULT_T_END = method("dynamic").defaults["t_end"]
PREDICATE_N = method("dynamic").defaults["N"]


def dynamic_verdict(theta_deg, H, params: STZParameters, t_end=DEFAULT_T_END, N=PREDICATE_N,
                    init="uniform", rtol=DEFAULT_RTOL, **dynamics_options):
    """The dynamic flow/jam predicate: integrate a layer of height H and classify it.

    Parameters
    ----------
    theta_deg, H : float
        Angle (degrees) and layer height.
    params : STZParameters
    t_end : float
        Horizon.
    N : int
        Mesh intervals.
    init : {"uniform", "jammed"}
        Initial state (the mean-field flow, or the perturbed jammed state Δ = 0).
    **dynamics_options
        Passed to :class:`LayerDynamics` (mesh, tau_rel, phi_reg).

    Returns
    -------
    (ArrestVerdict, EvolveResult)
    """
    dyn = LayerDynamics(theta_deg, H, params, N=N, **dynamics_options)
    if init == "uniform":
        fields0 = uniform_initial_state(dyn)
    elif init == "jammed":
        fields0 = jammed_initial_state(dyn)
    else:
        raise InputError(f"unknown initial state {init!r} for the dynamic predicate; "
                         "use 'uniform' or 'jammed'")
    result = evolve(dyn, dyn.initial_state(*fields0), t_end, n_out=2, rtol=rtol)
    return classify_arrest(result), result


@dataclass(frozen=True)
class DynamicThreshold:
    """H_stop located by the dynamic predicate, with the band the horizon leaves open.

    Attributes
    ----------
    theta_deg : float
    H_jammed : float
        Largest height found jammed (H_stop ≥ it); 0 if none.
    H_flowing : float
        Smallest height found flowing (H_stop ≤ it); inf if none.
    undecided : list of float
        Heights the horizon could not decide (they lie between the two).
    estimate : float
        (H_jammed + H_flowing)/2.
    resolution : float
        (H_flowing − H_jammed)/estimate: the relative width of the bracket, which the
        horizon bounds from below through the undecided band.
    status : Status
        CONVERGED (bracket ≤ rel_tol with no undecided height inside), HORIZON_LIMITED
        (both edges of the undecided band located to rel_tol), JAMS_AT_ANY_HEIGHT (θ ≤ Φ: no
        height flows), or MAX_EVALUATIONS.
    evaluations : list of dict
        (H, verdict, reason) of every integration, in order.
    bracket_evaluations : int
        How many of them grew the bracket (the rest bisected it).
    """

    theta_deg: float
    H_jammed: float
    H_flowing: float
    undecided: list
    estimate: float
    resolution: float
    status: Status
    evaluations: list
    bracket_evaluations: int = 0

    @property
    def ok(self) -> bool:
        """Whether the bracket met rel_tol (see :attr:`Status.ok`; a horizon-limited band
        is a located bracket, but wider than asked)."""
        return self.status.ok

    def as_hstop_row(self, t_end) -> dict:
        """The fields of a row of ``stzgran hstop``'s table (method "dynamic").

        ``bracket_lo``/``bracket_hi`` are the largest jammed and smallest flowing heights;
        ``rel_error_estimate`` is half the relative bracket (the horizon's resolution).
        """
        if self.status == Status.JAMS_AT_ANY_HEIGHT:
            message = ("no layer flows at any height (θ ≤ Φ); confirmed by one integration "
                       f"at H = {self.H_jammed:g} from the jammed state")
        else:
            message = (f"dynamic predicate, horizon t_end = {t_end:g}: jammed at "
                       f"H ≤ {self.H_jammed:.6g}, flowing at H ≥ {self.H_flowing:.6g}, "
                       f"{len(self.undecided)} undecided in between")
        return dict(theta_deg=self.theta_deg, hstop=self.estimate, status=self.status,
                    method="dynamic", bracket_lo=self.H_jammed, bracket_hi=self.H_flowing,
                    rel_error_estimate=0.5 * self.resolution,
                    evaluations=len(self.evaluations),
                    iterations=len(self.evaluations) - self.bracket_evaluations,
                    message=message)


def dynamic_threshold(theta_deg, params: STZParameters, t_end=DEFAULT_T_END, N=PREDICATE_N,
                      H_guess=None, rel_tol=2e-3, max_evaluations=40, progress=None,
                      **predicate_options) -> DynamicThreshold:
    """Bisection on H with the dynamic predicate (no use of the exact threshold).

    The bracket [H_jammed, H_flowing] is grown geometrically from ``H_guess`` (default
    2ℓ) until it holds both verdicts, then bisected. An undecided height splits the
    bracket into an undecided band and two gaps; the larger gap is bisected until both
    are ≤ rel_tol, so the result states the band the horizon cannot resolve.

    Below the Coulomb angle there is no mean-field flow to start from; one integration
    from the perturbed jammed state at H = 1000 ℓ confirms that nothing flows and
    H_stop = inf is returned with status JAMS_AT_ANY_HEIGHT.

    Parameters
    ----------
    progress : callable, optional
        Called as progress(H, verdict) after every integration.
    """
    theta_deg = float(check_angle(theta_deg))
    if not (math.isfinite(rel_tol) and 0 < rel_tol < 1):
        raise InputError(f"rel_tol must be in (0, 1), got {rel_tol!r}")
    evaluations = []

    def judge(H, init="uniform"):
        verdict, _ = dynamic_verdict(theta_deg, H, params, t_end=t_end, N=N, init=init,
                                     **predicate_options)
        evaluations.append(dict(H=H, verdict=verdict.verdict, reason=verdict.reason))
        if progress is not None:
            progress(H, verdict.verdict)
        return verdict.verdict

    zeta = math.tan(math.radians(theta_deg))
    if float(linear_gain(zeta, params)) <= 1.0:
        H_far = 1000.0 * params.ell
        v = judge(H_far, init="jammed")
        status = Status.JAMS_AT_ANY_HEIGHT if v == Verdict.JAMMED else Status.MAX_EVALUATIONS
        return DynamicThreshold(theta_deg, H_far if v == Verdict.JAMMED else 0.0, math.inf, [],
                                math.inf, math.nan, status, evaluations, len(evaluations))
    H = 2.0 * params.ell if H_guess is None else float(H_guess)
    H_j, H_f, und = 0.0, math.inf, []
    # Grow the bracket.
    step = 2.0
    lo_probe, hi_probe = H, H
    v = judge(H)
    while len(evaluations) < max_evaluations:
        if v == Verdict.JAMMED:
            H_j = max(H_j, H)
        elif v == Verdict.FLOWING:
            H_f = min(H_f, H)
        else:
            und.append(H)
        if H_j > 0 and math.isfinite(H_f):
            break
        if H_j == 0.0 and v != Verdict.JAMMED:
            lo_probe /= step
            H = lo_probe
        else:
            hi_probe *= step
            H = hi_probe
        if not H_OVER_ELL_RANGE[0] <= H / params.ell <= H_OVER_ELL_RANGE[1]:
            break           # beyond the heights a mesh resolves: no bracket to be found
        v = judge(H)
    n_bracket = len(evaluations)
    # Bisect (only a bracket with both ends found).
    status = Status.MAX_EVALUATIONS
    while len(evaluations) < max_evaluations and H_j > 0.0 and math.isfinite(H_f):
        und = sorted(h for h in und if H_j < h < H_f)
        gaps = [(H_j, und[0]), (und[-1], H_f)] if und else [(H_j, H_f)]
        width = [(b - a) / (0.5 * (a + b)) for a, b in gaps]
        k = int(np.argmax(width))
        if width[k] <= rel_tol:
            status = Status.HORIZON_LIMITED if und else Status.CONVERGED
            break
        a, b = gaps[k]
        H = 0.5 * (a + b)
        v = judge(H)
        if v == Verdict.JAMMED:
            H_j = H
        elif v == Verdict.FLOWING:
            H_f = H
        else:
            und.append(H)
    und = sorted(h for h in und if H_j < h < H_f)
    est = 0.5 * (H_j + H_f)
    return DynamicThreshold(theta_deg, H_j, H_f, und, est, (H_f - H_j) / est, status,
                            evaluations, n_bracket)


# ------------------------------------------------------------ as a method of the sweep
#: The dynamic method locates the edges of its undecided band to at least this relative
#: precision (finer costs integrations without narrowing the band, which the horizon sets).
DYNAMIC_MIN_RTOL = 1e-3


def check_t_end(t_end: float | None, name: str = "t_end") -> float:
    """The horizon (model time units): ``t_end``, or the default when None; finite, > 0
    (else an InputError naming the setting ``name``)."""
    horizon = DEFAULT_T_END if t_end is None else float(t_end)
    if not (math.isfinite(horizon) and horizon > 0):
        shown = f"{horizon:g}" if name.startswith("--") else repr(t_end)
        raise InputError(f"{name} must be finite and positive, got {shown}")
    return horizon


def dynamic_hstop(theta: float, params: STZParameters, *, rtol: float, N: int,
                  start: float, t_end: float | None, **_settings) -> HstopResult:
    """The ``dynamic`` method at one angle above Φ.

    Parameters
    ----------
    theta : float
        Inclination (degrees).
    params : STZParameters
    rtol : float
        Relative precision of the band's edges (at least :data:`DYNAMIC_MIN_RTOL`); a
        bracket with no undecided height whose estimate exceeds it has status
        ``tolerance-not-met``.
    N : int
        Intervals of the graded mesh of the integration.
    start : float
        First height tried (unit of ℓ).
    t_end : float or None
        Horizon (default :data:`stzgran.thresholds.DEFAULT_T_END`).

    Returns
    -------
    HstopResult
        ``hstop`` the bracket's midpoint; ``nan`` when the bisection reached its
        evaluation cap.
    """
    horizon = check_t_end(t_end)
    found = dynamic_threshold(theta, params, t_end=horizon, N=N, H_guess=start,
                              rel_tol=max(rtol, DYNAMIC_MIN_RTOL))
    row = found.as_hstop_row(horizon)
    if found.status == Status.JAMS_AT_ANY_HEIGHT:
        row.update(hstop=math.inf)
    elif found.status == Status.CONVERGED and row["rel_error_estimate"] > rtol:
        # A bracket with no undecided height, bisected only to DYNAMIC_MIN_RTOL: finished,
        # but coarser than asked (a horizon-limited band keeps its own status).
        row.update(status=Status.TOLERANCE_NOT_MET,
                   message=tolerance_message(row["rel_error_estimate"], rtol,
                                             row["rel_error_estimate"], ())
                   + f" (the bisection stops at gaps of {DYNAMIC_MIN_RTOL:g}); "
                   + row["message"])
    elif found.status in (Status.CONVERGED, Status.HORIZON_LIMITED):
        row.update(status=Status(found.status))
    else:
        bracketed = found.H_jammed > 0.0 and math.isfinite(found.H_flowing)
        why = ("bisection stopped at its evaluation cap" if bracketed else
               "no bracket: the search reached its evaluation cap or the heights a mesh "
               f"resolves, H/ℓ in {H_OVER_ELL_RANGE[0]:g} … {H_OVER_ELL_RANGE[1]:g}")
        row.update(status=Status(found.status), hstop=math.nan, rel_error_estimate=math.nan,
                   message=row["message"] + f" ({why})")
    return HstopResult(**row)
