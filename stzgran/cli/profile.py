"""``stzgran profile``: steady profiles Δ, T, u of layers on an incline (paper's Fig. 1 a–c)."""

import math

import click

from stzgran.cli.common import (Timer, out_option, parameter_options, progress, quiet_option,
                                report_written)
from stzgran.errors import InputError, SolverError

#: Default heights: those of the paper's Fig. 1(a–c) (bead diameters).
DEFAULT_HEIGHTS = "5,10,20,40"
#: Default angle of the paper's Fig. 1(a–c) (degrees).
DEFAULT_THETA = 24.0
#: Default accuracy asked of the local closed form under --model auto (relative L1
#: deviation over the depth of Δ, T and u; see steady.local_deviation_estimate).
DEFAULT_TOL = 1e-3
#: Most layer heights in one --H list (each is a full profile of N + 1 rows).
MAX_HEIGHTS = 100
#: Columns of profile.csv, in order.
CSV_COLUMNS = ("theta_deg", "H", "y", "y_over_H", "Delta", "T", "strain_rate", "omega", "u",
               "model", "status")


def _heights(text):
    """Parse a comma-separated list of positive heights."""
    items = [t.strip() for t in str(text).split(",")]
    if len(items) > MAX_HEIGHTS:
        raise InputError(f"--H: {len(items)} heights given, more than {MAX_HEIGHTS}; "
                         "run several commands")
    if not items or any(t == "" for t in items):
        raise InputError(f"--H {text!r}: give a comma-separated list of layer heights, "
                         "e.g. --H 5,10,20,40")
    values = []
    for t in items:
        try:
            h = float(t)
        except ValueError:
            raise InputError(f"--H {text!r}: {t!r} is not a number; give a comma-separated "
                             "list of layer heights, e.g. --H 5,10,20,40") from None
        if not (math.isfinite(h) and h > 0):
            raise InputError(f"--H {text!r}: layer height {t} must be finite and positive")
        values.append(h)
    return values


@click.command()
@click.option("--theta", type=float, default=DEFAULT_THETA, show_default=True, metavar="DEG",
              help="Inclination θ of the plane (degrees, strictly between 0 and 90).")
@click.option("--H", "heights", default=DEFAULT_HEIGHTS, show_default=True, metavar="LIST",
              help="Comma-separated layer heights (length unit of ℓ, bead diameters).")
@click.option("--N", "N", type=int, default=None, metavar="INT",
              help="Mesh intervals per profile (default 1000: relative errors of u(H), T(0), "
                   "Δ(0) ≲ 2e-6 for 5 ≤ H ≤ 400 at 24°, up to 2e-4 within 1 % of H_stop).")
@click.option("--model", type=click.Choice(["auto", "local", "nonlocal"]), default="auto",
              show_default=True,
              help="nonlocal: Newton solver; local: closed form (H ≫ ℓ limit); auto: the "
                   "closed form where its estimated deviation is ≤ --tol, else nonlocal.")
@click.option("--tol", type=float, default=DEFAULT_TOL, show_default=True,
              help="Accuracy asked of the local closed form under --model auto (relative L1 "
                   "deviation over the depth of Δ, T and u).")
@click.option("--mesh", "mesh_kind", type=click.Choice(["composite", "graded", "uniform"]),
              default="composite", show_default=True,
              help="Mesh: refined at base and surface (composite), surface only (graded), "
                   "or uniform (first-order at the surface; for comparison).")
@quiet_option
@parameter_options
@out_option
def profile(theta, heights, N, model, tol, mesh_kind, quiet, params, out_dir):
    """Steady profiles of layers of height H on a plane inclined at θ (Fig. 1 a–c).

    Solves the steady nonlocal STZ equations (Λ = 1, ω the exponential kernel integral
    over the material) for each H by an amplitude-scaled Newton method whose linear
    algebra is banded, O(N) per step. A layer with H ≤ H_stop(θ) has no flowing steady
    state: it is reported as jammed (zero rate and temperature), with a warning.

    Writes profile.csv (long format: one row per height and node, columns theta_deg, H,
    y, y_over_H, Delta, T, strain_rate, omega, u, model, status), profile.png (Δ, T, u
    against y/H) and profile.json (sidecar with per-height status, iterations, residual,
    N and model). ρg = 1, u(0) = 0, du/dy = 2 ε̇.

    Example: stzgran profile --theta 24 --H 5,10,20,40
    """
    from stzgran.numerics import steady
    from stzgran.physics import check_angle, hstop_exact

    check_angle(theta)
    from stzgran.physics import check_rates

    check_rates(theta, params)
    H_list = _heights(heights)
    N = steady.DEFAULT_N if N is None else N
    from stzgran.numerics.mesh import MAX_INTERVALS, MIN_INTERVALS

    if not MIN_INTERVALS <= N <= MAX_INTERVALS:
        raise InputError(f"--N {N}: the grid needs between {MIN_INTERVALS} and "
                         f"{MAX_INTERVALS} intervals")
    if not (math.isfinite(tol) and tol > 0):
        raise InputError(f"--tol {tol}: must be finite and positive")

    profiles = []
    with Timer() as timer:
        with progress(H_list, "profiles", quiet) as bar:
            for H in bar:
                profiles.append(steady.steady_profile(theta, H, params, N, model=model,
                                                      mesh_kind=mesh_kind, model_tol=tol))
    failed = [p for p in profiles if not p.converged]
    if failed:
        p = failed[0]
        raise SolverError(f"H = {p.H:g}: {p.message}", status=p.status,
                          iterations=p.iterations, residual=p.residual)
    hstop = float(hstop_exact(theta, params))
    frame = _frame(profiles, theta)
    results = {"theta_deg": theta, "hstop": hstop,
               "profiles": [p.summary() for p in profiles]}
    settings = {"N": N, "mesh": mesh_kind, "model": model, "tol": tol,
                "newton_tol": steady.NEWTON_TOL, "max_newton_iterations": steady.MAX_NEWTON_ITER,
                "heights": H_list}
    method = ("amplitude-scaled Newton on the banded FE system (stzgran.numerics.steady); "
              "closed form where model = local")
    jammed = [p.H for p in profiles if p.status == "jammed"]
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.io.plotting_profile import profile_figure

    fig = profile_figure(profiles, title=_title(theta, params))
    with OutputSet(out_dir) as out:
        out.write_csv("profile.csv", frame)
        out.save_figure("profile.png", fig)
        out.write_json("profile.json", sidecar(
            "profile", params, method=method, settings=settings,
            status="ok" if not jammed else "some-jammed", wall_time_s=timer.seconds,
            results=results))
    report_written(out.written)
    if jammed:
        shown = ", ".join(f"{h:g}" for h in jammed)
        stop = f"{hstop:.6g}" if math.isfinite(hstop) else "∞ (θ at or below the Coulomb angle)"
        click.echo(f"Warning: H = {shown} ≤ H_stop(θ = {theta:g}°) = {stop}: jammed, no "
                   "flowing steady state (zero rate and temperature written)", err=True)
    _print_summary(profiles, theta, hstop)


def _frame(profiles, theta):
    import numpy as np
    import pandas as pd

    parts = []
    for p in profiles:
        n = p.y.size
        parts.append(pd.DataFrame({
            "theta_deg": np.full(n, float(theta)), "H": np.full(n, p.H), "y": p.y,
            "y_over_H": p.y / p.H, "Delta": p.Delta, "T": p.T, "strain_rate": p.strain_rate,
            "omega": p.omega, "u": p.u, "model": p.method, "status": p.status}))
    return pd.concat(parts, ignore_index=True)[list(CSV_COLUMNS)]


def _title(theta, params):
    return (f"Steady profiles, θ = {theta:g}° (γ = {params.gamma:g}, μ = {params.mu:g}, "
            f"ℓ = {params.ell:g}, E0 = {params.E0:g}, α = {params.alpha:g})")


def _print_summary(profiles, theta, hstop):
    click.echo(f"θ = {theta:g}°, H_stop = {hstop:.6g}")
    for p in profiles:
        if p.status == "jammed":
            click.echo(f"H = {p.H:g}: jammed")
            continue
        click.echo(f"H = {p.H:g}: {p.method}, N = {p.N}, {p.iterations} iterations, "
                   f"residual {p.residual:.2g}; u(H) = {p.u[-1]:.6g}, T(0) = {p.T[0]:.6g}, "
                   f"Δ(0) = {p.Delta[0]:.6g}")
