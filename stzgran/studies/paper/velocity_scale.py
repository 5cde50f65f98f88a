"""Beyond the paper: ū and β scale as E0^{3/2}/√α, derived from the steady equations and
measured on the nonlocal steady solution."""

from __future__ import annotations

import math
from dataclasses import replace

from stzgran.model.flow_rule import POULIQUEN_BETA
from stzgran.model.stz import hstop_exact
from stzgran.parameters import STZParameters
from stzgran.regression import power_law_fit
from stzgran.status import Check
from stzgran.studies.paper._common import span
from stzgran.studies.paper.flow_rule import fit_grid, flow_grid, model_mean_velocity
from stzgran.studies.paper.settings import PaperSettings
from stzgran.studies.records import Statement, within

#: Exponents of ū in E0 and α: the discrete steady equations scale exactly (b ∝ E0
#: α^{-1/3}), so only Newton's tolerance (1e-10) enters; measured ≲ 1e-9.
SCALING_EXPONENT_TOL = 1e-6
#: Points (θ, H/H_stop) of the velocity-scale study.
SCALING_POINTS = ((21.0, 1.5), (24.0, 3.0), (28.0, 8.0))


def statement_velocity_scale(params: STZParameters, settings: PaperSettings,
                             velocity=None) -> Statement:
    """ū and β scale as E0^{3/2}/√α: derived from the steady equations, measured.

    Parameters
    ----------
    velocity : callable, optional
        ``velocity(theta, H, params) -> ū`` (default: the nonlocal steady solution); a
        test passes a wrong scaling to check that the verdict flips.
    """
    if velocity is None:
        velocity = model_mean_velocity(settings.steady_N, settings.steady_max_iter)
    rows = {k: [] for k in ("series", "theta_deg", "H", "E0", "alpha", "ubar")}
    checks, values, exponents = [], {}, {"E0": [], "alpha": []}
    for theta, ratio in SCALING_POINTS:
        H = ratio * float(hstop_exact(theta, params))
        series = {}
        for name, grid in (("E0", settings.scaling_E0), ("alpha", settings.scaling_alpha)):
            u = []
            for v in grid:
                p = params.with_(**{name: v * getattr(params, name)})
                u.append(velocity(theta, H, p))
                for key, value in (("series", name), ("theta_deg", theta), ("H", H),
                                   ("E0", p.E0), ("alpha", p.alpha), ("ubar", u[-1])):
                    rows[key].append(value)
            series[name] = power_law_fit(grid, u).exponent
            exponents[name].append(series[name])
        label = f"θ = {theta:g}°, H = {ratio:g} H_stop"
        checks.append(within(f"{label}: exponent of ū in E0", series["E0"], 1.5,
                             SCALING_EXPONENT_TOL))
        checks.append(within(f"{label}: exponent of ū in α", series["alpha"], -0.5,
                             SCALING_EXPONENT_TOL))
        values[f"{label}: exponent in E0 − 3/2"] = series["E0"] - 1.5
        values[f"{label}: exponent in α + 1/2"] = series["alpha"] + 0.5
    # β itself, refitted at another (E0, α) on the flow-rule grid.
    other = params.with_(E0=2.0 * params.E0, alpha=4.0 * params.alpha)
    ref_fit = fit_grid(flow_grid(params, settings, velocity))
    beta_ref = ref_fit.beta
    beta_other = fit_grid(flow_grid(other, settings, velocity)).beta
    predicted = 2.0 ** 1.5 / math.sqrt(4.0)
    checks.append(within("β(2E0, 4α)/β(E0, α) against 2^{3/2}/√4 = √2: ratio − √2",
                         beta_other / beta_ref - predicted, 0.0, SCALING_EXPONENT_TOL))
    values["β(2E0, 4α)/β(E0, α)"] = beta_other / beta_ref
    st = Statement(
        key="velocity_scale",
        title="Beyond the paper: β ∝ E0^{3/2}/√α (E0, α set the velocity scale)",
        source="derived here from the paper's steady equations",
        claim=("Under E0 → λ_E E0, α → λ_α α the steady equations are solved by the same Δ "
               "with ε̇ → λ ε̇ and T → λ_E/λ_α T, λ = λ_E^{3/2} λ_α^{-1/2} (ω is linear in "
               "ε̇, so Δ = ε̇/(γω) is unchanged; α T^{3/2} = σ ε̇ and ε̇ = E0 √T (s − Δc) "
               "then fix λ). H_stop does not move, so ū and β scale as E0^{3/2}/√α."),
        computed=("ū of the nonlocal steady solution at (θ, H/H_stop) = "
                  + ", ".join(f"({t:g}°, {r:g})" for t, r in SCALING_POINTS)
                  + f" for E0 × {', '.join(f'{v:g}' for v in settings.scaling_E0)} and "
                  f"α × {', '.join(f'{v:g}' for v in settings.scaling_alpha)}; exponents "
                  "fitted on the logarithms; β refitted on the flow-rule grid at "
                  "(2E0, 4α)."),
        method="nonlocal steady solver; log-log least squares",
        checks=checks, values=values, table=rows,
        settings={"points": [list(x) for x in SCALING_POINTS],
                  "E0_factors": list(settings.scaling_E0),
                  "alpha_factors": list(settings.scaling_alpha), "N": settings.steady_N},
        notes=[],
    )
    scale = POULIQUEN_BETA / beta_ref
    if st.verdict == Check.AGREES:
        note = (
            f"A velocity scale E0^{{3/2}}/√α = {scale:.3g} times the present one gives the "
            f"model β = {POULIQUEN_BETA:g} (Pouliquen's) on the flow-rule grid. It rescales "
            f"every flow alike (the exponents above), so the relative scatter about "
            f"β H/H_stop stays {ref_fit.relative_scatter:.0%} and the per-angle β spread "
            f"{ref_fit.beta_spread:.0%}.")
    else:
        note = (
            f"β = {POULIQUEN_BETA:g} would need E0^{{3/2}}/√α = {scale:.3g} times the "
            "present one if E0, α set a pure velocity scale; the exponents above say they "
            "do not, so this run does not tell the flows at that scale.")
    st = replace(st, notes=[note])
    title = (f"The model's velocity scale at fixed θ, H: fitted ū ∝ E0^{span(exponents['E0'], 6)}"
             f" α^{span(exponents['alpha'], 6)} (claim E0^1.5 α^-0.5): {st.verdict_phrase()}")
    caption = ("ū of the nonlocal steady solution against E0 (left, α fixed) and α (right, "
               "E0 fixed), log-log, at (θ, H/H_stop) = "
               + ", ".join(f"({t:g}°, {r:g})" for t, r in SCALING_POINTS)
               + f"; β(2E0, 4α)/β(E0, α) = {beta_other / beta_ref:.8f} against √2. An "
               f"exponent passes within {SCALING_EXPONENT_TOL:g} of the claim.")
    return st.with_figure("velocity_scale", title, caption, {
        "exponents_E0": exponents["E0"], "exponents_alpha": exponents["alpha"]})
