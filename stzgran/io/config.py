"""Configuration files: TOML with one ``[parameters]`` table.

Example (``configs/lemaitre2002.toml``)::

    [parameters]
    gamma = 10.23
    mu = 0.98
    ell = 0.99

Missing parameters take the paper's values; an unknown table or key is an error that
names it.
"""

from __future__ import annotations

import sys
from pathlib import Path

from stzgran.errors import InputError
from stzgran.parameters import STZParameters

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised only on Python 3.10
    import tomli as tomllib

#: Top-level tables a configuration file may contain.
KNOWN_TABLES = ("parameters",)


def load_config(path) -> STZParameters:
    """Read a configuration file and return its parameter set.

    Parameters
    ----------
    path : str or Path
        A TOML file with a ``[parameters]`` table.

    Raises
    ------
    InputError
        If the file is missing, is not valid TOML, has an unknown table or key, or a
        value that is not a finite positive number.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise InputError(f"config file {str(path)!r} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"config file {str(path)!r} cannot be read: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"config file {str(path)!r} is not valid TOML: {exc}") from None
    unknown = sorted(set(data) - set(KNOWN_TABLES))
    if unknown:
        raise InputError(
            f"config file {str(path)!r}: unknown key {unknown[0]!r}; "
            f"put parameters in a [parameters] table"
        )
    table = data.get("parameters", {})
    if not isinstance(table, dict):
        raise InputError(f"config file {str(path)!r}: 'parameters' must be a table")
    for key, value in table.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(
                f"config file {str(path)!r}: parameter {key!r} must be a number, got {value!r}"
            )
    try:
        return STZParameters.from_mapping(table)
    except InputError as exc:
        raise InputError(f"config file {str(path)!r}: {exc}") from None


def resolve_parameters(config=None, overrides=None) -> STZParameters:
    """Parameters from an optional config file, then per-parameter overrides.

    Parameters
    ----------
    config : str or Path, optional
        Configuration file; default: the paper's parameters.
    overrides : Mapping[str, float or None], optional
        Values that replace the config's; ``None`` entries are ignored.
    """
    params = load_config(config) if config is not None else STZParameters()
    changes = {k: v for k, v in (overrides or {}).items() if v is not None}
    return params.with_(**changes) if changes else params
