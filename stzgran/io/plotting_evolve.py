"""The figure of ``stzgran evolve``: how a layer flows on or stops, in space and time."""

from __future__ import annotations

import numpy as np

from stzgran.io.figures import agg_pyplot

#: Strain rates below this fraction of the initial maximum share the darkest colour.
MAP_DYNAMIC_RANGE = 1e-8
#: Levels of χ / tanh(μζ) (distance to the yield condition) drawn as the jamming front.
FRONT_LEVELS = (1e-3, 1e-2, 1e-1)


def evolve_figure(t, y_over_H, strain_rate, chi_rel, surface_velocity, log_slope, *,
                  window, thresholds, title, caption):
    """Space-time map of ε̇, the surface velocity and its log-slope, with the verdict.

    Parameters
    ----------
    t : ndarray, shape (m,)
        Sample times (> 0, log-spaced).
    y_over_H : ndarray, shape (n,)
        Node heights over H.
    strain_rate : ndarray, shape (m, n)
        ε̇(y, t).
    chi_rel : ndarray, shape (m, n)
        χ / tanh(μζ): 1 far from yield, → 0 where the layer jams.
    surface_velocity, log_slope : ndarray, shape (m,)
        u(H, t) and q = d ln u(H)/d ln t.
    window : (float, float) or None
        The verdict's time window, shaded.
    thresholds : dict
        With keys Q_JAM and Q_LEVEL (drawn on the log-slope panel).
    title, caption : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.colors import LogNorm

    plt = agg_pyplot()

    fig, axes = plt.subplots(3, 1, figsize=(7.0, 9.0), sharex=True,
                             gridspec_kw={"height_ratios": [2.2, 1.3, 1.0]})
    ax_map, ax_u, ax_q = axes
    ref = np.max(np.abs(strain_rate[0])) or 1.0
    shown = np.clip(np.abs(strain_rate) / ref, MAP_DYNAMIC_RANGE, None)
    mesh = ax_map.pcolormesh(t, y_over_H, shown.T, shading="nearest",
                             norm=LogNorm(vmin=MAP_DYNAMIC_RANGE, vmax=max(shown.max(), 1.0)),
                             cmap="magma")
    cbar = fig.colorbar(mesh, ax=ax_map, pad=0.01)
    cbar.set_label("ε̇(y, t) / max ε̇(y, 0)")
    finite = np.isfinite(chi_rel)
    if finite.any() and np.nanmin(chi_rel) < max(FRONT_LEVELS):
        cs = ax_map.contour(t, y_over_H, np.where(finite, chi_rel, np.nan).T,
                            levels=list(FRONT_LEVELS), colors="cyan", linewidths=0.9)
        ax_map.clabel(cs, fmt=lambda v: f"{v:g}", fontsize=7)
    ax_map.set_xscale("log")
    ax_map.set_ylabel("y / H")
    ax_map.set_ylim(0.0, 1.0)
    ax_map.set_title(title, fontsize=10)

    u = np.abs(surface_velocity)
    ax_u.loglog(t, np.where(u > 0, u, np.nan), color="C0", lw=2, label="u(H, t)")
    tail = t >= t[-1] / 10.0
    if u[-1] > 0:
        for power, style in ((-1.0, ":"), (-3.0, "--")):
            guide = u[-1] * (t[tail] / t[-1]) ** power
            ax_u.loglog(t[tail], guide, color="gray", ls=style, lw=1,
                        label=f"∝ t^{power:g}")
    ax_u.set_ylabel("surface velocity u(H)")
    ax_u.legend(fontsize=8, loc="lower left")
    ax_u.grid(True, which="both", alpha=0.25)

    ax_q.semilogx(t, log_slope, color="C0", lw=1.5)
    ax_q.axhline(-1.0, color="gray", ls=":", lw=1)
    ax_q.axhline(thresholds["Q_JAM"], color="C3", ls="--", lw=1)
    ax_q.axhline(thresholds["Q_LEVEL"], color="C2", ls="--", lw=1)
    ax_q.text(t[0], -1.0, " marginal law u ∝ 1/t", fontsize=7, va="bottom", color="gray")
    ax_q.text(t[0], thresholds["Q_JAM"], " jammed below (falling)", fontsize=7,
              va="top", color="C3")
    ax_q.text(t[0], thresholds["Q_LEVEL"], " flowing above (rising) or |q| ≤ 1e-3",
              fontsize=7, va="bottom", color="C2")
    lo = min(-3.5, np.nanmin(log_slope[t >= t[-1] * 1e-3]) - 0.2)
    hi = max(0.5, np.nanmax(log_slope[t >= t[-1] * 1e-3]) + 0.2)
    ax_q.set_ylim(max(lo, -10.0), min(hi, 5.0))
    ax_q.set_ylabel("q = d ln u(H) / d ln t")
    ax_q.set_xlabel("time t")
    ax_q.grid(True, which="both", alpha=0.25)
    if window is not None:
        for ax in (ax_u, ax_q):
            ax.axvspan(window[0], window[1], color="gold", alpha=0.2, lw=0)
        for edge in window:
            ax_map.axvline(edge, color="gold", ls="--", lw=1)
    fig.text(0.5, 0.0, caption, ha="center", va="top", fontsize=8, wrap=True)
    fig.tight_layout()
    return fig
