"""``stzgran bench``: speed against accuracy of every method, and where each one fails."""

import click

from stzgran.budget import Timer
from stzgran.cli import max_seconds_option, note_progress, out_option, parameter_options, progress, quiet_option, report_written
from stzgran.studies.bench import METHODS as ALL_METHODS  # loads no numpy

#: Default wall-time budget (s): an hour leaves room for a loaded machine.
DEFAULT_MAX_SECONDS = 3600.0


@click.command()
@click.option("--quick", is_flag=True,
              help="Reduced ladders and grids (seconds): the structure of the full run.")
@click.option("--methods", "methods_text", default=None, metavar="LIST",
              help=f"Comma-separated subset of {','.join(ALL_METHODS)} [default: all].")
@quiet_option
@parameter_options
@out_option
@max_seconds_option(DEFAULT_MAX_SECONDS)
def bench(quick, methods_text, quiet, params, out_dir):
    """Work-precision chart and stability map of every H_stop method.

    For each method (exact, exact-bisection, linear, nonlinear = Newton on the steady
    problem, dynamic = the time-dependent integrator) over ladders of N and tolerances:
    the relative error of H_stop against the exact closed form at three angles and the
    time of one evaluation; the profile solver's u(H) error on three meshes and by error
    control, against the scipy solve_bvp peer; and each method's flow/jam verdict over
    θ × H/H_stop and extreme parameter sets against the exact verdict.

    Writes work_precision.csv/.png, stability.csv/.png and bench.json (machine, settings,
    orders of convergence, cost exponents, speed-ups over the peer at equal accuracy).

    Example: stzgran bench --quick --out results/bench
    """
    import time

    started = time.perf_counter()
    from stzgran.io.output import OutputSet
    from stzgran.studies.bench import (check_bench_parameters, check_methods, count_tasks,
                                       run_bench, summary_lines, write_bench)

    methods = ALL_METHODS if methods_text is None else check_methods(methods_text)
    check_bench_parameters(params)
    total = count_tasks(params, quick, methods)
    done = []
    note_progress(lambda: f"{len(done)} of {total} bench tasks done")

    def on_row(row):
        done.append(1)
        bar.update(1)

    with progress(None, "bench", quiet, length=total) as bar, Timer() as compute:
        result = run_bench(params, quick, methods, callback=on_row)
    with OutputSet(out_dir) as out:
        write_bench(result, out, params, compute_time_s=compute.seconds, started=started)
    report_written(out.written)
    for line in summary_lines(result):
        click.echo(line)
