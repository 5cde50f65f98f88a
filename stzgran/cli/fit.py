"""``stzgran fit``: fit the STZ threshold in (Φ, ℓ, μ) to an H_stop(θ) table, outcomes or
velocities, and compare it with the other models on the same misfit."""

from types import SimpleNamespace

import click

from stzgran.cli import (max_seconds_option, note, note_progress, out_option, parameter_options,
                         report_written)
from stzgran.status import InputError


def _items(option, items, form):
    """NAME=VALUE (bare NAME → None for ``--fix``) or NAME=LO:HI (``form`` "bounds") → dict."""
    out = {}
    expected = "NAME=LO:HI, e.g. mu=0.01:10" if form == "bounds" else "NAME=VALUE, e.g. mu=0.98"
    for item in items:
        name, sep, text = (s.strip() for s in item.partition("="))
        if name in out:
            raise InputError(f"{option}: {name} given twice")
        if not sep and option == "--fix":
            out[name] = None
            continue
        try:
            values = tuple(map(float, text.partition(":")[::2] if form == "bounds" else [text]))
        except ValueError:
            raise InputError(f"{option} {item!r}: expected {expected}") from None
        out[name] = values if form == "bounds" else values[0]
    return out


@click.command()
@click.option("--data", "data_files", multiple=True, metavar="FILE|NAME",
              help="H_stop table: a CSV with a header row, θ in degrees and one H_stop column, "
                   "or a bundled table's name; repeatable (default: forterre-pouliquen-2003).")
@click.option("--list-data", is_flag=True, help="List the bundled tables, and exit.")
@click.option("--theta-col", default="theta_deg", show_default=True,
              help="Column holding θ in degrees.")
@click.option("--hstop-col", default="hstop_d", show_default=True,
              help="Column holding H_stop (its unit becomes the unit of ℓ).")
@click.option("--sigma-col", default=None, metavar="NAME",
              help="Column of absolute uncertainties of H_stop: a weighted fit with χ².")
@click.option("--d", "bead_d", type=float, default=None, metavar="VALUE",
              help="Bead diameter in the table's length unit: also report ℓ/d, NGF A per grain.")
@click.option("--outcomes", "outcomes_file", type=click.Path(dir_okay=False), default=None,
              help="Fit flow/arrest outcomes instead: a CSV of θ, H and flows|stops per run.")
@click.option("--velocity", "velocity_file", type=click.Path(dir_okay=False), default=None,
              help="Also fit E0^(3/2)/√α to a CSV of steady surface velocities (θ, H, u).")
@click.option("--H-col", "H_col", default="H", show_default=True,
              help="Column holding the layer height H (--outcomes, --velocity).")
@click.option("--outcome-col", default="outcome", show_default=True,
              help="Column holding the outcome, flows or stops (--outcomes).")
@click.option("--u-col", default=None, metavar="NAME",
              help="Column holding the velocity (--velocity; default u_surface or u_mean).")
@click.option("--velocity-kind", type=click.Choice(["surface", "mean"]), default="surface",
              show_default=True, help="The velocities are surface or depth-averaged speeds.")
@click.option("--posterior", is_flag=True,
              help="Also sample the posterior by MCMC (emcee); writes fit_posterior.png.")
@click.option("--seed", type=int, default=1, show_default=True,
              help="Seed of the --posterior sampler.")
@click.option("--fix", "fix_items", multiple=True, metavar="NAME[=VALUE]",
              help="Hold phi (degrees), ell or mu at VALUE (mu=0, mu=inf: limits) or --config's.")
@click.option("--start", "start_items", multiple=True, metavar="NAME=VALUE",
              help="First start of phi, ell or mu; repeatable.")
@click.option("--bounds", "bound_items", multiple=True, metavar="NAME=LO:HI",
              help="Bounds of phi (degrees), ell or mu; repeatable.")
@parameter_options
@out_option
@max_seconds_option(600.0)
def fit(list_data, fix_items, start_items, bound_items, params, out_dir, **options):
    """Fit the STZ H_stop(θ) to a table in Φ, ℓ and μ, against the other models.

    Writes fit.json, fit.csv and fit.png (docs/fit.md). Example: stzgran fit --fix mu=0
    """
    from stzgran.io.output import OutputSet
    from stzgran.studies import fit as study

    if list_data:
        for line in study.list_data_lines():
            click.echo(line)
        return
    request = SimpleNamespace(**options, fixed=_items("--fix", fix_items, "value"),
                              start=_items("--start", start_items, "value"),
                              bounds=_items("--bounds", bound_items, "bounds"))
    run = study.run_fit(request, params, warn=lambda line: note([line]), progress=note_progress)
    with OutputSet(out_dir) as out:
        run.write(out)
    report_written(out.written)
    note([f"Warning: {line}" for line in run.warnings])
    for line in run.lines:
        click.echo(line)
    if not run.ok:
        click.get_current_context().exit(1)
