"""stzgran: H_stop(θ) of dense granular flow from STZ theory (Lemaître, PRL 89, 064303, 2002).
The API (``docs/api.md``) loads on first use of :data:`API_NAMES`: ``import stzgran`` is light."""

__version__ = "0.1.0"

#: The names ``stzgran.api`` exports at the top level.
API_NAMES = ("Parameters", "coulomb_angle", "hstop", "profile", "evolve", "fit")

__all__ = ["__version__", *API_NAMES]


def __getattr__(name):
    if name in API_NAMES:
        from stzgran import api

        return getattr(api, name)
    raise AttributeError(f"module 'stzgran' has no attribute {name!r}")
