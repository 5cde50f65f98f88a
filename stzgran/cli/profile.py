"""``stzgran profile``: steady profiles Δ, T, u of layers on an incline (paper's Fig. 1 a–c)."""

import math

import click

from stzgran.cli.common import (echo_lines, out_option, parameter_options, progress,
                                quiet_option, report_written, warn)
from stzgran.errors import InputError

#: Default heights: those of the paper's Fig. 1(a–c) (bead diameters).
DEFAULT_HEIGHTS = "5,10,20,40"
#: Default angle of the paper's Fig. 1(a–c) (degrees).
DEFAULT_THETA = 24.0
#: Model choices of stzgran.studies.profile.run_profile.
MODELS = ("auto", "local", "nonlocal")
#: Discretisations of the nonlocal solve (stzgran.solvers.steady.adaptive.METHODS; kept
#: literal here so that --help loads no numerics, and checked equal by a test).
METHODS = ("auto", "spectral", "differences")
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
                   "default 1e-6, at least 1e-12. Each height is solved at rising "
                   "resolution (see --method) with an a-posteriori error estimate; "
                   "levels are added until the estimate meets R or --max-N is reached "
                   "(then status tolerance-not-met, exit 1, files written and marked).")
@click.option("--N", "N", type=int, default=None, metavar="INT",
              help="Intervals of the coarsest finite-difference mesh (default 64), for "
                   "--method differences and where auto falls back on it; the spectral "
                   "levels choose their own degrees. The accuracy comes from --rtol, not "
                   "from N.")
@click.option("--max-N", "max_N", type=int, default=None, metavar="INT",
              help="Cost cap: intervals of the finest level (default and largest 16384: "
                   "beyond it rounding errors grow with N), and the largest total degree "
                   "of the spectral levels (at most 1280).")
@click.option("--method", type=click.Choice(METHODS), default="auto", show_default=True,
              help="Discretisation of the nonlocal solve. spectral: Chebyshev collocation "
                   "on elements, degree raised until the estimate meets --rtol "
                   "(geometric convergence); differences: finite elements on nested "
                   "meshes N, 2N, 4N, … with Richardson extrapolation; auto: spectral, "
                   "then differences if it misses --rtol (the smaller estimate wins).")
@click.option("--model", type=click.Choice(MODELS), default="auto",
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
def profile(theta, heights, rtol, N, max_N, method, model, max_iter, quiet, params,
            out_dir):
    """Steady profiles of layers of height H on a plane inclined at θ (Fig. 1 a–c).

    Solves the steady nonlocal STZ equations (Λ = 1, ω the exponential kernel integral
    over the material) for each H by an amplitude-scaled Newton method, to --rtol with
    an error estimate: spectral collocation first, finite differences with Richardson
    extrapolation where it misses (--method). A layer with H ≤ H_stop(θ) has no flowing
    steady state: it is reported as jammed (zero rate and temperature), with a warning.

    Writes profile.csv (long format: one row per height and node, columns theta_deg, H,
    y, y_over_H, Delta, T, strain_rate, omega, u, model, status), profile.png (Δ, T, u
    against y/H) and profile.json (sidecar with per-height status, model, rtol,
    rel_error_estimate and grid). ρg = 1, u(0) = 0, du/dy = 2 ε̇.

    Example: stzgran profile --theta 24 --H 5,10,20,40
    """
    from stzgran.studies.profile import run_profile, write_profile

    H_list = _heights(heights)
    result = run_profile(theta, H_list, params, rtol=rtol, N=N, max_N=max_N, model=model,
                         max_iter=max_iter, method=method,
                         progress=lambda items: progress(items, "profiles", quiet))
    report_written(write_profile(result, out_dir))
    warn(result.jammed_warning)
    echo_lines(result.summary)
    warn(result.tolerance_warning)
    if not result.ok:
        click.get_current_context().exit(1)
