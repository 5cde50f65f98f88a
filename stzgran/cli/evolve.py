"""``stzgran evolve``: the time-dependent STZ equations on an inclined layer."""

import click

from stzgran.cli.common import (Timer, check_positive, echo_json, max_seconds_option,
                                note_progress, out_option, parameter_options, report_written)

#: Initial states (see stzgran.solvers.dynamics).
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
    import math

    import numpy as np
    import pandas as pd

    from stzgran.errors import InputError
    from stzgran.plotting.figures import add_figures
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.plotting.evolve import evolve_figure
    from stzgran.solvers import dynamics as dy
    from stzgran.model.stz import coulomb_angle, hstop_exact

    from stzgran.solvers.dynamics import spatial_error as evolve_error

    for name, value in (("--H", H), ("--t-end", t_end), ("--rtol", rtol),
                        ("--space-rtol", space_rtol)):
        check_positive(name, value)
    if not rtol < 1e-2:
        raise InputError(f"--rtol must be below 1e-2 to mean anything, got {rtol:g}")
    from stzgran.parameters import USABLE_RANGE

    if not (math.isfinite(lambda_init) and 0 <= lambda_init <= USABLE_RANGE[1]):
        raise InputError(f"--lambda-init must be finite and ≥ 0 and at most {USABLE_RANGE[1]:g} (the density "
                         f"relaxes to 1), got {lambda_init:g}")
    if int(n_out) < 2:
        raise InputError(f"--n-out must be ≥ 2 (t = 0 and t_end), got {n_out}")
    dy.check_sizes(N, n_out)
    dy._check_horizon(t_end, n_out)
    if init != "steady" and (H_init is not None or theta_init is not None):
        raise InputError("--H-init and --theta-init only apply to --init steady")

    source = None
    reached = {"t": 0.0}

    def integrate(n):
        """The run on a mesh of n intervals (the coarse re-runs reuse the steady source)."""
        nonlocal source
        dyn = dy.LayerDynamics(theta, H, params, N=n, mesh=mesh)
        if init == "steady" and source is None:
            Delta, Lambda, T, source = dy.steady_initial_state(dyn, H_init, theta_init,
                                                               lambda_init)
        elif init == "steady":
            Delta, Lambda, T = dy.profile_initial_state(dyn, source, lambda_init)
        elif init == "uniform":
            Delta, Lambda, T = dy.uniform_initial_state(dyn, lambda_init)
        else:
            Delta, Lambda, T = dy.jammed_initial_state(dyn, lambda_init, perturbation)
        rhs = dyn.fun

        def tracked_rhs(t, z):  # the time reached, for the time-limit message
            reached["t"] = t
            return rhs(t, z)

        dyn.fun = tracked_rhs
        return dy.evolve(dyn, dyn.initial_state(Delta, Lambda, T), t_end, n_out=n_out,
                         method=method, rtol=rtol)

    with Timer() as timer:
        note_progress(lambda: f"integrated to t = {reached['t']:.4g} of t_end = {t_end:g}"
                              + (" (computing the initial state)" if reached["t"] == 0 else ""))
        result = integrate(N)
        note_progress(lambda: f"integrated to t_end = {t_end:g} on N = {N}; estimating the "
                              f"spatial error (coarse re-run at t = {reached['t']:.4g})")
        verdict = dy.classify_arrest(result)
        space = evolve_error.estimate_spatial_error(integrate, N, result.states[-1],
                                                    space_rtol)

    hstop = float(hstop_exact(theta, params))
    init_info = {"kind": init, "Lambda": lambda_init}
    if init == "steady":
        init_info.update(source_H=source.H, source_theta_deg=source.theta_deg,
                         source_N=source.N, source_mesh=source.mesh_kind,
                         mapping="same y/H; T scaled by H sinθ / (H0 sinθ0)")
    elif init == "uniform":
        init_info.update(description="mean-field Δ = 1/(γζ), T = σ E0 K(ζ)/α")
    else:
        init_info.update(description="Δ = 0, T = perturbation · σ E0 sinh(μζ)/α",
                         perturbation=perturbation)
    final = result.states[-1]
    status = evolve_error.NOT_MET if space.status == evolve_error.NOT_MET else result.status
    results = {
        "verdict": verdict.verdict,
        "reason": verdict.reason,
        "evidence": verdict.evidence,
        "theta_deg": theta, "H": H,
        "hstop_exact": hstop,
        "H_over_hstop_exact": H / hstop if math.isfinite(hstop) else 0.0,
        "coulomb_angle_deg": coulomb_angle(params),
        "note": "hstop_exact is the closed form, for reference; the verdict uses only the "
                "integration",
        "initial_state": init_info,
        "final": {"surface_velocity": final.surface_velocity,
                  "max_T": float(final.T.max()),
                  "Lambda_min": float(final.Lambda.min()),
                  "Lambda_max": float(final.Lambda.max()),
                  "Delta_base": float(final.Delta[0])},
        "rel_error_estimate": space.rel_error_estimate,
        "spatial_error": space.to_dict(),
        "jamming_front": dy.jamming_front(result),
        "solver": {"nfev": result.nfev, "njev": result.njev, "nlu": result.nlu,
                   "nsteps": result.nsteps, "message": result.message},
    }
    frame = _snapshot_frame(result, pd, np)
    text, figure = _figure(result, verdict, theta, H, hstop, init, evolve_figure, np, dy)
    with OutputSet(out_dir) as out:
        out.write_csv("evolve.csv", frame)
        out.save_figure("evolve.png", figure)
        out.write_json("evolve.json", add_figures(sidecar(
            "evolve", params, method="method of lines, fast-ω formulation, scipy "
            f"{method} with exact block-tridiagonal Jacobian", settings=result.settings,
            wall_time_s=timer.seconds, status=status, results=results), text))
    report_written(out.written)
    if space.status != evolve_error.WITHIN:
        click.echo(f"Warning: {space.message}"
                   + ("; increase --N" if space.status == evolve_error.NOT_MET else ""),
                   err=True)
    if as_json:
        echo_json(results)
    else:
        _echo_summary(theta, H, hstop, init, t_end, verdict, final, result, timer, space,
                      math)
    if status == evolve_error.NOT_MET:
        click.get_current_context().exit(1)


def _echo_summary(theta, H, hstop, init, t_end, verdict, final, result, timer, space, math):
    ratio = f"H/H_stop = {H / hstop:.4g}" if math.isfinite(hstop) else "θ ≤ Φ"
    click.echo(f"θ = {theta:g}°, H = {H:g} ({ratio}), init {init}, t_end = {t_end:g}: "
               f"{verdict.verdict}")
    click.echo(f"  {verdict.reason}")
    est = space.rel_error_estimate["u_surface"]
    shown = f" (spatial error ≤ {est:.1g} estimated)" if math.isfinite(est) else ""
    click.echo(f"  u(H) = {final.surface_velocity:.6g}{shown} at t_end; {result.nsteps} "
               f"steps, {timer.seconds:.2f} s")


def _snapshot_frame(result, pd, np):
    """Long-format table: one row per (snapshot, node)."""
    rows = []
    for t, s in zip(result.t, result.states):
        n = s.y.size
        rows.append(pd.DataFrame({
            "t": np.full(n, t), "y": s.y, "y_over_H": s.y / s.y[-1], "Delta": s.Delta,
            "Lambda": s.Lambda, "T": s.T, "strain_rate": s.strain_rate, "u": s.u,
            "omega": s.omega}))
    return pd.concat(rows, ignore_index=True)


def _figure(result, verdict, theta, H, hstop, init, evolve_figure, np, dy):
    from stzgran.plotting.evolve import evolve_figure_text, has_backward_shear

    dyn = result.dyn
    text = evolve_figure_text(theta, H, hstop, init, verdict,
                              has_backward_shear(result.strain_rate_samples))
    window = verdict.evidence.get("window")
    return text, evolve_figure(
        result.t_samples, dyn.y / dyn.H, result.strain_rate_samples,
        result.chi_samples / dyn.tanh, result.surface_velocity, result.log_slope,
        window=window, thresholds={"Q_JAM": dy.Q_JAM, "Q_LEVEL": dy.Q_LEVEL},
        verdict=verdict.verdict, text=text)
