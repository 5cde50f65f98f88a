"""Figures of ``stzgran bench``: the work-precision chart and the stability map."""

from __future__ import annotations

import math

from stzgran.plotting.figures import LEGEND_SIZE, FigureText, agg_pyplot, draw_text

#: Size (inches) of the work-precision chart (2 × 2 panels) and of the stability map.
WP_FIGSIZE = (11.0, 8.6)
MAP_FIGSIZE = (14.0, 9.0)
#: Errors below this are drawn at it (the closed form can be exact to the last bit).
ERROR_FLOOR = 1e-16
#: Colour of each method (matplotlib's default cycle, fixed so every figure agrees; one
#: colour per method, none shared: the profile solver's Newton is not the H_stop
#: method "nonlinear").
METHOD_COLOURS = {"exact": "C0", "exact-bisection": "C9", "linear": "C1", "nonlinear": "C2",
                  "fixed-point": "C3", "dynamic": "C4", "newton": "C6", "peer": "C5"}
#: Line style of each ladder (variant).
VARIANT_STYLES = {"richardson": "-", "raw": "--", "rtol": ":", "closed-form": "-",
                  "dense": "-", "dense-tau": "none", "fast-kernel": "-.", "horizon": "-",
                  "mesh": "--", "uniform": "--", "graded": ":", "composite": "-",
                  "picard-dense": "-", "adaptive": "-", "solve_bvp": "-."}
#: Marker of each ladder, so that two ladders of one method differ in marker as well as
#: in line style (docs/figures.md).
VARIANT_MARKERS = {"richardson": "o", "raw": "s", "rtol": "^", "closed-form": "D",
                   "dense": "v", "dense-tau": "x", "fast-kernel": "P", "horizon": "h",
                   "mesh": "<", "uniform": "s", "graded": "^", "composite": "o",
                   "picard-dense": "v", "adaptive": "*", "solve_bvp": "d"}
#: Most labelled ticks on a log axis of the work-precision panels (quick runs span few
#: decades, and matplotlib's minor labels then collide).
MAX_LOG_TICKS = 6
#: The naive τ verdict of the baseline, where it is wrong: a ring round the point, in a
#: colour no outcome uses, so it cannot be taken for the outcome "wrong".
NAIVE_COLOUR = "#7b3294"
#: Colour of each outcome on the stability map. The keys are the words of
#: stzgran.studies.bench.vocabulary.Outcome, in its order (plotting ranks below studies and
#: cannot import it; tests/studies/test_bench.py keeps the two equal).
OUTCOME_COLOURS = {"correct": "#b9dfb0", "wrong": "#d7191c", "undecided": "#fdae61",
                   "not-converged": "#2c7bb6", "blow-up": "#000000", "refused": "#9e9ac8"}
#: Marker of each outcome (the failures stand out by shape as well as colour).
OUTCOME_MARKERS = {"correct": "o", "wrong": "X", "undecided": "s", "not-converged": "D",
                   "blow-up": "*", "refused": "P"}


def _sorted_ladder(rows):
    key = "N" if len({r["N"] for r in rows}) > 1 else "rtol"
    return sorted(rows, key=lambda r: (r[key], r["rtol"] if key == "N" else 0),
                  reverse=key == "rtol")


def _draw_ladders(ax, rows):
    labels = []
    for label in dict.fromkeys(r["label"] for r in rows):
        lad = _sorted_ladder([r for r in rows if r["label"] == label and r["ok"]
                              and math.isfinite(r["rel_error"])])
        if not lad:
            continue
        m, v = lad[0]["method"], lad[0]["variant"]
        t = [r["time_s"] for r in lad]
        e = [max(r["rel_error"], ERROR_FLOOR) for r in lad]
        style = VARIANT_STYLES.get(v, "-")
        ax.plot(t, e, ls=style if style != "none" else "none",
                marker=VARIANT_MARKERS.get(v, "o"), ms=4, mfc="none", lw=1.2,
                color=METHOD_COLOURS.get(m, "0.4"), label=label.replace("profile ", ""))
        labels.append(label)
        for r in lad:
            if r["baseline"]:
                ax.plot([r["time_s"]], [max(r["rel_error"], ERROR_FLOOR)], marker="*",
                        ms=13, color=METHOD_COLOURS["fixed-point"], mec="k", ls="none",
                        label="baseline (dense, fixed-point, bisection)"
                        if "baseline" not in labels else None)
                labels.append("baseline")
    from matplotlib.ticker import LogLocator, NullFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(LogLocator(numticks=MAX_LOG_TICKS))
        axis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="major", alpha=0.3)
    ax.set_xlabel("wall time of one evaluation (s)")


def work_precision_text(summary, params, file="work_precision.png") -> FigureText:
    """Title and caption of the work-precision chart, from the bench's summary."""
    parts = []
    for entry in summary.get("equal_accuracy", []):
        faster = [f"{m} ×{v['ratio']:.3g}" for m, v in entry["methods"].items()
                  if isinstance(v["ratio"], float) and math.isfinite(v["ratio"])]
        none = [m for m, v in entry["methods"].items()
                if not (isinstance(v["ratio"], float) and math.isfinite(v["ratio"]))]
        parts.append(f"At θ = {entry['theta_deg']:.4g}° the baseline reaches "
                     f"{entry['baseline_error']:.2g} in {entry['baseline_time_s']:.3g} s; "
                     "speed-up (baseline time / method time) at that error: "
                     + (", ".join(faster) or "none")
                     + (f" ({', '.join(none)}: never that accurate)" if none else ""))
    title = (f"Work-precision of the H_stop methods and the profile solver: γ = "
             f"{params.gamma:g}, μ = {params.mu:g}, ℓ = {params.ell:g}")
    caption = ("Relative error against the exact closed form (errors below "
               f"{ERROR_FLOOR:g} drawn at it) against the wall time of one evaluation "
               "(fastest of the repeats); colour: method, line style and marker: ladder; "
               "star: the baseline (dense kernel, fixed-point, bisection); lower left is "
               "better. " + ". ".join(parts) + ("." if parts else ""))
    return FigureText(file, title, caption)


def stability_text(summary, methods, file="stability.png") -> FigureText:
    """Title and caption of the stability map, from the bench's verdict counts."""
    counts = summary.get("stability", {})
    parts = []
    for m in methods:
        c = counts.get(m)
        if not c:
            continue
        bad = [f"{c[k]} {k}" for k in OUTCOME_COLOURS if k != "correct" and c.get(k)]
        parts.append(f"{m} {c['correct']}/{c['total']} correct"
                     + (f" ({', '.join(bad)})" if bad else ""))
    naive = sum(c.get("naive_wrong", 0) for c in counts.values())
    title = "Stability map against the exact verdict sign(A κ1(H) − 1): " + "; ".join(parts)
    caption = ("Top: each method's flow/jam verdict on the grid θ × H/H_stop (categorical "
               "axes; the line marks H = H_stop; θ < Φ in its own column), colour and "
               "marker by outcome. Bottom: the extreme parameter sets, one row per set, "
               "one cell per (θ, H/H_stop) point as labelled."
               + (f" Purple rings: the {naive} point(s) where the baseline's naive τ verdict "
                  "(forced at its iteration cap) is wrong." if naive else ""))
    return FigureText(file, title, caption)


def plot_work_precision(rows, angles, params, *, text: FigureText):
    """Error against time, log-log, one line per method and ladder.

    Parameters
    ----------
    rows : list of dict
        Rows of ``work_precision.csv`` (studies ``hstop`` and ``profile``).
    angles : sequence of float
        The H_stop panels' angles (degrees), in order.
    params : STZParameters
        For the title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = agg_pyplot()

    fig, axes = plt.subplots(2, 2, figsize=WP_FIGSIZE)
    names = ("near the Coulomb angle", "mid-range", "steep")
    hrows = [r for r in rows if r["study"] == "hstop"]
    for ax, theta, name in zip(axes.flat, angles, names):
        mine = [r for r in hrows if r["theta_deg"] == theta]
        _draw_ladders(ax, mine)
        hs = mine[0]["reference"] if mine else math.nan
        ax.set_title(f"H_stop at θ = {theta:.4g}° ({name}; H_stop = {hs:.4g})", fontsize=9)
        ax.set_ylabel("relative error of H_stop")
    ax = axes.flat[3]
    prows = [r for r in rows if r["study"] == "profile"]
    if prows:
        H = max(r["H"] for r in prows)
        mine = [r for r in prows if r["H"] == H]
        _draw_ladders(ax, mine)
        ax.set_title(f"profile solver: u(H) at θ = {mine[0]['theta_deg']:g}°, H = {H:g}",
                     fontsize=9)
        ax.set_ylabel("relative error of u(H)")
    handles, labels = {}, []
    for a in axes.flat:
        for h, lab in zip(*a.get_legend_handles_labels()):
            if lab not in handles:
                handles[lab] = h
                labels.append(lab)
    fig.legend([handles[lab] for lab in labels], labels, loc="lower center", ncol=4,
               fontsize=LEGEND_SIZE, frameon=False, bbox_to_anchor=(0.5, -0.02))
    draw_text(fig, text)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return fig


def plot_stability(rows, methods, *, text: FigureText):
    """Where each method fails: the main θ × H/H_stop grid and the extreme sets.

    Top row: one panel per method, θ against H/H_stop (log), a marker per point coloured
    and shaped by its outcome (correct, wrong, undecided, not converged, blow-up,
    refused), on categorical axes; θ < Φ probes in their own column and row. Bottom row:
    the extreme parameter sets, one line per set, one cell per (θ, H) point.

    Parameters
    ----------
    rows : list of dict
        Rows of ``stability.csv``.
    methods : sequence of str
        The verdict methods, in panel order (those without rows are left out).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = agg_pyplot()

    methods = [m for m in methods if any(r["method"] == m for r in rows)]
    ncol = max(1, len(methods))
    fig, axes = plt.subplots(2, ncol, figsize=MAP_FIGSIZE, squeeze=False,
                             gridspec_kw=dict(height_ratios=(1.6, 0.8)))
    sets = list(dict.fromkeys(r["set"] for r in rows if r["set"] != "main"))
    main = [r for r in rows if r["set"] == "main"]
    thetas = sorted({r["theta_deg"] for r in main})
    ratios = sorted({r["H_over_hstop"] for r in main})
    phi = main[0]["coulomb_angle_deg"] if main else math.nan
    for j, m in enumerate(methods):
        ax = axes[0, j]
        mine = [r for r in main if r["method"] == m]
        # Categorical axes: the grid is dense near Φ and near H = H_stop, where failures
        # cluster, so equal spacing per grid line keeps every point visible.
        for o in OUTCOME_COLOURS:
            pts = [r for r in mine if r["outcome"] == o]
            if pts:
                ax.scatter([thetas.index(r["theta_deg"]) for r in pts],
                           [ratios.index(r["H_over_hstop"]) for r in pts],
                           c=OUTCOME_COLOURS[o], marker=OUTCOME_MARKERS[o],
                           s=22 if o == "correct" else 60, edgecolors="k", linewidths=0.4,
                           label=f"{o} ({len(pts)})", zorder=3)
        ax.set_xticks(range(len(thetas)))
        ax.set_xticklabels(["θ<Φ" if t < phi else
                            (f"Φ+{t - phi:.2g}" if t - phi < 1 else f"{t:.3g}")
                            for t in thetas],
                           rotation=90, fontsize=6.5)
        ax.set_yticks(range(len(ratios)))
        ax.set_yticklabels(["θ<Φ" if q == 0 else f"{q:g}" for q in ratios] if j == 0
                           else [""] * len(ratios), fontsize=7)
        naive = [r for r in mine if r.get("naive_outcome") == "wrong"]
        if naive:
            # The baseline's forced τ verdict, where it disagrees with the exact one.
            ax.scatter([thetas.index(r["theta_deg"]) for r in naive],
                       [ratios.index(r["H_over_hstop"]) for r in naive], marker="o",
                       facecolors="none", edgecolors=NAIVE_COLOUR, s=170, linewidths=1.6,
                       zorder=4, label=f"naive τ verdict wrong ({len(naive)})")
        if 1.0 > min(ratios, default=0) and ratios:
            ax.axhline(sum(q < 1 for q in ratios) - 0.5, color="0.3", lw=0.8)
        ax.set_title(m, fontsize=10)
        ax.set_xlabel("θ (degrees)", fontsize=8)
        if j == 0:
            ax.set_ylabel("H / H_stop (line: H_stop)")
        ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=2,
                  frameon=False)
        ax2 = axes[1, j]
        points = []
        for i, s in enumerate(sets):
            pts = [r for r in rows if r["method"] == m and r["set"] == s]
            if len(pts) > len(points):
                points = pts
            for k, r in enumerate(pts):
                ax2.scatter([k], [i], c=OUTCOME_COLOURS[r["outcome"]],
                            marker=OUTCOME_MARKERS[r["outcome"]],
                            s=24 if r["outcome"] == "correct" else 50, edgecolors="k",
                            linewidths=0.4)
                if r.get("naive_outcome") == "wrong":
                    ax2.scatter([k], [i], marker="o", facecolors="none",
                                edgecolors=NAIVE_COLOUR, s=120, linewidths=1.4, zorder=4)
        ax2.set_yticks(range(len(sets)))
        ax2.set_yticklabels(sets if j == 0 else [""] * len(sets), fontsize=7)
        ax2.set_ylim(-0.7, len(sets) - 0.3)
        ax2.set_xticks(range(len(points)))
        ax2.set_xticklabels(_point_labels(points), rotation=90, fontsize=6)
        ax2.set_xlabel("point: angle (relative to each set's Φ) / H/H_stop", fontsize=7)
        ax2.grid(True, alpha=0.25)
    proxies = [plt.Line2D([], [], ls="none", marker=OUTCOME_MARKERS[o], mfc=OUTCOME_COLOURS[o],
                          mec="k", mew=0.4, ms=7, label=o) for o in OUTCOME_COLOURS]
    proxies.append(plt.Line2D([], [], ls="none", marker="o", mfc="none", mec=NAIVE_COLOUR,
                              mew=1.6, ms=11, label="fixed-point: naive τ verdict wrong"))
    fig.legend(handles=proxies, loc="lower center", ncol=len(proxies), fontsize=8,
               frameon=False, bbox_to_anchor=(0.5, -0.01))
    draw_text(fig, text)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    return fig


#: Names of the extreme sets' angles, in increasing order (each set has its own Φ, so
#: the angles differ from set to set; their roles do not).
ANGLE_ROLES = ("near Φ", "mid", "steep")


def _point_labels(points) -> list:
    """Tick labels of the extreme-set points: the angle's role and H/H_stop, or θ<Φ
    (there is no H_stop there)."""
    above = sorted({r["theta_deg"] for r in points if r["H_over_hstop"] != 0})
    names = ANGLE_ROLES if len(above) == len(ANGLE_ROLES) else \
        [f"θ{k + 1}" for k in range(len(above))]
    out = []
    for r in points:
        if r["H_over_hstop"] == 0:
            out.append("θ<Φ")
        else:
            out.append(f"{names[above.index(r['theta_deg'])]} / {r['H_over_hstop']:g}")
    return out
