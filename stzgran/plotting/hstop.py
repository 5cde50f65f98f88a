"""The H_stop(θ) phase-diagram figure (``hstop.png``) and the words it carries."""

from __future__ import annotations

import math
import textwrap

import numpy as np

from stzgran.plotting.figures import (LEGEND_SIZE, FigureText, agg_pyplot, draw_text,
                                      plain_log_ticks, spaced)

THETA_MARGIN = 0.5  #: margin of the θ axis (degrees)
TABLE_DECADES_APART = 6.0   #: a table this far from the curve (another unit) is not drawn


def _columns(study):     # θ, H_stop and rel_error_estimate, shape (n,) each
    return (np.array([getattr(r, k) for r in study.angles], dtype=float)
            for k in ("theta_deg", "hstop", "rel_error_estimate"))


def _table_apart(hstops, table) -> float:     # decades between the medians (0 without either)
    h = hstops[np.isfinite(hstops) & (hstops > 0)]
    if table is None or h.size == 0:
        return 0.0
    return abs(math.log10(float(np.median(h))) - math.log10(float(np.median(table.hstop))))


def hstop_figure_text(study) -> FigureText:
    """Title and caption of ``hstop.png`` for an :class:`~stzgran.studies.hstop.HstopStudy`."""
    thetas, h, rel_errors = _columns(study)
    finite, missed, p = np.isfinite(h), study.marked, study.params
    title = (f"Jamming phase diagram H_stop(θ), {study.method} method (γ = {p.gamma:g}, "
             f"μ = {p.mu:g}, ℓ = {p.ell:g}): Φ = {study.coulomb_angle_deg:.3f}°")
    parts = []
    if finite.any():
        th = thetas[finite]
        parts.append(f"{int(finite.sum())} angle(s) from {th.min():g}° to {th.max():g}° "
                     f"with H_stop from {h[finite].min():.4g} to {h[finite].max():.4g}: a "
                     "layer flows above the curve and jams below it; error bars: each "
                     f"value's estimated error (largest {np.nanmax(rel_errors[finite]):.2g} "
                     "relative)")
    if missed:
        title += f"; {len(missed)} angle(s) missed rtol {study.rtol:g}"
        parts.append(f"black crosses: the angles that missed rtol ({study.marked_words}), "
                     "their values written")
    if np.isinf(h).any():
        parts.append(f"{int(np.isinf(h).sum())} angle(s) at or below Φ (shaded), where no "
                     "layer flows at any height (H_stop = ∞)")
    if study.table is not None:
        apart = _table_apart(h, study.table)
        parts.append(f"squares: {study.table.label}" if apart <= TABLE_DECADES_APART else
                     f"reference table {study.table.label} not drawn: its H_stop lies "
                     f"{apart:.0f} decades from the curve (another length unit)")
    return FigureText("hstop.png", title, "; ".join(parts) + ". H_stop in the length unit of ℓ "
                      "(bead diameters by default); ρg = 1.")


def plot_hstop(study, text: FigureText):
    """H_stop against θ (log H; Φ, error bars, the angles that missed rtol crossed, the table)."""
    thetas, hstops, err = _columns(study)
    phi, p, finite = study.coulomb_angle_deg, study.params, np.isfinite(hstops)
    table = study.table if _table_apart(hstops, study.table) <= TABLE_DECADES_APART else None
    fig, ax = agg_pyplot().subplots(figsize=(6.4, 4.6))
    h, err = hstops[finite], np.nan_to_num(err)[finite]
    if h.size:
        ax.errorbar(thetas[finite], h, yerr=np.vstack([h - h / (1.0 + err), h * err]),
                    color="C0", marker="o" if h.size <= 60 else None, ms=3.5, lw=1.2,
                    ls="-" if h.size > 3 else "none",  # two or three points are no curve
                    capsize=2.5, elinewidth=1, label=f"STZ theory ({study.method}): γ = "
                    f"{p.gamma:g}, μ = {p.mu:g}, ℓ = {p.ell:g}")
    crossed = finite & np.isin(thetas, [r.theta_deg for r in study.marked])
    if crossed.any():
        ax.plot(thetas[crossed], hstops[crossed], "x", color="k", ms=7, mew=1.5,
                label="rtol not met (value marked, not ok)")
    if table is not None:
        ax.plot(table.theta_deg, table.hstop, "s", mfc="none", color="C3", ms=5,
                label=textwrap.fill(table.label, 48))
    ax.axvline(phi, color="0.3", ls="--", lw=1,
               label=f"Φ = {phi:.3f}° (asymptote: H_stop → ∞; no layer flows at θ ≤ Φ)")
    ax.set_yscale("log")
    lo, hi = ax.get_ylim()      # autoscaled to the points, their error bars and the table
    if (h.size or table is not None) and math.log10(hi / lo) < 2.0:  # short: plain ticks
        k = np.arange(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)
        ticks = [t for t in np.outer(10.0 ** k, (1, 1.5, 2, 3, 5, 7)).ravel() if lo <= t <= hi]
        if len(ticks) < 3:
            ticks = sorted({float(f"{t:.2g}") for t in np.geomspace(lo, hi, 5)[1:-1]})
        plain_log_ticks(ax.yaxis, spaced(ticks))
    ax.set(xlabel="inclination θ (degrees)", ylabel="H_stop (unit of ℓ)")
    angles = [phi, *thetas, *(table.theta_deg if table is not None else [])]
    lo, hi = min(angles), max(angles)
    ax.set_xlim(lo - THETA_MARGIN, hi + THETA_MARGIN)
    ax.axvspan(lo - THETA_MARGIN, phi, color="0.85", alpha=0.5, lw=0)
    ax.grid(True, which="both", alpha=0.25)
    # Below the axes: inside, it would hide the steep part of the curve.
    ax.legend(fontsize=LEGEND_SIZE, loc="upper center", bbox_to_anchor=(0.5, -0.13), frameon=False)
    draw_text(fig, text)
    fig.tight_layout()
    return fig
