"""``stzgran fit`` as a study: the mode its options ask for, the study that mode runs, the
files it writes and the summary lines it prints.

The modes: one H_stop table (with ``--velocity`` optionally), several ``--data`` tables,
``--outcomes`` (flow/arrest runs, optionally with ``--velocity``), ``--velocity`` alone and
``--list-data``. :func:`run_fit` returns a :class:`FitRun` whose ``write`` puts the files
into an :class:`stzgran.io.output.OutputSet` and whose ``lines`` the command echoes; the
command itself (:mod:`stzgran.cli.fit`) only parses options.

The numerics are imported when used, so that loading this module (and ``stzgran --help``)
costs nothing.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from stzgran.errors import InputError, SolverError

#: Resolution of fit.png: 7 × 5.6 inches at 100 dpi is 700 × 560 pixels, enough for its
#: 7-point legend and caption; rendering cost grows with the pixel count.
FIGURE_DPI = 100


@dataclass(frozen=True)
class FitRequest:
    """What ``stzgran fit`` was asked for (its parsed options).

    Attributes
    ----------
    data_files : tuple of str
        ``--data`` tables (files or bundled names); empty for the default table.
    theta_col, hstop_col : str
        Columns of θ (degrees) and H_stop in the tables.
    sigma_col : str or None
        Column of absolute uncertainties of H_stop (a weighted fit).
    bead_d : float or None
        Bead diameter in the tables' length unit (``--d``).
    outcomes_file, velocity_file : str or None
        ``--outcomes`` and ``--velocity`` CSVs.
    columns : dict
        ``theta``, ``H``, ``outcome``, ``u``: the columns of those CSVs.
    fixed : dict
        ``--fix``: name → value, or None for the --config value.
    start, bounds : dict
        ``--start`` (name → value) and ``--bounds`` (name → (lo, hi)).
    """

    data_files: tuple = ()
    theta_col: str = "theta_deg"
    hstop_col: str = "hstop_d"
    sigma_col: str | None = None
    bead_d: float | None = None
    outcomes_file: str | None = None
    velocity_file: str | None = None
    columns: dict = field(default_factory=lambda: {"theta": "theta_deg", "H": "H",
                                                   "outcome": "outcome", "u": "u_surface"})
    fixed: dict = field(default_factory=dict)
    start: dict = field(default_factory=dict)
    bounds: dict = field(default_factory=dict)


@dataclass(frozen=True)
class FitRun:
    """A finished ``stzgran fit``: ``write(out)`` writes its files into an open
    :class:`~stzgran.io.output.OutputSet`; ``lines`` are the summary, in print order."""

    write: Callable
    lines: tuple


def list_data_lines() -> list:
    """``--list-data``: each bundled table's name, file and provenance."""
    from stzgran.io.data import BUNDLED_TABLES, DEFAULT_HSTOP_COLUMN, bundled_table_path

    lines = []
    for k, t in enumerate(BUNDLED_TABLES):
        n_rows = sum(1 for _ in open(bundled_table_path(t.file), encoding="utf-8")) - 1
        lines += [f"{t.name}{'  (default)' if k == 0 else ''}",
                  f"  file {t.file}, {n_rows} rows, columns theta_deg, hstop_mm, "
                  f"{DEFAULT_HSTOP_COLUMN} (fitted: {DEFAULT_HSTOP_COLUMN})",
                  f"  {t.provenance}"]
    lines.append("All are sampled from published fit laws for glass beads (d = 0.5 mm), kept "
                 "where 1.5 d ≤ H_stop ≤ 35 d: not raw measurements. Full account: "
                 "stzgran/data/README.md.")
    return lines


def check_table_options(bead_d, theta_col, hstop_col, sigma_col) -> None:
    """Refuse a bead diameter that is not one, or that contradicts a column already in
    bead diameters, and columns named twice."""
    from stzgran.io import data_checks
    from stzgran.studies.fit import BEAD_COLUMN

    if bead_d is not None and not (math.isfinite(bead_d) and bead_d > 0):
        raise InputError(f"--d {bead_d:g}: the bead diameter must be finite and positive")
    if bead_d is not None and hstop_col == BEAD_COLUMN and bead_d != 1.0:
        raise InputError(f"--d {bead_d:g}: column {BEAD_COLUMN} is already in bead "
                         "diameters (d = 1 in its unit); drop --d or name a column in "
                         "another unit with --hstop-col")
    data_checks.check_distinct_columns(**{"theta-col": theta_col, "hstop-col": hstop_col,
                                          "sigma-col": sigma_col})


def run_fit(request: FitRequest, params, *, warn=None, progress=None) -> FitRun:
    """Run the mode ``request`` asks for.

    Parameters
    ----------
    request : FitRequest
    params : STZParameters
        The --config values and overrides (starts, bare ``--fix`` values, the rest of the
        parameter set).
    warn : callable, optional
        Called with each data warning line (``"Warning: …"``) as the tables load.
    progress : callable, optional
        Called with a ``describe() → str`` as the fit starts (for the time-limit message).

    Raises
    ------
    InputError
        Options that do not combine, or bad tables.
    SolverError
        A fit that does not converge.
    """
    from stzgran.studies import calibration as fv

    fixed = fixed_values(request.fixed, params)
    vtable = fv.velocity_table(request.velocity_file, request.data_files,
                               request.outcomes_file, request.columns)
    if request.outcomes_file is not None:
        return _outcomes_run(request.outcomes_file, request.columns, vtable, params,
                             outcomes_fix(fixed, request.start, request.bounds))
    if vtable is not None and not request.data_files:
        return _velocity_only_run(vtable, params)
    loaded = [load_table(f, request.theta_col, request.hstop_col, request.sigma_col, warn)
              for f in (request.data_files or (None,))]
    kwargs = dict(fixed=fixed, start=request.start, bounds=request.bounds,
                  sigma_column=request.sigma_col, d=request.bead_d)
    if len(loaded) > 1:
        return _tables_run(loaded, params, kwargs)
    return _table_run(loaded[0], vtable, params, kwargs, progress)


def fixed_values(fixed, params) -> dict:
    """Bare ``--fix NAME`` takes the --config value (phi: the Coulomb angle of γ, μ)."""
    from stzgran.model.stz import coulomb_angle

    config = {"phi": coulomb_angle(params), "ell": params.ell, "mu": params.mu}
    return {k: (config[k] if v is None else v) for k, v in fixed.items()}


def outcomes_fix(fixed, start, bounds):
    """μ to hold for --outcomes: only ``--fix mu`` applies there."""
    other = sorted(set(fixed) - {"mu"})
    if other or start or bounds:
        what = (f"--fix {other[0]}" if other else "--start" if start else "--bounds")
        raise InputError(f"{what} does not apply to --outcomes, which fits Φ, ℓ and the "
                         "scatter and profiles μ; only --fix mu=VALUE is accepted there")
    return fixed.get("mu")


def load_table(data_file, theta_col, hstop_col, sigma_col, warn=None):
    """One --data table, checked: (table, σ or None, sanity warnings), each warning also
    passed to ``warn`` as it is found."""
    from stzgran.io import data_checks
    from stzgran.io.data import load_hstop_table, mark_bundled

    data_checks.check_file_size(data_file)
    table = mark_bundled(load_hstop_table(data_file, theta_col, hstop_col, min_rows=1))
    data_checks.check_rows(table.theta_deg.size, table.source)
    sigma = (None if sigma_col is None else
             data_checks.load_sigma(table.source, sigma_col, table.theta_deg.size))
    warnings = data_checks.sanity_warnings(table.theta_deg, table.hstop)
    for line in warnings:
        if warn is not None:
            warn(f"Warning: {line}")
    return table, sigma, warnings


def _timed(func):
    """(func(), wall seconds): the sidecar's ``wall_time_s``."""
    start = time.perf_counter()
    value = func()
    return value, time.perf_counter() - start


def _table_run(loaded, vtable, params, kwargs, progress) -> FitRun:
    """One H_stop table (and its velocities with --velocity)."""
    from stzgran.io.output import sidecar
    from stzgran.studies import calibration as fv
    from stzgran.studies.calibration import fitted_parameters, table_name
    from stzgran.studies.fit import FIT_METHOD, fit_study_figure, run_fit_study
    from stzgran.studies.fit_summary import fit_summary_lines, velocity_summary_lines

    table, sigma, warnings = loaded
    if progress is not None:
        progress(lambda: f"fitting {table_name(table)}")

    def compute():
        study = run_fit_study(table, params, sigma=sigma, warnings=warnings, **kwargs)
        return study, fv.velocity_after(vtable, fitted_parameters(study), study.results,
                                        f"fitted to {table_name(table)}")

    (study, velocity), seconds = _timed(compute)
    fig, words = fit_study_figure(study)
    doc = sidecar("fit", study.fitted, method=FIT_METHOD, settings=study.settings,
                  wall_time_s=seconds, status="ok", results=study.results)
    doc["figures"] = [{"file": "fit.png", **words}]

    def write(out):
        out.write_csv("fit.csv", study.frame)
        out.save_figure("fit.png", fig, dpi=FIGURE_DPI, tight=False)
        drawn = fv.write_velocity(out, velocity)
        out.write_json("fit.json", fv.with_figures(doc, drawn))

    return FitRun(write, tuple(fit_summary_lines(study) + velocity_summary_lines(velocity)))


def _tables_run(loaded, params, kwargs) -> FitRun:
    """Several --data tables: each fitted alone, all drawn in one figure.

    ``loaded`` holds (table, σ or None, warnings) per table; ``kwargs`` the fit options
    common to all (fixed, start, bounds, sigma_column, d).
    """
    from stzgran.io.output import sidecar
    from stzgran.studies import calibration as fv
    from stzgran.studies.calibration import table_name, tables_frame, tables_summary_figure
    from stzgran.studies.fit import FIT_METHOD, _ylabel, run_fit_study
    from stzgran.studies.fit_summary import tables_summary_lines

    studies, seconds = _timed(lambda: [run_fit_study(t, params, sigma=sigma, warnings=w,
                                                     **kwargs) for t, sigma, w in loaded])
    columns = {s.table.hstop_column for s in studies}
    ylabel = (_ylabel(columns.pop(), kwargs.get("d")) if len(columns) == 1
              else "H_stop (column unit)")
    results = {"n_tables": len(studies),
               "tables": [dict(name=table_name(s.table), **s.results) for s in studies]}

    def write(out):
        out.write_csv("fit.csv", tables_frame(studies))
        drawn = tables_summary_figure(studies, ylabel)
        out.save_figure(drawn.file, drawn.fig)
        out.write_json("fit.json", fv.with_figures(sidecar(
            "fit", params, method=FIT_METHOD,
            settings={"tables": [s.settings for s in studies]}, wall_time_s=seconds,
            status="ok", results=results), None, [drawn]))

    return FitRun(write, tuple(tables_summary_lines(studies)))


def _outcomes_run(path, cols, vtable, params, mu_fixed=None) -> FitRun:
    """--outcomes FILE (and optionally --velocity): the probit fit and its outputs."""
    from stzgran.io.output import sidecar
    from stzgran.io.tables import load_outcomes_table
    from stzgran.studies import calibration as fv
    from stzgran.analysis.fitting.outcomes import OUTCOMES_METHOD
    from stzgran.studies.calibration import run_outcomes_study
    from stzgran.studies.fit_summary import outcomes_summary_lines, velocity_summary_lines

    table = load_outcomes_table(path, cols["theta"], cols["H"], cols["outcome"])

    def compute():
        study = run_outcomes_study(table, params, mu_fixed=mu_fixed)
        return study, fv.velocity_after(vtable, study.params, study.results,
                                        f"fitted to the outcomes {Path(path).name}",
                                        limit=study.fit.report.limit)

    (study, velocity), seconds = _timed(compute)
    if not study.fit.ok:
        raise SolverError(f"the outcomes fit did not converge: {study.fit.message}")

    def write(out):
        out.write_csv("fit.csv", study.frame)
        drawn = study.figure(f"H (column {cols['H']})")
        out.save_figure(drawn.file, drawn.fig)
        drawn_velocity = fv.write_velocity(out, velocity)
        out.write_json("fit.json", fv.with_figures(sidecar(
            "fit", study.params, method=OUTCOMES_METHOD, settings=study.settings,
            wall_time_s=seconds, results=study.results), drawn_velocity, [drawn]))

    return FitRun(write, tuple(outcomes_summary_lines(study)
                               + velocity_summary_lines(velocity)))


def _velocity_only_run(vtable, params) -> FitRun:
    """--velocity alone: the scale at the --config/override (γ, μ, ℓ), no H_stop fit."""
    from stzgran.io.output import sidecar
    from stzgran.studies import calibration as fv
    from stzgran.analysis.fitting.velocity import VELOCITY_METHOD
    from stzgran.studies.fit_summary import velocity_summary_lines

    results = {"hstop_fit": None}
    velocity, seconds = _timed(lambda: fv.velocity_after(
        vtable, params, results, "as given by --config and the overrides"))
    f = velocity.fit
    scale = f.scale
    fitted = params.with_(E0=scale ** (2.0 / 3.0), alpha=1.0)
    results["note"] = ("no H_stop table fitted; (γ, μ, ℓ) as given. The parameters block "
                       "writes the fitted scale as E0 = scale^(2/3) at α = 1 (only "
                       "E0^(3/2)/√α is determined)")

    def write(out):
        drawn = fv.write_velocity(out, velocity)
        out.write_json("fit.json", fv.with_figures(sidecar(
            "fit", fitted, method=VELOCITY_METHOD, settings={"N": f.N},
            wall_time_s=seconds, results=results), drawn))

    return FitRun(write, tuple(velocity_summary_lines(velocity)))
