"""The ``stzgran`` command line: the group, its shared options and the study commands."""

import contextlib
import errno
import functools
import logging
import os
import signal
import sys

import click

import stzgran
from stzgran import budget
from stzgran.status import InputError, SolverError, WriteError
from stzgran.studies.hstop import (CLI_METHOD_NAMES, DEFAULT_METHOD, DEFAULT_N, DEFAULT_RANGE,
                                   DEFAULT_RTOL, DEFAULT_T_END, default_rtol)

EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_CLOSED_PIPE = 2, 1, 141
DEBUG_VARIABLE = "STZGRAN_DEBUG"
MAX_BUDGET_SECONDS = 7 * 24 * 3600.0
#: The running command's budget (s), what it has reached (a callable → str) and, unless
#: stdout is a terminal, the notes for stderr, printed once stdout is flushed.
_RUN = {"seconds": None, "reached": None, "written": None}


def _one_line(text) -> str:
    return "; ".join(line.strip() for line in str(text).splitlines() if line.strip())


def _error_message(exc: BaseException):  # → (the ``Error:`` line's text, the exit status)
    if isinstance(exc, click.ClickException):
        usage = isinstance(exc, click.UsageError) and exc.ctx is not None
        hint = f" (see {exc.ctx.command_path} --help)" if usage else ""
        return _one_line(exc.format_message()) + hint, exc.exit_code
    for kind, prefix, code in ((InputError, "", EXIT_BAD_INPUT), (WriteError, "", EXIT_FAILURE),
                               (SolverError, "solver failed: ", EXIT_FAILURE)):
        if isinstance(exc, kind):
            return prefix + _one_line(exc), code
    cause, seen = exc, set()  # an interrupt or spent budget among the causes is the reason
    while cause is not None and id(cause) not in seen:
        seen.add(id(cause))
        if isinstance(cause, (budget.Interrupted, KeyboardInterrupt, click.Abort)):
            number = budget.signal_number() if isinstance(cause, budget.Interrupted) else 2
            name = "(Ctrl-C)" if number == signal.SIGINT else f"by {signal.Signals(number).name}"
            return f"interrupted {name}; no files written", 128 + number
        if isinstance(cause, budget.TimeLimitReached):
            reached = ""
            with contextlib.suppress(Exception):  # a progress note must never hide the limit
                reached = "" if _RUN["reached"] is None else ": " + _RUN["reached"]()
            return (f"time limit of --max-seconds {_RUN['seconds']:g} reached (status "
                    f"time-budget){reached}; no files written; raise --max-seconds or ask for "
                    "less", EXIT_FAILURE)
        cause = cause.__cause__ or cause.__context__
    if os.environ.get(DEBUG_VARIABLE):
        raise exc
    return (f"internal error {type(exc).__name__}: {_one_line(exc)[:300]}; a bug in stzgran: "
            f"please report it with the command line ({DEBUG_VARIABLE}=1 shows where)",
            EXIT_FAILURE)


#: click's error for a bare group (click ≥ 8.2; before, it printed the help itself).
_NO_ARGS = getattr(click.exceptions, "NoArgsIsHelpError", ())


class StzgranGroup(click.Group):
    """A click group that reports every error in one ``Error: …`` line, no traceback."""

    def main(self, args=None, prog_name=None, complete_var=None, **extra):
        _RUN.update(seconds=None, reached=None)
        for stream in (sys.stdout, sys.stderr):  # any PYTHONIOENCODING: replace what it lacks
            with contextlib.suppress(AttributeError, ValueError):  # a test runner's stream
                stream.reconfigure(errors="replace")
        os.environ["MPLBACKEND"] = "Agg"
        logging.getLogger("matplotlib").setLevel(logging.ERROR)
        with budget.interrupts():
            try:
                code = self._run_held(args, prog_name, complete_var, **extra)
                # A budget spent while the finished outputs were renamed into place stopped
                # nothing: the command completed. A Ctrl-C then is still the user's stop.
                if budget.pending() is budget.Interrupted:
                    click.echo("Error: interrupted while the outputs were renamed into "
                               "place; they are complete", err=True)
                    code = 128 + budget.signal_number()
            except BrokenPipeError:  # what is still buffered for the pipe goes nowhere
                with contextlib.suppress(OSError, ValueError):
                    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
                code = EXIT_CLOSED_PIPE
            except (KeyboardInterrupt, budget.Interrupted, budget.TimeLimitReached,
                    Exception) as exc:
                message, code = _error_message(exc)
                click.echo(f"Error: {message}", err=True)
        with contextlib.suppress(AttributeError, ValueError):  # not under a test runner
            sys.stdout.fileno()
            # The command has ended: a stop signal during the interpreter's teardown changes
            # nothing, so it ends the process with the command's own status.
            for number in budget.STOP_SIGNALS:
                if signal.getsignal(number) is not signal.SIG_IGN:
                    signal.signal(number, lambda *_: os._exit(code))
        sys.exit(code)

    def _run_held(self, args, prog_name, complete_var, **extra) -> int:
        # Run, flush stdout, then publish the files (held): a full stdout leaves none.
        from stzgran.io.output import held, write_error

        closed = False
        with contextlib.suppress(OSError, ValueError):  # ValueError: a test runner's stream
            _RUN["written"] = None if os.isatty(sys.stdout.fileno()) else []
        with held():
            try:
                try:
                    rv = super().main(args, prog_name, complete_var, standalone_mode=False,
                                      **extra)
                except _NO_ARGS as exc:  # bare ``stzgran``: its help, on stdout
                    rv = click.echo(exc.format_message())
                sys.stdout.flush()
            except SystemExit:  # click's answer to an EPIPE: exit 1, its streams pacified
                if not isinstance(sys.stdout, click.utils.PacifyFlushWrapper):
                    raise
                closed = True
            except OSError as exc:  # a file's is a WriteError: this is stdout's or stderr's
                if exc.errno == errno.ENOSPC:
                    raise write_error(exc, "stdout; no files written") from None
                if exc.errno != errno.EPIPE:
                    raise
                closed = True
        notes, _RUN["written"] = _RUN["written"], None
        if closed:  # quietly: the files are published, nothing more is said
            raise BrokenPipeError()
        for line in notes or []:
            click.echo(line, err=True)
        return rv if isinstance(rv, int) else 0


def note_progress(describe) -> None:
    """Tell the time-limit message what the command has reached: ``describe()`` → str."""
    _RUN["reached"] = describe


def max_seconds_option(default: float):
    """Add ``--max-seconds S`` (:func:`stzgran.budget.time_budget`) with this default."""

    def decorator(func):
        @functools.wraps(func)
        def wrapper(*args, max_seconds, **kwargs):
            if not 0 < max_seconds <= MAX_BUDGET_SECONDS:
                raise InputError(f"--max-seconds {max_seconds}: give a positive number of "
                                 f"seconds, at most {MAX_BUDGET_SECONDS:g}")
            _RUN["seconds"] = max_seconds
            note_progress(lambda: "still starting up (imports and input checks)")
            with budget.time_budget(max_seconds, error=budget.TimeLimitReached):
                return func(*args, **kwargs)

        return click.option(
            "--max-seconds", "max_seconds", type=float, default=default, metavar="S",
            help="Wall-time budget: past it the command stops and writes no file.")(wrapper)

    return decorator


def parameter_options(func):
    """Add ``--config`` and the per-parameter overrides; pass ``params`` to the command."""
    from stzgran.parameters import PARAMETER_DOCS, USABLE_RANGE, resolve_parameters

    @functools.wraps(func)
    def wrapper(*args, config, **kwargs):
        params = resolve_parameters(config, {name: kwargs.pop(name) for name in PARAMETER_DOCS})
        return func(*args, params=params, **kwargs)

    for name in reversed(PARAMETER_DOCS):
        wrapper = click.option(
            f"--{name}", name, type=float,
            help=f"Override {PARAMETER_DOCS[name]}; usable {USABLE_RANGE[0]:g} … "
                 f"{USABLE_RANGE[1]:g}.")(wrapper)
    return click.option("--config", type=click.Path(dir_okay=False),
                        help="TOML file of the parameters [default: the paper's fit].")(wrapper)


def _checked_out_dir(ctx, param, value):
    from stzgran.io.output import check_out_dir

    check_out_dir(value, stem=ctx.info_name)
    return value


def out_option(func=None, *, default="results",
               help="Folder for the CSV, PNG and JSON outputs."):
    """Add ``--out DIR`` (default ``results/``), validated before the command runs."""
    option = click.option("--out", "out_dir", type=click.Path(file_okay=False), default=default,
                          callback=_checked_out_dir, help=help)
    return option(func) if func is not None else option


quiet_option = click.option("--quiet", is_flag=True, help="No progress bar.")
_json_option = click.option("--json", "as_json", is_flag=True, help="Print the results as JSON.")


def progress(iterable, label: str, quiet: bool, length=None):
    """A progress bar on stderr (hidden with ``quiet`` or when stderr is not a terminal)."""
    return click.progressbar(iterable, label=label, length=length, file=sys.stderr,
                             hidden=quiet or not sys.stderr.isatty())


def note(lines) -> None:
    """Print notes on stderr; unless stdout is a terminal, once it is flushed (:data:`_RUN`)."""
    if _RUN["written"] is not None:
        _RUN["written"].extend(lines)
        return
    for line in lines:
        click.echo(line, err=True)


def report_written(paths) -> None:
    """Name the files written, on stderr (:func:`note`)."""
    note([f"wrote {path}" for path in paths])


def _finish(result, written, as_json=False) -> None:  # exit 1 unless ``result.ok``
    report_written(written)
    note([f"Warning: {line}" for line in result.warnings])
    if as_json:
        from stzgran.io.output import to_json

        sys.stdout.write(to_json(result.results))
    else:
        for line in result.summary:
            click.echo(line)
    if not result.ok:
        click.get_current_context().exit(1)


@click.group(cls=StzgranGroup,
             context_settings={"help_option_names": ["-h", "--help"], "show_default": True})
@click.version_option(stzgran.__version__, prog_name="stzgran")
def main():
    """Jamming phase diagram of dense granular flow from STZ theory (Lemaître 2002)."""


@main.command("shear")
@click.option("--theta", "thetas", type=float, multiple=True, metavar="DEG",
              help="Stress ratio as an angle, ζ = tan θ (degrees); repeatable.")
@_json_option
@parameter_options
@out_option
def shear_command(thetas, as_json, params, out_dir):
    """Shear cell: Coulomb angle Φ and, per θ, the flowing state and Bagnold coefficients.

    Writes shear.json and, with --theta, shear.csv (docs/shear.md).
    """
    from stzgran.studies.shear import run_shear, write_shear

    result = run_shear(thetas, params)
    _finish(result, write_shear(result, out_dir), as_json)


DEFAULT_RANGE_TEXT = ":".join(f"{v:g}" for v in DEFAULT_RANGE)
DEFAULT_N_TEXT = ", ".join(f"{name} {n}" for name, n in DEFAULT_N.items())


def _numbers(text, option: str, sep: str, example: str, count=None) -> list:
    try:
        values = [float(t) for t in str(text).split(sep)]
    except ValueError:
        values = []
    if not values or count not in (None, len(values)):
        raise InputError(f"{option} {text!r} does not parse; give {example}")
    return values


@main.command("hstop")
@click.option("--theta-range", "theta_range", metavar="START:STOP:STEP",
              help=f"Angles in degrees, STOP included [default: {DEFAULT_RANGE_TEXT}].")
@click.option("--theta", "thetas", type=float, multiple=True, metavar="DEG",
              help="A single angle (degrees); repeatable; combined with --theta-range.")
@click.option("--method", type=click.Choice(CLI_METHOD_NAMES), default=DEFAULT_METHOD,
              help="How H_stop is computed (docs/hstop.md).")
@click.option("--rtol", type=float,
              help="Tolerance on the estimated relative error of H_stop, in [1e-12, 0.1] "
                   f"[default: {DEFAULT_RTOL:g}; {default_rtol('dynamic'):g} for dynamic].")
@click.option("--N", "N", type=int, help=f"Mesh intervals [default: {DEFAULT_N_TEXT}].")
@click.option("--t-end", "t_end", type=float,
              help=f"Horizon of the dynamic method (model time) [default: {DEFAULT_T_END:g}].")
@click.option("--data", "data_file", type=click.Path(dir_okay=False),
              help="CSV (theta_deg, hstop_d) to overlay [default: the bundled table].")
@click.option("--no-data", is_flag=True, help="Overlay no reference table.")
@quiet_option
@parameter_options
@out_option
def hstop_command(theta_range, quiet, params, out_dir, **options):
    """Jamming phase diagram H_stop(θ): the thinnest layer that still flows.

    Writes hstop.csv, .png, .json; an angle missing --rtol is tolerance-not-met: exit 1.
    """
    from stzgran.studies.hstop import run_hstop, write_hstop

    example = f"START:STOP:STEP in degrees, e.g. {DEFAULT_RANGE_TEXT}"
    parsed = None if theta_range is None else _numbers(theta_range, "--theta-range", ":",
                                                       example, count=3)
    result = run_hstop(params, theta_range=parsed, **options,
                       progress=lambda n: progress(None, "hstop", quiet, length=n))
    _finish(result, write_hstop(result, out_dir))


@main.command("profile")
@click.option("--theta", type=float, default=24.0, metavar="DEG",
              help="Inclination θ of the plane (degrees).")
@click.option("--H", "heights", default="5,10,20,40", metavar="LIST",
              help="Comma-separated layer heights (unit of ℓ).")
@click.option("--rtol", type=float, metavar="R",
              help="Relative tolerance of u(H), T(0), Δ(0) and the profiles [default: 1e-6].")
@click.option("--N", "N", type=int, metavar="INT",
              help="Intervals of the coarsest finite-difference mesh [default: 64].")
@click.option("--max-N", "max_N", type=int, metavar="INT",
              help="Cost cap: intervals of the finest level [default and at most 16384].")
@click.option("--method", type=click.Choice(("auto", "spectral", "differences")),
              default="auto", help="Discretisation (docs/profile.md).")
@click.option("--model", type=click.Choice(("auto", "local", "nonlocal")), default="auto",
              help="local: the closed form (H ≫ ℓ); auto: it within --rtol.")
@click.option("--max-iter", "max_iter", type=int, metavar="INT",
              help="Newton iteration cap per level [default: the solver's].")
@quiet_option
@parameter_options
@out_option
def profile_command(heights, quiet, params, out_dir, **options):
    """Steady profiles Δ, T, u of layers on a plane inclined at θ (Fig. 1 a–c).

    Writes profile.csv, .png, .json; H ≤ H_stop(θ) is jammed (a warning), a height missing
    --rtol is tolerance-not-met: exit 1.
    """
    from stzgran.studies.profile import run_profile, write_profile

    heights = _numbers(heights, "--H", ",", "a comma-separated list of layer heights, e.g. 5,10")
    if len(heights) > 100:
        raise InputError(f"--H: {len(heights)} heights given, more than 100; run several commands")
    result = run_profile(heights=heights, params=params, **options,
                         progress=lambda items: progress(items, "profiles", quiet))
    _finish(result, write_profile(result, out_dir))


@main.command("evolve")
@click.option("--theta", type=float, default=24.0, metavar="DEG", help="Inclination θ in degrees.")
@click.option("--H", "H", type=float, default=1.5, help="Layer height (ℓ).")
@click.option("--t-end", type=float, default=1e4, help="Horizon (model time).")
@click.option("--init", type=click.Choice(("steady", "uniform", "jammed")), default="steady",
              help="Initial state (docs/evolve.md).")
@click.option("--H-init", "H_init", type=float,
              help="--init steady: the source layer's height [default: 2 max(H, H_stop)].")
@click.option("--theta-init", type=float, metavar="DEG",
              help="--init steady: the source layer's angle [default: --theta].")
@click.option("--perturbation", type=float, default=1e-6,
              help="--init jammed: T = perturbation · σ E0 sinh(μζ)/α.")
@click.option("--lambda-init", type=float, default=1.0, help="Initial STZ density Λ, every depth.")
@click.option("--n-out", type=int, default=25, help="Snapshots in evolve.csv.")
@click.option("--N", "N", type=int, default=256, help="Mesh intervals.")
@click.option("--mesh", type=click.Choice(("graded", "composite", "uniform")), default="graded",
              help="Mesh kind.")
@click.option("--method", type=click.Choice(("BDF", "Radau")), default="BDF",
              help="Implicit scipy integrator.")
@click.option("--rtol", type=float, default=1e-7,
              help="Relative tolerance of the integrator, in [1e-12, 1e-2].")
@click.option("--space-rtol", type=float, default=1e-2, help="Spatial error tolerance at t_end.")
@_json_option
@parameter_options
@out_option
@max_seconds_option(600.0)
def evolve_command(as_json, params, out_dir, **options):
    """Integrate Δ, Λ, T in time at every depth: does the layer flow or jam (docs/evolve.md)?"""
    from stzgran.studies.evolve import run_evolve, write_evolve

    result = run_evolve(params=params, **options, note_progress=note_progress)
    _finish(result, write_evolve(result, out_dir), as_json)


# These use the options above: imported last.
from stzgran.cli.bench import bench  # noqa: E402
from stzgran.cli.fit import fit  # noqa: E402
from stzgran.cli.paper import paper  # noqa: E402

main.add_command(fit)
main.add_command(paper)
main.add_command(bench)
