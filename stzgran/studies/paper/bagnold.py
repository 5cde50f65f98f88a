"""Shear cell, Bagnold's scaling: steady T ∝ σ and ε̇ ∝ √σ, measured from integrated
steady states (the closed form is not used)."""

from __future__ import annotations

import math

import numpy as np

from stzgran.parameters import STZParameters
from stzgran.regression import power_law_fit
from stzgran.solvers.shear_cell import integrate_shear_cell, late_slope
from stzgran.studies.paper._common import PAPER, span
from stzgran.studies.paper.coulomb import PLATEAU_SLOPE_TOL
from stzgran.studies.paper.settings import PaperSettings
from stzgran.studies.records import Statement, within

#: Exponent tolerance for Bagnold's scaling. The steady values come from integrations at
#: rtol 1e-10 and agree with each other to ~1e-10, so a fitted exponent is exact to ~1e-9;
#: 1e-6 leaves three decades of margin yet fails any real departure from the law.
BAGNOLD_EXPONENT_TOL = 1e-6


def statement_bagnold(params: STZParameters, settings: PaperSettings) -> Statement:
    """Bagnold's scaling: steady T ∝ σ and ε̇ ∝ √σ, measured from integrated steady states."""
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
            rows["plateau_slope"].append(late_slope(run.t, run.strain_rate, t_end / 10))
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
        checks=checks, values=values, table=rows,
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
             f"ε̇ ∝ σ^{span(rate_exp)}, T ∝ σ^{span(T_exp)} (claim σ^0.5 and σ^1)"
             + (f"; not steady at {', '.join(unsteady)}" if unsteady else "")
             + f": {st.verdict_phrase()}")
    caption = (f"Markers: steady ε̇ (left) and T (right) at the end of each run, {len(sig)} "
               f"stresses σ = {min(sig):g}–{max(sig):g}; lines: power laws fitted by least "
               f"squares on the logarithms (exponents in the legend). An exponent passes "
               f"within {BAGNOLD_EXPONENT_TOL:g} of the claim.")
    arrays = {"fit_thetas": list(fits), "T_exponents": T_exp, "rate_exponents": rate_exp,
              "rate_prefactors": [f[0].prefactor for f in fits.values()],
              "T_prefactors": [f[1].prefactor for f in fits.values()]}
    return st.with_figure("bagnold", title, caption, arrays)
