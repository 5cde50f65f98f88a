"""The figure of ``stzgran profile``: Δ, T and u against y/H, as the paper's Fig. 1(a–c)."""

from __future__ import annotations

import numpy as np

from stzgran.plotting.figures import (LEGEND_SIZE, MAX_LEGEND_ENTRIES, FigureText, agg_pyplot,
                                draw_text)

#: Line styles in the paper's order (H = 5 solid, 10 dashed, 20 dot-dashed, 40 dotted),
#: cycled together with the colours so that no two curves share both.
LINE_STYLES = ("-", "--", "-.", ":")
#: Panels: (field of SteadyProfile, axis label, panel tag).
PANELS = (("Delta", "Δ", "(a)"), ("T", "T", "(b)"), ("u", "u", "(c)"))
#: Figure size (inches): fixed, whatever the number of heights.
FIGSIZE = (13.0, 4.4)


def profile_figure_text(profiles, theta_deg, hstop, params,
                        file="profile.png") -> FigureText:
    """Title and caption of ``profile.png``, from the profiles that were computed.

    Parameters
    ----------
    profiles : list of SteadyProfile
    theta_deg, hstop : float
        The angle (degrees) and H_stop there (inf at or below Φ).
    params : STZParameters
    """
    flowing = [p for p in profiles if p.status != "jammed"]
    jammed = [p.H for p in profiles if p.status == "jammed"]
    hs = ", ".join(f"{p.H:g}" for p in profiles) if len(profiles) <= 12 else \
        f"{min(p.H for p in profiles):g}–{max(p.H for p in profiles):g} " \
        f"({len(profiles)} heights)"
    title = (f"Steady profiles at θ = {theta_deg:g}°, H = {hs} (γ = {params.gamma:g}, "
             f"μ = {params.mu:g}, ℓ = {params.ell:g}, E0 = {params.E0:g}, "
             f"α = {params.alpha:g})")
    stop = f"{hstop:.4g}" if np.isfinite(hstop) else "∞ (θ ≤ Φ)"
    parts = [f"(a) Δ, (b) T, (c) u against y/H; H_stop = {stop}"]
    if flowing:
        models = sorted({p.method for p in flowing})
        meshes = sorted({f"{p.mesh_kind} mesh, N = {p.N}" for p in flowing
                         if p.method != "local"})
        parts.append(f"{len(flowing)} flowing layer(s), {' and '.join(models)} solution"
                     + (f" ({'; '.join(meshes)})" if meshes else ""))
    if jammed:
        parts.append("jammed (H ≤ H_stop, no flowing steady state; T = u = 0, Δ "
                     f"undefined): H = {', '.join(f'{h:g}' for h in jammed)}")
    if len(profiles) > MAX_LEGEND_ENTRIES:
        parts.append("colour: H (colour bar)")
    caption = "; ".join(parts) + ". Units: ρg = 1, lengths in ℓ's unit."
    return FigureText(file, title, caption)


def profile_figure(profiles, *, text: FigureText):
    """Three panels Δ, T and u against y/H, one curve per layer height.

    Up to :data:`~stzgran.plotting.figures.MAX_LEGEND_ENTRIES` heights get a colour and a line
    style each and a legend; more get a colour from a colour bar of H. Jammed layers
    have no curve (Δ is undefined and T = u = 0): each panel says which they are.

    Parameters
    ----------
    profiles : list of SteadyProfile
    text : FigureText
        Title and caption (:func:`profile_figure_text`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib as mpl

    plt = agg_pyplot()

    fig, axes = plt.subplots(1, 3, figsize=FIGSIZE)
    flowing = [p for p in profiles if p.status != "jammed"]
    jammed = [p.H for p in profiles if p.status == "jammed"]
    many = len(profiles) > MAX_LEGEND_ENTRIES
    heights = [p.H for p in flowing]
    norm = cmap = None
    if many and heights:
        lo, hi = min(heights), max(heights)
        norm = (mpl.colors.LogNorm(lo, hi) if hi > lo else mpl.colors.Normalize(lo, hi + 1))
        cmap = mpl.colormaps["viridis"]
    for k, prof in enumerate(flowing):
        eta = prof.y / prof.H
        note = {"local": ", local", "nonlocal": ""}.get(prof.method, f", {prof.method}")
        if many:
            style = {"color": cmap(norm(prof.H)), "ls": "-", "lw": 1.0}
        else:
            style = {"color": f"C{k % 10}", "ls": LINE_STYLES[k % len(LINE_STYLES)],
                     "lw": 1.4}
        for ax, (field, _, _) in zip(axes, PANELS):
            ax.plot(eta, getattr(prof, field), label=f"H = {prof.H:g}{note}", **style)
    units = ("", " (ρg = 1 units)", " (ρg = 1 units)")
    for ax, (_, name, tag), unit in zip(axes, PANELS, units):
        ax.set_xlabel("y/H")
        ax.set_ylabel(name + unit)
        ax.set_xlim(0.0, 1.0)
        ax.set_ylim(bottom=0.0)
        ax.set_title(tag, loc="left")
        ax.grid(alpha=0.3)
        if jammed:
            shown = ", ".join(f"{h:g}" for h in jammed[:6]) + (" …" if len(jammed) > 6 else "")
            ax.text(0.5, 0.5 if not flowing else 0.04, f"jammed, no curve: H = {shown}",
                    transform=ax.transAxes, ha="center", va="center" if not flowing
                    else "bottom", fontsize=9 if not flowing else LEGEND_SIZE, color="C3")
    if flowing and many:
        fig.subplots_adjust(left=0.05, right=0.9, top=0.84, wspace=0.3)
        bar = fig.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap=cmap),
                           cax=fig.add_axes((0.92, 0.15, 0.012, 0.66)))
        bar.set_label("layer height H (unit of ℓ)")
    elif flowing:
        axes[2].legend(fontsize=LEGEND_SIZE, loc="upper left")
    draw_text(fig, text)
    if not (many and flowing):  # the colour bar's own axes rule tight_layout out
        fig.tight_layout()
    return fig
