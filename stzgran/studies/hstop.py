"""The H_stop(θ) phase-diagram study behind ``stzgran hstop``.

:func:`run_hstop` sweeps the angles with one method of :mod:`stzgran.thresholds.registry`
and assembles everything the command reports: the table rows, the sidecar, the words of
the figure and the lines printed on stdout (:class:`HstopStudy`). :func:`write_hstop`
writes them: ``hstop.csv`` (with the stdlib :mod:`csv` module, no pandas), ``hstop.json`` and
``hstop.png`` (:mod:`stzgran.plotting.hstop`). Angles whose error estimate exceeds rtol
(status ``tolerance-not-met``) are written, marked, and named in one warning
(:attr:`HstopStudy.tolerance_warning`); the command then exits 1 (:attr:`HstopStudy.ok`).

Importing this module loads no numpy: the command line reads the method names and the
defaults it shows in ``--help`` from here. A run loads only what its method needs (the
default closed form: no solver).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

from stzgran.errors import InputError, SolverError
from stzgran.thresholds.limits import DEFAULT_RTOL
from stzgran.thresholds.registry import (CLI_METHOD_NAMES, DEFAULT_METHOD, METHOD_NAMES,
                                         METHODS, method)
from stzgran.io.schemas import HSTOP_COLUMNS
from stzgran.parameters import STZParameters
from stzgran.plotting.figures import FigureText
from stzgran.status import Status, shown_against

if TYPE_CHECKING:  # the table's module loads numpy: for the annotation only
    from stzgran.io.data import HstopTable

__all__ = ["CLI_METHOD_NAMES", "DEFAULT_METHOD", "DEFAULT_N", "DEFAULT_RANGE", "DEFAULT_RTOL",
           "DEFAULT_T_END", "METHOD_NAMES", "HstopStudy", "run_hstop", "write_hstop"]

#: Default sweep (degrees, START, STOP, STEP): 29 angles from 18° to 32°.
DEFAULT_RANGE = (18.0, 32.0, 0.5)
#: Default meshes of the meshed methods the CLI offers, for ``--help`` (the registry's).
DEFAULT_N = {m.name: m.defaults["N"] for m in METHODS if m.cli and "N" in m.defaults}
#: Default horizon of the dynamic method, for ``--help`` (the registry's).
DEFAULT_T_END = method("dynamic").defaults["t_end"]
#: Sweeps up to this size are listed angle by angle on stdout; larger ones are summarised.
MAX_LISTED = 60
#: The tolerance warning names up to this many angles; more are given as a count and range.
MAX_NAMED = 10
#: Format of the floats of hstop.csv: 12 significant digits, as the table has always been
#: written (enough to compare methods agreeing to 1e-10).
CSV_FLOAT_FORMAT = "%.12g"


@dataclass(frozen=True)
class HstopStudy:
    """A finished sweep and everything ``stzgran hstop`` reports about it.

    Attributes
    ----------
    method : str
        The method (a name of :mod:`stzgran.thresholds.registry`).
    params : STZParameters
    coulomb_angle_deg : float
        Φ (degrees).
    results : tuple of HstopResult, shape (n,)
        One per angle, in increasing θ.
    table : HstopTable or None
        The reference table overlaid on the figure.
    rows : tuple of dict, shape (n,)
        The rows of ``hstop.csv`` (keys :data:`stzgran.io.schemas.HSTOP_COLUMNS`).
    sidecar : dict
        The JSON sidecar ``hstop.json``, its ``figures`` entry included.
    text : FigureText
        Title and caption of ``hstop.png``.
    summary : tuple of str
        The lines printed on stdout.
    rtol : float
        The tolerance on each angle's ``rel_error_estimate``.
    """

    method: str
    params: STZParameters
    coulomb_angle_deg: float
    results: tuple
    table: HstopTable | None
    rows: tuple
    sidecar: dict
    text: FigureText
    summary: tuple
    rtol: float

    @property
    def missed(self) -> tuple:
        """The results whose estimate exceeds rtol (status ``tolerance-not-met``)."""
        return tuple(r for r in self.results if r.status == Status.TOLERANCE_NOT_MET)

    @property
    def ok(self) -> bool:
        """Every angle met its tolerance or has its method's own usable status (a failed
        sweep raises instead); False when some angle is ``tolerance-not-met``: then
        the files are written, those angles marked, and the command exits 1."""
        return not self.missed

    @property
    def tolerance_warning(self) -> str | None:
        """One line naming the angles whose estimate exceeds rtol, with the largest
        estimate (None if there are none)."""
        missed = self.missed
        if not missed:
            return None
        worst = max(missed, key=lambda r: r.rel_error_estimate)
        return (f"θ = {_named_angles([r.theta_deg for r in missed])}: tolerance-not-met, "
                "estimated relative error up to "
                f"{shown_against(worst.rel_error_estimate, self.rtol, 3)} (at "
                f"{worst.theta_deg:g}°) > --rtol {self.rtol:g}, method {self.method}; "
                "numbers written, marked tolerance-not-met in hstop.csv and hstop.json, "
                "whose per-angle message gives the estimate's parts and what can meet rtol")


class _NoBar:
    """A progress bar that shows nothing (``with _NoBar(n) as bar: bar.update(1)``)."""

    def __init__(self, n: int):
        self.n = n

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, k: int) -> None:
        pass


def _angles(theta_range, thetas):
    """The sorted distinct angles of the range (the default one when neither a range nor
    single angles are given) and of the single angles."""
    import numpy as np

    from stzgran.thresholds.sweep import theta_grid
    from stzgran.model.stz import check_angle

    grid = []
    if theta_range is not None or not thetas:
        grid = list(theta_grid(*(DEFAULT_RANGE if theta_range is None else theta_range)))
    return np.array(sorted(set(grid) | set(check_angle(list(thetas)).tolist())))


def run_hstop(params: STZParameters, *, theta_range=None, thetas=(),
              method: str = DEFAULT_METHOD, rtol: float = DEFAULT_RTOL, N: int | None = None,
              t_end: float | None = None, data_file=None, no_data: bool = False,
              progress: Callable | None = None) -> HstopStudy:
    """Sweep H_stop(θ) and assemble the study.

    Parameters
    ----------
    params : STZParameters
    theta_range : (float, float, float), optional
        START, STOP, STEP (degrees), STOP included when on the grid; default
        :data:`DEFAULT_RANGE` unless ``thetas`` are given.
    thetas : sequence of float
        Single angles (degrees), combined with the range.
    method : str
        A method of :data:`CLI_METHOD_NAMES` (any sweep method works).
    rtol : float
        Tolerance on each angle's estimated relative error of H_stop (bracket plus
        discretisation and rounding estimates), in (0, 0.1); an angle that misses it is
        kept with status ``tolerance-not-met``.
    N : int, optional
        Mesh intervals of a meshed method (default: the method's).
    t_end : float, optional
        Horizon of the dynamic method (model time units; only with it).
    data_file : str, optional
        Reference table to overlay (default: the bundled one).
    no_data : bool
        Overlay no reference table.
    progress : callable, optional
        ``progress(n)`` → a context manager giving a bar with ``update(k)``, advanced
        once per angle of the n (the command line's progress bar).

    Returns
    -------
    HstopStudy

    Raises
    ------
    InputError
        On contradictory or invalid settings.
    SolverError
        If the method failed at an angle (the first failure is reported); an angle
        that only missed rtol is no failure (see :attr:`HstopStudy.ok`).
    """
    from stzgran.thresholds.limits import check_rtol
    from stzgran.thresholds.sweep import check_intervals, default_intervals, hstop_sweep
    from stzgran.model.stz import coulomb_angle

    started = time.perf_counter()
    rtol = check_rtol(rtol)
    N = check_intervals(N) if N is not None else default_intervals(method)
    if data_file is not None and no_data:
        raise InputError("--data and --no-data contradict each other; give one")
    if t_end is not None and method != "dynamic":
        raise InputError("--t-end only applies to --method dynamic")
    if method == "dynamic":
        from stzgran.thresholds.dynamic import check_t_end

        t_end = check_t_end(t_end, "--t-end")
    angles = _angles(theta_range, thetas)
    table = None
    if not no_data:
        from stzgran.io.data import load_hstop_table

        table = load_hstop_table(data_file)

    phi = coulomb_angle(params)
    with (progress or _NoBar)(len(angles)) as bar:
        compute_start = time.perf_counter()
        results = tuple(hstop_sweep(angles, params, method=method, rtol=rtol, N=N or None,
                                    callback=lambda _: bar.update(1), t_end=t_end))
        compute_s = time.perf_counter() - compute_start
    failed = [r for r in results if not r.ok]
    if failed:
        first = failed[0]
        raise SolverError(f"H_stop at θ = {first.theta_deg:g}°: {first.message}",
                          status=first.status, iterations=first.evaluations)
    return _assemble(results, params, method, rtol, N, t_end, table, phi, compute_s,
                     started)


def _assemble(results, params, method, rtol, N, t_end, table, phi, compute_s,
              started) -> HstopStudy:
    """The study of a finished sweep: rows, figure words, sidecar, summary."""
    from stzgran.thresholds.settings import method_settings
    from stzgran.io.output import sidecar
    from stzgran.plotting.figures import add_figures
    from stzgran.plotting.hstop import hstop_figure_text

    rows = tuple({k: r.to_dict()[k] for k in HSTOP_COLUMNS} for r in results)
    missed = [r.theta_deg for r in results if r.status == Status.TOLERANCE_NOT_MET]
    text = hstop_figure_text([r.theta_deg for r in results], [r.hstop for r in results],
                             [r.rel_error_estimate for r in results], phi, params, method,
                             table, rtol=rtol, missed=missed)
    jammed = [r.theta_deg for r in results if math.isinf(r.hstop)]
    settings = method_settings(method, rtol=rtol, N=N, t_end=t_end)
    settings.update(
        reference_table=None if table is None else table.source,
        reference_table_bundled=None if table is None else table.bundled,
    )
    results_json = {
        "coulomb_angle_deg": phi,
        "compute_time_s": compute_s,
        "n_angles": len(results),
        "n_jams_at_any_height": len(jammed),
        # Per angle, aligned with theta_deg: predicate evaluations (bracket search + root
        # finding) and root-finding steps; 0 for the closed form and for θ ≤ Φ.
        "theta_deg": [r.theta_deg for r in results],
        "bisection_counts": [r.evaluations for r in results],
        "root_iterations": [r.iterations for r in results],
        "angles": [r.to_dict() for r in results],
    }
    # Wall time from the start of the study to the start of writing.
    wall = time.perf_counter() - started
    doc = add_figures(sidecar("hstop", params, method=method, settings=settings,
                              status=Status.TOLERANCE_NOT_MET if missed else Status.OK,
                              wall_time_s=wall, results=results_json), text)
    return HstopStudy(method, params, phi, results, table, rows, doc, text,
                      _summary(results, phi, jammed, compute_s, params, rtol), rtol)


def _named_angles(thetas) -> str:
    """The angles, listed up to :data:`MAX_NAMED` of them, else their count and range."""
    if len(thetas) <= MAX_NAMED:
        return ", ".join(f"{t:g}°" for t in thetas)
    return f"{len(thetas)} angles, {min(thetas):g}° … {max(thetas):g}°"


def _summary(results, phi, jammed, seconds, params, rtol) -> tuple:
    """The lines ``stzgran hstop`` prints: Φ, the jammed angles, each value (or a range
    for a long sweep; an angle that missed rtol marked) and the compute time."""
    lines = [f"Coulomb angle Φ = {phi:.6f}° (γ = {params.gamma:g}, μ = {params.mu:g}); "
             f"H_stop in the length unit of ℓ = {params.ell:g} (bead diameters by default)"]
    if jammed:
        where = (f"{jammed[0]:g}°" if len(jammed) == 1
                 else f"{len(jammed)} angles, {min(jammed):g}° … {max(jammed):g}°")
        lines.append(f"θ ≤ Φ at {where}: no layer flows at any height, H_stop = inf "
                     "(status jams-at-any-height)")
    finite = [r for r in results if r.hstop != math.inf]
    if len(results) <= MAX_LISTED:
        lines += [f"θ = {r.theta_deg:8.4f}°  H_stop = {r.hstop:.10g}  "
                  f"(±{r.rel_error_estimate:.1e} rel., {r.evaluations} evaluations)"
                  + (f"  {r.status}: estimate > rtol {rtol:g}"
                     if r.status == Status.TOLERANCE_NOT_MET else "")
                  for r in finite]
    elif finite:
        lines.append(f"{len(finite)} finite values, H_stop from {finite[-1].hstop:.6g} "
                     f"to {finite[0].hstop:.6g}")
    lines.append(f"computed in {seconds:.3g} s")
    return tuple(lines)


def write_hstop(study: HstopStudy, out) -> None:
    """Stage ``hstop.csv``, ``hstop.png`` and ``hstop.json`` in ``out`` (an
    :class:`~stzgran.io.output.OutputSet`)."""
    from stzgran.plotting.hstop import plot_hstop

    results = study.results
    out.write_rows("hstop.csv", study.rows, HSTOP_COLUMNS, float_format=CSV_FLOAT_FORMAT)
    fig = plot_hstop([r.theta_deg for r in results], [r.hstop for r in results],
                     study.coulomb_angle_deg, study.params, study.method, study.table,
                     rel_errors=[r.rel_error_estimate for r in results], text=study.text)
    out.save_figure("hstop.png", fig)
    out.write_json("hstop.json", study.sidecar)
