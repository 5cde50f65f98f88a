"""Shear cell, the Coulomb criterion: the uniform cell flows above Φ and arrests below it.

Judged from where time-dependent integrations of the uniform-cell equations end, from a
generic state, on both sides of Φ (not from the closed-form steady state).
"""

from __future__ import annotations

import math

import numpy as np

from stzgran.model.stz import coulomb_angle, stress_ratio
from stzgran.parameters import STZParameters
from stzgran.solvers.shear_cell import (GENERIC_INITIAL_STATE, integrate_shear_cell,
                                        late_slope)
from stzgran.studies.paper._common import PAPER
from stzgran.studies.paper.settings import PaperSettings
from stzgran.studies.records import Statement, at_most, within

#: Plateau criterion: |d ln ε̇ / d ln t| over the last decade of a run. A flowing cell
#: relaxes exponentially, so at the end of the run this is at round-off (measured ≤ 1e-12
#: with rtol = 1e-10); an arrested one decays algebraically (slope well below 0).
PLATEAU_SLOPE_TOL = 1e-6
#: Flowing-branch criterion: |γ ζ Δ − 1| at the end of a flowing run (Δ = 1/(γζ) on the
#: branch; measured ≤ 1e-15).
BRANCH_TOL = 1e-6
#: Arrest criteria: ε̇ has fallen below this fraction of its largest value in the run,
#: and T decays algebraically with a log-log slope at most ARREST_SLOPE over the last
#: decade, i.e. it is not levelling off at a flowing state. Once ε̇ is negligible,
#: T' = σ ε̇ − α T^{3/2} ≈ −α T^{3/2}, so T → 4/(α t)²: slope −2 (measured −2.00).
ARREST_RATE_FRACTION = 1e-6
ARREST_SLOPE = -1.0


def _side_phrase(outcomes, side, ok_words, bad_words, angle="Φ"):
    """``ok_words`` if every margin on ``side`` passed, else ``bad_words`` and where."""
    sign = "+" if side == "above" else "−"
    bad = [m for (s, m), ok in outcomes.items() if s == side and not ok]
    if not bad:
        return ok_words
    return f"{bad_words} at {angle} {sign} " + ", ".join(f"{m:g}°" for m in bad)


def statement_coulomb(params: STZParameters, settings: PaperSettings,
                      phi_deg: float | None = None) -> Statement:
    """The Coulomb criterion: the uniform cell flows above Φ and arrests below it.

    Parameters
    ----------
    phi_deg : float, optional
        The angle whose claim is tested (default: Φ of the paper's equation, from
        :func:`stzgran.model.stz.coulomb_angle`). A test passes a wrong angle to check that
        the verdict flips.
    """
    phi_eq = coulomb_angle(params)
    phi = phi_eq if phi_deg is None else float(phi_deg)
    t_end = settings.coulomb_t_end
    checks, columns = [], {k: [] for k in (
        "side", "margin_deg", "theta_deg", "t", "Delta", "Lambda", "T", "strain_rate")}
    outcomes, decay, run = {}, [], None
    for margin in settings.coulomb_margins_deg:
        for side, sign in (("above", 1.0), ("below", -1.0)):
            theta = phi + sign * margin
            run = integrate_shear_cell(theta, 1.0, params, t_end)
            n = run.t.size
            for key, value in (("side", [side] * n), ("margin_deg", [margin] * n),
                               ("theta_deg", [theta] * n), ("t", run.t),
                               ("Delta", run.Delta), ("Lambda", run.Lambda), ("T", run.T),
                               ("strain_rate", run.strain_rate)):
                columns[key].extend(np.asarray(value).tolist())
            label = f"θ = Φ {'+' if sign > 0 else '−'} {margin:g}°"
            zeta = float(stress_ratio(theta))
            if side == "above":
                slope = late_slope(run.t, run.strain_rate, t_end / 10)
                new = [within(f"{label}: flows (d ln ε̇/d ln t, last decade)",
                              slope, 0.0, PLATEAU_SLOPE_TOL),
                       within(f"{label}: on the flowing branch (γζΔ − 1 at t_end)",
                              params.gamma * zeta * run.Delta[-1] - 1.0, 0.0, BRANCH_TOL)]
            else:
                fraction = abs(run.strain_rate[-1]) / np.max(np.abs(run.strain_rate))
                t_slope = late_slope(run.t, run.T, t_end / 10)
                new = [at_most(f"{label}: arrests (ε̇(t_end)/max ε̇)", fraction,
                               ARREST_RATE_FRACTION),
                       at_most(f"{label}: T decays algebraically (d ln T/d ln t, "
                               "last decade)", t_slope, ARREST_SLOPE)]
                lock = run.Delta[-1] / (run.Lambda[-1] * math.tanh(params.mu * zeta)) - 1.0
                decay.append((margin, t_slope, late_slope(run.t, run.strain_rate,
                                                            t_end / 10),
                              float(run.Lambda[-1]), float(lock)))
            checks += new
            outcomes[(side, margin)] = all(c.passed for c in new)
    Delta0, Lambda0, T0 = GENERIC_INITIAL_STATE
    margins = ", ".join(f"{m:g}" for m in settings.coulomb_margins_deg)
    tested = "" if phi_deg is None else f" around the tested angle {phi:.6f}°"
    notes = [f"Below Φ, at Φ − {m:g}°, the run ends with Λ = {lam:.3g} and "
             f"Δ/(Λ tanh μζ) − 1 = {lock:.2g} (ε̇ = 0 where Δ = Λ tanh μζ); over the last "
             f"decade T ~ t^{ts:.3f} and |ε̇| ~ t^{rs:.3f} (measured log-log slopes)."
             for m, ts, rs, lam, lock in decay]
    st = Statement(
        key="coulomb",
        title="Shear cell: Coulomb criterion of yield",
        source=f"{PAPER}, shear cell",
        claim=("“In the flowing regime, the dynamics of rearrangements […] is stable so "
               "long as tanh(μζ) > Δ. This condition is equivalent to ζ > tan Φ, where Φ "
               "is the solution of tanh(μ tan Φ) = 1/(γ tan Φ). It is a Coulomb criterion "
               "of yield with limit angle Φ.”"),
        computed=(f"Φ from the paper's equation by a bracketing root finder "
                  f"(Φ = {phi_eq:.6f}°); then the time-dependent uniform-cell equations "
                  f"(Δ, Λ, T; ω = ζ|ε̇|) integrated with {run.integrator} (rtol "
                  f"{run.rtol:g}, atol {run.atol:g}) from the generic state Δ = "
                  f"{Delta0:g}, Λ = {Lambda0:g}, T = {T0:g}·σ at σ = 1, to t = {t_end:g}, "
                  f"at θ = Φ ± {margins}°{tested}. The criterion is judged from where the "
                  "trajectories end, not from the closed-form steady state."),
        method=f"closed-form root + {run.integrator} integration of the uniform-cell ODEs",
        checks=checks,
        values={"Φ from tanh(μ tan Φ) = 1/(γ tan Φ) (°)": phi_eq,
                "angle tested (°)": phi},
        table=columns,
        settings={"margins_deg": list(settings.coulomb_margins_deg), "t_end": t_end,
                  "sigma": 1.0, "integrator": run.integrator, "rtol": run.rtol,
                  "atol": run.atol,
                  "initial_state": {"Delta": Delta0, "Lambda": Lambda0, "T_over_sigma": T0}},
        notes=notes,
    )
    which = "Φ" if phi_deg is None else "the tested angle"
    above = _side_phrase(outcomes, "above", f"flows above {which}",
                         "does not settle on the flowing branch", which)
    below = _side_phrase(outcomes, "below", "arrests algebraically below",
                         "does not arrest algebraically", which)
    title = (f"Uniform shear cell from a generic state, θ = {which} ± {margins}° "
             f"({which} = {phi:.4f}°): {above}, {below}: {st.verdict_phrase()}")
    caption = (f"|ε̇|(t) (left) and T(t) (right), log-log, at σ = 1 from Δ = {Delta0:g}, "
               f"Λ = {Lambda0:g}, T = {T0:g}·σ; solid: θ above {which}, dashed: below. "
               + " ".join(f"At {which} − {m:g}°: T ~ t^{ts:.2f} over the last decade."
                          for m, ts, _, _, _ in decay)
               + f" Φ of the paper's equation: {phi_eq:.4f}°.")
    return st.with_figure("coulomb", title, caption)
