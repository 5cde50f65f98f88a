"""``stzgran evolve``: the time-dependent STZ equations on an inclined layer."""

import click

from stzgran.cli.common import (echo_json, echo_lines, max_seconds_option, note_progress,
                                out_option, parameter_options, report_written, warn)

#: Initial states of stzgran.studies.evolve.run_evolve (see stzgran.solvers.dynamics).
INIT_CHOICES = ("steady", "uniform", "jammed")
#: Default wall-time budget (seconds): the default run takes a few seconds, a long
#: horizon on a fine mesh minutes; past 10 min the run has most likely gone astray.
DEFAULT_MAX_SECONDS = 600.0
#: Mesh kinds the integrator accepts.
MESH_CHOICES = ("graded", "composite", "uniform")


@click.command()
@click.option("--theta", type=float, default=24.0, show_default=True, metavar="DEG",
              help="Inclination θ in degrees.")
@click.option("--H", "H", type=float, default=1.5, show_default=True,
              help="Layer height (length unit of ℓ, bead diameters by default).")
@click.option("--t-end", type=float, default=1e4, show_default=True,
              help="Horizon (time unit: E0 = α = 1, ρg = 1).")
@click.option("--init", type=click.Choice(INIT_CHOICES), default="steady", show_default=True,
              help="Initial state: the steady flow of a thicker layer (steady), the "
                   "mean-field flow (uniform), or rest with a small T (jammed).")
@click.option("--H-init", "H_init", type=float, default=None,
              help="--init steady: height of the source layer "
                   "[default: 2 max(H, H_stop(θ_init))].")
@click.option("--theta-init", type=float, default=None, metavar="DEG",
              help="--init steady: angle of the source layer [default: --theta] "
                   "(a larger one means the slope was lowered).")
@click.option("--perturbation", type=float, default=1e-6, show_default=True,
              help="--init jammed: T = perturbation · σ E0 sinh(μζ)/α.")
@click.option("--lambda-init", "lambda_init", type=float, default=1.0, show_default=True,
              help="Initial STZ density Λ at every depth (it relaxes to 1 while flowing).")
@click.option("--n-out", type=int, default=25, show_default=True,
              help="Snapshots in evolve.csv: t = 0 and n-out − 1 log-spaced times "
                   "from 1e-6 t-end to t-end.")
@click.option("--N", "N", type=int, default=256, show_default=True,
              help="Mesh intervals (cost per step is O(N)).")
@click.option("--mesh", type=click.Choice(MESH_CHOICES), default="graded", show_default=True,
              help="Mesh kind (graded: refined towards the free surface).")
@click.option("--method", type=click.Choice(("BDF", "Radau")), default="BDF",
              show_default=True, help="Implicit scipy integrator.")
@click.option("--rtol", type=float, default=1e-7, show_default=True,
              help="Relative tolerance of the integrator.")
@click.option("--space-rtol", type=float, default=1e-2, show_default=True,
              help="Tolerance on the estimated relative spatial error of u(H), T(0) and "
                   "Δ(0) at t_end (estimated by re-running on N/2 and N/4 intervals); "
                   "above it: a warning, status tolerance-not-met, exit 1.")
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON.")
@parameter_options
@out_option
@max_seconds_option(DEFAULT_MAX_SECONDS)
def evolve(theta, H, t_end, init, H_init, theta_init, perturbation, lambda_init, n_out, N,
           mesh, method, rtol, space_rtol, as_json, params, out_dir):
    """Integrate Δ, Λ, T in time at every depth and decide whether the layer flows or jams.

    Method of lines (4 unknowns per node: χ = Λ tanh μζ − Δ, Λ, √T and the creation rate
    ω, which relaxes on a time scale 1e-7 of the fastest physical one to the kernel's
    tridiagonal identity A ω = M ω0), integrated by scipy's BDF with the exact
    block-tridiagonal Jacobian: O(N) work per step.

    The verdict (flowing / jammed / undecided) reads the log-slope q of the surface
    velocity over the last half decade: jammed if q ≤ −1.5 throughout, flowing if the
    layer has settled (|q| ≤ 1e-3) or q ≥ −0.5 and rising; u ∝ 1/t is the marginal law
    between the two. Otherwise, or if the horizon is under 100 relaxation times:
    undecided.

    Writes evolve.csv (t, y, y_over_H, Delta, Lambda, T, strain_rate, u, omega at each
    snapshot), evolve.png (space-time map of ε̇, surface velocity, log-slope) and
    evolve.json (sidecar with the verdict and its evidence, and rel_error_estimate: the
    estimated spatial error of u(H), T(0), Δ(0) at t_end, from re-runs on N/2 and N/4
    intervals, which cost about as much again as the run itself).

    Example: stzgran evolve --theta 24 --H 1.5 --t-end 1e4
    """
    from stzgran.studies.evolve import run_evolve, write_evolve

    result = run_evolve(theta, H, params, t_end=t_end, init=init, H_init=H_init,
                        theta_init=theta_init, perturbation=perturbation,
                        lambda_init=lambda_init, n_out=n_out, N=N, mesh=mesh, method=method,
                        rtol=rtol, space_rtol=space_rtol, note_progress=note_progress)
    report_written(write_evolve(result, out_dir))
    warn(result.space_warning)
    if as_json:
        echo_json(result.results)
    else:
        echo_lines(result.summary)
    if not result.ok:
        click.get_current_context().exit(1)
