"""The ``fit`` study: fit the STZ threshold in (Φ, ℓ, μ) to an H_stop table, with its
confidence band, and compare it with other models on the same data and misfit.

Application layer: it calls the fitting numerics, scores the comparison models and the
published predictions, and assembles the results, the per-point table and the figure
(with its words) that ``stzgran fit`` writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stzgran.errors import SolverError
from stzgran.io.data import HstopTable
from stzgran.analysis import fitting
from stzgran.analysis.fitting.identifiable import INTERVAL_M_TOL, LIMIT_NAMES
from stzgran.analysis.fitting.identifiable_fit import TOL as LSQ_TOL
from stzgran.analysis.fitting.identifiable_fit import fit_identifiable
from stzgran.analysis.fitting.comparison import compare_models, rounding_level
from stzgran.status import Status
from stzgran.parameters import PAPER_PARAMETERS, STZParameters
from stzgran.model.stz import hstop_exact

#: How the fit is done, for the sidecar.
FIT_METHOD = ("least_squares (trf) on ln H_stop in (Φ, ln ℓ, m = μτ/(1+μτ)), profile "
              "likelihood over μ ∈ [0, ∞], exact closed form")
#: The column name that means H_stop is in bead diameters (the bundled tables').
BEAD_COLUMN = "hstop_d"


class FittedParameters:
    """The fitted parameter set for the sidecar: ``params`` with γ, μ, ℓ of the fit,
    which may be the limits (μ = 0 with γ = inf, or μ = inf)."""

    def __init__(self, params: STZParameters, gamma, mu, ell):
        self.params, self.values = params, {"gamma": gamma, "mu": mu, "ell": ell}

    def to_dict(self) -> dict:
        return {**self.params.to_dict(), **self.values}


@dataclass(frozen=True)
class FitStudy:
    """Everything ``stzgran fit`` reports.

    Attributes
    ----------
    table : HstopTable
    stz : IdentifiableFit
    sigma : ndarray or None, shape (n,)
    d : float or None
        Bead diameter in the table's length unit (--d).
    comparison : list of ComparisonEntry
    comparisons : dict
        Fitted comparison models (key → FitResult or None).
    results, settings : dict
        The sidecar's ``results`` and ``settings``.
    frame : pandas.DataFrame
        Per point: theta_deg, hstop_data, hstop_model, residual, hstop_model_lo,
        hstop_model_hi, then each other model's H_stop.
    fitted : FittedParameters
    warnings : list of str
    """

    table: HstopTable
    stz: object
    sigma: object
    d: object
    comparison: list
    comparisons: dict
    results: dict
    frame: object
    settings: dict
    fitted: FittedParameters
    warnings: list


def bead_unit(table: HstopTable) -> bool:
    return table.hstop_column == BEAD_COLUMN


def run_fit_study(table: HstopTable, params: STZParameters, *, fixed=None, start=None,
                  bounds=None, sigma=None, sigma_column=None, d=None,
                  warnings=()) -> FitStudy:
    """Fit (Φ, ℓ, μ) to ``table``, its band, and the comparison models.

    Parameters
    ----------
    table : HstopTable
    params : STZParameters
        The rest of the parameter set (E0, α, ε0 do not enter H_stop).
    fixed, start, bounds : dict, optional
        In the fit's coordinates ``phi`` (degrees), ``ell``, ``mu``; see
        :func:`stzgran.analysis.fitting.identifiable_fit.fit_identifiable`.
    sigma : ndarray, shape (n,), optional
        Absolute uncertainties of H_stop: a weighted fit with χ².
    sigma_column : str, optional
        Where ``sigma`` came from (for the record).
    d : float, optional
        Bead diameter in the table's length unit.
    warnings : sequence of str
        Data sanity warnings, recorded in the results.

    Raises
    ------
    SolverError
        If the STZ fit does not converge.
    """
    import pandas as pd

    theta, data = table.theta_deg, table.hstop
    stz = fit_identifiable(theta, data, sigma=sigma, fixed=fixed, start=start, bounds=bounds)
    if not stz.ok:
        raise SolverError(f"the STZ fit did not converge: {stz.message}",
                          status=Status.NOT_CONVERGED, iterations=stz.nfev, residual=stz.rms)
    weights = None if sigma is None else data / np.asarray(sigma, dtype=float)
    # The paper's fit (Lemaître 2002, Fig. 1(d); ℓ in bead diameters), scored as a
    # prediction.
    paper = PAPER_PARAMETERS
    comparison, fits = compare_models(theta, data, stz, weights=weights, d=d,
                                      bead_unit=bead_unit(table), paper_params=paper)
    lo, hi = stz.band(theta)
    h_fit = np.exp(stz.log_h(theta))
    frame = pd.DataFrame({"theta_deg": theta, "hstop_data": data, "hstop_model": h_fit,
                          "residual": np.log(h_fit / data), "hstop_model_lo": lo,
                          "hstop_model_hi": hi})
    if sigma is not None:
        frame["sigma_data"] = sigma
    unit = _unit(table, d)
    if unit is not None:
        frame["hstop_paper"] = hstop_exact(theta, paper.with_(ell=paper.ell * unit))
    for key, res in fits.items():
        if res is not None:
            frame[f"hstop_{key}"] = fitting.predict(res, theta)
    rep = stz.report
    fitted = FittedParameters(params, rep.gamma, rep.mu_value, rep.ell)
    results = _results(table, stz, comparison, fits, d, list(warnings), sigma is not None)
    settings = {"residual_measure": results["residual_measure"],
                "coordinates": "phi (Coulomb angle, degrees), ell, mu (0 and inf are limits)",
                "fixed": dict(fixed or {}), "start": dict(start or {}),
                "bounds": {k: list(v) for k, v in stz.bounds.items()},
                "sigma_column": sigma_column, "d": d,
                "tolerances": {"least_squares": LSQ_TOL, "mu_interval_m": INTERVAL_M_TOL}}
    return FitStudy(table, stz, sigma, d, comparison, fits, results, frame, settings,
                    fitted, list(warnings))


def _unit(table, d):
    """The bead diameter in the table's unit (1 for an hstop_d column), or None."""
    return 1.0 if bead_unit(table) else d


def _results(table, stz, comparison, fits, d, warnings, weighted):
    rep = stz.report
    bundled = table.bundled
    comp = {}
    for key, res in fits.items():
        if res is None:
            comp[key] = {"fitted": False, "reason": "fewer data points than its parameters"}
            continue
        entry = {"fitted": True, **res.to_dict()}
        if key == "ngf":
            entry["theta_s_deg"] = math.degrees(math.atan(res.values["mu_s"]))
        comp[key] = entry
    finite = {k: (v if math.isfinite(v) else None)
              for k, v in (("gamma", rep.gamma), ("mu", rep.mu_value), ("ell", rep.ell))}
    stz_dict = {**stz.to_dict(), "parameters": finite,
                "coulomb_angle_deg": rep.coulomb_angle_deg}
    unit = _unit(table, d)
    return {
        "data": {"file": table.source, "theta_column": table.theta_column,
                 "hstop_column": table.hstop_column, "n_points": int(table.theta_deg.size),
                 "bundled": bundled, "weighted": weighted,
                 "rounding_level_log": rounding_level(table.hstop),
                 "note": ("sampled from an empirical fit law (not raw measurements); "
                          "see stzgran/data/README.md") if bundled else "user data"},
        "warnings": warnings,
        "residual_measure": ("ln(H_model/H_data) per point (natural logarithm), "
                             + ("weighted by H/σ: χ² = Σ (r/σ_ln)²" if weighted else
                                "unweighted; RMS over the points")),
        "identifiable": rep.to_dict(),
        "goodness_of_fit": {"rms_log": stz.rms,
                            "chi2_per_dof": stz.to_dict()["chi2_per_dof"],
                            "chi2_pvalue": stz.to_dict()["chi2_pvalue"], "dof": stz.dof},
        "bead_diameter": None if unit is None else {
            "d": unit, "from": "--d" if d is not None else "column hstop_d (bead diameters)",
            "ell_over_d": rep.ell / unit,
            "ngf_A_per_grain": (fits["ngf"].values["A_d"] / unit
                                if fits.get("ngf") is not None else None)},
        "stz_fit": stz_dict,
        "model_comparison": [e.to_dict() for e in comparison],
        "comparison_models": comp,
        "rms_log_residual_by_model": {e.key: e.rms_log for e in comparison},
    }


# --------------------------------------------------------------------------- words


def identifiable_label(stz) -> str:
    """The STZ fit's legend entry: Φ, ℓ with errors and μ (or its limit)."""
    rep = stz.report
    text = (f"STZ fit: Φ = {rep.coulomb_angle_deg:.4g} ± {rep.coulomb_angle_stderr_deg:.2g}°, "
            f"ℓ = {rep.ell:.4g} ± {rep.ell_stderr:.2g}")
    lo, hi = rep.mu_interval
    if rep.fixed and "mu" in rep.fixed:
        mu = rep.mu_value
        text += f", μ = {'∞' if math.isinf(mu) else f'{mu:.4g}'} (fixed)"
    elif rep.limit == "mu->0":
        text += f", {LIMIT_NAMES[rep.limit]} limit (μ ≤ {_num(hi)})"
    elif rep.limit == "mu->inf":
        text += f", {LIMIT_NAMES[rep.limit]} limit (μ ≥ {_num(lo)})"
    else:
        text += f", μ = {rep.mu:.3g} [{_num(lo)}, {_num(hi)}]"
    return text


def _num(x) -> str:
    return "∞" if math.isinf(x) else f"{x:.3g}"


def figure_words(study: FitStudy) -> dict:
    """Title and caption of fit.png, computed from the results."""
    import textwrap

    from stzgran.plotting.fit import CAPTION_WIDTH

    table, stz = study.table, study.stz
    n = table.theta_deg.size
    title = f"H_stop(θ): STZ fit in (Φ, ℓ, μ) and comparison models ({n} points)"
    if table.bundled:
        caption = ("Data: bundled table " + table.label.split(" (")[0] + ", sampled from an "
                   "empirical fit law, not raw measurements.")
    else:
        caption = f"Data: {table.source} (columns {table.theta_column}, {table.hstop_column})."
    caption += (" Misfit: ln(H_model/H_data)" + (", weighted by H/σ." if study.sigma is not None
                                                 else ", unweighted."))
    caption += (" Shaded: 95 % pointwise band of the STZ fit (delta method, "
                + ("known σ" if stz.weighted else f"t with {stz.dof} dof") + "). STZ fit: "
                + stz.report.statement() + ".")
    rounded = [e.name for e in study.comparison if e.note]
    if rounded:
        caption += " " + "; ".join(rounded) + " fits the table to its rounding."
    # Wrapped here, so that the sidecar records the string exactly as drawn.
    return {"title": title, "caption": "\n".join(textwrap.wrap(caption, CAPTION_WIDTH))}


def fit_study_figure(study: FitStudy):
    """The fit figure and its words: (Figure, {"title", "caption"})."""
    from stzgran.plotting.fit import fit_figure

    stz, table = study.stz, study.table
    words = figure_words(study)
    by_key = {e.key: e for e in study.comparison}
    curves = []
    unit = _unit(table, study.d)
    styles = {"ngf": ({"color": "C1", "ls": "-."}),
              "empirical_law": ({"color": "C2", "ls": ":", "lw": 2}),
              "exponential_law": ({"color": "C4", "ls": (0, (5, 1.5))})}
    for key, res in study.comparisons.items():
        if res is None:
            continue
        flag = "" if res.ok else ", did not converge"
        curves.append((f"{by_key[key].name} (RMS {res.rms:.3g}{flag})",
                       lambda t, r=res: fitting.predict(r, t), styles[key]))
    if unit is not None:
        from stzgran.model import empirical

        paper = PAPER_PARAMETERS
        p = paper.with_(ell=paper.ell * unit)
        curves.append((f"STZ, paper's values, predicted (RMS {by_key['stz_paper'].rms_log:.3g})",
                       lambda t: hstop_exact(t, p), {"color": "C3", "ls": "--"}))
        a, mu_s = empirical.NGF_GLASS_BEADS["A"], empirical.NGF_GLASS_BEADS["mu_s"]
        curves.append((f"NGF published calibration, predicted "
                       f"(RMS {by_key['ngf_published'].rms_log:.3g})",
                       lambda t: empirical.ngf_hstop(t, a * unit, mu_s),
                       {"color": "C5", "ls": "--", "lw": 1}))
    main = (identifiable_label(stz) + f" (RMS {stz.rms:.3g})",
            lambda t: np.exp(stz.log_h(t)), {"color": "C0", "lw": 2})
    fig = fit_figure(table.theta_deg, table.hstop, main, stz.band, curves,
                     sigma=study.sigma, title=words["title"], caption=words["caption"],
                     ylabel=_ylabel(table.hstop_column, study.d))
    return fig, words


def _ylabel(column, d):
    units = {"hstop_d": "bead diameters d", "hstop_mm": "mm"}
    return f"H_stop ({units.get(column, 'column ' + column)})"
