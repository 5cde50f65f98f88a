"""The H_stop methods and their defaults, numpy-free for ``--help`` (computed in ``thresholds``)."""

from __future__ import annotations

from collections import namedtuple
from types import MappingProxyType

DEFAULT_RTOL = 1e-8     #: far above rounding, below any measurement's error
MAX_ANGLES = 100_000    #: largest sweep accepted (its results are kept in memory)
DEFAULT_T_END = 1e6     #: the dynamic method's horizon (model time)

#: One H_stop method (docs/hstop.md): ``name``, if ``--method`` offers it (``cli``), its
#: ``defaults`` (``N`` intervals, ``t_end`` model time, ``rtol`` where not DEFAULT_RTOL).
Method = namedtuple("Method", ["name", "cli", "defaults"], defaults=[True, MappingProxyType({})])

#: Every method, in the order bench reports them.
METHODS = (
    Method("exact"),
    Method("exact-bisection", cli=False),   # the root finder on the exact predicate: its check
    Method("linear", defaults=MappingProxyType({"N": 200})),
    Method("nonlinear", defaults=MappingProxyType({"N": 500})),
    # Its own rtol: 1e-8 is beyond any horizon (docs/hstop.md).
    Method("dynamic", defaults=MappingProxyType({"N": 64, "t_end": DEFAULT_T_END, "rtol": 1e-2})),
)

METHOD_NAMES = tuple(m.name for m in METHODS)
CLI_METHOD_NAMES = tuple(m.name for m in METHODS if m.cli)
MESHED_METHOD_NAMES = tuple(m.name for m in METHODS if "N" in m.defaults)
VERDICT_METHOD_NAMES = MESHED_METHOD_NAMES     # a meshed method gives a one-height verdict
DEFAULT_METHOD = "exact"    #: the fastest, and exact to rounding


def method(name: str) -> Method:
    """The entry of method ``name``; ``KeyError`` if there is none."""
    return {m.name: m for m in METHODS}[name]


def default_rtol(name: str) -> float:
    """The rtol method ``name`` is held to when none is given (DEFAULT_RTOL, or its own)."""
    return method(name).defaults.get("rtol", DEFAULT_RTOL)
