"""The ``evolve`` study: Δ, Λ, T of an inclined layer in time and its verdict (docs/evolve.md)."""

import math
from dataclasses import dataclass, field

from stzgran.budget import Timer
from stzgran.model import coulomb_angle, hstop_exact
from stzgran.parameters import USABLE_RANGE, STZParameters, check_positive, check_rtol
from stzgran.plotting.evolve import evolve_figure, evolve_figure_text, has_backward_shear
from stzgran.solvers import dynamics as dy
from stzgran.status import InputError, Outcome, Status
from stzgran.studies import write_study


@dataclass(frozen=True)
class Evolution(Outcome):
    """A layer's integration ``result`` (its ``t``, ``states``, … read through), ``verdict``,
    spatial error ``space`` at t_end (None: not estimated) and the sidecar's ``results``."""

    theta_deg: float
    H: float
    t_end: float
    init: str
    verdict: str
    params: STZParameters = field(repr=False)
    result: object = field(repr=False)
    space: object = field(repr=False)
    results: dict = field(repr=False)
    wall_time_s: float = field(repr=False)
    status: Status
    message: str = field(repr=False)

    def __repr__(self) -> str:
        return "\n".join((f"Evolution({self.status}; {self.result.scheme})", *self.summary))

    def __getattr__(self, name):
        if name == "result" or name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.result, name)

    @property
    def surface_velocity(self) -> float:
        """u(H) at ``t_end``."""
        return float(self.result.states[-1].surface_velocity)

    @property
    def warnings(self) -> tuple:
        if self.space is None or self.space.status == Status.CONVERGED:
            return ()
        missed = self.space.status == Status.TOLERANCE_NOT_MET
        return (self.space.message + ("; increase --N" if missed else ""),)

    @property
    def setting(self) -> str:
        """θ, H (against H_stop) and the initial state, in words."""
        hstop = self.results["hstop_exact"]
        ratio = f"H/H_stop = {self.H / hstop:.4g}" if math.isfinite(hstop) else "θ ≤ Φ"
        return f"θ = {self.theta_deg:g}°, H = {self.H:g} ({ratio}), init {self.init}"

    @property
    def summary(self) -> tuple:
        est, q = self.results["rel_error_estimate"], self.results["evidence"].get("log_slope_end")
        shown = (f" (spatial error ≤ {est['u_surface']:.1g} of max |u(H)| at t = 0, t_end), u ∝ "
                 f"t^{q:.3g} ± {est['u_exponent'] * max(abs(q), 1):.1g}"
                 if q is not None and math.isfinite(est.get("u_surface", math.nan)) else "")
        return (f"{self.setting}, t_end = {self.t_end:g}: {self.verdict}",
                f"  {self.results['reason']}",
                f"  u(H) = {self.surface_velocity:.6g} at t_end{shown}; "
                f"{self.result.nsteps} steps, {self.wall_time_s:.2f} s")


def run_evolve(theta, H, params: STZParameters, *, t_end, init="steady", H_init=None,
               theta_init=None, perturbation=dy.DEFAULT_PERTURBATION, lambda_init=1.0,
               n_out=25, N=dy.DEFAULT_N, mesh="graded", method="BDF",
               rtol=dy.DEFAULT_RTOL, space_rtol=dy.DEFAULT_SPACE_RTOL,
               note_progress=lambda describe: None) -> Evolution:
    """``stzgran evolve``: flowing or jammed at ``t_end``? (``space_rtol`` None: no estimate)"""
    for name, value in (("--H", H), ("--t-end", t_end), ("--space-rtol", space_rtol)):
        if value is not None:
            check_positive(name, value)
    rtol = check_rtol(rtol, "--rtol", maximum=1e-2)
    if not (math.isfinite(lambda_init) and 0 <= lambda_init <= USABLE_RANGE[1]):
        raise InputError(f"--lambda-init must be finite and ≥ 0 and at most "
                         f"{USABLE_RANGE[1]:g} (the density relaxes to 1), got {lambda_init:g}")
    dy.check_sizes(N, n_out)
    if init != "steady" and (H_init is not None or theta_init is not None):
        raise InputError("--H-init and --theta-init only apply to --init steady")
    source = None
    reached = {"t": 0.0}

    def integrate(n):
        nonlocal source
        dyn = dy.LayerDynamics(theta, H, params, N=n, mesh=mesh)
        Delta, Lambda, T, source = dy.initial_fields(
            dyn, init, Lambda0=lambda_init, H0=H_init, theta0_deg=theta_init,
            perturbation=perturbation, source=source)
        rhs = dyn.fun

        def tracked_rhs(t, z):  # the time reached, for the time-limit message
            reached["t"] = t
            return rhs(t, z)

        dyn.fun = tracked_rhs
        return dy.evolve(dyn, dyn.initial_state(Delta, Lambda, T), t_end, n_out=n_out,
                         method=method, rtol=rtol)

    with Timer() as timer:
        note_progress(lambda: f"integrated to t = {reached['t']:.4g} of t_end = {t_end:g}"
                              + (" (computing the initial state)" if reached["t"] == 0 else ""))
        run = integrate(N)
        note_progress(lambda: f"integrated to t_end = {t_end:g} on N = {N}; estimating the "
                              f"spatial error (coarse re-run at t = {reached['t']:.4g})")
        verdict = dy.classify_arrest(run)
        space = (None if space_rtol is None else dy.estimate_spatial_error(
            integrate, N, run, space_rtol))
    missed = space is not None and space.status == Status.TOLERANCE_NOT_MET
    status = (Status.TOLERANCE_NOT_MET if missed else
              Status.OK if Status(run.status).ok else Status(run.status))
    final = run.states[-1]
    info = {"kind": init, "Lambda": lambda_init, **{
        "steady": lambda: {"source_H": source.H, "source_theta_deg": source.theta_deg,
                           "source_N": source.N, "source_mesh": source.mesh_kind,
                           "mapping": "same y/H; T scaled by H sinθ / (H0 sinθ0)"},
        "uniform": lambda: {"description": "mean-field Δ = 1/(γζ), T = σ E0 K(ζ)/α"},
        "jammed": lambda: {"description": "Δ = 0, T = perturbation · σ E0 sinh(μζ)/α",
                           "perturbation": perturbation}}[init]()}
    results = {
        "verdict": verdict.verdict, "reason": verdict.reason, "evidence": verdict.evidence,
        "theta_deg": theta, "H": H, "hstop_exact": float(hstop_exact(theta, params)),
        "coulomb_angle_deg": coulomb_angle(params),
        "note": "hstop_exact (closed form) is for reference; the verdict uses only the run",
        "initial_state": info,
        "final": {"surface_velocity": final.surface_velocity, "max_T": float(final.T.max()),
                  "Lambda_min": float(final.Lambda.min()), "Lambda_max": float(final.Lambda.max()),
                  "Delta_base": float(final.Delta[0])},
        "rel_error_estimate": {} if space is None else space.rel_error_estimate,
        "spatial_error": None if space is None else space.to_dict(),
        "jamming_front": dy.jamming_front(run),
        "solver": {k: getattr(run, k) for k in ("nfev", "njev", "nlu", "nsteps", "message")},
    }
    message = (f"{verdict.verdict} at t_end = {t_end:g}; spatial error "
               f"{'not estimated' if space is None else space.status}")
    return Evolution(float(theta), float(H), float(t_end), init, str(verdict.verdict), params,
                     run, space, results, timer.seconds, status, message)


def write_evolve(result: Evolution, out_dir) -> list:
    """Write evolve.csv, .png and .json; the paths written."""
    import pandas as pd

    run, dyn = result.result, result.result.dyn
    frame = pd.concat([pd.DataFrame({
        "t": t, "y": s.y, "y_over_H": s.y / s.y[-1], "Delta": s.Delta, "Lambda": s.Lambda,
        "T": s.T, "strain_rate": s.strain_rate, "u": s.u, "omega": s.omega})
        for t, s in zip(run.t, run.states)], ignore_index=True)
    text = evolve_figure_text(result.setting, result.verdict, result.results["reason"],
                              has_backward_shear(run.strain_rate_samples), result.space)
    figure = evolve_figure(
        run.t_samples, dyn.y / dyn.H, run.strain_rate_samples, run.chi_samples / dyn.tanh,
        run.surface_velocity, run.log_slope, window=result.results["evidence"].get("window"),
        verdict=result.verdict, text=text)
    return write_study(out_dir, "evolve", result, method=run.scheme, settings=run.settings,
                       csv=frame, figure=figure, text=text)
