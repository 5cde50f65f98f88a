"""Figures of ``stzgran paper``: one function per statement, ``plot_x(statement) -> Figure``.

Each function reads the statement's table (the same numbers as its CSV) and ``data``; it
only draws. matplotlib is imported inside each function with the Agg backend.
"""

from __future__ import annotations

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _plain_log_ticks(axis, values):
    """Major ticks at ``values`` written plainly, no minor labels (they overlap on short
    log axes)."""
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    axis.set_major_locator(FixedLocator(values))
    axis.set_major_formatter(ScalarFormatter())
    axis.set_minor_formatter(NullFormatter())


def _col(statement, name):
    return np.asarray(statement.table[name])


def plot_coulomb(statement):
    """ε̇(t) and T(t) of the uniform cell just above and below Φ (log-log)."""
    plt = _plt()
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
    plt = _plt()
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
    """T against depth, u/u(H) against the paper's shape, and u(H) against H."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    H, y = _col(statement, "H"), _col(statement, "y")
    for h in sorted(set(H.tolist())):
        sel = H == h
        axes[0].plot(h - y[sel], _col(statement, "T")[sel], label=f"H = {h:g}")
        u = _col(statement, "u")[sel]
        axes[1].plot(_col(statement, "y_over_H")[sel], u / u[-1], label=f"H = {h:g}")
    sel = H == H.max()
    axes[1].plot(_col(statement, "y_over_H")[sel], _col(statement, "u_shape_reference")[sel],
                 "k:", label="1 − (1 − y/H)$^{3/2}$")
    heights = np.array(sorted(set(H.tolist())))
    tops = np.array([_col(statement, "u")[H == h][-1] for h in heights])
    fit = statement.data["fit"]
    axes[2].loglog(heights, tops, "o")
    axes[2].loglog(heights, fit.prefactor * heights ** fit.exponent, "-",
                   label=f"exponent {fit.exponent:.6f}")
    _plain_log_ticks(axes[2].xaxis, heights)
    axes[0].set_xlabel("depth H − y")
    axes[0].set_ylabel("T")
    axes[1].set_xlabel("y/H")
    axes[1].set_ylabel("u/u(H)")
    axes[2].set_xlabel("H")
    axes[2].set_ylabel("u(H)")
    for ax in axes:
        ax.legend(fontsize=7)
    fig.suptitle(f"Thick layer at θ = {statement.data['theta_deg']:g}° "
                 f"({statement.settings.get('model', '')} model)", fontsize=9)
    fig.tight_layout()
    return fig


def plot_fig1d(statement):
    """H_stop(θ): numerical curve with the paper's parameters, the fit, the table."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    theta = _col(statement, "theta_deg")
    d = statement.data
    p, f = d["params"], d["fitted"]
    ax.semilogy(theta, _col(statement, "hstop_paper_linear"), "-", color="C0",
                label=f"STZ, paper's γ = {p.gamma:g}, μ = {p.mu:g}, ℓ = {p.ell:g} "
                      "(linear method)")
    ax.semilogy(theta, _col(statement, "hstop_fit"), "-", color="C2",
                label=f"STZ fit γ = {f.gamma:.4g}, μ = {f.mu:.3g}, ℓ = {f.ell:.3g} "
                      f"(RMS {d['fit'].rms:.3g})")
    data = _col(statement, "hstop_table")
    keep = np.isfinite(data)
    label = d["table_label"].replace(" (", "\n(")
    ax.semilogy(theta[keep], data[keep], "o", mfc="none", color="C3", label=label)
    ax.axvline(d["phi"], color="C0", ls=":", lw=1, label=f"Φ = {d['phi']:.2f}° (paper)")
    ax.axvline(d["phi_fit"], color="C2", ls=":", lw=1, label=f"Φ = {d['phi_fit']:.2f}° (fit)")
    ax.set_xlabel("θ (degrees)")
    ax.set_ylabel("H_stop (bead diameters)")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=7)
    ax.set_title("Fig. 1(d): jamming threshold H_stop(θ)", fontsize=10)
    fig.tight_layout()
    return fig
