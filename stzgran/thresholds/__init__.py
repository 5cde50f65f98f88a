"""H_stop(θ) methods: the exact closed form, linear stability, the nonlinear steady
threshold, the dynamic verdict and the fixed-point baseline, behind one sweep.

One module per job: :mod:`~stzgran.thresholds.registry` (the list of methods, light),
:mod:`~stzgran.thresholds.sweep` (checks, angle grid, dispatch), :mod:`~stzgran.thresholds.result`
(:class:`HstopResult`), :mod:`~stzgran.thresholds.settings` (the sidecar's description of a
method), and the methods: :mod:`~stzgran.thresholds.exact`, :mod:`~stzgran.thresholds.linear`,
:mod:`~stzgran.thresholds.nonlinear`, :mod:`~stzgran.thresholds.dynamic` (over
:mod:`~stzgran.thresholds.dynamic`) and :mod:`~stzgran.thresholds.fixed_point`.

The names below are re-exported lazily (on first access), so that importing
``stzgran.thresholds.registry`` loads no numpy.
"""

_EXPORTS = {
    "HstopResult": "stzgran.thresholds.result",
    "hstop_at": "stzgran.thresholds.sweep",
    "hstop_sweep": "stzgran.thresholds.sweep",
    "theta_grid": "stzgran.thresholds.sweep",
    "method_settings": "stzgran.thresholds.settings",
    "METHOD_NAMES": "stzgran.thresholds.registry",
    "CLI_METHOD_NAMES": "stzgran.thresholds.registry",
    "VERDICT_METHOD_NAMES": "stzgran.thresholds.registry",
    "DEFAULT_METHOD": "stzgran.thresholds.registry",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
