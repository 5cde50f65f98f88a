"""The summary lines ``stzgran fit`` prints on stdout, built from a study's results.

Each function returns the lines in print order (no trailing newlines); the command only
echoes them, so the text here is the text the docs paste (tests/test_docs.py checks it).
"""

from __future__ import annotations

import math
from pathlib import Path

#: Misclassified outcomes listed in the summary (all are in fit.json and fit.csv).
MAX_LISTED = 10
#: Display names of the identifiable fit's coordinates (correlations, condition number).
_COORDINATE_NAMES = {"phi": "Φ", "ln_ell": "ln ℓ", "m": "m(μ)"}


def fit_summary_lines(study) -> list:
    """The summary of one H_stop table fit (a :class:`stzgran.studies.fit.FitStudy`)."""
    table, stz, results = study.table, study.stz, study.results
    rep = stz.report
    data = results["data"]
    lines = [f"data: {Path(table.source).name}, columns {table.theta_column}, "
             f"{table.hstop_column}; {data['n_points']} points"
             + ("  [sampled from an empirical fit law, not raw measurements]"
                if table.bundled else "")]
    fixed = rep.fixed or {}
    phi = ("(fixed)" if "phi" in fixed else f"± {rep.coulomb_angle_stderr_deg:.2g}°")
    ell = "(fixed)" if "ell" in fixed else f"± {rep.ell_stderr:.3g}"
    flags = "".join(f"  [{'Φ' if k == 'phi' else 'ℓ'} at its {side} bound]"
                    for k, side in (rep.at_bound or {}).items())
    lines.append(f"STZ fit: Φ = {rep.coulomb_angle_deg:.5g}° {phi}, ℓ = {rep.ell:.5g} {ell}"
                 + flags)
    lines.append(f"  {rep.statement()}")
    lines.append(f"  γ, μ, ℓ: {', '.join(_gamma_mu_ell(rep, results))}")
    lines.append(_misfit_line(stz, results))
    lines.append(_correlation_line(stz))
    bead = results["bead_diameter"]
    if bead is not None and bead["from"] == "--d":
        a = bead["ngf_A_per_grain"]
        lines.append(f"  ℓ/d = {bead['ell_over_d']:.4g}"
                     + (f"; NGF A per grain = {a:.4g}" if a is not None else ""))
    return lines + _comparison_lines(study.comparison)


def _gamma_mu_ell(rep, results) -> list:
    gamma, mu = rep.gamma, rep.mu_value
    parts = [f"γ = {gamma:.5g}" if math.isfinite(gamma) else "γ → ∞",
             "μ → 0" if rep.limit == "mu->0" else "μ → ∞" if math.isinf(mu)
             else f"μ = {mu:.5g}", f"ℓ = {rep.ell:.5g}"]
    if rep.limit == "mu->0":
        parts.append(f"γμ = 1/tan²Φ = {results['identifiable']['gamma_mu']:.5g}")
    return parts


def _misfit_line(stz, results) -> str:
    misfit = f"  misfit: RMS ln(H_model/H_data) {stz.rms:.4g}"
    if stz.weighted:
        chi = results["goodness_of_fit"]
        misfit += (f"; χ²/dof = {stz.cost:.4g}/{stz.dof} = {chi['chi2_per_dof']:.4g}, "
                   f"p = {chi['chi2_pvalue']:.3g}" if stz.dof > 0 else "; no dof left")
    return misfit


def _correlation_line(stz) -> str:
    names, corr = _COORDINATE_NAMES, stz.correlation
    pairs = [f"{names[a]}–{names[b]} {corr[i, j]:+.3f}"
             for i, a in enumerate(stz.cov_coordinates)
             for j, b in enumerate(stz.cov_coordinates) if j > i]
    return (f"  correlations: {', '.join(pairs) if pairs else 'one coordinate'}; "
            f"condition number {stz.condition_number:.3g} over "
            f"({', '.join(names[c] for c in stz.cov_coordinates)}); "
            f"{stz.nfev} evaluations")


def _comparison_lines(comparison) -> list:
    lines = ["model comparison (same data, same misfit; p = parameters fitted, "
             "0 = a prediction):"]
    width = max(len(e.name) for e in comparison)
    lines.append(f"  {'model':<{width}}  p  {'RMS ln':>9}  {'AIC':>9}  {'BIC':>9}  "
                 f"{'LOO RMS':>9}")
    for e in comparison:
        loo = _g(e.loo_rms_log)
        if e.loo_jammed and e.loo_jammed < e.n_points:
            loo = f"{_g(e.loo_rms_finite).strip()} + {e.loo_jammed} ∞"
        lines.append(f"  {e.name:<{width}}  {e.n_params}  {_g(e.rms_log)}  {_g(e.aic)}  "
                     f"{_g(e.bic)}  {loo:>9}")
    lines += [f"  {e.name}: {e.note}" for e in comparison if e.note]
    if any(e.loo_jammed for e in comparison):
        lines.append("  LOO 'x + k ∞': RMS x over the other points; at k points the model "
                     "refitted without that point jams at every height there")
    return lines


def _g(x) -> str:
    """A table cell: 4 significant digits, ±∞ spelt out, right-aligned in 9 columns."""
    return f"{'∞' if x == math.inf else '-∞' if x == -math.inf else f'{x:.4g}':>9}"


def tables_summary_lines(studies) -> list:
    """Every table's summary under a ``── table k of n: name ──`` header."""
    from stzgran.studies.calibration import table_name

    lines = []
    for k, s in enumerate(studies, 1):
        lines.append(f"── table {k} of {len(studies)}: {table_name(s.table)} ──")
        lines += fit_summary_lines(s)
    return lines


def velocity_summary_lines(velocity) -> list:
    """The velocity-scale fit's lines (none without a velocity fit)."""
    if velocity is None:
        return []
    f = velocity.fit
    lines = [f"velocity: {Path(velocity.table.source).name}, {f.u.size} layers, at "
             f"γ = {f.params.gamma:.6g}, μ = {f.params.mu:.6g}, ℓ = {f.params.ell:.6g} "
             f"({velocity.parameter_source})"]
    if f.u.size < 2:
        lines.append(f"  velocity scale E0^(3/2)/√α = {f.scale:.6g} (one layer: no error "
                     f"estimate); flow-rule β = {f.beta:.4g} at that layer")
        return lines
    lines.append(f"  velocity scale E0^(3/2)/√α = {f.scale:.6g} ± {f.stderr:.2g}; RMS of "
                 f"ln(u_model/u_data) {f.rms:.3g}; flow-rule β = {f.beta:.4g} ± "
                 f"{f.beta_stderr:.2g} (scatter of the model's flows about β H/H_stop "
                 f"{f.beta_scatter:.2g})")
    return lines


def outcomes_summary_lines(study) -> list:
    """The flow/arrest outcomes fit's lines (an :class:`OutcomesStudy`)."""
    fit, res = study.fit, study.results
    o = res["outcomes"]
    rep = fit.report
    lines = [f"outcomes: {Path(o['file']).name}, {o['n_outcomes']} runs "
             f"({o['n_flows']} flows, {o['n_stops']} stops); probit on "
             "ln H − ln H_stop(θ)",
             f"  Φ = {rep.coulomb_angle_deg:.5g}° ± {rep.coulomb_angle_stderr_deg:.2g}°, "
             f"ℓ = {rep.ell:.5g} ± {rep.ell_stderr:.2g}; {rep.statement()}",
             f"  scatter s = {fit.scatter:.4g} ± {fit.scatter_stderr:.2g} in ln H"
             + ("  [at its lower bound: the outcomes are separable]" if fit.separable
                else "")]
    p = res["stz_parameters"]
    if p["gamma"] is not None:
        lines.append(f"  γ = {p['gamma']:.6g}, μ = {p['mu']:.6g}, ℓ = {p['ell']:.6g}")
    c = res["classification"]
    lines.append(f"  classified right: {c['n_correct']} of {c['n_total']}")
    shown = c["misclassified"][:MAX_LISTED]
    lines += [f"    row {m['row']}: θ = {m['theta_deg']:g}°, H = {m['H']:g} "
              f"{m['outcome']}, fitted H_stop {m['hstop_model']:.4g}" for m in shown]
    if c["angles_in_reverse_order"]:
        lines.append("  angles where every stop is thicker than every flow (fitted as "
                     "scatter): " + ", ".join(f"{t:g}°" for t in c["angles_in_reverse_order"]))
    if len(c["misclassified"]) > len(shown):
        lines.append(f"    … and {len(c['misclassified']) - len(shown)} more (fit.json, "
                     "fit.csv)")
    return lines
