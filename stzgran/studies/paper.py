"""Every result of Lemaître (2002), recomputed and judged; and Pouliquen's flow rule.

Each ``statement_*(params, settings)`` returns a :class:`Statement` whose :class:`Check` list
gives its verdict; :func:`run_paper` runs them, :func:`write_paper` writes (docs/paper.md).
"""

import math
import time
from collections import namedtuple
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.integrate import simpson

import stzgran
from stzgran import status
from stzgran.fitting import fit_empirical_law, fit_identifiable, rms_log_residual
from stzgran.io.output import sidecar
from stzgran.io.tables import load_hstop_table
from stzgran.model import (POULIQUEN_BETA, coulomb_angle, hstop_exact, stress_ratio,
                           thick_limit_beta)
from stzgran.parameters import PAPER_PARAMETERS
from stzgran.plotting.figures import FigureText, add_figures
from stzgran.plotting.paper import PLOTS
from stzgran.regression import ProportionalFit, power_law_fit, proportional_fit
from stzgran.solvers.dynamics import GENERIC_INITIAL_STATE, integrate_shear_cell, late_slope
from stzgran.solvers.mesh import trapezoid_weights
from stzgran.solvers.steady import MAX_NEWTON_ITER, controlled_profile
from stzgran.solvers.threshold_methods import DEFAULT_RTOL
from stzgran.solvers.thresholds import default_intervals, hstop_at, hstop_sweep, method_settings
from stzgran.status import InputError, SolverError

PAPER = "Lemaître, PRL 89, 064303 (2002)"
#: Flowing: |d ln ε̇/d ln t| over the last decade (a flowing cell relaxes exponentially).
PLATEAU_SLOPE_TOL = 1e-6
#: Bagnold exponents: the steady values are integrated at rtol 1e-10, far below this.
BAGNOLD_EXPONENT_TOL = 1e-6
#: The bulk of a layer (fractions of H): many ℓ from the ℓ-wide boundary layers once H ≫ ℓ.
BULK = (0.25, 0.75)
#: Whole-layer deviations from the thick-layer laws fall like ℓ/H: decay exponent at most.
THICK_DECAY_EXPONENT = -0.8
#: Exponent of u(H) extrapolated to H → ∞ (e∞ + c/H over the three largest pairs) vs 3/2.
THICK_EXPONENT_TOL = 5e-3
#: Smallest relative feature of Δ counted as present: far above the profiles' rtol.
FEATURE_TOL = 1e-3
#: “Fits remarkably well” read as RMS ln(H_model/H_data) ≤ 0.1: our reading, not the paper's.
FIT_RMS_TOL = 0.1
#: The nonlinear method's rtol there, and so the largest spread of H_stop over (E0, α).
INDEPENDENCE_RTOL = 1e-8
#: Collapse: RMS scatter about β H/H_stop ≤ 10 %, overall and per angle (our threshold).
COLLAPSE_TOL = 0.1
#: Exponents of ū in E0 and α: the equations scale exactly, so only the solver's rtol enters.
SCALING_EXPONENT_TOL = 1e-6
#: Points (θ, H/H_stop) of the velocity-scale study.
SCALING_POINTS = ((21.0, 1.5), (24.0, 3.0), (28.0, 8.0))


#: What is measured (``name``), its ``value`` (NaN fails), the ``criterion``, ``passed``.
Check = namedtuple("Check", "name value criterion passed")


def _check(name: str, value: float, criterion: str, passes) -> Check:
    value = float(value)
    return Check(name, value, criterion, bool(math.isfinite(value) and passes(value)))


def within(name: str, value: float, target: float, tol: float) -> Check:
    return _check(name, value, f"|value − {target:g}| ≤ {tol:g}", lambda v: abs(v - target) <= tol)


def at_most(name: str, value: float, bound: float) -> Check:
    return _check(name, value, f"value ≤ {bound:g}", lambda v: v <= bound)


def at_least(name: str, value: float, bound: float) -> Check:
    return _check(name, value, f"value ≥ {bound:g}", lambda v: v >= bound)


@dataclass(frozen=True)
class Statement:
    """A claim, the computation that tests it, and the verdict its checks give.

    ``key``: stem of its outputs and plot; ``finding``: its figure's title before the verdict;
    ``values`` (str → float), ``settings``: sidecar; ``table`` (str → array, shape (n,)): its
    CSV, drawn with ``arrays``; ``wall_time_s`` in s.
    """

    key: str
    title: str
    source: str
    claim: str
    computed: str = ""
    checks: list = field(default_factory=list)
    finding: str = ""
    caption: str = ""
    arrays: dict = field(default_factory=dict)
    values: dict = field(default_factory=dict)
    table: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    wall_time_s: float | None = None

    @property
    def verdict(self) -> status.Check:
        """"agrees" iff every check passes (a statement without checks is a bug)."""
        if not self.checks:
            raise ValueError(f"statement {self.key!r} was computed but has no checks")
        return status.Check.AGREES if all(c.passed for c in self.checks) else status.Check.DISAGREES

    @property
    def passed(self) -> int:
        return sum(c.passed for c in self.checks)

    def verdict_phrase(self) -> str:
        return f"{self.verdict} ({self.passed} of {len(self.checks)} checks pass)"

    @property
    def files(self) -> list[str]:
        return [f"{self.key}.csv", f"{self.key}.png", f"{self.key}.json"]

    @property
    def figure(self) -> FigureText:
        return FigureText(f"{self.key}.png", f"{self.finding}: {self.verdict_phrase()}",
                          self.caption)

    def to_dict(self) -> dict:
        """Everything but the table, settings and figure, for the sidecar."""
        text = {k: getattr(self, k) for k in ("key", "title", "claim", "source", "computed")}
        return {**text, "verdict": self.verdict, "checks": [c._asdict() for c in self.checks],
                "values": dict(self.values), "notes": list(self.notes), "files": self.files,
                "wall_time_s": self.wall_time_s}


def span(values, digits: int = 7) -> str:
    """One number if the values agree to ``digits`` decimals, else "min–max"."""
    lo, hi = f"{min(values):.{digits}f}", f"{max(values):.{digits}f}"
    return lo if lo == hi else f"{lo}–{hi}"


def _listed(values) -> str:
    return ", ".join(f"{v:g}" for v in values)


def _columns(names: str) -> dict:
    return {k: [] for k in names.split()}


def _extend(rows: dict, *values) -> None:
    n = max(np.size(v) for v in values)  # scalars broadcast to the arrays' length
    for key, value in zip(rows, values):
        rows[key].extend(np.broadcast_to(value, n).tolist())


@dataclass(frozen=True)
class PaperSettings:
    """Grids and horizons of the study (angles in degrees, heights in ℓ); :func:`paper_settings`
    gives the full and the reduced (``quick``) one. ``coulomb_margins_deg``: θ = Φ ± margin;
    ``bagnold_t_end``: at σ = 1; ``flow_ratios``: H/H_stop(θ); ``scaling_*``: factors on E0, α."""

    quick: bool = False
    coulomb_margins_deg: tuple = (1.0, 0.25, 0.1)
    coulomb_t_end: float = 1e7
    bagnold_thetas_deg: tuple = (20.0, 24.0, 30.0)
    bagnold_sigmas: tuple = tuple(np.geomspace(0.1, 10.0, 9).tolist())
    bagnold_t_end: float = 1e4
    thick_theta_deg: float = 24.0
    thick_heights: tuple = (20.0, 40.0, 80.0, 160.0, 320.0, 640.0)
    steady_rtol: float = 1e-6
    profile_theta_deg: float = 24.0
    profile_heights: tuple = (5.0, 10.0, 20.0, 40.0)
    profile_N: int = 1024
    hstop_thetas_deg: tuple = tuple(np.arange(18.0, 32.001, 0.25).tolist())
    independence_thetas_deg: tuple = (21.0, 24.0, 30.0)
    independence_sets: tuple = ((1.0, 1.0), (0.1, 1.0), (10.0, 1.0), (1.0, 0.1),
                                (1.0, 10.0), (5.0, 0.2))
    flow_thetas_deg: tuple = (20.0, 21.0, 22.0, 24.0, 26.0, 28.0, 30.0)
    flow_ratios: tuple = (1.1, 1.25, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0)
    scaling_E0: tuple = (0.5, 1.0, 2.0, 4.0)
    scaling_alpha: tuple = (0.25, 1.0, 4.0)


def paper_settings(quick: bool = False) -> PaperSettings:
    """The full study, or the reduced one (``quick``) the tests run."""
    return PaperSettings() if not quick else PaperSettings(
        quick=True, coulomb_margins_deg=(1.0,), coulomb_t_end=1e6, bagnold_thetas_deg=(24.0,),
        bagnold_sigmas=(0.1, 1.0, 10.0), thick_heights=(40.0, 80.0, 160.0, 320.0),
        hstop_thetas_deg=tuple(np.arange(18.0, 32.001, 1.0).tolist()),
        independence_thetas_deg=(24.0,), independence_sets=((1.0, 1.0), (10.0, 1.0), (1.0, 10.0)),
        flow_thetas_deg=(21.0, 24.0, 28.0), flow_ratios=(1.5, 3.0, 8.0), scaling_E0=(1.0, 4.0),
        scaling_alpha=(1.0, 4.0))


def _steady(theta, H, params, settings: PaperSettings, label: str, **method):
    prof = controlled_profile(theta, H, params, settings.steady_rtol, max_iter=MAX_NEWTON_ITER,
                              **method).profile
    if prof.status != status.Status.CONVERGED:
        raise SolverError(f"{label}: steady solve at θ = {theta:g}°, H = {H:g} did not give "
                          f"a flowing state to rtol {settings.steady_rtol:g}: {prof.message}",
                          status=prof.status, iterations=prof.iterations, residual=prof.residual)
    return prof


def statement_coulomb(params, settings: PaperSettings) -> Statement:
    """The uniform cell flows above Φ and arrests below it."""
    phi = coulomb_angle(params)
    t_end = settings.coulomb_t_end
    columns = _columns("side margin_deg theta_deg t Delta Lambda T strain_rate")
    checks, notes, failed = [], [], {"+": [], "−": []}
    for margin in settings.coulomb_margins_deg:
        for side, sign, theta in (("above", "+", phi + margin), ("below", "−", phi - margin)):
            run = integrate_shear_cell(theta, 1.0, params, t_end)
            _extend(columns, side, margin, theta, run.t, run.Delta, run.Lambda, run.T,
                    run.strain_rate)
            label = f"θ = Φ {sign} {margin:g}°"
            if side == "above":
                new = [within(f"{label}: flows (d ln ε̇/d ln t, last decade)",
                              late_slope(run.t, run.strain_rate, t_end / 10), 0.0,
                              PLATEAU_SLOPE_TOL),
                       within(f"{label}: on the flowing branch (γζΔ − 1 at t_end)",
                              params.gamma * float(stress_ratio(theta)) * run.Delta[-1] - 1.0,
                              0.0, 1e-6)]
            else:
                new = [at_most(f"{label}: arrests (ε̇(t_end)/max ε̇)",
                               abs(run.strain_rate[-1]) / np.max(np.abs(run.strain_rate)), 1e-6),
                       at_most(f"{label}: T decays algebraically (d ln T/d ln t, last decade)",
                               late_slope(run.t, run.T, t_end / 10), -1.0)]  # T ~ t⁻²
                notes.append(f"At Φ − {margin:g}°, T ~ t^{new[1].value:.3f} over the last decade.")
            checks += new
            failed[sign] += [] if all(c.passed for c in new) else [f"{margin:g}°"]
    margins = _listed(settings.coulomb_margins_deg)
    words = {"+": ("flows above Φ", "does not settle on the flowing branch"),
             "−": ("arrests algebraically below", "does not arrest algebraically")}
    above, below = (f"{bad} at Φ {s} {', '.join(failed[s])}" if failed[s] else ok
                    for s, (ok, bad) in words.items())
    return Statement(
        "coulomb", "Shear cell: Coulomb criterion of yield", f"{PAPER}, shear cell",
        "“In the flowing regime, the dynamics of rearrangements […] is stable so long as "
        "tanh(μζ) > Δ. This condition is equivalent to ζ > tan Φ, where Φ is the solution of "
        "tanh(μ tan Φ) = 1/(γ tan Φ). It is a Coulomb criterion of yield with limit angle Φ.”",
        f"Φ = {phi:.6f}° from the paper's equation; the uniform cell integrated "
        f"({run.integrator}, rtol {run.rtol:g}) from Δ, Λ, T = {_listed(GENERIC_INITIAL_STATE)} "
        f"(T in σ) at σ = 1 to t = {t_end:g}, θ = Φ ± {margins}°; judged where the runs end.",
        checks, f"Uniform shear cell from a generic state, θ = Φ ± {margins}° (Φ = {phi:.4f}°): "
        f"{above}, {below}", "|ε̇|(t) (left), T(t) (right), log-log, σ = 1; solid: above Φ, "
        "dashed: below.",
        table=columns, notes=notes,
        settings={"integrator": run.integrator, "rtol": run.rtol, "atol": run.atol},
        values={"Φ from tanh(μ tan Φ) = 1/(γ tan Φ) (°)": phi})


def statement_bagnold(params, settings: PaperSettings) -> Statement:
    """Bagnold's scaling: steady T ∝ σ and ε̇ ∝ √σ, measured from integrated steady states."""
    rows = _columns("theta_deg sigma t_end T strain_rate plateau_slope")
    checks, fits, n = [], {"rate": [], "T": []}, len(settings.bagnold_sigmas)
    for theta in settings.bagnold_thetas_deg:
        for sigma in settings.bagnold_sigmas:
            # The equations are invariant under σ → σ/F0, t → t √F0: time runs as 1/√σ.
            t_end = max(settings.bagnold_t_end / math.sqrt(sigma), 10.0)
            run = integrate_shear_cell(theta, sigma, params, t_end, n_out=60)
            _extend(rows, theta, sigma, t_end, float(run.T[-1]), float(run.strain_rate[-1]),
                    float(late_slope(run.t, run.strain_rate, t_end / 10)))
        last = {k: np.asarray(v[-n:]) for k, v in rows.items()}  # this angle's runs
        checks.append(within(f"θ = {theta:g}°: steady (max |d ln ε̇/d ln t|, last decade)",
                             np.max(np.abs(last["plateau_slope"])), 0.0, PLATEAU_SLOPE_TOL))
        for key, column, name, claim in (("rate", "strain_rate", "ε̇", 0.5), ("T", "T", "T", 1.0)):
            fits[key].append(power_law_fit(last["sigma"], last[column]))
            checks.append(within(f"θ = {theta:g}°: exponent of {name} in σ",
                                 fits[key][-1].exponent, claim, BAGNOLD_EXPONENT_TOL))
    sig, thetas = settings.bagnold_sigmas, settings.bagnold_thetas_deg
    unsteady = [c.name.split(":")[0] for c in checks if "steady" in c.name and not c.passed]
    return Statement(
        "bagnold", "Shear cell: Bagnold scaling", f"{PAPER}, shear cell, eqs. for T and ε̇",
        "“In the flowing regime, the stationary value of the temperature verifies "
        "T = σ E0 K(ζ)/α […], whence ε̇ = (E0 K(ζ))^{3/2} √σ/√α, which accounts for "
        "Bagnold's scaling” (σ ∝ ε̇²).",
        f"The uniform cell integrated ({run.integrator}, rtol {run.rtol:g}) to steady state at "
        f"θ = {_listed(thetas)}°, {len(sig)} σ from {min(sig):g} to {max(sig):g}; exponents "
        "of ε̇, T in σ fitted on logs.", checks,
        f"Bagnold scaling from integrated steady states at θ = {_listed(thetas)}°: fitted ε̇ ∝ "
        f"σ^{span([f.exponent for f in fits['rate']])}, T ∝ "
        f"σ^{span([f.exponent for f in fits['T']])} (claim σ^0.5 and σ^1)"
        + (f"; not steady at {', '.join(unsteady)}" if unsteady else ""),
        f"Markers: steady ε̇ (left), T (right); lines: fitted power laws. An exponent passes "
        f"within {BAGNOLD_EXPONENT_TOL:g}.", dict(fit_thetas=list(thetas), fits=fits),
        table=rows, settings={"integrator": run.integrator, "rtol": run.rtol, "atol": run.atol})


def statement_thick_layer(params, settings: PaperSettings) -> Statement:
    """Thick layer (H ≫ ℓ): the local laws of T, u and u(H) as the nonlocal H grows."""
    theta = settings.thick_theta_deg
    heights = np.asarray(settings.thick_heights, dtype=float)
    rows = _columns("H y y_over_H T strain_rate u u_shape_reference")
    bulk_dev, t_dev, u_dev, u_top = [], [], [], []
    for H in heights:
        prof = _steady(theta, H, params, settings, "thick layer")
        y, depth, w = prof.y, H - prof.y, trapezoid_weights(prof.y)
        # Weighted by dy: the mesh is not uniform.
        line = np.polyval(np.polyfit(depth, prof.T, 1, w=np.sqrt(w)), depth)
        t_dev.append(float(np.sum(w * np.abs(prof.T - line)) / np.sum(w * prof.T)))
        bulk = (y > BULK[0] * H) & (y < BULK[1] * H)
        bline = np.polyval(np.polyfit(depth[bulk], prof.T[bulk], 1), depth[bulk])
        bulk_dev.append(float(np.max(np.abs(prof.T[bulk] - bline) / prof.T[bulk])))
        shape = 1.0 - (1.0 - y / H) ** 1.5
        u_dev.append(float(np.max(np.abs(prof.u / prof.u[-1] - shape))))
        u_top.append(float(prof.u[-1]))
        _extend(rows, H, y, y / H, prof.T, prof.strain_rate, prof.u, shape)
    local_exp = np.diff(np.log(u_top)) / np.diff(np.log(heights))
    mid = np.sqrt(heights[1:] * heights[:-1])
    e_inf = float(np.polyfit(1.0 / mid[-3:], local_exp[-3:], 1)[1])  # e∞ + c/H
    hmax = heights[-1]
    checks = [
        at_most(f"T linear in the bulk ({BULK[0]:g}H < y < {BULK[1]:g}H) at H = {hmax:g}: "
                "max |T − line|/T", bulk_dev[-1], 1e-4),
        at_most("∫|T − line| dy/∫T dy (whole layer) decays with H: exponent",
                power_law_fit(heights[-3:], t_dev[-3:]).exponent, THICK_DECAY_EXPONENT),
        at_most("max |u/u(H) − (1 − (1 − y/H)^{3/2})| decays with H: exponent",
                power_law_fit(heights[-3:], u_dev[-3:]).exponent, THICK_DECAY_EXPONENT),
        within("exponent of u(H) in H, extrapolated to H → ∞", e_inf, 1.5, THICK_EXPONENT_TOL)]
    t_ok, t_decays, u_decays, _ = (c.passed for c in checks)
    return Statement(
        "thick_layer",
        "Thick layer: T linear in depth, u ∝ H^{3/2} − (H − y)^{3/2}, u(H) ∝ H^{3/2}",
        f"{PAPER}, inclined plane, ω = ω0 (H ≫ ℓ)",
        "“Temperature T grows linearly with the depth. After integration over y […] "
        "u(y) = (4/3)(E0 K)^{3/2} √(ρg sin θ)/√α (H^{3/2} − (H − y)^{3/2}). The linear "
        "decrease of T with y, this velocity profile as well as the rheology u(H) ∝ H^{3/2} "
        "agree remarkably well with experimental and numerical findings” (the local limit "
        "H ≫ ℓ).",
        f"Nonlocal steady profiles (rtol {settings.steady_rtol:g}) at θ = {theta:g}°, H = "
        f"{_listed(heights)}; each local law as the H ≫ ℓ limit, u(H)'s exponent extrapolated "
        "in 1/H.", checks,
        f"Thick layer at θ = {theta:g}°, nonlocal steady solutions, H = {heights[0]:g}–"
        f"{hmax:g}: T {'linear' if t_ok else 'not linear'} in the bulk at H = {hmax:g}; "
        f"deviations from the local laws {'decay' if t_decays and u_decays else 'do not all decay'}"
        f" with H; exponent of u(H) → {e_inf:.4f} (claim 3/2)",
        "(a) T/H against depth; (b) u/u(H), claimed shape; (c) u(H), claimed H^3/2; (d) local "
        f"exponents, extrapolated {e_inf:.5f} (within {THICK_EXPONENT_TOL:g} of 3/2 passes).",
        dict(mid_heights=mid, local_exponents=local_exp, e_inf=e_inf, params=params),
        table=rows, settings={"bulk": list(BULK)},
        values={f"∫|T − line|/∫T, H = {hmax:g}": t_dev[-1],
                f"max |u/u(H) − shape|, H = {hmax:g}": u_dev[-1]})


def find_bump(y, Delta, H):
    """The last interior maximum of Δ (``y``, ``Delta``: shape (n,)) in y > H/2: ``{"y",
    "Delta", "height"}`` (height: over the minimum below it, − 1), or None."""
    inner = np.arange(1, y.size - 1)
    is_max = ((Delta[inner] >= Delta[inner - 1]) & (Delta[inner] > Delta[inner + 1])
              & (y[inner] > 0.5 * H))
    if not np.any(is_max):
        return None
    i = int(inner[is_max][-1])
    j = int(np.argmin(Delta[1:i])) + 1
    return {"y": float(y[i]), "Delta": float(Delta[i]), "height": float(Delta[i] / Delta[j] - 1)}


def base_rise(y, Delta, bulk_value, ell):
    """Δ(0)/bulk_value − 1, and the height (unit ℓ) where Δ − bulk_value first falls below
    half its base value (NaN without an excess); ``y``, ``Delta``: shape (n,), y[0] = 0."""
    excess = Delta - bulk_value
    below = np.flatnonzero(excess < 0.5 * excess[0])
    half = float(y[below[0]] / ell) if below.size and excess[0] > 0 else math.nan
    return float(Delta[0] / bulk_value - 1.0), half


def statement_fig1_profiles(params, settings: PaperSettings) -> Statement:
    """Fig. 1(a–c): Δ, T, u, and the features of Δ the text names, read from the nodes
    (finite differences from N = ``settings.profile_N``: the top exponent needs fine nodes)."""
    theta = settings.profile_theta_deg
    bulk_value = 1.0 / (params.gamma * float(stress_ratio(theta)))
    hstop = float(hstop_exact(theta, params))
    rows = _columns("theta_deg H y y_over_H Delta T strain_rate omega u")
    checks, values, bumps, no_rise, no_bump, tops = [], {}, {}, [], [], []
    for H in settings.profile_heights:
        prof = _steady(theta, H, params, settings, "Fig. 1(a–c)", method="differences",
                       N_start=settings.profile_N)
        rise, half = base_rise(prof.y, prof.Delta, bulk_value, params.ell)
        bump = find_bump(prof.y, prof.Delta, H)
        # Δ ∝ (H − y)^e over the last three interior nodes (NaN unless Δ > 0 there).
        tops.append(power_law_fit(H - prof.y[-4:-1], prof.Delta[-4:-1]).exponent)
        checks += [at_least(f"H = {H:g}: Δ rises near the base, Δ(0)γζ − 1", rise, FEATURE_TOL),
                   at_least(f"H = {H:g}: small bump below the surface, Δ_bump/Δ_valley − 1 "
                            "(0 if none)", bump["height"] if bump else 0.0, FEATURE_TOL),
                   within(f"H = {H:g}: Δ vanishes at the top as (H − y)^e: e", tops[-1],
                          0.5, 0.1)]
        no_rise += [] if checks[-3].passed else [H]
        no_bump += [] if checks[-2].passed else [H]
        values[f"H = {H:g}: rise half-height (ℓ)"] = half
        if bump:
            bumps[H] = bump
            values[f"H = {H:g}: bump at (H − y)/ℓ"] = (H - bump["y"]) / params.ell
        _extend(rows, theta, H, prof.y, prof.y / H, prof.Delta, prof.T, prof.strain_rate,
                prof.omega, prof.u)
    heights = _listed(settings.profile_heights)
    return Statement(
        "fig1_profiles", f"Fig. 1(a–c): nonlocal profiles at θ = {theta:g}°, H = {heights}",
        f"{PAPER}, Fig. 1(a–c) and text",
        "“The main effects of spatial interaction appear at the boundaries, resulting in an "
        "increase of Δ close to the bottom, while Δ vanishes at the very top (after a small "
        "bump due to the convexity of √(H − y) near y = H).”",
        f"Nonlocal steady profiles (finite differences, rtol {settings.steady_rtol:g}) at θ = "
        f"{theta:g}°, H = {heights}; from the nodes: Δ(0) over 1/(γζ), the last maximum of Δ in "
        "the upper half (bump) over the valley below, Δ's top exponent.", checks,
        f"Fig. 1(a–c): nonlocal steady profiles at θ = {theta:g}°, H = {heights} "
        f"(H_stop = {hstop:.3g}): Δ rises at the base "
        + (f"except at H = {_listed(no_rise)}" if no_rise else "at every H")
        + "; bump below the surface "
        + (f"missing at H = {_listed(no_bump)}" if no_bump else "at every H")
        + f"; Δ → 0 at the top as (H − y)^e, e = {min(tops):.2f}–{max(tops):.2f}",
        f"(a) Δ, (b) T, (c) u against y/H; rings: bumps (≥ {FEATURE_TOL:g} above the valley); "
        f"dashed: 1/(γζ) = {bulk_value:.4g}. ρg = ℓ = 1.",
        dict(bumps=bumps, bulk_value=bulk_value, params=params),
        values=values, table=rows,
        notes=[f"Bulk value of Δ: 1/(γζ) = {bulk_value:.6g}; H_stop = {hstop:.6g}."])


def statement_fig1d_hstop(params, settings: PaperSettings, table_path=None) -> Statement:
    """Fig. 1(d): H_stop(θ) against the table at ``table_path`` (default bundled), and the fit."""
    table = load_hstop_table(table_path)
    phi = coulomb_angle(params)
    grid = np.asarray(settings.hstop_thetas_deg, dtype=float)
    angles = np.unique(np.concatenate([grid[grid > phi], table.theta_deg]))
    hs = method_settings("linear", rtol=DEFAULT_RTOL, N=default_intervals("linear"))
    results = hstop_sweep(angles, params, method="linear", rtol=hs["rtol"], N=hs["N"])
    h_num, h_exact = np.array([r.hstop for r in results]), hstop_exact(angles, params)
    finite, missed = np.isfinite(h_exact), sum(not r.ok for r in results)
    rel_err = (float(np.max(np.abs(h_num[finite] / h_exact[finite] - 1.0)))
               if not missed and np.all(np.isinf(h_num[~finite])) else math.nan)
    at_table = np.searchsorted(angles, table.theta_deg)
    run_rms = rms_log_residual(h_num[at_table], table.hstop)
    fit = fit_identifiable(table.theta_deg, table.hstop)
    rep, (lo, hi) = fit.report, fit.report.mu_interval
    with np.errstate(over="ignore", invalid="ignore"):
        h_fit, band = np.exp(fit.log_h(angles)), fit.band(angles)
    law_rms = float(fit_empirical_law(table.theta_deg, table.hstop).rms)
    data_col = np.full(angles.size, np.nan)
    data_col[at_table] = table.hstop
    same = all(getattr(params, k) == getattr(PAPER_PARAMETERS, k) for k in ("gamma", "mu", "ell"))
    which = "the paper's" if same else "the given"
    checks = [
        at_most("numerical H_stop (linear method) against the exact threshold: max relative "
                "difference", rel_err, 1e-6),
        at_most(f"{which} (γ, μ, ℓ) = ({params.gamma:g}, {params.mu:g}, {params.ell:g}) on "
                "the reference table: RMS ln(H_model/H_data)", run_rms, FIT_RMS_TOL),
        at_most("STZ refitted to the reference table in (Φ, ℓ, μ): RMS ln(H_model/H_data)",
                fit.rms, FIT_RMS_TOL)]
    mu_words = ({"mu->0": f"μ → 0 (μ ≤ {hi:.3g}, 95 %)", "mu->inf": f"μ → ∞ (μ ≥ {lo:.3g}, 95 %)"}
                .get(rep.limit) or f"μ = {rep.mu_value:.3g} (95 %: {lo:.3g}–{hi:.3g})")
    fit_words = (f"Φ = {rep.coulomb_angle_deg:.2f} ± {rep.coulomb_angle_stderr_deg:.2g}°, "
                 f"ℓ = {rep.ell:.3g} ± {rep.ell_stderr:.2g}, {mu_words}")
    shape = (f"Refitted, the STZ threshold leaves RMS {fit.rms:.2g}, the law L (tan θ2 − tan θ)/"
             f"(tan θ − tan θ1) {law_rms:.2g}"
             + (f": the STZ shape fits this table within {FIT_RMS_TOL:g}." if fit.rms <= FIT_RMS_TOL
                else ": the table has the empirical law's shape (1/(θ − θ1), STZ: (θ − Φ)^-1/2)."
                if law_rms < 0.5 * fit.rms else "."))
    return Statement(
        "fig1d_hstop",
        "Fig. 1(d): H_stop(θ) against the reference table, and the fit",
        f"{PAPER}, Fig. 1(d) and abstract",
        "“For an angle θ of the plane, the system jams below some critical height H_stop(θ), "
        "and the critical curve obtained fits remarkably well experimental data” (Fig. 1(d): "
        f"γ = {PAPER_PARAMETERS.gamma:g}, μ = {PAPER_PARAMETERS.mu:g}, "
        f"ℓ = {PAPER_PARAMETERS.ell:g}).",
        f"H_stop(θ) at {angles.size} angles, {angles.min():g}°–{angles.max():g}°, by the linear "
        "method, against the exact threshold and the table; the STZ threshold refitted in "
        "(Φ, ℓ, μ) as `stzgran fit`.", checks,
        f"Fig. 1(d): H_stop(θ), {which} (γ, μ, ℓ) against {Path(table.source).name}: "
        f"RMS ln(H/H_data) {run_rms:.2g}, refitted {fit.rms:.2g} (≤ {FIT_RMS_TOL:g} passes)",
        f"Blue: numerical threshold, {which} parameters (off the exact one by ≤ {rel_err:.1e}); "
        "green: STZ fit (Φ, ℓ, μ), 95 % band; circles: table; lines: Φ. " + shape
        + (f" {missed} of {angles.size} numerical H_stop missed their tolerance (CSV status "
           "column)." if missed else ""),
        dict(params=params, phi=phi, which=which, phi_fit=rep.coulomb_angle_deg,
             fit_label=f"STZ fit (Φ, ℓ, μ), RMS {fit.rms:.2g}:\n{fit_words}",
             table_label=table.label),
        values={f"Φ, {which} parameters (°)": phi, "fit Φ (°)": rep.coulomb_angle_deg,
                "fit Φ standard error (°)": rep.coulomb_angle_stderr_deg, "fit ℓ": rep.ell,
                "fit ℓ standard error": rep.ell_stderr, "fit μ": rep.mu_value,
                "fit μ, 95 % interval low": lo, "fit μ, 95 % interval high": hi,
                "RMS ln(H/H_data), empirical law refitted": law_rms},
        table={"theta_deg": angles, "hstop_paper_linear": h_num, "hstop_paper_exact": h_exact,
               "hstop_fit": h_fit, "hstop_fit_lo95": band[0], "hstop_fit_hi95": band[1],
               "hstop_table": data_col, "status": [r.status for r in results]},
        settings={"hstop_settings": hs, "table": table.source},
        notes=[f"Reference table: {table.label}"
               + ("; not Pouliquen's 1999 data the paper used." if table.bundled else "."),
               f"The STZ fit in (Φ, ℓ, μ): {fit_words}; {rep.statement()}; {fit.message}", shape,
               f"“Fits remarkably well” is read as RMS ≤ {FIT_RMS_TOL:g}; that threshold is ours."])


def statement_hstop_independence(params, settings: PaperSettings) -> Statement:
    """H_stop is independent of E0, α: nonlinear method."""
    flow = _model_velocity(settings, "H_stop independence")
    rows = _columns("theta_deg E0 alpha hstop_nonlinear hstop_exact rel_diff_exact "
                    "rel_error_estimate ubar_at_1p5_hstop")
    spreads, err_ratio, vel_ratio = [], [], []
    for theta in settings.independence_thetas_deg:
        first, ubars = None, []
        for E0, alpha in settings.independence_sets:
            p = params.with_(E0=E0, alpha=alpha)
            res = hstop_at(theta, p, method="nonlinear", rtol=INDEPENDENCE_RTOL)
            if not res.ok:
                raise SolverError(f"nonlinear H_stop at θ = {theta:g}°, E0 = {p.E0:g}, "
                                  f"α = {p.alpha:g}: {res.message}", status=res.status)
            h, estimate = res.hstop, res.rel_error_estimate
            exact = float(hstop_exact(theta, p))
            first = h if first is None else first
            spreads.append(abs(h / first - 1.0))
            err_ratio.append(abs(h / exact - 1.0) / estimate)
            ubars.append(flow(theta, 1.5 * exact, p))
            _extend(rows, theta, E0, alpha, h, exact, h / exact - 1.0, estimate, ubars[-1])
        vel_ratio.append(max(ubars) / min(ubars))
    sets = ", ".join(f"({e:g}, {a:g})" for e, a in settings.independence_sets)
    thetas = _listed(settings.independence_thetas_deg)
    checks = [
        at_most("spread of H_stop over (E0, α): max |H_stop/H_stop(first set) − 1|",
                max(spreads), INDEPENDENCE_RTOL),
        at_most("nonlinear H_stop against the exact threshold, in units of the method's own "
                "error estimate: max |H/H_exact − 1|/estimate", max(err_ratio), 1.0),
        at_least("the (E0, α) sets change the flow: min over θ of max/min ū(1.5 H_stop)",
                 min(vel_ratio), 10.0)]
    return Statement(
        "hstop_independence", "H_stop does not depend on E0 and α", f"{PAPER}, Fig. 1 caption",
        "“This curve does not depends on parameters E0 and α.”",
        f"H_stop at θ = {thetas}°, (E0, α) = {sets}, by the nonlinear method (the only one whose "
        f"equations contain E0, α), rtol {INDEPENDENCE_RTOL:g}; ū at 1.5 H_stop.", checks,
        f"H_stop over (E0, α) = {sets} at θ = {thetas}°: it "
        f"{'does not move' if checks[0].passed else 'moves'} (largest spread {max(spreads):.2g}, "
        f"criterion ≤ {INDEPENDENCE_RTOL:g}), while the flow "
        f"{'changes' if checks[2].passed else 'barely changes'} (ū at 1.5 H_stop varies "
        f"×{min(vel_ratio):.3g} or more)",
        "Left: nonlinear H_stop/exact − 1 per (E0, α), bars: its own estimate; right: ū at "
        "1.5 H_stop (log). ρg = ℓ = 1.", table=rows, settings={"hstop_method": "nonlinear"})


@dataclass(frozen=True)
class FlowRuleFit(ProportionalFit):
    """The line y = β x (x = H/H_stop, y = ū/√(gH)) fitted over all flows, and per angle:
    at the sorted ``thetas`` (°), ``beta_by_theta`` and ``own_scatter_by_theta`` (RMS of
    y/(β_θ x) − 1); ``beta_spread`` = (max − min)/β of the per-angle β."""

    thetas: tuple = ()
    beta_by_theta: tuple = ()
    own_scatter_by_theta: tuple = ()
    beta_spread: float = math.nan


def flow_rule_fit(theta_deg, H, mean_velocity, hstop) -> FlowRuleFit:
    """Fit β in ū/√(gH) = β H/H_stop(θ) (g = 1), overall and per angle.

    Parameters
    ----------
    theta_deg, H, mean_velocity, hstop : array_like, shape (n,) — per flow: θ (°), H, ū, H_stop
    """
    theta, H = np.asarray(theta_deg, dtype=float), np.asarray(H, dtype=float)
    x = H / np.asarray(hstop, dtype=float)
    y = np.asarray(mean_velocity, dtype=float) / np.sqrt(H)
    thetas = tuple(sorted(set(theta.tolist())))
    per = [proportional_fit(x[theta == th], y[theta == th]) for th in thetas]
    fit = proportional_fit(x, y)
    return FlowRuleFit(**asdict(fit), thetas=thetas, beta_by_theta=tuple(p.beta for p in per),
                       own_scatter_by_theta=tuple(p.relative_scatter for p in per),
                       beta_spread=(max(p.beta for p in per) - min(p.beta for p in per)) / fit.beta)


def _flow_grid(params, settings: PaperSettings, velocity):
    rows = _columns("theta_deg H hstop H_over_hstop ubar ubar_over_sqrt_gH")
    for theta in settings.flow_thetas_deg:
        hstop = float(hstop_exact(theta, params))
        for r in settings.flow_ratios:
            ubar = velocity(theta, r * hstop, params)
            _extend(rows, theta, r * hstop, hstop, r, ubar, ubar / math.sqrt(r * hstop))
    return rows, flow_rule_fit(rows["theta_deg"], rows["H"], rows["ubar"], rows["hstop"])


def _model_velocity(settings: PaperSettings, label: str = "flow rule"):
    def velocity(theta, H, p):  # ū = (1/H)∫u dy, Simpson's rule on the steady nodes
        prof = _steady(theta, H, p, settings, label)
        return float(simpson(prof.u, x=prof.y) / prof.H)
    return velocity


def statement_flow_rule(params, settings: PaperSettings, velocity=None) -> Statement:
    """Pouliquen's flow rule for the steady flows, or for ``velocity(theta, H, params) -> ū``."""
    rows, fit = _flow_grid(params, settings, velocity or _model_velocity(settings))
    thick = [thick_limit_beta(t, params) for t in fit.thetas]
    worst = max(fit.own_scatter_by_theta)
    checks = [
        at_most("collapse: RMS of (ū/√(gH))/(β H/H_stop) − 1 over all flows",
                fit.relative_scatter, COLLAPSE_TOL),
        at_most("at each angle ū/√(gH) ∝ H: max over θ of the RMS about its own line", worst,
                COLLAPSE_TOL)]
    return Statement(
        "flow_rule",
        "Beyond the paper: Pouliquen's flow rule ū/√(gH) = β H/H_stop(θ)",
        "Pouliquen, Phys. Fluids 11, 542 (1999)",
        "The depth-averaged velocity of steady flows collapses as ū/√(gH) = β H/H_stop(θ), "
        f"with β ≈ {POULIQUEN_BETA:g} for glass beads.",
        f"ū = (1/H)∫u dy of steady profiles (rtol {settings.steady_rtol:g}), θ = "
        f"{_listed(settings.flow_thetas_deg)}°, H/H_stop = {_listed(settings.flow_ratios)} "
        f"({fit.n} flows, g = 1); β ± SE through the origin; RMS relative deviation.", checks,
        f"Flow rule of the model's steady flows (E0 = {params.E0:g}, α = {params.alpha:g}): "
        f"β = {fit.beta:.4f}, "
        + (f"the flows collapse on β H/H_stop (RMS scatter {fit.relative_scatter:.1%})"
           if checks[0].passed else
           f"no collapse (RMS scatter {fit.relative_scatter:.0%} about β H/H_stop)")
        + ("" if checks[1].passed else
           f"; at a fixed angle ū/√(gH) is not ∝ H (up to {worst:.0%} about its own line)"),
        f"Left: ū/√(gH) against H/H_stop(θ); dashed: fitted β H/H_stop; dotted: Pouliquen's β = "
        f"{POULIQUEN_BETA:g}. Right: β per angle, thick-layer limit. Collapse: RMS ≤ "
        f"{COLLAPSE_TOL:.0%}; g = 1.", dict(fit=fit, thick=thick, beta_pouliquen=POULIQUEN_BETA),
        table=rows, settings={"g": 1.0},
        values={"β (all flows)": fit.beta, "β standard error": fit.beta_se,
                "spread of per-angle β, (max − min)/β": fit.beta_spread,
                **{f"θ = {th:g}°: β_θ (own fit)": b for th, b in zip(fit.thetas,
                                                                       fit.beta_by_theta)}},
        notes=[f"The thick-layer limit β(θ) = (4/5)(E0 K)^{{3/2}} √(sin θ/α) H_stop(θ) goes "
               f"from {thick[0]:.3g} to {thick[-1]:.3g} over the angles. β scales as "
               "E0^{3/2}/√α (next statement): a velocity scale the paper does not fit."])


def statement_velocity_scale(params, settings: PaperSettings, velocity=None) -> Statement:
    """ū and β scale as E0^{3/2}/√α, on the steady flows or ``velocity(theta, H, params)``."""
    velocity = velocity or _model_velocity(settings)
    rows = _columns("series theta_deg H E0 alpha ubar")
    checks, exponents = [], {"E0": [], "alpha": []}
    for theta, ratio in SCALING_POINTS:
        H = ratio * float(hstop_exact(theta, params))
        for name, grid, claim in (("E0", settings.scaling_E0, 1.5),
                                  ("alpha", settings.scaling_alpha, -0.5)):
            u = []
            for v in grid:
                p = params.with_(**{name: v * getattr(params, name)})
                u.append(velocity(theta, H, p))
                _extend(rows, name, theta, H, p.E0, p.alpha, u[-1])
            exponents[name].append(power_law_fit(grid, u).exponent)
            checks.append(within(f"θ = {theta:g}°, H = {ratio:g} H_stop: exponent of ū in "
                                 f"{'α' if name == 'alpha' else name}", exponents[name][-1],
                                 claim, SCALING_EXPONENT_TOL))
    beta = _flow_grid(params, settings, velocity)[1].beta
    ratio = _flow_grid(params.with_(E0=2.0 * params.E0, alpha=4.0 * params.alpha), settings,
                       velocity)[1].beta / beta
    checks.append(within("β(2E0, 4α)/β(E0, α) against 2^{3/2}/√4 = √2: ratio − √2",
                         ratio - math.sqrt(2.0), 0.0, SCALING_EXPONENT_TOL))
    points = ", ".join(f"({t:g}°, {r:g})" for t, r in SCALING_POINTS)
    return Statement(
        "velocity_scale",
        "Beyond the paper: β ∝ E0^{3/2}/√α (E0, α set the velocity scale)",
        "derived here from the paper's steady equations",
        "Under E0 → λ_E E0, α → λ_α α the steady equations keep Δ (ω is linear in ε̇) and "
        "map ε̇ → λ ε̇, T → (λ_E/λ_α) T with λ = λ_E^{3/2} λ_α^{-1/2} (from α T^{3/2} = σ ε̇, "
        "ε̇ = E0 √T (s − Δc)); H_stop does not move, so ū and β scale as E0^{3/2}/√α.",
        f"Steady ū at (θ, H/H_stop) = {points}, E0 × {_listed(settings.scaling_E0)}, α × "
        f"{_listed(settings.scaling_alpha)}; exponents fitted on logs; β refitted at (2E0, 4α).",
        checks,
        f"Velocity scale at fixed θ, H: fitted ū ∝ E0^{span(exponents['E0'], 6)} "
        f"α^{span(exponents['alpha'], 6)} (claim E0^1.5 α^-0.5)",
        f"ū against E0 (left), α (right), log-log; β(2E0, 4α)/β(E0, α) = {ratio:.8f} vs √2. "
        f"Exponents pass within {SCALING_EXPONENT_TOL:g}.", dict(exponents=exponents),
        table=rows, values={"β(2E0, 4α)/β(E0, α)": ratio},
        settings={"points": [list(x) for x in SCALING_POINTS]})

#: The statements in the order of the summary.
STATEMENTS = (statement_coulomb, statement_bagnold, statement_thick_layer,
              statement_fig1_profiles, statement_fig1d_hstop, statement_hstop_independence,
              statement_flow_rule, statement_velocity_scale)


#: One run: parameters, PaperSettings, statements (in the summary's order), wall time (s).
PaperReport = namedtuple("PaperReport", "params settings statements wall_time_s")


def run_paper(params, settings: PaperSettings, on_statement=lambda func: None) -> PaperReport:
    """Each of :data:`STATEMENTS`, ``on_statement(f)`` called before it; InputError on a bad Φ."""
    angles = (*settings.bagnold_thetas_deg, settings.thick_theta_deg,
              settings.profile_theta_deg, *settings.independence_thetas_deg,
              *settings.flow_thetas_deg, *(t for t, _ in SCALING_POINTS))
    phi, margin = coulomb_angle(params), max(settings.coulomb_margins_deg)
    if not margin < phi < min(angles):
        raise InputError(f"with these parameters the Coulomb angle Φ = {phi:.4g}° is not between "
                         f"{margin:g}° and the study's lowest angle, {min(angles):g}°; choose γ, "
                         "μ with Φ in that range (Φ falls as γ μ grows)")
    start, out = time.perf_counter(), []
    for func in STATEMENTS:
        on_statement(func)
        t0 = time.perf_counter()
        out.append(replace(func(params, settings), wall_time_s=time.perf_counter() - t0))
    return PaperReport(params, settings, tuple(out), time.perf_counter() - start)


def draw_statement(statement: Statement):
    """The matplotlib Figure of a statement's PNG."""
    columns = {k: np.asarray(v) for k, v in statement.table.items()}
    return PLOTS[statement.key](columns, statement.figure, **statement.arrays)


def _md_table(header, rows) -> list:
    cells = [[str(c).replace("|", "\\|").replace("\n", " ") for c in row] for row in rows]
    return [f"| {' | '.join(header)} |", "|" + "---|" * len(header)] + [
        f"| {' | '.join(row)} |" for row in cells]


def summary_markdown(report: PaperReport, argv) -> str:
    """The summary.md text, generated from the report only."""
    p = report.params
    lines = ["# stzgran paper: each statement against the numbers", "",
             f"Generated by `{' '.join(argv)}` (stzgran {stzgran.__version__}, "
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}), "
             f"{'reduced (--quick)' if report.settings.quick else 'full'} run, computed in "
             f"{report.wall_time_s:.1f} s.", "",
             f"Parameters: γ = {p.gamma:g}, μ = {p.mu:g}, ℓ = {p.ell:g}, E0 = {p.E0:g}, "
             f"α = {p.alpha:g}, ε0 = {p.eps0:g}. Units: ρg = 1 and ρ = 1 (so g = 1 in "
             "√(gH)); lengths in the unit of ℓ (bead diameters); angles in degrees.", "",
             "A statement *agrees* when every check listed under it passes. This file is "
             "generated by the command: rerun it, do not edit it.", ""]
    lines += _md_table(("#", "statement", "source", "verdict", "checks passed"), [
        (i, f"[{st.title}](#{i})", st.source, f"**{st.verdict}**", f"{st.passed} of "
         f"{len(st.checks)}") for i, st in enumerate(report.statements, 1)])
    for i, st in enumerate(report.statements, 1):
        lines += ["", f"<a id=\"{i}\"></a>", f"## {i}. {st.title}", "",
                  f"**Claim** ({st.source}): {st.claim}", "", f"**Computed:** {st.computed}", ""]
        if st.values:
            lines += _md_table(("quantity", "value"),
                               [(k, f"{float(v):.6g}") for k, v in st.values.items()]) + [""]
        lines += _md_table(("check", "value", "criterion", "passes"), [
            (c.name, f"{c.value:.6g}", c.criterion, "yes" if c.passed else "**no**")
            for c in st.checks])
        lines += ["", f"**Verdict: {st.verdict_phrase()}**.", ""]
        lines += [f"- {note}" for note in st.notes] + ([""] if st.notes else [])
        lines.append("Files: " + ", ".join(f"`{n}`" for n in st.files)
                     + (f"; computed in {st.wall_time_s:.2f} s." if st.wall_time_s else "."))
    return "\n".join(lines) + "\n"


def write_paper(report: PaperReport, out, argv) -> None:
    """Stage in ``out`` (an OutputSet) each statement's files, paper.csv, summary.md, paper.json."""
    sts = report.statements
    settings = {**asdict(report.settings), "steady_max_iter": MAX_NEWTON_ITER}
    for st in sts:
        out.write_csv(f"{st.key}.csv", pd.DataFrame(st.table))
        out.save_figure(st.figure.file, draw_statement(st))
        out.write_json(f"{st.key}.json", add_figures(sidecar(
            "paper", report.params, method=st.computed, settings={**settings, **st.settings},
            status="ok", wall_time_s=st.wall_time_s, results=st.to_dict(), argv=argv), st.figure))
    out.write_csv("paper.csv", pd.DataFrame([
        {"key": s.key, "title": s.title, "source": s.source, "verdict": s.verdict,
         "checks_passed": s.passed, "checks": len(s.checks), "files": " ".join(s.files)}
        for s in sts]))
    out.write_text("summary.md", summary_markdown(report, argv))
    out.write_json("paper.json", add_figures(sidecar(
        "paper", report.params, method="one statement per result, see each <key>.json",
        settings=settings, status="ok", wall_time_s=report.wall_time_s,
        results={"statements": [s.to_dict() for s in sts]}, argv=argv), *(s.figure for s in sts)))
