"""``stzgran fit``: fit (γ, μ, ℓ) to an H_stop(θ) table and compare with peer models."""

import math

import click

from stzgran.cli.common import (Timer, max_seconds_option, note_progress, out_option,
                                parameter_options, report_written)
from stzgran.errors import InputError

#: Resolution of fit.png: 7 × 5.6 inches at 100 dpi is 700 × 560 pixels, enough for its
#: 7-point legend and caption; rendering cost grows with the pixel count.
FIGURE_DPI = 100
#: Names ``--fix``, ``--start`` and ``--bounds`` accept: the fit's coordinates, the
#: Coulomb angle Φ (degrees), ℓ and μ (H_stop depends on nothing else).
FIT_NAMES = ("phi", "ell", "mu")
#: Default wall-time budget (seconds): a fit of the bundled table takes about a second.
DEFAULT_MAX_SECONDS = 600.0


def _check_name(option, name):
    if name not in FIT_NAMES:
        extra = (" (γ is not a coordinate of the fit: fix phi, the Coulomb angle in "
                 "degrees, with mu; γ = 1/(tanΦ tanh(μ tanΦ)))" if name == "gamma" else
                 " (E0, alpha and eps0 do not enter H_stop)"
                 if name in ("E0", "alpha", "eps0") else "")
        raise InputError(f"{option} {name!r}: unknown or unfittable parameter; choose among "
                         f"{', '.join(FIT_NAMES)}{extra}")


def _number(option, item, text):
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{option} {item!r}: {text!r} is not a number") from None
    if math.isnan(value):
        raise InputError(f"{option} {item!r}: value is NaN")
    return value


def _assignments(option, items, allow_bare=False):
    """Parse repeated NAME=VALUE items into a dict (bare NAME → None if allowed).

    ``--fix mu=0`` and ``--fix mu=inf`` fix the μ limits; every other value must be
    finite and positive.
    """
    out = {}
    for item in items:
        name, sep, text = (s.strip() for s in item.partition("="))
        _check_name(option, name)
        if name in out:
            raise InputError(f"{option}: {name} given twice")
        if not sep:
            if not allow_bare:
                raise InputError(f"{option} {item!r}: expected NAME=VALUE, e.g. mu=0.98")
            out[name] = None
            continue
        value = _number(option, item, text)
        limit_ok = option == "--fix" and name == "mu" and value >= 0
        if not (limit_ok or (math.isfinite(value) and value > 0)):
            raise InputError(f"{option} {item!r}: value must be finite and positive"
                             + (" (mu may also be 0 or inf, the limits)"
                                if option == "--fix" and name == "mu" else ""))
        out[name] = value
    return out


def _bounds(items):
    """Parse repeated NAME=LO:HI items (``inf`` allowed for HI)."""
    out = {}
    for item in items:
        name, sep, text = (s.strip() for s in item.partition("="))
        _check_name("--bounds", name)
        lo_text, colon, hi_text = text.partition(":")
        if not sep or not colon:
            raise InputError(f"--bounds {item!r}: expected NAME=LO:HI, e.g. mu=0.01:10")
        if name in out:
            raise InputError(f"--bounds: {name} given twice")
        lo, hi = _number("--bounds", item, lo_text), _number("--bounds", item, hi_text)
        if not (0 <= lo < hi) or math.isinf(lo):
            raise InputError(f"--bounds {item!r}: need 0 ≤ LO < HI with LO finite")
        if name == "phi" and hi > 90:
            raise InputError(f"--bounds {item!r}: phi is an angle in degrees, below 90")
        out[name] = (lo, hi)
    return out


def _fixed_values(fixed, params):
    """Bare ``--fix NAME`` takes the --config value (phi: the Coulomb angle of γ, μ)."""
    from stzgran.model.stz import coulomb_angle

    config = {"phi": coulomb_angle(params), "ell": params.ell, "mu": params.mu}
    return {k: (config[k] if v is None else v) for k, v in fixed.items()}


@click.command()
@click.option("--data", "data_files", multiple=True, metavar="FILE|NAME",
              help="H_stop table: a CSV with a header row, a θ column in degrees and one "
                   "H_stop column (its unit becomes the unit of ℓ), one row per angle; or a "
                   "bundled table's name (see --list-data). Repeat to fit several tables "
                   "into one figure (default: forterre-pouliquen-2003).")
@click.option("--list-data", is_flag=True,
              help="List the bundled tables' names with their provenance, and exit.")
@click.option("--theta-col", default="theta_deg", show_default=True,
              help="Column holding θ in degrees.")
@click.option("--hstop-col", default="hstop_d", show_default=True,
              help="Column holding H_stop (its unit becomes the unit of ℓ).")
@click.option("--sigma-col", default=None, metavar="NAME",
              help="Column of absolute uncertainties of H_stop (its unit, > 0): weighted "
                   "fit, with χ²/dof and its p-value.")
@click.option("--d", "bead_d", type=float, default=None, metavar="VALUE",
              help="Bead diameter in the table's length unit (> 0): also report ℓ/d and "
                   "the NGF A per grain.")
@click.option("--outcomes", "outcomes_file", type=click.Path(dir_okay=False), default=None,
              help="Fit flow/arrest outcomes instead of a table: a CSV with a header row and "
                   "columns θ (degrees), H and outcome (flows or stops), one row per run.")
@click.option("--velocity", "velocity_file", type=click.Path(dir_okay=False), default=None,
              help="Also fit the velocity scale E0^(3/2)/√α to a CSV of steady surface "
                   "velocities (columns θ in degrees, H, u_surface; model units at ρg = 1), "
                   "at the fitted (γ, μ, ℓ), or at the given ones without --data/--outcomes.")
@click.option("--H-col", "H_col", default="H", show_default=True,
              help="Column holding the layer height H (--outcomes, --velocity).")
@click.option("--outcome-col", default="outcome", show_default=True,
              help="Column holding the outcome, flows or stops (--outcomes).")
@click.option("--u-col", default="u_surface", show_default=True,
              help="Column holding the surface velocity (--velocity).")
@click.option("--fix", "fix_items", multiple=True, metavar="NAME[=VALUE]",
              help="Hold phi (Coulomb angle, degrees), ell or mu fixed, at VALUE or at "
                   "the --config value; mu=0 and mu=inf are the two limit models; "
                   "repeatable.")
@click.option("--start", "start_items", multiple=True, metavar="NAME=VALUE",
              help="First start of phi, ell or mu (the scan over μ still runs); "
                   "repeatable.")
@click.option("--bounds", "bound_items", multiple=True, metavar="NAME=LO:HI",
              help="Bounds of phi (degrees, default 0:θ_min), ell (default 0:inf) or "
                   "mu (default 0:inf); repeatable.")
@parameter_options
@out_option
@max_seconds_option(DEFAULT_MAX_SECONDS)
def fit(data_files, list_data, theta_col, hstop_col, sigma_col, bead_d, outcomes_file,
        velocity_file, H_col, outcome_col, u_col, fix_items, start_items, bound_items, params,
        out_dir):
    """Fit the STZ H_stop(θ) to a table in the parameters it determines, Φ, ℓ and μ.

    Least squares on ln H_stop through the exact closed form H_stop = (2ℓ/q) arctan(1/q),
    q² = A − 1, A = tanθ tanh(μ tanθ)/(tanΦ tanh(μ tanΦ)), with Φ the Coulomb angle.
    Reports Φ and ℓ with standard errors, μ with its 95 % profile-likelihood interval
    over [0, ∞] (or the limit the data prefer, μ → 0: A = (tanθ/tanΦ)², μ → ∞:
    A = tanθ/tanΦ), γ, μ, ℓ where finite, correlations and the condition number; a 95 %
    pointwise band of H_stop(θ); and a comparison, on the same misfit, with the NGF
    model, Pouliquen's rational and 1999 exponential laws, and the predictions of the
    STZ paper's values and of the NGF's published glass-bead calibration.

    Writes fit.json (sidecar with all results), fit.csv (theta_deg, hstop_data,
    hstop_model, residual, hstop_model_lo, hstop_model_hi, then the other models'
    H_stop) and fit.png.

    Example: stzgran fit --fix mu=0 --out results/
    """
    from stzgran.io import data_checks
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.studies.calibration import fitted_parameters, table_name
    from stzgran.studies.fit import BEAD_COLUMN, FIT_METHOD, fit_study_figure, run_fit_study

    from stzgran.cli import fit_modes

    if list_data:
        fit_modes.list_data()
        return
    if bead_d is not None and not (math.isfinite(bead_d) and bead_d > 0):
        raise InputError(f"--d {bead_d:g}: the bead diameter must be finite and positive")
    if bead_d is not None and hstop_col == BEAD_COLUMN and bead_d != 1.0:
        raise InputError(f"--d {bead_d:g}: column {BEAD_COLUMN} is already in bead "
                         "diameters (d = 1 in its unit); drop --d or name a column in "
                         "another unit with --hstop-col")
    data_checks.check_distinct_columns(**{"theta-col": theta_col, "hstop-col": hstop_col,
                                          "sigma-col": sigma_col})
    fixed = _fixed_values(_assignments("--fix", fix_items, allow_bare=True), params)
    start = _assignments("--start", start_items)
    bounds = _bounds(bound_items)
    cols = {"theta": theta_col, "H": H_col, "outcome": outcome_col, "u": u_col}
    vtable = fit_modes.velocity_table(velocity_file, data_files, outcomes_file, cols)
    if outcomes_file is not None:
        fit_modes.run_outcomes(outcomes_file, cols, vtable, params, out_dir,
                               fit_modes.outcomes_fix(fixed, start, bounds))
        return
    if vtable is not None and not data_files:
        fit_modes.run_velocity_only(vtable, params, out_dir)
        return
    loaded = [_load_table(f, theta_col, hstop_col, sigma_col)
              for f in (data_files or (None,))]
    kwargs = dict(fixed=fixed, start=start, bounds=bounds, sigma_column=sigma_col, d=bead_d)
    if len(loaded) > 1:
        fit_modes.run_tables(loaded, params, out_dir, kwargs, print_summary=_print_summary)
        return
    table, sigma, warnings = loaded[0]

    note_progress(lambda: f"fitting {table_name(table)}")
    with Timer() as timer:
        study = run_fit_study(table, params, sigma=sigma, warnings=warnings, **kwargs)
        velocity = fit_modes.velocity_after(vtable, fitted_parameters(study), study.results,
                                            f"fitted to {table_name(table)}")
    fig, words = fit_study_figure(study)
    doc = sidecar("fit", study.fitted, method=FIT_METHOD, settings=study.settings,
                  wall_time_s=timer.seconds, status="ok", results=study.results)
    doc["figures"] = [{"file": "fit.png", **words}]
    with OutputSet(out_dir) as out:
        out.write_csv("fit.csv", study.frame)
        out.save_figure("fit.png", fig, dpi=FIGURE_DPI, tight=False)
        fit_modes.write_velocity(out, velocity)
        out.write_json("fit.json", fit_modes.with_figures(doc, velocity))
    report_written(out.written)
    _print_summary(study)
    fit_modes.print_velocity(velocity)


def _load_table(data_file, theta_col, hstop_col, sigma_col):
    """One --data table, checked: (table, σ or None, sanity warnings printed)."""
    from stzgran.io import data_checks
    from stzgran.io.data import load_hstop_table, mark_bundled

    data_checks.check_file_size(data_file)
    table = mark_bundled(load_hstop_table(data_file, theta_col, hstop_col, min_rows=1))
    data_checks.check_rows(table.theta_deg.size, table.source)
    sigma = (None if sigma_col is None else
             data_checks.load_sigma(table.source, sigma_col, table.theta_deg.size))
    warnings = data_checks.sanity_warnings(table.theta_deg, table.hstop)
    for line in warnings:
        click.echo(f"Warning: {line}", err=True)
    return table, sigma, warnings


def _print_summary(study):
    from pathlib import Path

    table, stz, results = study.table, study.stz, study.results
    rep = stz.report
    data = results["data"]
    click.echo(f"data: {Path(table.source).name}, columns {table.theta_column}, "
               f"{table.hstop_column}; {data['n_points']} points"
               + ("  [sampled from an empirical fit law, not raw measurements]"
                  if table.bundled else ""))
    fixed = rep.fixed or {}
    phi = ("(fixed)" if "phi" in fixed else f"± {rep.coulomb_angle_stderr_deg:.2g}°")
    ell = "(fixed)" if "ell" in fixed else f"± {rep.ell_stderr:.3g}"
    flags = "".join(f"  [{'Φ' if k == 'phi' else 'ℓ'} at its {side} bound]"
                    for k, side in (rep.at_bound or {}).items())
    click.echo(f"STZ fit: Φ = {rep.coulomb_angle_deg:.5g}° {phi}, ℓ = {rep.ell:.5g} {ell}"
               + flags)
    click.echo(f"  {rep.statement()}")
    gamma, mu = rep.gamma, rep.mu_value
    parts = [f"γ = {gamma:.5g}" if math.isfinite(gamma) else "γ → ∞",
             "μ → 0" if rep.limit == "mu->0" else "μ → ∞" if math.isinf(mu)
             else f"μ = {mu:.5g}", f"ℓ = {rep.ell:.5g}"]
    if rep.limit == "mu->0":
        parts.append(f"γμ = 1/tan²Φ = {results['identifiable']['gamma_mu']:.5g}")
    click.echo(f"  γ, μ, ℓ: {', '.join(parts)}")
    misfit = f"  misfit: RMS ln(H_model/H_data) {stz.rms:.4g}"
    if stz.weighted:
        chi = results["goodness_of_fit"]
        misfit += (f"; χ²/dof = {stz.cost:.4g}/{stz.dof} = {chi['chi2_per_dof']:.4g}, "
                   f"p = {chi['chi2_pvalue']:.3g}" if stz.dof > 0 else "; no dof left")
    click.echo(misfit)
    names = {"phi": "Φ", "ln_ell": "ln ℓ", "m": "m(μ)"}
    corr = stz.correlation
    pairs = [f"{names[a]}–{names[b]} {corr[i, j]:+.3f}"
             for i, a in enumerate(stz.cov_coordinates)
             for j, b in enumerate(stz.cov_coordinates) if j > i]
    click.echo(f"  correlations: {', '.join(pairs) if pairs else 'one coordinate'}; "
               f"condition number {stz.condition_number:.3g} over "
               f"({', '.join(names[c] for c in stz.cov_coordinates)}); "
               f"{stz.nfev} evaluations")
    bead = results["bead_diameter"]
    if bead is not None and bead["from"] == "--d":
        a = bead["ngf_A_per_grain"]
        click.echo(f"  ℓ/d = {bead['ell_over_d']:.4g}"
                   + (f"; NGF A per grain = {a:.4g}" if a is not None else ""))
    click.echo("model comparison (same data, same misfit; p = parameters fitted, "
               "0 = a prediction):")
    width = max(len(e.name) for e in study.comparison)
    click.echo(f"  {'model':<{width}}  p  {'RMS ln':>9}  {'AIC':>9}  {'BIC':>9}  "
               f"{'LOO RMS':>9}")
    for e in study.comparison:
        loo = _g(e.loo_rms_log)
        if e.loo_jammed and e.loo_jammed < e.n_points:
            loo = f"{_g(e.loo_rms_finite).strip()} + {e.loo_jammed} ∞"
        click.echo(f"  {e.name:<{width}}  {e.n_params}  {_g(e.rms_log)}  {_g(e.aic)}  "
                   f"{_g(e.bic)}  {loo:>9}")
    for e in study.comparison:
        if e.note:
            click.echo(f"  {e.name}: {e.note}")
    if any(e.loo_jammed for e in study.comparison):
        click.echo("  LOO 'x + k ∞': RMS x over the other points; at k points the model "
                   "refitted without that point jams at every height there")


def _g(x) -> str:
    return f"{'∞' if x == math.inf else '-∞' if x == -math.inf else f'{x:.4g}':>9}"
