"""The ``stzgran`` command line.

The CLI only parses options, calls a study (:mod:`stzgran.studies`) and reports. Each
subcommand lives in its own module, imports from the studies, io, errors, parameters,
status and cli rooms only, and imports its study inside its function body (the studies
load numpy, scipy, pandas and matplotlib), so that ``stzgran --help`` does not pay for
them.
"""

import click

import stzgran
from stzgran.cli.common import StzgranGroup
from stzgran.cli.shear import shear
from stzgran.cli.hstop import hstop
from stzgran.cli.profile import profile
from stzgran.cli.evolve import evolve
from stzgran.cli.fit import fit
from stzgran.cli.paper import paper
from stzgran.cli.bench import bench


@click.group(cls=StzgranGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(stzgran.__version__, prog_name="stzgran")
def main():
    """Jamming phase diagram of dense granular flow from STZ theory (Lemaître 2002).

    Every command takes the model's parameters from --config FILE (TOML, default: the
    paper's fit, configs/lemaitre2002.toml) with per-parameter overrides, and writes its
    results (CSV, PNG, JSON sidecar) into --out (default results/).
    """


main.add_command(shear)
main.add_command(hstop)
main.add_command(fit)
main.add_command(profile)
main.add_command(paper)
main.add_command(evolve)
main.add_command(bench)
