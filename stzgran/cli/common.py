"""Options, error handling and reporting shared by every subcommand.

Only what belongs to a command line lives here: click options and their callbacks, the
error-to-exit-status mapping, the progress bar and what is printed. Checks a study makes
of its inputs live in :mod:`stzgran.io.options`, timing in :mod:`stzgran.studies.timing`
(both re-exported here for the subcommands that import them from this module).
"""

from __future__ import annotations

import functools
import os
import sys

import click

from stzgran.cli.guard import (BUDGET, Interrupted, TimeLimitReached, _interrupt_handler,
                               _one_line, _stop_watchdog, max_seconds_option, note_progress)
from stzgran.errors import InputError, SolverError
from stzgran.io.options import check_positive
from stzgran.studies.timing import Timer

# Re-exported for the subcommands, which import them from here.
__all__ = ["Timer", "check_positive", "max_seconds_option", "note_progress"]

#: Exit status for bad input (same as click's usage errors).
EXIT_BAD_INPUT = 2
#: Exit status for a numerical failure (and a wall-time budget that ran out).
EXIT_SOLVER_FAILURE = 1
#: Exit status after Ctrl-C (128 + SIGINT, the shell's convention).
EXIT_INTERRUPTED = 130
#: Set this environment variable to see the traceback of an unexpected exception.
DEBUG_VARIABLE = "STZGRAN_DEBUG"


class BadInput(click.ClickException):
    """One-line ``Error: …`` message, exit status 2."""

    exit_code = EXIT_BAD_INPUT


class SolverFailure(click.ClickException):
    """One-line ``Error: …`` message with the solver's status, exit status 1."""

    exit_code = EXIT_SOLVER_FAILURE


class StzgranGroup(click.Group):
    """A click group that reports every error in one line, never a traceback.

    Usage errors (click's own and :class:`~stzgran.errors.InputError`): ``Error: …``,
    exit 2. Numerical failures (:class:`~stzgran.errors.SolverError`) and a wall-time
    budget that ran out: ``Error: …``, exit 1. Ctrl-C: one line, exit 130. Anything else
    is a bug: one line naming it, exit 1 (``STZGRAN_DEBUG=1`` shows the traceback).
    """

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except InputError as exc:
            raise BadInput(str(exc)) from None
        except SolverError as exc:
            raise SolverFailure(f"solver failed: {exc}") from None

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True,
             **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        BUDGET.__init__()
        code = 0
        with _interrupt_handler():
            try:
                try:
                    rv = super().main(args, prog_name, complete_var, standalone_mode=False,
                                      **extra)
                finally:
                    _stop_watchdog()
                code = rv if isinstance(rv, int) else 0
                if BUDGET.deferred == "interrupt":
                    raise Interrupted()
            except click.ClickException as exc:
                hint = ""
                if isinstance(exc, click.UsageError) and exc.ctx is not None:
                    hint = f" (see {exc.ctx.command_path} --help)"
                click.echo(f"Error: {_one_line(exc.format_message())}{hint}", err=True)
                code = exc.exit_code
            except (Interrupted, KeyboardInterrupt, click.Abort):
                code = _interrupted()
            except Exception as exc:
                # An interrupt that lands inside library code (matplotlib's layout, say)
                # can surface as a secondary error raised while that code unwinds: the
                # interrupt, or a budget that has run out, is then what happened.
                cause = _interrupt_behind(exc)
                if cause is None and not BUDGET.expired:
                    if os.environ.get(DEBUG_VARIABLE):
                        raise
                    click.echo(f"Error: internal error {type(exc).__name__}: "
                               f"{_one_line(exc)[:300]}; this is a bug in stzgran, please "
                               f"report it with the command line ({DEBUG_VARIABLE}=1 shows "
                               "where)", err=True)
                    code = EXIT_SOLVER_FAILURE
                elif cause is Interrupted:
                    code = _interrupted()
                else:
                    code = _time_limit_reached()
            except TimeLimitReached:
                code = _time_limit_reached()
        sys.exit(code)


def _interrupt_behind(exc: BaseException):
    """Interrupted or TimeLimitReached if one is in ``exc``'s chain of causes, else None."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, (Interrupted, TimeLimitReached)):
            return type(exc)
        exc = exc.__cause__ or exc.__context__
    return None


def _interrupted() -> int:
    """Report Ctrl-C; the exit code."""
    click.echo("Error: interrupted (Ctrl-C); no files written", err=True)
    return EXIT_INTERRUPTED


def _time_limit_reached() -> int:
    """Report the budget that ran out; the exit code."""
    reached = BUDGET.describe()
    click.echo(f"Error: time limit of --max-seconds {BUDGET.seconds:g} reached "
               f"(status time-limit){': ' + reached if reached else ''}; no files "
               "written; raise --max-seconds or ask for less", err=True)
    return EXIT_SOLVER_FAILURE


def _positive_float(ctx, param, value):
    if value is None:
        return None
    if not (value > 0 and value < float("inf")):
        raise click.BadParameter(f"must be finite and positive, got {value}")
    return value


def parameter_options(func):
    """Add ``--config`` and the per-parameter overrides; pass ``params`` to the command."""
    from stzgran.parameters import PARAMETER_DOCS, USABLE_RANGE

    @functools.wraps(func)
    def wrapper(*args, config, gamma, mu, ell, E0, alpha, eps0, **kwargs):
        from stzgran.io.config import resolve_parameters
        from stzgran.parameters import check_usable

        params = resolve_parameters(
            config, dict(gamma=gamma, mu=mu, ell=ell, E0=E0, alpha=alpha, eps0=eps0)
        )
        check_usable(params, source="" if config is None else f"from {config}")
        return func(*args, params=params, **kwargs)

    decorators = [
        click.option("--config", type=click.Path(dir_okay=False), default=None,
                     help="TOML file with a [parameters] table (default: the paper's fit, "
                          "configs/lemaitre2002.toml)."),
    ]
    for name in ("gamma", "mu", "ell", "E0", "alpha", "eps0"):
        decorators.append(click.option(
            f"--{name}", name, type=float, default=None, callback=_positive_float,
            help=f"Override {PARAMETER_DOCS[name]}; usable {USABLE_RANGE[0]:g} … "
                 f"{USABLE_RANGE[1]:g}."))
    for deco in reversed(decorators):
        wrapper = deco(wrapper)
    return wrapper


def _checked_out_dir(ctx, param, value):
    """Validate ``--out`` before any work: a folder, or one that can be created, writable,
    not a device; an existing non-file where the command's own outputs go is named."""
    from stzgran.io.output import check_out_dir

    if value is None:
        return value
    try:
        check_out_dir(value, stem=ctx.info_name)
    except InputError as exc:
        raise click.UsageError(str(exc), ctx) from None
    return value


def out_option(func=None, *, default="results",
               help="Folder for the CSV, PNG and JSON outputs."):
    """Add ``--out DIR`` (default ``results/``), validated before the command runs."""

    def decorator(f):
        return click.option("--out", "out_dir", type=click.Path(file_okay=False),
                            default=default, show_default=True, callback=_checked_out_dir,
                            help=help)(f)

    return decorator(func) if func is not None else decorator


def quiet_option(func):
    """Add ``--quiet`` (hide the progress bar of :func:`progress`)."""
    return click.option("--quiet", is_flag=True, help="No progress bar.")(func)


def progress(iterable, label: str, quiet: bool, length=None):
    """A progress bar on stderr (hidden with ``quiet`` or when stderr is not a terminal)."""
    return click.progressbar(iterable, label=label, length=length, file=sys.stderr,
                             hidden=quiet or not sys.stderr.isatty())


def echo_json(results) -> None:
    """Print ``results`` as indented JSON on stdout (``--json``), numpy and inf/nan made
    JSON-safe as in the sidecars."""
    from stzgran.io.output import to_json

    sys.stdout.write(to_json(results))


def report_written(paths) -> None:
    """Tell the user, on stderr, which files were written (stdout stays for results)."""
    for path in paths:
        click.echo(f"wrote {path}", err=True)


def echo_lines(lines) -> None:
    """Print a study's summary lines on stdout."""
    for line in lines:
        click.echo(line)


def warn(message) -> None:
    """Print ``Warning: message`` on stderr (nothing for None)."""
    if message:
        click.echo(f"Warning: {message}", err=True)
