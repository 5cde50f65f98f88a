"""The figures of ``stzgran fit``, each drawing the title and caption the study gives it."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator

from stzgran.plotting.figures import agg_pyplot

#: Caption characters per line (the caller wraps: wrap=True re-measures text).
CAPTION_WIDTH = 120


def _drawable(h):  # H_stop with the points a log axis cannot draw (∞, 0) as NaN
    h = np.asarray(h, dtype=float)
    return np.where(np.isfinite(h) & (h > 0), h, np.nan)


def _grid(theta):  # 200 angles from 1.5° below to 1.5° above the data
    lo = max(float(np.min(theta)) - 1.5, 0.1)
    hi = min(float(np.max(theta)) + 1.5, 89.9)
    return np.linspace(lo, hi, 200)


def _theta_log_axes(ax, grid, heights, ylabel):  # θ on x, heights on a log y axis
    ax.set_yscale("log")
    ax.set_ylim(0.5 * np.min(heights), 2.0 * np.max(heights))
    ax.set_xlim(grid[0], grid[-1])
    ax.set_xlabel("θ (degrees)")
    ax.set_ylabel(ylabel)


def fit_figure(theta, hstop, main, band, curves, *, sigma=None, title, caption, ylabel,
               post_band=None):
    """Data points, the fitted curve with its band and the other curves, log H_stop axis.

    Parameters
    ----------
    theta, hstop, sigma : array_like, shape (n,) — the table (degrees; H_stop, σ in its unit)
    main, curves : (label, θ (degrees) → H_stop, line options) — the fit; a list of others
    band, post_band : callable — θ (degrees, shape (m,)) → (lo, hi), shaded; hatched
    title, caption, ylabel : str — drawn as given (the caption wrapped by the caller)
    """
    theta, hstop = np.asarray(theta, float), np.asarray(hstop, float)
    grid = _grid(theta)
    fig = agg_pyplot().figure(figsize=(7.0, 5.6))
    # Fixed margins: tight_layout measures every text artist and costs more than drawing.
    ax = fig.add_axes([0.11, 0.24, 0.97 - 0.11, 0.93 - 0.24])
    if sigma is None:
        ax.plot(theta, hstop, "o", color="black", mfc="none", label="data", zorder=5)
    else:
        ax.errorbar(theta, hstop, yerr=sigma, fmt="o", color="black", mfc="none",
                    label="data ± σ", zorder=5)

    b_lo, b_hi = band(grid)
    ax.fill_between(grid, _drawable(b_lo), _drawable(b_hi), color=main[2].get("color", "C0"),
                    alpha=0.25, lw=0, label="95 % band of the STZ fit")
    _hatched(ax, grid, post_band, "95 % posterior predictive band")
    for label, func, style in [main, *curves]:
        ax.plot(grid, _drawable(func(grid)), label=label, **style)
    _theta_log_axes(ax, grid, hstop, ylabel)
    _plain_log_ticks(ax.yaxis)
    # Figure text, not Axes.set_title, which measures every tick label.
    fig.text(0.5, 0.965, title, ha="center", va="center", fontsize=10)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(True, which="major", alpha=0.25)
    fig.text(0.02, 0.13, caption, ha="left", va="top", fontsize=7)
    return fig


def _hatched(ax, grid, band, label):  # the band θ → (lo, hi), hatched (nothing for None)
    if band is not None:
        lo, hi = band(grid)
        ax.fill_between(grid, _drawable(lo), _drawable(hi), facecolor="none", edgecolor="C0",
                        hatch="///", lw=0, label=label)


def _plain_log_ticks(axis):  # 1-2-5 log ticks as plain "%g" numbers, no minor ticks
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullLocator

    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FormatStrFormatter("%g"))
    axis.set_minor_locator(NullLocator())
    axis.set_minor_formatter(FormatStrFormatter(""))


def corner_figure(samples, labels, *, title, caption):
    """A corner plot of ``samples`` (n, k), draws of k coordinates named by ``labels``: each
    coordinate's histogram, each pair's 2-d histogram; title and caption drawn as given."""
    k = samples.shape[1]
    # Panels span the central 99.8 %: a few far draws would squash the rest.
    spans = np.quantile(samples, [0.001, 0.999], axis=0).T
    fig, axes = agg_pyplot().subplots(k, k, figsize=(2.2 * k + 0.6, 2.2 * k + 1.4),
                                      squeeze=False, sharex="col")
    for (i, j), ax in np.ndenumerate(axes):
        if j > i:
            ax.set_axis_off()
        elif i == j:
            ax.hist(samples[:, i], bins=40, range=spans[i], color="C0", alpha=0.6)
            ax.set_yticks([])
        else:
            ax.hist2d(samples[:, j], samples[:, i], bins=40, range=[spans[j], spans[i]],
                      cmap="Blues")
            ax.set_ylabel(labels[i] if j == 0 else "", fontsize=8)
            ax.tick_params(labelleft=j == 0)
        ax.set_xlabel(labels[j] if i == k - 1 else "", fontsize=8)
        ax.tick_params(labelsize=7, labelbottom=i == k - 1)
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.12, right=0.97, top=0.93, bottom=0.26, wspace=0.08, hspace=0.08)
    fig.text(0.02, 0.17, caption, ha="left", va="top", fontsize=7)
    return fig


def _finish(fig, ax, title, caption, legend_loc="upper right"):
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=8, loc=legend_loc)
    fig.text(0.5, -0.02, caption, ha="center", va="top", fontsize=8, wrap=True)
    fig.tight_layout()
    return fig


def outcomes_figure(theta, H, flows, correct, curve, band, *, curve_label, title, caption,
                    ylabel, post_band=None):
    """Flows and stops around the fitted H_stop(θ) and its band (misclassified ringed).

    Parameters
    ----------
    theta, H : array_like, shape (n,) — the outcomes (degrees; heights)
    flows, correct : array_like of bool, shape (n,) — which flowed, which are classified right
    curve, band, post_band : callable — θ (degrees, shape (m,)) → H_stop, (lo, hi) 95 %,
        (lo, hi) of the posterior, hatched
    curve_label, title, caption, ylabel : str
    """
    theta, H = np.asarray(theta, float), np.asarray(H, float)
    flows, correct = np.asarray(flows, bool), np.asarray(correct, bool)
    grid = _grid(theta)
    fig, ax = agg_pyplot().subplots(figsize=(6.4, 4.8))
    ax.plot(theta[flows], H[flows], "^", color="C0", mfc="none", label="flows")
    ax.plot(theta[~flows], H[~flows], "s", color="C3", mfc="none", label="stops")
    if not correct.all():
        ax.plot(theta[~correct], H[~correct], "o", color="black", mfc="none", ms=11,
                label=f"misclassified ({int((~correct).sum())})")
    ax.plot(grid, _drawable(curve(grid)), color="black", lw=2, label=curve_label)
    # Over the data's angles only: beyond them the linearised band means little.
    inside = grid[(grid >= theta.min()) & (grid <= theta.max())]
    lo, hi = band(inside)
    ok = np.isfinite(lo) & np.isfinite(hi)
    ax.fill_between(inside[ok], lo[ok], hi[ok], color="0.6", alpha=0.35,
                    label="95 % band (data's angles)")
    _hatched(ax, grid, post_band, "95 % posterior band of H_stop(θ)")
    _theta_log_axes(ax, grid, H, ylabel)
    return _finish(fig, ax, title, caption)


def velocity_figure(theta, H, u, model_u, *, title, caption,
                    ylabel="surface velocity (model units, ρg = 1)"):
    """Velocities ``u`` (n,) against ``H`` (n,), one colour per angle ``theta`` (n,): data
    and ``model_u(θ, H of shape (m,))`` → the fitted model's, shape (m,)."""
    theta, H, u = (np.asarray(a, float) for a in (theta, H, u))
    fig, ax = agg_pyplot().subplots(figsize=(6.4, 4.8))
    for k, th in enumerate(np.unique(theta)):
        sel = theta == th
        color = f"C{k % 10}"
        ax.plot(H[sel], u[sel], "o", color=color, mfc="none", label=f"data θ = {th:g}°")
        hs = np.geomspace(H[sel].min(), H[sel].max(), 25)  # one steady solve each
        # A monotone cubic through ln u(ln H) at the solves: a smooth curve, no overshoot.
        fine = np.geomspace(hs[0], hs[-1], 200)
        if hs[-1] > hs[0] * (1 + 1e-9):
            spline = PchipInterpolator(np.log(hs), np.log(model_u(th, hs)))
            ax.plot(fine, np.exp(spline(np.log(fine))), "-", color=color, lw=1,
                    label=f"model θ = {th:g}°")
        else:
            ax.plot(hs[:1], model_u(th, hs[:1]), "x", color=color, label=f"model θ = {th:g}°")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _plain_log_ticks(ax.xaxis)
    _plain_log_ticks(ax.yaxis)
    ax.set_xlabel("H (unit of ℓ)")
    ax.set_ylabel(ylabel)
    return _finish(fig, ax, title, caption, legend_loc="upper left")


def tables_figure(tables, *, title, caption, ylabel):
    """Several H_stop ``tables`` (label, θ (degrees), H_stop, θ → fit) and their fits."""
    all_h = np.concatenate([t[2] for t in tables])
    grid = _grid(np.concatenate([t[1] for t in tables]))
    fig, ax = agg_pyplot().subplots(figsize=(6.4, 4.8))
    markers = "osD^v<>"
    for k, (label, theta, h, curve) in enumerate(tables):
        color = f"C{k % 10}"
        ax.plot(theta, h, markers[k % len(markers)], color=color, mfc="none",
                label=f"{label}: data")
        ax.plot(grid, _drawable(curve(grid)), "-", color=color, lw=1.5,
                label=f"{label}: STZ fit")
    _theta_log_axes(ax, grid, all_h, ylabel)
    return _finish(fig, ax, title, caption)
