"""The ``profile`` study: steady profiles Δ, T, u of inclined layers (docs/profile.md)."""

import math
from dataclasses import dataclass, field, replace

from stzgran.budget import Timer
from stzgran.io.output import PROFILE_COLUMNS
from stzgran.model import check_rates, hstop_exact
from stzgran.parameters import STZParameters, check_rtol
from stzgran.plotting.profile import profile_figure, profile_figure_text
from stzgran.solvers import steady
from stzgran.solvers.mesh import MIN_INTERVALS, check_height
from stzgran.status import InputError, Outcome, SolverError, Status, shown_against
from stzgran.studies import write_study

#: The sidecar's ``method`` text of each kind of solve that ran.
METHOD_TEXT = {
    "spectral": ("spectral collocation of the kernel's ODE form on Chebyshev elements, "
                 "degree raised until the difference of the last two levels meets rtol"),
    "differences": ("amplitude-scaled Newton on nested composite meshes N, 2N, 4N, "
                    "Richardson extrapolation with an a-posteriori estimate"),
    "local": "the local closed form (the H ≫ ℓ limit; model = local, or auto within rtol)",
}


@dataclass(frozen=True)
class Profile(Outcome):
    """A steady profile of one layer (``solved``'s attributes read through) and its accuracy;
    the levels' ``degrees`` or ``intervals`` (one is empty); ``cost``: Σ N over the levels."""

    solved: object = field(repr=False)
    rtol: float
    rel_error_estimate: dict
    scheme: str
    degrees: tuple
    intervals: tuple
    cost: int = field(repr=False)

    def __getattr__(self, name):
        if name == "solved" or name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.solved, name)

    def __repr__(self) -> str:
        est = max(self.rel_error_estimate.values(), default=math.nan)
        return (f"Profile(theta_deg={self.theta_deg:g}, H={self.H:g}, status={self.status!s}, "
                f"scheme={self.scheme!r}, levels={self.degrees or self.intervals}, "
                f"estimate={est:.2g}, rtol={self.rtol:g}, u_surface={float(self.u[-1]):.6g})")

    def sidecar_row(self) -> dict:
        p = self.solved
        grid = {"scheme": self.scheme, "levels": list(self.degrees or self.intervals),
                "nodes_reported": int(p.y.size), "intervals_solved": int(self.cost),
                **{k: v for k, v in p.extra.items() if k == "collocation_points"}}
        return {**p.summary(), "rtol": self.rtol, "grid": grid, "rel_error_estimate":
                {} if self.status == Status.JAMMED else dict(self.rel_error_estimate)}

    def summary_line(self) -> str:
        if self.status == Status.JAMMED:
            return f"H = {self.H:g}: jammed"
        est = max(self.rel_error_estimate.values(), default=math.nan)
        grid = ("closed form" if self.scheme == "closed-form" else
                ("spectral degree " if self.scheme == "spectral" else "N = ")
                + "/".join(map(str, self.degrees or self.intervals)))
        return (f"H = {self.H:g}: {self.method}, {self.status}, {grid}, estimated error "
                f"{shown_against(est, self.rtol, 1)}; u(H) = {self.u[-1]:.10g}, "
                f"T(0) = {self.T[0]:.10g}, Δ(0) = {self.Delta[0]:.10g}")


@dataclass(frozen=True)
class ProfileStudy(Outcome):
    """What ``stzgran profile`` reports: ``hstop`` (inf at θ ≤ Φ), a Profile per height."""

    theta_deg: float
    params: STZParameters
    hstop: float
    profiles: tuple
    settings: dict
    wall_time_s: float
    status: Status
    message: str

    @property
    def results(self) -> dict:
        return {"theta_deg": self.theta_deg, "hstop": self.hstop,
                "profiles": [p.sidecar_row() for p in self.profiles]}

    @property
    def summary(self) -> tuple[str, ...]:
        return (f"θ = {self.theta_deg:g}°, H_stop = {self.hstop:.6g}",
                *(p.summary_line() for p in self.profiles))

    @property
    def warnings(self) -> tuple:
        jammed = [p.H for p in self.profiles if p.status == Status.JAMMED]
        missed = [p for p in self.profiles if p.status == Status.TOLERANCE_NOT_MET]
        stop = f"{self.hstop:.6g}" if math.isfinite(self.hstop) else "∞ (θ ≤ Φ)"
        rtol = self.settings["rtol"]
        worst = max((max(p.rel_error_estimate.values()) for p in missed), default=rtol)
        return tuple(([f"H = {', '.join(f'{h:g}' for h in jammed)} ≤ H_stop(θ = "
                       f"{self.theta_deg:g}°) = {stop}: jammed, no flowing steady state "
                       "(zero rate and temperature written)"] if jammed else [])
                     + ([f"H = {', '.join(f'{p.H:g}' for p in missed)}: tolerance-not-met, "
                         f"estimated relative error up to {shown_against(worst, rtol)} > rtol "
                         f"{rtol:g} at --max-N {self.settings['max_N']} (written, marked)"]
                        if missed else []))


def check_settings(theta, params, rtol=None, N=None, max_N=None, max_iter=None) -> tuple:
    """(rtol, N, max_N, max_iter), checked and with the defaults filled in."""
    check_rates(theta, params)  # and the angle
    rtol = check_rtol(steady.DEFAULT_RTOL if rtol is None else rtol, "--rtol")
    max_N = steady.check_max_n(steady.DEFAULT_MAX_N if max_N is None else max_N)
    N = steady.N0 if N is None else N
    if not MIN_INTERVALS <= N <= max_N // 4:
        raise InputError(f"--N {N}: the coarsest level needs between {MIN_INTERVALS} and "
                         f"--max-N/4 = {max_N // 4} intervals")
    max_iter = steady.MAX_NEWTON_ITER if max_iter is None else max_iter
    if max_iter < 1:
        raise InputError(f"--max-iter {max_iter}: give at least 1 Newton iteration")
    return rtol, N, max_N, max_iter


def run_profile(theta, heights, params: STZParameters, *, rtol=None, N=None, max_N=None,
                model="auto", max_iter=None, method="auto", progress) -> ProfileStudy:
    """``stzgran profile``; ``progress(heights)``: a context manager yielding the heights."""
    rtol, N, max_N, max_iter = check_settings(theta, params, rtol, N, max_N, max_iter)
    heights = [check_height(H) for H in heights]
    with Timer() as timer, progress(heights) as bar:
        profiles = tuple(solve_height(theta, H, params, rtol, N, max_N, model, max_iter,
                                      method) for H in bar)
    for p in profiles:
        if p.status not in (Status.CONVERGED, Status.JAMMED, Status.TOLERANCE_NOT_MET):
            raise SolverError(f"H = {p.H:g}: {p.message}", status=p.status,
                              iterations=p.iterations, residual=p.residual)
    statuses = {p.status for p in profiles}
    status = (Status.TOLERANCE_NOT_MET if Status.TOLERANCE_NOT_MET in statuses else
              Status.SOME_JAMMED if Status.JAMMED in statuses else Status.OK)
    settings = {"rtol": rtol, "N_start": N, "max_N": max_N, "model": model, "method": method,
                "safety_factor": {"differences": steady.SAFETY,
                                  "spectral": steady.SPECTRAL_SAFETY},
                "newton_tol": steady.LEVEL_NEWTON_TOL, "max_newton_iterations": max_iter}
    return ProfileStudy(theta, params, float(hstop_exact(theta, params)), profiles, settings,
                        timer.seconds, status, f"{len(profiles)} height(s): {status}")


def solve_height(theta, H, params, rtol, N, max_N, model, max_iter, method) -> Profile:
    """One height, the settings from :func:`check_settings`."""
    deviation = math.nan
    if model == "auto":
        deviation = steady.local_model_deviation_estimate(theta, H, params)
        model = "local" if deviation <= rtol else "nonlocal"
    if model == "local":
        # The closed form, sampled on 4N intervals, is the local model's exact solution.
        ctl = steady.ControlledProfile(
            steady.steady_profile(theta, H, params, 4 * N, model="local"), rtol,
            dict.fromkeys((*steady.SCALARS, "profiles"), 0.0), scheme="closed-form")
    else:
        ctl = steady.controlled_profile(theta, H, params, rtol, max_N=max_N, N_start=N,
                                        max_iter=max_iter, method=method)
    levels, spectral = tuple(ctl.levels), ctl.scheme == "spectral"
    return Profile(replace(ctl.profile, local_deviation=deviation), rtol, dict(ctl.estimate),
                   ctl.scheme, levels if spectral else (), () if spectral else levels, ctl.cost)

def write_profile(result: ProfileStudy, out_dir) -> list:
    """Write profile.csv, .png and .json; the paths written."""
    import pandas as pd

    frame = pd.concat([pd.DataFrame({  # the scalars fill their columns
        "theta_deg": float(result.theta_deg), "H": p.H, "y": p.y, "y_over_H": p.y / p.H,
        "Delta": p.Delta, "T": p.T, "strain_rate": p.strain_rate, "omega": p.omega, "u": p.u,
        "model": p.method, "status": p.status}) for p in result.profiles], ignore_index=True)
    text = profile_figure_text(result.profiles, result.theta_deg, result.hstop, result.params)
    kinds = {"local" if p.method == "local" else "spectral" if p.scheme == "spectral"
             else "differences" for p in result.profiles if p.status != Status.JAMMED}
    method = ("; ".join(t for k, t in METHOD_TEXT.items() if k in kinds)
              or "none: every layer is jammed (exact criterion H ≤ H_stop)")
    return write_study(out_dir, "profile", result, method=method, settings=result.settings,
                       csv=frame[list(PROFILE_COLUMNS)],
                       figure=profile_figure(result.profiles, text), text=text)
