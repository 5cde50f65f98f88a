"""The figure of ``stzgran fit``: H_stop(θ) data with the fitted curve, its confidence
band, and the comparison curves."""

from __future__ import annotations

import numpy as np

from stzgran.plotting.figures import agg_pyplot

#: Points per curve: the curves are smooth (two derivatives) and 200 points on a 6-inch
#: axis are ~0.03 inch apart, below what the eye resolves at 100 dpi.
CURVE_POINTS = 200
#: Degrees shown beyond the data on each side (room for the curves' divergence).
THETA_MARGIN_DEG = 1.5
#: Fixed margins (figure fractions) instead of tight_layout, which measures every text
#: artist and costs more than drawing: room for the labels and a two-line caption.
MARGINS = {"left": 0.11, "right": 0.97, "top": 0.93, "bottom": 0.24}
#: Caption characters per line (the caller wraps: matplotlib's wrap=True re-measures text).
CAPTION_WIDTH = 120


def fit_figure(theta, hstop, main, band, curves, *, sigma=None, title, caption, ylabel):
    """Data points, the fitted curve with its band and the other curves, log H_stop axis.

    Parameters
    ----------
    theta, hstop : array_like, shape (n,)
        The table (degrees; H_stop in its unit).
    main : (label, callable, dict)
        The fitted model: legend label, θ (degrees, shape (m,)) → H_stop, line options.
    band : callable
        θ (degrees, shape (m,)) → (lo, hi), the pointwise band drawn shaded.
    curves : list of (label, callable, dict)
        Other models, like ``main`` (``inf`` where a model jams at every height: not drawn).
    sigma : array_like, shape (n,), optional
        Error bars of the data.
    title, caption, ylabel : str
        Drawn as given (the study computes them, wraps the caption at
        :data:`CAPTION_WIDTH`, and records them in the sidecar).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullLocator

    plt = agg_pyplot()

    theta = np.asarray(theta, dtype=float)
    hstop = np.asarray(hstop, dtype=float)
    lo = max(theta.min() - THETA_MARGIN_DEG, 0.1)
    hi = min(theta.max() + THETA_MARGIN_DEG, 89.9)
    grid = np.linspace(lo, hi, CURVE_POINTS)
    fig = plt.figure(figsize=(7.0, 5.6))
    ax = fig.add_axes([MARGINS["left"], MARGINS["bottom"],
                       MARGINS["right"] - MARGINS["left"], MARGINS["top"] - MARGINS["bottom"]])
    if sigma is None:
        ax.plot(theta, hstop, "o", color="black", mfc="none", label="data", zorder=5)
    else:
        ax.errorbar(theta, hstop, yerr=sigma, fmt="o", color="black", mfc="none",
                    label="data ± σ", zorder=5)

    def finite(h):
        h = np.asarray(h, dtype=float)
        return np.where(np.isfinite(h) & (h > 0), h, np.nan)

    label, func, style = main
    b_lo, b_hi = band(grid)
    ax.fill_between(grid, finite(b_lo), finite(b_hi), color=style.get("color", "C0"),
                    alpha=0.25, lw=0, label="95 % band of the STZ fit")
    ax.plot(grid, finite(func(grid)), label=label, **style)
    for label, func, style in curves:
        ax.plot(grid, finite(func(grid)), label=label, **style)
    ax.set_yscale("log")
    # Plain "%g" tick labels: the default log formatter writes 10^k through mathtext,
    # whose parser costs more to build than the rest of the figure to draw.
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    # No minor ticks: each is an artist with a label to lay out, for no information the
    # major grid lacks.
    ax.yaxis.set_minor_locator(NullLocator())
    ax.set_ylim(0.5 * hstop.min(), 2.0 * hstop.max())
    ax.set_xlim(lo, hi)
    ax.set_xlabel("θ (degrees)")
    ax.set_ylabel(ylabel)
    # The title as figure text at a fixed place: Axes.set_title measures every tick
    # label to avoid them, which costs as much as drawing the rest.
    fig.text(0.5, 0.965, title, ha="center", va="center", fontsize=10)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(True, which="major", alpha=0.25)
    fig.text(0.02, 0.13, caption, ha="left", va="top", fontsize=7)
    return fig
