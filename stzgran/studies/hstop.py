"""The H_stop(θ) phase-diagram study behind ``stzgran hstop``.

:func:`run_hstop` sweeps the angles with one method of :mod:`stzgran.solvers.threshold_methods`;
:func:`write_hstop` writes ``hstop.csv``, ``hstop.png`` and ``hstop.json``. Angles that
missed rtol are written, marked and named in one warning; the study is then not ok.
Importing this module loads no numpy (``stzgran --help`` reads its defaults).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import SimpleNamespace

from stzgran.status import InputError, SolverError
from stzgran.parameters import check_rtol
from stzgran.io.output import HSTOP_COLUMNS
from stzgran.parameters import STZParameters
from stzgran.status import Outcome, Status, shown_against
from stzgran.solvers.threshold_methods import DEFAULT_RTOL
from stzgran.solvers.threshold_methods import CLI_METHOD_NAMES, DEFAULT_METHOD, METHODS, method

__all__ = ["CLI_METHOD_NAMES", "DEFAULT_METHOD", "DEFAULT_N", "DEFAULT_RANGE", "DEFAULT_RTOL",
           "DEFAULT_T_END", "HstopStudy", "run_hstop", "write_hstop"]

#: Default sweep (degrees, START, STOP, STEP): 29 angles from 18° to 32°.
DEFAULT_RANGE = (18.0, 32.0, 0.5)
#: Default meshes of the meshed methods the CLI offers (the registry's).
DEFAULT_N = {m.name: m.defaults["N"] for m in METHODS if m.cli and "N" in m.defaults}
#: Default horizon of the dynamic method (the registry's).
DEFAULT_T_END = method("dynamic").defaults["t_end"]
#: Sweeps up to this size are listed angle by angle on stdout; larger ones are summarised.
MAX_LISTED = 60
#: The warning names up to this many angles; more are given as a count and range.
MAX_NAMED = 10
#: Statuses written and marked (the study is then not ok); any other status that is not
#: ok is a failure of the method, reported instead of a number.
MARKED = (Status.TOLERANCE_NOT_MET, Status.HORIZON_LIMITED)


@dataclass(frozen=True)
class HstopStudy(Outcome):
    """A finished sweep and everything ``stzgran hstop`` reports about it.

    Attributes
    ----------
    method : str
    params : STZParameters
    coulomb_angle_deg : float
        Φ (degrees).
    angles : tuple of HstopResult, shape (n,)
        One per angle, in increasing θ.
    table : HstopTable or None
        The reference table overlaid on the figure.
    rtol : float
        The tolerance on each angle's ``rel_error_estimate``.
    settings : dict
        The sidecar's ``settings``.
    compute_s, wall_time_s : float
        Time of the sweep, and of the whole study (s).
    status : Status
        ``ok``, or the first of :data:`MARKED` some angle has.
    message : str
    """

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
        """The angles written marked (:data:`MARKED`)."""
        return tuple(r for r in self.angles if r.status in MARKED)

    @property
    def rows(self) -> tuple:
        """The rows of ``hstop.csv`` (keys :data:`stzgran.io.output.HSTOP_COLUMNS`)."""
        return tuple({k: r.to_dict()[k] for k in HSTOP_COLUMNS} for r in self.angles)

    @property
    def results(self) -> dict:
        """The sidecar's ``results``."""
        return {"coulomb_angle_deg": self.coulomb_angle_deg, "compute_time_s": self.compute_s,
                "n_angles": len(self.angles),
                "n_jams_at_any_height": sum(math.isinf(r.hstop) for r in self.angles),
                "theta_deg": [r.theta_deg for r in self.angles],
                "angles": [r.to_dict() for r in self.angles]}

    @property
    def warnings(self) -> tuple:
        """One line naming the marked angles, with the largest estimate."""
        if not self.marked:
            return ()
        worst = max(self.marked, key=lambda r: r.rel_error_estimate)
        words = "/".join(sorted({str(r.status) for r in self.marked}))
        return (f"θ = {_named([r.theta_deg for r in self.marked])}: {words}, estimated "
                "relative error up to "
                f"{shown_against(worst.rel_error_estimate, self.rtol, 3)} (at "
                f"{worst.theta_deg:g}°) > --rtol {self.rtol:g}, method {self.method}; "
                f"numbers written, marked {words} in hstop.csv and hstop.json, whose "
                "per-angle message gives the estimate's parts and what can meet rtol",)

    @property
    def summary(self) -> tuple:
        """The lines printed: Φ, the jammed angles, each value (or a range for a long
        sweep) and the compute time."""
        p = self.params
        lines = [f"Coulomb angle Φ = {self.coulomb_angle_deg:.6f}° (γ = {p.gamma:g}, μ = "
                 f"{p.mu:g}); H_stop in the length unit of ℓ = {p.ell:g} (bead diameters "
                 "by default)"]
        jammed = [r.theta_deg for r in self.angles if math.isinf(r.hstop)]
        if jammed:
            lines.append(f"θ ≤ Φ at {_named(jammed)}: no layer flows at any height, "
                         "H_stop = inf (status jams-at-any-height)")
        finite = [r for r in self.angles if math.isfinite(r.hstop)]
        if len(self.angles) <= MAX_LISTED:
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
    """The angles, listed up to :data:`MAX_NAMED` of them, else their count and range."""
    if len(thetas) <= MAX_NAMED:
        return ", ".join(f"{t:g}°" for t in thetas)
    return f"{len(thetas)} angles, {min(thetas):g}° … {max(thetas):g}°"


def run_hstop(params: STZParameters, *, theta_range=None, thetas=(),
              method: str = DEFAULT_METHOD, rtol: float = DEFAULT_RTOL, N: int | None = None,
              t_end: float | None = None, data_file=None, no_data: bool = False,
              progress=None) -> HstopStudy:
    """Sweep H_stop(θ).

    Parameters
    ----------
    params : STZParameters
    theta_range : (float, float, float), optional
        START, STOP, STEP (degrees), STOP included when on the grid; default
        :data:`DEFAULT_RANGE` unless ``thetas`` (single angles) are given.
    method : str
        A method of :data:`CLI_METHOD_NAMES` (any sweep method works).
    rtol : float
        Tolerance on each angle's estimated relative error, in [1e-12, 0.1].
    N, t_end : int, float, optional
        Mesh intervals of a meshed method, horizon of the dynamic one (their defaults).
    data_file : str, optional
        Reference table to overlay (default: the bundled one); ``no_data``: none.
    progress : callable, optional
        ``progress(n)`` → a context manager giving a bar with ``update(k)``.

    Raises
    ------
    InputError
        On contradictory or invalid settings.
    SolverError
        If the method failed at an angle (the first failure is reported).
    """
    import contextlib

    import numpy as np

    from stzgran.model import check_angle, coulomb_angle
    from stzgran.solvers.thresholds import method_settings
    from stzgran.solvers.thresholds import check_intervals, default_intervals, hstop_sweep, theta_grid

    started = time.perf_counter()
    rtol = check_rtol(rtol, "--rtol")
    N = check_intervals(N) if N is not None else default_intervals(method)
    if data_file is not None and no_data:
        raise InputError("--data and --no-data contradict each other; give one")
    if t_end is not None and method != "dynamic":
        raise InputError("--t-end only applies to --method dynamic")
    if method == "dynamic":
        from stzgran.solvers.thresholds import check_t_end

        t_end = check_t_end(t_end, "--t-end")
    grid = []
    if theta_range is not None or not thetas:
        grid = list(theta_grid(*(DEFAULT_RANGE if theta_range is None else theta_range)))
    angles = np.array(sorted(set(grid) | set(check_angle(list(thetas)).tolist())))
    table = None
    if not no_data:
        from stzgran.io.tables import load_hstop_table

        table = load_hstop_table(data_file)
    phi = coulomb_angle(params)

    no_bar = contextlib.nullcontext(SimpleNamespace(update=lambda k: None))
    with (progress or (lambda n: no_bar))(len(angles)) as bar:
        compute_start = time.perf_counter()
        results = tuple(hstop_sweep(angles, params, method=method, rtol=rtol, N=N or None,
                                    callback=lambda _: bar.update(1), t_end=t_end))
        compute_s = time.perf_counter() - compute_start
    for r in results:
        if not (Status(r.status).ok or r.status in MARKED):
            raise SolverError(f"H_stop at θ = {r.theta_deg:g}°: {r.message}",
                              status=r.status, iterations=r.evaluations)
    marked = [r.status for r in results if r.status in MARKED]
    status = Status.OK if not marked else max(marked, key=MARKED.index)
    settings = method_settings(method, rtol=rtol, N=N, t_end=t_end)
    settings.update(reference_table=None if table is None else table.source,
                    reference_table_bundled=None if table is None else table.bundled)
    message = (f"{len(results)} angle(s) by the {method} method"
               + (f", {len(marked)} marked {status}" if marked else ""))
    return HstopStudy(method, params, phi, results, table, rtol, settings, compute_s,
                      time.perf_counter() - started, status, message)


def write_hstop(study: HstopStudy, out_dir) -> list:
    """Write ``hstop.csv`` (12 significant digits), ``hstop.png`` and ``hstop.json`` into
    ``out_dir``, together or not at all; return the paths written."""
    from stzgran.io.output import OutputSet, sidecar
    from stzgran.plotting.figures import add_figures
    from stzgran.plotting.hstop import hstop_figure_text, plot_hstop

    rs = study.angles
    thetas, hstops = [r.theta_deg for r in rs], [r.hstop for r in rs]
    errors = [r.rel_error_estimate for r in rs]
    text = hstop_figure_text(thetas, hstops, errors, study.coulomb_angle_deg, study.params,
                             study.method, study.table, rtol=study.rtol,
                             missed=[r.theta_deg for r in study.marked],
                             missed_words="/".join(sorted({str(r.status) for r in study.marked})))
    with OutputSet(out_dir) as out:
        out.write_rows("hstop.csv", study.rows, HSTOP_COLUMNS, float_format="%.12g")
        out.save_figure("hstop.png", plot_hstop(
            thetas, hstops, study.coulomb_angle_deg, study.params, study.method, study.table,
            rel_errors=errors, text=text))
        out.write_json("hstop.json", add_figures(sidecar(
            "hstop", study.params, method=study.method, settings=study.settings,
            status=study.status, wall_time_s=study.wall_time_s, results=study.results), text))
    return out.written
