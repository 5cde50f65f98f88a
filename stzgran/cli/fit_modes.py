"""The modes of ``stzgran fit`` beyond one H_stop table: ``--list-data``, several
``--data`` tables, ``--outcomes`` and ``--velocity`` (the command itself is
:mod:`stzgran.cli.fit`)."""

from __future__ import annotations

from pathlib import Path

import click

from stzgran.cli.common import Timer, report_written
from stzgran.errors import InputError, SolverError

#: Misclassified outcomes printed in the summary (all are in fit.json and fit.csv).
MAX_LISTED = 10


def list_data() -> None:
    """Print each bundled table's name, file and provenance."""
    from stzgran.io.data import BUNDLED_TABLES, DEFAULT_HSTOP_COLUMN, bundled_table_path

    for k, t in enumerate(BUNDLED_TABLES):
        n_rows = sum(1 for _ in open(bundled_table_path(t.file), encoding="utf-8")) - 1
        click.echo(f"{t.name}{'  (default)' if k == 0 else ''}")
        click.echo(f"  file {t.file}, {n_rows} rows, columns theta_deg, hstop_mm, "
                   f"{DEFAULT_HSTOP_COLUMN} (fitted: {DEFAULT_HSTOP_COLUMN})")
        click.echo(f"  {t.provenance}")
    click.echo("All are sampled from published fit laws for glass beads (d = 0.5 mm), kept "
               "where 1.5 d ≤ H_stop ≤ 35 d: not raw measurements. Full account: "
               "stzgran/data/README.md.")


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
    from stzgran.studies.calibration import run_velocity_study

    if vtable is None:
        return None
    if limit is None:
        limit = (results.get("identifiable") or {}).get("mu", {}).get("limit")
    study = run_velocity_study(vtable, params, source, limit=limit)
    results["velocity_scale"] = study.results["velocity_scale"]
    results["velocity"] = study.results
    return study


def write_velocity(out, velocity) -> None:
    """velocity.csv and velocity.png (nothing without a velocity fit)."""
    if velocity is None:
        return
    out.write_csv("velocity.csv", velocity.frame)
    velocity.drawn = velocity.figure()
    out.save_figure(velocity.drawn.file, velocity.drawn.fig)


def with_figures(sc: dict, velocity, figures=()) -> dict:
    """Add the drawn figures' words to the sidecar's ``figures`` list."""
    entries = list(sc.get("figures", [])) + [f.entry() for f in figures]
    if velocity is not None and getattr(velocity, "drawn", None) is not None:
        entries.append(velocity.drawn.entry())
    if entries:
        sc["figures"] = entries
    return sc


def print_velocity(velocity) -> None:
    if velocity is None:
        return
    f = velocity.fit
    click.echo(f"velocity: {Path(velocity.table.source).name}, {f.u.size} layers, at "
               f"γ = {f.params.gamma:.6g}, μ = {f.params.mu:.6g}, ℓ = {f.params.ell:.6g} "
               f"({velocity.parameter_source})")
    if f.u.size < 2:
        click.echo(f"  velocity scale E0^(3/2)/√α = {f.scale:.6g} (one layer: no error "
                   f"estimate); flow-rule β = {f.beta:.4g} at that layer")
        return
    click.echo(f"  velocity scale E0^(3/2)/√α = {f.scale:.6g} ± {f.stderr:.2g}; RMS of "
               f"ln(u_model/u_data) {f.rms:.3g}; flow-rule β = {f.beta:.4g} ± "
               f"{f.beta_stderr:.2g} (scatter of the model's flows about β H/H_stop "
               f"{f.beta_scatter:.2g})")


def run_velocity_only(vtable, params, out_dir) -> None:
    """--velocity alone: the scale at the --config/override (γ, μ, ℓ), no H_stop fit."""
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.analysis.fitting.velocity import VELOCITY_METHOD

    results = {"hstop_fit": None}
    with Timer() as timer:
        velocity = velocity_after(vtable, params, results, "as given by --config and the overrides")
    f = velocity.fit
    scale = f.scale
    fitted = params.with_(E0=scale ** (2.0 / 3.0), alpha=1.0)
    results["note"] = ("no H_stop table fitted; (γ, μ, ℓ) as given. The parameters block "
                       "writes the fitted scale as E0 = scale^(2/3) at α = 1 (only "
                       "E0^(3/2)/√α is determined)")
    with OutputSet(out_dir) as out:
        write_velocity(out, velocity)
        out.write_json("fit.json", with_figures(sidecar(
            "fit", fitted, method=VELOCITY_METHOD, settings={"N": f.N},
            wall_time_s=timer.seconds, results=results), velocity))
    report_written(out.written)
    print_velocity(velocity)


def outcomes_fix(fixed, start, bounds):
    """μ to hold for --outcomes: only ``--fix mu`` applies there."""
    other = sorted(set(fixed) - {"mu"})
    if other or start or bounds:
        what = (f"--fix {other[0]}" if other else "--start" if start else "--bounds")
        raise InputError(f"{what} does not apply to --outcomes, which fits Φ, ℓ and the "
                         "scatter and profiles μ; only --fix mu=VALUE is accepted there")
    return fixed.get("mu")


def run_outcomes(path, cols, vtable, params, out_dir, mu_fixed=None) -> None:
    """--outcomes FILE (and optionally --velocity): the probit fit and its outputs."""
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.io.tables import load_outcomes_table
    from stzgran.analysis.fitting.outcomes import OUTCOMES_METHOD
    from stzgran.studies.calibration import run_outcomes_study

    table = load_outcomes_table(path, cols["theta"], cols["H"], cols["outcome"])
    with Timer() as timer:
        study = run_outcomes_study(table, params, mu_fixed=mu_fixed)
        velocity = velocity_after(vtable, study.params, study.results,
                                  f"fitted to the outcomes {Path(path).name}",
                                  limit=study.fit.report.limit)
    results = study.results
    if not study.fit.ok:
        raise SolverError(f"the outcomes fit did not converge: {study.fit.message}")
    with OutputSet(out_dir) as out:
        out.write_csv("fit.csv", study.frame)
        drawn = study.figure(f"H (column {cols['H']})")
        out.save_figure(drawn.file, drawn.fig)
        write_velocity(out, velocity)
        out.write_json("fit.json", with_figures(sidecar(
            "fit", study.params, method=OUTCOMES_METHOD, settings=study.settings,
            wall_time_s=timer.seconds, results=results), velocity, [drawn]))
    report_written(out.written)
    _print_outcomes(study)
    print_velocity(velocity)


def _print_outcomes(study) -> None:
    fit, res = study.fit, study.results
    o = res["outcomes"]
    rep = fit.report
    click.echo(f"outcomes: {Path(o['file']).name}, {o['n_outcomes']} runs "
               f"({o['n_flows']} flows, {o['n_stops']} stops); probit on "
               "ln H − ln H_stop(θ)")
    click.echo(f"  Φ = {rep.coulomb_angle_deg:.5g}° ± {rep.coulomb_angle_stderr_deg:.2g}°, "
               f"ℓ = {rep.ell:.5g} ± {rep.ell_stderr:.2g}; {rep.statement()}")
    click.echo(f"  scatter s = {fit.scatter:.4g} ± {fit.scatter_stderr:.2g} in ln H"
               + ("  [at its lower bound: the outcomes are separable]" if fit.separable
                  else ""))
    p = res["stz_parameters"]
    if p["gamma"] is not None:
        click.echo(f"  γ = {p['gamma']:.6g}, μ = {p['mu']:.6g}, ℓ = {p['ell']:.6g}")
    c = res["classification"]
    click.echo(f"  classified right: {c['n_correct']} of {c['n_total']}")
    shown = c["misclassified"][:MAX_LISTED]
    for m in shown:
        click.echo(f"    row {m['row']}: θ = {m['theta_deg']:g}°, H = {m['H']:g} "
                   f"{m['outcome']}, fitted H_stop {m['hstop_model']:.4g}")
    if c["angles_in_reverse_order"]:
        click.echo("  angles where every stop is thicker than every flow (fitted as scatter): "
                   + ", ".join(f"{t:g}°" for t in c["angles_in_reverse_order"]))
    if len(c["misclassified"]) > len(shown):
        click.echo(f"    … and {len(c['misclassified']) - len(shown)} more (fit.json, fit.csv)")


def run_tables(loaded, params, out_dir, kwargs, *, print_summary) -> None:
    """Several --data tables: each fitted alone, all drawn in one figure.

    ``loaded`` holds (table, σ or None, warnings) per table; ``kwargs`` the fit options
    common to all (fixed, start, bounds, sigma_column, d).
    """
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.studies.calibration import tables_frame, tables_summary_figure, table_name
    from stzgran.studies.fit import FIT_METHOD, _ylabel, run_fit_study

    with Timer() as timer:
        studies = [run_fit_study(t, params, sigma=sigma, warnings=w, **kwargs)
                   for t, sigma, w in loaded]
    columns = {s.table.hstop_column for s in studies}
    ylabel = (_ylabel(columns.pop(), kwargs.get("d")) if len(columns) == 1
              else "H_stop (column unit)")
    results = {"n_tables": len(studies),
               "tables": [dict(name=table_name(s.table), **s.results) for s in studies]}
    with OutputSet(out_dir) as out:
        out.write_csv("fit.csv", tables_frame(studies))
        drawn = tables_summary_figure(studies, ylabel)
        out.save_figure(drawn.file, drawn.fig)
        out.write_json("fit.json", with_figures(sidecar(
            "fit", params, method=FIT_METHOD,
            settings={"tables": [s.settings for s in studies]}, wall_time_s=timer.seconds,
            status="ok", results=results), None, [drawn]))
    report_written(out.written)
    for k, s in enumerate(studies, 1):
        click.echo(f"── table {k} of {len(studies)}: {table_name(s.table)} ──")
        print_summary(s)
