"""The ``fit`` study: :func:`run_fit` runs what ``stzgran fit``'s options ask for (one or
several H_stop tables, outcomes, velocities) and returns a :class:`FitRun` (docs/fit.md)."""

from __future__ import annotations

import math
import textwrap
import time
from collections import namedtuple
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from stzgran import fitting
from stzgran.fitting import (LIMIT_NAMES, VELOCITY_METHOD, check_bead_diameter, check_values,
                             fit_velocity_scale, fmt, predictions)
from stzgran.io import tables
from stzgran.io.output import sidecar
from stzgran.io.tables import (BUNDLED_CAPTION, BUNDLED_TABLES, DEFAULT_HSTOP_COLUMN,
                               bundled_table_path, load_outcomes_table)
from stzgran.model import coulomb_angle, hstop_exact
from stzgran.parameters import PAPER_PARAMETERS
from stzgran.plotting.fit import (CAPTION_WIDTH, corner_figure, fit_figure, outcomes_figure,
                                  tables_figure, velocity_figure)
from stzgran.posterior import COORDS, LABELS, require_emcee, sample_outcomes, sample_table
from stzgran.solvers.mesh import trapezoid_weights
from stzgran.solvers.steady import steady_profile
from stzgran.status import InputError, Outcome, SolverError, Status

#: Resolution of fit.png (7 × 5.6 inches).
FIGURE_DPI = 100
#: Line styles of the comparison models' curves on fit.png, by model key.
STYLES = {"ngf": {"color": "C1", "ls": "-."},
          "empirical_law": {"color": "C2", "ls": ":", "lw": 2},
          "exponential_law": {"color": "C4", "ls": (0, (5, 1.5))},
          "stz_paper": {"color": "C3", "ls": "--"},
          "ngf_published": {"color": "C5", "ls": "--", "lw": 1}}
#: How the table fit is done, for the sidecar.
FIT_METHOD = ("least_squares (trf) on ln H_stop in (Φ, ln ℓ, m = μτ/(1+μτ)), profile "
              "likelihood over μ ∈ [0, ∞], exact closed form")

#: A finished ``stzgran fit``: ``write(out)``, the summary ``lines``, the fits' ``warnings``, ok.
FitRun = namedtuple("FitRun", "write lines warnings ok")
#: A figure to write, with the exact title and caption it draws (``save``: save_figure's options).
Figure = namedtuple("Figure", "file fig title caption save", defaults=({},))


class FittedParameters(namedtuple("FittedParameters", "params values")):  # for the sidecar

    def to_dict(self) -> dict:
        return {**self.params.to_dict(), **self.values}


@dataclass(frozen=True, repr=False)
class FitStudy(Outcome):
    """One H_stop table's fit, read like curve_fit/lmfit; ``stz`` the IdentifiableFit,
    ``comparisons`` key → LawFit or None, ``frame`` the rows of fit.csv, ``posterior`` a
    Posterior or None; ``status`` and ``message`` are the STZ fit's."""

    table: object
    stz: object
    sigma: object
    entries: list
    comparisons: dict
    results: dict
    frame: object
    settings: dict
    fitted: FittedParameters
    status: Status
    message: str
    posterior: object = None

    @property
    def params(self) -> dict:
        """Φ (degrees), ℓ (the table's unit) and μ (0 or inf at a limit), by fit.json name."""
        return {k: v["value"] for k, v in self.stz.parameter_intervals().items()}

    @property
    def warnings(self) -> tuple:
        """The data's sanity warnings and the fit's (misfit) warnings, one line each."""
        return (*self.results["warnings"],)

    @property
    def comparison(self):
        """The model comparison as a DataFrame, one row per model (LOO finite part too)."""
        rows = pd.DataFrame([e.to_dict() for e in self.entries])
        return rows.drop(columns="parameters").set_index("key")

    def interval(self, name: str, level: float = 0.95) -> tuple:
        """The ``level`` interval (lo, hi) of ``name``, one of :attr:`params`' keys."""
        if name not in self.params:
            raise InputError(f"interval(name={name!r}): name must be one of "
                             f"{', '.join(map(repr, self.params))}")
        _check_level("interval", level)
        return tuple(self.stz.parameter_intervals(level)[name]["interval"])

    def predict(self, theta_deg, level: float = 0.95):
        """H_stop of the fit and its pointwise ``level`` band at ``theta_deg`` (degrees):
        float arrays (h, lo, hi) of its shape (scalars for a scalar), inf at θ ≤ Φ."""
        _check_level("predict", level)
        theta = np.asarray(theta_deg, dtype=float)
        log_h = self.stz.log_h(theta.ravel())
        out = [np.where(np.isfinite(log_h), x, np.inf).reshape(theta.shape)
               for x in (np.exp(log_h), *self.stz.band(theta.ravel(), level))]
        return tuple(float(x) for x in out) if theta.ndim == 0 else tuple(out)

    def stz_parameters(self):
        """STZParameters of the fit (finite γ, μ at a μ limit too) for hstop, profile, evolve."""
        return self.stz.stz_parameters(self.fitted.params)

    def report(self) -> str:
        """An lmfit-style text report: statistics, variables with intervals, correlations."""
        stz = self.stz
        lines = ["[[Fit Statistics]]", f"    # data points      = {stz.n_points}",
                 f"    # variables        = {len(stz.coordinates)}",
                 f"    RMS ln(H_model/H)  = {stz.rms:.6g}",
                 f"    {'chi-square' if stz.weighted else 'sum of squares':<19}= {stz.cost:.6g}",
                 f"    status             = {stz.status}", "[[Variables]]"]
        for name, v in stz.parameter_intervals().items():
            se = "" if v["stderr"] is None else f" +/- {v['stderr']:.4g}"
            lo, hi = v["interval"]
            lines.append(f"    {name + ':':<19}{v['value']:.6g}{se}  [{lo:.6g}, {hi:.6g}] "
                         f"({100 * v['level']:g} %, {v['interval_method']})")
        names, corr = stz.cov_coordinates, stz.correlation
        lines.append("[[Correlations]]")
        lines += [f"    C({a}, {b}) = {corr[i, j]:+.4f}" for i, a in enumerate(names)
                  for j, b in enumerate(names) if j > i]
        if self.posterior is not None:
            lines += ["[[Posterior]]", *("    " + s for s in self.posterior.summary_lines())]
        lines += ["[[Warnings]]", *(f"    {w}" for w in self.warnings or ["none"])]
        return "\n".join(lines)

    def __repr__(self) -> str:
        p = self.params
        return (f"FitStudy({table_name(self.table)}, {self.stz.n_points} points, "
                f"status {self.status}, RMS ln {self.stz.rms:.3g})\n"
                f"  Φ = {p['coulomb_angle_deg']:.5g}°, ℓ = {p['ell']:.5g}, μ = {p['mu']:.4g}\n"
                f"  warnings: {len(self.warnings) or 'none'}"
                + ("; posterior sampled" if self.posterior is not None else ""))


def _check_level(where, level):
    if not 0.0 < level < 1.0:
        raise InputError(f"{where}(level={level!r}): level must lie in (0, 1)")


def run_fit_study(table, params, *, fixed=None, start=None, bounds=None, sigma=None,
                  sigma_column=None, d=None, warnings=(), posterior=False,
                  seed=1) -> FitStudy:
    """Fit (Φ, ℓ, μ) to ``table``, its band, and the comparison models (stzgran.api.fit).

    Parameters
    ----------
    table : HstopTable
    params : STZParameters — the rest of the parameter set (E0, α, ε0 do not enter H_stop)
    fixed, start, bounds : dict, optional — see :func:`stzgran.fitting.fit_identifiable`
    sigma : ndarray, shape (n,), optional — absolute uncertainties of H_stop (χ² fit)
    sigma_column, warnings : where ``sigma`` came from, data warnings: for the record
    d : float, optional — bead diameter in the table's length unit
    posterior : bool — also sample the posterior by MCMC (emcee), seeded by ``seed``
    """
    fitting.check_bead_diameter(d, table.hstop_column)
    theta, data = table.theta_deg, table.hstop
    stz = fitting.fit_identifiable(theta, data, sigma=sigma, fixed=fixed, start=start,
                                   bounds=bounds)
    if not stz.ok:
        raise SolverError(f"the STZ fit did not converge: {stz.message}", status=stz.status,
                          iterations=stz.nfev, residual=stz.rms)
    weights = None if sigma is None else data / np.asarray(sigma, dtype=float)
    # The bead diameter in the table's unit: 1 for a column in bead diameters.
    unit = 1.0 if table.hstop_column == fitting.BEAD_COLUMN else d
    comparison, fits = fitting.compare_models(theta, data, stz, weights, unit, PAPER_PARAMETERS)
    lo, hi = stz.band(theta)
    h_fit = np.exp(stz.log_h(theta))
    frame = pd.DataFrame({"theta_deg": theta, "hstop_data": data, "hstop_model": h_fit,
                          "residual": np.log(h_fit / data), "hstop_model_lo": lo,
                          "hstop_model_hi": hi})
    if sigma is not None:
        frame["sigma_data"] = sigma
    if unit is not None:
        paper = PAPER_PARAMETERS
        frame["hstop_paper"] = hstop_exact(theta, paper.with_(ell=paper.ell * unit))
    comp = {}
    for key, res in fits.items():
        if res is None:
            comp[key] = {"fitted": False, "reason": "fewer data points than its parameters"}
            continue
        frame[f"hstop_{key}"] = res.predict(theta)
        comp[key] = {"fitted": True, **res.to_dict()}
        if key == "ngf":
            comp[key]["theta_s_deg"] = math.degrees(math.atan(res.values["mu_s"]))
    values = {"gamma": stz.gamma, "mu": stz.mu_value, "ell": stz.ell}
    weighted = sigma is not None
    results = {
        "data": {"file": table.source, "theta_column": table.theta_column,
                 "hstop_column": table.hstop_column, "n_points": int(table.theta_deg.size),
                 "bundled": table.bundled, "weighted": weighted,
                 "rounding_level_log": fitting.rounding_level(table.hstop),
                 "note": f"{BUNDLED_CAPTION}; see stzgran/data/README.md"
                 if table.bundled else "user data"},
        "warnings": [*warnings, *stz.warnings],
        "residual_measure": ("ln(H_model/H_data) per point (natural logarithm), "
                             + ("weighted by H/σ: χ² = Σ (r/σ_ln)²" if weighted else
                                "unweighted; RMS over the points")),
        "identifiable": stz.identifiable(),
        "bead_diameter": None if unit is None else {
            "d": unit, "from": "--d" if d is not None else "column hstop_d (bead diameters)",
            "ell_over_d": stz.ell / unit,
            "ngf_A_per_grain": (fits["ngf"].values["A_d"] / unit
                                if fits.get("ngf") is not None else None)},
        "stz_fit": stz.to_dict(),
        "model_comparison": [e.to_dict() for e in comparison],
        "comparison_models": comp,
    }
    settings = {"fixed": dict(fixed or {}), "start": dict(start or {}),
                "sigma_column": sigma_column, "d": d,
                "tolerances": {"least_squares": fitting.TOL,
                               "mu_interval_m": fitting.INTERVAL_M_TOL}}
    post = None
    if posterior:
        post = sample_table(stz, data, seed=seed)
        results["posterior"] = post.to_dict()
        results["warnings"] += [] if post.ok else [f"posterior: {post.message}"]
    return FitStudy(table, stz, sigma, comparison, fits, results, frame, settings,
                    FittedParameters(params, values), stz.status, stz.message, post)


def interval_text(fit, name, unit="", digits=5) -> str:  # "value unit [lo, hi]"
    v = fit.parameter_intervals()[name]
    value, (lo, hi) = fmt(v["value"], digits), (fmt(x, digits) for x in v["interval"])
    if v["interval_method"] == "fixed":
        return f"{value}{unit} (fixed)"
    return f"{value}{unit} [{lo}, {hi}]"


def fit_study_figure(study: FitStudy):  # fit.png of one table's fit
    stz, table = study.stz, study.table
    title = (f"H_stop(θ): STZ fit in (Φ, ℓ, μ) and comparison models "
             f"({table.theta_deg.size} points)")
    caption = (f"Data: {_data_text(table)}. Misfit: ln(H_model/H_data), "
               + ("weighted by H/σ" if study.sigma is not None else "unweighted")
               + ". Shaded: 95 % pointwise band of the STZ fit (delta method, "
               + ("known σ" if stz.weighted else f"t with {stz.dof} dof") + "). STZ fit: "
               + stz.statement() + ".")
    rounded = [e.name for e in study.entries if e.note]
    if rounded:
        caption += " " + "; ".join(rounded) + " fits the table to its rounding."
    post_band = None
    if study.posterior is not None:
        caption += " Hatched: 95 % posterior predictive band (MCMC, scatter included)."
        post_band = (lambda t: tuple(np.exp(b) for b in study.posterior.log_band(t)))
    flagged = [*study.warnings, *([] if stz.ok else [f"the fit {stz.status}: {stz.message}"])]
    if flagged:
        title += " [warning: see caption]"
        caption = " ".join(f"Warning: {w}" for w in flagged) + " " + caption
    # Wrapped here, as drawn: the caption is recorded in the sidecar.
    caption = "\n".join(textwrap.wrap(caption, CAPTION_WIDTH))
    by_key = {e.key: e for e in study.entries}
    curves = []
    for key, res in study.comparisons.items():
        if res is not None:
            flag = "" if res.ok else f", {res.status}"
            curves.append((f"{by_key[key].name} (RMS {res.rms:.3g}{flag})", res.predict,
                           STYLES[key]))
    unit = (study.results["bead_diameter"] or {}).get("d")
    for key, name, predict, _ in reversed(predictions(unit, PAPER_PARAMETERS)):
        curves.append((f"{name}, predicted (RMS {by_key[key].rms_log:.3g})", predict,
                       STYLES[key]))
    limit = f" ({LIMIT_NAMES[stz.limit]} limit)" if stz.limit else ""
    label = (f"STZ fit: Φ = {interval_text(stz, 'coulomb_angle_deg', '°', 4)}, "
             f"ℓ = {interval_text(stz, 'ell', '', 3)}, μ = {interval_text(stz, 'mu', '', 3)}"
             f"{limit} (RMS {stz.rms:.3g})")
    main = (label, lambda t: np.exp(stz.log_h(t)), {"color": "C0", "lw": 2})
    fig = fit_figure(table.theta_deg, table.hstop, main, stz.band, curves,
                     sigma=study.sigma, title=title, caption=caption, post_band=post_band,
                     ylabel=_ylabel(table.hstop_column))
    return Figure("fit.png", fig, title, caption, {"dpi": FIGURE_DPI, "tight": False})


def posterior_figures(post, what: str) -> list:  # fit_posterior.png ([] without post)
    if post is None:
        return []
    cols = [COORDS.index(c) for c in post.free]
    title = f"Posterior of the STZ fit to {what} (MCMC, emcee)"
    caption = "\n".join(textwrap.wrap(" ".join(post.summary_lines()), CAPTION_WIDTH - 30))
    fig = corner_figure(post.samples[:, cols], [LABELS[c] for c in post.free], title=title,
                        caption=caption)
    return [Figure("fit_posterior.png", fig, title, caption)]


def _data_text(table) -> str:
    return (f"{Path(table.source).name}, columns {table.theta_column}, {table.hstop_column}; "
            f"{table.theta_deg.size} points"
            + ("  [sampled from an empirical fit law, not raw measurements]"
               if table.bundled else ""))


def _ylabel(column):
    units = {"hstop_d": "bead diameters d", "hstop_mm": "mm"}
    return f"H_stop ({units.get(column, 'column ' + column)})"


def fit_summary_lines(study: FitStudy) -> list:  # the fit, then the model comparison
    stz, results = study.stz, study.results
    misfit = f"  misfit: RMS ln(H_model/H_data) {stz.rms:.4g}"
    if stz.weighted:
        misfit += (f"; χ²/dof = {stz.cost:.4g}/{stz.dof} = {stz.cost / stz.dof:.4g}, "
                   f"p = {stz.chi2_pvalue:.3g}" if stz.dof > 0 else "; no dof left")
    names = {"phi": "Φ", "ln_ell": "ln ℓ", "m": "m(μ)"}
    corr, cov = stz.correlation, stz.cov_coordinates
    pairs = [f"{names[a]}–{names[b]} {corr[i, j]:+.3f}"
             for i, a in enumerate(cov) for j, b in enumerate(cov) if j > i]
    lines = [f"data: {_data_text(study.table)}", *_fit_lines(stz), misfit,
             f"  correlations: {', '.join(pairs) if pairs else 'one coordinate'}; "
             f"condition number {stz.condition_number:.3g} over "
             f"({', '.join(names[c] for c in cov)})"]
    bead = results["bead_diameter"]
    if bead is not None and bead["from"] == "--d":
        a = bead["ngf_A_per_grain"]
        lines.append(f"  ℓ/d = {bead['ell_over_d']:.4g}"
                     + (f"; NGF A per grain = {a:.4g}" if a is not None else ""))
    if study.posterior is not None:
        lines += ["posterior (MCMC):", *(f"  {x}" for x in study.posterior.summary_lines())]
    rows = [("model", "p", "RMS ln", "AIC", "BIC", "LOO RMS")]
    for e in study.entries:
        loo = fmt(e.loo_rms_log)
        if e.loo_jammed and e.loo_jammed < e.loo_residuals.size:
            loo = f"{fmt(e.loo_rms_log_finite)} + {e.loo_jammed} ∞"
        rows.append((e.name, e.n_params, *map(fmt, (e.rms_log, e.aic, e.bic)), loo))
    width = max(len(e.name) for e in study.entries)
    lines.append("model comparison (same data, same misfit; p = parameters fitted, "
                 "0 = a prediction):")
    lines += [f"  {name:<{width}}  {p}  " + "  ".join(f"{c:>9}" for c in cells)
              for name, p, *cells in rows]
    lines += [f"  {e.name}: {e.note}" for e in study.entries if e.note]
    if any(e.loo_jammed for e in study.entries):
        lines.append("  LOO 'x + k ∞': RMS x over the other points; at k points the model "
                     "refitted without that point jams at every height there")
    return lines


def _fit_lines(fit, digits=5) -> list:  # Φ and ℓ with intervals; the line on μ; γ, μ, ℓ
    flags = "".join(f"  [{'Φ' if k == 'phi' else 'ℓ'} at its {side} bound]"
                    for k, side in fit.at_bound.items())
    parts = [f"γ = {fit.gamma:.{digits}g}" if math.isfinite(fit.gamma) else "γ → ∞",
             "μ → 0" if fit.limit == "mu->0" else "μ → ∞" if math.isinf(fit.mu)
             else f"μ = {fit.mu:.{digits}g}", f"ℓ = {fit.ell:.{digits}g}"]
    if fit.limit == "mu->0":
        parts.append(f"γμ = 1/tan²Φ = {1.0 / math.tan(fit.coulomb_angle_rad) ** 2:.{digits}g}")
    methods = [fit.parameter_intervals()[k]["interval_method"].split(" (")[0]
               for k in ("coulomb_angle_deg", "ell")]
    return [f"STZ fit: Φ = {interval_text(fit, 'coulomb_angle_deg', '°')}, ℓ = "
            f"{interval_text(fit, 'ell')}{flags} (95 % intervals: "
            f"{'; '.join(sorted(set(methods) - {'fixed'})) or 'both fixed'})",
            f"  {fit.statement()}", f"  γ, μ, ℓ: {', '.join(parts)}"]


def outcomes_summary_lines(fit, res) -> list:
    o = res["outcomes"]
    lines = [f"outcomes: {Path(o['file']).name}, {o['n_outcomes']} runs "
             f"({o['n_flows']} flows, {o['n_stops']} stops); probit on "
             "ln H − ln H_stop(θ)", *_fit_lines(fit, 6),
             "  scatter s: not determined (the outcomes are separable: a curve H_stop(θ) "
             "splits every flow from every stop)" if fit.separable else
             f"  scatter s = {fit.scatter:.4g} ± {fit.scatter_stderr:.2g} in ln H"]
    c = res["classification"]
    lines.append(f"  classified right: {c['n_correct']} of {c['n_total']}")
    shown = c["misclassified"][:10]
    lines += [f"    row {m['row']}: θ = {m['theta_deg']:g}°, H = {m['H']:g} "
              f"{m['outcome']}, fitted H_stop {m['hstop_model']:.4g}" for m in shown]
    if c["angles_in_reverse_order"]:
        lines.append("  angles where every stop is thicker than every flow (fitted as "
                     "scatter): " + ", ".join(f"{t:g}°" for t in c["angles_in_reverse_order"]))
    if len(c["misclassified"]) > len(shown):
        lines.append(f"    … and {len(c['misclassified']) - len(shown)} more (fit.json, fit.csv)")
    return lines


def _outcomes_figure(t, f, ylabel: str, lines, post=None) -> Figure:
    title = (f"Flow/arrest outcomes: STZ fit Φ = {f.coulomb_angle_deg:.4g}°, "
             f"ℓ = {f.ell:.3g}")
    caption = (" ".join(line.strip() + "." for line in lines[:5])
               + f" Classified right: {int(f.correct.sum())} of {t.flows.size}. Band: 95 % "
               "pointwise, delta method" + (", μ held at the limit" if f.limit else "") + ".")
    if f.separable:
        caption += " No outcome overlaps: the curve's place in the gap is not determined."
    fig = outcomes_figure(
        t.theta_deg, t.H, t.flows, f.correct, lambda th: np.exp(f.log_h(th)), f.band,
        curve_label="fitted H_stop(θ), " + ("s not determined (separable)" if f.separable
                                            else f"s = {f.scatter:.3g}"),
        title=title, caption=caption, ylabel=ylabel,
        post_band=None if post is None else (
            lambda th: tuple(np.exp(b) for b in post.log_band(th, scatter=False))))
    return Figure("fit.png", fig, title, caption)


class VelocityStudy(namedtuple("VelocityStudy", "table fit frame parameter_source")):

    def figure(self) -> Figure:
        f = self.fit
        error = f" ± {f.stderr:.2g}" if np.isfinite(f.stderr) else " (one layer, no error)"
        word = "Surface" if f.kind == "surface" else "Depth-averaged"
        title = f"{word} velocities: E0^(3/2)/√α = {f.scale:.5g}{error}"
        caption = (f"Model: the nonlocal steady solver (N = {f.N}) times the fitted scale. "
                   + " ".join(line.strip() + "." for line in self.summary_lines()))

        def speed(prof):
            if f.kind == "surface":
                return prof.u[-1]
            return float(np.sum(trapezoid_weights(prof.y) * prof.u) / prof.H)

        def model_u(theta, heights):
            return np.array([f.scale * speed(steady_profile(theta, h, f.params, f.N))
                             for h in heights])

        t = self.table
        fig = velocity_figure(t.theta_deg, t.H, t.u, model_u, title=title, caption=caption,
                              ylabel=f"{word.lower()} velocity (model units, ρg = 1)")
        return Figure("velocity.png", fig, title, caption)

    def summary_lines(self) -> list:
        f = self.fit
        n = f.residuals.size
        return [f"velocity ({f.kind}): {Path(self.table.source).name}, {n} layers, at "
                f"γ = {f.params.gamma:.6g}, μ = {f.params.mu:.6g}, ℓ = {f.params.ell:.6g} "
                f"({self.parameter_source})",
                f"  velocity scale E0^(3/2)/√α = {f.scale:.6g}"
                + (f" (one layer: no error estimate); flow-rule β = {f.beta:.4g} at that layer"
                   if n < 2 else f" ± {f.stderr:.2g}; RMS of ln(u_model/u_data) {f.rms:.3g}; "
                   f"flow-rule β = {f.beta:.4g} ± {f.beta_stderr:.2g} (scatter of the model's "
                   f"flows about β H/H_stop {f.beta_scatter:.2g})"),
                *([] if f.ok else [f"  {f.status}: {f.message}"])]


def velocity_after(vtable, params, results, source, kind="surface", limit=None):
    # The velocity fit into results (None without a table); refused at a μ limit (γ, μ not finite).
    if vtable is None:
        return None
    if limit is not None:
        raise InputError(f"the H_stop fit prefers the {limit} limit, where γ, μ and the "
                         "velocities are not finite; hold μ with --fix mu=VALUE (finite)")
    fit = fit_velocity_scale(vtable.theta_deg, vtable.H, vtable.u, params,
                             where=f"velocity file {vtable.source!r}", kind=kind)
    u1 = fit.u_unit if kind == "surface" else fit.ubar_unit
    frame = pd.DataFrame({"theta_deg": vtable.theta_deg, "H": vtable.H, "u_data": vtable.u,
                          "u_model": fit.scale * u1, "residual": fit.residuals,
                          "hstop_model": fit.hstop, "ubar_model": fit.scale * fit.ubar_unit})
    results["velocity"] = {**fit.to_dict(), "file": vtable.source,
                           "columns": dict(vtable.columns), "parameter_source": source}
    results["velocity_scale"] = results["velocity"].pop("velocity_scale")
    return VelocityStudy(vtable, fit, frame, source)


def list_data_lines() -> list:  # --list-data: each bundled table's name, file, provenance
    lines = []
    for k, t in enumerate(BUNDLED_TABLES):
        n_rows = sum(1 for _ in open(bundled_table_path(t.file), encoding="utf-8")) - 1
        lines += [f"{t.name}{'  (default)' if k == 0 else ''}",
                  f"  file {t.file}, {n_rows} rows, columns theta_deg, hstop_mm, "
                  f"{DEFAULT_HSTOP_COLUMN} (fitted: {DEFAULT_HSTOP_COLUMN})",
                  f"  {t.provenance}"]
    lines.append("All are sampled from published fit laws for glass beads (d = 0.5 mm) where "
                 "1.5 d ≤ H_stop ≤ 35 d, not raw measurements (stzgran/data/README.md).")
    return lines


def load_table(data_file, theta_col, hstop_col, sigma_col, warn=None):
    # One --data table, checked: (table, σ or None, sanity warnings, each also warned).
    table = tables.load_hstop_table(data_file, theta_col, hstop_col, min_rows=1)
    tables.check_rows(table.theta_deg.size, table.source)
    sigma = (None if sigma_col is None else
             tables.load_sigma(table.source, sigma_col, table.theta_deg.size))
    warnings = tables.sanity_warnings(table.theta_deg, table.hstop)
    for line in warnings if warn is not None else ():
        warn(f"Warning: {line}")
    return table, sigma, warnings


def table_name(table) -> str:
    return table.bundled_entry.name if table.bundled_entry else Path(table.source).name


def run_fit(request, params, *, warn=None, progress=None) -> FitRun:
    """Run what ``request`` (stzgran fit's options; ``fixed`` NAME → None: --config's) asks
    for at ``params``; ``warn(line)`` gets each data warning, ``progress(describe)`` the start."""
    check_bead_diameter(request.bead_d, request.hstop_col)
    tables.check_distinct_columns(**{"theta-col": request.theta_col,
                                     "hstop-col": request.hstop_col,
                                     "sigma-col": request.sigma_col})
    config = {"phi": coulomb_angle(params), "ell": params.ell, "mu": params.mu}
    # Bare ``--fix NAME`` takes the --config value (phi: the Coulomb angle of γ, μ).
    fixed = {k: (config.get(k, math.nan) if v is None else v)
             for k, v in request.fixed.items()}
    if request.outcomes_file is not None:
        given = {"--data": request.data_files, "--sigma-col": request.sigma_col is not None,
                 "--start": request.start, "--bounds": request.bounds,
                 **{f"--fix {k}": True for k in sorted(set(fixed) - {"mu"})}}
        wrong = [flag for flag, value in given.items() if value]
        if wrong:
            raise InputError(f"{wrong[0]} does not apply to --outcomes, which fits Φ, ℓ and the "
                             "scatter of the runs and profiles μ; only --fix mu=VALUE applies "
                             "there; drop it")
    if request.posterior:
        require_emcee("--posterior")
    if request.posterior and (len(request.data_files) > 1 or (
            request.velocity_file is not None and not request.data_files
            and request.outcomes_file is None)):
        raise InputError("--posterior samples one H_stop table or one outcomes file; give a "
                         "single --data or --outcomes")
    if request.velocity_file is not None and len(request.data_files) > 1:
        raise InputError("--velocity with several --data tables: the velocities need one "
                         "(γ, μ, ℓ); give a single --data")
    u_col = request.u_col or {"surface": "u_surface", "mean": "u_mean"}[request.velocity_kind]
    vtable = (None if request.velocity_file is None else
              tables.load_velocity_table(request.velocity_file, request.theta_col,
                                         request.H_col, u_col))
    start = time.perf_counter()
    if request.outcomes_file is not None:
        check_values(fixed, "--fix", allow_limits=True)
        run = _outcomes_run(request, vtable, params, fixed.get("mu"))
    elif vtable is not None and not request.data_files:
        run = _velocity_only_run(vtable, params, request.velocity_kind)
    else:
        loaded = [load_table(f, request.theta_col, request.hstop_col, request.sigma_col, warn)
                  for f in (request.data_files or (None,))]
        kwargs = dict(fixed=fixed, start=request.start, bounds=request.bounds,
                      sigma_column=request.sigma_col, d=request.bead_d,
                      posterior=request.posterior, seed=request.seed)
        run = (_tables_run(loaded, params, kwargs) if len(loaded) > 1 else
               _table_run(loaded[0], vtable, params, kwargs, progress, request.velocity_kind))
    return _finish(start, *run)


def _finish(start, params, method, settings, results, fits, frame, figures, velocity, lines,
            warned):
    # OK when every fit that ran is ok, else the first not-ok one's status.
    status = next((f.status for f in (*fits, velocity and velocity.fit)
                   if f is not None and not f.ok), Status.OK)
    doc = sidecar("fit", params, method=method, settings=settings, results=results,
                  wall_time_s=time.perf_counter() - start, status=status)

    def write(out):
        drawn = figures()
        if frame is not None:
            out.write_csv("fit.csv", frame)
        if velocity is not None:
            out.write_csv("velocity.csv", velocity.frame)
            drawn.append(velocity.figure())
        for f in drawn:
            out.save_figure(f.file, f.fig, **f.save)
        if drawn:
            doc["figures"] = [{"file": f.file, "title": f.title, "caption": f.caption}
                              for f in drawn]
        out.write_json("fit.json", doc)

    return FitRun(write, tuple(lines + (velocity.summary_lines() if velocity else [])),
                  tuple(warned), status.ok)


def _table_run(loaded, vtable, params, kwargs, progress, kind):  # one table (+ --velocity)
    table, sigma, warnings = loaded
    name = table_name(table)
    if progress is not None:
        progress(lambda: f"fitting {name}")
    study = run_fit_study(table, params, sigma=sigma, warnings=warnings, **kwargs)
    velocity = velocity_after(vtable, study.stz_parameters(), study.results, f"fitted to {name}",
                              kind, study.stz.limit)
    return (study.fitted, FIT_METHOD, study.settings, study.results,
            [study.stz, study.posterior], study.frame,
            lambda: [fit_study_figure(study), *posterior_figures(study.posterior, name)],
            velocity, fit_summary_lines(study), study.results["warnings"][len(warnings):])


def _tables_run(loaded, params, kwargs):  # several tables, each fitted alone, one figure
    studies = [run_fit_study(t, params, sigma=sigma, warnings=w, **kwargs)
               for t, sigma, w in loaded]
    names = [table_name(s.table) for s in studies]
    columns = {s.table.hstop_column for s in studies}
    ylabel = _ylabel(columns.pop()) if len(columns) == 1 else "H_stop (column unit)"
    results = {"n_tables": len(studies),
               "tables": [dict(name=n, **s.results) for n, s in zip(names, studies)]}
    entries = [(n, s.table.theta_deg, s.table.hstop, lambda t, f=s.stz: np.exp(f.log_h(t)))
               for n, s in zip(names, studies)]
    lines = [line for k, (n, s) in enumerate(zip(names, studies), 1)
             for line in [f"── table {k} of {len(studies)}: {n} ──", *fit_summary_lines(s)]]
    bundled = [n for n, s in zip(names, studies) if s.table.bundled]
    title = f"H_stop(θ): STZ fits to {len(studies)} tables"
    caption = "; ".join(f"{n}: Φ = {s.stz.coulomb_angle_deg:.4g}°, ℓ = "
                        f"{s.stz.ell:.3g}, RMS {s.stz.rms:.3g}"
                        for n, s in zip(names, studies)) + ". Misfit: RMS of ln(H_model/H_data)."
    if bundled:
        caption += (" Bundled tables (" + ", ".join(bundled) + ") are sampled from "
                    "empirical fit laws, not raw measurements.")
    frame = pd.concat([s.frame.assign(table=n)[["table", *s.frame.columns]]
                       for n, s in zip(names, studies)], ignore_index=True)

    def figures():
        fig = tables_figure(entries, title=title, caption=caption, ylabel=ylabel)
        return [Figure("fit.png", fig, title, caption)]

    warned = [f"{n}: {w}" for n, s, (_, _, w0) in zip(names, studies, loaded)
              for w in s.results["warnings"][len(w0):]]
    return (params, FIT_METHOD, {"tables": [s.settings for s in studies]}, results,
            [s.stz for s in studies], frame, figures, None, lines, warned)


def _outcomes_run(request, vtable, params, mu_fixed=None):
    table = load_outcomes_table(request.outcomes_file, request.theta_col, request.H_col,
                                request.outcome_col)
    fitting.check_outcomes(table.theta_deg, table.H, table.flows,
                           f"outcomes file {table.source!r}")
    fit = fitting.fit_outcomes(table.theta_deg, table.H, table.flows, mu_fixed=mu_fixed)
    name = Path(table.source).name
    log_h = fit.log_h(table.theta_deg)
    lo, hi = fit.band(table.theta_deg)
    with np.errstate(invalid="ignore"):
        z = (np.log(table.H) - log_h) / fit.scatter
    labels = np.where(table.flows, "flows", "stops")
    frame = pd.DataFrame({"theta_deg": table.theta_deg, "H": table.H, "outcome": labels,
                          "hstop_model": np.exp(log_h), "hstop_model_lo": lo,
                          "hstop_model_hi": hi, "z": z,
                          "predicted": np.where(fit.predicted_flow, "flows", "stops"),
                          "correct": fit.correct})
    results = {
        "outcomes": {"file": table.source, "columns": dict(table.columns),
                     "n_outcomes": int(table.flows.size), "n_flows": int(table.flows.sum()),
                     "n_stops": int((~table.flows).sum())},
        "identifiable": fit.identifiable(),
        "scatter": {"value": None if fit.separable else fit.scatter,
                    "stderr": None if fit.separable else fit.scatter_stderr,
                    "meaning": "standard deviation of ln H about ln H_stop(theta) (probit)"
                               + ("; not determined: the outcomes are separable"
                                  if fit.separable else "")},
        "classification": {
            "n_correct": int(fit.correct.sum()), "n_total": int(fit.correct.size),
            "rule": "predicted to flow where H > H_stop(theta) of the fit",
            "angles_in_reverse_order": fitting.reversed_angles(table.theta_deg, table.H,
                                                               table.flows)[0],
            "misclassified": [{"row": int(i) + 2, "theta_deg": float(table.theta_deg[i]),
                               "H": float(table.H[i]), "outcome": str(labels[i]),
                               "hstop_model": float(np.exp(log_h[i]))}
                              for i in np.flatnonzero(~fit.correct)]},
        "separable": fit.separable,
        "negative_log_likelihood": fit.nll,
        "band": {"method": "delta method on the inverse Hessian of the NLL",
                 "level": fitting.LEVEL, "columns": ["hstop_model_lo", "hstop_model_hi"]},
        "status": fit.status, "success": fit.ok, "message": fit.message,
    }
    settings = {"tan_ref": fit.tan_ref, "scatter_bounds": list(fitting.SCATTER_BOUNDS),
                "ell_bounds": list(fitting.OUTCOMES_ELL_BOUNDS),
                "interval_threshold_chi2_1": fitting.CHI2_1_95}
    params_fit = (params.with_(gamma=fit.gamma, mu=fit.mu, ell=fit.ell) if fit.limit is None
                  else params.with_(ell=fit.ell))
    velocity = velocity_after(vtable, fit.stz_parameters(params), results,
                              f"fitted to the outcomes {name}", request.velocity_kind, fit.limit)
    if not fit.ok:
        raise SolverError(f"the outcomes fit did not converge: {fit.message}",
                          status=fit.status)
    lines = outcomes_summary_lines(fit, results)
    post = None
    if request.posterior:
        post = sample_outcomes(fit, table.theta_deg, table.H, table.flows, seed=request.seed)
        results["posterior"] = post.to_dict()
        lines += ["posterior (MCMC):", *(f"  {x}" for x in post.summary_lines())]
    results["warnings"] = [] if post is None or post.ok else [f"posterior: {post.message}"]

    def figures():
        return [_outcomes_figure(table, fit, f"H (column {request.H_col})", lines, post),
                *posterior_figures(post, f"the outcomes {name}")]

    return (params_fit, fitting.OUTCOMES_METHOD, settings, results, [fit, post], frame, figures,
            velocity, lines, results["warnings"])


def _velocity_only_run(vtable, params, kind):  # --velocity alone, at the given (γ, μ, ℓ)
    results = {"hstop_fit": None}
    velocity = velocity_after(vtable, params, results, "as given by --config and the overrides",
                              kind)
    f = velocity.fit
    results["note"] = ("no H_stop table fitted; (γ, μ, ℓ) as given. Only E0^(3/2)/√α is "
                       "determined: the parameters block writes E0 = scale^(2/3) at α = 1")
    return (params.with_(E0=f.scale ** (2.0 / 3.0), alpha=1.0), VELOCITY_METHOD, {"N": f.N},
            results, [f], None, list, velocity, [], [])
