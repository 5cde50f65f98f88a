"""Timing of ``stzgran fit``: the whole default command must take under 3 s wall.

Prints, each as the median of several runs in this process or in fresh interpreters:

* the whole default command ``python -m stzgran fit --out <tmp>`` (the goal: < 3 s);
* baselines measured in the same run: a bare ``python -m stzgran --help`` and a fresh
  interpreter that only imports numpy, scipy.optimize, pandas and matplotlib (pyplot,
  Agg) — the floor any command that writes a PNG pays;
* in process: the STZ fit of the bundled table (screened multi-start, analytic
  Jacobian), the two comparison fits, and, as a baseline, one least_squares run from
  the paper's values with a finite-difference Jacobian (what a naive fit would do).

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

#: Fresh-interpreter repeats (each ~1–2 s) and in-process repeats (each ~0.01–0.1 s).
SUBPROCESS_RUNS = 5
INPROCESS_RUNS = 20
GOAL_S = 3.0

IMPORTS_ONLY = ("import numpy, scipy.optimize, pandas, matplotlib; matplotlib.use('Agg'); "
                "import matplotlib.pyplot")


def wall(cmd, runs=SUBPROCESS_RUNS):
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), max(times)


def inprocess(func, runs=INPROCESS_RUNS):
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    import numpy as np
    from scipy.optimize import least_squares

    from stzgran.io.data import load_hstop_table
    from stzgran.numerics.fitting import fit_empirical_law, fit_ngf, fit_stz
    from stzgran.parameters import STZParameters
    from stzgran.physics import hstop_exact

    with tempfile.TemporaryDirectory() as tmp:
        full, full_max = wall([sys.executable, "-m", "stzgran", "fit", "--out", tmp])
    helponly, _ = wall([sys.executable, "-m", "stzgran", "--help"])
    imports, _ = wall([sys.executable, "-c", IMPORTS_ONLY])

    table = load_hstop_table()
    th, h = table.theta_deg, table.hstop
    stz = inprocess(lambda: fit_stz(th, h))
    emp = inprocess(lambda: fit_empirical_law(th, h))
    ngf = inprocess(lambda: fit_ngf(th, h))
    one_eval = inprocess(lambda: hstop_exact(th, STZParameters()), runs=200)

    def naive():
        def res(x):
            g, m, l = np.exp(x)
            return np.log(hstop_exact(th, STZParameters(gamma=g, mu=m, ell=l)) / h)
        return least_squares(res, np.log([10.23, 0.98, 0.99]), method="trf")

    naive_t = inprocess(naive)
    naive_rms = float(np.sqrt(np.mean(naive().fun ** 2)))
    fit_rms = fit_stz(th, h).rms

    print(f"whole default command  python -m stzgran fit: median {full:.2f} s, "
          f"max {full_max:.2f} s over {SUBPROCESS_RUNS} runs (goal < {GOAL_S:g} s: "
          f"{'met' if full_max < GOAL_S else 'NOT met'})")
    print(f"baseline  python -m stzgran --help:         {helponly:.2f} s  "
          f"(fit / help = {full / helponly:.1f})")
    print(f"baseline  imports numpy/scipy/pandas/mpl:  {imports:.2f} s  "
          f"(fit / imports = {full / imports:.2f})")
    print(f"in process: STZ fit {1e3 * stz:.1f} ms (RMS {fit_rms:.6f}), empirical law "
          f"{1e3 * emp:.1f} ms, NGF {1e3 * ngf:.1f} ms; one H_stop evaluation of the "
          f"table {1e6 * one_eval:.0f} µs (STZ fit = {stz / one_eval:.0f} evaluations)")
    print(f"baseline  naive fit (one start, finite-difference Jacobian): "
          f"{1e3 * naive_t:.1f} ms, RMS {naive_rms:.6f} (STZ fit / naive = "
          f"{stz / naive_t:.2f})")


if __name__ == "__main__":
    main()
