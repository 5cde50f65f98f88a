"""``stzgran paper``: parses, runs :mod:`stzgran.studies.paper` (imported on use) and writes."""

import sys

import click

from stzgran.cli import (max_seconds_option, note_progress, out_option, parameter_options,
                         progress, quiet_option, report_written)

#: A sub-folder: the command writes many files.
DEFAULT_OUT = "results/paper"
#: Far above a full run (benchmarks/paper_timing.py): it only stops a run gone astray (s).
DEFAULT_MAX_SECONDS = 600.0


@click.command()
@click.option("--quick", is_flag=True,
              help="Reduced version (fewer angles, heights and stresses); what the tests run.")
@quiet_option
@parameter_options
@out_option(default=DEFAULT_OUT, help="Folder for the CSV, PNG, JSON and summary.md outputs.")
@max_seconds_option(DEFAULT_MAX_SECONDS)
def paper(quick, quiet, params, out_dir):
    """Each statement of Lemaître (2002) against the numbers stzgran computes.

    Writes, per statement, <key>.csv, <key>.png and <key>.json (sidecar), then paper.csv
    (one row per statement with its verdict), summary.md (claim, computed numbers, checks
    and verdict side by side, generated from the numbers) and paper.json.

    Example: stzgran paper --out results/paper
    """
    from stzgran.io.output import OutputSet
    from stzgran.studies.paper import STATEMENTS, paper_settings, run_paper, write_paper

    done = []
    note_progress(lambda: f"{len(done)} of {len(STATEMENTS)} statements checked")

    def on_statement(func):
        done.append(func)
        bar.update(1)

    with progress(None, "paper", quiet, length=len(STATEMENTS)) as bar:
        report = run_paper(params, paper_settings(quick), on_statement=on_statement)
    args = sys.argv[1:]  # the command line as typed, when sys.argv tells it
    with OutputSet(out_dir) as out:
        write_paper(report, out, ["stzgran", *args] if args[:1] == ["paper"] else list(sys.argv))
    report_written(out.written)
    width = max(len(s.title) for s in report.statements)
    for s in report.statements:
        click.echo(f"{s.title:<{width}}  {s.verdict}")
    click.echo(f"computed in {report.wall_time_s:.1f} s; summary: {out_dir}/summary.md")
