"""``stzgran fit`` beyond one H_stop table: flow/arrest outcomes, surface velocities and
several tables at once.

Application layer (the numerics are imported when used, so that a plain table fit does
not pay for them): calls :mod:`stzgran.analysis.fitting.outcomes` and
:mod:`stzgran.analysis.fitting.velocity`, assembles the JSON results, the per-point tables and
the figures (with the words they draw, for the sidecar's ``figures`` list).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stzgran.errors import InputError
from stzgran.parameters import STZParameters


@dataclass(frozen=True)
class Figure:
    """A figure to write, with the exact title and caption it draws."""

    file: str
    fig: object
    title: str
    caption: str

    def entry(self) -> dict:
        return {"file": self.file, "title": self.title, "caption": self.caption}


@dataclass(frozen=True)
class OutcomesStudy:
    """The outcomes fit: ``fit`` (OutcomesFit), ``params`` (γ, μ, ℓ where finite, else the
    given ones), ``results`` (JSON-ready), ``frame`` (per outcome) and ``settings``."""

    table: object
    fit: object
    params: STZParameters
    results: dict
    frame: object
    settings: dict

    def figure(self, ylabel: str) -> Figure:
        from stzgran.plotting.calibration import outcomes_figure

        f, t = self.fit, self.table
        rep = f.report
        n_right = int(f.correct.sum())
        title = (f"Flow/arrest outcomes: STZ fit Φ = {rep.coulomb_angle_deg:.4g}°, "
                 f"ℓ = {rep.ell:.3g}")
        caption = (f"{Path(t.source).name}: {int(t.flows.sum())} flows, "
                   f"{int((~t.flows).sum())} stops; {n_right} of {t.flows.size} on the side "
                   f"of the curve their outcome says. Probit fit, scatter s = "
                   f"{f.scatter:.3g} in ln H. {rep.statement()}. Band: 95 % pointwise, "
                   "delta method" + (", μ held at the limit" if rep.limit else "") + ".")
        if f.separable:
            caption += (" The curve separates the outcomes without overlap: s is at its "
                        "lower bound and the curve's place in the gap is not determined.")
        fig = outcomes_figure(
            t.theta_deg, t.H, t.flows, f.correct,
            lambda th: np.exp(f.log_hstop(th)),
            lambda th: tuple(np.exp(b) for b in f.log_band(th)),
            curve_label=f"fitted H_stop(θ), s = {f.scatter:.3g}", title=title,
            caption=caption, ylabel=ylabel)
        return Figure("fit.png", fig, title, caption)


def run_outcomes_study(table, params: STZParameters, mu_fixed=None) -> OutcomesStudy:
    """Fit the STZ threshold to an :class:`stzgran.io.tables.OutcomesTable` (μ held at
    ``mu_fixed`` if given).

    Raises
    ------
    InputError
        Outcomes that bound nothing or cannot be ordered (see
        :func:`stzgran.analysis.fitting.outcomes.check_outcomes`).
    """
    import pandas as pd

    from stzgran.analysis.fitting import outcomes as oc

    where = f"outcomes file {table.source!r}"
    oc.check_outcomes(table.theta_deg, table.H, table.flows, where)
    fit = oc.fit_outcomes(table.theta_deg, table.H, table.flows, mu_fixed=mu_fixed)
    rep = fit.report
    log_h = fit.log_hstop(table.theta_deg)
    lo, hi = fit.log_band(table.theta_deg)
    with np.errstate(invalid="ignore"):
        z = (np.log(table.H) - log_h) / fit.scatter
    labels = np.where(table.flows, "flows", "stops")
    frame = pd.DataFrame({"theta_deg": table.theta_deg, "H": table.H, "outcome": labels,
                          "hstop_model": np.exp(log_h), "hstop_model_lo": np.exp(lo),
                          "hstop_model_hi": np.exp(hi), "z": z,
                          "predicted": np.where(fit.predicted_flow, "flows", "stops"),
                          "correct": fit.correct})
    wrong = np.flatnonzero(~fit.correct)
    finite = rep.limit is None
    gamma = rep.gamma
    params_fit = (params.with_(gamma=gamma, mu=fit.mu, ell=fit.ell) if finite
                  else params.with_(ell=fit.ell))
    results = {
        "outcomes": {"file": table.source, "columns": dict(table.columns),
                     "n_outcomes": int(table.flows.size), "n_flows": int(table.flows.sum()),
                     "n_stops": int((~table.flows).sum())},
        "identifiable": rep.to_dict(),
        "scatter": {"value": fit.scatter, "stderr": fit.scatter_stderr,
                    "meaning": "standard deviation of ln H about ln H_stop(theta) (probit)"},
        "stz_parameters": {"gamma": gamma if finite else None,
                           "mu": fit.mu if finite else None, "ell": fit.ell,
                           "note": None if finite else
                           f"{rep.limit}: gamma and mu are not finite there; "
                           "see identifiable"},
        "classification": {
            "n_correct": int(fit.correct.sum()), "n_total": int(fit.correct.size),
            "rule": "predicted to flow where H > H_stop(theta) of the fit",
            "angles_in_reverse_order": oc.reversed_angles(table.theta_deg, table.H,
                                                          table.flows)[0],
            "misclassified": [{"row": int(i) + 2, "theta_deg": float(table.theta_deg[i]),
                               "H": float(table.H[i]), "outcome": str(labels[i]),
                               "hstop_model": float(np.exp(log_h[i]))} for i in wrong]},
        "separable": fit.separable,
        "negative_log_likelihood": fit.nll,
        "band": {"method": "delta method on the inverse Hessian of the NLL", "level": 0.95,
                 "columns": ["hstop_model_lo", "hstop_model_hi"]},
        "success": fit.ok, "message": fit.message,
    }
    settings = {"likelihood": oc.OUTCOMES_METHOD, "tan_ref": fit.tan_ref,
                "scatter_bounds": list(oc.SCATTER_BOUNDS), "ell_bounds": list(oc.ELL_BOUNDS),
                "interval_threshold_chi2_1": oc.CHI2_1_95}
    return OutcomesStudy(table, fit, params_fit, results, frame, settings)


@dataclass(frozen=True)
class VelocityStudy:
    """The velocity-scale fit: ``fit`` (VelocityFit), ``results``, ``frame``, and where
    (γ, μ, ℓ) came from."""

    table: object
    fit: object
    results: dict
    frame: object
    parameter_source: str

    def figure(self) -> Figure:
        from stzgran.plotting.calibration import velocity_figure
        from stzgran.solvers.steady import steady_profile

        f = self.fit
        error = f" ± {f.stderr:.2g}" if np.isfinite(f.stderr) else " (one layer, no error)"
        title = f"Surface velocities: E0^(3/2)/√α = {f.scale:.5g}{error}"
        caption = (f"{Path(self.table.source).name}: {f.u.size} steady layers; model = "
                   f"nonlocal steady solver (N = {f.N}) at γ = {f.params.gamma:.4g}, "
                   f"μ = {f.params.mu:.4g}, ℓ = {f.params.ell:.4g} ({self.parameter_source}),"
                   f" times the fitted scale; RMS of ln(u_model/u_data) {f.rms:.3g}. "
                   f"Implied flow-rule slope β = {f.beta:.4g}.")

        def model_u(theta, heights):
            return np.array([f.scale * steady_profile(theta, h, f.params, f.N).u[-1]
                             for h in heights])

        fig = velocity_figure(f.theta_deg, f.H, f.u, model_u, title=title, caption=caption)
        return Figure("velocity.png", fig, title, caption)


def run_velocity_study(table, params: STZParameters, parameter_source: str,
                       limit=None) -> VelocityStudy:
    """Fit E0^{3/2}/√α to a :class:`stzgran.io.tables.VelocityTable` at ``params``.

    Parameters
    ----------
    parameter_source : str
        Where (γ, μ, ℓ) come from, for the report ("fitted to …", "as given").
    limit : str, optional
        The H_stop fit's μ limit, if any: velocities need a finite μ (they depend on μ
        apart from the gain), so a limit is refused.
    """
    import pandas as pd

    from stzgran.analysis.fitting.velocity import fit_velocity_scale

    if limit is not None:
        raise InputError(f"the H_stop fit prefers the {limit} limit, where γ and μ are not "
                         "finite and the velocities are not defined; hold μ at a finite "
                         "value with --fix mu=VALUE, or fit the velocities alone at given "
                         "parameters")
    fit = fit_velocity_scale(table.theta_deg, table.H, table.u, params,
                             where=f"velocity file {table.source!r}")
    frame = pd.DataFrame({"theta_deg": fit.theta_deg, "H": fit.H, "u_data": fit.u,
                          "u_model": fit.scale * fit.u_unit, "residual": fit.residuals,
                          "hstop_model": fit.hstop, "ubar_model": fit.scale * fit.ubar_unit})
    results = fit.to_dict()
    results["file"] = table.source
    results["columns"] = dict(table.columns)
    results["parameter_source"] = parameter_source
    return VelocityStudy(table, fit, results, frame, parameter_source)


def tables_summary_figure(studies, ylabel: str) -> Figure:
    """Every table's data and STZ fit in one figure (``--data A --data B``)."""
    from stzgran.plotting.calibration import tables_figure

    entries, parts = [], []
    for s in studies:
        name = table_name(s.table)
        entries.append((name, s.table.theta_deg, s.table.hstop,
                        lambda t, f=s.stz: np.exp(f.log_h(t))))
        ident = s.results["identifiable"]
        parts.append(f"{name}: Φ = {ident['coulomb_angle_deg']['value']:.4g}°, "
                     f"ℓ = {ident['ell']['value']:.3g}, RMS {s.stz.rms:.3g}")
    bundled = [table_name(s.table) for s in studies if s.table.bundled]
    title = f"H_stop(θ): STZ fits to {len(studies)} tables"
    caption = "; ".join(parts) + ". Misfit: RMS of ln(H_model/H_data)."
    if bundled:
        caption += (" Bundled tables (" + ", ".join(bundled) + ") are sampled from "
                    "empirical fit laws, not raw measurements.")
    return Figure("fit.png", tables_figure(entries, title=title, caption=caption,
                                           ylabel=ylabel), title, caption)


def fitted_parameters(study) -> STZParameters | None:
    """(γ, μ, ℓ) of an H_stop table fit as a parameter set; None at a μ limit (γ or μ
    not finite)."""
    values = study.fitted.values
    if not all(np.isfinite(v) for v in values.values()):
        return None
    return study.fitted.params.with_(**values)


def table_name(table) -> str:
    """The bundled name of a table, else its file name."""
    return table.bundled_entry.name if table.bundled_entry else Path(table.source).name


def tables_frame(studies):
    """Per-point rows of every table, with a first column ``table``."""
    import pandas as pd

    frames = []
    for s in studies:
        f = s.frame.copy()
        f.insert(0, "table", table_name(s.table))
        frames.append(f)
    return pd.concat(frames, ignore_index=True)


# --------------------------------------------------------------------------- velocities


def velocity_table(velocity_file, data_files, outcomes_file, cols):
    """Check the combination of options and read the velocity table (None without one)."""
    from stzgran.io.tables import load_velocity_table

    if outcomes_file is not None and data_files:
        raise InputError("give --data or --outcomes, not both: each fits H_stop(θ) on its own")
    if velocity_file is None:
        return None
    if len(data_files) > 1:
        raise InputError("--velocity with several --data tables: the velocities need one "
                         "(γ, μ, ℓ); give a single --data")
    return load_velocity_table(velocity_file, cols["theta"], cols["H"], cols["u"])


def velocity_after(vtable, params, results, source, limit=None):
    """Fit the velocity scale at ``params`` and add it to ``results`` (None without a
    table)."""
    if vtable is None:
        return None
    if limit is None:
        limit = (results.get("identifiable") or {}).get("mu", {}).get("limit")
    study = run_velocity_study(vtable, params, source, limit=limit)
    results["velocity_scale"] = study.results["velocity_scale"]
    results["velocity"] = study.results
    return study


def write_velocity(out, velocity) -> Figure | None:
    """velocity.csv and velocity.png into ``out``; the drawn :class:`Figure` (None
    without a velocity fit)."""
    if velocity is None:
        return None
    out.write_csv("velocity.csv", velocity.frame)
    drawn = velocity.figure()
    out.save_figure(drawn.file, drawn.fig)
    return drawn


def with_figures(sc: dict, velocity_drawn, figures=()) -> dict:
    """Add the drawn figures' words (``figures``, then the velocity figure if drawn) to
    the sidecar's ``figures`` list."""
    entries = list(sc.get("figures", [])) + [f.entry() for f in figures]
    if velocity_drawn is not None:
        entries.append(velocity_drawn.entry())
    if entries:
        sc["figures"] = entries
    return sc
