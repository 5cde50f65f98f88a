"""``stzgran bench``: speed against accuracy of every method, and where each one fails."""

import click

from stzgran.cli.common import (Timer, max_seconds_option, note_progress, out_option,
                                parameter_options, progress, quiet_option, report_written)
from stzgran.io.schemas import STABILITY_COLUMNS, WORK_PRECISION_COLUMNS

#: Methods benchmarked (kept equal to stzgran.studies.bench.METHODS by a test; listed here
#: so that --help does not import numpy).
ALL_METHODS = ("exact", "exact-bisection", "linear", "nonlinear", "fixed-point", "dynamic")
#: Default wall-time budget (seconds): the full run takes ≈ 5 min on an idle machine; an
#: hour leaves room for a loaded one.
DEFAULT_MAX_SECONDS = 3600.0


def _parse_methods(text):
    from stzgran.errors import InputError

    if text is None:
        return ALL_METHODS
    names = [t.strip() for t in text.split(",") if t.strip()]
    bad = [n for n in names if n not in ALL_METHODS]
    if not names or bad:
        raise InputError(f"--methods {text!r}: unknown method(s) {', '.join(bad) or '(none)'}; "
                         f"give a comma-separated subset of {','.join(ALL_METHODS)}")
    return tuple(n for n in ALL_METHODS if n in names)


@click.command()
@click.option("--quick", is_flag=True,
              help="Reduced ladders and grids (under 30 s): the structure of the full run.")
@click.option("--methods", "methods_text", default=None, metavar="LIST",
              help=f"Comma-separated subset of {','.join(ALL_METHODS)} [default: all].")
@quiet_option
@parameter_options
@out_option
@max_seconds_option(DEFAULT_MAX_SECONDS)
def bench(quick, methods_text, quiet, params, out_dir):
    """Work-precision chart and stability map of every H_stop method.

    For each method (exact, exact-bisection, linear, nonlinear = Newton on the steady
    problem, fixed-point = the dense-kernel Picard baseline, dynamic = the time-dependent
    integrator) over ladders of N and tolerances: the relative error of H_stop against the
    exact closed form at three angles and the time of one evaluation; the profile solver's
    u(H) error on uniform, graded and composite meshes; and each method's flow/jam verdict
    over θ × H/H_stop and extreme parameter sets against the exact verdict.

    Writes work_precision.csv/.png, stability.csv/.png and bench.json (machine, settings,
    orders of convergence, cost exponents, ratios against the baseline at equal accuracy).

    Example: stzgran bench --quick --out results/bench
    """
    import time

    started = time.perf_counter()
    methods = _parse_methods(methods_text)

    from stzgran.studies.bench import (check_bench_parameters, count_tasks, run_bench,
                                       work_precision_angles)

    check_bench_parameters(params)

    total = count_tasks(params, quick, methods)
    done = []
    note_progress(lambda: f"{len(done)} of {total} bench tasks done")

    def on_row(row):
        done.append(1)
        bar.update(1)

    with progress(None, "bench", quiet, length=total) as bar, Timer() as compute:
        result = run_bench(params, quick, methods, callback=on_row)

    import pandas as pd

    from stzgran.plotting.figures import add_figures
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.plotting.bench import (plot_stability, plot_work_precision,
                                           stability_text, work_precision_text)

    wp = pd.DataFrame(result.work_precision)[list(WORK_PRECISION_COLUMNS)]
    st = pd.DataFrame(result.stability)[list(STABILITY_COLUMNS)] if result.stability else \
        pd.DataFrame(columns=list(STABILITY_COLUMNS))
    text_wp = work_precision_text(result.summary, params)
    text_st = stability_text(result.summary, methods)
    fig_wp = plot_work_precision(result.work_precision, work_precision_angles(params), params,
                                 text=text_wp)
    fig_st = plot_stability(result.stability, methods, text=text_st)
    results_json = dict(
        machine=result.machine, compute_time_s=compute.seconds,
        profile_references={f"H={h:g}": ref for h, ref in result.profile_references.items()},
        summary=result.summary,
        n_work_precision_rows=len(wp), n_stability_rows=len(st))
    wall = time.perf_counter() - started
    with OutputSet(out_dir) as out:
        out.write_csv("work_precision.csv", wp, float_format="%.15g")
        out.save_figure("work_precision.png", fig_wp)
        out.write_csv("stability.csv", st, float_format="%.15g")
        out.save_figure("stability.png", fig_st)
        out.write_json("bench.json", add_figures(sidecar(
            "bench", params, method=",".join(methods), settings=result.settings,
            wall_time_s=wall, results=results_json), text_wp, text_st))
    report_written(out.written)
    _echo_summary(result)


def _echo_summary(result):
    s = result.summary
    for entry in s["equal_accuracy"]:
        parts = [f"{m} ×{v['ratio']:.3g}" for m, v in entry["methods"].items()
                 if v["ratio"] == v["ratio"]]
        click.echo(f"θ = {entry['theta_deg']:.4g}°: baseline error {entry['baseline_error']:.2e} "
                   f"in {entry['baseline_time_s']:.3g} s; faster at equal accuracy: "
                   + ", ".join(parts))
    for m, c in s["stability"].items():
        click.echo(f"{m:12s} verdicts: {c['correct']}/{c['total']} correct, {c['wrong']} wrong, "
                   f"{c['undecided']} undecided, {c['not-converged']} not converged, "
                   f"{c['blow-up']} blow-up, {c['refused']} refused")
    click.echo(f"computed in {result.seconds:.3g} s")
