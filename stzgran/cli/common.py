"""Options, error handling and reporting shared by every subcommand."""

from __future__ import annotations

import functools
import math
import sys
import time

import click

from stzgran.errors import InputError, SolverError

#: Exit status for bad input (same as click's usage errors).
EXIT_BAD_INPUT = 2
#: Exit status for a numerical failure.
EXIT_SOLVER_FAILURE = 1


class BadInput(click.ClickException):
    """One-line ``Error: …`` message, exit status 2."""

    exit_code = EXIT_BAD_INPUT


class SolverFailure(click.ClickException):
    """One-line ``Error: …`` message with the solver's status, exit status 1."""

    exit_code = EXIT_SOLVER_FAILURE


class StzgranGroup(click.Group):
    """A click group that reports the library's errors in one line, never a traceback."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except InputError as exc:
            raise BadInput(str(exc)) from None
        except SolverError as exc:
            raise SolverFailure(f"solver failed: {exc}") from None


def _positive_float(ctx, param, value):
    if value is None:
        return None
    if not (value > 0 and value < float("inf")):
        raise click.BadParameter(f"must be finite and positive, got {value}")
    return value


def check_positive(option: str, value: float) -> float:
    """``value`` if it is finite and positive, else an InputError naming ``option``."""
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{option} must be finite and positive, got {value:g}")
    return value


def parameter_options(func):
    """Add ``--config`` and the per-parameter overrides; pass ``params`` to the command."""
    from stzgran.parameters import PARAMETER_DOCS

    @functools.wraps(func)
    def wrapper(*args, config, gamma, mu, ell, E0, alpha, eps0, **kwargs):
        from stzgran.io.config import resolve_parameters

        params = resolve_parameters(
            config, dict(gamma=gamma, mu=mu, ell=ell, E0=E0, alpha=alpha, eps0=eps0)
        )
        return func(*args, params=params, **kwargs)

    decorators = [
        click.option("--config", type=click.Path(dir_okay=False), default=None,
                     help="TOML file with a [parameters] table (default: the paper's fit, "
                          "configs/lemaitre2002.toml)."),
    ]
    for name in ("gamma", "mu", "ell", "E0", "alpha", "eps0"):
        decorators.append(click.option(
            f"--{name}", name, type=float, default=None, callback=_positive_float,
            help=f"Override {PARAMETER_DOCS[name]}."))
    for deco in reversed(decorators):
        wrapper = deco(wrapper)
    return wrapper


def out_option(func):
    """Add ``--out DIR`` (default ``results/``)."""
    return click.option("--out", "out_dir", type=click.Path(file_okay=False), default="results",
                        show_default=True, help="Folder for the CSV, PNG and JSON outputs.")(func)


def quiet_option(func):
    """Add ``--quiet`` (hide the progress bar of :func:`progress`)."""
    return click.option("--quiet", is_flag=True, help="No progress bar.")(func)


def progress(iterable, label: str, quiet: bool, length=None):
    """A progress bar on stderr (hidden with ``quiet`` or when stderr is not a terminal)."""
    return click.progressbar(iterable, label=label, length=length, file=sys.stderr,
                             hidden=quiet or not sys.stderr.isatty())


class Timer:
    """Wall-clock timer: ``with Timer() as t: ...; t.seconds``."""

    def __enter__(self):
        self._start = time.perf_counter()
        self.seconds = None
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self._start
        return False


def echo_json(results) -> None:
    """Print ``results`` as indented JSON on stdout (``--json``), numpy and inf/nan made
    JSON-safe as in the sidecars."""
    import json

    from stzgran.io.output import _jsonable

    json.dump(_jsonable(results), sys.stdout, indent=2)
    sys.stdout.write("\n")


def report_written(paths) -> None:
    """Tell the user, on stderr, which files were written (stdout stays for results)."""
    for path in paths:
        click.echo(f"wrote {path}", err=True)
