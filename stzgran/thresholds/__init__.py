"""H_stop(θ) methods: the exact closed form, linear stability, the nonlinear steady
threshold, the dynamic verdict and the fixed-point baseline, behind one sweep.

One module per job: :mod:`~stzgran.thresholds.registry` (the list of methods and their
defaults; it loads no numpy), :mod:`~stzgran.thresholds.sweep` (checks, angle grid,
dispatch), :mod:`~stzgran.thresholds.result` (:class:`HstopResult`),
:mod:`~stzgran.thresholds.limits`, :mod:`~stzgran.thresholds.settings` (the sidecar's
description of a method), and the methods: :mod:`~stzgran.thresholds.exact`,
:mod:`~stzgran.thresholds.linear`, :mod:`~stzgran.thresholds.nonlinear`,
:mod:`~stzgran.thresholds.dynamic` and :mod:`~stzgran.thresholds.fixed_point`.

This ``__init__`` imports nothing, so that reading the registry stays light; import the
names from their modules.
"""
