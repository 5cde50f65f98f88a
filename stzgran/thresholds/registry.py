"""The registry of H_stop methods: the only list of them.

Each :class:`Method` entry names a method, says in one line what it does, whether
``stzgran hstop --method`` offers it and whether it gives a flows/jams verdict at one
height, and loads its implementation module on demand. The command line
(``stzgran hstop --method``, ``stzgran bench --methods``), the sweep
(:func:`stzgran.thresholds.sweep.hstop_at` dispatches through :meth:`Method.solver`), the bench
study and the tests read the methods from here.

Importing this module loads nothing heavy (no numpy, no scipy): ``--help`` lists the
methods, and a run loads only the module of the method it uses.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from types import MappingProxyType


@dataclass(frozen=True)
class Method:
    """One H_stop method.

    Attributes
    ----------
    name : str
        The name given to ``method=`` and ``--method``.
    description : str
        One line: what the method computes.
    cli : bool
        ``stzgran hstop --method`` offers it.
    verdict : bool
        It gives a flows/jams verdict at one height (bench's stability map).
    module : str
        The module implementing it, imported by :meth:`load` only.
    solve : str or None
        The function of ``module`` that computes one angle's
        :class:`~stzgran.thresholds.result.HstopResult` for the sweep, called as
        ``solve(theta, params, *, excess, rtol, N, start, root_method, t_end)``; ``None``
        when the sweep does not offer the method (the fixed-point baseline is bench's).
    defaults : mapping
        The method's default settings, their one home (``N``: mesh intervals; ``t_end``:
        the horizon, model time units); the implementation and ``--help`` read them here.
    """

    name: str
    description: str
    cli: bool
    verdict: bool
    module: str
    solve: str | None = None
    defaults: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))

    def load(self):
        """The implementation module (imported now, with whatever it needs)."""
        return importlib.import_module(self.module)

    def solver(self):
        """The sweep's per-angle function of this method (see ``solve``)."""
        if self.solve is None:
            raise LookupError(f"method {self.name!r} is not computed by the H_stop sweep")
        return getattr(self.load(), self.solve)


#: Every method, in the order bench reports them.
METHODS = (
    Method("exact", "closed form H_stop = (2 ell/q) arctan(1/q), rounding-accurate",
           cli=True, verdict=False, module="stzgran.thresholds.exact",
           solve="closed_form_hstop"),
    Method("exact-bisection", "the root finder on the exact predicate A kappa1(H) - 1 "
           "(a check of the root finder)", cli=False, verdict=False,
           module="stzgran.thresholds.exact", solve="bisection_hstop"),
    Method("linear", "principal eigenvalue of the discretised kernel against 1, "
           "Richardson-extrapolated, root-found on H", cli=True, verdict=True,
           module="stzgran.thresholds.linear", solve="linear_hstop",
           # (kh)²/12 ≤ (π/N)²/12 whatever H/ℓ, and after Richardson extrapolation from N
           # and 2N about (2π/N)⁴/1440 ≈ 4e-11 at N = 200 (measured:
           # tests/thresholds/test_linear.py, benchmarks/hstop_speed.py), far below the
           # default rtol of 1e-8.
           defaults=MappingProxyType({"N": 200})),
    Method("nonlinear", "sign of the amplitude b of the steady nonlinear problem, "
           "root-found on H from the linear threshold", cli=True, verdict=True,
           module="stzgran.thresholds.nonlinear", solve="nonlinear_hstop",
           # The coarse mesh (the predicate also solves on 2N): the raw discrete threshold
           # is off by ≈ 2e-6·(1000/N)² (measured at Φ + 0.2°, 24°, 60°); extrapolated
           # from (500, 1000) by ≤ 2e-9.
           defaults=MappingProxyType({"N": 500})),
    Method("fixed-point", "the straightforward baseline: dense kernel, fixed-point "
           "iteration, bisection", cli=False, verdict=True,
           module="stzgran.thresholds.fixed_point",
           defaults=MappingProxyType({"N": 100})),  # the baseline's uniform mesh
    Method("dynamic", "bisection on the flow/jam verdict of the time integration to a "
           "horizon", cli=True, verdict=True, module="stzgran.thresholds.dynamic",
           solve="dynamic_hstop",
           # N = 64: the predicate's discrete threshold is within 1e-4 of hstop_exact
           # (measured), far inside the band a finite horizon leaves open; t_end = 1e4
           # leaves a band about 2.5 % wide (it shrinks like t_end^(-2/3)).
           defaults=MappingProxyType({"N": 64, "t_end": 1e4})),
)

_BY_NAME = {m.name: m for m in METHODS}

#: Every method's name, in the order bench reports them.
METHOD_NAMES = tuple(m.name for m in METHODS)
#: The methods ``stzgran hstop --method`` offers (exact-bisection is the exact predicate
#: under the root finder, a check of the root finder; fixed-point is bench's baseline).
CLI_METHOD_NAMES = tuple(m.name for m in METHODS if m.cli)
#: The methods that give a flows/jams verdict at one height (bench's stability map).
VERDICT_METHOD_NAMES = tuple(m.name for m in METHODS if m.verdict)
#: The methods :func:`stzgran.thresholds.sweep.hstop_at` computes.
SWEEP_METHOD_NAMES = tuple(m.name for m in METHODS if m.solve is not None)
#: The method ``stzgran hstop`` uses by default: the fastest, and it meets any tolerance
#: down to rounding.
DEFAULT_METHOD = "exact"


def method(name: str) -> Method:
    """The entry of method ``name``; ``KeyError`` if there is none."""
    return _BY_NAME[name]
