"""``stzgran hstop``: the H_stop(θ) phase diagram."""

import click

from stzgran.cli.common import (Timer, check_positive, out_option, parameter_options, progress,
                                quiet_option, report_written)
from stzgran.io.schemas import HSTOP_COLUMNS

#: Default sweep (degrees): 29 angles from 18° to 32°.
DEFAULT_RANGE = "18:32:0.5"
#: Methods offered on the command line (the library also has "exact-bisection").
CLI_METHODS = ("exact", "linear", "nonlinear", "dynamic")
#: Default relative tolerance on H_stop.
DEFAULT_RTOL = 1e-8
#: Default meshes of the linear and nonlinear methods, for --help (kept equal to the
#: library's by a test; the library resolves N = None itself).
DEFAULT_N = {"linear": 200, "nonlinear": 500, "dynamic": 64}
#: Default horizon of the dynamic method (= stzgran.solvers.dynamics.DEFAULT_T_END).
DEFAULT_T_END = 1e4
#: Sweeps up to this size are listed angle by angle on stdout; larger ones are summarised.
MAX_LISTED = 60


def _parse_range(text):
    from stzgran.errors import InputError

    if not text.strip():
        raise InputError("--theta-range is empty; give START:STOP:STEP in degrees, e.g. "
                         "18:32:0.5 (or leave the option out for that default)")
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, step = (float(p) for p in parts)
    except ValueError:
        raise InputError(f"theta range {text!r} does not parse; give START:STOP:STEP in "
                         "degrees, e.g. 18:32:0.5") from None
    return start, stop, step


@click.command()
@click.option("--theta-range", "theta_range", metavar="START:STOP:STEP", default=None,
              help="Sweep of angles in degrees, STOP included when on the grid "
                   f"[default: {DEFAULT_RANGE} unless --theta is given].")
@click.option("--theta", "thetas", type=float, multiple=True, metavar="DEG",
              help="A single angle (degrees); repeatable; combined with --theta-range.")
@click.option("--method", type=click.Choice(CLI_METHODS), default="exact", show_default=True,
              help="exact: closed form (rounding-accurate, the fastest); linear: principal "
                   "eigenvalue of the discretised linearised operator against 1, root-found "
                   "on H; nonlinear: sign of the amplitude variable b of the steady "
                   "nonlinear problem (profile solver), root-found on H; dynamic: "
                   "bisection on the flow/jam verdict of the time integration (stzgran "
                   "evolve) to --t-end, bracketing H_stop as finely as the horizon allows.")
@click.option("--rtol", type=float, default=DEFAULT_RTOL, show_default=True,
              help="Relative tolerance on H_stop (root-finder bracket), in (0, 0.1).")
@click.option("--N", "N", type=int, default=None,
              help="Mesh intervals on [0, H] of the linear / nonlinear method (both also use "
                   f"2N for Richardson and N/2 for the error estimate) or of the dynamic "
                   f"method [default: {DEFAULT_N['linear']} / {DEFAULT_N['nonlinear']} / "
                   f"{DEFAULT_N['dynamic']}].")
@click.option("--t-end", "t_end", type=float, default=None,
              help="Horizon of the dynamic method (model time units) "
                   f"[default: {DEFAULT_T_END:g}].")
@click.option("--data", "data_file", type=click.Path(dir_okay=False), default=None,
              help="CSV with columns theta_deg, hstop_d to overlay [default: the bundled "
                   "table, sampled from a fit law].")
@click.option("--no-data", is_flag=True, help="Overlay no reference table.")
@quiet_option
@parameter_options
@out_option
def hstop(theta_range, thetas, method, rtol, N, t_end, data_file, no_data, quiet, params,
          out_dir):
    """Jamming phase diagram H_stop(θ): the thinnest layer that still flows.

    A layer of height H at angle θ flows iff A(θ) κ1(H) > 1, with A = γ tanθ tanh(μ tanθ)
    and κ1 the principal eigenvalue of the nonlocal kernel; the closed form is
    H_stop = (2ℓ/q) arctan(1/q), q = √(A − 1). At θ ≤ Φ (Coulomb angle) no layer flows
    at any height: H_stop = inf, status jams-at-any-height.

    Writes hstop.csv (theta_deg, hstop, status, method, bracket_lo, bracket_hi,
    rel_error_estimate, evaluations, iterations), hstop.png and hstop.json.

    Example: stzgran hstop --theta-range 18:32:0.5 --method linear
    """
    import math
    import time

    import numpy as np

    from stzgran.errors import InputError, SolverError
    from stzgran.hstop.sweep import (
        check_intervals, check_rtol, default_intervals, hstop_sweep, method_settings,
        theta_grid,
    )
    from stzgran.model.stz import check_angle, coulomb_angle

    started = time.perf_counter()
    rtol = check_rtol(rtol)
    N = check_intervals(N) if N is not None else default_intervals(method)
    if data_file is not None and no_data:
        raise InputError("--data and --no-data contradict each other; give one")
    if t_end is not None and method != "dynamic":
        raise InputError("--t-end only applies to --method dynamic")
    if method == "dynamic":
        t_end = check_positive("--t-end", DEFAULT_T_END if t_end is None else t_end)
    grid = []
    if theta_range is not None or not thetas:
        grid = list(theta_grid(*_parse_range(DEFAULT_RANGE if theta_range is None
                                             else theta_range)))
    angles = np.array(sorted(set(grid) | set(check_angle(list(thetas)).tolist())))
    table = None
    if not no_data:
        from stzgran.io.data import load_hstop_table

        table = load_hstop_table(data_file)

    phi = coulomb_angle(params)
    with progress(None, "hstop", quiet, length=len(angles)) as bar, Timer() as compute:
        results = hstop_sweep(angles, params, method=method, rtol=rtol, N=N or None,
                              callback=lambda _: bar.update(1), t_end=t_end)
    failed = [r for r in results if not r.ok]
    if failed:
        first = failed[0]
        raise SolverError(f"H_stop at θ = {first.theta_deg:g}°: {first.message}",
                          status=first.status, iterations=first.evaluations)

    import pandas as pd

    from stzgran.plotting.figures import add_figures
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.plotting.hstop import hstop_figure_text, plot_hstop

    rows = [r.to_dict() for r in results]
    frame = pd.DataFrame(rows)[list(HSTOP_COLUMNS)]
    text = hstop_figure_text(frame["theta_deg"], frame["hstop"], frame["rel_error_estimate"],
                             phi, params, method, table)
    fig = plot_hstop(frame["theta_deg"], frame["hstop"], phi, params, method, table,
                     rel_errors=frame["rel_error_estimate"], text=text)
    jammed = [r.theta_deg for r in results if math.isinf(r.hstop)]
    settings = method_settings(method, rtol=rtol, N=N, t_end=t_end)
    settings.update(
        reference_table=None if table is None else table.source,
        reference_table_bundled=None if table is None else table.bundled,
    )
    results_json = {
        "coulomb_angle_deg": phi,
        "compute_time_s": compute.seconds,
        "n_angles": len(results),
        "n_jams_at_any_height": len(jammed),
        # Per angle, aligned with theta_deg: predicate evaluations (bracket search + root
        # finding) and root-finding steps; 0 for the closed form and for θ ≤ Φ.
        "theta_deg": [r.theta_deg for r in results],
        "bisection_counts": [r.evaluations for r in results],
        "root_iterations": [r.iterations for r in results],
        "angles": rows,
    }
    # Wall time from the start of the command body to the start of writing.
    wall = time.perf_counter() - started
    with OutputSet(out_dir) as out:
        out.write_csv("hstop.csv", frame, float_format="%.12g")
        out.save_figure("hstop.png", fig)
        out.write_json("hstop.json", add_figures(sidecar(
            "hstop", params, method=method, settings=settings, wall_time_s=wall,
            results=results_json), text))
    report_written(out.written)
    _echo_summary(results, phi, jammed, compute.seconds, params)


def _echo_summary(results, phi, jammed, seconds, params):
    click.echo(f"Coulomb angle Φ = {phi:.6f}° (γ = {params.gamma:g}, μ = {params.mu:g}); "
               f"H_stop in the length unit of ℓ = {params.ell:g} (bead diameters by default)")
    if jammed:
        where = (f"{jammed[0]:g}°" if len(jammed) == 1
                 else f"{len(jammed)} angles, {min(jammed):g}° … {max(jammed):g}°")
        click.echo(f"θ ≤ Φ at {where}: no layer flows at any height, H_stop = inf "
                   "(status jams-at-any-height)")
    finite = [r for r in results if r.hstop != float("inf")]
    if len(results) <= MAX_LISTED:
        for r in finite:
            click.echo(f"θ = {r.theta_deg:8.4f}°  H_stop = {r.hstop:.10g}  "
                       f"(±{r.rel_error_estimate:.1e} rel., {r.evaluations} evaluations)")
    elif finite:
        click.echo(f"{len(finite)} finite values, H_stop from {finite[-1].hstop:.6g} "
                   f"to {finite[0].hstop:.6g}")
    click.echo(f"computed in {seconds:.3g} s")
