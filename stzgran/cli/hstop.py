"""``stzgran hstop``: the H_stop(θ) phase diagram (placeholder until the hstop issue lands)."""

import click


@click.command(context_settings={"ignore_unknown_options": True, "allow_extra_args": True})
def hstop():
    """H_stop(θ) phase diagram by a bisection jamming solver (not implemented yet)."""
    click.echo("stzgran hstop: not implemented yet (the H_stop sweep is issue 4).")
