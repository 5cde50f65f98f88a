"""Every result of Lemaître (2002), recomputed and judged; and Pouliquen's flow rule.

Each ``statement_*`` function below takes the model's parameters and the study's
settings, computes what the paper states by a method *independent* of the formula the paper
gives wherever one exists (integrating the time-dependent equations rather than evaluating
the closed-form steady state, solving the nonlocal problem rather than the local one,
using a numerical H_stop method rather than the exact threshold), and returns a
:class:`~stzgran.studies.records.Statement` whose verdict follows from its checks.

:func:`run_paper` runs them all; :func:`write_paper` writes, inside one
:class:`~stzgran.io.output.OutputSet`, one CSV + PNG + JSON sidecar per statement, the
overview ``paper.csv``, ``summary.md`` (generated from the records) and ``paper.json``.

Units: ρg = 1 and ρ = 1, so g = 1 wherever √(gH) appears; lengths in the unit of ℓ
(bead diameters with the paper's ℓ = 0.99); angles in degrees.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from stzgran.discretisation.mesh import trapezoid_weights
from stzgran.solvers.steady import MAX_NEWTON_ITER
from stzgran.parameters import STZParameters
from stzgran.studies.records import (AGREES, Statement, at_least, at_most,
                                     render_summary, within)

#: The paper's citation, used in every claim's source.
PAPER = "Lemaître, PRL 89, 064303 (2002)"


# --------------------------------------------------------------------------- settings

@dataclass(frozen=True)
class PaperSettings:
    """Grids and horizons of the study. :func:`paper_settings` gives the two presets.

    Attributes
    ----------
    quick : bool
        Reduced version (fewer angles, heights and stresses), for tests.
    coulomb_margins_deg : tuple of float
        The shear cell is integrated at θ = Φ ± each margin.
    coulomb_t_end : float
        Horizon of those integrations (σ = 1 units).
    bagnold_thetas_deg : tuple of float
        Angles (ζ = tan θ) of the Bagnold runs.
    bagnold_sigmas : tuple of float
        Shear stresses of the Bagnold runs.
    bagnold_t_end : float
        Horizon at σ = 1; at σ it is scaled by 1/√σ (the model's time scales with 1/√σ).
    thick_theta_deg : float
        Angle of the thick-layer study.
    thick_heights : tuple of float
        Heights (≫ ℓ) of the thick-layer study, increasing.
    steady_N : int
        Mesh intervals of every nonlocal steady solve (composite mesh). From 1000 to
        4000 intervals ū changes by ≤ 1.6e-5, β by ≤ 1e-6, the sizes of Δ's features by
        < 1 % and no verdict changes (docs/paper.md).
    steady_max_iter : int
        Newton iteration cap of those solves (a solve that reaches it stops the study).
    profile_theta_deg : float
        Angle of Fig. 1(a–c).
    profile_heights : tuple of float
        Heights of Fig. 1(a–c).
    hstop_thetas_deg : tuple of float
        Angles of the H_stop(θ) curve (those ≤ Φ are dropped).
    independence_thetas_deg : tuple of float
        Angles at which H_stop is computed for several (E0, α).
    independence_sets : tuple of (float, float)
        The (E0, α) pairs.
    independence_rtol : float
        Relative tolerance of the H_stop root finder there.
    flow_thetas_deg : tuple of float
        Angles of the flow-rule grid.
    flow_ratios : tuple of float
        Heights of the flow-rule grid, as H/H_stop(θ) (all > 1).
    scaling_E0, scaling_alpha : tuple of float
        Values of E0 (at α = 1) and of α (at E0 = 1) of the velocity-scale study.
    """

    quick: bool = False
    coulomb_margins_deg: tuple = (1.0, 0.25, 0.1)
    coulomb_t_end: float = 1e7
    bagnold_thetas_deg: tuple = (20.0, 24.0, 30.0)
    bagnold_sigmas: tuple = tuple(np.geomspace(0.1, 10.0, 9).tolist())
    bagnold_t_end: float = 1e4
    thick_theta_deg: float = 24.0
    thick_heights: tuple = (20.0, 40.0, 80.0, 160.0, 320.0, 640.0)
    steady_N: int = 1000
    steady_max_iter: int = MAX_NEWTON_ITER
    profile_theta_deg: float = 24.0
    profile_heights: tuple = (5.0, 10.0, 20.0, 40.0)
    hstop_thetas_deg: tuple = tuple(np.arange(18.0, 32.001, 0.25).tolist())
    independence_thetas_deg: tuple = (21.0, 24.0, 30.0)
    independence_sets: tuple = ((1.0, 1.0), (0.1, 1.0), (10.0, 1.0), (1.0, 0.1),
                                (1.0, 10.0), (5.0, 0.2))
    independence_rtol: float = 1e-10
    flow_thetas_deg: tuple = (20.0, 21.0, 22.0, 24.0, 26.0, 28.0, 30.0)
    flow_ratios: tuple = (1.1, 1.25, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0)
    scaling_E0: tuple = (0.5, 1.0, 2.0, 4.0)
    scaling_alpha: tuple = (0.25, 1.0, 4.0)

    def to_dict(self) -> dict:
        return asdict(self)


def paper_settings(quick: bool = False) -> PaperSettings:
    """The full study, or the reduced one (``quick``) used by the tests."""
    if not quick:
        return PaperSettings()
    return PaperSettings(quick=True, coulomb_margins_deg=(1.0,), coulomb_t_end=1e6,
                         bagnold_thetas_deg=(24.0,), bagnold_sigmas=(0.1, 1.0, 10.0),
                         thick_heights=(40.0, 80.0, 160.0, 320.0),
                         hstop_thetas_deg=tuple(np.arange(18.0, 32.001, 1.0).tolist()),
                         independence_thetas_deg=(24.0,),
                         independence_sets=((1.0, 1.0), (10.0, 1.0), (1.0, 10.0)),
                         independence_rtol=1e-8,
                         flow_thetas_deg=(21.0, 24.0, 28.0), flow_ratios=(1.5, 3.0, 8.0),
                         scaling_E0=(1.0, 4.0), scaling_alpha=(1.0, 4.0))


# --------------------------------------------------------------------------- shear cell

#: Plateau criterion: |d ln ε̇ / d ln t| over the last decade of a run. A flowing cell
#: relaxes exponentially, so at the end of the run this is at round-off (measured ≤ 1e-12
#: with rtol = 1e-10); an arrested one decays algebraically (slope well below 0).
PLATEAU_SLOPE_TOL = 1e-6
#: Flowing-branch criterion: |γ ζ Δ − 1| at the end of a flowing run (Δ = 1/(γζ) on the
#: branch; measured ≤ 1e-15).
BRANCH_TOL = 1e-6
#: Arrest criteria: ε̇ has fallen below this fraction of its largest value in the run,
#: and T decays algebraically with a log-log slope at most ARREST_SLOPE over the last
#: decade, i.e. it is not levelling off at a flowing state. Once ε̇ is negligible,
#: T' = σ ε̇ − α T^{3/2} ≈ −α T^{3/2}, so T → 4/(α t)²: slope −2 (measured −2.00).
ARREST_RATE_FRACTION = 1e-6
ARREST_SLOPE = -1.0


def _side_phrase(outcomes, side, ok_words, bad_words, angle="Φ"):
    """``ok_words`` if every margin on ``side`` passed, else ``bad_words`` and where."""
    sign = "+" if side == "above" else "−"
    bad = [m for (s, m), ok in outcomes.items() if s == side and not ok]
    if not bad:
        return ok_words
    return f"{bad_words} at {angle} {sign} " + ", ".join(f"{m:g}°" for m in bad)


def statement_coulomb(params: STZParameters, settings: PaperSettings,
                      phi_deg: float | None = None) -> Statement:
    """The Coulomb criterion: the uniform cell flows above Φ and arrests below it.

    Parameters
    ----------
    phi_deg : float, optional
        The angle whose claim is tested (default: Φ of the paper's equation, from
        :func:`stzgran.model.stz.coulomb_angle`). A test passes a wrong angle to check that
        the verdict flips.
    """
    from stzgran.plotting.paper import plot_coulomb
    from stzgran.solvers.shear_cell import (GENERIC_INITIAL_STATE,
                                                       integrate_shear_cell, loglog_slope)
    from stzgran.model.stz import coulomb_angle, stress_ratio

    phi_eq = coulomb_angle(params)
    phi = phi_eq if phi_deg is None else float(phi_deg)
    t_end = settings.coulomb_t_end
    checks, columns = [], {k: [] for k in (
        "side", "margin_deg", "theta_deg", "t", "Delta", "Lambda", "T", "strain_rate")}
    outcomes, decay, run = {}, [], None
    for margin in settings.coulomb_margins_deg:
        for side, sign in (("above", 1.0), ("below", -1.0)):
            theta = phi + sign * margin
            run = integrate_shear_cell(theta, 1.0, params, t_end)
            n = run.t.size
            for key, value in (("side", [side] * n), ("margin_deg", [margin] * n),
                               ("theta_deg", [theta] * n), ("t", run.t),
                               ("Delta", run.Delta), ("Lambda", run.Lambda), ("T", run.T),
                               ("strain_rate", run.strain_rate)):
                columns[key].extend(np.asarray(value).tolist())
            label = f"θ = Φ {'+' if sign > 0 else '−'} {margin:g}°"
            zeta = float(stress_ratio(theta))
            if side == "above":
                slope = loglog_slope(run.t, run.strain_rate, t_end / 10)
                new = [within(f"{label}: flows (d ln ε̇/d ln t, last decade)",
                              slope, 0.0, PLATEAU_SLOPE_TOL),
                       within(f"{label}: on the flowing branch (γζΔ − 1 at t_end)",
                              params.gamma * zeta * run.Delta[-1] - 1.0, 0.0, BRANCH_TOL)]
            else:
                fraction = abs(run.strain_rate[-1]) / np.max(np.abs(run.strain_rate))
                t_slope = loglog_slope(run.t, run.T, t_end / 10)
                new = [at_most(f"{label}: arrests (ε̇(t_end)/max ε̇)", fraction,
                               ARREST_RATE_FRACTION),
                       at_most(f"{label}: T decays algebraically (d ln T/d ln t, "
                               "last decade)", t_slope, ARREST_SLOPE)]
                lock = run.Delta[-1] / (run.Lambda[-1] * math.tanh(params.mu * zeta)) - 1.0
                decay.append((margin, t_slope, loglog_slope(run.t, run.strain_rate,
                                                            t_end / 10),
                              float(run.Lambda[-1]), float(lock)))
            checks += new
            outcomes[(side, margin)] = all(c.passed for c in new)
    Delta0, Lambda0, T0 = GENERIC_INITIAL_STATE
    margins = ", ".join(f"{m:g}" for m in settings.coulomb_margins_deg)
    tested = "" if phi_deg is None else f" around the tested angle {phi:.6f}°"
    notes = [f"Below Φ, at Φ − {m:g}°, the run ends with Λ = {lam:.3g} and "
             f"Δ/(Λ tanh μζ) − 1 = {lock:.2g} (ε̇ = 0 where Δ = Λ tanh μζ); over the last "
             f"decade T ~ t^{ts:.3f} and |ε̇| ~ t^{rs:.3f} (measured log-log slopes)."
             for m, ts, rs, lam, lock in decay]
    st = Statement(
        key="coulomb",
        title="Shear cell: Coulomb criterion of yield",
        source=f"{PAPER}, shear cell",
        claim=("“In the flowing regime, the dynamics of rearrangements […] is stable so "
               "long as tanh(μζ) > Δ. This condition is equivalent to ζ > tan Φ, where Φ "
               "is the solution of tanh(μ tan Φ) = 1/(γ tan Φ). It is a Coulomb criterion "
               "of yield with limit angle Φ.”"),
        computed=(f"Φ from the paper's equation by a bracketing root finder "
                  f"(Φ = {phi_eq:.6f}°); then the time-dependent uniform-cell equations "
                  f"(Δ, Λ, T; ω = ζ|ε̇|) integrated with {run.integrator} (rtol "
                  f"{run.rtol:g}, atol {run.atol:g}) from the generic state Δ = "
                  f"{Delta0:g}, Λ = {Lambda0:g}, T = {T0:g}·σ at σ = 1, to t = {t_end:g}, "
                  f"at θ = Φ ± {margins}°{tested}. The criterion is judged from where the "
                  "trajectories end, not from the closed-form steady state."),
        method=f"closed-form root + {run.integrator} integration of the uniform-cell ODEs",
        checks=checks,
        values={"Φ from tanh(μ tan Φ) = 1/(γ tan Φ) (°)": phi_eq,
                "angle tested (°)": phi},
        table=columns, plot=plot_coulomb, data={"phi_deg": phi},
        settings={"margins_deg": list(settings.coulomb_margins_deg), "t_end": t_end,
                  "sigma": 1.0, "integrator": run.integrator, "rtol": run.rtol,
                  "atol": run.atol,
                  "initial_state": {"Delta": Delta0, "Lambda": Lambda0, "T_over_sigma": T0}},
        notes=notes,
    )
    which = "Φ" if phi_deg is None else "the tested angle"
    above = _side_phrase(outcomes, "above", f"flows above {which}",
                         "does not settle on the flowing branch", which)
    below = _side_phrase(outcomes, "below", "arrests algebraically below",
                         "does not arrest algebraically", which)
    title = (f"Uniform shear cell from a generic state, θ = {which} ± {margins}° "
             f"({which} = {phi:.4f}°): {above}, {below}: {st.verdict_phrase()}")
    caption = (f"|ε̇|(t) (left) and T(t) (right), log-log, at σ = 1 from Δ = {Delta0:g}, "
               f"Λ = {Lambda0:g}, T = {T0:g}·σ; solid: θ above {which}, dashed: below. "
               + " ".join(f"At {which} − {m:g}°: T ~ t^{ts:.2f} over the last decade."
                          for m, ts, _, _, _ in decay)
               + f" Φ of the paper's equation: {phi_eq:.4f}°.")
    return st.with_figure(title, caption)


#: Exponent tolerance for Bagnold's scaling. The steady values come from integrations at
#: rtol 1e-10 and agree with each other to ~1e-10, so a fitted exponent is exact to ~1e-9;
#: 1e-6 leaves three decades of margin yet fails any real departure from the law.
BAGNOLD_EXPONENT_TOL = 1e-6


def statement_bagnold(params: STZParameters, settings: PaperSettings) -> Statement:
    """Bagnold's scaling: steady T ∝ σ and ε̇ ∝ √σ, measured from integrated steady states."""
    from stzgran.plotting.paper import plot_bagnold
    from stzgran.regression import power_law_fit
    from stzgran.solvers.shear_cell import integrate_shear_cell, loglog_slope

    rows = {k: [] for k in ("theta_deg", "sigma", "t_end", "T", "strain_rate",
                            "plateau_slope")}
    checks, fits, values, run = [], {}, {}, None
    for theta in settings.bagnold_thetas_deg:
        for sigma in settings.bagnold_sigmas:
            # The equations are invariant under σ → σ/F0, t → t √F0: time runs as 1/√σ.
            t_end = max(settings.bagnold_t_end / math.sqrt(sigma), 10.0)
            run = integrate_shear_cell(theta, sigma, params, t_end, n_out=60)
            end = run.final()
            rows["theta_deg"].append(theta)
            rows["sigma"].append(sigma)
            rows["t_end"].append(t_end)
            rows["T"].append(end["T"])
            rows["strain_rate"].append(end["strain_rate"])
            rows["plateau_slope"].append(loglog_slope(run.t, run.strain_rate, t_end / 10))
        sel = np.asarray(rows["theta_deg"]) == theta
        sig = np.asarray(rows["sigma"])[sel]
        fit_rate = power_law_fit(sig, np.asarray(rows["strain_rate"])[sel])
        fit_T = power_law_fit(sig, np.asarray(rows["T"])[sel])
        fits[theta] = (fit_rate, fit_T)
        plateau = float(np.max(np.abs(np.asarray(rows["plateau_slope"])[sel])))
        checks.append(within(f"θ = {theta:g}°: steady (max |d ln ε̇/d ln t|, last decade)",
                             plateau, 0.0, PLATEAU_SLOPE_TOL))
        checks.append(within(f"θ = {theta:g}°: exponent of ε̇ in σ", fit_rate.exponent, 0.5,
                             BAGNOLD_EXPONENT_TOL))
        checks.append(within(f"θ = {theta:g}°: exponent of T in σ", fit_T.exponent, 1.0,
                             BAGNOLD_EXPONENT_TOL))
        values[f"θ = {theta:g}°: exponent of ε̇ (− 0.5)"] = fit_rate.exponent - 0.5
        values[f"θ = {theta:g}°: exponent of T (− 1)"] = fit_T.exponent - 1.0
        values[f"θ = {theta:g}°: n in σ ∝ ε̇^n (Bagnold: 2)"] = 1.0 / fit_rate.exponent
    sig = settings.bagnold_sigmas
    st = Statement(
        key="bagnold",
        title="Shear cell: Bagnold scaling",
        source=f"{PAPER}, shear cell, eqs. for T and ε̇",
        claim=("“In the flowing regime, the stationary value of the temperature verifies "
               "T = σ E0 K(ζ)/α […], whence ε̇ = (E0 K(ζ))^{3/2} √σ/√α, which accounts for "
               "Bagnold's scaling” (σ ∝ ε̇²)."),
        computed=(f"The uniform-cell equations integrated ({run.integrator}, rtol "
                  f"{run.rtol:g}) from a generic state to their steady state at θ = "
                  f"{', '.join(f'{t:g}' for t in settings.bagnold_thetas_deg)}° for "
                  f"{len(sig)} stresses σ from {min(sig):g} to {max(sig):g}; exponents "
                  "of ε̇ and T in σ fitted by least squares on the logarithms."),
        method=f"{run.integrator} integration to steady state + log-log least squares",
        checks=checks, values=values, table=rows, plot=plot_bagnold,
        data={"fits": fits},
        settings={"thetas_deg": list(settings.bagnold_thetas_deg), "sigmas": list(sig),
                  "t_end_at_sigma_1": settings.bagnold_t_end, "integrator": run.integrator,
                  "rtol": run.rtol, "atol": run.atol},
        notes=["The exponents are measured from the integrated steady states; the closed "
               "form is not used. Bagnold's σ ∝ ε̇² is the same statement as ε̇ ∝ √σ."],
    )
    rate_exp = [f[0].exponent for f in fits.values()]
    T_exp = [f[1].exponent for f in fits.values()]
    unsteady = [c.name.split(":")[0] for c in checks if "steady" in c.name and not c.passed]
    title = (f"Bagnold scaling from integrated steady states at θ = "
             f"{', '.join(f'{t:g}' for t in settings.bagnold_thetas_deg)}°: fitted "
             f"ε̇ ∝ σ^{_span(rate_exp)}, T ∝ σ^{_span(T_exp)} (claim σ^0.5 and σ^1)"
             + (f"; not steady at {', '.join(unsteady)}" if unsteady else "")
             + f": {st.verdict_phrase()}")
    caption = (f"Markers: steady ε̇ (left) and T (right) at the end of each run, {len(sig)} "
               f"stresses σ = {min(sig):g}–{max(sig):g}; lines: power laws fitted by least "
               f"squares on the logarithms (exponents in the legend). An exponent passes "
               f"within {BAGNOLD_EXPONENT_TOL:g} of the claim.")
    return st.with_figure(title, caption)


def _span(values, digits: int = 7) -> str:
    """One number if the values agree to ``digits`` decimals, else "min–max"."""
    lo, hi = f"{min(values):.{digits}f}", f"{max(values):.{digits}f}"
    return lo if lo == hi else f"{lo}–{hi}"


# --------------------------------------------------------------------------- thick layer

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


def _solve_steady(theta, H, params, N, label, max_iter):
    """One nonlocal steady profile; a solver failure stops the study (SolverError)."""
    from stzgran.errors import SolverError
    from stzgran.solvers.steady import steady_profile

    prof = steady_profile(theta, H, params, N=N, model="nonlocal", max_iter=max_iter)
    if prof.status != "converged":
        raise SolverError(f"{label}: steady solve at θ = {theta:g}°, H = {H:g} did not "
                          f"give a flowing state: {prof.message}", status=prof.status,
                          iterations=prof.iterations, residual=prof.residual)
    return prof


def _decay_exponent(heights, deviations) -> float:
    """Slope of log(deviation) against log H over the three largest heights."""
    from stzgran.regression import power_law_fit

    return power_law_fit(heights[-3:], deviations[-3:]).exponent


def statement_thick_layer(params: STZParameters, settings: PaperSettings) -> Statement:
    """Thick layer (H ≫ ℓ): T linear in depth, u ∝ H^{3/2} − (H − y)^{3/2}, u(H) ∝ H^{3/2},
    judged on the nonlocal steady solution as H grows."""
    from stzgran.plotting.paper import plot_thick_layer
    from stzgran.regression import power_law_fit
    from stzgran.model.stz import local_profile

    theta = settings.thick_theta_deg
    heights = np.asarray(settings.thick_heights, dtype=float)
    rows = {k: [] for k in ("H", "y", "y_over_H", "T", "strain_rate", "u",
                            "u_shape_reference")}
    bulk_dev, t_dev, u_dev, u_top, base_ratio = [], [], [], [], []
    for H in heights:
        prof = _solve_steady(theta, H, params, settings.steady_N, "thick layer",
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
        checks=checks, values=values, table=rows, plot=plot_thick_layer,
        data={"fit": fit_all, "theta_deg": theta, "local_exponents": local_exp,
              "params": params,
              "mid_heights": mid, "e_inf": e_inf},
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
    return st.with_figure(title, caption)


# --------------------------------------------------------------------------- flow rule

@dataclass(frozen=True)
class FlowRuleFit:
    """Pouliquen's flow rule ū/√(gH) = β H/H_stop(θ) fitted to a set of steady flows.

    Attributes
    ----------
    beta, beta_se : float
        Least-squares β of y = β x through the origin (x = H/H_stop, y = ū/√(gH)) over all
        flows, and its standard error.
    relative_scatter : float
        RMS of y/(β x) − 1 over all flows: how far the flows are from collapsing on one
        line (0 for a perfect collapse).
    max_relative_deviation : float
        Largest |y/(β x) − 1|.
    thetas : tuple of float
        The angles, sorted.
    beta_by_theta, scatter_by_theta : tuple of float
        β fitted at each angle alone, and the RMS of y/(β x) − 1 of that angle's flows
        about the *global* line.
    own_scatter_by_theta : tuple of float
        RMS of y/(β_θ x) − 1 of each angle's flows about their own line: whether ū/√(gH)
        is proportional to H at a fixed angle at all.
    beta_spread : float
        (max − min)/β of the per-angle β: the angle dependence a collapse would remove.
    n : int
        Number of flows.
    """

    beta: float
    beta_se: float
    relative_scatter: float
    max_relative_deviation: float
    thetas: tuple
    beta_by_theta: tuple
    scatter_by_theta: tuple
    own_scatter_by_theta: tuple
    beta_spread: float
    n: int


def flow_rule_fit(theta_deg, H, mean_velocity, hstop, g: float = 1.0) -> FlowRuleFit:
    """Fit β in ū/√(gH) = β H/H_stop(θ), overall and per angle.

    Parameters
    ----------
    theta_deg, H, mean_velocity, hstop : array_like, shape (n,)
        One entry per steady flow: angle (degrees), height, depth-averaged velocity ū,
        and H_stop at that angle (H > H_stop).
    g : float
        Gravity in the model's units (ρg = 1 with ρ = 1 gives g = 1).
    """
    from stzgran.regression import proportional_fit

    theta = np.asarray(theta_deg, dtype=float)
    H = np.asarray(H, dtype=float)
    x = H / np.asarray(hstop, dtype=float)
    y = np.asarray(mean_velocity, dtype=float) / np.sqrt(g * H)
    fit = proportional_fit(x, y)
    thetas = tuple(sorted(set(theta.tolist())))
    per_beta, per_scatter, own_scatter = [], [], []
    for th in thetas:
        sel = theta == th
        beta_th = float(np.sum(x[sel] * y[sel]) / np.sum(x[sel] ** 2))
        per_beta.append(beta_th)
        rel = y[sel] / (fit.beta * x[sel]) - 1.0
        per_scatter.append(float(np.sqrt(np.mean(rel ** 2))))
        own = y[sel] / (beta_th * x[sel]) - 1.0
        own_scatter.append(float(np.sqrt(np.mean(own ** 2))))
    spread = (max(per_beta) - min(per_beta)) / fit.beta
    return FlowRuleFit(fit.beta, fit.beta_se, fit.relative_scatter,
                       fit.max_relative_deviation, thetas, tuple(per_beta),
                       tuple(per_scatter), tuple(own_scatter), float(spread), fit.n)


# --------------------------------------------------------------------------- Fig. 1

#: Smallest relative size of a feature of Δ counted as present (the rise at the base
#: over the bulk value 1/(γζ), the bump over the valley below it). The profiles'
#: discretisation error is ~1e-6 relative at N = 1000 (they change by less between
#: N = 1000 and 4000), so 1e-3 is far above it and far below the features found (≥ 2 %).
FEATURE_TOL = 1e-3
#: Δ vanishes at the surface as √(H − y) (ε̇ ∝ √(H − y), ω finite): the local exponent of
#: Δ in H − y over the last interior nodes, within this of 1/2 (measured 0.46–0.49; the
#: √ regime is reached only where Δ ≪ tanh(μζ), within ~1e-4 of the surface).
TOP_EXPONENT_TOL = 0.1
#: Interior nodes used for that exponent.
TOP_NODES = 3


def find_bump(y, Delta, H):
    """The bump of Δ below the free surface, if any.

    Returns the last interior local maximum of Δ in the upper half of the layer and the
    minimum of Δ below it (the valley between the base rise and the bump).

    Parameters
    ----------
    y, Delta : ndarray, shape (n,)
        Nodes and Δ there (Δ(H) = 0).
    H : float
        Layer height.

    Returns
    -------
    dict or None
        ``{"y": y_bump, "Delta": Δ_bump, "valley_y": ..., "valley": Δ_valley,
        "height": Δ_bump/Δ_valley − 1}``, or None when Δ has no interior maximum in
        y > H/2 (it then decreases monotonically to 0).
    """
    inner = np.arange(1, y.size - 1)
    is_max = (Delta[inner] >= Delta[inner - 1]) & (Delta[inner] > Delta[inner + 1]) \
        & (y[inner] > 0.5 * H)
    if not np.any(is_max):
        return None
    i = int(inner[is_max][-1])
    j = int(np.argmin(Delta[1:i])) + 1
    return {"y": float(y[i]), "Delta": float(Delta[i]), "valley_y": float(y[j]),
            "valley": float(Delta[j]), "height": float(Delta[i] / Delta[j] - 1.0)}


def base_rise(y, Delta, bulk_value, ell):
    """Δ(0) over the bulk value, and the height where the excess has halved (in ℓ)."""
    excess = Delta - bulk_value
    rise = float(Delta[0] / bulk_value - 1.0)
    below = np.flatnonzero(excess < 0.5 * excess[0])
    half = float(y[below[0]] / ell) if below.size and excess[0] > 0 else math.nan
    return rise, half


def top_exponent(y, Delta, H, nodes: int = TOP_NODES) -> float:
    """Local exponent of Δ in (H − y) over the last ``nodes`` interior nodes."""
    depth = H - y[-1 - nodes:-1]
    vals = Delta[-1 - nodes:-1]
    if np.any(vals <= 0) or np.any(depth <= 0):
        return math.nan
    return float(np.polyfit(np.log(depth), np.log(vals), 1)[0])


def statement_fig1_profiles(params: STZParameters, settings: PaperSettings) -> Statement:
    """Fig. 1(a–c): Δ, T, u against y/H at θ = 24°, H = 5, 10, 20, 40, and Δ's features."""
    from stzgran.plotting.paper import plot_fig1_profiles
    from stzgran.model.stz import hstop_exact, stress_ratio

    theta = settings.profile_theta_deg
    zeta = float(stress_ratio(theta))
    bulk_value = 1.0 / (params.gamma * zeta)
    hstop = float(hstop_exact(theta, params))
    rows = {k: [] for k in ("theta_deg", "H", "y", "y_over_H", "Delta", "T", "strain_rate",
                            "omega", "u")}
    checks, values, features = [], {}, {}
    for H in settings.profile_heights:
        prof = _solve_steady(theta, H, params, settings.steady_N, "Fig. 1(a–c)",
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
        checks=checks, values=values, table=rows, plot=plot_fig1_profiles,
        data={"features": features, "bulk_value": bulk_value, "theta_deg": theta,
              "params": params},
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
    return st.with_figure(title, caption)


def _is_papers(params: STZParameters) -> bool:
    """Whether (γ, μ, ℓ) are the paper's fit (E0, α, ε0 do not enter H_stop)."""
    from stzgran.parameters import PAPER_PARAMETERS

    return all(getattr(params, k) == getattr(PAPER_PARAMETERS, k) for k in ("gamma", "mu",
                                                                             "ell"))


#: Agreement of the numerical H_stop (linear-stability method) with the exact threshold:
#: the accuracy every H_stop method is built to (stzgran.hstop.sweep), 1e-6 relative
#: (measured ~2e-11).
HSTOP_NUMERICAL_RTOL = 1e-6
#: “Fits remarkably well”, read as: RMS of ln(H_model/H_data) ≤ 0.1, i.e. H_stop within
#: about 10 % on average. This is our reading of the words, not a number from the paper.
FIT_RMS_TOL = 0.1


def statement_fig1d_hstop(params: STZParameters, settings: PaperSettings,
                          table_path=None) -> Statement:
    """Fig. 1(d): H_stop(θ), numerically, against a reference table; and the STZ fit.

    Parameters
    ----------
    table_path : str or Path, optional
        Reference H_stop table (default: the bundled Forterre & Pouliquen 2003 table).
    """
    from stzgran.io.data import load_hstop_table
    from stzgran.plotting.paper import plot_fig1d
    from stzgran.analysis import fitting
    from stzgran.hstop.sweep import (DEFAULT_RTOL, default_intervals, hstop_sweep,
                                        method_settings)
    from stzgran.model.stz import coulomb_angle, hstop_exact

    table = load_hstop_table(table_path)
    grid = np.asarray(settings.hstop_thetas_deg, dtype=float)
    phi = coulomb_angle(params)
    grid = grid[grid > phi]
    # The numerical curve: bracketing root finder on the discretised linear-stability
    # predicate (not the closed form), on the grid and at the table's angles.
    angles = np.unique(np.concatenate([grid, table.theta_deg]))
    method = "linear"
    hstop_settings = method_settings(method, rtol=DEFAULT_RTOL, N=default_intervals(method))
    results = hstop_sweep(angles, params, method=method, rtol=hstop_settings["rtol"],
                          N=hstop_settings["N"])
    failed = [r for r in results if not r.ok]
    h_num = np.array([r.hstop for r in results])
    h_exact = hstop_exact(angles, params)
    # Angles at or below Φ have H_stop = ∞ by both methods; compare the finite ones.
    finite = np.isfinite(h_exact)
    same_inf = bool(np.all(np.isinf(h_num[~finite])))
    rel_err = (float(np.max(np.abs(h_num[finite] / h_exact[finite] - 1.0)))
               if not failed and same_inf and finite.any() else math.nan)
    at_table = np.searchsorted(angles, table.theta_deg)
    h_paper_table = h_num[at_table]
    paper_rms = fitting.rms_log_residual(h_paper_table, table.hstop)
    fit = fitting.fit_stz(table.theta_deg, table.hstop, base=params)
    fitted = params.with_(**fit.values)
    h_fit = hstop_exact(angles, fitted)
    data_col = np.full(angles.size, np.nan)
    data_col[at_table] = table.hstop
    which = "the paper's" if _is_papers(params) else "the given"
    checks = [
        at_most("numerical H_stop (linear method) against the exact threshold: max "
                "relative difference", rel_err, HSTOP_NUMERICAL_RTOL),
        at_most(f"{which} (γ, μ, ℓ) = ({params.gamma:g}, {params.mu:g}, {params.ell:g}) on "
                "the reference table: RMS ln(H_model/H_data)",
                paper_rms, FIT_RMS_TOL),
        at_most("STZ refitted to the reference table: RMS ln(H_model/H_data)", fit.rms,
                FIT_RMS_TOL),
    ]
    values = {f"Φ, {which} parameters (°)": phi,
              "RMS ln(H/H_data), the run's (γ, μ, ℓ)": paper_rms,
              "RMS ln(H/H_data), STZ fit": fit.rms,
              "fit γ": fit.values["gamma"], "fit μ": fit.values["mu"],
              "fit ℓ": fit.values["ell"], "fit Φ (°)": coulomb_angle(fitted)}
    for name in fitting.STZ_NAMES:
        if name in fit.std_errors:
            values[f"fit {fitting.SYMBOLS[name]} standard error"] = fit.std_errors[name]
    law = _empirical_law_rms(table)
    values["RMS ln(H/H_data), empirical law refitted"] = law
    notes = [
        f"Reference table: {table.label}"
        + ("; not Pouliquen's 1999 measurements the paper compared with." if table.bundled
           else "."),
        f"The STZ fit (least squares on ln H_stop): {fit.degeneracy.summary}"
        + (f"; at a bound: {', '.join(f'{k} ({v})' for k, v in fit.at_bound.items())}"
           if fit.at_bound else "") + f"; least_squares status {fit.status}.",
        _shape_note(fit.rms, law, paper_rms),
        f"“Fits remarkably well” is read as RMS ≤ {FIT_RMS_TOL:g}; that threshold is ours.",
    ]
    st = Statement(
        key="fig1d_hstop",
        title="Fig. 1(d): H_stop(θ) against the reference table, and the fit",
        source=f"{PAPER}, Fig. 1(d) and abstract",
        claim=("“For an angle θ of the plane, the system jams below some critical height "
               "H_stop(θ), and the critical curve obtained fits remarkably well "
               "experimental data” (Fig. 1(d): γ = 10.23, μ = 0.98, ℓ = 0.99)."),
        computed=(f"H_stop(θ) for {angles.size} angles from {angles.min():g}° to "
                  f"{angles.max():g}° by the linear-stability method (bracketing root "
                  "finder on the discretised kernel's principal eigenvalue, Richardson-"
                  "extrapolated; stzgran.hstop.sweep), checked against the exact "
                  "threshold; compared with the reference table on RMS of "
                  "ln(H_model/H_data); (γ, μ, ℓ) refitted to the table (stzgran.analysis."
                  "fitting.fit_stz)."),
        method="hstop_sweep(method='linear') + fit_stz",
        checks=checks, values=values,
        table={"theta_deg": angles, "hstop_paper_linear": h_num, "hstop_paper_exact": h_exact,
               "hstop_fit": h_fit, "hstop_table": data_col,
               "status": [r.status for r in results]},
        plot=plot_fig1d,
        data={"phi": phi, "phi_fit": coulomb_angle(fitted), "fit": fit,
              "table_label": table.label, "params": params, "fitted": fitted,
              "which": which},
        settings={"thetas_deg": angles.tolist(), "hstop_method": method,
                  "hstop_settings": hstop_settings,
                  "table": table.source, "fit": "fit_stz (least squares on ln H_stop)"},
        notes=notes,
    )
    title = (f"Fig. 1(d): H_stop(θ), {which} (γ, μ, ℓ) against {Path(table.source).name}: "
             f"RMS ln(H/H_data) {paper_rms:.2g}, refitted {fit.rms:.2g} (criterion "
             f"≤ {FIT_RMS_TOL:g}): {st.verdict_phrase()}")
    caption = (f"Blue: the numerical threshold (linear-stability method; largest difference "
               f"from the exact one {rel_err:.1e}) with {which} parameters; green: the STZ "
               f"refitted to the table; circles: the table; vertical lines: Φ of each "
               f"parameter set (dotted: the run's, dash-dot: the fit's). " + _shape_note(fit.rms, law, paper_rms))
    return st.with_figure(title, caption)


def _empirical_law_rms(table) -> float:
    """RMS ln(H/H_data) of the empirical law L (tan θ2 − tan θ)/(tan θ − tan θ1)
    refitted to the table: how well a law of that shape can fit it (NaN if it cannot be
    fitted, e.g. fewer than 3 points)."""
    from stzgran.errors import InputError
    from stzgran.analysis import fitting

    try:
        return float(fitting.fit_empirical_law(table.theta_deg, table.hstop).rms)
    except InputError:
        return math.nan


def _shape_note(stz_rms: float, law_rms: float, run_rms: float) -> str:
    """What the two refits say about the table's shape, from their RMS."""
    head = (f"Refitted to the table, the STZ threshold leaves RMS {stz_rms:.2g} and the "
            f"empirical law L (tan θ2 − tan θ)/(tan θ − tan θ1) {law_rms:.2g} (the run's own "
            f"parameters: {run_rms:.2g})")
    if not math.isfinite(law_rms):
        return head + "."
    if stz_rms <= FIT_RMS_TOL:
        return head + f": the STZ shape fits this table within the criterion {FIT_RMS_TOL:g}."
    if law_rms < 0.5 * stz_rms:
        return (head + f": the table has the empirical law's shape (divergence as "
                f"1/(θ − θ1)), which the best (γ, μ, ℓ) the fit found misses by "
                f"{stz_rms / max(law_rms, 1e-300):.3g}× the law's RMS; the STZ threshold "
                "diverges as (θ − Φ)^(-1/2).")
    return head + ": neither shape fits this table within the criterion."


#: H_stop for different (E0, α) must agree to this (relative): the scale of the nonlinear
#: method's error estimate at moderate angles (Richardson table plus the predicate's
#: probed rounding noise, stzgran.hstop.nonlinear); measured spread
#: ≤ 1.2e-10.
INDEPENDENCE_RTOL = 1e-8
#: The (E0, α) changes must really change the flow for an unchanged H_stop to mean
#: anything: the depth-averaged velocity at 1.5 H_stop must vary by at least this factor
#: over the sets (it scales as E0^{3/2}/√α).
VELOCITY_CHANGE_MIN = 10.0


def depth_averaged_velocity(prof) -> float:
    """ū = (1/H) ∫_0^H u dy by the trapezoid rule on the profile's nodes."""
    return float(np.sum(trapezoid_weights(prof.y) * prof.u) / prof.H)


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
    from stzgran.errors import SolverError
    from stzgran.plotting.paper import plot_hstop_independence
    from stzgran.hstop.sweep import default_intervals, hstop_at, method_settings
    from stzgran.model.stz import hstop_exact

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
            prof = _solve_steady(theta, 1.5 * exact, p, N, "H_stop independence",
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
                  f"for (E0, α) = {sets} by the nonlinear method (stzgran.hstop.sweep, "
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
        table=rows, plot=plot_hstop_independence, data={},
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
               f"method's own error estimate; legend: the spread at each angle. Right: ū at "
               "H = 1.5 H_stop for the same sets (log scale). ρg = 1, lengths in ℓ's unit.")
    return st.with_figure(title, caption)


#: Pouliquen's β for glass beads (Phys. Fluids 11, 542 (1999)).
POULIQUEN_BETA = 0.136
#: A collapse worth the name: the flows scatter about β H/H_stop by at most 10 % RMS,
#: overall and at each angle about its own line. Our threshold, not Pouliquen's.
COLLAPSE_TOL = 0.1
#: Flows at least this many H_stop thick are fitted apart as well: there the model is
#: close to its thick-layer limit and only the angle dependence of β remains.
FAR_FROM_THRESHOLD = 3.0


def thick_limit_beta(theta_deg, params: STZParameters) -> float:
    """β the flow rule would have at θ in the thick-layer limit (local closed form).

    ū = (3/5) u(H) = (4/5)(E0 K)^{3/2} √(sin θ/α) H^{3/2} (g = 1), so
    ū/√(gH) = β(θ) H/H_stop(θ) with β(θ) = (4/5)(E0 K)^{3/2} √(sin θ/α) H_stop(θ).
    """
    from stzgran.model.stz import bagnold_coefficient, hstop_exact, stress_ratio

    K = float(bagnold_coefficient(stress_ratio(theta_deg), params))
    return float(0.8 * (params.E0 * K) ** 1.5 * math.sqrt(math.sin(math.radians(theta_deg))
                                                         / params.alpha)
                 * hstop_exact(theta_deg, params))


def _flow_grid(params, settings, velocity):
    from stzgran.model.stz import hstop_exact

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
        return depth_averaged_velocity(_solve_steady(theta, H, params, N, "flow rule",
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
    from stzgran.plotting.paper import plot_flow_rule

    if velocity is None:
        velocity = model_mean_velocity(settings.steady_N, settings.steady_max_iter)
    rows = _flow_grid(params, settings, velocity)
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
        checks=checks, values=values, table=rows, plot=plot_flow_rule,
        data={"fit": fit, "thick": thick, "beta_pouliquen": POULIQUEN_BETA},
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
    return st.with_figure(title, caption)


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
    from stzgran.plotting.paper import plot_velocity_scale
    from stzgran.regression import power_law_fit
    from stzgran.model.stz import hstop_exact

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
    ref_fit = flow_rule_fit(**_fit_args(_flow_grid(params, settings, velocity)))
    beta_ref = ref_fit.beta
    beta_other = flow_rule_fit(**_fit_args(_flow_grid(other, settings, velocity))).beta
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
        checks=checks, values=values, table=rows, plot=plot_velocity_scale,
        data={"exponents": exponents},
        settings={"points": [list(x) for x in SCALING_POINTS],
                  "E0_factors": list(settings.scaling_E0),
                  "alpha_factors": list(settings.scaling_alpha), "N": settings.steady_N},
        notes=[],
    )
    scale = POULIQUEN_BETA / beta_ref
    if st.verdict == AGREES:
        st.notes.append(
            f"A velocity scale E0^{{3/2}}/√α = {scale:.3g} times the present one gives the "
            f"model β = {POULIQUEN_BETA:g} (Pouliquen's) on the flow-rule grid. It rescales "
            f"every flow alike (the exponents above), so the relative scatter about "
            f"β H/H_stop stays {ref_fit.relative_scatter:.0%} and the per-angle β spread "
            f"{ref_fit.beta_spread:.0%}.")
    else:
        st.notes.append(
            f"β = {POULIQUEN_BETA:g} would need E0^{{3/2}}/√α = {scale:.3g} times the "
            "present one if E0, α set a pure velocity scale; the exponents above say they "
            "do not, so this run does not tell the flows at that scale.")
    title = (f"The model's velocity scale at fixed θ, H: fitted ū ∝ E0^{_span(exponents['E0'], 6)}"
             f" α^{_span(exponents['alpha'], 6)} (claim E0^1.5 α^-0.5): {st.verdict_phrase()}")
    caption = (f"ū of the nonlocal steady solution against E0 (left, α fixed) and α (right, "
               f"E0 fixed), log-log, at (θ, H/H_stop) = "
               + ", ".join(f"({t:g}°, {r:g})" for t, r in SCALING_POINTS)
               + f"; β(2E0, 4α)/β(E0, α) = {beta_other / beta_ref:.8f} against √2. An "
               f"exponent passes within {SCALING_EXPONENT_TOL:g} of the claim.")
    return st.with_figure(title, caption)


def _fit_args(rows):
    return {"theta_deg": rows["theta_deg"], "H": rows["H"], "mean_velocity": rows["ubar"],
            "hstop": rows["hstop"]}


#: The statements in the order of the summary.
STATEMENTS = (statement_coulomb, statement_bagnold, statement_thick_layer,
              statement_fig1_profiles, statement_fig1d_hstop, statement_hstop_independence,
              statement_flow_rule, statement_velocity_scale)


# --------------------------------------------------------------------------- run, write

@dataclass
class PaperReport:
    """All statements of one run, with the parameters and settings used."""

    params: STZParameters
    settings: PaperSettings
    statements: list
    wall_time_s: float


def check_study_angles(params: STZParameters, settings: PaperSettings) -> None:
    """Refuse parameters whose Coulomb angle lies above the study's fixed angles.

    The paper's statements about flows are made at fixed angles (Fig. 1 at 24°, the
    flow-rule grid from 20°); below Φ no layer flows at any height, so those statements
    would have no flow to look at.

    Raises
    ------
    InputError
        If Φ ≥ the smallest such angle.
    """
    from stzgran.errors import InputError
    from stzgran.model.stz import coulomb_angle

    angles = (*settings.bagnold_thetas_deg, settings.thick_theta_deg,
              settings.profile_theta_deg, *settings.independence_thetas_deg,
              *settings.flow_thetas_deg, *(t for t, _ in SCALING_POINTS))
    phi = coulomb_angle(params)
    if phi >= min(angles):
        raise InputError(
            f"with these parameters the Coulomb angle Φ = {phi:.4g}° is not below the "
            f"study's angles ({min(angles):g}° to {max(angles):g}°, where the paper's "
            "flows are): no layer would flow; choose γ, μ with Φ below them")
    # The Coulomb statement integrates the cell at Φ ± each margin: Φ − margin must be
    # an angle.
    margin = max(settings.coulomb_margins_deg)
    if phi - margin <= 0.0:
        raise InputError(
            f"with these parameters the Coulomb angle Φ = {phi:.4g}° is within "
            f"{margin:g}° of 0°: the Coulomb statement needs the angle Φ − {margin:g}° "
            "below it; choose γ, μ with a larger Φ (Φ grows as γ μ falls)")


def run_paper(params: STZParameters, settings: PaperSettings, statements=STATEMENTS,
              on_statement=None) -> PaperReport:
    """Compute every statement (after :func:`check_study_angles`).

    Parameters
    ----------
    statements : sequence of callables
        ``f(params, settings) -> Statement`` (default: all, in the summary's order).
    on_statement : callable, optional
        Called with each function before it runs (progress reporting).
    """
    check_study_angles(params, settings)
    start = time.perf_counter()
    out = []
    for func in statements:
        if on_statement is not None:
            on_statement(func)
        t0 = time.perf_counter()
        st = func(params, settings)
        if st.is_computed:
            st = replace(st, wall_time_s=time.perf_counter() - t0)
            st.verdict  # a computed statement without checks is a bug: fail here, early
        out.append(st)
    return PaperReport(params, settings, out, time.perf_counter() - start)


def _parameter_line(params: STZParameters) -> str:
    return (f"Parameters: γ = {params.gamma:g}, μ = {params.mu:g}, ℓ = {params.ell:g}, "
            f"E0 = {params.E0:g}, α = {params.alpha:g}, ε0 = {params.eps0:g}. Units: ρg = 1 "
            "and ρ = 1 (so g = 1 in √(gH)); lengths in the unit of ℓ (bead diameters); "
            "angles in degrees.")


def overview_table(report: PaperReport) -> dict:
    """Columns of ``paper.csv``: one row per statement."""
    return {
        "key": [s.key for s in report.statements],
        "title": [s.title for s in report.statements],
        "source": [s.source for s in report.statements],
        "verdict": [s.verdict for s in report.statements],
        "checks_passed": [sum(c.passed for c in s.checks) for s in report.statements],
        "checks": [len(s.checks) for s in report.statements],
        "needs": [s.needs or "" for s in report.statements],
        "files": [" ".join(s.files) for s in report.statements],
    }


def summary_markdown(report: PaperReport, argv) -> str:
    """The summary.md text for a report (generated, never hand-written)."""
    import stzgran

    header = [
        f"Generated by `{' '.join(argv)}` (stzgran {stzgran.__version__}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}), "
        f"{'reduced (--quick)' if report.settings.quick else 'full'} run, computed in "
        f"{report.wall_time_s:.1f} s."
    ]
    return render_summary(report.statements, header_lines=header,
                          parameter_line=_parameter_line(report.params))


def write_paper(report: PaperReport, out, argv) -> None:
    """Stage every output of a report in ``out`` (an :class:`OutputSet`).

    Per computed statement ``<key>.csv``, ``<key>.png`` and ``<key>.json`` (sidecar);
    then ``paper.csv`` (overview), ``summary.md`` and ``paper.json`` (sidecar of the run).
    """
    import pandas as pd

    from stzgran.plotting.figures import add_figures
    from stzgran.io.output import sidecar

    drawn = []
    for st in report.statements:
        if not st.is_computed:
            continue
        out.write_csv(f"{st.key}.csv", pd.DataFrame(st.table))
        figures = []
        if st.plot is not None:
            out.save_figure(st.figure.file, st.plot(st))
            figures.append(st.figure)
        drawn += figures
        out.write_json(f"{st.key}.json", add_figures(sidecar(
            "paper", report.params, method=st.method, settings=st.settings,
            status="ok", wall_time_s=st.wall_time_s, results=st.to_dict(), argv=argv),
            *figures))
    out.write_csv("paper.csv", pd.DataFrame(overview_table(report)))
    out.write_text("summary.md", summary_markdown(report, argv))
    out.write_json("paper.json", add_figures(sidecar(
        "paper", report.params, method="one statement per result, see each <key>.json",
        settings=report.settings.to_dict(), status="ok", wall_time_s=report.wall_time_s,
        results={"statements": [s.to_dict() for s in report.statements]}, argv=argv),
        *drawn))
