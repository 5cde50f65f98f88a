"""stzgran: the jamming phase diagram H_stop(θ) of dense granular flow from STZ theory.

The model is A. Lemaître, "The origin of a repose angle: kinetics of rearrangement for
granular materials", Phys. Rev. Lett. 89, 064303 (2002).

The Python API (``stzgran.api``) is six names::

    from stzgran import Parameters, coulomb_angle, hstop, profile, evolve, fit

They are resolved on first use (a module ``__getattr__``), so ``import stzgran`` alone
loads neither numpy nor scipy, pandas or matplotlib, and ``stzgran --help`` stays
instant. ``hstop`` is also the name of a room (``stzgran.hstop``, the H_stop methods):
that package is made callable, ``stzgran.hstop(θ, …)`` being ``stzgran.api.hstop``, so
``from stzgran import hstop`` gives the function's behaviour and ``stzgran.hstop.sweep``
still resolves, whichever is imported first. The package's rooms and their import rule:
``docs/architecture.md``; the API walk-through: ``docs/api.md``.
"""

import sys
import types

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


class _CallableRoom(types.ModuleType):
    """The ``stzgran.hstop`` package, callable as :func:`stzgran.api.hstop`."""

    def __call__(self, *args, **kwargs):
        """H_stop(θ): see :func:`stzgran.api.hstop`."""
        from stzgran import api

        return api.hstop(*args, **kwargs)


class _Package(types.ModuleType):
    """``stzgran`` itself: its ``hstop`` attribute is the room, made callable when the
    import system binds it (so neither import order shadows the other)."""

    @property
    def hstop(self):
        room = self.__dict__.get("_hstop_room")
        if room is None:
            import importlib

            importlib.import_module("stzgran.hstop")  # binds it through the setter
            room = self.__dict__["_hstop_room"]
        return room

    @hstop.setter
    def hstop(self, module):
        if isinstance(module, types.ModuleType) and not isinstance(module, _CallableRoom):
            module.__class__ = _CallableRoom
        self.__dict__["_hstop_room"] = module


sys.modules[__name__].__class__ = _Package
