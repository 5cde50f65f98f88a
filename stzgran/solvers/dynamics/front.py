"""The jamming front: when, at each height, the layer reaches its yield condition."""

from __future__ import annotations

import math

import numpy as np

from stzgran.solvers.dynamics.integration import EvolveResult

#: Level of χ / tanh μζ that marks a depth as arrested for :func:`jamming_front`.
FRONT_LEVEL = 1e-2


def jamming_front(result: EvolveResult, level=FRONT_LEVEL, heights=(0.0, 0.25, 0.5, 0.75)):
    """When the distance to yield χ/tanh μζ first falls below ``level`` at given heights.

    Jamming is Δ reaching the yield value Λ tanh μζ (χ → 0). The paper's picture is that
    it happens first at the base, where Δ is largest, and propagates upwards.

    Parameters
    ----------
    result : EvolveResult
    level : float
        Threshold on χ / tanh μζ (0 < level < 1).
    heights : sequence of float
        Relative heights y/H (nodes nearest to them are used).

    Returns
    -------
    dict
        ``level``, ``y_over_H`` (the nodes used), ``t`` (crossing times, inf if not
        reached by t_end), ``base_first`` (crossing times non-decreasing upwards and the
        base reached), ``base_is_closest_to_yield`` (χ smallest at the base at every
        sample).
    """
    dyn = result.dyn
    rel = result.chi_samples[:, :-1] / dyn.tanh
    x = dyn.y[:-1] / dyn.H
    nodes = sorted({int(np.argmin(np.abs(x - h))) for h in heights})
    below = rel < level
    t_cross = np.array([result.t_samples[np.argmax(below[:, i])] if below[:, i].any()
                        else math.inf for i in range(rel.shape[1])])
    reached = np.isfinite(t_cross)
    # Base first: the crossing times never decrease upwards; nodes not yet reached (inf)
    # may only lie above the reached ones (compared, not subtracted: inf − inf is NaN).
    ordered = np.where(reached, t_cross, math.inf)
    monotone = bool(reached[0] and np.all(ordered[1:] >= ordered[:-1]))
    return dict(level=level, y_over_H=x[nodes].tolist(), t=t_cross[nodes].tolist(),
                base_first=monotone,
                base_is_closest_to_yield=bool(np.all(np.argmin(rel, axis=1) == 0)))
