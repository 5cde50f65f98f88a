"""The figure of ``stzgran profile``: Δ, T and u against y/H, as the paper's Fig. 1(a–c).

It draws the arrays, labels and words :mod:`stzgran.studies.profile` hands to it.
"""

from __future__ import annotations

from stzgran.plotting.figures import LEGEND_SIZE, FigureText, agg_pyplot, draw_text

#: Line styles in the paper's order (H = 5 solid, 10 dashed, 20 dot-dashed, 40 dotted),
#: cycled together with the colours so that no two curves share both.
LINE_STYLES = ("-", "--", "-.", ":")
#: Panels: (key of the ``fields`` handed in, axis label, panel tag).
PANELS = (("Delta", "Δ", "(a)"), ("T", "T", "(b)"), ("u", "u", "(c)"))
#: Figure size (inches): fixed, whatever the number of heights.
FIGSIZE = (13.0, 4.4)


def profile_figure(heights, y_over_H, fields, labels, *, colour_bar: bool, jammed_note: str,
                   text: FigureText):
    """Three panels Δ, T and u against y/H, one curve per flowing layer.

    With a legend, each curve gets a colour and a line style; with ``colour_bar`` (more
    heights than :data:`~stzgran.plotting.figures.MAX_LEGEND_ENTRIES`), a colour from a
    colour bar of H. Jammed layers have no curve (Δ is undefined and T = u = 0): each
    panel carries ``jammed_note`` instead.

    Parameters
    ----------
    heights : sequence of float, length k
        Heights H of the flowing layers (unit of ℓ).
    y_over_H : sequence of k ndarrays, shape (n_i,)
        Node heights over H of each layer.
    fields : dict
        ``"Delta"``, ``"T"``, ``"u"`` → sequence of k ndarrays, shape (n_i,).
    labels : sequence of k str
        Legend entry of each curve.
    colour_bar : bool
        Tell the curves apart by a colour bar of H instead of a legend.
    jammed_note : str
        Written in each panel ("" when no layer is jammed).
    text : FigureText
        Title and caption.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib as mpl

    plt = agg_pyplot()

    fig, axes = plt.subplots(1, 3, figsize=FIGSIZE)
    norm = cmap = None
    if colour_bar and heights:
        lo, hi = min(heights), max(heights)
        norm = (mpl.colors.LogNorm(lo, hi) if hi > lo else mpl.colors.Normalize(lo, hi + 1))
        cmap = mpl.colormaps["viridis"]
    for k, (H, eta, label) in enumerate(zip(heights, y_over_H, labels)):
        if colour_bar:
            style = {"color": cmap(norm(H)), "ls": "-", "lw": 1.0}
        else:
            style = {"color": f"C{k % 10}", "ls": LINE_STYLES[k % len(LINE_STYLES)],
                     "lw": 1.4}
        for ax, (field, _, _) in zip(axes, PANELS):
            ax.plot(eta, fields[field][k], label=label, **style)
    flowing = len(heights) > 0
    units = ("", " (ρg = 1 units)", " (ρg = 1 units)")
    for ax, (_, name, tag), unit in zip(axes, PANELS, units):
        ax.set_xlabel("y/H")
        ax.set_ylabel(name + unit)
        ax.set_xlim(0.0, 1.0)
        ax.set_ylim(bottom=0.0)
        ax.set_title(tag, loc="left")
        ax.grid(alpha=0.3)
        if jammed_note:
            ax.text(0.5, 0.5 if not flowing else 0.04, jammed_note,
                    transform=ax.transAxes, ha="center", va="center" if not flowing
                    else "bottom", fontsize=9 if not flowing else LEGEND_SIZE, color="C3")
    if flowing and colour_bar:
        fig.subplots_adjust(left=0.05, right=0.9, top=0.84, wspace=0.3)
        bar = fig.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap=cmap),
                           cax=fig.add_axes((0.92, 0.15, 0.012, 0.66)))
        bar.set_label("layer height H (unit of ℓ)")
    elif flowing:
        axes[2].legend(fontsize=LEGEND_SIZE, loc="upper left")
    draw_text(fig, text)
    if not (colour_bar and flowing):  # the colour bar's own axes rule tight_layout out
        fig.tight_layout()
    return fig
