"""The figure of ``stzgran fit``: H_stop(θ) data with the fitted and comparison curves."""

from __future__ import annotations

import numpy as np

from stzgran.io.figures import agg_pyplot

#: Points per fitted curve (smooth at the figure's resolution).
CURVE_POINTS = 400
#: Degrees shown beyond the data on each side (room for the curves' divergence).
THETA_MARGIN_DEG = 1.5


def fit_figure(theta, hstop, curves, *, title, caption, ylabel):
    """Data points and model curves on a log H_stop axis, like the paper's Fig. 1(d).

    Parameters
    ----------
    theta, hstop : array_like, shape (n,)
        The table (degrees; H_stop in its unit).
    curves : list of (label, callable, dict)
        Each model's legend label, a function θ (degrees, shape (m,)) → H_stop (``inf``
        where the model jams at every height; not drawn) and matplotlib line options.
    title, caption, ylabel : str
        Caption goes under the axes (e.g. that bundled data are sampled from a fit law).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = agg_pyplot()

    theta = np.asarray(theta, dtype=float)
    hstop = np.asarray(hstop, dtype=float)
    lo = max(theta.min() - THETA_MARGIN_DEG, 0.1)
    hi = min(theta.max() + THETA_MARGIN_DEG, 89.9)
    grid = np.linspace(lo, hi, CURVE_POINTS)
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    ax.plot(theta, hstop, "o", color="black", mfc="none", label="data", zorder=5)
    for label, func, style in curves:
        h = np.asarray(func(grid), dtype=float)
        h = np.where(np.isfinite(h) & (h > 0), h, np.nan)
        ax.plot(grid, h, label=label, **style)
    ax.set_yscale("log")
    ax.set_ylim(0.5 * hstop.min(), 2.0 * hstop.max())
    ax.set_xlim(lo, hi)
    ax.set_xlabel("θ (degrees)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(True, which="both", alpha=0.25)
    fig.text(0.5, -0.02, caption, ha="center", va="top", fontsize=8, wrap=True)
    fig.tight_layout()
    return fig
