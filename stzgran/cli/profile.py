"""``stzgran profile``: steady profiles Δ, T, u of layers on an incline (paper's Fig. 1 a–c)."""

import math

import click

from stzgran.cli.common import (Timer, out_option, parameter_options, progress, quiet_option,
                                report_written)
from stzgran.errors import InputError, SolverError
from stzgran.io.schemas import PROFILE_COLUMNS

#: Default heights: those of the paper's Fig. 1(a–c) (bead diameters).
DEFAULT_HEIGHTS = "5,10,20,40"
#: Default angle of the paper's Fig. 1(a–c) (degrees).
DEFAULT_THETA = 24.0
#: Most layer heights in one --H list (each is a full profile of N + 1 rows).
MAX_HEIGHTS = 100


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
@click.option("--rtol", type=float, default=None, metavar="R",
              help="Relative tolerance of u(H), T(0), Δ(0) and the profiles (max-norm), "
                   "default 1e-6, at least 1e-12. Each height is solved on nested meshes "
                   "N, 2N, 4N, … and extrapolated, with an a-posteriori error estimate; "
                   "levels are added until the estimate meets R or --max-N is reached "
                   "(then status tolerance-not-met, exit 1, files written and marked).")
@click.option("--N", "N", type=int, default=None, metavar="INT",
              help="Coarsest level of the nested meshes (default 64); the accuracy comes "
                   "from --rtol, not from N.")
@click.option("--max-N", "max_N", type=int, default=None, metavar="INT",
              help="Cost cap: intervals of the finest level (default and largest 16384: "
                   "beyond it rounding errors grow with N).")
@click.option("--model", type=click.Choice(["auto", "local", "nonlocal"]), default="auto",
              show_default=True,
              help="nonlocal: error-controlled Newton solver; local: closed form (H ≫ ℓ "
                   "limit, the local model's exact solution); auto: the closed form only "
                   "where its pointwise deviation from the nonlocal fields (base and surface "
                   "layers included) is estimated ≤ --rtol, else nonlocal.")
@click.option("--max-iter", "max_iter", type=int, default=None, metavar="INT",
              help="Newton iteration cap per mesh level (default: the steady solver's, "
                   "recorded in profile.json; a solve that reaches it fails: max-iterations, "
                   "exit 1).")
@quiet_option
@parameter_options
@out_option
def profile(theta, heights, rtol, N, max_N, model, max_iter, quiet, params, out_dir):
    """Steady profiles of layers of height H on a plane inclined at θ (Fig. 1 a–c).

    Solves the steady nonlocal STZ equations (Λ = 1, ω the exponential kernel integral
    over the material) for each H by an amplitude-scaled Newton method whose linear
    algebra is banded, O(N) per step. A layer with H ≤ H_stop(θ) has no flowing steady
    state: it is reported as jammed (zero rate and temperature), with a warning.

    Writes profile.csv (long format: one row per height and node, columns theta_deg, H,
    y, y_over_H, Delta, T, strain_rate, omega, u, model, status), profile.png (Δ, T, u
    against y/H) and profile.json (sidecar with per-height status, model, rtol,
    rel_error_estimate and grid). ρg = 1, u(0) = 0, du/dy = 2 ε̇.

    Example: stzgran profile --theta 24 --H 5,10,20,40
    """
    from stzgran.solvers import steady
    from stzgran.solvers.steady import adaptive
    from stzgran.model.stz import check_angle, hstop_exact

    check_angle(theta)
    from stzgran.model.stz import check_rates

    check_rates(theta, params)
    H_list = _heights(heights)
    rtol = adaptive.check_rtol(adaptive.DEFAULT_RTOL if rtol is None else rtol)
    max_N = adaptive.check_max_n(adaptive.DEFAULT_MAX_N if max_N is None else max_N)
    N = adaptive.N0 if N is None else N
    from stzgran.discretisation.mesh import MIN_INTERVALS

    if not MIN_INTERVALS <= N <= max_N // 4:
        raise InputError(f"--N {N}: the coarsest level needs between {MIN_INTERVALS} and "
                         f"--max-N/4 = {max_N // 4} intervals")
    max_iter = steady.MAX_NEWTON_ITER if max_iter is None else max_iter
    if max_iter < 1:
        raise InputError(f"--max-iter {max_iter}: give at least 1 Newton iteration")

    rows = []
    with Timer() as timer:
        with progress(H_list, "profiles", quiet) as bar:
            for H in bar:
                rows.append(_solve(theta, H, params, rtol, N, max_N, model, max_iter))
    profiles = [r["profile"] for r in rows]
    failed = [p for p in profiles if not p.converged and p.status != "tolerance-not-met"]
    if failed:
        p = failed[0]
        raise SolverError(f"H = {p.H:g}: {p.message}", status=p.status,
                          iterations=p.iterations, residual=p.residual)
    hstop = float(hstop_exact(theta, params))
    frame = _frame(profiles, theta)
    results = {"theta_deg": theta, "hstop": hstop,
               "profiles": [_summary(r, rtol) for r in rows]}
    settings = {"rtol": rtol, "N_start": N, "max_N": max_N, "model": model,
                "mesh": "composite", "safety_factor": adaptive.SAFETY,
                "newton_tol": adaptive.LEVEL_NEWTON_TOL,
                "max_newton_iterations": max_iter, "heights": H_list}
    method = ("threshold-matched amplitude-scaled Newton on the banded FE system "
              "(stzgran.solvers.steady) on nested composite meshes N, 2N, 4N, Richardson "
              "extrapolation with an a-posteriori estimate (stzgran.solvers.steady.adaptive); "
              "closed form where model = local")
    jammed = [p.H for p in profiles if p.status == "jammed"]
    missed = [r for r in rows if r["profile"].status == "tolerance-not-met"]
    status = "tolerance-not-met" if missed else ("some-jammed" if jammed else "ok")
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.plotting.figures import add_figures
    from stzgran.plotting.profile import profile_figure, profile_figure_text

    text = profile_figure_text(profiles, theta, hstop, params)
    fig = profile_figure(profiles, text=text)
    with OutputSet(out_dir) as out:
        out.write_csv("profile.csv", frame)
        out.save_figure("profile.png", fig)
        out.write_json("profile.json", add_figures(sidecar(
            "profile", params, method=method, settings=settings,
            status=status, wall_time_s=timer.seconds, results=results), text))
    report_written(out.written)
    if jammed:
        shown = ", ".join(f"{h:g}" for h in jammed)
        stop = f"{hstop:.6g}" if math.isfinite(hstop) else "∞ (θ at or below the Coulomb angle)"
        click.echo(f"Warning: H = {shown} ≤ H_stop(θ = {theta:g}°) = {stop}: jammed, no "
                   "flowing steady state (zero rate and temperature written)", err=True)
    _print_summary(rows, theta, hstop)
    if missed:
        worst = max(max(r["estimate"].values()) for r in missed)
        shown = ", ".join(f"{r['profile'].H:g}" for r in missed)
        click.echo(f"Warning: H = {shown}: tolerance-not-met, estimated relative error up to "
                   f"{worst:.2g} > rtol {rtol:g} at --max-N {max_N} (numbers written, marked "
                   "tolerance-not-met)", err=True)
        click.get_current_context().exit(1)


def _solve(theta, H, params, rtol, N, max_N, model, max_iter):
    """One height: the closed form, or the error-controlled nonlocal solve."""
    from stzgran.solvers import steady
    from stzgran.solvers.steady import adaptive

    deviation = math.nan
    if model == "auto":
        from stzgran.solvers.steady.local_model import local_model_deviation_estimate

        deviation = local_model_deviation_estimate(theta, H, params)
        model = "local" if deviation <= rtol else "nonlocal"
    if model == "local":
        prof = steady.steady_profile(theta, H, params, 4 * N, model="local")
        prof.local_deviation = deviation
        # The closed form is the local model's exact solution (error: rounding only).
        zero = {name: 0.0 for name in (*adaptive.SCALARS, "profiles")}
        return {"profile": prof, "estimate": zero, "levels": [], "cost": 0}
    ctl = adaptive.controlled_profile(theta, H, params, rtol, max_N=max_N, N_start=N,
                                      max_iter=max_iter)
    ctl.profile.local_deviation = deviation
    return {"profile": ctl.profile, "estimate": ctl.estimate, "levels": ctl.levels,
            "cost": ctl.cost}


def _summary(row, rtol):
    p = row["profile"]
    out = p.summary()
    out["local_deviation_estimate"] = p.local_deviation
    out["rtol"] = rtol
    out["rel_error_estimate"] = dict(row["estimate"]) if p.status != "jammed" else {}
    out["grid"] = {"mesh": p.mesh_kind, "levels": list(row["levels"]),
                   "nodes_reported": int(p.y.size), "intervals_solved": int(row["cost"])}
    return out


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
    return pd.concat(parts, ignore_index=True)[list(PROFILE_COLUMNS)]


def _print_summary(rows, theta, hstop):
    click.echo(f"θ = {theta:g}°, H_stop = {hstop:.6g}")
    for row in rows:
        p = row["profile"]
        if p.status == "jammed":
            click.echo(f"H = {p.H:g}: jammed")
            continue
        est = max(row["estimate"].values()) if row["estimate"] else math.nan
        levels = "/".join(str(n) for n in row["levels"]) or "closed form"
        click.echo(f"H = {p.H:g}: {p.method}, {p.status}, N = {levels}, estimated error "
                   f"{est:.1g}; u(H) = {p.u[-1]:.10g}, T(0) = {p.T[0]:.10g}, "
                   f"Δ(0) = {p.Delta[0]:.10g}")
