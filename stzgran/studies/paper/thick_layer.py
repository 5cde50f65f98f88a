"""Thick layer (H ≫ ℓ): T linear in depth, u ∝ H^{3/2} − (H − y)^{3/2}, u(H) ∝ H^{3/2}.

The paper's local laws are the H ≫ ℓ limit of the nonlocal problem, so each is judged as
a limit on the nonlocal steady solution as H grows.
"""

from __future__ import annotations

import numpy as np

from stzgran.discretisation.mesh import trapezoid_weights
from stzgran.model.stz import local_profile
from stzgran.parameters import STZParameters
from stzgran.regression import power_law_fit
from stzgran.studies.paper._common import PAPER, solve_steady
from stzgran.studies.paper.settings import PaperSettings
from stzgran.studies.records import Statement, at_most, within

#: The bulk of a layer, where the H ≫ ℓ limit is judged: H/4 < y < 3H/4, away from the
#: ℓ-wide base layer and the surface layer by many ℓ once H ≫ ℓ.
BULK = (0.25, 0.75)
#: T linear in the bulk: largest |T − line|/T there, at the largest height. Measured
#: 1.5e-6 at H = 640 and falling as H^-2; 1e-4 still calls a visibly curved T nonlinear.
THICK_T_BULK_TOL = 1e-4
#: Boundary layers of fixed width ~ℓ make the whole-layer deviations from the thick-layer
#: laws fall like ℓ/H. A decay exponent at most this (measured −0.95 to −0.97 over the
#: three largest heights) says they do vanish in the limit.
THICK_DECAY_EXPONENT = -0.8
#: Exponent of u(H) extrapolated to H → ∞: local exponents e(H) = d ln u(H)/d ln H are
#: fitted as e∞ + c/H over the three largest pairs. Measured e∞ = 1.49965 (1.49983 from
#: two pairs: that difference, 2e-4, is the extrapolation's own uncertainty).
THICK_EXPONENT_TOL = 5e-3


def _decay_exponent(heights, deviations) -> float:
    """Slope of log(deviation) against log H over the three largest heights."""
    return power_law_fit(heights[-3:], deviations[-3:]).exponent


def statement_thick_layer(params: STZParameters, settings: PaperSettings) -> Statement:
    """Thick layer (H ≫ ℓ): T linear in depth, u ∝ H^{3/2} − (H − y)^{3/2}, u(H) ∝ H^{3/2},
    judged on the nonlocal steady solution as H grows."""
    theta = settings.thick_theta_deg
    heights = np.asarray(settings.thick_heights, dtype=float)
    rows = {k: [] for k in ("H", "y", "y_over_H", "T", "strain_rate", "u",
                            "u_shape_reference")}
    bulk_dev, t_dev, u_dev, u_top, base_ratio = [], [], [], [], []
    for H in heights:
        prof = solve_steady(theta, H, params, settings.steady_N, "thick layer",
                             settings.steady_max_iter)
        y, depth = prof.y, H - prof.y
        base_ratio.append(float(prof.T[0] / local_profile(theta, H, y[:1], params).T[0]))
        w = trapezoid_weights(y)
        # Straight line in depth, least squares weighted by dy (the mesh is not uniform).
        line = np.polyfit(depth, prof.T, 1, w=np.sqrt(w))
        t_dev.append(float(np.sum(w * np.abs(prof.T - np.polyval(line, depth)))
                           / np.sum(w * prof.T)))
        bulk = (y > BULK[0] * H) & (y < BULK[1] * H)
        bline = np.polyfit(depth[bulk], prof.T[bulk], 1)
        bulk_dev.append(float(np.max(np.abs(prof.T[bulk] - np.polyval(bline, depth[bulk]))
                                     / prof.T[bulk])))
        shape = 1.0 - (1.0 - y / H) ** 1.5
        u_dev.append(float(np.max(np.abs(prof.u / prof.u[-1] - shape))))
        u_top.append(float(prof.u[-1]))
        for key, value in (("H", np.full_like(y, H)), ("y", y), ("y_over_H", y / H),
                           ("T", prof.T), ("strain_rate", prof.strain_rate), ("u", prof.u),
                           ("u_shape_reference", shape)):
            rows[key].extend(value.tolist())
    u_top = np.asarray(u_top)
    local_exp = np.diff(np.log(u_top)) / np.diff(np.log(heights))
    mid = np.sqrt(heights[1:] * heights[:-1])
    # e(H) = e∞ + c/H over the three largest pairs (least squares).
    design = np.column_stack([np.ones(3), 1.0 / mid[-3:]])
    e_inf = float(np.linalg.lstsq(design, local_exp[-3:], rcond=None)[0][0])
    fit_all = power_law_fit(heights, u_top)
    t_decay = _decay_exponent(heights, t_dev)
    u_decay = _decay_exponent(heights, u_dev)
    hmax = heights[-1]
    checks = [
        at_most(f"T linear in the bulk ({BULK[0]:g}H < y < {BULK[1]:g}H) at H = {hmax:g}: "
                "max |T − line|/T", bulk_dev[-1], THICK_T_BULK_TOL),
        at_most("whole-layer deviation of T from a line (∫|T − line| dy/∫T dy) decays "
                "with H: exponent", t_decay, THICK_DECAY_EXPONENT),
        at_most("u/u(H) against 1 − (1 − y/H)^{3/2} (max deviation) decays with H: "
                "exponent", u_decay, THICK_DECAY_EXPONENT),
        within("exponent of u(H) in H, extrapolated to H → ∞", e_inf, 1.5,
               THICK_EXPONENT_TOL),
    ]
    values = {f"max |T − line|/T in the bulk, H = {hmax:g}": bulk_dev[-1],
              f"∫|T − line|/∫T, H = {hmax:g}": t_dev[-1],
              f"max |u/u(H) − shape|, H = {hmax:g}": u_dev[-1],
              f"local exponent of u(H) at H ≈ {mid[-1]:.4g}": float(local_exp[-1]),
              "exponent of u(H), extrapolated": e_inf,
              f"exponent of u(H), one power law over H = {heights[0]:g}–{hmax:g}":
                  fit_all.exponent}
    st = Statement(
        key="thick_layer",
        title="Thick layer: T linear in depth, u ∝ H^{3/2} − (H − y)^{3/2}, u(H) ∝ H^{3/2}",
        source=f"{PAPER}, inclined plane, ω = ω0 (H ≫ ℓ)",
        claim=("“Temperature T grows linearly with the depth. After integration over y […] "
               "u(y) = (4/3)(E0 K)^{3/2} √(ρg sin θ)/√α (H^{3/2} − (H − y)^{3/2}). The "
               "linear decrease of T with y, this velocity profile as well as the rheology "
               "u(H) ∝ H^{3/2} agree remarkably well with experimental and numerical "
               "findings” (the local limit H ≫ ℓ)."),
        computed=(f"The NONLOCAL steady problem (stzgran.solvers.steady, Newton, "
                  f"{prof.mesh_kind} mesh of {prof.N} intervals) at θ = {theta:g}° for "
                  f"H = {', '.join(f'{h:g}' for h in heights)} (H/ℓ up to "
                  f"{hmax / params.ell:.0f}). The local laws are the H ≫ ℓ limit, so each "
                  "is judged as a limit: T against a straight line in the bulk and over "
                  "the whole layer, u/u(H) against the paper's shape, and the exponent of "
                  "u(H) from successive heights, extrapolated in 1/H."),
        method="nonlocal steady solver (banded Newton) over increasing H",
        checks=checks, values=values, table=rows,
        settings={"theta_deg": theta, "heights": heights.tolist(), "N": settings.steady_N,
                  "mesh": prof.mesh_kind, "model": prof.method, "bulk": list(BULK)},
        notes=[f"At the base the nonlocal T(0) is {base_ratio[0]:.3g} of the local one at "
               f"H = {heights[0]:g} and {base_ratio[-1]:.3g} at H = {hmax:g}; the whole-layer "
               f"deviations from the local laws fall as H^{t_decay:.2f} (T) and "
               f"H^{u_decay:.2f} (u/u(H)), to {t_dev[-1]:.2g} and {u_dev[-1]:.2g} at "
               f"H = {hmax:g}.",
               f"One power law fitted over all heights gives {fit_all.exponent:.4f}, "
               f"{'above' if fit_all.exponent > e_inf else 'below'} the extrapolated "
               f"{e_inf:.4f}: the finite-H correction to u(H)."],
    )
    t_ok, t_decays, u_decays, e_ok = (c.passed for c in checks)
    found = [f"T {'linear' if t_ok else 'not linear'} in the bulk at H = {hmax:g}",
             f"deviations from the local laws {'decay' if t_decays and u_decays else 'do not all decay'} "
             "with H",
             f"exponent of u(H) → {e_inf:.4f} (claim 3/2)"]
    title = (f"Thick layer at θ = {theta:g}°, nonlocal steady solutions, H = "
             f"{heights[0]:g}–{hmax:g}: {'; '.join(found)}: {st.verdict_phrase()}")
    caption = (f"(a) T/H against depth; (b) u/u(H) with the claimed shape "
               f"1 − (1 − y/H)^3/2 (max deviation {u_dev[-1]:.2g} at H = {hmax:g}); "
               f"(c) u(H) with the claimed H^3/2 drawn through the largest H (one power law "
               f"over all H: {fit_all.exponent:.4f}); (d) local exponents between "
               f"successive H, the claim 3/2 and their extrapolation to H → ∞, "
               f"{e_inf:.5f} (criterion: within {THICK_EXPONENT_TOL:g} of 3/2).")
    return st.with_figure("thick_layer", title, caption, {
        "mid_heights": mid, "local_exponents": local_exp, "e_inf": e_inf,
        "E0": params.E0, "alpha": params.alpha})
