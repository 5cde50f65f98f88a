"""The H_stop(θ) sweep of ``stzgran hstop`` (docs/hstop.md); loads no numpy (``--help``)."""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

from stzgran.io.output import HSTOP_COLUMNS
from stzgran.parameters import STZParameters, check_positive, check_rtol
from stzgran.solvers.threshold_methods import (CLI_METHOD_NAMES, DEFAULT_METHOD, DEFAULT_RTOL,
                                               DEFAULT_T_END, METHODS, default_rtol)
from stzgran.status import InputError, Outcome, SolverError, Status, shown_against
from stzgran.studies import write_study

DEFAULT_RANGE = (18.0, 32.0, 0.5)   #: the default sweep (degrees): START, STOP, STEP
#: Default meshes of the CLI's meshed methods (the registry's).
DEFAULT_N = {m.name: m.defaults["N"] for m in METHODS if m.cli and "N" in m.defaults}
#: Statuses written and marked (not ok); any other status not ok is a failure.
MARKED = (Status.TOLERANCE_NOT_MET, Status.HORIZON_LIMITED, Status.TIME_BUDGET)


@dataclass(frozen=True)
class HstopStudy(Outcome):
    """What ``stzgran hstop`` reports: an HstopResult per angle (increasing θ) and ``table``."""

    method: str
    params: STZParameters
    coulomb_angle_deg: float
    angles: tuple
    table: object
    rtol: float
    settings: dict
    compute_s: float
    wall_time_s: float
    status: Status
    message: str

    @property
    def marked(self) -> tuple:
        return tuple(r for r in self.angles if r.status in MARKED)

    @property
    def marked_words(self) -> str:
        return "/".join(sorted({str(r.status) for r in self.marked}))

    @property
    def results(self) -> dict:
        return {"coulomb_angle_deg": self.coulomb_angle_deg, "compute_time_s": self.compute_s,
                "angles": [asdict(r) for r in self.angles]}

    @property
    def warnings(self) -> tuple:
        if not self.marked:
            return ()
        worst = max(self.marked, key=lambda r: r.rel_error_estimate)
        error = shown_against(worst.rel_error_estimate, self.rtol, 3)
        return (f"θ = {_named([r.theta_deg for r in self.marked])}: {self.marked_words}, "
                f"estimated relative error up to {error} (at {worst.theta_deg:g}°) > --rtol "
                f"{self.rtol:g}, method {self.method}; numbers written, marked; see hstop.json",)

    @property
    def summary(self) -> tuple:
        lines = [f"Coulomb angle Φ = {self.coulomb_angle_deg:.6f}° (γ = {self.params.gamma:g}, "
                 f"μ = {self.params.mu:g}); H_stop in the length unit of ℓ = {self.params.ell:g} "
                 "(bead diameters by default)"]
        jammed = [r.theta_deg for r in self.angles if math.isinf(r.hstop)]
        if jammed:
            lines.append(f"θ ≤ Φ at {_named(jammed)}: no layer flows at any height, "
                         "H_stop = inf (status jams-at-any-height)")
        finite = [r for r in self.angles if math.isfinite(r.hstop)]
        if len(self.angles) <= 60:  # else one line for them all
            lines += [f"θ = {r.theta_deg:8.4f}°  H_stop = {r.hstop:.10g}  "
                      f"(±{r.rel_error_estimate:.1e} rel., {r.evaluations} evaluations)"
                      + (f"  {r.status}: estimate > rtol {self.rtol:g}"
                         if r.status in MARKED else "") for r in finite]
        elif finite:
            lines.append(f"{len(finite)} finite values, H_stop from {finite[-1].hstop:.6g} "
                         f"to {finite[0].hstop:.6g}")
        lines.append(f"computed in {self.compute_s:.3g} s")
        return tuple(lines)


def _named(thetas) -> str:
    if len(thetas) <= 10:
        return ", ".join(f"{t:g}°" for t in thetas)
    return f"{len(thetas)} angles, {min(thetas):g}° … {max(thetas):g}°"


def run_hstop(params: STZParameters, *, theta_range=None, thetas=(), method: str = DEFAULT_METHOD,
              rtol: float | None = None, N: int | None = None, t_end: float | None = None,
              data_file=None, no_data: bool = False, progress) -> HstopStudy:
    """Sweep H_stop(θ) (``stzgran hstop``'s options); ``progress(n)``: a bar's context manager."""
    from stzgran.budget import Timer
    from stzgran.io.tables import load_hstop_table
    from stzgran.model import check_angle, coulomb_angle
    from stzgran.solvers.thresholds import (check_intervals, default_intervals, hstop_sweep,
                                            method_settings, theta_grid)

    started = time.perf_counter()
    rtol = check_rtol(default_rtol(method) if rtol is None else rtol, "--rtol")
    given = None if N is None else check_intervals(N)     # a mesh given is kept as given
    N = given or default_intervals(method)
    if data_file is not None and no_data:
        raise InputError("--data and --no-data contradict each other; give one")
    if t_end is not None and method != "dynamic":
        raise InputError("--t-end only applies to --method dynamic")
    if method == "dynamic":
        t_end = DEFAULT_T_END if t_end is None else check_positive("--t-end", float(t_end))
    grid = list(theta_grid(*(theta_range or DEFAULT_RANGE))) if theta_range or not thetas else []
    angles = sorted(set(grid) | set(check_angle(list(thetas)).tolist()))
    table = None if no_data else load_hstop_table(data_file)
    with progress(len(angles)) as bar, Timer() as compute:
        results = tuple(hstop_sweep(angles, params, method=method, rtol=rtol, N=given,
                                    callback=lambda _: bar.update(1), t_end=t_end))
    for r in results:
        if not (r.ok or r.status in MARKED):
            raise SolverError(f"H_stop at θ = {r.theta_deg:g}°: {r.message}",
                              status=r.status, iterations=r.evaluations)
    marked = [r.status for r in results if r.status in MARKED]
    status = max(marked, key=MARKED.index, default=Status.OK)
    settings = dict(method_settings(method, rtol=rtol, N=N, t_end=t_end, refine=given is None),
                    reference_table=getattr(table, "source", None),
                    reference_table_bundled=getattr(table, "bundled", None))
    message = (f"{len(results)} angle(s) by the {method} method"
               + (f", {len(marked)} marked {status}" if marked else ""))
    return HstopStudy(method, params, coulomb_angle(params), results, table, rtol, settings,
                      compute.seconds, time.perf_counter() - started, status, message)


def write_hstop(study: HstopStudy, out_dir) -> list:
    """Write ``hstop.csv``, ``hstop.png`` and ``hstop.json``; the paths written."""
    from stzgran.plotting.hstop import hstop_figure_text, plot_hstop

    text = hstop_figure_text(study)
    return write_study(out_dir, "hstop", study, method=study.method, settings=study.settings,
                       csv=([asdict(r) for r in study.angles], HSTOP_COLUMNS),
                       figure=plot_hstop(study, text), text=text)
