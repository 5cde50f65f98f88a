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

import numpy as np

from stzgran.parameters import STZParameters
from stzgran.studies.records import (Statement, at_least, at_most, render_summary,
                                     within)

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
        Heights (≫ ℓ) of the thick-layer study.
    thick_N : int
        Mesh intervals per profile.
    hstop_thetas_deg : tuple of float
        Angles of the H_stop(θ) curve (those ≤ Φ are dropped).
    """

    quick: bool = False
    coulomb_margins_deg: tuple = (1.0, 0.25, 0.1)
    coulomb_t_end: float = 1e7
    bagnold_thetas_deg: tuple = (20.0, 24.0, 30.0)
    bagnold_sigmas: tuple = tuple(np.geomspace(0.1, 10.0, 9).tolist())
    bagnold_t_end: float = 1e4
    thick_theta_deg: float = 24.0
    thick_heights: tuple = (20.0, 40.0, 80.0, 160.0)
    thick_N: int = 4000
    hstop_thetas_deg: tuple = tuple(np.arange(18.0, 32.001, 0.25).tolist())

    def to_dict(self) -> dict:
        return asdict(self)


def paper_settings(quick: bool = False) -> PaperSettings:
    """The full study, or the reduced one (``quick``) used by the tests."""
    if not quick:
        return PaperSettings()
    return PaperSettings(quick=True, coulomb_margins_deg=(1.0,), coulomb_t_end=1e6,
                         bagnold_thetas_deg=(24.0,), bagnold_sigmas=(0.1, 1.0, 10.0),
                         thick_heights=(20.0, 80.0), thick_N=1000,
                         hstop_thetas_deg=tuple(np.arange(18.0, 32.001, 1.0).tolist()))


# --------------------------------------------------------------------------- shear cell

#: Plateau criterion: |d ln ε̇ / d ln t| over the last decade of a run. A flowing cell
#: relaxes exponentially, so at the end of the run this is at round-off (measured ≤ 1e-12
#: with rtol = 1e-10); an arrested one decays as t^-3 (slope −3).
PLATEAU_SLOPE_TOL = 1e-6
#: Flowing-branch criterion: |γ ζ Δ − 1| at the end of a flowing run (Δ = 1/(γζ) on the
#: branch; measured ≤ 1e-15).
BRANCH_TOL = 1e-6
#: Arrest criteria: ε̇ has fallen below this fraction of its largest value in the run,
#: and T decays algebraically with a log-log slope at most ARREST_SLOPE over the last
#: decade (measured −2.00: T ~ t^-2, the decay MODEL.md predicts), i.e. it is not
#: levelling off at a flowing state.
ARREST_RATE_FRACTION = 1e-6
ARREST_SLOPE = -1.0


def statement_coulomb(params: STZParameters, settings: PaperSettings,
                      phi_deg: float | None = None) -> Statement:
    """The Coulomb criterion: the uniform cell flows above Φ and arrests below it.

    Parameters
    ----------
    phi_deg : float, optional
        The angle whose claim is tested (default: Φ of the paper's equation, from
        :func:`stzgran.physics.coulomb_angle`). A test passes a wrong angle to check that
        the verdict flips.
    """
    from stzgran.io.plotting_paper import plot_coulomb
    from stzgran.numerics.shear_cell_dynamics import (GENERIC_INITIAL_STATE,
                                                       integrate_shear_cell, loglog_slope)
    from stzgran.physics import coulomb_angle, stress_ratio

    phi_eq = coulomb_angle(params)
    phi = phi_eq if phi_deg is None else float(phi_deg)
    t_end = settings.coulomb_t_end
    checks, columns, runs = [], {k: [] for k in (
        "side", "margin_deg", "theta_deg", "t", "Delta", "Lambda", "T", "strain_rate")}, []
    for margin in settings.coulomb_margins_deg:
        for side, sign in (("above", 1.0), ("below", -1.0)):
            theta = phi + sign * margin
            run = integrate_shear_cell(theta, 1.0, params, t_end)
            runs.append((side, margin, run))
            n = run.t.size
            for key, value in (("side", [side] * n), ("margin_deg", [margin] * n),
                               ("theta_deg", [theta] * n), ("t", run.t),
                               ("Delta", run.Delta), ("Lambda", run.Lambda), ("T", run.T),
                               ("strain_rate", run.strain_rate)):
                columns[key].extend(np.asarray(value).tolist())
            label = f"θ = Φ {'+' if sign > 0 else '−'} {margin:g}°"
            if side == "above":
                zeta = float(stress_ratio(theta))
                slope = loglog_slope(run.t, run.strain_rate, t_end / 10)
                checks.append(within(f"{label}: flows (d ln ε̇/d ln t, last decade)",
                                     slope, 0.0, PLATEAU_SLOPE_TOL))
                checks.append(within(f"{label}: on the flowing branch (γζΔ − 1 at t_end)",
                                     params.gamma * zeta * run.Delta[-1] - 1.0, 0.0,
                                     BRANCH_TOL))
            else:
                fraction = abs(run.strain_rate[-1]) / np.max(np.abs(run.strain_rate))
                checks.append(at_most(f"{label}: arrests (ε̇(t_end)/max ε̇)", fraction,
                                      ARREST_RATE_FRACTION))
                checks.append(at_most(f"{label}: T decays algebraically (d ln T/d ln t, "
                                      "last decade)",
                                      loglog_slope(run.t, run.T, t_end / 10), ARREST_SLOPE))
    Delta0, Lambda0, T0 = GENERIC_INITIAL_STATE
    return Statement(
        key="coulomb",
        title="Shear cell: Coulomb criterion of yield",
        source=f"{PAPER}, shear cell",
        claim=("“In the flowing regime, the dynamics of rearrangements […] is stable so "
               "long as tanh(μζ) > Δ. This condition is equivalent to ζ > tan Φ, where Φ "
               "is the solution of tanh(μ tan Φ) = 1/(γ tan Φ). It is a Coulomb criterion "
               "of yield with limit angle Φ.”"),
        computed=(f"Φ from the paper's equation by a bracketing root finder "
                  f"(Φ = {phi_eq:.6f}°); then the time-dependent uniform-cell equations "
                  f"(Δ, Λ, T; ω = ζ|ε̇|) integrated with LSODA (rtol 1e-10) from the "
                  f"generic state Δ = {Delta0:g}, Λ = {Lambda0:g}, T = {T0:g}·σ at σ = 1, "
                  f"to t = {t_end:g}, at θ = Φ ± {', '.join(f'{m:g}' for m in settings.coulomb_margins_deg)}°"
                  f"{'' if phi_deg is None else f' around the tested angle {phi:.6f}°'}."
                  " The criterion is judged from where the trajectories end, not from the "
                  "closed-form steady state."),
        method="closed-form root + LSODA integration of the uniform-cell ODEs",
        checks=checks,
        values={"Φ from tanh(μ tan Φ) = 1/(γ tan Φ) (°)": phi_eq,
                "angle tested (°)": phi},
        table=columns, plot=plot_coulomb, data={"runs": runs, "phi_deg": phi},
        settings={"margins_deg": list(settings.coulomb_margins_deg), "t_end": t_end,
                  "sigma": 1.0, "integrator": "LSODA", "rtol": 1e-10, "atol": 1e-16,
                  "initial_state": {"Delta": Delta0, "Lambda": Lambda0, "T_over_sigma": T0}},
        notes=["Below Φ the cell does not settle on a flowing state: Δ locks onto "
               "Λ tanh(μζ), where ε̇ = 0, with Λ < 1, and T decays algebraically "
               "(T ~ t^-2, ε̇ ~ t^-3), not exponentially: the verdict uses that decay law."],
    )


#: Exponent tolerance for Bagnold's scaling. The steady values come from integrations at
#: rtol 1e-10 and agree with each other to ~1e-10, so a fitted exponent is exact to ~1e-9;
#: 1e-6 leaves three decades of margin yet fails any real departure from the law.
BAGNOLD_EXPONENT_TOL = 1e-6


def statement_bagnold(params: STZParameters, settings: PaperSettings) -> Statement:
    """Bagnold's scaling: steady T ∝ σ and ε̇ ∝ √σ, measured from integrated steady states."""
    from stzgran.io.plotting_paper import plot_bagnold
    from stzgran.numerics.regression import power_law_fit
    from stzgran.numerics.shear_cell_dynamics import integrate_shear_cell, loglog_slope

    rows = {k: [] for k in ("theta_deg", "sigma", "t_end", "T", "strain_rate",
                            "plateau_slope")}
    checks, fits, values = [], {}, {}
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
    return Statement(
        key="bagnold",
        title="Shear cell: Bagnold scaling",
        source=f"{PAPER}, shear cell, eqs. for T and ε̇",
        claim=("“In the flowing regime, the stationary value of the temperature verifies "
               "T = σ E0 K(ζ)/α […], whence ε̇ = (E0 K(ζ))^{3/2} √σ/√α, which accounts for "
               "Bagnold's scaling” (σ ∝ ε̇²)."),
        computed=(f"The uniform-cell equations integrated (LSODA, rtol 1e-10) from a generic "
                  f"state to their steady state at θ = "
                  f"{', '.join(f'{t:g}' for t in settings.bagnold_thetas_deg)}° for "
                  f"{len(sig)} stresses σ from {min(sig):g} to {max(sig):g}; exponents "
                  "of ε̇ and T in σ fitted by least squares on the logarithms."),
        method="LSODA integration to steady state + log-log least squares",
        checks=checks, values=values, table=rows, plot=plot_bagnold,
        data={"fits": fits},
        settings={"thetas_deg": list(settings.bagnold_thetas_deg), "sigmas": list(sig),
                  "t_end_at_sigma_1": settings.bagnold_t_end, "integrator": "LSODA",
                  "rtol": 1e-10},
        notes=["The exponents are measured from the integrated steady states; the closed "
               "form is not used. Bagnold's σ ∝ ε̇² is the same statement as ε̇ ∝ √σ."],
    )


# --------------------------------------------------------------------------- thick layer

#: T linear in depth: largest deviation from the best straight line in H − y, relative
#: to T(0). The local solution is exactly linear, so this is round-off (~1e-15).
THICK_T_LINEAR_TOL = 1e-10
#: Velocity profile: largest |u/u(H) − (1 − (1 − y/H)^{3/2})|. u is integrated from
#: du/dy = 2ε̇ by the trapezoid rule on the graded mesh (second order, measured ~1e-7 at
#: N = 1000), so 1e-5 is the integration error with margin.
THICK_U_SHAPE_TOL = 1e-5
#: Exponent of u(H) in H: the trapezoid error is nearly the same fraction at every H
#: (the graded mesh scales with H), so the fitted exponent is exact to ≲ 1e-8.
THICK_EXPONENT_TOL = 1e-6


def _cumulative_trapezoid(f: np.ndarray, y: np.ndarray) -> np.ndarray:
    out = np.zeros_like(f)
    out[1:] = np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(y))
    return out


def statement_thick_layer(params: STZParameters, settings: PaperSettings) -> Statement:
    """Thick layer (H ≫ ℓ): T linear in depth, u ∝ H^{3/2} − (H − y)^{3/2}, u(H) ∝ H^{3/2}."""
    from stzgran.io.plotting_paper import plot_thick_layer
    from stzgran.numerics.mesh import graded_mesh
    from stzgran.numerics.regression import power_law_fit
    from stzgran.physics import local_profile

    theta = settings.thick_theta_deg
    rows = {k: [] for k in ("H", "y", "y_over_H", "T", "strain_rate", "u",
                            "u_shape_reference")}
    t_dev, u_dev, u_top = [], [], []
    for H in settings.thick_heights:
        mesh = graded_mesh(H, settings.thick_N)
        prof = local_profile(theta, H, mesh.y, params)
        # Velocity from du/dy = 2ε̇, integrated here rather than taken from the formula.
        u = _cumulative_trapezoid(2.0 * prof.strain_rate, mesh.y)
        depth = H - mesh.y
        line = np.polyfit(depth, prof.T, 1)
        t_dev.append(float(np.max(np.abs(prof.T - np.polyval(line, depth))) / prof.T[0])
                     if prof.T[0] > 0 else math.nan)
        shape = 1.0 - (1.0 - mesh.y / H) ** 1.5
        u_dev.append(float(np.max(np.abs(u / u[-1] - shape))) if u[-1] > 0 else math.nan)
        u_top.append(float(u[-1]))
        for key, value in (("H", np.full_like(mesh.y, H)), ("y", mesh.y),
                           ("y_over_H", mesh.y / H), ("T", prof.T),
                           ("strain_rate", prof.strain_rate), ("u", u),
                           ("u_shape_reference", shape)):
            rows[key].extend(value.tolist())
    fit = power_law_fit(settings.thick_heights, u_top)
    checks = [
        at_most("T linear in depth: max |T − line|/T(0) over H", max(t_dev),
                THICK_T_LINEAR_TOL),
        at_most("u/u(H) against 1 − (1 − y/H)^{3/2}: max deviation over H", max(u_dev),
                THICK_U_SHAPE_TOL),
        within("exponent of u(H) in H", fit.exponent, 1.5, THICK_EXPONENT_TOL),
    ]
    return Statement(
        key="thick_layer",
        title="Thick layer: T linear in depth, u ∝ H^{3/2} − (H − y)^{3/2}, u(H) ∝ H^{3/2}",
        source=f"{PAPER}, inclined plane, ω = ω0 (H ≫ ℓ)",
        claim=("“Temperature T grows linearly with the depth. After integration over y […] "
               "u(y) = (4/3)(E0 K)^{3/2} √(ρg sin θ)/√α (H^{3/2} − (H − y)^{3/2}). The "
               "linear decrease of T with y, this velocity profile as well as the rheology "
               "u(H) ∝ H^{3/2} agree remarkably well with experimental and numerical "
               "findings.”"),
        computed=(f"LOCAL closed form (ω = ω0, physics.local_profile) for ε̇ and T at "
                  f"θ = {theta:g}°, H = {', '.join(f'{h:g}' for h in settings.thick_heights)}, "
                  f"graded mesh of {settings.thick_N} intervals; u integrated from "
                  "du/dy = 2ε̇ by the trapezoid rule; straight-line fit of T in depth, "
                  "u/u(H) compared with the paper's shape, exponent of u(H) fitted."),
        method="local closed form + trapezoid integration (nonlocal solver not merged)",
        checks=checks,
        values={"exponent of u(H) in H": fit.exponent,
                "max |T − line|/T(0)": max(t_dev),
                "max |u/u(H) − shape|": max(u_dev)},
        table=rows, plot=plot_thick_layer, data={"fit": fit, "theta_deg": theta},
        settings={"theta_deg": theta, "heights": list(settings.thick_heights),
                  "N": settings.thick_N, "mesh": "graded", "model": "local"},
        notes=["Labelled LOCAL: until the nonlocal steady solver (issue 3) is merged this "
               "statement uses the local closed form for ε̇ and T, which is the paper's "
               "own derivation, so it checks the integration and the algebra, not the "
               "H ≫ ℓ limit of the nonlocal model."],
    )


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
    from stzgran.numerics.regression import proportional_fit

    theta = np.asarray(theta_deg, dtype=float)
    H = np.asarray(H, dtype=float)
    x = H / np.asarray(hstop, dtype=float)
    y = np.asarray(mean_velocity, dtype=float) / np.sqrt(g * H)
    fit = proportional_fit(x, y)
    thetas = tuple(sorted(set(theta.tolist())))
    per_beta, per_scatter = [], []
    for th in thetas:
        sel = theta == th
        per_beta.append(float(np.sum(x[sel] * y[sel]) / np.sum(x[sel] ** 2)))
        rel = y[sel] / (fit.beta * x[sel]) - 1.0
        per_scatter.append(float(np.sqrt(np.mean(rel ** 2))))
    spread = (max(per_beta) - min(per_beta)) / fit.beta
    return FlowRuleFit(fit.beta, fit.beta_se, fit.relative_scatter,
                       fit.max_relative_deviation, thetas, tuple(per_beta),
                       tuple(per_scatter), float(spread), fit.n)


# --------------------------------------------------------------------------- not yet

def _needs(key, title, source, claim, needs) -> Statement:
    return Statement(key=key, title=title, source=source, claim=claim, needs=needs)


def statement_fig1_profiles(params: STZParameters, settings: PaperSettings) -> Statement:
    """Fig. 1(a–c): Δ, T, u against y/H at θ = 24°, H = 5, 10, 20, 40."""
    return _needs(
        "fig1_profiles", "Fig. 1(a–c): nonlocal profiles at θ = 24°, H = 5, 10, 20, 40",
        f"{PAPER}, Fig. 1(a–c) and text",
        ("“The main effects of spatial interaction appear at the boundaries, resulting in "
         "an increase of Δ close to the bottom, while Δ vanishes at the very top (after a "
         "small bump due to the convexity of √(H − y) near y = H).”"),
        "the nonlocal steady solver (issue 3, stzgran.numerics.steady)")


#: Agreement of the numerical H_stop (linear-stability method) with the exact threshold:
#: issue 4's accuracy goal for every method, 1e-6 relative (measured ~2e-11).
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
    from stzgran.io.plotting_paper import plot_fig1d
    from stzgran.numerics import fitting
    from stzgran.numerics.hstop import hstop_sweep
    from stzgran.physics import coulomb_angle, hstop_exact

    table = load_hstop_table(table_path)
    grid = np.asarray(settings.hstop_thetas_deg, dtype=float)
    phi = coulomb_angle(params)
    grid = grid[grid > phi]
    # The numerical curve: bracketing root finder on the discretised linear-stability
    # predicate (not the closed form), on the grid and at the table's angles.
    angles = np.unique(np.concatenate([grid, table.theta_deg]))
    results = hstop_sweep(angles, params, method="linear")
    failed = [r for r in results if not r.ok]
    h_num = np.array([r.hstop for r in results])
    h_exact = hstop_exact(angles, params)
    rel_err = float(np.max(np.abs(h_num / h_exact - 1.0))) if not failed else math.nan
    at_table = np.searchsorted(angles, table.theta_deg)
    h_paper_table = h_num[at_table]
    paper_rms = fitting.rms_log_residual(h_paper_table, table.hstop)
    fit = fitting.fit_stz(table.theta_deg, table.hstop, base=params)
    fitted = params.with_(**fit.values)
    h_fit = hstop_exact(angles, fitted)
    data_col = np.full(angles.size, np.nan)
    data_col[at_table] = table.hstop
    checks = [
        at_most("numerical H_stop (linear method) against the exact threshold: max "
                "relative difference", rel_err, HSTOP_NUMERICAL_RTOL),
        at_most("paper's (γ, μ, ℓ) on the reference table: RMS ln(H_model/H_data)",
                paper_rms, FIT_RMS_TOL),
        at_most("STZ refitted to the reference table: RMS ln(H_model/H_data)", fit.rms,
                FIT_RMS_TOL),
    ]
    values = {"Φ, paper's parameters (°)": phi,
              "RMS ln(H/H_data), paper's parameters": paper_rms,
              "RMS ln(H/H_data), STZ fit": fit.rms,
              "fit γ": fit.values["gamma"], "fit μ": fit.values["mu"],
              "fit ℓ": fit.values["ell"], "fit Φ (°)": coulomb_angle(fitted)}
    for name in fitting.STZ_NAMES:
        if name in fit.std_errors:
            values[f"fit {fitting.SYMBOLS[name]} standard error"] = fit.std_errors[name]
    notes = [
        f"Reference table: {table.label}. It is sampled from the empirical law "
        "H_stop = L (tan θ2 − tan θ)/(tan θ − tan θ1), not Pouliquen's 1999 measurements "
        "the paper compared with (not available to this project); the law itself fits it "
        "to rounding.",
        f"The STZ fit (least squares on ln H_stop, issue 5): {fit.degeneracy.summary}"
        + (f"; at a bound: {', '.join(f'{k} ({v})' for k, v in fit.at_bound.items())}"
           if fit.at_bound else "") + f"; least_squares status {fit.status}.",
        "The STZ threshold diverges as (θ − Φ)^(-1/2) near Φ, the empirical law as "
        "(θ − θ1)^(-1): the shapes differ, which no choice of (γ, μ, ℓ) removes.",
        f"“Fits remarkably well” is read as RMS ≤ {FIT_RMS_TOL:g}; that threshold is ours.",
    ]
    return Statement(
        key="fig1d_hstop",
        title="Fig. 1(d): H_stop(θ) against the reference table, and the fit",
        source=f"{PAPER}, Fig. 1(d) and abstract",
        claim=("“For an angle θ of the plane, the system jams below some critical height "
               "H_stop(θ), and the critical curve obtained fits remarkably well "
               "experimental data” (Fig. 1(d): γ = 10.23, μ = 0.98, ℓ = 0.99)."),
        computed=(f"H_stop(θ) for {angles.size} angles from {angles.min():g}° to "
                  f"{angles.max():g}° by the linear-stability method (bracketing root "
                  "finder on the discretised kernel's principal eigenvalue, Richardson-"
                  "extrapolated; stzgran.numerics.hstop), checked against the exact "
                  "threshold; compared with the reference table on RMS of "
                  "ln(H_model/H_data); (γ, μ, ℓ) refitted to the table (stzgran.numerics."
                  "fitting.fit_stz)."),
        method="hstop_sweep(method='linear') + fit_stz",
        checks=checks, values=values,
        table={"theta_deg": angles, "hstop_paper_linear": h_num, "hstop_paper_exact": h_exact,
               "hstop_fit": h_fit, "hstop_table": data_col,
               "status": [r.status for r in results]},
        plot=plot_fig1d,
        data={"phi": phi, "phi_fit": coulomb_angle(fitted), "fit": fit,
              "table_label": table.label, "params": params, "fitted": fitted},
        settings={"thetas_deg": angles.tolist(), "hstop_method": "linear",
                  "table": table.source, "fit": "fit_stz (least squares on ln H_stop)"},
        notes=notes,
    )


def statement_hstop_independence(params: STZParameters, settings: PaperSettings) -> Statement:
    """H_stop does not depend on E0 and α, checked with a numerical H_stop method."""
    return _needs(
        "hstop_independence", "H_stop does not depend on E0 and α",
        f"{PAPER}, Fig. 1 caption",
        "“This curve does not depends on parameters E0 and α.”",
        "a numerical H_stop method (issue 4, stzgran.numerics.bisection) or the nonlocal "
        "steady solver (issue 3)")


def statement_flow_rule(params: STZParameters, settings: PaperSettings) -> Statement:
    """Pouliquen's flow rule ū/√(gH) = β H/H_stop(θ) for the model's steady flows."""
    return _needs(
        "flow_rule", "Beyond the paper: Pouliquen's flow rule ū/√(gH) = β H/H_stop(θ)",
        "Pouliquen, Phys. Fluids 11, 542 (1999)",
        ("The depth-averaged velocity of steady flows collapses as "
         "ū/√(gH) = β H/H_stop(θ), with β ≈ 0.136 for glass beads."),
        "the nonlocal steady solver (issue 3, stzgran.numerics.steady) for ū(θ, H)")


#: The statements in the order of the summary.
STATEMENTS = (statement_coulomb, statement_bagnold, statement_thick_layer,
              statement_fig1_profiles, statement_fig1d_hstop, statement_hstop_independence,
              statement_flow_rule)


# --------------------------------------------------------------------------- run, write

@dataclass
class PaperReport:
    """All statements of one run, with the parameters and settings used."""

    params: STZParameters
    settings: PaperSettings
    statements: list
    wall_time_s: float


def run_paper(params: STZParameters, settings: PaperSettings, statements=STATEMENTS,
              on_statement=None) -> PaperReport:
    """Compute every statement.

    Parameters
    ----------
    statements : sequence of callables
        ``f(params, settings) -> Statement`` (default: all, in the summary's order).
    on_statement : callable, optional
        Called with each function before it runs (progress reporting).
    """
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

    from stzgran.io.output import sidecar

    for st in report.statements:
        if not st.is_computed:
            continue
        out.write_csv(f"{st.key}.csv", pd.DataFrame(st.table))
        if st.plot is not None:
            out.save_figure(f"{st.key}.png", st.plot(st))
        out.write_json(f"{st.key}.json", sidecar(
            "paper", report.params, method=st.method, settings=st.settings,
            status="ok", wall_time_s=st.wall_time_s, results=st.to_dict(), argv=argv))
    out.write_csv("paper.csv", pd.DataFrame(overview_table(report)))
    out.write_text("summary.md", summary_markdown(report, argv))
    out.write_json("paper.json", sidecar(
        "paper", report.params, method="one statement per result, see each <key>.json",
        settings=report.settings.to_dict(), status="ok", wall_time_s=report.wall_time_s,
        results={"statements": [s.to_dict() for s in report.statements]}, argv=argv))
