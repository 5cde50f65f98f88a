"""Figures of ``stzgran paper``: :data:`PLOTS` maps a statement key to ``plot(columns, text,
**arrays) -> Figure``, drawing its table (name → array, shape (n,)), arrays and FigureText."""

import numpy as np

from stzgran.plotting.figures import (LEGEND_SIZE, agg_pyplot, draw_text, plain_log_ticks,
                                      spaced)

#: Cycled with the colours: two series never share all three.
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
STYLES = ("-", "--", "-.", ":")


def _series(k: int) -> dict:
    return {"color": f"C{k % 10}", "marker": MARKERS[k % len(MARKERS)],
            "ls": STYLES[k % len(STYLES)]}


def _groups(values):  # (k, value, mask, style of series k) per distinct value, sorted
    values = np.asarray(values)
    return [(k, v, values == v, _series(k)) for k, v in enumerate(sorted(set(values.tolist())))]


def _figure(ncols, size, nrows=1):
    fig, axes = agg_pyplot().subplots(nrows, ncols, figsize=size)
    return fig, np.ravel(axes)


def _finish(fig, axes, text, xlabels, ylabels, legends=None, loc="best"):
    # Labels, grids, legends on ``legends`` (default: every axis), title, caption, layout.
    for ax, xlabel, ylabel in zip(axes, xlabels, ylabels):
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(True, which="major", alpha=0.25)
    for ax in axes if legends is None else legends:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=LEGEND_SIZE, loc=loc)
    draw_text(fig, text)
    fig.tight_layout()
    return fig


def _units(params) -> str:
    return f"ρg = 1, E0 = {params.E0:g}, α = {params.alpha:g}"


def plot_coulomb(columns, text):
    """|ε̇|(t) and T(t) of the uniform cell above (solid) and below (dashed) Φ, log-log."""
    fig, axes = _figure(2, (9, 3.8))
    side, t = columns["side"], columns["t"]
    for k, m, at, _ in _groups(columns["margin_deg"]):
        for s, ls in (("above", "-"), ("below", "--")):
            sel = at & (side == s) & (t > 0)
            for ax, name in zip(axes, ("strain_rate", "T")):
                ax.loglog(t[sel], np.abs(columns[name][sel]), ls=ls, color=f"C{k % 10}",
                          label=f"θ = Φ {'+' if s == 'above' else '−'} {m:g}°")
    return _finish(fig, axes, text, ["time t (ε0 = E0 = α = 1 units)"] * 2,
                   ["|ε̇| (σ = 1 units)", "T (σ = 1 units)"], legends=axes[1:])


def plot_bagnold(columns, text, *, fit_thetas, fits):
    """Steady ε̇, T against σ (log-log), ``fits`` ({"rate", "T"}: a PowerLawFit per angle)."""
    fig, axes = _figure(2, (9, 3.8))
    theta, sigma = columns["theta_deg"], columns["sigma"]
    for k, th in enumerate(fit_thetas):
        s, st = sigma[theta == th], _series(k)
        grid = np.geomspace(s.min(), s.max(), 50)
        for ax, name, fit in zip(axes, ("strain_rate", "T"), (fits["rate"][k], fits["T"][k])):
            ax.loglog(s, columns[name][theta == th], st["marker"], mfc="none", color=st["color"])
            ax.loglog(grid, fit.prefactor * grid ** fit.exponent, ls=st["ls"], color=st["color"],
                      label=f"θ = {th:g}°: fitted exponent {fit.exponent:.8f}")
    return _finish(fig, axes, text, ["shear stress σ (ρg = 1 units)"] * 2,
                   ["steady ε̇", "steady T"])


def plot_thick_layer(columns, text, *, mid_heights, local_exponents, e_inf, params):
    """T/H, u/u(H), u(H) and u(H)'s local exponents at ``mid_heights`` (shape (m,))."""
    fig, axes = _figure(2, (10, 7.4), nrows=2)
    H, y, u = columns["H"], columns["y"], columns["u"]
    heights = np.unique(H)
    for _, h, sel, style in _groups(H):
        st = dict(style, markevery=max(1, sel.sum() // 12), ms=4, mfc="none", label=f"H = {h:g}")
        axes[0].plot((h - y[sel]) / h, columns["T"][sel] / h, **st)
        axes[1].plot(y[sel] / h, u[sel] / u[sel][-1], **st)
    top = H == heights[-1]
    axes[1].plot(y[top] / heights[-1], columns["u_shape_reference"][top],
                 color="k", lw=3, alpha=0.3, label="claim: 1 − (1 − y/H)$^{3/2}$")
    tops = np.array([u[H == h][-1] for h in heights])
    axes[2].loglog(heights, tops, "o", label="u(H), nonlocal solutions")
    axes[2].loglog(heights, tops[-1] * (heights / heights[-1]) ** 1.5, color="k", lw=3,
                   alpha=0.3, label="claim: ∝ H$^{3/2}$ (through the largest H)")
    plain_log_ticks(axes[2].xaxis, spaced(heights))
    axes[3].semilogx(mid_heights, local_exponents, "o-", label="d ln u(H)/d ln H")
    # A wide grey claim under a thin extrapolation: they may lie a line width apart.
    axes[3].axhline(1.5, color="k", lw=4, alpha=0.25, label="claim: 3/2")
    axes[3].axhline(e_inf, color="C3", ls="--", label=f"extrapolated to H → ∞: {e_inf:.5f}")
    plain_log_ticks(axes[3].xaxis, spaced(np.round(mid_heights, 1)))
    return _finish(fig, axes, text, ("depth (H − y)/H", "y/H", "H (unit of ℓ)", "H (unit of ℓ)"),
                   ("T/H (ρg = 1 units)", "u/u(H)", f"u(H) ({_units(params)})",
                    "local exponent of u(H)"))


def plot_fig1_profiles(columns, text, *, bumps, bulk_value, params):
    """Fig. 1(a–c): Δ, T, u against y/H per H; rings at ``bumps`` (H → {"y", "Delta", …})."""
    fig, axes = _figure(3, (12, 4.0))
    x = columns["y_over_H"]
    for _, h, sel, st in _groups(columns["H"]):
        for ax, name in zip(axes, ("Delta", "T", "u")):
            ax.plot(x[sel], columns[name][sel], ls=st["ls"], color=st["color"], lw=1.3,
                    label=f"H = {h:g}")
    axes[0].plot([b["y"] / h for h, b in bumps.items()], [b["Delta"] for b in bumps.values()],
                 "o", color="k", ms=6, mfc="none", mew=1.5, label="bump (detected)")
    axes[0].axhline(bulk_value, color="0.4", lw=0.8, ls="--", label="1/(γζ) (local value)")
    for ax, tag in zip(axes, "abc"):
        ax.set_title(f"({tag})", fontsize=9, loc="left")
    return _finish(fig, axes, text, ["y/H"] * 3,
                   ["Δ", f"T ({_units(params)})", f"u ({_units(params)})"],
                   legends=axes[:1])


def plot_fig1d_hstop(columns, text, *, params, fit_label, phi, phi_fit, table_label, which):
    """H_stop(θ) of the run, of the fit (95 % band), of the table (NaN: no point), and Φ."""
    fig, axes = _figure(1, (6.6, 5.0))
    ax, data = axes[0], columns["hstop_table"]
    theta = columns["theta_deg"]
    who = which.replace("the ", "")
    ax.semilogy(theta, columns["hstop_paper_linear"], "-", color="C0",
                label=f"STZ, {who} γ = {params.gamma:g}, μ = {params.mu:g}, ℓ = {params.ell:g} "
                "(linear method)")
    ax.semilogy(theta, columns["hstop_fit"], "--", color="C2", label=fit_label)
    ax.fill_between(theta, columns["hstop_fit_lo95"], columns["hstop_fit_hi95"], color="C2",
                    alpha=0.2, lw=0, label="95 % band of the fit")
    keep = np.isfinite(data)
    ax.semilogy(theta[keep], data[keep], "o", mfc="none", color="C3",
                label=table_label.replace(" (", "\n("))
    ax.axvline(phi, color="C0", ls=":", lw=1, label=f"Φ = {phi:.2f}° ({who})")
    ax.axvline(phi_fit, color="C2", ls="-.", lw=1, label=f"Φ = {phi_fit:.2f}° (fit)")
    # The curve spans about one decade: label 1, 2, 5 of each.
    plain_log_ticks(ax.yaxis, [k * 10.0 ** e for e in range(-3, 5) for k in (1, 2, 5)])
    ax.set_ylim(0.5 * min(np.nanmin(columns["hstop_paper_linear"]), data[keep].min()),
                2.0 * data[keep].max())
    return _finish(fig, axes, text, ["θ (degrees)"], ["H_stop (unit of ℓ: bead diameters)"],
                   loc="upper right")


def plot_hstop_independence(columns, text):
    """H_stop/H_exact − 1 (bars: the estimate) and ū(1.5 H_stop) per (E0, α) set and angle."""
    fig, axes = _figure(2, (10, 4.0))
    rel, est = columns["rel_diff_exact"], columns["rel_error_estimate"]
    # A scale factor in the label, not matplotlib's detached offset.
    scale = 10.0 ** np.floor(np.log10(float(np.max(np.abs(np.r_[rel, est]))) or 1.0))
    groups = _groups(columns["theta_deg"])
    first = groups[0][2]
    labels = [f"({e:g}, {a:g})" for e, a in zip(columns["E0"][first], columns["alpha"][first])]
    width = 0.6 / len(groups)
    for k, th, sel, st in groups:
        x = np.arange(sel.sum()) + (k - (len(groups) - 1) / 2) * width
        axes[0].errorbar(x, rel[sel] / scale, yerr=est[sel] / scale, fmt=st["marker"],
                         color=st["color"], capsize=3, ls="none",
                         label=f"θ = {th:g}°: spread {np.ptp(rel[sel]):.2g}")
        axes[1].semilogy(x, columns["ubar_at_1p5_hstop"][sel], st["marker"], color=st["color"],
                         ls="none", label=f"θ = {th:g}°")
    axes[0].axhline(0.0, color="0.5", lw=0.8)
    for ax in axes:
        ax.set_xticks(np.arange(first.sum()), labels, fontsize=LEGEND_SIZE, rotation=30)
    return _finish(fig, axes, text, ["(E0, α)"] * 2, [f"(H_stop/H_stop,exact − 1) / {scale:.0e}",
                                                      "ū at H = 1.5 H_stop (ρg = 1 units)"])


def plot_flow_rule(columns, text, *, fit, thick, beta_pouliquen):
    """ū/√(gH) against H/H_stop(θ) with ``fit`` (a FlowRuleFit); β per angle and ``thick``."""
    fig, axes = _figure(2, (10, 4.2))
    x, y = columns["H_over_hstop"], columns["ubar_over_sqrt_gH"]
    for _, th, sel, st in _groups(columns["theta_deg"]):
        axes[0].loglog(x[sel], y[sel], st["marker"], color=st["color"], mfc="none",
                       label=f"θ = {th:g}°")
    grid = np.geomspace(x.min(), x.max(), 50)
    axes[0].loglog(grid, fit.beta * grid, "k--", label=f"β H/H_stop, β = {fit.beta:.4f} ± "
                   f"{fit.beta_se:.4f}\n(RMS scatter {100 * fit.relative_scatter:.0f} %)")
    axes[0].loglog(grid, beta_pouliquen * grid, "k:",
                   label=f"Pouliquen, β = {beta_pouliquen:g} (glass beads)")
    plain_log_ticks(axes[0].xaxis, spaced(x))
    axes[1].plot(fit.thetas, fit.beta_by_theta, "o-", label="β_θ fitted at each angle")
    axes[1].plot(fit.thetas, thick, "s--",
                 label="thick-layer limit (4/5)(E0K)$^{3/2}$√(sinθ/α) H_stop")
    axes[1].axhline(fit.beta, color="k", ls="-.", lw=0.8, label="β, all flows")
    return _finish(fig, axes, text, ["H/H_stop(θ)", "θ (degrees)"], ["ū/√(gH)  (g = 1)", "β"])


def plot_velocity_scale(columns, text, *, exponents):
    """ū against E0 and α, log-log, a series per angle with its slope."""
    fig, axes = _figure(2, (10, 4.8))
    series, H, u = columns["series"], columns["H"], columns["ubar"]
    for ax, name, claim in zip(axes, ("E0", "alpha"), ("3/2", "−1/2")):
        for k, th, at, st in _groups(columns["theta_deg"]):
            sel = at & (series == name)
            ax.loglog(columns[name][sel], u[sel], **st,
                      label=f"θ = {th:g}°, H = {H[sel][0]:.3g}: slope {exponents[name][k]:.6f}")
        plain_log_ticks(ax.xaxis, spaced(columns[name][series == name]))
        # Under the panel: inside, it covered the steepest angle's line.
        ax.legend(fontsize=LEGEND_SIZE, title=f"claimed slope {claim}", loc="upper center",
                  title_fontsize=LEGEND_SIZE, bbox_to_anchor=(0.5, -0.17), frameon=False)
    return _finish(fig, axes, text, ["E0 (α fixed)", "α (E0 fixed)"], ["ū (ρg = 1 units)"] * 2,
                   legends=())


#: Plot functions by statement key: ``plot_<key>``.
PLOTS = {name[5:]: f for name, f in list(globals().items()) if name.startswith("plot_")}
