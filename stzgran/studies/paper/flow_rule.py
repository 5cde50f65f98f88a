"""Beyond the paper: Pouliquen's flow rule ū/√(gH) = β H/H_stop(θ), tested on the
model's steady flows over a grid of angles and heights."""

from __future__ import annotations

import math

import numpy as np

from stzgran.analysis.features import depth_averaged_velocity, flow_rule_fit
from stzgran.model.flow_rule import POULIQUEN_BETA, thick_limit_beta
from stzgran.model.stz import hstop_exact
from stzgran.parameters import STZParameters
from stzgran.studies.paper._common import solve_steady
from stzgran.studies.paper.settings import PaperSettings
from stzgran.studies.records import Statement, at_most

#: A collapse worth the name: the flows scatter about β H/H_stop by at most 10 % RMS,
#: overall and at each angle about its own line. Our threshold, not Pouliquen's.
COLLAPSE_TOL = 0.1
#: Flows at least this many H_stop thick are fitted apart as well: there the model is
#: close to its thick-layer limit and only the angle dependence of β remains.
FAR_FROM_THRESHOLD = 3.0


def flow_grid(params, settings, velocity):
    """ū at every (θ, H/H_stop(θ)) of the settings' flow-rule grid.

    Parameters
    ----------
    params : STZParameters
    settings : PaperSettings
    velocity : callable
        ``velocity(theta, H, params) -> ū``.

    Returns
    -------
    dict of str → list
        Columns theta_deg, H, hstop (the exact threshold), H_over_hstop, ubar,
        ubar_over_sqrt_gH (g = 1), one entry per flow.
    """
    rows = {k: [] for k in ("theta_deg", "H", "hstop", "H_over_hstop", "ubar",
                            "ubar_over_sqrt_gH")}
    for theta in settings.flow_thetas_deg:
        hstop = float(hstop_exact(theta, params))
        for r in settings.flow_ratios:
            H = r * hstop
            ubar = velocity(theta, H, params)
            for key, value in (("theta_deg", theta), ("H", H), ("hstop", hstop),
                               ("H_over_hstop", r), ("ubar", ubar),
                               ("ubar_over_sqrt_gH", ubar / math.sqrt(H))):
                rows[key].append(value)
    return rows


def model_mean_velocity(N: int, max_iter: int):
    """ū(θ, H, params) of the nonlocal steady solution on an N-interval mesh."""
    def velocity(theta, H, params):
        return depth_averaged_velocity(solve_steady(theta, H, params, N, "flow rule",
                                                    max_iter))
    return velocity


def statement_flow_rule(params: STZParameters, settings: PaperSettings,
                        velocity=None) -> Statement:
    """Pouliquen's flow rule ū/√(gH) = β H/H_stop(θ) for the model's steady flows.

    Parameters
    ----------
    velocity : callable, optional
        ``velocity(theta, H, params) -> ū`` (default: the nonlocal steady solution). A
        test passes flows that follow the rule exactly to check that the verdict flips.
    """
    if velocity is None:
        velocity = model_mean_velocity(settings.steady_N, settings.steady_max_iter)
    rows = flow_grid(params, settings, velocity)
    fit = flow_rule_fit(rows["theta_deg"], rows["H"], rows["ubar"], rows["hstop"])
    thick = [thick_limit_beta(t, params) for t in fit.thetas]
    # The same fit away from the threshold, to separate the two ways the rule fails.
    far = np.asarray(rows["H_over_hstop"]) >= FAR_FROM_THRESHOLD
    far_fit = (flow_rule_fit(*(np.asarray(rows[k])[far] for k in
                               ("theta_deg", "H", "ubar", "hstop")))
               if far.sum() >= 2 else None)
    checks = [
        at_most("collapse: RMS of (ū/√(gH))/(β H/H_stop) − 1 over all flows",
                fit.relative_scatter, COLLAPSE_TOL),
        at_most("at each angle ū/√(gH) ∝ H: max over θ of the RMS about its own line",
                max(fit.own_scatter_by_theta), COLLAPSE_TOL),
    ]
    values = {"β (all flows)": fit.beta, "β standard error": fit.beta_se,
              "relative scatter about β H/H_stop (RMS)": fit.relative_scatter,
              "largest relative deviation": fit.max_relative_deviation,
              "spread of per-angle β, (max − min)/β": fit.beta_spread,
              f"β/β_Pouliquen ({POULIQUEN_BETA:g})": fit.beta / POULIQUEN_BETA,
              **({f"relative scatter, flows with H ≥ {FAR_FROM_THRESHOLD:g} H_stop only":
                  far_fit.relative_scatter,
                  f"max over θ of RMS about own line, H ≥ {FAR_FROM_THRESHOLD:g} H_stop":
                  max(far_fit.own_scatter_by_theta)} if far_fit else {}),
              f"E0^{{3/2}}/√α that would make β = {POULIQUEN_BETA:g}":
                  POULIQUEN_BETA / fit.beta}
    for th, b_th, own, b_inf in zip(fit.thetas, fit.beta_by_theta,
                                    fit.own_scatter_by_theta, thick):
        values[f"θ = {th:g}°: β_θ (own fit)"] = b_th
        values[f"θ = {th:g}°: RMS about own line"] = own
        values[f"θ = {th:g}°: β_θ thick-layer limit"] = b_inf
    ratios = settings.flow_ratios
    st = Statement(
        key="flow_rule",
        title="Beyond the paper: Pouliquen's flow rule ū/√(gH) = β H/H_stop(θ)",
        source="Pouliquen, Phys. Fluids 11, 542 (1999)",
        claim=("The depth-averaged velocity of steady flows collapses as "
               f"ū/√(gH) = β H/H_stop(θ), with β ≈ {POULIQUEN_BETA:g} for glass beads."),
        computed=(f"ū = (1/H)∫u dy of the nonlocal steady solution (N = {settings.steady_N}) "
                  f"on a grid of θ = {', '.join(f'{t:g}' for t in settings.flow_thetas_deg)}° "
                  f"and H/H_stop(θ) = {', '.join(f'{r:g}' for r in ratios)} "
                  f"({fit.n} flows), H_stop the model's own exact threshold, g = 1 (ρg = 1 "
                  "with ρ = 1); β fitted by least squares through the origin of "
                  "ū/√(gH) against H/H_stop, with its standard error; the spread measured "
                  "as the RMS relative deviation from the fitted line, overall and per "
                  "angle."),
        method="nonlocal steady solver over a (θ, H) grid + least squares through 0",
        checks=checks, values=values, table=rows,
        settings={"thetas_deg": list(settings.flow_thetas_deg), "H_over_hstop": list(ratios),
                  "N": settings.steady_N, "g": 1.0, "hstop": "physics.hstop_exact"},
        notes=[
            "In the thick-layer limit β(θ) = (4/5)(E0 K)^{3/2} √(sin θ/α) H_stop(θ) "
            f"goes from {thick[0]:.3g} at θ = {fit.thetas[0]:g}° to {thick[-1]:.3g} at "
            f"{fit.thetas[-1]:g}° (spread {(max(thick) - min(thick)) / fit.beta:.0%} of β); "
            f"the per-angle fits spread by {fit.beta_spread:.0%}: the factor H/H_stop(θ) "
            f"{'absorbs' if fit.beta_spread <= COLLAPSE_TOL else 'does not absorb'} the "
            f"angle dependence (criterion {COLLAPSE_TOL:.0%}).",
            f"β scales as E0^{{3/2}}/√α (next statement) and the paper fits neither E0 nor "
            f"α: β = {fit.beta:.3g} at E0 = {params.E0:g}, α = {params.alpha:g} is a "
            "velocity scale.",
        ],
    )
    collapse, own = checks[0].passed, checks[1].passed
    finding = (f"the flows collapse on β H/H_stop (RMS scatter {fit.relative_scatter:.1%})"
               if collapse else
               f"no collapse (RMS scatter {fit.relative_scatter:.0%} about β H/H_stop)")
    if not own:
        finding += (f"; at a fixed angle ū/√(gH) is not ∝ H (up to "
                    f"{max(fit.own_scatter_by_theta):.0%} about its own line)")
    title = (f"Flow rule of the model's steady flows (E0 = {params.E0:g}, α = "
             f"{params.alpha:g}): β = {fit.beta:.4f}, {finding}: {st.verdict_phrase()}")
    caption = (f"Left: ū/√(gH) against H/H_stop(θ) for {fit.n} flows, one colour and marker "
               f"per angle; dashed: the fitted β H/H_stop; dotted: Pouliquen's β = "
               f"{POULIQUEN_BETA:g} (glass beads). Right: β fitted at each angle, and its "
               f"thick-layer limit. Criterion for a collapse: RMS ≤ {COLLAPSE_TOL:.0%}. "
               "g = 1 (ρg = 1, ρ = 1), lengths in ℓ's unit.")
    return st.with_figure("flow_rule", title, caption, {
        "thetas": fit.thetas, "beta": fit.beta, "beta_se": fit.beta_se,
        "relative_scatter": fit.relative_scatter, "beta_by_theta": fit.beta_by_theta,
        "thick": thick, "beta_pouliquen": POULIQUEN_BETA})


def fit_grid(rows):
    """:func:`~stzgran.analysis.features.flow_rule_fit` of a :func:`flow_grid`'s flows."""
    return flow_rule_fit(**{"theta_deg": rows["theta_deg"], "H": rows["H"], "mean_velocity": rows["ubar"],
            "hstop": rows["hstop"]})
