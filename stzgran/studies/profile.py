"""The ``profile`` study: steady profiles Δ, T, u of layers on an incline (Fig. 1 a–c).

:func:`run_profile` checks the setting, solves each height (the closed form where the
local model is within the tolerance, else the error-controlled nonlocal solver) and
gathers what is reported: the per-height sidecar rows, the figure's words and the
summary lines. :func:`write_profile` writes ``profile.csv``, ``profile.png`` and
``profile.json``.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, replace

from stzgran.discretisation.mesh import MIN_INTERVALS
from stzgran.errors import InputError, SolverError
from stzgran.io.schemas import PROFILE_COLUMNS
from stzgran.model.stz import check_angle, check_rates, hstop_exact
from stzgran.parameters import STZParameters
from stzgran.plotting.figures import FigureText
from stzgran.solvers import steady
from stzgran.solvers.steady import adaptive, spectral_control
from stzgran.solvers.steady.local_model import local_model_deviation_estimate
from stzgran.status import Status, shown_against
from stzgran.studies.profile_text import (  # noqa: F401  (profile_figure_text: API)
    _colour_bar, method_text, profile_figure_text)
from stzgran.studies.timing import Timer

#: The run's sidecar status when every height met its tolerance and flows.
ALL_OK = Status.OK
#: The run's sidecar status when some heights are jammed (the rest met the tolerance).
SOME_JAMMED = Status.SOME_JAMMED
#: Intervals of the closed form's mesh, in units of the coarsest level N (the closed form
#: is exact: its nodes only sample it for the CSV and the figure).
LOCAL_REFINEMENT = 4
#: Jammed heights named inside each panel (beyond it: "…").
PANEL_JAMMED = 6
#: How the profiles are computed, for the sidecar.
@dataclass(frozen=True)
class HeightSolve:
    """One height's profile and how accurate it is.

    Attributes
    ----------
    profile : SteadyProfile
        The profile (its ``local_deviation`` set when ``model`` was ``auto``).
    estimate : dict
        Estimated relative errors of u(H), T(0), Δ(0) and the profiles (0 for the closed
        form, which is the local model's exact solution).
    levels : tuple of int
        N of the nested levels used (empty for the closed form).
    cost : int
        Σ N over the levels solved (0 for the closed form).
    scheme : str
        ``"spectral"``, the extrapolation's exponents (e.g. ``"N^-2, N^-4"``), ``"plain"``,
        or ``""`` for the closed form.
    """

    profile: object
    estimate: dict
    levels: tuple
    cost: int
    scheme: str = ""

    @property
    def jammed(self) -> bool:
        return self.profile.status == Status.JAMMED

    @property
    def missed(self) -> bool:
        """Finished, but the estimate exceeds the tolerance (written, marked)."""
        return self.profile.status == Status.TOLERANCE_NOT_MET

    @property
    def failed(self) -> bool:
        """Neither a usable profile, nor jammed, nor marked: a solver failure."""
        return not (self.profile.status == Status.CONVERGED or self.jammed or self.missed)

    def sidecar_row(self, rtol: float) -> dict:
        """This height's entry of the sidecar's ``results.profiles``."""
        p = self.profile
        out = p.summary()
        out["local_deviation_estimate"] = p.local_deviation
        out["rtol"] = rtol
        out["rel_error_estimate"] = dict(self.estimate) if not self.jammed else {}
        out["grid"] = {"mesh": p.mesh_kind, "levels": list(self.levels),
                       "nodes_reported": int(p.y.size), "intervals_solved": int(self.cost),
                       "scheme": self.scheme}
        if "collocation_points" in p.extra:     # spectral: solved there, reported here
            out["grid"]["collocation_points"] = p.extra["collocation_points"]
        return out

    def summary_line(self, rtol: float) -> str:
        """This height's stdout line; the estimate is shown on its side of ``rtol``."""
        p = self.profile
        if self.jammed:
            return f"H = {p.H:g}: jammed"
        est = max(self.estimate.values()) if self.estimate else math.nan
        levels = "/".join(str(n) for n in self.levels)
        grid = ("closed form" if not levels else f"spectral degree {levels}"
                if self.scheme == "spectral" else f"N = {levels}")
        return (f"H = {p.H:g}: {p.method}, {p.status}, {grid}, estimated error "
                f"{shown_against(est, rtol, 1)}; u(H) = {p.u[-1]:.10g}, T(0) = {p.T[0]:.10g}, "
                f"Δ(0) = {p.Delta[0]:.10g}")


@dataclass(frozen=True)
class ProfileStudy:
    """Everything ``stzgran profile`` reports.

    Attributes
    ----------
    theta_deg : float
    params : STZParameters
    hstop : float
        H_stop(θ), closed form (inf at or below the Coulomb angle).
    solves : tuple of HeightSolve
        One per height, in the order given.
    settings : dict
        The sidecar's ``settings``.
    status : str
        The run's status: ``tolerance-not-met``, ``some-jammed`` or ``ok``.
    wall_time_s : float
    text : FigureText
        Title and caption of ``profile.png``.
    """

    theta_deg: float
    params: STZParameters
    hstop: float
    solves: tuple
    settings: dict
    status: str
    wall_time_s: float
    text: FigureText

    @property
    def ok(self) -> bool:
        """Whether every height met its tolerance (else exit status 1, files marked)."""
        return self.status != Status.TOLERANCE_NOT_MET

    @property
    def profiles(self) -> list:
        return [s.profile for s in self.solves]

    @property
    def results(self) -> dict:
        """The sidecar's ``results``."""
        return {"theta_deg": self.theta_deg, "hstop": self.hstop,
                "profiles": [s.sidecar_row(self.settings["rtol"]) for s in self.solves]}

    @property
    def summary(self) -> tuple[str, ...]:
        """The lines printed on stdout: θ and H_stop, then one line per height."""
        head = f"θ = {self.theta_deg:g}°, H_stop = {self.hstop:.6g}"
        return (head, *(s.summary_line(self.settings["rtol"]) for s in self.solves))

    @property
    def jammed_warning(self) -> str | None:
        """The warning naming the jammed heights (None if there are none)."""
        jammed = [s.profile.H for s in self.solves if s.jammed]
        if not jammed:
            return None
        shown = ", ".join(f"{h:g}" for h in jammed)
        stop = (f"{self.hstop:.6g}" if math.isfinite(self.hstop)
                else "∞ (θ at or below the Coulomb angle)")
        return (f"H = {shown} ≤ H_stop(θ = {self.theta_deg:g}°) = {stop}: jammed, no "
                "flowing steady state (zero rate and temperature written)")

    @property
    def tolerance_warning(self) -> str | None:
        """The warning naming the heights whose estimate exceeds rtol (None if none)."""
        missed = [s for s in self.solves if s.missed]
        if not missed:
            return None
        worst = max(max(s.estimate.values()) for s in missed)
        shown = ", ".join(f"{s.profile.H:g}" for s in missed)
        rtol = self.settings["rtol"]
        return (f"H = {shown}: tolerance-not-met, estimated relative error up to "
                f"{shown_against(worst, rtol)} > rtol {rtol:g} at --max-N "
                f"{self.settings['max_N']} (numbers written, marked tolerance-not-met)")


def run_profile(theta, heights, params: STZParameters, *, rtol=None, N=None, max_N=None,
                model="auto", max_iter=None, method="auto",
                progress=None) -> ProfileStudy:
    """Steady profiles of layers of the given heights on a plane inclined at ``theta``.

    Parameters
    ----------
    theta : float
        Inclination (degrees).
    heights : sequence of float
        Layer heights (unit of ℓ), each finite and positive.
    params : STZParameters
    rtol : float, optional
        Relative tolerance of u(H), T(0), Δ(0) and the profiles (default
        :data:`~stzgran.solvers.steady.adaptive.DEFAULT_RTOL`).
    N, max_N : int, optional
        Coarsest and finest nested levels (defaults: the adaptive solver's).
    model : {"auto", "local", "nonlocal"}
        The error-controlled nonlocal solver, the closed form, or per height the closed
        form where its estimated deviation is within ``rtol``.
    max_iter : int, optional
        Newton iteration cap per level (default: the steady solver's).
    method : {"auto", "spectral", "differences"}
        Discretisation of the nonlocal solves
        (:func:`~stzgran.solvers.steady.adaptive.controlled_profile`).
    progress : callable, optional
        ``progress(heights)`` → a context manager yielding the heights (a progress bar).

    Raises
    ------
    InputError
        For an angle, rate, tolerance, level or cap outside the usable range.
    SolverError
        For the first height whose solve failed (nothing is reported then).
    """
    check_angle(theta)
    check_rates(theta, params)
    rtol = adaptive.check_rtol(adaptive.DEFAULT_RTOL if rtol is None else rtol)
    max_N = adaptive.check_max_n(adaptive.DEFAULT_MAX_N if max_N is None else max_N)
    N = adaptive.N0 if N is None else N
    if not MIN_INTERVALS <= N <= max_N // 4:
        raise InputError(f"--N {N}: the coarsest level needs between {MIN_INTERVALS} and "
                         f"--max-N/4 = {max_N // 4} intervals")
    max_iter = steady.MAX_NEWTON_ITER if max_iter is None else max_iter
    if method not in adaptive.METHODS:
        raise InputError(f"--method {method!r}: use one of {', '.join(adaptive.METHODS)}")
    if max_iter < 1:
        raise InputError(f"--max-iter {max_iter}: give at least 1 Newton iteration")
    heights = list(heights)
    progress = progress or contextlib.nullcontext

    solves = []
    with Timer() as timer:
        with progress(heights) as bar:
            for H in bar:
                solves.append(_solve(theta, H, params, rtol, N, max_N, model, max_iter,
                                     method))
    failed = [s.profile for s in solves if s.failed]
    if failed:
        p = failed[0]
        raise SolverError(f"H = {p.H:g}: {p.message}", status=p.status,
                          iterations=p.iterations, residual=p.residual)
    hstop = float(hstop_exact(theta, params))
    settings = {"rtol": rtol, "N_start": N, "max_N": max_N, "model": model,
                "method": method,
                "grids": sorted({s.profile.mesh_kind for s in solves if not s.jammed}),
                "safety_factor": {"differences": adaptive.SAFETY,
                                  "spectral": spectral_control.SAFETY},
                "newton_tol": adaptive.LEVEL_NEWTON_TOL,
                "max_newton_iterations": max_iter, "heights": heights}
    if any(s.missed for s in solves):
        status = Status.TOLERANCE_NOT_MET
    else:
        status = SOME_JAMMED if any(s.jammed for s in solves) else ALL_OK
    profiles = [s.profile for s in solves]
    return ProfileStudy(theta, params, hstop, tuple(solves), settings, status,
                         timer.seconds, profile_figure_text(profiles, theta, hstop, params))


def _solve(theta, H, params, rtol, N, max_N, model, max_iter, method) -> HeightSolve:
    """One height: the closed form, or the error-controlled nonlocal solve."""
    deviation = math.nan
    if model == "auto":
        deviation = local_model_deviation_estimate(theta, H, params)
        model = "local" if deviation <= rtol else "nonlocal"
    if model == "local":
        prof = steady.steady_profile(theta, H, params, LOCAL_REFINEMENT * N, model="local")
        # The closed form is the local model's exact solution (error: rounding only).
        zero = {name: 0.0 for name in (*adaptive.SCALARS, "profiles")}
        return HeightSolve(replace(prof, local_deviation=deviation), zero, (), 0)
    ctl = adaptive.controlled_profile(theta, H, params, rtol, max_N=max_N, N_start=N,
                                      max_iter=max_iter, method=method)
    return HeightSolve(replace(ctl.profile, local_deviation=deviation), ctl.estimate,
                       tuple(ctl.levels), ctl.cost, ctl.scheme)


def draw_profiles(profiles, text: FigureText):
    """``profile.png``'s figure: the profiles' arrays and their labels handed to
    :func:`stzgran.plotting.profile.profile_figure`."""
    from stzgran.plotting.profile import profile_figure

    flowing = [p for p in profiles if p.status != Status.JAMMED]
    jammed = [p.H for p in profiles if p.status == Status.JAMMED]
    note = ""
    if jammed:
        note = ("jammed, no curve: H = " + ", ".join(f"{h:g}" for h in jammed[:PANEL_JAMMED])
                + (" …" if len(jammed) > PANEL_JAMMED else ""))
    labels = [f"H = {p.H:g}" + {"local": ", local", "nonlocal": ""}.get(p.method,
                                                                        f", {p.method}")
              for p in flowing]
    return profile_figure([p.H for p in flowing], [p.y / p.H for p in flowing],
                          {"Delta": [p.Delta for p in flowing], "T": [p.T for p in flowing],
                           "u": [p.u for p in flowing]}, labels,
                          colour_bar=_colour_bar(profiles), jammed_note=note, text=text)


def profile_frame(profiles, theta):
    """``profile.csv``: one row per height and node, columns
    :data:`~stzgran.io.schemas.PROFILE_COLUMNS`."""
    import numpy as np
    import pandas as pd

    parts = []
    for p in profiles:
        n = p.y.size
        parts.append(pd.DataFrame({
            "theta_deg": np.full(n, float(theta)), "H": np.full(n, p.H), "y": p.y,
            "y_over_H": p.y / p.H, "Delta": p.Delta, "T": p.T, "strain_rate": p.strain_rate,
            "omega": p.omega, "u": p.u, "model": p.method, "status": p.status}))
    return pd.concat(parts, ignore_index=True)[list(PROFILE_COLUMNS)]


def write_profile(result: ProfileStudy, out_dir) -> list:
    """Write ``profile.csv``, ``profile.png`` and ``profile.json`` into ``out_dir``,
    together or not at all; return the paths written."""
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.plotting.figures import add_figures

    profiles = result.profiles
    frame = profile_frame(profiles, result.theta_deg)
    fig = draw_profiles(profiles, result.text)
    with OutputSet(out_dir) as out:
        out.write_csv("profile.csv", frame)
        out.save_figure("profile.png", fig)
        out.write_json("profile.json", add_figures(sidecar(
            "profile", result.params, method=method_text(result.solves),
            settings=result.settings,
            status=result.status, wall_time_s=result.wall_time_s,
            results=result.results), result.text))
    return out.written
