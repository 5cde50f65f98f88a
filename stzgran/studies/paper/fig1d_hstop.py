"""Fig. 1(d): H_stop(θ) by a numerical method, against a reference table; and the STZ
threshold refitted to that table (“the critical curve obtained fits remarkably well
experimental data”)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from stzgran.analysis import fitting
from stzgran.errors import InputError
from stzgran.thresholds.settings import method_settings
from stzgran.thresholds.sweep import DEFAULT_RTOL, default_intervals, hstop_sweep
from stzgran.io.data import load_hstop_table
from stzgran.model.stz import coulomb_angle, hstop_exact
from stzgran.parameters import HSTOP_PARAMETERS, PAPER_PARAMETERS, STZParameters
from stzgran.studies.paper._common import PAPER
from stzgran.studies.paper.settings import PaperSettings
from stzgran.studies.records import Statement, at_most

def _is_papers(params: STZParameters) -> bool:
    """Whether (γ, μ, ℓ) are the paper's fit (E0, α, ε0 do not enter H_stop)."""
    return all(getattr(params, k) == getattr(PAPER_PARAMETERS, k) for k in HSTOP_PARAMETERS)


def _papers_fit() -> str:
    """"γ = …, μ = …, ℓ = …": the paper's fit as its Fig. 1(d) states it."""
    p = PAPER_PARAMETERS
    return f"γ = {p.gamma:g}, μ = {p.mu:g}, ℓ = {p.ell:g}"


#: Agreement of the numerical H_stop (linear-stability method) with the exact threshold:
#: the accuracy every H_stop method is built to (stzgran.thresholds.sweep), 1e-6 relative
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
               f"experimental data” (Fig. 1(d): {_papers_fit()})."),
        computed=(f"H_stop(θ) for {angles.size} angles from {angles.min():g}° to "
                  f"{angles.max():g}° by the linear-stability method (bracketing root "
                  "finder on the discretised kernel's principal eigenvalue, Richardson-"
                  "extrapolated; stzgran.thresholds.sweep), checked against the exact "
                  "threshold; compared with the reference table on RMS of "
                  "ln(H_model/H_data); (γ, μ, ℓ) refitted to the table (stzgran.analysis."
                  "fitting.fit_stz)."),
        method="hstop_sweep(method='linear') + fit_stz",
        checks=checks, values=values,
        table={"theta_deg": angles, "hstop_paper_linear": h_num, "hstop_paper_exact": h_exact,
               "hstop_fit": h_fit, "hstop_table": data_col,
               "status": [r.status for r in results]},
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
    return st.with_figure("fig1d_hstop", title, caption, {
        "gamma": params.gamma, "mu": params.mu, "ell": params.ell,
        "fit_gamma": fitted.gamma, "fit_mu": fitted.mu, "fit_ell": fitted.ell,
        "fit_rms": fit.rms, "phi": phi, "phi_fit": coulomb_angle(fitted),
        "table_label": table.label, "which": which})


def _empirical_law_rms(table) -> float:
    """RMS ln(H/H_data) of the empirical law L (tan θ2 − tan θ)/(tan θ − tan θ1)
    refitted to the table: how well a law of that shape can fit it (NaN if it cannot be
    fitted, e.g. fewer than 3 points)."""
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
