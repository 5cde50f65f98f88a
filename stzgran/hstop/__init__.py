"""H_stop(θ) methods: the exact closed form, linear stability, the nonlinear steady
threshold, the dynamic verdict and the fixed-point baseline, behind one sweep.

One module per job: :mod:`~stzgran.hstop.registry` (the list of methods, light),
:mod:`~stzgran.hstop.sweep` (checks, angle grid, dispatch), :mod:`~stzgran.hstop.result`
(:class:`HstopResult`), :mod:`~stzgran.hstop.settings` (the sidecar's description of a
method), and the methods: :mod:`~stzgran.hstop.exact`, :mod:`~stzgran.hstop.linear`,
:mod:`~stzgran.hstop.nonlinear`, :mod:`~stzgran.hstop.dynamic_method` (over
:mod:`~stzgran.hstop.dynamic`) and :mod:`~stzgran.hstop.fixed_point`.

The names below are re-exported lazily (on first access), so that importing
``stzgran.hstop.registry`` loads no numpy.
"""

_EXPORTS = {
    "HstopResult": "stzgran.hstop.result",
    "hstop_at": "stzgran.hstop.sweep",
    "hstop_sweep": "stzgran.hstop.sweep",
    "theta_grid": "stzgran.hstop.sweep",
    "method_settings": "stzgran.hstop.settings",
    "METHOD_NAMES": "stzgran.hstop.registry",
    "CLI_METHOD_NAMES": "stzgran.hstop.registry",
    "VERDICT_METHOD_NAMES": "stzgran.hstop.registry",
    "DEFAULT_METHOD": "stzgran.hstop.registry",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
