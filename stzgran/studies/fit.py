"""The ``fit`` study: fit (γ, μ, ℓ) to an H_stop table, compare with the paper and peers.

Application layer: it calls the fitting numerics, evaluates the paper's values and the
comparison models on the same misfit, and assembles the results, the per-point table and
the figure that ``stzgran fit`` writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stzgran.errors import SolverError
from stzgran.io.data import HstopTable
from stzgran.numerics import fitting
from stzgran.parameters import STZParameters
from stzgran.physics import coulomb_angle, hstop_exact

#: The paper's fit (Lemaître 2002, Fig. 1(d)), always evaluated for comparison.
PAPER_VALUES = {"gamma": 10.23, "mu": 0.98, "ell": 0.99}
#: How the fit is done, for the sidecar.
FIT_METHOD = "least_squares (trf, bounds) on ln H_stop, exact closed form"


@dataclass
class FitStudy:
    """Everything ``stzgran fit`` reports.

    Attributes
    ----------
    table : HstopTable
        The data fitted.
    stz : fitting result
        The STZ fit (values, errors, correlations, degeneracy, status).
    fitted, paper : STZParameters
        The fitted parameter set and the paper's.
    comparisons : dict
        ``"empirical_law"`` and ``"ngf"`` fits (None where the table has too few points).
    results : dict
        JSON-ready results (the sidecar's ``results``).
    frame : pandas.DataFrame
        Per point: ``theta_deg, hstop_data, hstop_model, residual, hstop_paper`` and each
        comparison model's H_stop.
    settings : dict
        Start, fixed parameters, bounds and tolerances (the sidecar's ``settings``).
    """

    table: HstopTable
    stz: object
    fitted: STZParameters
    paper: STZParameters
    comparisons: dict
    results: dict
    frame: object
    settings: dict


def run_fit_study(table: HstopTable, params: STZParameters, *, fixed=None, start=None,
                  bounds=None) -> FitStudy:
    """Fit the STZ threshold to ``table`` and evaluate the paper's values and the peers.

    Parameters
    ----------
    table : HstopTable
        θ (degrees) and H_stop (the unit of ℓ).
    params : STZParameters
        Start values and the values of fixed parameters not named in ``fixed``.
    fixed, start, bounds : dict, optional
        Passed to :func:`stzgran.numerics.fitting.fit_stz`.

    Raises
    ------
    SolverError
        If the STZ fit does not converge.
    """
    import pandas as pd

    fixed, start, bounds = dict(fixed or {}), dict(start or {}), dict(bounds or {})
    theta, data = table.theta_deg, table.hstop
    stz = fitting.fit_stz(theta, data, base=params, fixed=fixed, start=start, bounds=bounds)
    if not stz.success:
        raise SolverError(f"the STZ fit did not converge: {stz.message}",
                          status=str(stz.status), iterations=stz.total_nfev,
                          residual=stz.rms)
    fitted = params.with_(**stz.values)
    paper = STZParameters(**PAPER_VALUES)
    h_fit = hstop_exact(theta, fitted)
    h_paper = hstop_exact(theta, paper)
    comparisons = {}
    for key, func, n_params in (("empirical_law", fitting.fit_empirical_law, 3),
                                ("ngf", fitting.fit_ngf, 2)):
        comparisons[key] = func(theta, data) if theta.size >= n_params else None
    results = _results(table, stz, fitting.rms_log_residual(h_paper, data), comparisons,
                       coulomb_angle(fitted), coulomb_angle(paper))
    frame = pd.DataFrame({"theta_deg": theta, "hstop_data": data, "hstop_model": h_fit,
                          "residual": np.log(h_fit / data), "hstop_paper": h_paper})
    for key, res in comparisons.items():
        if res is not None:
            frame[f"hstop_{key}"] = fitting.predict(res, theta)
    settings = {"residual_measure": results["residual_measure"],
                "start_parameters": params.to_dict(), "fixed": fixed, "start": start,
                "bounds": {k: list(v) for k, v in stz.bounds.items()},
                "tolerances": {"ftol": fitting.FTOL, "xtol": fitting.XTOL,
                               "gtol": fitting.GTOL, "max_nfev": fitting.MAX_NFEV}}
    return FitStudy(table, stz, fitted, paper, comparisons, results, frame, settings)


def _results(table, stz, paper_rms, comparisons, phi_fit, phi_paper):
    bundled = table.bundled
    comp = {}
    for key, res in comparisons.items():
        if res is None:
            comp[key] = {"fitted": False, "reason": "fewer data points than its parameters"}
            continue
        entry = {"fitted": True, **res.to_dict()}
        if key == "empirical_law":
            law = table.bundled_entry.law if table.bundled_entry else None
            entry["note"] = ("this bundled table was sampled from this law, so it fits it "
                             "to its rounding" if law == "rational" else
                             "this bundled table was sampled from Pouliquen's 1999 "
                             "exponential law, not from this one" if bundled else
                             "Pouliquen's empirical fit law, with L, θ1, θ2 fitted here")
        else:
            entry["theta_s_deg"] = math.degrees(math.atan(res.values["mu_s"]))
            entry["note"] = ("both parameters fitted here; H_stop formula derived in "
                             "stzgran.peers from the dynamical NGF equation")
        comp[key] = entry
    stz_dict = stz.to_dict()
    stz_dict["coulomb_angle_deg"] = phi_fit
    return {
        "data": {"file": table.source, "theta_column": table.theta_column,
                 "hstop_column": table.hstop_column, "n_points": int(table.theta_deg.size),
                 "bundled": bundled,
                 "note": ("sampled from an empirical fit law (not raw measurements); "
                          "see stzgran/data/README.md") if bundled else "user data"},
        "residual_measure": "RMS over the points of ln(H_model/H_data) (natural logarithm)",
        "stz_fit": stz_dict,
        "paper": {"parameters": dict(PAPER_VALUES),
                  "source": "Lemaître, PRL 89, 064303 (2002), Fig. 1(d)",
                  "rms_log_residual": paper_rms, "coulomb_angle_deg": phi_paper},
        "comparison_models": comp,
        "rms_log_residual_by_model": {
            "stz_fit": stz.rms, "stz_paper": paper_rms,
            **{k: (v.rms if v is not None else None) for k, v in comparisons.items()}},
    }


def fit_study_figure(study: "FitStudy"):
    """The fit figure (``fit.png``): data, STZ fit, the paper's curve, comparison models."""
    from stzgran.io.plotting_fit import fit_figure

    table, stz, results = study.table, study.stz, study.results
    fitted, paper, comparisons = study.fitted, study.paper, study.comparisons

    v = stz.values
    curves = [
        (f"STZ fit γ={v['gamma']:.4g}, μ={v['mu']:.3g}, ℓ={v['ell']:.3g} "
         f"(RMS {stz.rms:.3g})", lambda t: hstop_exact(t, fitted),
         {"color": "C0", "lw": 2}),
        (f"STZ, paper's values 10.23, 0.98, 0.99 (RMS "
         f"{results['paper']['rms_log_residual']:.3g})", lambda t: hstop_exact(t, paper),
         {"color": "C3", "ls": "--"}),
    ]
    styles = {"empirical_law": ("empirical law", {"color": "C2", "ls": ":", "lw": 2}),
              "ngf": ("NGF (Kamrin & Henann)", {"color": "C1", "ls": "-."})}
    for key, res in comparisons.items():
        if res is None:
            continue
        name, style = styles[key]
        flag = "" if res.success else ", did not converge"
        curves.append((f"{name} fit (RMS {res.rms:.3g}{flag})",
                       lambda t, r=res: fitting.predict(r, t), style))
    if table.bundled:
        caption = ("Data: bundled table " + table.label.split(" (")[0] + ", sampled from the "
                   "empirical fit law of Pouliquen and co-workers, not raw measurements.")
    else:
        caption = f"Data: {table.source} (columns {table.theta_column}, {table.hstop_column})."
    caption += " Misfit: RMS of ln(H_model/H_data)."
    if stz.degeneracy.degenerate:
        caption += " STZ parameters nearly degenerate: " + stz.degeneracy.summary + "."
    return fit_figure(table.theta_deg, table.hstop, curves,
                      title="H_stop(θ): STZ fit and comparison models",
                      caption=caption, ylabel=_ylabel(table.hstop_column))


def _ylabel(column):
    units = {"hstop_d": "bead diameters d", "hstop_mm": "mm"}
    return f"H_stop ({units.get(column, 'column ' + column)})"
