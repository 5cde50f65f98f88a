"""Figures of ``stzgran bench``: the work-precision chart and the stability map."""

from __future__ import annotations

import math

from stzgran.plotting.figures import LEGEND_SIZE, FigureText, agg_pyplot, draw_text

#: Errors below this are drawn at it (the closed form can be exact to the last bit).
ERROR_FLOOR = 1e-16
#: Colour of each method ("newton": the profile solver; "peer": scipy's solve_bvp).
METHOD_COLOURS = {"exact": "C0", "exact-bisection": "C9", "linear": "C1", "nonlinear": "C2",
                  "dynamic": "C4", "newton": "C6", "peer": "C5"}
#: Line style and marker of each ladder.
VARIANT_STYLES = {"closed-form": ("-", "D"), "rtol": (":", "^"), "richardson": ("-", "o"),
                  "horizon": ("-", "h"), "mesh": ("--", "<"), "adaptive": ("-", "*"),
                  "solve_bvp": ("-.", "d")}
#: Colour and marker of each outcome, in VerdictOutcome's order (studies ranks above
#: plotting; tests/studies/test_bench.py keeps the two equal).
OUTCOME_COLOURS = {"correct": "#b9dfb0", "wrong": "#d7191c", "undecided": "#fdae61",
                   "not-converged": "#2c7bb6", "blow-up": "#000000", "refused": "#9e9ac8"}
OUTCOME_MARKERS = {"correct": "o", "wrong": "X", "undecided": "s", "not-converged": "D",
                   "blow-up": "*", "refused": "P"}


def equal_accuracy_words(e: dict) -> str:
    """One height's speed-up over the peer at equal accuracy (an ``equal_accuracy`` entry)."""
    return (f"H = {e['H']:g}: the peer solve_bvp (tol {e['peer_tol']:g}) reaches "
            f"{e['peer_error']:.2e} in {e['peer_time_s']:.3g} s, stzgran's error control "
            + (f"{e['error']:.2e} in {e['time_s']:.3g} s (×{e['ratio']:.3g} faster at equal "
               "accuracy)" if math.isfinite(e["ratio"]) else "never as accurate"))


def verdict_words(counts: dict) -> str:
    """A method's verdict counts: correct of total, then every other outcome that occurred."""
    bad = [f"{counts[k]} {k}" for k in OUTCOME_COLOURS if k != "correct" and counts.get(k)]
    return f"{counts['correct']}/{counts['total']} correct" + (f" ({', '.join(bad)})"
                                                                if bad else "")


def work_precision_text(summary, params, file="work_precision.png") -> FigureText:
    """Title and caption of the work-precision chart, from the bench's summary."""
    parts = [f"At {equal_accuracy_words(e)}" for e in summary.get("equal_accuracy", [])]
    missed = summary.get("tolerance_not_met", 0)
    parts += [f"{missed} plotted point(s) missed their tolerance (status tolerance-not-met "
              "or horizon-limited: value and estimate kept)"] if missed else []
    title = (f"Work-precision of the H_stop methods and the profile solver: γ = "
             f"{params.gamma:g}, μ = {params.mu:g}, ℓ = {params.ell:g}")
    caption = ("Relative error against the exact closed form (H_stop) or the independent "
               f"reference (u(H); below {ERROR_FLOOR:g} drawn at it) against the wall time of "
               "one evaluation (fastest repeat); colour: method, line and marker: ladder; "
               "lower left is better. " + ". ".join(parts) + ("." if parts else ""))
    return FigureText(file, title, caption)


def stability_text(summary, methods, file="stability.png") -> FigureText:
    """Title and caption of the stability map, from the bench's verdict counts."""
    counts = summary.get("stability", {})
    title = "Stability map against the exact verdict sign(A κ1(H) − 1): " + "; ".join(
        f"{m} {verdict_words(counts[m])}" for m in methods if counts.get(m))
    caption = ("Each method's flow/jam verdict at θ × H/H_stop, colour and marker by outcome "
               "(categorical axes; solid line: H = H_stop; θ < Φ in its own column and row); "
               "left of the dotted line the main grid, right of it the extreme parameter sets, "
               "their angles named by place above their own Φ.")
    return FigureText(file, title, caption)


def _draw_ladders(ax, rows):
    """One line per ladder (label) of ``rows``: error against time, log-log."""
    from matplotlib.ticker import LogLocator, NullFormatter

    for label in dict.fromkeys(r["label"] for r in rows):
        lad = [r for r in rows if r["label"] == label and math.isfinite(r["rel_error"])]
        by_tol = len({r["rtol"] for r in lad}) > 1  # loosest first; else an N ladder
        lad.sort(key=lambda r: -r["rtol"] if by_tol else r["N"])
        if lad:
            ls, marker = VARIANT_STYLES.get(lad[0]["variant"], ("-", "o"))
            ax.plot([r["time_s"] for r in lad], [max(r["rel_error"], ERROR_FLOOR) for r in lad],
                    ls=ls, marker=marker, ms=4, mfc="none", lw=1.2,
                    color=METHOD_COLOURS.get(lad[0]["method"], "0.4"),
                    label=label.replace("profile ", ""))
    ax.set(xscale="log", yscale="log", xlabel="wall time of one evaluation (s)")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(LogLocator(numticks=6))  # quick runs span few decades
        axis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="major", alpha=0.3)


def plot_work_precision(rows, angles, *, text: FigureText):
    """Error against time per ladder of ``rows`` (the charted rows of work_precision.csv):
    H_stop at each of ``angles`` (degrees), u(H) at the largest height; a Figure."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11.0, 8.6))
    for ax, theta, name in zip(axes.flat, angles, ("near the Coulomb angle", "mid-range",
                                                   "steep")):
        mine = [r for r in rows if r["study"] == "hstop" and r["theta_deg"] == theta]
        _draw_ladders(ax, mine)
        hs = mine[0]["reference"] if mine else math.nan
        ax.set_title(f"H_stop at θ = {theta:.4g}° ({name}; H_stop = {hs:.4g})", fontsize=9)
        ax.set_ylabel("relative error of H_stop")
    prows = [r for r in rows if r["study"] == "profile"]
    if prows:
        H = max(r["H"] for r in prows)
        _draw_ladders(axes[1, 1], [r for r in prows if r["H"] == H])
        axes[1, 1].set_title(f"profile solver: u(H) at θ = {prows[0]['theta_deg']:g}°, "
                             f"H = {H:g}", fontsize=9)
        axes[1, 1].set_ylabel("relative error of u(H)")
    # One entry per label, in the order of first appearance (equal labels look alike).
    handles = {lab: h for a in axes.flat for h, lab in zip(*a.get_legend_handles_labels())}
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=4,
               fontsize=LEGEND_SIZE, frameon=False, bbox_to_anchor=(0.5, -0.02))
    draw_text(fig, text)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return fig


def plot_stability(rows, methods, *, text: FigureText):
    """A panel per method of ``methods`` with rows (stability.csv's), a marker per outcome:
    columns the main grid's angles then the extreme sets', rows H/H_stop (0: θ < Φ)."""
    plt = agg_pyplot()
    methods = [m for m in methods if any(r["method"] == m for r in rows)]
    fig, axes = plt.subplots(1, max(1, len(methods)), figsize=(14.0, 7.5), squeeze=False)
    keys = sorted({(r["set"], r["theta_deg"]) for r in rows},
                  key=lambda k: (k[0] != "main", list(dict.fromkeys(
                      r["set"] for r in rows)).index(k[0]), k[1]))
    ratios = sorted({r["H_over_hstop"] for r in rows})
    labels = []
    for s, t in keys:
        phi = next(r for r in rows if r["set"] == s and r["theta_deg"] == t)["coulomb_angle_deg"]
        above = sorted({q["theta_deg"] for q in rows if q["set"] == s and q["H_over_hstop"]})
        roles = ("near Φ", "mid", "steep")  # each set's angles above its own Φ
        role = (roles[above.index(t)] if len(above) == len(roles)
                else f"θ{above.index(t) + 1}") if t in above else "θ<Φ"
        labels.append(("θ<Φ" if t < phi else f"Φ+{t - phi:.2g}" if t - phi < 1 else f"{t:.3g}")
                      if s == "main" else f"{s}: {role}")
    for ax, m in zip(axes[0], methods):
        mine = [r for r in rows if r["method"] == m]
        for o in OUTCOME_COLOURS:
            pts = [r for r in mine if r["outcome"] == o]
            if pts:
                ax.scatter([keys.index((r["set"], r["theta_deg"])) for r in pts],
                           [ratios.index(r["H_over_hstop"]) for r in pts],
                           c=OUTCOME_COLOURS[o], marker=OUTCOME_MARKERS[o],
                           s=22 if o == "correct" else 60, edgecolors="k", linewidths=0.4,
                           label=f"{o} ({len(pts)})", zorder=3)
        ax.set_xticks(range(len(keys)), labels, rotation=90, fontsize=6)
        ax.set_yticks(range(len(ratios)), ["θ<Φ" if q == 0 else f"{q:g}" for q in ratios],
                      fontsize=7)
        ax.axhline(sum(q < 1 for q in ratios) - 0.5, color="0.3", lw=0.8)
        ax.axvline(sum(k[0] == "main" for k in keys) - 0.5, color="0.3", lw=0.8, ls=":")
        ax.set_title(m, fontsize=10)
        ax.set_xlabel("θ (degrees): main grid | extreme parameter sets", fontsize=8)
        ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=2,
                  frameon=False)
    axes[0, 0].set_ylabel("H / H_stop (line: H_stop)")
    draw_text(fig, text)
    fig.tight_layout()
    return fig
