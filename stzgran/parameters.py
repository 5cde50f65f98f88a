"""What a run is given: the STZ parameters, their TOML file and the one check of each input."""

import math
import numbers
import os
import stat
from dataclasses import asdict, dataclass, fields, replace

from stzgran.status import InputError

#: Parameter names with a one-line meaning each (used in messages and ``--help``).
PARAMETER_DOCS = {
    "gamma": "STZ creation/annihilation coefficient γ (dimensionless)",
    "mu": "stress sensitivity μ of the rearrangement rates (dimensionless)",
    "ell": "STZ size ℓ, range of the nonlocal creation kernel (length unit of H)",
    "E0": "rate prefactor E0 (sets the velocity scale)",
    "alpha": "collisional dissipation coefficient α (sets the temperature scale)",
    "eps0": "fabric time scale ε0 (dynamics only)",
}

#: Usable range of a given parameter: beyond it the model's time scales span 1/ε_machine.
USABLE_RANGE = (1e-8, 1e8)


def check_number(name: str, value) -> float:
    """``value`` as a float, else an InputError naming ``name`` (a bool is not a number)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name} must be a number (a float), got {type(value).__name__} "
                         f"{value!r:.40}")
    try:
        return float(value)
    except OverflowError:  # e.g. a config's integer of 400 digits
        raise InputError(f"{name} = {str(value)[:12]}… is out of range: give a value in "
                         f"{USABLE_RANGE[0]:g} … {USABLE_RANGE[1]:g}") from None


def check_positive(option: str, value: float) -> float:
    """``value`` if finite and positive, else an InputError naming ``option`` as typed."""
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{option} must be finite and positive, got {value:g}")
    return value


@dataclass(frozen=True)
class STZParameters:
    """Parameters of Lemaître's STZ model (:data:`PARAMETER_DOCS`), each in :data:`USABLE_RANGE`;
    the defaults are the paper's fit of Fig. 1(d), E0 = α = ε0 = 1 (scales it does not fit)."""

    gamma: float = 10.23
    mu: float = 0.98
    ell: float = 0.99
    E0: float = 1.0
    alpha: float = 1.0
    eps0: float = 1.0

    def __post_init__(self):
        lo, hi = USABLE_RANGE
        for f in fields(self):
            name = f"parameter {f.name}"
            value = check_positive(name, check_number(name, getattr(self, f.name)))
            if not lo <= value <= hi:
                raise InputError(f"{name} = {value:g} is outside the usable range {lo:g} … "
                                 f"{hi:g} of double precision; give a value in it")
            object.__setattr__(self, f.name, value)

    def with_(self, **changes) -> "STZParameters":
        """A copy with some values changed (validated like the constructor)."""
        unknown = sorted(set(changes) - set(PARAMETER_DOCS))
        if unknown:
            raise InputError(f"unknown parameter {unknown[0]!r}; known: "
                             f"{', '.join(PARAMETER_DOCS)}")
        return replace(self, **changes)

    def to_dict(self) -> dict:
        return asdict(self)


PAPER_PARAMETERS = STZParameters()
#: The largest config file read (bytes): a parameter file is a few lines.
MAX_CONFIG_BYTES = 64 * 1024


def file_kind(path) -> str:
    """What ``path`` names: "a file", "a folder", "a device" or "a pipe or socket" (OSError)."""
    kinds = {"-": "a file", "d": "a folder", "c": "a device", "b": "a device"}
    return kinds.get(stat.filemode(os.stat(path).st_mode)[0], "a pipe or socket")


def read_input_file(path, where: str, max_bytes: int) -> bytes:
    """The bytes of ``path``, a regular file of ≤ ``max_bytes`` (else an InputError, unopened)."""
    try:
        kind = file_kind(path) if str(path).strip() else "an empty path"
        if kind == "a file":
            with open(path, "rb") as handle:
                data = handle.read(max_bytes + 1)
    except FileNotFoundError:
        raise InputError(f"{where} not found") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the path
        raise InputError(f"{where} cannot be read: {getattr(exc, 'strerror', exc)}") from None
    if kind != "a file":
        raise InputError(f"{where} is {kind}, not a regular file; give a file")
    if len(data) > max_bytes:
        raise InputError(f"{where} is larger than {max_bytes // 1024} KiB; give a smaller file")
    return data


def resolve_parameters(config=None, overrides=None) -> STZParameters:
    """A TOML file's ``[parameters]`` (default: the paper's) with non-None ``overrides`` applied."""
    params = STZParameters()
    if config is not None:
        try:
            import tomllib
        except ModuleNotFoundError:  # pragma: no cover - Python 3.10
            import tomli as tomllib

        where = f"config file {str(config)!r}"
        raw = read_input_file(config, where, MAX_CONFIG_BYTES)
        try:
            data = tomllib.loads(raw.decode("utf-8-sig"))  # a BOM is no TOML
        except UnicodeDecodeError as exc:
            raise InputError(f"{where} is not UTF-8 text: {exc}") from None
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{where} is not valid TOML: {exc}") from None
        unknown = sorted(set(data) - {"parameters"})
        if unknown:
            raise InputError(f"{where}: unknown key {unknown[0]!r}; use a [parameters] table")
        table = data.get("parameters", {})
        if not isinstance(table, dict):
            raise InputError(f"{where}: 'parameters' must be a table")
        try:
            params = STZParameters().with_(**table)
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None
    return params.with_(**{k: v for k, v in (overrides or {}).items() if v is not None})


def check_rtol(rtol, name: str = "rtol", minimum: float = 1e-12, maximum: float = 0.1) -> float:
    """``rtol`` (:func:`check_number`) in [minimum, maximum], else an InputError naming it
    ``name`` (below 1e-12 rounding decides the error, above 0.1 it locates nothing)."""
    value = check_number(name, rtol)
    if not (math.isfinite(value) and minimum <= value <= maximum):
        raise InputError(f"{name} {rtol!r} is outside [{minimum:g}, {maximum:g}]; give e.g. 1e-8")
    return value
