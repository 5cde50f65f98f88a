"""The words of ``stzgran profile``'s outputs, generated from the solves that ran: the
sidecar's ``method`` and the figure's title and caption."""

from __future__ import annotations

import math

from stzgran.plotting.figures import MAX_LEGEND_ENTRIES, FigureText
from stzgran.status import Status

#: Most heights listed by value in the figure's title (beyond it: the range and count).
TITLE_HEIGHTS = 12

#: How each kind of height solve works, for the sidecar's ``method`` (only the kinds
#: that ran are named there).
METHOD_TEXT = {
    "spectral": ("spectral collocation of the kernel's ODE form on Chebyshev elements in "
                 "H − y = (H − a)(1 − ξ)⁶, degree raised until the difference of the last "
                 "two levels meets rtol (stzgran.solvers.steady.spectral_control)"),
    "differences": ("threshold-matched amplitude-scaled Newton on the banded FE system "
                    "(stzgran.solvers.steady) on nested composite meshes N, 2N, 4N, "
                    "Richardson extrapolation with an a-posteriori estimate "
                    "(stzgran.solvers.steady.adaptive)"),
    "local": "the local closed form (the H ≫ ℓ limit; model = local, or auto within rtol)",
}


def _kind(solve) -> str:
    """Which entry of METHOD_TEXT produced a height (jammed layers: none)."""
    if solve.jammed:
        return ""
    if solve.profile.method == "local":
        return "local"
    return "spectral" if solve.scheme == "spectral" else "differences"


def method_text(solves) -> str:
    """The sidecar's ``method``: the kinds of solve that ran, in METHOD_TEXT's order."""
    kinds = {_kind(s) for s in solves}
    used = [text for kind, text in METHOD_TEXT.items() if kind in kinds]
    return "; ".join(used) or "none: every layer is jammed (exact criterion H ≤ H_stop)"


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
    flowing = [p for p in profiles if p.status != Status.JAMMED]
    jammed = [p.H for p in profiles if p.status == Status.JAMMED]
    hs = ", ".join(f"{p.H:g}" for p in profiles) if len(profiles) <= TITLE_HEIGHTS else \
        f"{min(p.H for p in profiles):g}–{max(p.H for p in profiles):g} " \
        f"({len(profiles)} heights)"
    title = (f"Steady profiles at θ = {theta_deg:g}°, H = {hs} (γ = {params.gamma:g}, "
             f"μ = {params.mu:g}, ℓ = {params.ell:g}, E0 = {params.E0:g}, "
             f"α = {params.alpha:g})")
    stop = f"{hstop:.4g}" if math.isfinite(hstop) else "∞ (θ ≤ Φ)"
    parts = [f"(a) Δ, (b) T, (c) u against y/H; H_stop = {stop}"]
    if flowing:
        models = sorted({p.method for p in flowing})
        solved = [p for p in flowing if p.method != "local"]
        meshes = []
        for kind in sorted({p.mesh_kind for p in solved}):
            sizes = ", ".join(str(n) for n in sorted({p.N for p in solved
                                                      if p.mesh_kind == kind}))
            meshes.append(f"spectral elements of total degree {sizes}" if kind == "spectral"
                          else f"{kind} mesh, N = {sizes}")
        parts.append(f"{len(flowing)} flowing layer(s), {' and '.join(models)} solution"
                     + (f" ({'; '.join(meshes)})" if meshes else ""))
    if jammed:
        parts.append("jammed (H ≤ H_stop, no flowing steady state; T = u = 0, Δ "
                     f"undefined): H = {', '.join(f'{h:g}' for h in jammed)}")
    if _colour_bar(profiles):
        parts.append("colour: H (colour bar)")
    caption = "; ".join(parts) + ". Units: ρg = 1, lengths in ℓ's unit."
    return FigureText(file, title, caption)


def _colour_bar(profiles) -> bool:
    """Whether the curves are told apart by a colour bar of H instead of a legend."""
    return len(profiles) > MAX_LEGEND_ENTRIES
