"""``stzgran paper``: parses, runs :mod:`stzgran.studies.paper` (imported on use) and writes."""

import sys

import click

from stzgran.cli import (max_seconds_option, note_progress, out_option, parameter_options,
                         progress, quiet_option, report_written)


@click.command()
@click.option("--quick", is_flag=True,
              help="Reduced version (fewer angles, heights and stresses); what the tests run.")
@quiet_option
@parameter_options
@out_option(default="results/paper", help="Folder for the CSV, PNG, JSON and summary.md outputs.")
@max_seconds_option(600.0)  # far above a full run (benchmarks/paper_timing.py)
def paper(quick, quiet, params, out_dir):
    """Each statement of Lemaître (2002) against the numbers stzgran computes.

    Writes <key>.csv, .png, .json per statement, then paper.csv, summary.md and paper.json.

    Example: stzgran paper --out results/paper
    """
    from stzgran.io.output import OutputSet
    from stzgran.studies.paper import STATEMENTS, paper_settings, run_paper, write_paper

    with progress(None, "paper", quiet, length=len(STATEMENTS)) as bar:
        note_progress(lambda: f"{bar.pos} of {len(STATEMENTS)} statements checked")
        report = run_paper(params, paper_settings(quick), on_statement=lambda f: bar.update(1))
    argv = ["stzgran", *sys.argv[1:]] if sys.argv[1:2] == ["paper"] else list(sys.argv)
    with OutputSet(out_dir) as out:
        write_paper(report, out, argv)
    report_written(out.written)
    width = max(len(s.title) for s in report.statements)
    for s in report.statements:
        click.echo(f"{s.title:<{width}}  {s.verdict}")
    click.echo(f"computed in {report.wall_time_s:.1f} s; summary: {out_dir}/summary.md")
