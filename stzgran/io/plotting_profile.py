"""The figure of ``stzgran profile``: Δ, T and u against y/H, as the paper's Fig. 1(a–c)."""

from __future__ import annotations

import numpy as np

from stzgran.io.figures import agg_pyplot

#: Line styles in the paper's order (H = 5 solid, 10 dashed, 20 dot-dashed, 40 dotted),
#: reused cyclically beyond four heights.
LINE_STYLES = ("-", "--", "-.", ":")
#: Panels: (field of SteadyProfile, axis label, panel tag).
PANELS = (("Delta", "Δ", "(a)"), ("T", "T", "(b)"), ("u", "u", "(c)"))


def profile_figure(profiles, *, title):
    """Three panels Δ, T and u against y/H, one curve per layer height.

    Parameters
    ----------
    profiles : list of SteadyProfile
        One per height; jammed layers are drawn at T = u = 0 (Δ is undefined there and
        is left out) with "jammed" in the legend.
    title : str
        Figure title (angle, parameters).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = agg_pyplot()

    fig, axes = plt.subplots(1, 3, figsize=(13.0, 4.2), constrained_layout=True)
    for k, prof in enumerate(profiles):
        style = LINE_STYLES[k % len(LINE_STYLES)]
        eta = prof.y / prof.H
        note = {"local": ", local", "nonlocal": ""}.get(prof.method, f", {prof.method}")
        label = f"H = {prof.H:g}{note}" + (" (jammed)" if prof.status == "jammed" else "")
        for ax, (field, _, _) in zip(axes, PANELS):
            values = getattr(prof, field)
            if field == "Delta" and not np.any(np.isfinite(values)):
                continue
            ax.plot(eta, values, ls=style, color="k" if k < len(LINE_STYLES) else f"C{k}",
                    lw=1.4, label=label)
    for ax, (_, name, tag) in zip(axes, PANELS):
        ax.set_xlabel("y/H")
        ax.set_ylabel(name)
        ax.set_xlim(0.0, 1.0)
        ax.set_ylim(bottom=0.0)
        ax.set_title(tag, loc="left")
        ax.grid(alpha=0.3)
    # The u panel holds every curve (jammed layers have no Δ curve).
    axes[2].legend(fontsize=8, loc="upper left")
    fig.suptitle(title)
    return fig
