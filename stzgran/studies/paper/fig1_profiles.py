"""Fig. 1(a–c): the nonlocal profiles Δ, T, u at θ = 24°, and the features of Δ the text
names (the rise at the base, the small bump below the surface, Δ → 0 at the top)."""

from __future__ import annotations

import numpy as np

from stzgran.analysis.features import TOP_NODES, base_rise, find_bump, top_exponent
from stzgran.model.stz import hstop_exact, stress_ratio
from stzgran.parameters import STZParameters
from stzgran.studies.paper._common import PAPER, solve_steady
from stzgran.studies.paper.settings import PaperSettings
from stzgran.studies.records import Statement, at_least, within

#: Smallest relative size of a feature of Δ counted as present (the rise at the base
#: over the bulk value 1/(γζ), the bump over the valley below it). The profiles'
#: discretisation error is ~1e-6 relative at N = 1000 (they change by less between
#: N = 1000 and 4000), so 1e-3 is far above it and far below the features found (≥ 2 %).
FEATURE_TOL = 1e-3
#: Δ vanishes at the surface as √(H − y) (ε̇ ∝ √(H − y), ω finite): the local exponent of
#: Δ in H − y over the last interior nodes, within this of 1/2 (measured 0.46–0.49; the
#: √ regime is reached only where Δ ≪ tanh(μζ), within ~1e-4 of the surface).
TOP_EXPONENT_TOL = 0.1


def statement_fig1_profiles(params: STZParameters, settings: PaperSettings) -> Statement:
    """Fig. 1(a–c): Δ, T, u against y/H at the settings' angle and heights (the paper's
    θ = 24°, H = 5, 10, 20, 40), and the features of Δ."""
    theta = settings.profile_theta_deg
    zeta = float(stress_ratio(theta))
    bulk_value = 1.0 / (params.gamma * zeta)
    hstop = float(hstop_exact(theta, params))
    rows = {k: [] for k in ("theta_deg", "H", "y", "y_over_H", "Delta", "T", "strain_rate",
                            "omega", "u")}
    checks, values, features = [], {}, {}
    for H in settings.profile_heights:
        prof = solve_steady(theta, H, params, settings.steady_N, "Fig. 1(a–c)",
                             settings.steady_max_iter)
        y, Delta = prof.y, prof.Delta
        rise, half = base_rise(y, Delta, bulk_value, params.ell)
        bump = find_bump(y, Delta, H)
        top = top_exponent(y, Delta, H)
        features[H] = {"rise": rise, "half_ell": half, "bump": bump, "top_exponent": top}
        checks.append(at_least(f"H = {H:g}: Δ rises near the base, Δ(0)γζ − 1", rise,
                               FEATURE_TOL))
        checks.append(at_least(f"H = {H:g}: small bump below the surface, "
                               "Δ_bump/Δ_valley − 1 (0 if none)",
                               bump["height"] if bump else 0.0, FEATURE_TOL))
        checks.append(within(f"H = {H:g}: Δ vanishes at the top as (H − y)^e: e",
                             top, 0.5, TOP_EXPONENT_TOL))
        values[f"H = {H:g} (H/H_stop = {H / hstop:.3g}): Δ(0)"] = float(Delta[0])
        values[f"H = {H:g}: rise half-height (ℓ)"] = half
        if bump:
            values[f"H = {H:g}: bump at (H − y)/ℓ"] = (H - bump["y"]) / params.ell
            values[f"H = {H:g}: bump Δ_bump/Δ_valley − 1"] = bump["height"]
        for key, value in (("theta_deg", np.full_like(y, theta)), ("H", np.full_like(y, H)),
                           ("y", y), ("y_over_H", y / H), ("Delta", Delta), ("T", prof.T),
                           ("strain_rate", prof.strain_rate), ("omega", prof.omega),
                           ("u", prof.u)):
            rows[key].extend(value.tolist())
    no_bump = [H for H, f in features.items() if f["bump"] is None]
    notes = [f"Bulk value of Δ (local solution): 1/(γζ) = {bulk_value:.6g}; "
             f"H_stop(θ = {theta:g}°) = {hstop:.6g}."]
    for h in no_bump:
        half = features[h]["half_ell"]
        notes.append(
            f"No bump at H = {h:g} ({h / hstop:.2g} H_stop): Δ has no interior maximum in "
            f"the upper half of the layer; the base rise of Δ falls to half its excess at "
            f"{half:.3g} ℓ from the base, {half * params.ell / h:.0%} of this layer.")
    heights = ", ".join(f"{h:g}" for h in settings.profile_heights)
    st = Statement(
        key="fig1_profiles",
        title=f"Fig. 1(a–c): nonlocal profiles at θ = {theta:g}°, H = {heights}",
        source=f"{PAPER}, Fig. 1(a–c) and text",
        claim=("“The main effects of spatial interaction appear at the boundaries, "
               "resulting in an increase of Δ close to the bottom, while Δ vanishes at the "
               "very top (after a small bump due to the convexity of √(H − y) near "
               "y = H).”"),
        computed=(f"The nonlocal steady profiles (stzgran.solvers.steady, {prof.mesh_kind} "
                  f"mesh of {prof.N} intervals) at θ = {theta:g}° for H = "
                  f"{', '.join(f'{h:g}' for h in settings.profile_heights)}; from the "
                  "numbers: the rise of Δ(0) over the bulk value 1/(γζ), the last interior "
                  "maximum of Δ in the upper half (the bump) over the valley below it, and "
                  "the exponent with which Δ → 0 at the surface."),
        method="nonlocal steady solver; features detected on the nodal values",
        checks=checks, values=values, table=rows,
        settings={"theta_deg": theta, "heights": list(settings.profile_heights),
                  "N": prof.N, "mesh": prof.mesh_kind,
                  "feature_tol": FEATURE_TOL, "top_exponent_tol": TOP_EXPONENT_TOL,
                  "top_nodes": TOP_NODES},
        notes=notes,
    )
    no_rise = [H for H, f in features.items() if not f["rise"] >= FEATURE_TOL]
    tops = [f["top_exponent"] for f in features.values()]
    found = ["Δ rises at the base " + ("at every H" if not no_rise else
                                        "except at H = " + ", ".join(f"{h:g}" for h in no_rise)),
             "bump below the surface " + ("at every H" if not no_bump else
                                           "missing at H = " + ", ".join(f"{h:g}" for h in no_bump)),
             f"Δ → 0 at the top as (H − y)^e, e = {min(tops):.2f}–{max(tops):.2f}"]
    title = (f"Fig. 1(a–c): nonlocal steady profiles at θ = {theta:g}°, H = {heights} "
             f"(H_stop = {hstop:.3g}): {'; '.join(found)}: {st.verdict_phrase()}")
    caption = (f"(a) Δ, (b) T, (c) u against y/H; one colour and line style per H; black "
               f"rings: the bumps detected (last interior maximum of Δ in the upper half, "
               f"counted when {FEATURE_TOL:g} or more above the valley below it); dashed: "
               f"the local bulk value 1/(γζ) = {bulk_value:.4g}. Units: ρg = 1, lengths in "
               f"ℓ's unit, E0 = {params.E0:g}, α = {params.alpha:g}.")
    bumps = {H: f["bump"] for H, f in features.items() if f["bump"]}
    return st.with_figure("fig1_profiles", title, caption, {
        "bump_heights": list(bumps), "bump_y": [b["y"] for b in bumps.values()],
        "bump_Delta": [b["Delta"] for b in bumps.values()], "bulk_value": bulk_value,
        "E0": params.E0, "alpha": params.alpha})
