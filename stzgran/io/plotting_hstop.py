"""The H_stop(θ) phase-diagram figure (``hstop.png``)."""

from __future__ import annotations

from stzgran.io.figures import agg_pyplot

#: Figure size in inches (a single-column figure, readable at 120 dpi).
FIGSIZE = (6.4, 4.6)
#: How far (degrees) the θ axis extends beyond the plotted points and Φ.
THETA_MARGIN = 0.5


def plot_hstop(thetas, hstops, coulomb_angle_deg: float, params, method: str,
               table=None):
    """H_stop against θ on a log scale in H, with Φ and an optional reference table.

    Parameters
    ----------
    thetas, hstops : array_like, shape (n,)
        Angles (degrees) and H_stop (unit of ℓ); infinite values (θ ≤ Φ) are not drawn.
    coulomb_angle_deg : float
        Φ, drawn as the vertical asymptote H_stop → ∞.
    params : STZParameters
        For the legend (γ, μ, ℓ).
    method : str
        Method name, for the legend.
    table : HstopTable, optional
        Reference data to overlay (its label says when it is sampled from a fit law).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import numpy as np

    plt = agg_pyplot()

    thetas = np.asarray(thetas, dtype=float)
    hstops = np.asarray(hstops, dtype=float)
    finite = np.isfinite(hstops)
    fig, ax = plt.subplots(figsize=FIGSIZE)
    label = (f"STZ theory ({method}): γ = {params.gamma:g}, μ = {params.mu:g}, "
             f"ℓ = {params.ell:g}")
    if finite.any():
        ax.plot(thetas[finite], hstops[finite], "-o", color="C0", ms=3, lw=1.5, label=label)
    if table is not None:
        ax.plot(table.theta_deg, table.hstop, "s", mfc="none", color="C3", ms=5,
                label=_wrap(table.label))
    ax.axvline(coulomb_angle_deg, color="0.3", ls="--", lw=1,
               label=f"Φ = {coulomb_angle_deg:.3f}° (asymptote: H_stop → ∞; no layer "
                     "flows at θ ≤ Φ)")
    n_jammed = int(np.sum(~finite & np.isinf(hstops)))
    if n_jammed:
        ax.text(0.02, 0.03, f"{n_jammed} angle(s) ≤ Φ: no layer flows (H_stop = ∞)",
                transform=ax.transAxes, fontsize=8, color="0.3")
    ax.set_yscale("log")
    ax.set_xlabel("inclination θ (degrees)")
    ax.set_ylabel("H_stop (length unit of ℓ; bead diameters by default)")
    lo = min([coulomb_angle_deg] + list(thetas)
             + (list(table.theta_deg) if table is not None else []))
    hi = max([coulomb_angle_deg] + list(thetas)
             + (list(table.theta_deg) if table is not None else []))
    ax.set_xlim(lo - THETA_MARGIN, hi + THETA_MARGIN)
    # Shade θ ≤ Φ, where every layer jams.
    ax.axvspan(lo - THETA_MARGIN, coulomb_angle_deg, color="0.85", alpha=0.5, lw=0)
    ax.grid(True, which="both", alpha=0.25)
    # Below the axes: inside, the legend would hide the steep part of the curves.
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.13), frameon=False)
    ax.set_title("Jamming phase diagram: flow above H_stop(θ), jammed below", fontsize=10)
    return fig


def _wrap(text: str, width: int = 48) -> str:
    """Break a long legend label at a space before ``width`` characters per line."""
    words, lines, line = text.split(" "), [], ""
    for word in words:
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}" if line else word
    lines.append(line)
    return "\n".join(lines)

