"""The figure of ``stzgran evolve``: how a layer flows on or stops, in space and time."""

import numpy as np

from stzgran.plotting.figures import LEGEND_SIZE, FigureText, agg_pyplot, draw_text
from stzgran.solvers.dynamics import Q_JAM, Q_LEVEL
from stzgran.status import Status, Verdict

#: Strain rates below this fraction of the initial maximum share the central colour.
MAP_DYNAMIC_RANGE = 1e-8
#: Levels of χ / tanh(μζ) drawn as the jamming front, and their line styles.
FRONT_LEVELS = (1e-3, 1e-2, 1e-1)
FRONT_STYLES = (":", "--", "-")
#: Guide law (power of t, name) of u(H, t) drawn for each verdict.
GUIDES = {Verdict.JAMMED.value: (-3.0, "jamming branch"),
          Verdict.UNDECIDED.value: (-1.0, "marginal law")}


def has_backward_shear(strain_rate) -> bool:
    """Whether ε̇ < 0 anywhere beyond the map's dynamic range (a diverging colour scale)."""
    ref = np.max(np.abs(strain_rate[0])) or 1.0
    return bool(np.nanmin(np.asarray(strain_rate) / ref) < -MAP_DYNAMIC_RANGE)


def evolve_figure_text(setting, verdict, reason, backward: bool, space=None) -> FigureText:
    """Title and caption of ``evolve.png``; ``space`` is named when it missed its tolerance."""
    levels = ", ".join(f"{v:g}" for v in FRONT_LEVELS)
    guide = GUIDES.get(str(verdict))
    scale = ("symmetric log scale: red forward, blue backward shear, which this run has"
             if backward else "log scale; ε̇ ≥ 0 throughout")
    missed = space is not None and space.status == Status.TOLERANCE_NOT_MET
    caption = (f"Top: strain rate ε̇(y, t) over its initial maximum ({scale}); jamming front: "
               f"contours of the distance to yield χ/tanh μζ = (Λ tanh μζ − Δ)/tanh μζ at "
               f"{levels}. Middle: surface velocity"
               + (f", with the {guide[1]} u ∝ t^{guide[0]:g} through its end" if guide else "")
               + ". Bottom: its log-slope q and the verdict's thresholds; gold: the verdict's "
               f"window. Verdict: {reason}." + (f" {space.message}." if missed else "")
               + " Time in the model's units (ρg = 1).")
    return FigureText("evolve.png", f"{setting}: {verdict.upper()}" + (
        " (spatial error above tolerance)" if missed else ""), caption)


def evolve_figure(t, y_over_H, strain_rate, chi_rel, surface_velocity, log_slope, *,
                  window, verdict, text: FigureText):
    """Map of ε̇ and χ/tanh μζ (shape (m, n) over ``t`` (m,), ``y_over_H`` (n,)), u(H) and
    its log-slope q (m,) against the verdict's thresholds, with its ``window`` (or None)."""
    from matplotlib.colors import LogNorm, SymLogNorm
    from matplotlib.lines import Line2D

    plt = agg_pyplot()
    fig, (ax_map, ax_u, ax_q) = plt.subplots(3, 1, figsize=(7.4, 9.6), sharex=True,
                                             gridspec_kw={"height_ratios": [2.2, 1.3, 1.1]})
    rel = strain_rate / (np.max(np.abs(strain_rate[0])) or 1.0)
    top = max(float(np.nanmax(np.abs(rel))), 1.0)
    backward = has_backward_shear(strain_rate)
    norm = (SymLogNorm(linthresh=MAP_DYNAMIC_RANGE, vmin=-top, vmax=top, base=10) if backward
            else LogNorm(vmin=MAP_DYNAMIC_RANGE, vmax=top))
    shown = rel if backward else np.clip(np.abs(rel), MAP_DYNAMIC_RANGE, None)
    mesh = ax_map.pcolormesh(t, y_over_H, shown.T, shading="nearest", norm=norm,
                             cmap="RdBu_r" if backward else "magma")
    cbar = fig.colorbar(mesh, ax=ax_map, pad=0.01)
    cbar.set_label("ε̇(y, t) / max ε̇(y, 0)  " + ("(red: forward, blue: backward shear)"
                                                 if backward else "(no backward shear)"),
                   fontsize=8)
    if backward:  # a tick every four decades each side
        ticks = [10.0 ** k for k in range(int(np.ceil(np.log10(top))),
                                          int(np.log10(MAP_DYNAMIC_RANGE)) - 1, -4)]
        cbar.set_ticks([-v for v in ticks] + [0.0] + ticks[::-1])
    finite = np.isfinite(chi_rel)
    if finite.any() and np.nanmin(chi_rel) < max(FRONT_LEVELS):
        colour = "k" if backward else "cyan"
        ax_map.contour(t, y_over_H, np.where(finite, chi_rel, np.nan).T,
                       levels=list(FRONT_LEVELS), colors=colour,
                       linewidths=1.0, linestyles=list(FRONT_STYLES))
        handles = [Line2D([], [], color=colour, ls=s, lw=1.0, label=f"χ/tanh μζ = {v:g}")
                   for v, s in zip(FRONT_LEVELS, FRONT_STYLES)]
        ax_map.legend(handles=handles, fontsize=LEGEND_SIZE, loc="upper left",
                      framealpha=0.85, title="jamming front", title_fontsize=LEGEND_SIZE)
    ax_map.set(xscale="log", ylabel="y / H", ylim=(0.0, 1.0))

    u = np.abs(surface_velocity)
    positive = u > 0
    ax_u.loglog(t, np.where(positive, u, np.nan), color="C0", lw=2, label="|u(H, t)|")
    neg = surface_velocity < 0
    if neg.any():
        ax_u.loglog(t[neg], u[neg], "v", color="C3", ms=4, ls="none",
                    label="u(H) < 0 (backward)")
    guide = GUIDES.get(str(verdict))
    if guide is not None and u[-1] > 0:
        tail = t >= (window[0] if window is not None else t[-1] / 10.0)
        ax_u.loglog(t[tail], u[-1] * (t[tail] / t[-1]) ** guide[0], color="0.35", ls="--",
                    lw=1.2, label=f"{guide[1]}: ∝ t^{guide[0]:g}")
    if positive.any():  # so a guide cannot squash the curve
        ax_u.set_ylim(u[positive].min() / 2.0, u[positive].max() * 2.0)
    ax_u.set_ylabel("surface velocity |u(H)|")
    ax_u.legend(fontsize=LEGEND_SIZE, loc="lower left")

    ax_q.semilogx(t, log_slope, color="C0", lw=1.5, label="q(t)")
    for q, colour, ls, words in ((-1.0, "0.4", ":", "marginal law u ∝ 1/t"),
                                 (Q_JAM, "C3", "--", "jammed below (falling)"),
                                 (Q_LEVEL, "C2", "-.", "flowing above (rising)")):
        ax_q.axhline(q, color=colour, ls=ls, lw=1.2, label=f"q = {q:g}: {words}")
    late = t >= t[-1] * 1e-3
    lo = min(-3.5, np.nanmin(log_slope[late]) - 0.2)
    hi = max(0.5, np.nanmax(log_slope[late]) + 0.2)
    ax_q.set(ylim=(max(lo, -10.0), min(hi, 5.0)), ylabel="q = d ln u(H) / d ln t",
             xlabel="time t (model units, ρg = 1)")
    ax_q.legend(fontsize=LEGEND_SIZE, loc="lower left", ncol=2)
    for ax in (ax_u, ax_q):
        ax.grid(True, which="major", alpha=0.25)
        if window is not None:
            ax.axvspan(window[0], window[1], color="gold", alpha=0.2, lw=0)
    for edge in window or ():
        ax_map.axvline(edge, color="gold", ls="--", lw=1)
    draw_text(fig, text)
    fig.tight_layout()
    return fig
