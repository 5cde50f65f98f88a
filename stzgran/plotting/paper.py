"""Figures of ``stzgran paper``: one function per statement, drawing what it is handed.

Each ``plot_x(columns, text, **arrays) -> Figure`` draws the arrays and text handed to it
and nothing else: ``columns`` (the statement's table, the same numbers as its CSV, name →
array of shape (n,)), keyword arrays and numbers the study computed for the figure, and
``text``, the title and caption (a :class:`~stzgran.plotting.figures.FigureText`). It
states no result of its own and reads no study object. :func:`draw` picks the function
by name (:data:`PLOTS`). The style (units on axes, distinct series, error bars, bounded
legends) is docs/figures.md's.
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


def _col(columns, name):
    return np.asarray(columns[name])


def _finish(fig, text):
    """Draw the title and caption, then lay out (tight_layout makes room for the title)."""
    draw_text(fig, text)
    fig.tight_layout()
    return fig


def _units(E0: float, alpha: float) -> str:
    """The unit system of velocities: ρg = 1 and the run's E0, α."""
    return f"ρg = 1, E0 = {E0:g}, α = {alpha:g}"


def plot_coulomb(columns, text):
    """ε̇(t) and T(t) of the uniform cell just above and below Φ (log-log).

    ``columns``: side ("above"/"below"), margin_deg, t, strain_rate, T (one row per
    output time of each run).
    """
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    side, margin = _col(columns, "side"), _col(columns, "margin_deg")
    t = _col(columns, "t")
    k = 0
    for m in sorted(set(margin.tolist()), reverse=True):
        for s, style in (("above", "-"), ("below", "--")):
            sel = (side == s) & (margin == m) & (t > 0)
            label = f"θ = Φ {'+' if s == 'above' else '−'} {m:g}°"
            colour = f"C{k % 10}"
            k += 1
            for ax, name in zip(axes, ("strain_rate", "T")):
                ax.loglog(t[sel], np.abs(_col(columns, name)[sel]), ls=style,
                          color=colour, label=label)
    axes[0].set_ylabel("|ε̇| (σ = 1 units)")
    axes[1].set_ylabel("T (σ = 1 units)")
    for ax in axes:
        ax.set_xlabel("time t (ε0 = E0 = α = 1 units)")
        ax.grid(True, which="major", alpha=0.25)
    axes[1].legend(fontsize=LEGEND_SIZE)
    return _finish(fig, text)


def plot_bagnold(columns, text, *, fit_thetas, rate_prefactors, rate_exponents,
                 T_prefactors, T_exponents):
    """Steady ε̇ and T against σ (log-log), with the fitted power laws.

    ``columns``: theta_deg, sigma, strain_rate, T (one row per run). Per angle of
    ``fit_thetas`` (degrees, shape (m,)): the power laws ε̇ = a σ^b and T = a σ^b fitted
    there (prefactors and exponents, shape (m,) each).
    """
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    theta, sigma = _col(columns, "theta_deg"), _col(columns, "sigma")
    for k, th in enumerate(fit_thetas):
        sel = theta == th
        s = sigma[sel]
        grid = np.geomspace(s.min(), s.max(), 50)
        st = _series(k)
        for ax, name, prefactor, exponent in (
                (axes[0], "strain_rate", rate_prefactors[k], rate_exponents[k]),
                (axes[1], "T", T_prefactors[k], T_exponents[k])):
            ax.loglog(s, _col(columns, name)[sel], st["marker"], ms=5, mfc="none",
                      color=st["color"])
            ax.loglog(grid, prefactor * grid ** exponent, ls=st["ls"],
                      color=st["color"],
                      label=f"θ = {th:g}°: fitted exponent {exponent:.8f}")
    axes[0].set_ylabel("steady ε̇")
    axes[1].set_ylabel("steady T")
    for ax in axes:
        ax.set_xlabel("shear stress σ (ρg = 1 units)")
        ax.legend(fontsize=LEGEND_SIZE)
        ax.grid(True, which="major", alpha=0.25)
    return _finish(fig, text)


def plot_thick_layer(columns, text, *, mid_heights, local_exponents, e_inf, E0, alpha):
    """T against depth, u/u(H) against the paper's shape, u(H) and its local exponent.

    ``columns``: H, y, y_over_H, T, u, u_shape_reference (one row per node of each
    height). ``local_exponents`` (shape (m,)): d ln u(H)/d ln H between successive
    heights, at ``mid_heights`` (their geometric means); ``e_inf``: their extrapolation to
    H → ∞; E0, α: the run's velocity scale, named in the axis labels.
    """
    plt = agg_pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.4))
    axes = axes.ravel()
    H, y = _col(columns, "H"), _col(columns, "y")
    heights = np.array(sorted(set(H.tolist())))
    for k, h in enumerate(heights):
        sel = H == h
        st = _series(k)
        depth = (h - y[sel]) / h
        every = max(1, sel.sum() // 12)  # a few markers per curve tell coinciding lines apart
        axes[0].plot(depth, _col(columns, "T")[sel] / h, ls=st["ls"], color=st["color"],
                     marker=st["marker"], markevery=every, ms=4, mfc="none",
                     label=f"H = {h:g}")
        u = _col(columns, "u")[sel]
        axes[1].plot(_col(columns, "y_over_H")[sel], u / u[-1], ls=st["ls"],
                     color=st["color"], marker=st["marker"], markevery=every, ms=4,
                     mfc="none", label=f"H = {h:g}")
    sel = H == heights.max()
    axes[1].plot(_col(columns, "y_over_H")[sel], _col(columns, "u_shape_reference")[sel],
                 color="k", lw=3, alpha=0.3, label="claim: 1 − (1 − y/H)$^{3/2}$")
    tops = np.array([_col(columns, "u")[H == h][-1] for h in heights])
    axes[2].loglog(heights, tops, "o", color="C0", label="u(H), nonlocal solutions")
    axes[2].loglog(heights, tops[-1] * (heights / heights[-1]) ** 1.5, color="k", lw=3,
                   alpha=0.3, label="claim: ∝ H$^{3/2}$ (through the largest H)")
    plain_log_ticks(axes[2].xaxis, spaced(heights))
    mid, e = mid_heights, local_exponents
    axes[3].semilogx(mid, e, "o-", color="C0", label="d ln u(H)/d ln H between successive H")
    # Two horizontal lines that may lie within a line width of each other: a wide grey
    # band for the claim, a thin dashed red line on top for the extrapolation.
    axes[3].axhline(1.5, color="k", lw=4, alpha=0.25, label="claim: 3/2")
    axes[3].axhline(e_inf, color="C3", ls="--", lw=1.2,
                    label=f"extrapolated to H → ∞: {e_inf:.5f}")
    plain_log_ticks(axes[3].xaxis, spaced(np.round(mid, 1)))
    axes[0].set_xlabel("depth (H − y)/H")
    axes[0].set_ylabel("T/H (ρg = 1 units)")
    axes[1].set_xlabel("y/H")
    axes[1].set_ylabel("u/u(H)")
    axes[2].set_xlabel("H (unit of ℓ)")
    axes[2].set_ylabel(f"u(H) ({_units(E0, alpha)})")
    axes[3].set_xlabel("H (unit of ℓ)")
    axes[3].set_ylabel("local exponent of u(H)")
    for ax in axes:
        ax.legend(fontsize=LEGEND_SIZE)
        ax.grid(True, which="major", alpha=0.25)
    return _finish(fig, text)


def plot_fig1d(columns, text, *, gamma, mu, ell, fit_gamma, fit_mu, fit_ell, fit_rms, phi,
               phi_fit, table_label, which):
    """H_stop(θ): numerical curve with the run's parameters, the fit, the table.

    ``columns``: theta_deg, hstop_paper_linear, hstop_fit, hstop_table (NaN where the
    table has no point). (γ, μ, ℓ): the run's; ``fit_*``: the refitted ones and the fit's
    RMS of ln(H/H_data); ``phi``, ``phi_fit``: their Coulomb angles (degrees);
    ``table_label``: the table's name; ``which``: "the paper's" or "the given"
    (parameters).
    """
    plt = agg_pyplot()
    fig, ax = plt.subplots(figsize=(6.6, 5.0))
    theta = _col(columns, "theta_deg")
    who = which.replace("the ", "")
    ax.semilogy(theta, _col(columns, "hstop_paper_linear"), "-", color="C0",
                label=f"STZ, {who} γ = {gamma:g}, μ = {mu:g}, ℓ = {ell:g} "
                      "(linear method)")
    ax.semilogy(theta, _col(columns, "hstop_fit"), "--", color="C2",
                label=f"STZ fit γ = {fit_gamma:.4g}, μ = {fit_mu:.3g}, ℓ = {fit_ell:.3g} "
                      f"(RMS {fit_rms:.3g})")
    data = _col(columns, "hstop_table")
    keep = np.isfinite(data)
    label = table_label.replace(" (", "\n(")
    ax.semilogy(theta[keep], data[keep], "o", mfc="none", color="C3", label=label)
    ax.axvline(phi, color="C0", ls=":", lw=1, label=f"Φ = {phi:.2f}° ({who})")
    ax.axvline(phi_fit, color="C2", ls="-.", lw=1, label=f"Φ = {phi_fit:.2f}° (fit)")
    ax.set_xlabel("θ (degrees)")
    ax.set_ylabel("H_stop (unit of ℓ: bead diameters)")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=LEGEND_SIZE)
    return _finish(fig, text)


def plot_fig1_profiles(columns, text, *, bump_heights, bump_y, bump_Delta, bulk_value, E0,
                       alpha):
    """Fig. 1(a–c): Δ, T and u against y/H, one curve per H, features marked.

    ``columns``: H, y_over_H, Delta, T, u (one row per node of each height). The bumps
    detected: at the heights ``bump_heights`` (shape (m,), a subset of H), the node
    ``bump_y`` and Δ there ``bump_Delta``; ``bulk_value``: the local bulk Δ = 1/(γζ);
    E0, α: the run's velocity scale, named in the axis labels.
    """
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.0))
    H = _col(columns, "H")
    bumps = dict(zip(bump_heights, zip(bump_y, bump_Delta)))
    for k, h in enumerate(sorted(set(H.tolist()))):
        sel = H == h
        st = _series(k)
        x = _col(columns, "y_over_H")[sel]
        for ax, name in zip(axes, ("Delta", "T", "u")):
            ax.plot(x, _col(columns, name)[sel], ls=st["ls"], color=st["color"], lw=1.3,
                    label=f"H = {h:g}")
        if h in bumps:
            yb, Db = bumps[h]
            axes[0].plot(yb / h, Db, "o", color="k", ms=6, mfc="none", mew=1.5)
    axes[0].axhline(bulk_value, color="0.4", lw=0.8, ls="--",
                    label="1/(γζ) (local value)")
    axes[0].plot([], [], "o", color="k", ms=6, mfc="none", mew=1.5, label="bump (detected)")
    for ax, name, tag in zip(axes, ("Δ", f"T ({_units(E0, alpha)})",
                                    f"u ({_units(E0, alpha)})"),
                             ("a", "b", "c")):
        ax.set_xlabel("y/H")
        ax.set_ylabel(name)
        ax.set_title(f"({tag})", fontsize=9, loc="left")
        ax.grid(True, alpha=0.25)
    axes[0].legend(fontsize=LEGEND_SIZE)
    return _finish(fig, text)


def plot_hstop_independence(columns, text):
    """H_stop against (E0, α) at each angle (relative to exact), and ū at 1.5 H_stop.

    ``columns``: theta_deg, E0, alpha, rel_diff_exact, rel_error_estimate,
    ubar_at_1p5_hstop (one row per angle and set). The (E0, α) sets are categories
    without an order: markers, not lines.
    """
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.0))
    theta = _col(columns, "theta_deg")
    E0, alpha = _col(columns, "E0"), _col(columns, "alpha")
    rel = _col(columns, "rel_diff_exact")
    est = _col(columns, "rel_error_estimate")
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
        axes[1].semilogy(x, _col(columns, "ubar_at_1p5_hstop")[sel], st["marker"],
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
    return _finish(fig, text)


def plot_flow_rule(columns, text, *, thetas, beta, beta_se, relative_scatter,
                   beta_by_theta, thick, beta_pouliquen):
    """ū/√(gH) against H/H_stop(θ), one colour per angle, with β H/H_stop; per-angle β.

    ``columns``: theta_deg, H_over_hstop, ubar_over_sqrt_gH (one row per flow). The fit:
    β over all flows, its standard error and the RMS relative scatter about β H/H_stop;
    at each of ``thetas`` (degrees, sorted, shape (m,)) β fitted there
    (``beta_by_theta``) and its thick-layer limit (``thick``); ``beta_pouliquen``:
    Pouliquen's β, drawn for comparison.
    """
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    theta, x = _col(columns, "theta_deg"), _col(columns, "H_over_hstop")
    y = _col(columns, "ubar_over_sqrt_gH")
    beta_p = beta_pouliquen
    for k, th in enumerate(thetas):
        sel = theta == th
        st = _series(k)
        axes[0].loglog(x[sel], y[sel], marker=st["marker"], ls="none", ms=5,
                       color=st["color"], mfc="none", label=f"θ = {th:g}°")
    grid = np.geomspace(x.min(), x.max(), 50)
    axes[0].loglog(grid, beta * grid, "k--",
                   label=f"β H/H_stop, β = {beta:.4f} ± {beta_se:.4f}\n"
                         f"(RMS scatter {100 * relative_scatter:.0f} %)")
    axes[0].loglog(grid, beta_p * grid, "k:", label=f"Pouliquen, β = {beta_p:g} (glass beads)")
    plain_log_ticks(axes[0].xaxis, spaced(x))
    axes[0].set_xlabel("H/H_stop(θ)")
    axes[0].set_ylabel("ū/√(gH)  (g = 1)")
    axes[0].legend(fontsize=LEGEND_SIZE, ncol=2 if len(thetas) > 4 else 1)
    axes[1].plot(thetas, beta_by_theta, "o-", color="C0",
                 label="β_θ fitted at each angle")
    axes[1].plot(thetas, thick, "s--", color="C1",
                 label="thick-layer limit (4/5)(E0K)$^{3/2}$√(sinθ/α) H_stop")
    axes[1].axhline(beta, color="k", ls="-.", lw=0.8, label="β, all flows")
    axes[1].set_xlabel("θ (degrees)")
    axes[1].set_ylabel("β")
    axes[1].legend(fontsize=LEGEND_SIZE)
    for ax in axes:
        ax.grid(True, which="major", alpha=0.25)
    return _finish(fig, text)


def plot_velocity_scale(columns, text, *, exponents_E0, exponents_alpha):
    """ū against E0 (α fixed) and against α (E0 fixed), log-log, at each point.

    ``columns``: series ("E0" or "alpha": which one varies), theta_deg, H, E0, alpha,
    ubar (one row per solve). ``exponents_E0``, ``exponents_alpha`` (shape (m,), one per
    angle, sorted): the fitted exponents of ū in E0 and in α.
    """
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.0))
    theta, H, series = _col(columns, "theta_deg"), _col(columns, "H"), \
        _col(columns, "series")
    u = _col(columns, "ubar")
    exps = {"E0": exponents_E0, "alpha": exponents_alpha}
    for ax, name in ((axes[0], "E0"), (axes[1], "alpha")):
        for k, th in enumerate(sorted(set(theta.tolist()))):
            sel = (theta == th) & (series == name)
            st = _series(k)
            ax.loglog(_col(columns, name)[sel], u[sel], marker=st["marker"], ls=st["ls"],
                      color=st["color"],
                      label=f"θ = {th:g}°, H = {H[sel][0]:.3g}: slope {exps[name][k]:.6f}")
        plain_log_ticks(ax.xaxis, spaced(_col(columns, name)[series == name]))
    axes[0].set_xlabel("E0 (α fixed)")
    axes[1].set_xlabel("α (E0 fixed)")
    for ax, slope in zip(axes, ("3/2", "−1/2")):
        ax.set_ylabel("ū (ρg = 1 units)")
        ax.legend(fontsize=LEGEND_SIZE, title=f"claimed slope {slope}",
                  title_fontsize=LEGEND_SIZE)
        ax.grid(True, which="major", alpha=0.25)
    return _finish(fig, text)


#: Plot functions by the name a figure specification gives.
PLOTS = {"coulomb": plot_coulomb, "bagnold": plot_bagnold, "thick_layer": plot_thick_layer,
         "fig1_profiles": plot_fig1_profiles, "fig1d_hstop": plot_fig1d,
         "hstop_independence": plot_hstop_independence, "flow_rule": plot_flow_rule,
         "velocity_scale": plot_velocity_scale}


def draw(plot: str, text, columns: dict, arrays: dict):
    """Draw the figure ``plot`` (a key of :data:`PLOTS`) and return it.

    Parameters
    ----------
    plot : str
        Which figure.
    text : FigureText
        Its title and caption.
    columns : dict of str → array_like, shape (n,) each
        The table the figure draws (the statement's CSV columns).
    arrays : dict
        The further arrays and numbers the figure's function takes by keyword.
    """
    return PLOTS[plot](columns, text, **arrays)
