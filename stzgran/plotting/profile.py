"""The figure of ``stzgran profile``: Δ, T and u against y/H (the paper's Fig. 1 a–c)."""

import math

from stzgran.plotting.figures import (LEGEND_SIZE, MAX_LEGEND_ENTRIES, FigureText,
                                      agg_pyplot, draw_text)
from stzgran.status import Status

#: Panels: (field of the profile, axis label, panel tag).
PANELS = (("Delta", "Δ", "(a)"), ("T", "T (ρg = 1 units)", "(b)"),
          ("u", "u (ρg = 1 units)", "(c)"))
#: Most heights listed in the title, and jammed heights named in each panel.
TITLE_HEIGHTS, PANEL_JAMMED = 12, 6


def _heights(heights) -> str:
    return ", ".join(f"{h:g}" for h in heights)


def profile_figure_text(profiles, theta_deg, hstop, params) -> FigureText:
    """Title and caption of ``profile.png`` (``hstop``: inf at θ ≤ Φ)."""
    flowing = [p for p in profiles if p.status != Status.JAMMED]
    jammed = [p.H for p in profiles if p.status == Status.JAMMED]
    hs = (_heights(p.H for p in profiles) if len(profiles) <= TITLE_HEIGHTS else
          f"{min(p.H for p in profiles):g}–{max(p.H for p in profiles):g} "
          f"({len(profiles)} heights)")
    title = (f"Steady profiles at θ = {theta_deg:g}°, H = {hs} (γ = {params.gamma:g}, "
             f"μ = {params.mu:g}, ℓ = {params.ell:g}, E0 = {params.E0:g}, "
             f"α = {params.alpha:g})")
    missed = [p for p in flowing if p.status == Status.TOLERANCE_NOT_MET]
    if missed:
        worst = max(max(p.rel_error_estimate.values()) for p in missed)
        title += (f" — tolerance not met at H = {_heights(p.H for p in missed)} (estimated "
                  f"error {worst:.2g} > rtol {missed[0].rtol:g})")
    stop = f"{hstop:.4g}" if math.isfinite(hstop) else "∞ (θ ≤ Φ)"
    parts = [f"(a) Δ, (b) T, (c) u against y/H; H_stop = {stop}"]
    if flowing:
        solved = [p for p in flowing if p.method != "local"]
        sizes = {k: ", ".join(str(n) for n in sorted({p.N for p in solved if p.mesh_kind == k}))
                 for k in sorted({p.mesh_kind for p in solved})}
        meshes = [f"spectral elements of total degree {n}" if k == "spectral"
                  else f"{k} mesh, N = {n}" for k, n in sizes.items()]
        parts.append(f"{len(flowing)} flowing layer(s), "
                     f"{' and '.join(sorted({p.method for p in flowing}))} solution"
                     + (f" ({'; '.join(meshes)})" if meshes else ""))
    parts += [f"jammed (H ≤ H_stop, no flowing steady state; T = u = 0, Δ undefined): "
              f"H = {_heights(jammed)}"] if jammed else []
    parts += ["colour: H (colour bar)"] if len(profiles) > MAX_LEGEND_ENTRIES else []
    parts[-1] += ". Units: ρg = 1, lengths in ℓ's unit."
    return FigureText("profile.png", title, "; ".join(parts))


def profile_figure(profiles, text: FigureText):
    """Panels Δ, T and u against y/H, a curve per flowing layer; the jammed ones named."""
    import matplotlib as mpl

    plt = agg_pyplot()
    flowing = [p for p in profiles if p.status != Status.JAMMED]
    jammed = [p.H for p in profiles if p.status == Status.JAMMED]
    colour_bar = len(profiles) > MAX_LEGEND_ENTRIES
    fig, axes = plt.subplots(1, 3, figsize=(13.0, 4.4))
    if colour_bar and flowing:
        lo, hi = min(p.H for p in flowing), max(p.H for p in flowing)
        norm = mpl.colors.LogNorm(lo, hi) if hi > lo else mpl.colors.Normalize(lo, hi + 1)
        cmap = mpl.colormaps["viridis"]
    for k, p in enumerate(flowing):
        style = ({"color": cmap(norm(p.H)), "ls": "-", "lw": 1.0} if colour_bar else
                 {"color": f"C{k % 10}", "ls": ("-", "--", "-.", ":")[k % 4], "lw": 1.4})
        label = f"H = {p.H:g}" + ("" if p.method == "nonlocal" else f", {p.method}")
        for ax, (field, _, _) in zip(axes, PANELS):
            ax.plot(p.y / p.H, getattr(p, field), label=label, **style)
    note = ("jammed, no curve: H = " + _heights(jammed[:PANEL_JAMMED])
            + (" …" if len(jammed) > PANEL_JAMMED else "")) if jammed else ""
    for ax, (_, name, tag) in zip(axes, PANELS):
        ax.set(xlabel="y/H", ylabel=name, xlim=(0.0, 1.0), ylim=(0.0, None))
        ax.set_title(tag, loc="left")
        ax.grid(alpha=0.3)
        if note:
            ax.text(0.5, 0.04 if flowing else 0.5, note, transform=ax.transAxes,
                    ha="center", va="bottom" if flowing else "center",
                    fontsize=LEGEND_SIZE if flowing else 9, color="C3")
    draw_text(fig, text)
    if flowing and colour_bar:  # its axes rule tight_layout out
        fig.subplots_adjust(left=0.05, right=0.9, top=0.84, wspace=0.3)
        fig.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap=cmap), label="layer height H (unit "
                     "of ℓ)", cax=fig.add_axes((0.92, 0.15, 0.012, 0.66)))
        return fig
    if flowing:
        axes[2].legend(fontsize=LEGEND_SIZE, loc="upper left")
    fig.tight_layout()
    return fig
