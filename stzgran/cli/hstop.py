"""``stzgran hstop``: the H_stop(θ) phase diagram.

Parses the options and hands them to :func:`stzgran.studies.hstop.run_hstop`; writes what
:func:`~stzgran.studies.hstop.write_hstop` stages, prints the study's summary and its
tolerance warning, and exits 1 when an angle missed --rtol (files written, marked).
"""

import click

from stzgran.cli.common import (echo_lines, out_option, parameter_options, progress,
                                quiet_option, report_written, warn)
from stzgran.studies.hstop import (CLI_METHOD_NAMES, DEFAULT_METHOD, DEFAULT_N,
                                   DEFAULT_RANGE, DEFAULT_RTOL, DEFAULT_T_END)

#: Methods offered on the command line (from the registry; the library also has
#: "exact-bisection").
CLI_METHODS = CLI_METHOD_NAMES
#: The default sweep as --help writes it.
DEFAULT_RANGE_TEXT = ":".join(f"{v:g}" for v in DEFAULT_RANGE)


def _parse_range(text):
    from stzgran.errors import InputError

    if not text.strip():
        raise InputError("--theta-range is empty; give START:STOP:STEP in degrees, e.g. "
                         f"{DEFAULT_RANGE_TEXT} (or leave the option out for that default)")
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, step = (float(p) for p in parts)
    except ValueError:
        raise InputError(f"theta range {text!r} does not parse; give START:STOP:STEP in "
                         f"degrees, e.g. {DEFAULT_RANGE_TEXT}") from None
    return start, stop, step


@click.command()
@click.option("--theta-range", "theta_range", metavar="START:STOP:STEP", default=None,
              help="Sweep of angles in degrees, STOP included when on the grid "
                   f"[default: {DEFAULT_RANGE_TEXT} unless --theta is given].")
@click.option("--theta", "thetas", type=float, multiple=True, metavar="DEG",
              help="A single angle (degrees); repeatable; combined with --theta-range.")
@click.option("--method", type=click.Choice(CLI_METHODS), default=DEFAULT_METHOD,
              show_default=True,
              help="exact: closed form (rounding-accurate, the fastest); linear: principal "
                   "eigenvalue of the discretised linearised operator against 1, root-found "
                   "on H; nonlinear: sign of the amplitude variable b of the steady "
                   "nonlinear problem (profile solver), root-found on H; dynamic: "
                   "bisection on the flow/jam verdict of the time integration (stzgran "
                   "evolve) to --t-end, bracketing H_stop as finely as the horizon allows.")
@click.option("--rtol", type=float, default=DEFAULT_RTOL, show_default=True,
              help="Tolerance on the estimated relative error of H_stop (root-finder "
                   "bracket plus the discretisation and rounding estimates), in (0, 0.1). "
                   "An angle whose estimate exceeds it gets status tolerance-not-met: "
                   "exit 1, files written and the angle marked.")
@click.option("--N", "N", type=int, default=None,
              help="Mesh intervals on [0, H] of the linear / nonlinear method (both also use "
                   f"2N for Richardson and N/2 for the error estimate) or of the dynamic "
                   f"method [default: {DEFAULT_N['linear']} / {DEFAULT_N['nonlinear']} / "
                   f"{DEFAULT_N['dynamic']}].")
@click.option("--t-end", "t_end", type=float, default=None,
              help="Horizon of the dynamic method (model time units) "
                   f"[default: {DEFAULT_T_END:g}].")
@click.option("--data", "data_file", type=click.Path(dir_okay=False), default=None,
              help="CSV with columns theta_deg, hstop_d to overlay [default: the bundled "
                   "table, sampled from a fit law].")
@click.option("--no-data", is_flag=True, help="Overlay no reference table.")
@quiet_option
@parameter_options
@out_option
def hstop(theta_range, thetas, method, rtol, N, t_end, data_file, no_data, quiet, params,
          out_dir):
    """Jamming phase diagram H_stop(θ): the thinnest layer that still flows.

    A layer of height H at angle θ flows iff A(θ) κ1(H) > 1, with A = γ tanθ tanh(μ tanθ)
    and κ1 the principal eigenvalue of the nonlocal kernel; the closed form is
    H_stop = (2ℓ/q) arctan(1/q), q = √(A − 1). At θ ≤ Φ (Coulomb angle) no layer flows
    at any height: H_stop = inf, status jams-at-any-height.

    Writes hstop.csv (theta_deg, hstop, status, method, bracket_lo, bracket_hi,
    rel_error_estimate, evaluations, iterations), hstop.png and hstop.json. An angle
    whose rel_error_estimate exceeds --rtol is written with status tolerance-not-met,
    named in a warning, and the command exits 1.

    Example: stzgran hstop --theta-range 18:32:0.5 --method linear
    """
    from stzgran.io.output import OutputSet
    from stzgran.studies.hstop import run_hstop, write_hstop

    parsed = None if theta_range is None else _parse_range(theta_range)
    study = run_hstop(params, theta_range=parsed, thetas=thetas, method=method, rtol=rtol,
                      N=N, t_end=t_end, data_file=data_file, no_data=no_data,
                      progress=lambda n: progress(None, "hstop", quiet, length=n))
    with OutputSet(out_dir) as out:
        write_hstop(study, out)
    report_written(out.written)
    echo_lines(study.summary)
    warn(study.tolerance_warning)
    if not study.ok:
        click.get_current_context().exit(1)
