"""Figures of ``stzgran bench``: the work-precision chart and the stability map."""

import math

from matplotlib.ticker import LogLocator, NullFormatter

from stzgran.plotting.figures import (LEGEND_SIZE, FigureText, agg_pyplot, draw_text,
                                      plain_log_ticks)

#: Errors below this are drawn at it (the closed form can be exact to the last bit).
ERROR_FLOOR = 1e-16
#: Colour of each method ("stzgran.profile": the profile solver; "peer": scipy's solve_bvp).
METHOD_COLOURS = {"exact": "C0", "exact-bisection": "C9", "linear": "C1", "nonlinear": "C2",
                  "dynamic": "C4", "stzgran.profile": "C3", "peer": "C7"}
#: Line style and marker of each ladder.
VARIANT_STYLES = {"closed-form": ("-", "D"), "rtol": (":", "^"), "richardson": ("-", "o"),
                  "horizon": ("-", "h"), "mesh": ("--", "<"), "adaptive": ("-", "o"),
                  "solve_bvp": ("-.", "s")}
#: Marker of each accuracy (speed-up panel) or height (profile panel); the speed goal of
#: issue 23 (a guide).
ACCURACY_MARKERS = ("o", "s", "^", "D", "v")
SPEED_GOAL = 3.0
#: Colour and marker of each outcome, the home of their words (studies.bench.VerdictOutcome).
OUTCOME_STYLES = {"correct": ("#b9dfb0", "o"), "wrong": ("#d7191c", "X"),
                  "undecided": ("#fdae61", "s"), "not-converged": ("#2c7bb6", "D"),
                  "blow-up": ("#000000", "*"), "refused": ("#9e9ac8", "P")}


def comparison_words(equal) -> list[str]:
    """Speed-ups over the peer per accuracy of ``equal``; the (θ, H) a solver could not compare."""
    words = []
    for acc in dict.fromkeys(e["accuracy"] for e in equal):
        ratios = sorted(e["ratio"] for e in equal
                        if e["accuracy"] == acc and math.isfinite(e["ratio"]))
        words.append(f"profile at accuracy {acc:g}: " + (
            f"stzgran.profile ×{ratios[0]:.3g} … ×{ratios[-1]:.3g} faster than the peer over "
            f"{len(ratios)} (θ, H)" if ratios else "no (θ, H) where both solvers reached it"))
    missed = dict.fromkeys(f"θ = {e['theta_deg']:g}°, H = {e['H']:.4g} "
                           f"({'peer' if math.isnan(e['peer_time_s']) else 'stzgran.profile'})"
                           for e in equal if not math.isfinite(e["ratio"]))
    return words + ([f"profile not compared at {'; '.join(missed)}"] if missed else [])


def verdict_words(counts: dict) -> str:
    """A method's verdict counts: correct of total, then every other outcome that occurred."""
    bad = [f"{counts[k]} {k}" for k in OUTCOME_STYLES if k != "correct" and counts.get(k)]
    return f"{counts['correct']}/{counts['total']} correct" + (f" ({', '.join(bad)})"
                                                                if bad else "")


def work_precision_text(summary, params) -> FigureText:
    """Title and caption of the work-precision chart, from the bench's summary."""
    words = comparison_words(summary.get("equal_accuracy", []))
    missed = summary.get("tolerance_not_met", 0)
    words += [f"{missed} plotted point(s) missed their tolerance (status "
              "tolerance-not-met or horizon-limited: value and estimate kept)"] if missed else []
    title = (f"Work-precision of the H_stop methods and of stzgran.profile against its peer: "
             f"γ = {params.gamma:g}, μ = {params.mu:g}, ℓ = {params.ell:g}")
    caption = ("(a–c) H_stop's relative error against the closed form in 40-digit arithmetic "
               f"(below {ERROR_FLOOR:g} drawn at it) against the wall time of one call "
               "(fastest repeat), a line per ladder of N or rtol. (d) The steady profile: the "
               "worst relative error of u(H), T(0), Δ(0) against the independent reference "
               "(stzgran.solvers.reference), stzgran.profile over rtol and the peer scipy "
               "solve_bvp over tol. (a–d) Lower left is better. (e) At each accuracy, the peer's "
               "time over stzgran.profile's, each its fastest converged run at least that "
               f"accurate; dashed: {SPEED_GOAL:g}×. " + ". ".join(words) + ("." if words else ""))
    return FigureText("work_precision.png", title, caption)


def stability_text(summary, methods) -> FigureText:
    """Title and caption of the stability map, from the bench's verdict counts."""
    counts = summary.get("stability", {})
    title = "Stability map against the exact verdict sign(A κ1(H) − 1): " + "; ".join(
        f"{m} {verdict_words(counts[m])}" for m in methods if counts.get(m))
    caption = ("Each method's flow/jam verdict at θ × H/H_stop, colour and marker by outcome "
               "(categorical axes; solid line: H = H_stop; θ < Φ in its own column and row); "
               "left of the dotted line the main grid, right of it the extreme parameter sets, "
               "each angle in degrees or as Φ+offset above its set's own Φ.")
    return FigureText("stability.png", title, caption)


def _draw_ladders(ax, rows, key, ylabel, heights=()):
    # A line per label key(row), error against time; the marker by H's place in heights.
    rows = [r for r in rows if math.isfinite(r["rel_error"])]
    for label in dict.fromkeys(map(key, rows)):
        lad = [r for r in rows if key(r) == label]
        by_tol = len({r["rtol"] for r in lad}) > 1  # loosest first; else an N ladder
        lad.sort(key=lambda r: -r["rtol"] if by_tol else r["N"])
        ls, marker = VARIANT_STYLES.get(lad[0]["variant"], ("-", "o"))
        marker = ACCURACY_MARKERS[heights.index(lad[0]["H"])] if heights else marker
        ax.plot([r["time_s"] for r in lad], [max(r["rel_error"], ERROR_FLOOR) for r in lad],
                ls=ls, marker=marker, ms=5, mfc="none", lw=1.2, label=label,
                color=METHOD_COLOURS.get(lad[0]["method"], "0.4"))
    ax.set(xscale="log", yscale="log", xlabel="wall time of one call (s)", ylabel=ylabel)
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(LogLocator(numticks=6))  # quick runs span few decades
        axis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="major", alpha=0.3)
    if rows:
        ax.legend(fontsize=LEGEND_SIZE, loc="best", framealpha=0.85)


def plot_work_precision(rows, angles, equal, heights, *, text: FigureText):
    """Error against time per ladder of ``rows`` (work_precision.csv's): (a–c) H_stop at each of
    ``angles`` (°), (d) the profile at ``heights`` (ℓ), (e) the speed-ups ``equal`` (summary's)."""
    fig, panels = agg_pyplot().subplot_mosaic("aabbcc;dddeee", figsize=(15.0, 10.0))
    axes = [panels[k] for k in "abcde"]
    for ax, tag, theta, name in zip(axes, "abc", angles, ("near the Coulomb angle",
                                                          "mid-range", "steep")):
        mine = [r for r in rows if r["study"] == "hstop" and r["theta_deg"] == theta]
        _draw_ladders(ax, mine, lambda r: r["label"], "relative error of H_stop")
        hs = mine[0]["reference"] if mine else math.nan
        ax.set_title(f"({tag}) H_stop {name}: θ = {theta:.4g}°, H_stop = {hs:.4g}", fontsize=9)
    prows = [r for r in rows if r["study"] == "profile"]
    theta = prows[0]["theta_deg"] if prows else math.nan
    mine = [r for r in prows if r["theta_deg"] == theta and r["H"] in heights]
    _draw_ladders(axes[3], mine, lambda r: f"{r['label']}, H = {r['H']:.4g}",
                  "worst relative error of u(H), T(0), Δ(0)", tuple(heights))
    axes[3].set_title(f"(d) steady profile at θ = {theta:g}°: stzgran.profile and its peer "
                      "solve_bvp" if mine else "(d) steady profile: no flowing (θ, H) here",
                      fontsize=9)
    ax = axes[4]  # (e) the speed-ups over the (θ, H) cases
    cases = list(dict.fromkeys((e["theta_deg"], e["H"]) for e in equal))
    for k, acc in enumerate(dict.fromkeys(e["accuracy"] for e in equal)):
        pts = [(cases.index((e["theta_deg"], e["H"])), e["ratio"]) for e in equal
               if e["accuracy"] == acc and math.isfinite(e["ratio"])]
        ax.plot(*zip(*pts) if pts else ([], []), ls="none", ms=6, mfc="none",
                marker=ACCURACY_MARKERS[k % len(ACCURACY_MARKERS)], label=f"accuracy {acc:g}")
    ax.axhline(SPEED_GOAL, color="0.3", ls="--", lw=1, label=f"{SPEED_GOAL:g}× (speed goal)")
    ax.set_yscale("log")
    plain_log_ticks(ax.yaxis, (0.5, 1, 2, 3, 5, 10, 20, 50, 100, 200, 500))
    ax.set_xticks(range(len(cases)), [f"{t:g}°\n{h:.4g}" for t, h in cases], fontsize=7)
    ax.set(ylabel="peer time / stzgran.profile time", xlabel="(θ, H), H in units of ℓ")
    ax.grid(True, which="major", axis="y", alpha=0.3)
    ax.legend(fontsize=LEGEND_SIZE, loc="best", framealpha=0.85)
    axes[4].set_title("(e) speed-up at equal accuracy over the (θ, H) cases", fontsize=9)
    draw_text(fig, text)
    fig.tight_layout()
    return fig


def plot_stability(rows, methods, *, text: FigureText):
    """A panel per method of ``methods`` with rows (stability.csv's), a marker per outcome:
    columns the main grid's angles then the extreme sets', rows H/H_stop (0: θ < Φ)."""
    methods = [m for m in methods if any(r["method"] == m for r in rows)]
    fig, axes = agg_pyplot().subplots(1, max(1, len(methods)), figsize=(14.0, 7.5), squeeze=False)
    sets = list(dict.fromkeys(r["set"] for r in rows))  # the main grid first
    keys = sorted({(r["set"], r["theta_deg"]) for r in rows},
                  key=lambda k: (sets.index(k[0]), k[1]))
    ratios = sorted({r["H_over_hstop"] for r in rows})
    labels = []
    for s, t in keys:  # the angle, or its place above the set's own Φ if within 1°
        phi = next(r for r in rows if r["set"] == s and r["theta_deg"] == t)["coulomb_angle_deg"]
        angle = "θ<Φ" if t < phi else f"Φ+{t - phi:.2g}" if t - phi < 1 else f"{t:.3g}"
        labels.append(angle if s == "main" else f"{s}: {angle}")
    for ax, m in zip(axes[0], methods):
        mine = [r for r in rows if r["method"] == m]
        for o, (colour, marker) in OUTCOME_STYLES.items():
            pts = [r for r in mine if r["outcome"] == o]
            if pts:
                ax.scatter([keys.index((r["set"], r["theta_deg"])) for r in pts],
                           [ratios.index(r["H_over_hstop"]) for r in pts],
                           c=colour, marker=marker,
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
