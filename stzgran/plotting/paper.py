"""Figures of ``stzgran paper``: one function per statement, ``plot_x(statement) -> Figure``.

Each function reads the statement's table (the same numbers as its CSV) and ``data``, and
draws the title and caption the study computed (``statement.figure``, a
:class:`~stzgran.plotting.figures.FigureText`); it states no result of its own. The style
(units on axes, distinct series, error bars, bounded legends) is docs/figures.md's.
Units: ρg = 1, ρ = 1 (g = 1), lengths in the unit of ℓ, angles in degrees.
"""

from __future__ import annotations

import numpy as np

from stzgran.plotting.figures import (LEGEND_SIZE, agg_pyplot, draw_text, plain_log_ticks,
                                spaced)

#: Markers and line styles cycled together with the colours, so that two series never
#: share colour and style (docs/figures.md).
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
STYLES = ("-", "--", "-.", ":")


def _series(k: int) -> dict:
    """Colour, marker and line style of the k-th series: all three change with k."""
    return {"color": f"C{k % 10}", "marker": MARKERS[k % len(MARKERS)],
            "ls": STYLES[k % len(STYLES)]}


def _col(statement, name):
    return np.asarray(statement.table[name])


def _finish(fig, statement):
    """Draw the statement's title and caption, then lay out (tight_layout makes room
    for the title)."""
    draw_text(fig, statement.figure)
    fig.tight_layout()
    return fig


def plot_coulomb(statement):
    """ε̇(t) and T(t) of the uniform cell just above and below Φ (log-log)."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    side, margin = _col(statement, "side"), _col(statement, "margin_deg")
    t = _col(statement, "t")
    k = 0
    for m in sorted(set(margin.tolist()), reverse=True):
        for s, style in (("above", "-"), ("below", "--")):
            sel = (side == s) & (margin == m) & (t > 0)
            label = f"θ = Φ {'+' if s == 'above' else '−'} {m:g}°"
            colour = f"C{k % 10}"
            k += 1
            for ax, name in zip(axes, ("strain_rate", "T")):
                ax.loglog(t[sel], np.abs(_col(statement, name)[sel]), ls=style,
                          color=colour, label=label)
    axes[0].set_ylabel("|ε̇| (σ = 1 units)")
    axes[1].set_ylabel("T (σ = 1 units)")
    for ax in axes:
        ax.set_xlabel("time t (ε0 = E0 = α = 1 units)")
        ax.grid(True, which="major", alpha=0.25)
    axes[1].legend(fontsize=LEGEND_SIZE)
    return _finish(fig, statement)


def plot_bagnold(statement):
    """Steady ε̇ and T against σ (log-log), with the fitted power laws."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    theta, sigma = _col(statement, "theta_deg"), _col(statement, "sigma")
    for k, (th, (fit_rate, fit_T)) in enumerate(statement.data["fits"].items()):
        sel = theta == th
        s = sigma[sel]
        grid = np.geomspace(s.min(), s.max(), 50)
        st = _series(k)
        for ax, name, fit in ((axes[0], "strain_rate", fit_rate), (axes[1], "T", fit_T)):
            ax.loglog(s, _col(statement, name)[sel], st["marker"], ms=5, mfc="none",
                      color=st["color"])
            ax.loglog(grid, fit.prefactor * grid ** fit.exponent, ls=st["ls"],
                      color=st["color"],
                      label=f"θ = {th:g}°: fitted exponent {fit.exponent:.8f}")
    axes[0].set_ylabel("steady ε̇")
    axes[1].set_ylabel("steady T")
    for ax in axes:
        ax.set_xlabel("shear stress σ (ρg = 1 units)")
        ax.legend(fontsize=LEGEND_SIZE)
        ax.grid(True, which="major", alpha=0.25)
    return _finish(fig, statement)


def plot_thick_layer(statement):
    """T against depth, u/u(H) against the paper's shape, u(H) and its local exponent."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.4))
    axes = axes.ravel()
    H, y = _col(statement, "H"), _col(statement, "y")
    heights = np.array(sorted(set(H.tolist())))
    for k, h in enumerate(heights):
        sel = H == h
        st = _series(k)
        depth = (h - y[sel]) / h
        every = max(1, sel.sum() // 12)  # a few markers per curve tell coinciding lines apart
        axes[0].plot(depth, _col(statement, "T")[sel] / h, ls=st["ls"], color=st["color"],
                     marker=st["marker"], markevery=every, ms=4, mfc="none",
                     label=f"H = {h:g}")
        u = _col(statement, "u")[sel]
        axes[1].plot(_col(statement, "y_over_H")[sel], u / u[-1], ls=st["ls"],
                     color=st["color"], marker=st["marker"], markevery=every, ms=4,
                     mfc="none", label=f"H = {h:g}")
    sel = H == heights.max()
    axes[1].plot(_col(statement, "y_over_H")[sel], _col(statement, "u_shape_reference")[sel],
                 color="k", lw=3, alpha=0.3, label="claim: 1 − (1 − y/H)$^{3/2}$")
    tops = np.array([_col(statement, "u")[H == h][-1] for h in heights])
    axes[2].loglog(heights, tops, "o", color="C0", label="u(H), nonlocal solutions")
    axes[2].loglog(heights, tops[-1] * (heights / heights[-1]) ** 1.5, color="k", lw=3,
                   alpha=0.3, label="claim: ∝ H$^{3/2}$ (through the largest H)")
    plain_log_ticks(axes[2].xaxis, spaced(heights))
    mid, e = statement.data["mid_heights"], statement.data["local_exponents"]
    axes[3].semilogx(mid, e, "o-", color="C0", label="d ln u(H)/d ln H between successive H")
    # Two horizontal lines that may lie within a line width of each other: a wide grey
    # band for the claim, a thin dashed red line on top for the extrapolation.
    axes[3].axhline(1.5, color="k", lw=4, alpha=0.25, label="claim: 3/2")
    axes[3].axhline(statement.data["e_inf"], color="C3", ls="--", lw=1.2,
                    label=f"extrapolated to H → ∞: {statement.data['e_inf']:.5f}")
    plain_log_ticks(axes[3].xaxis, spaced(np.round(mid, 1)))
    axes[0].set_xlabel("depth (H − y)/H")
    axes[0].set_ylabel("T/H (ρg = 1 units)")
    axes[1].set_xlabel("y/H")
    axes[1].set_ylabel("u/u(H)")
    axes[2].set_xlabel("H (unit of ℓ)")
    axes[2].set_ylabel(f"u(H) ({_units(statement)})")
    axes[3].set_xlabel("H (unit of ℓ)")
    axes[3].set_ylabel("local exponent of u(H)")
    for ax in axes:
        ax.legend(fontsize=LEGEND_SIZE)
        ax.grid(True, which="major", alpha=0.25)
    return _finish(fig, statement)


def _units(statement) -> str:
    """The unit system of velocities: ρg = 1 and the run's E0, α."""
    p = statement.data["params"]
    return f"ρg = 1, E0 = {p.E0:g}, α = {p.alpha:g}"


def plot_fig1d(statement):
    """H_stop(θ): numerical curve with the run's parameters, the fit, the table."""
    plt = agg_pyplot()
    fig, ax = plt.subplots(figsize=(6.6, 5.0))
    theta = _col(statement, "theta_deg")
    d = statement.data
    p, f = d["params"], d["fitted"]
    who = d["which"].replace("the ", "")
    ax.semilogy(theta, _col(statement, "hstop_paper_linear"), "-", color="C0",
                label=f"STZ, {who} γ = {p.gamma:g}, μ = {p.mu:g}, ℓ = {p.ell:g} "
                      "(linear method)")
    ax.semilogy(theta, _col(statement, "hstop_fit"), "--", color="C2",
                label=f"STZ fit γ = {f.gamma:.4g}, μ = {f.mu:.3g}, ℓ = {f.ell:.3g} "
                      f"(RMS {d['fit'].rms:.3g})")
    data = _col(statement, "hstop_table")
    keep = np.isfinite(data)
    label = d["table_label"].replace(" (", "\n(")
    ax.semilogy(theta[keep], data[keep], "o", mfc="none", color="C3", label=label)
    ax.axvline(d["phi"], color="C0", ls=":", lw=1, label=f"Φ = {d['phi']:.2f}° ({who})")
    ax.axvline(d["phi_fit"], color="C2", ls="-.", lw=1, label=f"Φ = {d['phi_fit']:.2f}° (fit)")
    ax.set_xlabel("θ (degrees)")
    ax.set_ylabel("H_stop (unit of ℓ: bead diameters)")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=LEGEND_SIZE)
    return _finish(fig, statement)


def plot_fig1_profiles(statement):
    """Fig. 1(a–c): Δ, T and u against y/H, one curve per H, features marked."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.0))
    H = _col(statement, "H")
    d = statement.data
    for k, h in enumerate(sorted(set(H.tolist()))):
        sel = H == h
        st = _series(k)
        x = _col(statement, "y_over_H")[sel]
        for ax, name in zip(axes, ("Delta", "T", "u")):
            ax.plot(x, _col(statement, name)[sel], ls=st["ls"], color=st["color"], lw=1.3,
                    label=f"H = {h:g}")
        bump = d["features"][h]["bump"]
        if bump:
            axes[0].plot(bump["y"] / h, bump["Delta"], "o", color="k", ms=6, mfc="none",
                         mew=1.5)
    axes[0].axhline(d["bulk_value"], color="0.4", lw=0.8, ls="--",
                    label="1/(γζ) (local value)")
    axes[0].plot([], [], "o", color="k", ms=6, mfc="none", mew=1.5, label="bump (detected)")
    for ax, name, tag in zip(axes, ("Δ", f"T ({_units(statement)})",
                                    f"u ({_units(statement)})"),
                             ("a", "b", "c")):
        ax.set_xlabel("y/H")
        ax.set_ylabel(name)
        ax.set_title(f"({tag})", fontsize=9, loc="left")
        ax.grid(True, alpha=0.25)
    axes[0].legend(fontsize=LEGEND_SIZE)
    return _finish(fig, statement)


def plot_hstop_independence(statement):
    """H_stop against (E0, α) at each angle (relative to exact), and ū at 1.5 H_stop.

    The (E0, α) sets are categories without an order: markers, not lines.
    """
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.0))
    theta = _col(statement, "theta_deg")
    E0, alpha = _col(statement, "E0"), _col(statement, "alpha")
    rel = _col(statement, "rel_diff_exact")
    est = _col(statement, "rel_error_estimate")
    # One explicit scale factor in the axis label instead of matplotlib's detached offset.
    top = float(np.max(np.abs(np.concatenate([rel, est])))) or 1.0
    scale = 10.0 ** np.floor(np.log10(top))
    thetas = sorted(set(theta.tolist()))
    width = 0.6 / max(1, len(thetas))
    first = theta == thetas[0]
    labels = [f"({e:g}, {a:g})" for e, a in zip(E0[first], alpha[first])]
    for k, th in enumerate(thetas):
        sel = theta == th
        st = _series(k)
        x = np.arange(sel.sum()) + (k - (len(thetas) - 1) / 2) * width
        spread = float(np.max(rel[sel]) - np.min(rel[sel]))
        axes[0].errorbar(x, rel[sel] / scale, yerr=est[sel] / scale, fmt=st["marker"],
                         color=st["color"], ms=5, capsize=3, ls="none",
                         label=f"θ = {th:g}°: spread {spread:.2g}")
        axes[1].semilogy(x, _col(statement, "ubar_at_1p5_hstop")[sel], st["marker"],
                         color=st["color"], ms=6, ls="none", label=f"θ = {th:g}°")
    axes[0].axhline(0.0, color="0.5", lw=0.8)
    for ax in axes:
        ax.set_xticks(np.arange(first.sum()))
        ax.set_xticklabels(labels, fontsize=LEGEND_SIZE, rotation=30)
        ax.set_xlabel("(E0, α)")
        ax.legend(fontsize=LEGEND_SIZE)
        ax.grid(True, axis="y", alpha=0.25)
    axes[0].set_ylabel(f"(H_stop/H_stop,exact − 1) / {scale:.0e}")
    axes[1].set_ylabel("ū at H = 1.5 H_stop (ρg = 1 units)")
    return _finish(fig, statement)


def plot_flow_rule(statement):
    """ū/√(gH) against H/H_stop(θ), one colour per angle, with β H/H_stop; per-angle β."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    theta, x = _col(statement, "theta_deg"), _col(statement, "H_over_hstop")
    y = _col(statement, "ubar_over_sqrt_gH")
    fit = statement.data["fit"]
    beta_p = statement.data["beta_pouliquen"]
    for k, th in enumerate(fit.thetas):
        sel = theta == th
        st = _series(k)
        axes[0].loglog(x[sel], y[sel], marker=st["marker"], ls="none", ms=5,
                       color=st["color"], mfc="none", label=f"θ = {th:g}°")
    grid = np.geomspace(x.min(), x.max(), 50)
    axes[0].loglog(grid, fit.beta * grid, "k--",
                   label=f"β H/H_stop, β = {fit.beta:.4f} ± {fit.beta_se:.4f}\n"
                         f"(RMS scatter {100 * fit.relative_scatter:.0f} %)")
    axes[0].loglog(grid, beta_p * grid, "k:", label=f"Pouliquen, β = {beta_p:g} (glass beads)")
    plain_log_ticks(axes[0].xaxis, spaced(x))
    axes[0].set_xlabel("H/H_stop(θ)")
    axes[0].set_ylabel("ū/√(gH)  (g = 1)")
    axes[0].legend(fontsize=LEGEND_SIZE, ncol=2 if len(fit.thetas) > 4 else 1)
    axes[1].plot(fit.thetas, fit.beta_by_theta, "o-", color="C0",
                 label="β_θ fitted at each angle")
    axes[1].plot(fit.thetas, statement.data["thick"], "s--", color="C1",
                 label="thick-layer limit (4/5)(E0K)$^{3/2}$√(sinθ/α) H_stop")
    axes[1].axhline(fit.beta, color="k", ls="-.", lw=0.8, label="β, all flows")
    axes[1].set_xlabel("θ (degrees)")
    axes[1].set_ylabel("β")
    axes[1].legend(fontsize=LEGEND_SIZE)
    for ax in axes:
        ax.grid(True, which="major", alpha=0.25)
    return _finish(fig, statement)


def plot_velocity_scale(statement):
    """ū against E0 (α fixed) and against α (E0 fixed), log-log, at each point."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.0))
    theta, H, series = _col(statement, "theta_deg"), _col(statement, "H"), \
        _col(statement, "series")
    u = _col(statement, "ubar")
    exps = statement.data["exponents"]
    for ax, name in ((axes[0], "E0"), (axes[1], "alpha")):
        for k, th in enumerate(sorted(set(theta.tolist()))):
            sel = (theta == th) & (series == name)
            st = _series(k)
            ax.loglog(_col(statement, name)[sel], u[sel], marker=st["marker"], ls=st["ls"],
                      color=st["color"],
                      label=f"θ = {th:g}°, H = {H[sel][0]:.3g}: slope {exps[name][k]:.6f}")
        plain_log_ticks(ax.xaxis, spaced(_col(statement, name)[series == name]))
    axes[0].set_xlabel("E0 (α fixed)")
    axes[1].set_xlabel("α (E0 fixed)")
    for ax, slope in zip(axes, ("3/2", "−1/2")):
        ax.set_ylabel("ū (ρg = 1 units)")
        ax.legend(fontsize=LEGEND_SIZE, title=f"claimed slope {slope}",
                  title_fontsize=LEGEND_SIZE)
        ax.grid(True, which="major", alpha=0.25)
    return _finish(fig, statement)
