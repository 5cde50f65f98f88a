"""The stability map: each method's verdict over a grid of θ and H/H_stop and over
extreme parameter sets, against the exact verdict sign(A κ1(H) − 1)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

from stzgran.model.stz import coulomb_angle, hstop_exact
from stzgran.parameters import STZParameters
from stzgran.status import Verdict
from stzgran.budget import VERDICT_BUDGET_S
from stzgran.studies.bench.cases import (
    EXTREME_STEEP_CAP, MID_DEG, NEAR_PHI_DEG, NEAR_PHI_OFFSETS, STEEP_DEG,
)
from stzgran.studies.bench.reference import exact_verdict
from stzgran.studies.bench.verdicts import method_verdict, outcome
from stzgran.studies.bench.vocabulary import VERDICT_METHODS, judge

#: Steepest angle of the stability grid (the issue's range: just above Φ to 60°).
STABILITY_MAX_DEG = 60.0
#: Fixed angles of the full stability grid (degrees; those ≤ Φ + 0.5° are dropped).
STABILITY_ANGLES = (20.0, 22.0, 24.0, 27.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0)
#: H / H_stop of the full stability grid: 0.5 … 2, dense near the threshold where the
#: naive methods fail.
STABILITY_RATIOS = (0.5, 0.7, 0.9, 0.97, 0.99, 0.997, 1.003, 1.01, 1.03, 1.1, 1.4, 2.0)
#: H / H_stop of the quick stability grid.
QUICK_STABILITY_RATIOS = (0.5, 0.99, 1.01, 2.0)
#: Coarser ratios for the extreme parameter sets (full run, quick run).
EXTREME_RATIOS = (0.5, 0.9, 0.99, 1.01, 1.1, 2.0)
QUICK_EXTREME_RATIOS = (0.5, 2.0)
#: Below-Φ probes: θ = Φ − BELOW_PHI_DEG at H = these multiples of ℓ (exact verdict:
#: jams at every height).
BELOW_PHI_DEG = 0.5
BELOW_PHI_HEIGHTS = (1.0, 100.0)
#: Height of an extreme set's below-Φ probe, in ℓ.
EXTREME_BELOW_PHI_HEIGHT = 10.0
#: Φ above which an extreme set's steep angle moves from STABILITY_MAX_DEG to halfway
#: between Φ and EXTREME_STEEP_CAP (degrees).
EXTREME_STEEP_PHI = 50.0
#: Extreme parameter sets: one parameter of the paper's fit moved far each way. Φ ranges
#: from 1.8° (γ = 1000) to 78.7° (γ = 0.2); μ = 200 puts μ tan θ above the solvers'
#: overflow guard (stzgran.model.stz.MAX_MU_ZETA) at the steep angles.
EXTREME_SETS = {
    "gamma=0.2": dict(gamma=0.2),
    "gamma=1000": dict(gamma=1000.0),
    "mu=0.02": dict(mu=0.02),
    "mu=200": dict(mu=200.0),
    "ell=0.001": dict(ell=1e-3),
    "ell=1000": dict(ell=1e3),
}


@dataclass(frozen=True)
class StabilityPoint:
    """A (parameter set, θ, H) point of the stability map.

    Attributes
    ----------
    set_name : str
        ``"main"`` or a key of :data:`EXTREME_SETS`.
    params : STZParameters
    theta_deg, H : float
        Angle (degrees) and height (ℓ's unit).
    ratio : float
        H / H_stop (0 below Φ, where H_stop = ∞).
    """

    set_name: str
    params: STZParameters
    theta_deg: float
    H: float
    ratio: float


def _paper_grid(params: STZParameters, quick: bool) -> list[StabilityPoint]:
    phi = coulomb_angle(params)
    if quick:
        thetas = [phi + NEAR_PHI_DEG, MID_DEG, STEEP_DEG]
        ratios = QUICK_STABILITY_RATIOS
    else:
        thetas = [phi + d for d in NEAR_PHI_OFFSETS] + [
            t for t in STABILITY_ANGLES if t > phi + NEAR_PHI_OFFSETS[-1]]
        ratios = STABILITY_RATIOS
    pts = [StabilityPoint("main", params, t, r * float(hstop_exact(t, params)), r)
           for t in thetas for r in ratios]
    if phi > BELOW_PHI_DEG:
        pts += [StabilityPoint("main", params, phi - BELOW_PHI_DEG, k * params.ell, 0.0)
                for k in (BELOW_PHI_HEIGHTS[:1] if quick else BELOW_PHI_HEIGHTS)]
    return pts


def _extreme_angles(params: STZParameters) -> list[float]:
    """Near Φ, mid and steep angles for an extreme set (steep: 60°, or halfway from Φ to
    89° when Φ > 50°)."""
    phi = coulomb_angle(params)
    steep = (STABILITY_MAX_DEG if phi < EXTREME_STEEP_PHI
             else 0.5 * (phi + EXTREME_STEEP_CAP))
    return [phi + NEAR_PHI_DEG, 0.5 * (phi + steep), steep]


def extreme_sets(quick: bool) -> dict:
    """The extreme parameter sets of the run: all of :data:`EXTREME_SETS`, the first in
    quick mode."""
    return dict(list(EXTREME_SETS.items())[:1]) if quick else EXTREME_SETS


def stability_points(params: STZParameters, quick: bool) -> list[StabilityPoint]:
    """The main grid for ``params`` and (full run only; one set in quick mode) the
    extreme parameter sets of :data:`EXTREME_SETS`."""
    pts = _paper_grid(params, quick)
    for name, change in extreme_sets(quick).items():
        p = params.with_(**change)
        phi = coulomb_angle(p)
        thetas = _extreme_angles(p)
        ratios = QUICK_EXTREME_RATIOS if quick else EXTREME_RATIOS
        pts += [StabilityPoint(name, p, t, r * float(hstop_exact(t, p)), r)
                for t in (thetas[1:2] if quick else thetas) for r in ratios]
        if phi > BELOW_PHI_DEG and not quick:
            pts.append(StabilityPoint(name, p, phi - BELOW_PHI_DEG,
                                      EXTREME_BELOW_PHI_HEIGHT * p.ell, 0.0))
    return pts


def _naive_outcome(naive: Verdict | None, exact: Verdict):
    """The fixed-point baseline's forced verdict against the exact one ("" if none)."""
    return "" if naive is None else judge(naive, exact)


def stability_map(params: STZParameters, quick: bool,
                  callback: Callable[[dict], None] | None = None,
                  methods=VERDICT_METHODS) -> list[dict]:
    """Rows of the stability map: one per (point, method).

    Columns: set, gamma, mu, ell, coulomb_angle_deg, theta_deg, H, hstop_exact,
    H_over_hstop, method, verdict, exact_verdict, exact_value, outcome, status,
    iterations, value, time_s, naive_verdict (fixed-point), naive_outcome, message.
    The verdict columns hold :class:`~stzgran.status.Verdict` words ("" for none).
    """
    rows = []
    budget = VERDICT_BUDGET_S["quick" if quick else "full"]
    for pt in stability_points(params, quick):
        exact, exact_value = exact_verdict(pt.theta_deg, pt.H, pt.params)
        hs = float(hstop_exact(pt.theta_deg, pt.params))
        phi = coulomb_angle(pt.params)
        for method in methods:
            if method not in VERDICT_METHODS:
                continue
            c0, t0 = time.process_time(), time.perf_counter()
            v = method_verdict(method, pt.theta_deg, pt.H, pt.params, budget)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            rows.append(dict(
                set=pt.set_name, gamma=pt.params.gamma, mu=pt.params.mu, ell=pt.params.ell,
                coulomb_angle_deg=phi, theta_deg=pt.theta_deg, H=pt.H,
                hstop_exact=hs, H_over_hstop=pt.ratio, method=method,
                verdict=v.verdict or "", exact_verdict=exact, exact_value=exact_value,
                outcome=outcome(v, exact), status=v.status, iterations=v.iterations,
                value=v.value, time_s=wall, cpu_s=cpu, naive_verdict=v.naive or "",
                naive_outcome=_naive_outcome(v.naive, exact), message=v.message))
            if callback is not None:
                callback(rows[-1])
    return rows


def count_stability_tasks(params: STZParameters, quick: bool, methods=VERDICT_METHODS) -> int:
    """Rows :func:`stability_map` will produce."""
    return len(stability_points(params, quick)) * len(
        [m for m in methods if m in VERDICT_METHODS])
