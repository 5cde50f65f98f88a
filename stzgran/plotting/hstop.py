"""The H_stop(θ) phase-diagram figure (``hstop.png``) and the words it carries."""

from __future__ import annotations

import math
import textwrap

import numpy as np

from stzgran.plotting.figures import (LEGEND_SIZE, FigureText, agg_pyplot, draw_text,
                                      plain_log_ticks, spaced)

THETA_MARGIN = 0.5  #: margin of the θ axis (degrees)
#: A reference table this many decades from the curve (another unit) is not drawn.
TABLE_DECADES_APART = 6.0
#: Mantissas of the plain ticks of a short log H axis.
MANTISSAS = (1.0, 1.5, 2.0, 3.0, 5.0, 7.0)


def _table_apart(hstops, table) -> float:
    """Decades between the curve's and the table's median H_stop (0 without either)."""
    h = np.asarray(hstops, dtype=float)
    h = h[np.isfinite(h) & (h > 0)]
    if table is None or h.size == 0:
        return 0.0
    return abs(math.log10(float(np.median(h))) - math.log10(float(np.median(table.hstop))))


def hstop_figure_text(thetas, hstops, rel_errors, coulomb_angle_deg, params, method,
                      table=None, file="hstop.png", rtol=None, missed=(),
                      missed_words="tolerance-not-met") -> FigureText:
    """Title and caption of ``hstop.png`` (arrays of shape (n,), inf at θ ≤ Φ); ``missed``:
    the angles above ``rtol``, ``missed_words`` their statuses."""
    h = np.asarray(hstops, dtype=float)
    finite = np.isfinite(h)
    title = (f"Jamming phase diagram H_stop(θ), {method} method (γ = {params.gamma:g}, "
             f"μ = {params.mu:g}, ℓ = {params.ell:g}): Φ = {coulomb_angle_deg:.3f}°")
    if len(missed):
        title += f"; {len(missed)} angle(s) missed rtol {rtol:g}"
    parts = []
    if finite.any():
        th = np.asarray(thetas, dtype=float)[finite]
        err = np.nanmax(np.asarray(rel_errors, dtype=float)[finite])
        parts.append(f"{int(finite.sum())} angle(s) from {th.min():g}° to {th.max():g}° "
                     f"with H_stop from {h[finite].min():.4g} to {h[finite].max():.4g}: a "
                     "layer flows above the curve and jams below it; error bars: each "
                     f"value's estimated error (largest {err:.2g} relative)")
    if len(missed):
        parts.append(f"{len(missed)} angle(s) from {min(missed):g}° to {max(missed):g}° "
                     f"missed rtol {rtol:g} ({missed_words}): black crosses where a value "
                     "was written")
    if np.isinf(h).any():
        parts.append(f"{int(np.isinf(h).sum())} angle(s) at or below Φ (shaded), where no "
                     "layer flows at any height (H_stop = ∞)")
    if table is not None:
        apart = _table_apart(h, table)
        parts.append(f"squares: {table.label}" if apart <= TABLE_DECADES_APART else
                     f"reference table {table.label} not drawn: its H_stop lies {apart:.0f} "
                     "decades from the curve (another length unit)")
    caption = ("; ".join(parts) + ". H_stop in the length unit of ℓ (bead diameters by "
               "default); ρg = 1.")
    return FigureText(file, title, caption)


def plot_hstop(thetas, hstops, coulomb_angle_deg: float, params, method: str,
               table=None, *, rel_errors=None, text: FigureText, missed=()):
    """H_stop against θ on a log H axis, with Φ, error bars, the angles ``missed`` (rtol not
    met) crossed and the table (inf not drawn)."""
    plt = agg_pyplot()
    thetas = np.asarray(thetas, dtype=float)
    hstops = np.asarray(hstops, dtype=float)
    finite = np.isfinite(hstops)
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    if table is not None and _table_apart(hstops, table) > TABLE_DECADES_APART:
        table = None
    h = hstops[finite]
    err = np.nan_to_num(np.asarray(0.0 if rel_errors is None else rel_errors, dtype=float))
    err = np.broadcast_to(err, hstops.shape)[finite]
    if h.size:
        ax.errorbar(thetas[finite], h, yerr=np.vstack([h - h / (1.0 + err), h * err]),
                    color="C0", marker="o" if h.size <= 60 else None, ms=3.5, lw=1.2,
                    ls="-" if h.size > 3 else "none",  # two or three points are no curve
                    capsize=2.5, elinewidth=1, label=f"STZ theory ({method}): γ = "
                    f"{params.gamma:g}, μ = {params.mu:g}, ℓ = {params.ell:g}")
    crossed = finite & np.isin(thetas, np.asarray(missed, dtype=float))
    if crossed.any():
        ax.plot(thetas[crossed], hstops[crossed], "x", color="k", ms=7, mew=1.5,
                label="rtol not met (value marked, not ok)")
    if table is not None:
        ax.plot(table.theta_deg, table.hstop, "s", mfc="none", color="C3", ms=5,
                label=textwrap.fill(table.label, 48))
    ax.axvline(coulomb_angle_deg, color="0.3", ls="--", lw=1,
               label=f"Φ = {coulomb_angle_deg:.3f}° (asymptote: H_stop → ∞; no layer "
                     "flows at θ ≤ Φ)")
    ax.set_yscale("log")
    lo, hi = ax.get_ylim()      # autoscaled to the points, their error bars and the table
    if (h.size or table is not None) and math.log10(hi / lo) < 2.0:  # short: plain ticks
        k0, k1 = math.floor(math.log10(lo)), math.ceil(math.log10(hi))
        ticks = [m * 10.0 ** k for k in range(k0, k1 + 1) for m in MANTISSAS
                 if lo <= m * 10.0 ** k <= hi]
        if len(ticks) < 3:
            ticks = sorted({float(f"{t:.2g}") for t in np.geomspace(lo, hi, 5)[1:-1]})
        plain_log_ticks(ax.yaxis, spaced(ticks))
    ax.set_xlabel("inclination θ (degrees)")
    ax.set_ylabel("H_stop (unit of ℓ)")
    angles = [coulomb_angle_deg, *thetas, *(table.theta_deg if table is not None else [])]
    lo, hi = min(angles), max(angles)
    ax.set_xlim(lo - THETA_MARGIN, hi + THETA_MARGIN)
    ax.axvspan(lo - THETA_MARGIN, coulomb_angle_deg, color="0.85", alpha=0.5, lw=0)
    ax.grid(True, which="both", alpha=0.25)
    # Below the axes: inside, it would hide the steep part of the curve.
    ax.legend(fontsize=LEGEND_SIZE, loc="upper center", bbox_to_anchor=(0.5, -0.13), frameon=False)
    draw_text(fig, text)
    fig.tight_layout()
    return fig

