"""``stzgran shear``: the uniform shear cell (scene 1), in closed form."""

import click

from stzgran.cli.common import echo_json, echo_lines, out_option, parameter_options, report_written


@click.command()
@click.option("--theta", "thetas", type=float, multiple=True, metavar="DEG",
              help="Stress ratio as an angle, ζ = tan θ (degrees); repeatable.")
@click.option("--json", "as_json", is_flag=True, help="Print machine-readable JSON.")
@parameter_options
@out_option
def shear(thetas, as_json, params, out_dir):
    """Shear cell: Coulomb angle Φ and, per θ, the flowing state and Bagnold coefficients.

    Reports Φ (the root of tanh(μ tan Φ) = 1/(γ tan Φ)) and, for each --theta, whether
    the cell flows (θ > Φ), Δ = 1/(γζ), and the Bagnold coefficients T/σ = E0 K/α and
    ε̇/√σ = (E0 K)^{3/2}/√α with K = sinh(μζ) − cosh(μζ)/(γζ).

    Writes shear.json (sidecar with the results) and, with --theta, shear.csv.

    Example: stzgran shear --theta 20 --theta 24
    """
    from stzgran.studies.shear import run_shear, write_shear

    result = run_shear(thetas, params)
    report_written(write_shear(result, out_dir))
    if as_json:
        echo_json(result.results)
    else:
        echo_lines(result.summary)
