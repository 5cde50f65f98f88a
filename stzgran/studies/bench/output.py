"""What ``stzgran bench`` writes: the two tables, their figures and the sidecar."""

from __future__ import annotations

import time

from stzgran.io.output import OutputSet, sidecar
from stzgran.io.schemas import STABILITY_COLUMNS, WORK_PRECISION_COLUMNS
from stzgran.parameters import STZParameters
from stzgran.plotting.bench import (
    plot_stability, plot_work_precision, stability_text, work_precision_text,
)
from stzgran.plotting.figures import add_figures
from stzgran.studies.bench.cases import work_precision_angles
from stzgran.studies.bench.runner import BenchResult

#: Float format of the CSV tables: every digit of a double.
CSV_FLOAT_FORMAT = "%.15g"


def _tables(result: BenchResult):
    """The work-precision and stability tables, in the schemas' column order."""
    import pandas as pd

    wp = pd.DataFrame(result.work_precision)[list(WORK_PRECISION_COLUMNS)]
    st = (pd.DataFrame(result.stability)[list(STABILITY_COLUMNS)] if result.stability
          else pd.DataFrame(columns=list(STABILITY_COLUMNS)))
    return wp, st


def write_bench(result: BenchResult, out: OutputSet, params: STZParameters, *,
                compute_time_s: float, started: float) -> None:
    """Write work_precision.csv/.png, stability.csv/.png and bench.json into ``out``.

    Parameters
    ----------
    result : BenchResult
    out : OutputSet
        The open output folder.
    params : STZParameters
        The parameter set of the run (for the sidecar and the titles).
    compute_time_s : float
        Wall time of :func:`~stzgran.studies.bench.runner.run_bench` as the command
        measured it (s).
    started : float
        ``time.perf_counter()`` when the command started: the sidecar's wall time runs
        from it to the moment the files are written.
    """
    wp, st = _tables(result)
    text_wp = work_precision_text(result.summary, params)
    text_st = stability_text(result.summary, result.methods)
    fig_wp = plot_work_precision(result.work_precision, work_precision_angles(params), params,
                                 text=text_wp)
    fig_st = plot_stability(result.stability, result.methods, text=text_st)
    results_json = dict(
        machine=result.machine, compute_time_s=compute_time_s,
        profile_references={f"H={h:g}": ref for h, ref in result.profile_references.items()},
        summary=result.summary,
        n_work_precision_rows=len(wp), n_stability_rows=len(st))
    wall = time.perf_counter() - started
    out.write_csv("work_precision.csv", wp, float_format=CSV_FLOAT_FORMAT)
    out.save_figure("work_precision.png", fig_wp)
    out.write_csv("stability.csv", st, float_format=CSV_FLOAT_FORMAT)
    out.save_figure("stability.png", fig_st)
    out.write_json("bench.json", add_figures(sidecar(
        "bench", params, method=",".join(result.methods), settings=result.settings,
        wall_time_s=wall, results=results_json), text_wp, text_st))


def summary_lines(result: BenchResult) -> list[str]:
    """What the command prints after writing: the equal-accuracy speed-ups per angle,
    the verdict counts per method, and the run's time."""
    s = result.summary
    lines = []
    for entry in s["equal_accuracy"]:
        parts = [f"{m} ×{v['ratio']:.3g}" for m, v in entry["methods"].items()
                 if v["ratio"] == v["ratio"]]
        lines.append(f"θ = {entry['theta_deg']:.4g}°: baseline error "
                     f"{entry['baseline_error']:.2e} in {entry['baseline_time_s']:.3g} s; "
                     "faster at equal accuracy: " + ", ".join(parts))
    for m, c in s["stability"].items():
        lines.append(f"{m:12s} verdicts: {c['correct']}/{c['total']} correct, {c['wrong']} "
                     f"wrong, {c['undecided']} undecided, {c['not-converged']} not converged, "
                     f"{c['blow-up']} blow-up, {c['refused']} refused")
    lines.append(f"computed in {result.seconds:.3g} s")
    return lines
