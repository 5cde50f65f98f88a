"""Figures of ``stzgran paper``: one function per statement, ``plot_x(statement) -> Figure``.

Each function reads the statement's table (the same numbers as its CSV) and ``data``; it
only draws. matplotlib is imported inside each function with the Agg backend.
"""

from __future__ import annotations

import numpy as np

from stzgran.io.figures import agg_pyplot


def _plain_log_ticks(axis, values):
    """Major ticks at ``values`` written plainly, no minor labels (they overlap on short
    log axes)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    axis.set_major_locator(FixedLocator(values))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def _col(statement, name):
    return np.asarray(statement.table[name])


def plot_coulomb(statement):
    """ε̇(t) and T(t) of the uniform cell just above and below Φ (log-log)."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    side, margin = _col(statement, "side"), _col(statement, "margin_deg")
    t = _col(statement, "t")
    for m in sorted(set(margin.tolist()), reverse=True):
        for s, style in (("above", "-"), ("below", "--")):
            sel = (side == s) & (margin == m) & (t > 0)
            label = f"Φ {'+' if s == 'above' else '−'} {m:g}°"
            for ax, name in zip(axes, ("strain_rate", "T")):
                ax.loglog(t[sel], np.abs(_col(statement, name)[sel]), style, label=label)
    axes[0].set_ylabel("|ε̇|")
    axes[1].set_ylabel("T")
    for ax in axes:
        ax.set_xlabel("t")
    axes[1].legend(fontsize=7)
    fig.suptitle(f"Uniform shear cell from a generic state, Φ = "
                 f"{statement.data['phi_deg']:.4f}°: flow above, algebraic arrest below",
                 fontsize=9)
    fig.tight_layout()
    return fig


def plot_bagnold(statement):
    """Steady ε̇ and T against σ (log-log), with the fitted power laws."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    theta, sigma = _col(statement, "theta_deg"), _col(statement, "sigma")
    for th, (fit_rate, fit_T) in statement.data["fits"].items():
        sel = theta == th
        s = sigma[sel]
        grid = np.geomspace(s.min(), s.max(), 50)
        for ax, name, fit in ((axes[0], "strain_rate", fit_rate), (axes[1], "T", fit_T)):
            line = ax.loglog(s, _col(statement, name)[sel], "o", ms=4)[0]
            ax.loglog(grid, fit.prefactor * grid ** fit.exponent, "-",
                      color=line.get_color(),
                      label=f"θ = {th:g}°: exponent {fit.exponent:.8f}")
    axes[0].set_ylabel("steady ε̇")
    axes[1].set_ylabel("steady T")
    for ax in axes:
        ax.set_xlabel("σ")
        ax.legend(fontsize=7)
    fig.suptitle("Bagnold scaling from integrated steady states (ε̇ ∝ σ^1/2, T ∝ σ)",
                 fontsize=9)
    fig.tight_layout()
    return fig


def plot_thick_layer(statement):
    """T against depth, u/u(H) against the paper's shape, u(H) and its local exponent."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    axes = axes.ravel()
    H, y = _col(statement, "H"), _col(statement, "y")
    heights = np.array(sorted(set(H.tolist())))
    for h in heights:
        sel = H == h
        depth = (h - y[sel]) / h
        axes[0].plot(depth, _col(statement, "T")[sel] / h, label=f"H = {h:g}")
        u = _col(statement, "u")[sel]
        axes[1].plot(_col(statement, "y_over_H")[sel], u / u[-1], label=f"H = {h:g}")
    sel = H == heights.max()
    axes[1].plot(_col(statement, "y_over_H")[sel], _col(statement, "u_shape_reference")[sel],
                 "k:", label="1 − (1 − y/H)$^{3/2}$")
    tops = np.array([_col(statement, "u")[H == h][-1] for h in heights])
    fit = statement.data["fit"]
    axes[2].loglog(heights, tops, "o", label="u(H), nonlocal")
    axes[2].loglog(heights, tops[-1] * (heights / heights[-1]) ** 1.5, "k:",
                   label="∝ H$^{3/2}$ (through the largest H)")
    _plain_log_ticks(axes[2].xaxis, heights)
    mid, e = statement.data["mid_heights"], statement.data["local_exponents"]
    axes[3].semilogx(mid, e, "o-", label="d ln u(H)/d ln H between successive H")
    axes[3].axhline(1.5, color="k", ls=":", label="3/2")
    axes[3].axhline(statement.data["e_inf"], color="C3", ls="--",
                    label=f"extrapolated to H → ∞: {statement.data['e_inf']:.5f}")
    _plain_log_ticks(axes[3].xaxis, np.round(mid, 1))
    axes[0].set_xlabel("depth (H − y)/H")
    axes[0].set_ylabel("T/H")
    axes[1].set_xlabel("y/H")
    axes[1].set_ylabel("u/u(H)")
    axes[2].set_xlabel("H")
    axes[2].set_ylabel("u(H)")
    axes[3].set_xlabel("H")
    axes[3].set_ylabel("local exponent of u(H)")
    for ax in axes:
        ax.legend(fontsize=7)
    fig.suptitle(f"Thick layer at θ = {statement.data['theta_deg']:g}°, nonlocal steady "
                 f"solutions (one-power-law fit over all H: {fit.exponent:.4f})", fontsize=9)
    fig.tight_layout()
    return fig


def plot_fig1d(statement):
    """H_stop(θ): numerical curve with the paper's parameters, the fit, the table."""
    plt = agg_pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    theta = _col(statement, "theta_deg")
    d = statement.data
    p, f = d["params"], d["fitted"]
    ax.semilogy(theta, _col(statement, "hstop_paper_linear"), "-", color="C0",
                label=f"STZ, {d['which'].replace('the ', '')} γ = {p.gamma:g}, μ = {p.mu:g}, "
                      f"ℓ = {p.ell:g} "
                      "(linear method)")
    ax.semilogy(theta, _col(statement, "hstop_fit"), "-", color="C2",
                label=f"STZ fit γ = {f.gamma:.4g}, μ = {f.mu:.3g}, ℓ = {f.ell:.3g} "
                      f"(RMS {d['fit'].rms:.3g})")
    data = _col(statement, "hstop_table")
    keep = np.isfinite(data)
    label = d["table_label"].replace(" (", "\n(")
    ax.semilogy(theta[keep], data[keep], "o", mfc="none", color="C3", label=label)
    ax.axvline(d["phi"], color="C0", ls=":", lw=1,
               label=f"Φ = {d['phi']:.2f}° ({d['which'].replace('the ', '')})")
    ax.axvline(d["phi_fit"], color="C2", ls=":", lw=1, label=f"Φ = {d['phi_fit']:.2f}° (fit)")
    ax.set_xlabel("θ (degrees)")
    ax.set_ylabel("H_stop (bead diameters)")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=7)
    ax.set_title("Fig. 1(d): jamming threshold H_stop(θ)", fontsize=10)
    fig.tight_layout()
    return fig


#: Line styles of Fig. 1 in the paper: H = 5 solid, 10 dashed, 20 dot-dashed, 40 dotted.
_FIG1_STYLES = ("-", "--", "-.", ":")


def plot_fig1_profiles(statement):
    """Fig. 1(a–c): Δ, T and u against y/H, one curve per H, features marked."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    H = _col(statement, "H")
    d = statement.data
    for k, h in enumerate(sorted(set(H.tolist()))):
        sel = H == h
        style = _FIG1_STYLES[k % len(_FIG1_STYLES)]
        x = _col(statement, "y_over_H")[sel]
        for ax, name in zip(axes, ("Delta", "T", "u")):
            ax.plot(x, _col(statement, name)[sel], style, color="k", lw=1.2,
                    label=f"H = {h:g}")
        bump = d["features"][h]["bump"]
        if bump:
            axes[0].plot(bump["y"] / h, bump["Delta"], "o", color="C3", ms=4)
    axes[0].axhline(d["bulk_value"], color="C0", lw=0.8, ls="--",
                    label="1/(γζ) (local value)")
    axes[0].plot([], [], "o", color="C3", ms=4, label="bump (detected)")
    for ax, name, tag in zip(axes, ("Δ", "T", "u"), ("a", "b", "c")):
        ax.set_xlabel("y/H")
        ax.set_ylabel(name)
        ax.set_title(f"({tag})", fontsize=9)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"Fig. 1(a–c): nonlocal steady profiles at θ = {d['theta_deg']:g}°",
                 fontsize=9)
    fig.tight_layout()
    return fig


def plot_hstop_independence(statement):
    """H_stop against (E0, α) at each angle (relative to exact), and ū at 1.5 H_stop."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    theta = _col(statement, "theta_deg")
    E0, alpha = _col(statement, "E0"), _col(statement, "alpha")
    labels = [f"({e:g}, {a:g})" for e, a in zip(E0, alpha)]
    for th in sorted(set(theta.tolist())):
        sel = theta == th
        x = np.arange(sel.sum())
        axes[0].plot(x, _col(statement, "rel_diff_exact")[sel], "o-", label=f"θ = {th:g}°")
        axes[1].semilogy(x, _col(statement, "ubar_at_1p5_hstop")[sel], "s-",
                         label=f"θ = {th:g}°")
    first = theta == theta[0]
    for ax in axes:
        ax.set_xticks(np.arange(first.sum()))
        ax.set_xticklabels(np.asarray(labels)[first], fontsize=7, rotation=30)
        ax.set_xlabel("(E0, α)")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("H_stop (nonlinear) / H_stop (exact) − 1")
    axes[0].ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
    axes[1].set_ylabel("ū at H = 1.5 H_stop")
    fig.suptitle("H_stop does not move with E0 and α (left: differences from the exact "
                 "threshold at the method's error level), although the flow does (right)",
                 fontsize=9)
    fig.tight_layout()
    return fig


def plot_flow_rule(statement):
    """ū/√(gH) against H/H_stop(θ), one colour per angle, with β H/H_stop; per-angle β."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    theta, x = _col(statement, "theta_deg"), _col(statement, "H_over_hstop")
    y = _col(statement, "ubar_over_sqrt_gH")
    fit = statement.data["fit"]
    for th in fit.thetas:
        sel = theta == th
        axes[0].loglog(x[sel], y[sel], "o-", ms=4, lw=0.8, label=f"θ = {th:g}°")
    grid = np.geomspace(x.min(), x.max(), 50)
    axes[0].loglog(grid, fit.beta * grid, "k--",
                 label=f"β H/H_stop, β = {fit.beta:.4f} ± {fit.beta_se:.4f}\n"
                       f"(RMS scatter {100 * fit.relative_scatter:.0f} %)")
    axes[0].loglog(grid, 0.136 * grid, "k:", label="Pouliquen, β = 0.136 (glass beads)")
    # Tick every grid ratio that is at least 1.3× the previous one (labels would overlap).
    ticks = []
    for v in np.unique(x):
        if not ticks or v >= 1.3 * ticks[-1]:
            ticks.append(v)
    _plain_log_ticks(axes[0].xaxis, ticks)
    axes[0].set_xlabel("H/H_stop(θ)")
    axes[0].set_ylabel("ū/√(gH)  (g = 1)")
    axes[0].legend(fontsize=7)
    axes[1].plot(fit.thetas, fit.beta_by_theta, "o-", label="β_θ fitted at each angle")
    axes[1].plot(fit.thetas, statement.data["thick"], "s--",
                 label="thick-layer limit (4/5)(E0K)$^{3/2}$√(sinθ/α) H_stop")
    axes[1].axhline(fit.beta, color="k", ls="--", lw=0.8, label="β, all flows")
    axes[1].set_xlabel("θ (degrees)")
    axes[1].set_ylabel("β")
    axes[1].legend(fontsize=7)
    fig.suptitle("Flow rule of the model's steady flows (E0 = α = 1): no collapse",
                 fontsize=9)
    fig.tight_layout()
    return fig


def plot_velocity_scale(statement):
    """ū against E0 (α fixed) and against α (E0 fixed), log-log, at each point."""
    plt = agg_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    theta, H, series = _col(statement, "theta_deg"), _col(statement, "H"), \
        _col(statement, "series")
    u = _col(statement, "ubar")
    for ax, name, marker in ((axes[0], "E0", "o-"), (axes[1], "alpha", "s-")):
        for th in sorted(set(theta.tolist())):
            sel = (theta == th) & (series == name)
            ax.loglog(_col(statement, name)[sel], u[sel], marker,
                      label=f"θ = {th:g}°, H = {H[sel][0]:.3g}")
    for ax, name in ((axes[0], "E0"), (axes[1], "alpha")):
        _plain_log_ticks(ax.xaxis, np.unique(_col(statement, name)[series == name]))
    axes[0].set_xlabel("E0 (α fixed)")
    axes[1].set_xlabel("α (E0 fixed)")
    for ax, slope in zip(axes, ("3/2", "−1/2")):
        ax.set_ylabel("ū")
        ax.legend(fontsize=7, title=f"expected slope {slope}", title_fontsize=7)
    fig.suptitle("The model's velocity scale: ū ∝ E0$^{3/2}$/√α at fixed θ, H", fontsize=9)
    fig.tight_layout()
    return fig
