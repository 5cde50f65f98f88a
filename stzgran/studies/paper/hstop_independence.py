"""H_stop does not depend on E0 and α (Fig. 1 caption), checked with the nonlinear
threshold, whose equations contain E0 and α."""

from __future__ import annotations

from stzgran.analysis.features import depth_averaged_velocity
from stzgran.errors import SolverError
from stzgran.thresholds.settings import method_settings
from stzgran.thresholds.sweep import default_intervals, hstop_at
from stzgran.model.stz import hstop_exact
from stzgran.parameters import STZParameters
from stzgran.studies.paper._common import PAPER, solve_steady
from stzgran.studies.paper.settings import PaperSettings
from stzgran.studies.records import Statement, at_least, at_most

#: H_stop for different (E0, α) must agree to this (relative): the scale of the nonlinear
#: method's error estimate at moderate angles (Richardson table plus the predicate's
#: probed rounding noise, stzgran.thresholds.nonlinear); measured spread
#: ≤ 1.2e-10.
INDEPENDENCE_RTOL = 1e-8
#: The (E0, α) changes must really change the flow for an unchanged H_stop to mean
#: anything: the depth-averaged velocity at 1.5 H_stop must vary by at least this factor
#: over the sets (it scales as E0^{3/2}/√α).
VELOCITY_CHANGE_MIN = 10.0


def statement_hstop_independence(params: STZParameters, settings: PaperSettings,
                                 threshold=None) -> Statement:
    """H_stop does not depend on E0 and α, checked with the nonlinear threshold.

    Parameters
    ----------
    threshold : callable, optional
        ``threshold(theta, params) -> (H_stop, relative error estimate)``, the method
        under test (default: ``hstop_at(method="nonlinear")``, the root of
        the steady solver's amplitude b(H), Richardson-extrapolated in N). A test passes
        one that depends on E0 to check that the verdict flips.
    """
    N, rtol = settings.steady_N, settings.independence_rtol
    nonlinear = method_settings("nonlinear", rtol=rtol, N=default_intervals("nonlinear"))
    if threshold is None:
        def threshold(theta, p):
            res = hstop_at(theta, p, method="nonlinear", rtol=rtol)
            if not res.ok:
                raise SolverError(f"nonlinear H_stop at θ = {theta:g}°, E0 = {p.E0:g}, "
                                  f"α = {p.alpha:g}: {res.message}", status=res.status,
                                  iterations=res.evaluations)
            return res.hstop, res.rel_error_estimate
    rows = {k: [] for k in ("theta_deg", "E0", "alpha", "hstop_nonlinear", "hstop_exact",
                            "rel_diff_exact", "rel_error_estimate", "ubar_at_1p5_hstop")}
    spreads, exact_errs, err_ratio, vel_ratio = [], [], [], []
    for theta in settings.independence_thetas_deg:
        ref, ubars = None, []
        for E0, alpha in settings.independence_sets:
            p = params.with_(E0=E0, alpha=alpha)
            h, estimate = threshold(theta, p)
            exact = float(hstop_exact(theta, p))
            ref = h if ref is None else ref
            spreads.append(abs(h / ref - 1.0))
            exact_errs.append(abs(h / exact - 1.0))
            err_ratio.append(abs(h / exact - 1.0) / estimate)
            prof = solve_steady(theta, 1.5 * exact, p, N, "H_stop independence",
                                 settings.steady_max_iter)
            ubars.append(depth_averaged_velocity(prof))
            for key, value in (("theta_deg", theta), ("E0", E0), ("alpha", alpha),
                               ("hstop_nonlinear", h), ("hstop_exact", exact),
                               ("rel_diff_exact", h / exact - 1.0),
                               ("rel_error_estimate", estimate),
                               ("ubar_at_1p5_hstop", ubars[-1])):
                rows[key].append(value)
        vel_ratio.append(max(ubars) / min(ubars))
    sets = ", ".join(f"({e:g}, {a:g})" for e, a in settings.independence_sets)
    checks = [
        at_most("spread of H_stop over (E0, α): max |H_stop/H_stop(first set) − 1|",
                max(spreads), INDEPENDENCE_RTOL),
        at_most("nonlinear H_stop against the exact threshold, in units of the method's "
                "own error estimate: max |H/H_exact − 1|/estimate", max(err_ratio), 1.0),
        at_least("the (E0, α) sets change the flow: min over θ of max/min ū(1.5 H_stop)",
                 min(vel_ratio), VELOCITY_CHANGE_MIN),
    ]
    st = Statement(
        key="hstop_independence",
        title="H_stop does not depend on E0 and α",
        source=f"{PAPER}, Fig. 1 caption",
        claim="“This curve does not depends on parameters E0 and α.”",
        computed=(f"H_stop at θ = {', '.join(f'{t:g}' for t in settings.independence_thetas_deg)}° "
                  f"for (E0, α) = {sets} by the nonlinear method (stzgran.thresholds.sweep, "
                  "method 'nonlinear': bracketing root finder on the amplitude b(H) of the "
                  "steady nonlinear problem, whose equations contain E0 and α, Newton on "
                  f"N = {' and '.join(str(n) for n in nonlinear['richardson_meshes'])} "
                  f"intervals ({nonlinear['mesh']} mesh), Richardson-extrapolated; rtol "
                  f"{rtol:g}); "
                  "the depth-averaged velocity at 1.5 H_stop for each set shows the sets "
                  "do change the flow."),
        method="hstop_at(method='nonlinear') for several (E0, α)",
        checks=checks,
        values={"max spread over (E0, α)": max(spreads),
                "max |H_stop/H_exact − 1|": max(exact_errs),
                "max |H_stop/H_exact − 1| / error estimate": max(err_ratio),
                "min over θ of max/min ū(1.5 H_stop)": min(vel_ratio)},
        table=rows,
        settings={"thetas_deg": list(settings.independence_thetas_deg),
                  "sets_E0_alpha": [list(x) for x in settings.independence_sets],
                  "N_velocity": N, "rtol": rtol, "hstop_method": "nonlinear",
                  "nonlinear_settings": nonlinear},
        notes=["The linear-stability and exact thresholds contain no E0 or α at all, so "
               "they cannot test this claim; the nonlinear amplitude b does (b itself "
               "scales as E0 α^(-1/3)); its root moves by at most "
               f"{max(spreads):.2g} (relative) over the sets."],
    )
    moves = "does not move" if checks[0].passed else "moves"
    flow = "changes" if checks[2].passed else "barely changes"
    title = (f"H_stop over (E0, α) = {sets} at θ = "
             f"{', '.join(f'{t:g}' for t in settings.independence_thetas_deg)}°: it {moves} "
             f"(largest spread {max(spreads):.2g}, criterion ≤ {INDEPENDENCE_RTOL:g}), "
             f"while the flow {flow} (ū at 1.5 H_stop varies ×{min(vel_ratio):.3g} or more): "
             f"{st.verdict_phrase()}")
    caption = ("Left: H_stop by the nonlinear method relative to the exact threshold, one "
               "marker per (E0, α) set (unordered categories, not joined), error bars: the "
               "method's own error estimate; legend: the spread at each angle. Right: ū at "
               "H = 1.5 H_stop for the same sets (log scale). ρg = 1, lengths in ℓ's unit.")
    return st.with_figure("hstop_independence", title, caption)
