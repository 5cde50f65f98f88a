"""Timing of ``stzgran fit``: the default command (band included) against bare imports.

The goal: the whole default command ``python -m stzgran fit --out <tmp>`` takes at most
1.5× the wall time of a fresh interpreter that only runs
``import numpy, scipy.optimize, pandas, click, matplotlib.pyplot`` — the floor any
command that fits and writes a PNG pays. The two are run alternately, several times, in
the same run (the machine is shared: alternating exposes both to the same load), and the
ratio of their medians is printed.

Also printed, in process: the time of each phase of the default command (the (Φ, ℓ, μ)
fit with its μ profile, the model comparison with leave-one-out, building and saving the
figure), and the fit of a 20 000-row table (the largest ``stzgran fit`` accepts), to
show the cost grows in proportion to the table.

Run from the repository root: ``python benchmarks/fit_timing.py``.
"""

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: Alternating fresh-interpreter runs of each command (each ~1–2 s).
SUBPROCESS_RUNS = 7
#: In-process repeats of each phase.
INPROCESS_RUNS = 5
GOAL_RATIO = 1.5
IMPORTS_ONLY = "import numpy, scipy.optimize, pandas, click, matplotlib.pyplot"
#: Row counts of the proportionality check (the largest is the accepted maximum).
BIG_ROWS = (2_000, 20_000)


def alternate(commands, runs=SUBPROCESS_RUNS):
    times = {name: [] for name in commands}
    for _ in range(runs):
        for name, cmd in commands.items():
            t0 = time.perf_counter()
            subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
            times[name].append(time.perf_counter() - t0)
    return {name: statistics.median(t) for name, t in times.items()}


def inprocess(func, runs=INPROCESS_RUNS):
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    import numpy as np

    from stzgran.fitting import compare_models, fit_identifiable, log_hstop_model
    from stzgran.io.tables import load_hstop_table
    from stzgran.parameters import STZParameters
    from stzgran.studies.fit import FIGURE_DPI, fit_study_figure, run_fit_study

    with tempfile.TemporaryDirectory() as tmp:
        med = alternate({"fit": [sys.executable, "-m", "stzgran", "fit", "--out", tmp],
                         "imports": [sys.executable, "-c", IMPORTS_ONLY]})
    ratio = med["fit"] / med["imports"]
    print(f"whole default command  python -m stzgran fit: median {med['fit']:.2f} s over "
          f"{SUBPROCESS_RUNS} runs")
    print(f"baseline  python -c '{IMPORTS_ONLY}': median {med['imports']:.2f} s")
    print(f"ratio fit / imports = {ratio:.2f} (goal ≤ {GOAL_RATIO:g}: "
          f"{'met' if ratio <= GOAL_RATIO else 'NOT met'})")

    table = load_hstop_table()
    th, h = table.theta_deg, table.hstop
    fit = fit_identifiable(th, h)
    t_fit = inprocess(lambda: fit_identifiable(th, h))
    t_cmp = inprocess(lambda: compare_models(th, h, fit, unit=1.0,
                                             paper_params=STZParameters()))
    study = run_fit_study(table, STZParameters())
    t_fig = inprocess(lambda: fit_study_figure(study))
    with tempfile.TemporaryDirectory() as tmp:
        from stzgran.io.output import OutputSet

        def save():
            fig = fit_study_figure(study).fig  # saving closes the figure: a fresh one
            with OutputSet(Path(tmp) / "o") as out:
                out.save_figure("fit.png", fig, dpi=FIGURE_DPI, tight=False)

        t_save = inprocess(save) - t_fig
    print(f"in process: (Φ, ℓ, μ) fit with μ profile {1e3 * t_fit:.0f} ms ({fit.nfev} "
          f"evaluations), model comparison with leave-one-out {1e3 * t_cmp:.0f} ms, "
          f"figure {1e3 * t_fig:.0f} ms, saving it {1e3 * t_save:.0f} ms")

    rng = np.random.default_rng(0)
    per_row = []
    for n in BIG_ROWS:
        theta = np.sort(rng.uniform(21.7, 33.0, n))
        hh = np.exp(log_hstop_model(np.radians(theta), np.radians(21.0), 1.2, 2.0)
                    + 0.02 * rng.standard_normal(n))
        t0 = time.perf_counter()
        big = fit_identifiable(theta, hh)
        compare_models(theta, hh, big)
        dt = time.perf_counter() - t0
        per_row.append(dt / n)
        print(f"{n} rows: fit and comparison {dt:.2f} s ({1e6 * dt / n:.1f} µs per row)")
    print(f"per-row cost ratio {BIG_ROWS[-1]} / {BIG_ROWS[0]} rows = "
          f"{per_row[-1] / per_row[0]:.2f} (1 = proportional to the size)")


if __name__ == "__main__":
    main()
