"""``stzgran fit``: fit (γ, μ, ℓ) to an H_stop(θ) table and compare with peer models."""

import math

import click

from stzgran.cli.common import (Timer, max_seconds_option, note_progress, out_option,
                                parameter_options, report_written)
from stzgran.errors import InputError

#: Default wall-time budget (seconds): a fit of the bundled table takes about a second.
DEFAULT_MAX_SECONDS = 600.0
#: Parameters ``--fix``, ``--start`` and ``--bounds`` accept (H_stop depends on no other).
FIT_NAMES = ("gamma", "mu", "ell")


def _check_name(option, name):
    if name not in FIT_NAMES:
        extra = " (E0, alpha and eps0 do not enter H_stop)" if name in ("E0", "alpha", "eps0") else ""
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
    """Parse repeated NAME=VALUE items into a dict (bare NAME → None if allowed)."""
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
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{option} {item!r}: value must be finite and positive")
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
        if not (0 <= lo < hi):
            raise InputError(f"--bounds {item!r}: need 0 ≤ LO < HI")
        out[name] = (lo, hi)
    return out


@click.command()
@click.option("--data", "data_file", type=click.Path(dir_okay=False), default=None,
              help="CSV with a θ column (degrees) and an H_stop column "
                   "(default: the bundled Forterre & Pouliquen 2003 glass-bead table).")
@click.option("--theta-col", default="theta_deg", show_default=True,
              help="Column holding θ in degrees.")
@click.option("--hstop-col", default="hstop_d", show_default=True,
              help="Column holding H_stop (its unit becomes the unit of ℓ).")
@click.option("--fix", "fix_items", multiple=True, metavar="NAME[=VALUE]",
              help="Hold gamma, mu or ell fixed (at VALUE, or at the --config value); "
                   "repeatable.")
@click.option("--start", "start_items", multiple=True, metavar="NAME=VALUE",
              help="Start from this value (others from --config) instead of the "
                   "built-in multi-start; repeatable.")
@click.option("--bounds", "bound_items", multiple=True, metavar="NAME=LO:HI",
              help="Bounds of a free parameter (default gamma 0.01:1e5, mu 0.001:100, "
                   "ell 0.001:1000); repeatable.")
@parameter_options
@out_option
@max_seconds_option(DEFAULT_MAX_SECONDS)
def fit(data_file, theta_col, hstop_col, fix_items, start_items, bound_items, params, out_dir):
    """Fit γ, μ, ℓ of the STZ H_stop(θ) to a table, with errors and comparisons.

    Least squares on ln H_stop through the exact closed form H_stop = (2ℓ/q) arctan(1/q),
    q = √(γ tanθ tanh(μ tanθ) − 1), from several starts that keep every data angle
    above the Coulomb angle. Reports each parameter with its formal standard error,
    the correlation matrix, the condition number and the parameter combinations the data
    actually constrain; evaluates the paper's values (10.23, 0.98, 0.99) and fits two
    comparison models on the same misfit measure, RMS of ln(H_model/H_data): the
    empirical law L (tanθ2 − tanθ)/(tanθ − tanθ1) and the nonlocal granular fluidity
    model, (π/2) A d/√(tanθ − μs).

    Writes fit.json (sidecar with all results), fit.csv (theta_deg, hstop_data,
    hstop_model, residual, then each comparison model's H_stop) and fit.png.

    Example: stzgran fit --fix mu=0.98 --out results/
    """
    from stzgran.io.data import load_hstop_table, mark_bundled
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.studies.fit import FIT_METHOD, fit_study_figure, run_fit_study

    fixed = _assignments("--fix", fix_items, allow_bare=True)
    fixed = {k: (getattr(params, k) if v is None else v) for k, v in fixed.items()}
    start = _assignments("--start", start_items)
    bounds = _bounds(bound_items)
    table = mark_bundled(load_hstop_table(data_file, theta_col, hstop_col, min_rows=1))

    note_progress(lambda: f"fitting {data_file or 'the bundled table'}")
    with Timer() as timer:
        study = run_fit_study(table, params, fixed=fixed, start=start, bounds=bounds)
    stz, results = study.stz, study.results
    with OutputSet(out_dir) as out:
        out.write_csv("fit.csv", study.frame)
        out.save_figure("fit.png", fit_study_figure(study))
        out.write_json("fit.json", sidecar(
            "fit", study.fitted, method=FIT_METHOD, settings=study.settings,
            wall_time_s=timer.seconds,
            status="ok" if stz.success else "not converged", results=results))
    report_written(out.written)
    _print_summary(table, stz, results)


def _solver_note(entry):
    notes = []
    if not entry["success"]:
        notes.append(f"did not converge: {entry['message']}")
    bound = [k for k, d in entry["parameters"].items() if d.get("at_bound")]
    if bound:
        notes.append("at a bound: " + ", ".join(bound))
    return f"  [{'; '.join(notes)}]" if notes else ""


def _print_summary(table, stz, results):
    from pathlib import Path

    data = results["data"]
    click.echo(f"data: {Path(table.source).name}, columns {table.theta_column}, "
               f"{table.hstop_column}; {data['n_points']} points"
               + ("  [sampled from an empirical fit law, not raw measurements]"
                  if table.bundled else ""))
    click.echo("misfit: RMS of ln(H_model/H_data)")
    parts = []
    for name, value in stz.values.items():
        sym = {"gamma": "γ", "mu": "μ", "ell": "ℓ"}[name]
        if name in stz.fixed:
            parts.append(f"{sym} = {value:.6g} (fixed)")
        else:
            flag = f" [at {stz.at_bound[name]} bound]" if name in stz.at_bound else ""
            parts.append(f"{sym} = {value:.6g} ± {stz.std_errors[name]:.3g}{flag}")
    click.echo(f"STZ fit:  {', '.join(parts)};  RMS {stz.rms:.4g}; "
               f"Φ = {results['stz_fit']['coulomb_angle_deg']:.4g}°; "
               f"status {stz.status} ({stz.message}), {stz.total_nfev} evaluations")
    click.echo(f"  {stz.degeneracy.summary}")
    paper = results["paper"]
    click.echo(f"paper (γ, μ, ℓ) = (10.23, 0.98, 0.99): RMS {paper['rms_log_residual']:.4g}; "
               f"Φ = {paper['coulomb_angle_deg']:.4g}°")
    comp = results["comparison_models"]
    emp = comp["empirical_law"]
    if emp["fitted"]:
        p = {k: d["value"] for k, d in emp["parameters"].items()}
        click.echo(f"empirical law: L = {p['L']:.5g}, θ1 = {p['theta1_deg']:.5g}°, "
                   f"θ2 = {p['theta2_deg']:.5g}°; RMS {emp['rms_log_residual']:.3g}"
                   + ("  (the table was sampled from this law: fits to rounding)"
                      if table.bundled else "") + _solver_note(emp))
    ngf = comp["ngf"]
    if ngf["fitted"]:
        p = {k: d["value"] for k, d in ngf["parameters"].items()}
        click.echo(f"NGF: A·d = {p['A_d']:.4g}, μs = {p['mu_s']:.4g} "
                   f"(θs = {ngf['theta_s_deg']:.4g}°); RMS {ngf['rms_log_residual']:.4g}"
                   + _solver_note(ngf))
