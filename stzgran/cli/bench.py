"""``stzgran bench``: speed against accuracy of every method, and where each one fails."""

import time

import click

from stzgran.cli import (max_seconds_option, note_progress, out_option, parameter_options,
                         progress, quiet_option, report_written)

#: stzgran.studies.bench.METHODS, spelt out so that --help loads no numpy (a test keeps them equal).
ALL_METHODS = ("exact", "exact-bisection", "linear", "nonlinear", "dynamic")


@click.command()
@click.option("--quick", is_flag=True, help="Reduced ladders and grids (seconds, not minutes).")
@click.option("--methods", "methods_text", default=None, metavar="LIST",
              help=f"Comma-separated subset of {','.join(ALL_METHODS)} [default: all].")
@quiet_option
@parameter_options
@out_option
@max_seconds_option(3600.0)  # an hour leaves room for a loaded machine
def bench(quick, methods_text, quiet, params, out_dir):
    """Work-precision chart and stability map of every H_stop method (docs/bench.md).

    Writes work_precision.csv/.png, stability.csv/.png and bench.json.

    Example: stzgran bench --quick --out results/bench
    """
    started = time.perf_counter()
    from stzgran.io.output import OutputSet
    from stzgran.studies.bench import (bench_tasks, check_bench_parameters, check_methods,
                                       run_bench, summary_lines, write_bench)

    methods = ALL_METHODS if methods_text is None else check_methods(methods_text)
    check_bench_parameters(params, quick)
    total = len(bench_tasks(params, quick, methods))
    with progress(None, "bench", quiet, length=total) as bar:
        note_progress(lambda: f"{bar.pos} of {total} bench tasks done")
        result = run_bench(params, quick, methods, callback=lambda row: bar.update(1))
    with OutputSet(out_dir) as out:
        write_bench(result, out, params, started=started)
    report_written(out.written)
    for line in summary_lines(result):
        click.echo(line)
