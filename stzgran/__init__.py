"""stzgran: the jamming phase diagram H_stop(θ) of dense granular flow from STZ theory.

The model is A. Lemaître, "The origin of a repose angle: kinetics of rearrangement for
granular materials", Phys. Rev. Lett. 89, 064303 (2002).

The Python API (``stzgran.api``) is six names::

    from stzgran import Parameters, coulomb_angle, hstop, profile, evolve, fit

They are resolved on first use (a module ``__getattr__``), so ``import stzgran`` alone
loads neither numpy nor scipy, pandas or matplotlib, and ``stzgran --help`` stays
instant. The package's rooms and their import rule: ``docs/architecture.md``; the API
walk-through: ``docs/api.md``.
"""

__version__ = "0.1.0"

#: The names ``stzgran.api`` exports at the top level.
API_NAMES = ("Parameters", "coulomb_angle", "hstop", "profile", "evolve", "fit")

__all__ = ["__version__", *API_NAMES]


def __getattr__(name):
    """Load ``stzgran.api`` on first use of one of its names."""
    if name in API_NAMES:
        from stzgran import api

        return getattr(api, name)
    raise AttributeError(f"module 'stzgran' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(API_NAMES))
