"""``stzgran shear``: the uniform shear cell (scene 1), in closed form."""

import click

from stzgran.cli.common import Timer, echo_json, out_option, parameter_options, report_written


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
    from dataclasses import asdict

    from stzgran.plotting.figures import add_figures
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.model.stz import coulomb_angle, shear_cell

    with Timer() as timer:
        phi = coulomb_angle(params)
        states = [shear_cell(t, params) for t in thetas]
    rows = [asdict(s) for s in states]
    results = {"coulomb_angle_deg": phi, "states": rows}
    with OutputSet(out_dir) as out:
        if rows:
            import pandas as pd

            out.write_csv("shear.csv", pd.DataFrame(rows))
        # No figure: the sidecar's "figures" list is empty (the convention of every command).
        out.write_json("shear.json", add_figures(sidecar(
            "shear", params, method="closed-form", wall_time_s=timer.seconds,
            results=results)))
    report_written(out.written)
    if as_json:
        echo_json(results)
        return
    click.echo(f"Coulomb angle Φ = {phi:.6f}° (γ = {params.gamma:g}, μ = {params.mu:g})")
    for s in states:
        if s.flows:
            click.echo(
                f"θ = {s.theta_deg:g}°: ζ = {s.zeta:.6g} > tan Φ, flows; Δ = {s.Delta:.6g}, "
                f"T/σ = {s.temperature_per_stress:.6g}, "
                f"ε̇/√σ = {s.strain_rate_per_sqrt_stress:.6g}"
            )
        else:
            click.echo(f"θ = {s.theta_deg:g}°: ζ = {s.zeta:.6g} ≤ tan Φ, jammed (no steady flow)")
