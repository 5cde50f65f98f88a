"""The ``evolve`` study: the time-dependent STZ equations on an inclined layer.

:func:`run_evolve` checks the setting, integrates Δ, Λ, T in time from the chosen
initial state, decides whether the layer flows or jams, estimates the spatial error by
coarse re-runs and gathers what is reported (sidecar results, the figure's words, the
summary lines). :func:`write_evolve` writes ``evolve.csv``, ``evolve.png`` and
``evolve.json``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from stzgran.errors import InputError
from stzgran.io.options import check_positive
from stzgran.model.stz import coulomb_angle, hstop_exact
from stzgran.parameters import USABLE_RANGE, STZParameters
from stzgran.plotting.evolve import FRONT_LEVELS, GUIDES, has_backward_shear
from stzgran.plotting.figures import FigureText
from stzgran.solvers import dynamics as dy
from stzgran.solvers.dynamics import spatial_error
from stzgran.status import Status
from stzgran.studies.timing import Timer

#: Integrator tolerances must be below this (a relative error of 1 %) to mean anything.
MAX_RTOL = 1e-2
#: Integrator tolerances must be at least this: scipy's BDF and Radau raise any rtol below
#: 100 eps ≈ 2.2e-14 to it with a warning, and near it the steps are rounding-limited.
MIN_RTOL = 1e-12
#: What the verdict rests on, for the sidecar (the closed form is only a reference).
HSTOP_NOTE = ("hstop_exact is the closed form, for reference; the verdict uses only the "
              "integration")


@dataclass(frozen=True)
class EvolveStudy:
    """Everything ``stzgran evolve`` reports.

    Attributes
    ----------
    params : STZParameters
    run : stzgran.solvers.dynamics.EvolveResult
        The integration on N intervals (snapshots, samples, solver statistics).
    verdict : ArrestVerdict
        Flowing, jammed or undecided, with its reason and evidence.
    space : SpatialErrorEstimate
        The estimated spatial error of u(H), T(0), Δ(0) at t_end.
    results : dict
        The sidecar's ``results`` (also printed by ``--json``).
    method : str
        The sidecar's ``method``.
    status : str
        ``tolerance-not-met`` when the spatial error exceeds its tolerance, else the
        integration's status.
    wall_time_s : float
    text : FigureText
        Title and caption of ``evolve.png``.
    summary : tuple of str
        The lines printed on stdout.
    """

    params: STZParameters
    run: object
    verdict: object
    space: object
    results: dict
    method: str
    status: str
    wall_time_s: float
    text: FigureText
    summary: tuple

    @property
    def ok(self) -> bool:
        """Whether the spatial error is within its tolerance (else exit status 1)."""
        return self.status != Status.TOLERANCE_NOT_MET

    @property
    def space_warning(self) -> str | None:
        """The warning when the spatial error was not estimated or exceeds its tolerance."""
        if self.space.status == Status.CONVERGED:
            return None
        missed = self.space.status == Status.TOLERANCE_NOT_MET
        return self.space.message + ("; increase --N" if missed else "")


def check_setting(H, t_end, init, H_init, theta_init, lambda_init, n_out, N, rtol,
                  space_rtol) -> None:
    """Refuse, before any work, a setting the integration cannot use (see
    :func:`run_evolve`); each message names the option."""
    for name, value in (("--H", H), ("--t-end", t_end), ("--rtol", rtol),
                        ("--space-rtol", space_rtol)):
        check_positive(name, value)
    if not rtol < MAX_RTOL:
        raise InputError(f"--rtol must be below 1e-2 to mean anything, got {rtol:g}")
    if not rtol >= MIN_RTOL:
        raise InputError(f"--rtol {rtol:g} is below {MIN_RTOL:g}, the tightest tolerance the "
                         "integrator reaches in double precision; use --rtol ≥ "
                         f"{MIN_RTOL:g}")
    if not (math.isfinite(lambda_init) and 0 <= lambda_init <= USABLE_RANGE[1]):
        raise InputError(f"--lambda-init must be finite and ≥ 0 and at most "
                         f"{USABLE_RANGE[1]:g} (the density relaxes to 1), got "
                         f"{lambda_init:g}")
    if int(n_out) < 2:
        raise InputError(f"--n-out must be ≥ 2 (t = 0 and t_end), got {n_out}")
    dy.check_sizes(N, n_out)
    dy._check_horizon(t_end, n_out)
    if init != "steady" and (H_init is not None or theta_init is not None):
        raise InputError("--H-init and --theta-init only apply to --init steady")


def run_evolve(theta, H, params: STZParameters, *, t_end, init="steady", H_init=None,
               theta_init=None, perturbation=dy.DEFAULT_PERTURBATION, lambda_init=1.0,
               n_out=25, N=dy.DEFAULT_N, mesh="graded", method="BDF",
               rtol=dy.DEFAULT_RTOL, space_rtol=spatial_error.DEFAULT_SPACE_RTOL,
               note_progress=None) -> EvolveStudy:
    """Integrate the layer in time and decide whether it flows or jams.

    Parameters
    ----------
    theta, H : float
        Inclination (degrees) and layer height (unit of ℓ).
    params : STZParameters
    t_end : float
        Horizon (time unit: E0 = α = 1, ρg = 1).
    init : {"steady", "uniform", "jammed"}
        Initial state: the steady flow of a thicker layer, the mean-field flow, or rest
        with a small T.
    H_init, theta_init : float, optional
        ``init="steady"``: height and angle of the source layer.
    perturbation : float
        ``init="jammed"``: T = perturbation · σ E0 sinh(μζ)/α.
    lambda_init : float
        Initial STZ density Λ at every depth.
    n_out : int
        Snapshots in evolve.csv (t = 0 and n_out − 1 log-spaced times).
    N : int
        Mesh intervals.
    mesh : str
        Mesh kind.
    method : {"BDF", "Radau"}
        Implicit scipy integrator.
    rtol, space_rtol : float
        Integrator tolerance; tolerance of the estimated spatial error at t_end.
    note_progress : callable, optional
        Called with a function returning what has been reached (for a time-limit
        message).

    Raises
    ------
    InputError
        For a setting outside the usable range (:func:`check_setting`).
    SolverError
        If the integrator stops before t_end.
    """
    check_setting(H, t_end, init, H_init, theta_init, lambda_init, n_out, N, rtol,
                  space_rtol)
    note_progress = note_progress or (lambda describe: None)
    source = None
    reached = {"t": 0.0}

    def integrate(n):
        """The run on a mesh of n intervals (the coarse re-runs reuse the steady source)."""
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
        space = spatial_error.estimate_spatial_error(integrate, N, run.states[-1],
                                                     space_rtol)

    hstop = float(hstop_exact(theta, params))
    status = (Status.TOLERANCE_NOT_MET if space.status == Status.TOLERANCE_NOT_MET
              else run.status)
    results = _results(theta, H, params, hstop, init, lambda_init, perturbation, source,
                       run, verdict, space)
    text = evolve_figure_text(theta, H, hstop, init, verdict,
                              has_backward_shear(run.strain_rate_samples))
    method_text = (f"method of lines, fast-ω formulation, scipy {method} with exact "
                   "block-tridiagonal Jacobian")
    summary = _summary(theta, H, hstop, init, t_end, verdict, run, space, timer.seconds)
    return EvolveStudy(params, run, verdict, space, results, method_text, status,
                        timer.seconds, text, summary)


def _initial_state_info(init, lambda_init, perturbation, source) -> dict:
    info = {"kind": init, "Lambda": lambda_init}
    if init == "steady":
        info.update(source_H=source.H, source_theta_deg=source.theta_deg,
                    source_N=source.N, source_mesh=source.mesh_kind,
                    mapping="same y/H; T scaled by H sinθ / (H0 sinθ0)")
    elif init == "uniform":
        info.update(description="mean-field Δ = 1/(γζ), T = σ E0 K(ζ)/α")
    else:
        info.update(description="Δ = 0, T = perturbation · σ E0 sinh(μζ)/α",
                    perturbation=perturbation)
    return info


def _results(theta, H, params, hstop, init, lambda_init, perturbation, source, run,
             verdict, space) -> dict:
    """The sidecar's ``results``."""
    final = run.states[-1]
    return {
        "verdict": verdict.verdict,
        "reason": verdict.reason,
        "evidence": verdict.evidence,
        "theta_deg": theta, "H": H,
        "hstop_exact": hstop,
        "H_over_hstop_exact": H / hstop if math.isfinite(hstop) else 0.0,
        "coulomb_angle_deg": coulomb_angle(params),
        "note": HSTOP_NOTE,
        "initial_state": _initial_state_info(init, lambda_init, perturbation, source),
        "final": {"surface_velocity": final.surface_velocity,
                  "max_T": float(final.T.max()),
                  "Lambda_min": float(final.Lambda.min()),
                  "Lambda_max": float(final.Lambda.max()),
                  "Delta_base": float(final.Delta[0])},
        "rel_error_estimate": space.rel_error_estimate,
        "spatial_error": space.to_dict(),
        "jamming_front": dy.jamming_front(run),
        "solver": {"nfev": run.nfev, "njev": run.njev, "nlu": run.nlu,
                   "nsteps": run.nsteps, "message": run.message},
    }


def _ratio_words(H, hstop) -> str:
    return f"H/H_stop = {H / hstop:.4g}" if math.isfinite(hstop) else "θ ≤ Φ"


def _summary(theta, H, hstop, init, t_end, verdict, run, space, seconds) -> tuple:
    final = run.states[-1]
    est = space.rel_error_estimate["u_surface"]
    shown = f" (spatial error ≤ {est:.1g} estimated)" if math.isfinite(est) else ""
    return (f"θ = {theta:g}°, H = {H:g} ({_ratio_words(H, hstop)}), init {init}, "
            f"t_end = {t_end:g}: {verdict.verdict}",
            f"  {verdict.reason}",
            f"  u(H) = {final.surface_velocity:.6g}{shown} at t_end; {run.nsteps} "
            f"steps, {seconds:.2f} s")


def evolve_figure_text(theta, H, hstop, init, verdict, backward: bool,
                       file="evolve.png") -> FigureText:
    """Title and caption of ``evolve.png``, from the run's verdict.

    Parameters
    ----------
    theta, H, hstop : float
        Angle (degrees), height and the closed-form H_stop there (unit of ℓ).
    init : str
        Initial state kind.
    verdict : ArrestVerdict
        The verdict and its reason.
    backward : bool
        :func:`~stzgran.plotting.evolve.has_backward_shear` of the strain-rate samples.
    """
    title = (f"θ = {theta:g}°, H = {H:g} ({_ratio_words(H, hstop)}), init {init}: "
             f"{verdict.verdict.upper()}")
    levels = ", ".join(f"{v:g}" for v in FRONT_LEVELS)
    guide = GUIDES.get(verdict.verdict)
    scale = ("symmetric log colour scale: red forward, blue backward shear, which this run "
             "has" if backward else "log colour scale; ε̇ ≥ 0 throughout")
    caption = (f"Top: strain rate ε̇(y, t) relative to the initial maximum ({scale}), and "
               "the jamming front: contours "
               f"of the distance to yield χ/tanh μζ = (Λ tanh μζ − Δ)/tanh μζ at {levels}. "
               "Middle: surface velocity"
               + (f", with the {guide[1]} u ∝ t^{guide[0]:g} through its end" if guide
                  else "")
               + ". Bottom: its log-slope q and the verdict's thresholds. Gold: the "
               f"verdict's window. Verdict: {verdict.reason}. Time in the model's units "
               "(ρg = 1).")
    return FigureText(file, title, caption)


def snapshot_frame(run):
    """``evolve.csv``: one row per (snapshot, node)."""
    import numpy as np
    import pandas as pd

    rows = []
    for t, s in zip(run.t, run.states):
        n = s.y.size
        rows.append(pd.DataFrame({
            "t": np.full(n, t), "y": s.y, "y_over_H": s.y / s.y[-1], "Delta": s.Delta,
            "Lambda": s.Lambda, "T": s.T, "strain_rate": s.strain_rate, "u": s.u,
            "omega": s.omega}))
    return pd.concat(rows, ignore_index=True)


def draw_evolve(result: EvolveStudy):
    """``evolve.png``'s figure: the run's samples handed to
    :func:`stzgran.plotting.evolve.evolve_figure`."""
    from stzgran.plotting.evolve import evolve_figure

    run = result.run
    dyn = run.dyn
    return evolve_figure(
        run.t_samples, dyn.y / dyn.H, run.strain_rate_samples, run.chi_samples / dyn.tanh,
        run.surface_velocity, run.log_slope, window=result.verdict.evidence.get("window"),
        thresholds={"Q_JAM": dy.Q_JAM, "Q_LEVEL": dy.Q_LEVEL},
        verdict=result.verdict.verdict, text=result.text)


def write_evolve(result: EvolveStudy, out_dir) -> list:
    """Write ``evolve.csv``, ``evolve.png`` and ``evolve.json`` into ``out_dir``,
    together or not at all; return the paths written."""
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.plotting.figures import add_figures

    frame = snapshot_frame(result.run)
    figure = draw_evolve(result)
    with OutputSet(out_dir) as out:
        out.write_csv("evolve.csv", frame)
        out.save_figure("evolve.png", figure)
        out.write_json("evolve.json", add_figures(sidecar(
            "evolve", result.params, method=result.method, settings=result.run.settings,
            wall_time_s=result.wall_time_s, status=result.status,
            results=result.results), result.text))
    return out.written
