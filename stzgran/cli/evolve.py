"""``stzgran evolve``: the time-dependent STZ equations on an inclined layer."""

import click

from stzgran.cli.common import (Timer, check_positive, echo_json, max_seconds_option,
                                note_progress, out_option, parameter_options, report_written)

#: Initial states (see stzgran.numerics.dynamics).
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
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON.")
@parameter_options
@out_option
@max_seconds_option(DEFAULT_MAX_SECONDS)
def evolve(theta, H, t_end, init, H_init, theta_init, perturbation, lambda_init, n_out, N,
           mesh, method, rtol, as_json, params, out_dir):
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
    evolve.json (sidecar with the verdict and its evidence).

    Example: stzgran evolve --theta 24 --H 1.5 --t-end 1e4
    """
    import math

    import numpy as np
    import pandas as pd

    from stzgran.errors import InputError
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.io.plotting_evolve import evolve_figure
    from stzgran.numerics import dynamics as dy
    from stzgran.physics import coulomb_angle, hstop_exact

    for name, value in (("--H", H), ("--t-end", t_end), ("--rtol", rtol)):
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

    note_progress(lambda: "computing the initial state")
    with Timer() as timer:
        dyn = dy.LayerDynamics(theta, H, params, N=N, mesh=mesh)
        source = None
        if init == "steady":
            Delta, Lambda, T, source = dy.steady_initial_state(dyn, H_init, theta_init,
                                                               lambda_init)
        elif init == "uniform":
            Delta, Lambda, T = dy.uniform_initial_state(dyn, lambda_init)
        else:
            Delta, Lambda, T = dy.jammed_initial_state(dyn, lambda_init, perturbation)
        reached = {"t": 0.0}
        rhs = dyn.fun

        def tracked_rhs(t, z):  # the time reached, for the time-limit message
            reached["t"] = t
            return rhs(t, z)

        dyn.fun = tracked_rhs
        note_progress(lambda: f"integrated to t = {reached['t']:.4g} of t_end = {t_end:g}")
        result = dy.evolve(dyn, dyn.initial_state(Delta, Lambda, T), t_end, n_out=n_out,
                           method=method, rtol=rtol)
        verdict = dy.classify_arrest(result)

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
        "jamming_front": dy.jamming_front(result),
        "solver": {"nfev": result.nfev, "njev": result.njev, "nlu": result.nlu,
                   "nsteps": result.nsteps, "message": result.message},
    }
    frame = _snapshot_frame(result, pd, np)
    figure = _figure(result, verdict, theta, H, hstop, init, evolve_figure, np, dy)
    with OutputSet(out_dir) as out:
        out.write_csv("evolve.csv", frame)
        out.save_figure("evolve.png", figure)
        out.write_json("evolve.json", sidecar(
            "evolve", params, method="method of lines, fast-ω formulation, scipy "
            f"{method} with exact block-tridiagonal Jacobian", settings=result.settings,
            wall_time_s=timer.seconds, status=result.status, results=results))
    report_written(out.written)
    if as_json:
        echo_json(results)
        return
    ratio = f"H/H_stop = {H / hstop:.4g}" if math.isfinite(hstop) else "θ ≤ Φ"
    click.echo(f"θ = {theta:g}°, H = {H:g} ({ratio}), init {init}, t_end = {t_end:g}: "
               f"{verdict.verdict}")
    click.echo(f"  {verdict.reason}")
    click.echo(f"  u(H) = {final.surface_velocity:.6g} at t_end; {result.nsteps} steps, "
               f"{timer.seconds:.2f} s")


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
    import math

    dyn = result.dyn
    ratio = f"H/H_stop = {H / hstop:.4g}" if math.isfinite(hstop) else "θ ≤ Φ"
    title = (f"θ = {theta:g}°, H = {H:g} ({ratio}), init {init}: "
             f"{verdict.verdict.upper()}")
    caption = ("Top: strain rate (colour, log) and the jamming front: contours of the "
               "distance to yield χ/tanh μζ = (Λ tanh μζ − Δ)/tanh μζ at 0.1, 0.01, 0.001. "
               f"Gold: the verdict's window. Verdict: {verdict.reason}.")
    window = verdict.evidence.get("window")
    return evolve_figure(
        result.t_samples, dyn.y / dyn.H, result.strain_rate_samples,
        result.chi_samples / dyn.tanh, result.surface_velocity, result.log_slope,
        window=window, thresholds={"Q_JAM": dy.Q_JAM, "Q_LEVEL": dy.Q_LEVEL},
        title=title, caption=caption)
